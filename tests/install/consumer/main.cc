// Uses the installed raillomer::graph: a pose manifold round trip and a solve of a linear factor.
#include <cstdio>

#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/linear_factor.h"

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
  const bool ok = s.usable && std::abs(x[0] - 1.0) < 1e-6 && std::abs(x[1] - 2.0) < 1e-6;
  return ok ? 0 : 1;
}
