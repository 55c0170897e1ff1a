#include "raillomer/lidar/registration.h"

#include <algorithm>
#include <cmath>

#include "raillomer/factors/lidar_edge.h"
#include "raillomer/factors/lidar_plane.h"
#include "raillomer/graph/errors.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/linearization.h"
#include "raillomer/graph/values.h"

namespace raillomer::lidar {

void validate(const RegistrationConfig& c) {
  validate(c.correspondence);
  auto positiveInt = [](int v, const char* key, const char* what) {
    if (v < 1) throw ConfigError("RegistrationConfig", 0, key, what, std::to_string(v));
  };
  positiveInt(c.max_outer_iterations, "max_outer_iterations", "an iteration count >= 1");
  positiveInt(c.solver_iterations, "solver_iterations", "an iteration count >= 1");
  positiveInt(c.min_correspondences, "min_correspondences", "a count >= 1 (a pose needs at least 6)");
  positiveInt(c.threads, "threads", "a thread count >= 1");
  if (!(c.converged_translation_m > 0.0)) {
    throw ConfigError("RegistrationConfig", 0, "converged_translation_m", "a distance > 0 m",
                      std::to_string(c.converged_translation_m));
  }
  if (!(c.converged_rotation_rad > 0.0)) {
    throw ConfigError("RegistrationConfig", 0, "converged_rotation_rad", "an angle > 0 rad",
                      std::to_string(c.converged_rotation_rad));
  }
}

ResidualStats residualStats(std::vector<double> r) {
  ResidualStats s;
  s.count = static_cast<int>(r.size());
  if (r.empty()) return s;
  double sum_sq = 0.0;
  for (double& v : r) {
    v = std::abs(v);
    sum_sq += v * v;
    s.max_abs_m = std::max(s.max_abs_m, v);
  }
  s.rms_m = std::sqrt(sum_sq / static_cast<double>(r.size()));
  const std::size_t mid = r.size() / 2;
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(mid), r.end());
  s.median_abs_m = r[mid];
  return s;
}

namespace {

constexpr Key kPoseKey = X(0);

// Unwhitened residual norms of the factors at the pose (edges: 2-D, planes: 1-D).
void residualsAt(const std::vector<FactorPtr>& factors, const Values& values, std::vector<double>* edge_r,
                 std::vector<double>* plane_r) {
  const double* params[1] = {values.data(kPoseKey)};
  double r[2];
  for (const FactorPtr& f : factors) {
    if (!f->evaluate(params, r, nullptr)) continue;
    if (f->residualDim() == 2) {
      edge_r->push_back(std::hypot(r[0], r[1]));
    } else {
      plane_r->push_back(r[0]);
    }
  }
}

}  // namespace

RegistrationResult registerScanToMap(const LocalMap& map, const std::vector<Eigen::Vector3d>& edges_l,
                                     const std::vector<Eigen::Vector3d>& planes_l,
                                     const Eigen::Isometry3d& T_w_b_guess, const Eigen::Isometry3d& T_b_l,
                                     const RegistrationConfig& config) {
  validate(config);
  RegistrationResult result;
  result.T_w_b = T_w_b_guess;
  Values values;
  values.insertPose(kPoseKey, T_w_b_guess);

  SolverOptions options;
  // One 6-DoF block: a dense QR of the (N x 6) Jacobian is the cheapest exact solver.
  options.linear_solver = LinearSolver::DenseQR;
  options.max_iterations = config.solver_iterations;
  options.threads = config.threads;

  std::vector<FactorPtr> factors;
  for (int outer = 0; outer < config.max_outer_iterations; ++outer) {
    const Eigen::Isometry3d T_before = values.pose(kPoseKey);
    const Correspondences c =
        findCorrespondences(map, edges_l, planes_l, T_before, T_b_l, config.correspondence);
    result.last_stats = c.stats;
    result.num_edges = static_cast<int>(c.edges.size());
    result.num_planes = static_cast<int>(c.planes.size());
    const int n = result.num_edges + result.num_planes;
    if (n < config.min_correspondences) {
      result.message = "registration: " + std::to_string(n) + " correspondences in outer iteration " +
                       std::to_string(outer + 1) + ", fewer than min_correspondences = " +
                       std::to_string(config.min_correspondences) + " (" + c.stats.summary() + ")";
      result.T_w_b = T_before;
      result.outer_iterations = outer + 1;
      return result;
    }
    factors = makeLidarFactors(c, kPoseKey, T_b_l, config.correspondence);
    FactorGraph graph;
    for (const FactorPtr& f : factors) graph.add(f);
    const SolveSummary summary = graph.solve(values, options);
    if (outer == 0) result.initial_cost = summary.initial_cost;
    result.final_cost = summary.final_cost;
    result.solver_iterations += summary.iterations;
    result.outer_iterations = outer + 1;
    if (!summary.usable) {
      result.message = "registration: solve not usable in outer iteration " + std::to_string(outer + 1) + ": " +
                       summary.termination;
      result.T_w_b = T_before;
      return result;
    }
    const Eigen::Isometry3d T_after = values.pose(kPoseKey);
    const Eigen::Isometry3d delta = T_before.inverse() * T_after;
    const double dt = delta.translation().norm();
    const double dr = Eigen::AngleAxisd(delta.rotation()).angle();
    if (dt < config.converged_translation_m && dr < config.converged_rotation_rad) {
      result.converged = true;
      break;
    }
  }
  result.ok = true;
  result.T_w_b = values.pose(kPoseKey);

  std::vector<double> edge_r, plane_r;
  residualsAt(factors, values, &edge_r, &plane_r);
  result.edge_residuals = residualStats(std::move(edge_r));
  result.plane_residuals = residualStats(std::move(plane_r));
  const KeyOrdering ordering = makeOrdering({kPoseKey}, values);
  result.information = linearize(factors, values, ordering).H;
  return result;
}

RegistrationResult registerScanToScan(const std::vector<Eigen::Vector3d>& target_edges,
                                      const std::vector<Eigen::Vector3d>& target_planes,
                                      const std::vector<Eigen::Vector3d>& source_edges,
                                      const std::vector<Eigen::Vector3d>& source_planes,
                                      const Eigen::Isometry3d& T_target_source_guess, const RegistrationConfig& config,
                                      const LocalMapConfig& map_config) {
  LocalMap map(map_config);
  map.insertKeyframe(0, target_edges, target_planes);
  return registerScanToMap(map, source_edges, source_planes, T_target_source_guess, Eigen::Isometry3d::Identity(),
                           config);
}

}  // namespace raillomer::lidar
