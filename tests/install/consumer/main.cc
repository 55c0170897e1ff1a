// Uses the installed package: raillomer::graph (a solve of a linear factor), raillomer::lidar (a
// local map's nearest neighbours), raillomer::sim (its portable random numbers) and
// raillomer::pipeline (the shipped OLIS configuration, parsed with the package's yaml-cpp).
#include <cmath>
#include <cstdio>

#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/linear_factor.h"
#include "raillomer/lidar/local_map.h"
#include "raillomer/pipeline/olis_config.h"
#include "raillomer/sim/random.h"

int main() {
  using namespace raillomer;
  Values values;
  values.insertVector(X(0), Eigen::Vector2d(5.0, -3.0));
  FactorGraph graph;
  graph.add(std::make_shared<LinearFactor>("prior", std::vector<Key>{X(0)},
                                           std::vector<ManifoldPtr>{manifolds::vector(2)},
                                           std::vector<Eigen::VectorXd>{Eigen::Vector2d(1.0, 2.0)},
                                           Eigen::MatrixXd::Identity(2, 2), Eigen::VectorXd::Zero(2), false));
  SolverOptions options;
  options.linear_solver = LinearSolver::DenseQR;
  const SolveSummary s = graph.solve(values, options);
  const Eigen::VectorXd x = values.vector(X(0));
  std::printf("consumer: %s -> x0 = (%.6f, %.6f)\n", keyString(X(0)).c_str(), x[0], x[1]);
  const bool solved = s.usable && std::abs(x[0] - 1.0) < 1e-6 && std::abs(x[1] - 2.0) < 1e-6;

  // A 10 x 10 grid of plane points 1 m apart; the nearest to (3.2, 4.1, 0) is (3, 4, 0).
  lidar::LocalMap map;
  std::vector<Eigen::Vector3d> planes;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) planes.emplace_back(i, j, 0.0);
  map.insertKeyframe(0, {}, planes);
  lidar::MapNeighbor nb[1];
  const int n = map.kNearest(lidar::FeatureKind::Plane, Eigen::Vector3d(3.2, 4.1, 0.0), 1, nb);
  const bool found = n == 1 && (nb[0].p_w - Eigen::Vector3d(3.0, 4.0, 0.0)).norm() < 1e-12;
  std::printf("consumer: local map nearest = (%.1f, %.1f, %.1f)\n", nb[0].p_w.x(), nb[0].p_w.y(), nb[0].p_w.z());

  sim::Random rng(7);
  const double u = rng.uniform();
  const bool drew = u >= 0.0 && u < 1.0;

  const pipeline::OlisConfig config = pipeline::loadOlisConfig(RAILLOMER_OLIS_CONFIG);
  std::printf("consumer: olis.yaml local map of %d keyframes\n", config.map.local_map.max_keyframes);
  const bool parsed = config.map.local_map.max_keyframes > 0;
  return solved && found && drew && parsed ? 0 : 1;
}
