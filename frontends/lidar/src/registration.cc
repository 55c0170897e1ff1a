#include "raillomer/lidar/registration.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "raillomer/factors/lidar_edge.h"
#include "raillomer/factors/lidar_plane.h"
#include "raillomer/graph/errors.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/linearization.h"
#include "raillomer/graph/robust_kernel.h"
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
  if (c.solver != "dense_lm" && c.solver != "ceres") {
    throw ConfigError("RegistrationConfig", 0, "solver", "one of dense_lm, ceres", c.solver);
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

// Normal equations of the factors on the one pose block kPoseKey (6-D tangent): whitened
// residuals and Jacobians, Triggs' robust correction (as raillomer::linearize and Ceres), summed
// into fixed-size H = J^T J, g = J^T r and cost = 1/2 sum rho. False if a factor cannot be
// evaluated or a value is not finite.
struct PoseSystem {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  double cost = 0.0;
};
constexpr int kMaxResidualDim = 3;  // edge 2, plane 1

bool poseSystem(const std::vector<FactorPtr>& factors, const double* x, PoseSystem* sys) {
  *sys = PoseSystem();
  const double* params[1] = {x};
  double r[kMaxResidualDim];
  double J[kMaxResidualDim * 6];
  double* jac[1] = {J};
  for (const FactorPtr& f : factors) {
    const int nr = f->residualDim();
    if (nr > kMaxResidualDim || f->numBlocks() != 1 || f->tangentDim(0) != 6) return false;
    if (!f->evaluateWhitened(params, r, jac)) return false;
    if (f->robust()) {
      const RobustKernel::Correction c = f->robust()->correction(r, nr);
      c.applyJacobian(r, nr, J, 6);
      c.applyResidual(r, nr);
      sys->cost += 0.5 * c.rho;
    } else {
      for (int i = 0; i < nr; ++i) sys->cost += 0.5 * r[i] * r[i];
    }
    for (int i = 0; i < nr; ++i) {
      const Eigen::Map<const Eigen::Matrix<double, 6, 1>> j(J + 6 * i);
      sys->H.selfadjointView<Eigen::Lower>().rankUpdate(j);
      sys->g += r[i] * j;
    }
  }
  sys->H.triangularView<Eigen::StrictlyUpper>() = sys->H.transpose();
  return std::isfinite(sys->cost) && sys->H.allFinite() && sys->g.allFinite();
}

// Levenberg-Marquardt on the one pose block kPoseKey: the normal equations above, the step
// solved with Marquardt's diagonal damping, the update through the block's manifold, and Ceres'
// trust-region rules (initial radius 1e4, radius / max(1/3, 1 - (2 rho - 1)^3) after a step with
// gain ratio rho > 1e-3, radius / v and v *= 2 after a rejected one). Stops, as Ceres' trust
// region minimizer, after max_iterations steps (accepted or not), or without taking the step
// when it is below the parameter tolerance or changes the cost by less than the function
// tolerance (relative; both at SolverOptions' defaults).
SolveSummary solvePoseLm(const std::vector<FactorPtr>& factors, Values& values, int max_iterations) {
  constexpr double kInitialRadius = 1e4;         // Ceres' default initial_trust_region_radius
  constexpr double kMinRelativeDecrease = 1e-3;  // Ceres' min_relative_decrease
  constexpr double kFunctionTolerance = 1e-6;    // Ceres' default function_tolerance
  constexpr double kParameterTolerance = 1e-8;   // Ceres' default parameter_tolerance
  constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;  // Ceres' min/max_lm_diagonal
  const ManifoldPtr& manifold = values.manifold(kPoseKey);
  const int ambient = manifold->AmbientSize();
  SolveSummary s;
  if (manifold->TangentSize() != 6) throw std::logic_error("registration: the pose block must have a 6-D tangent");
  double* x = values.data(kPoseKey);
  PoseSystem sys, trial;
  s.usable = poseSystem(factors, x, &sys);
  s.initial_cost = sys.cost;
  s.final_cost = sys.cost;
  if (!s.usable) {
    s.termination = "non-finite cost or Jacobian at the initial pose";
    return s;
  }
  double radius = kInitialRadius, v = 2.0;
  Eigen::VectorXd x0(ambient), x1(ambient);
  for (int it = 0; it < max_iterations; ++it) {
    ++s.iterations;
    Eigen::Matrix<double, 6, 6> A = sys.H;
    A.diagonal() += sys.H.diagonal().cwiseMax(kMinDiagonal).cwiseMin(kMaxDiagonal) / radius;
    const Eigen::Matrix<double, 6, 1> delta = A.ldlt().solve(-sys.g);
    bool accepted = false;
    double rho = -1.0;
    if (delta.allFinite()) {
      x0 = Eigen::Map<const Eigen::VectorXd>(x, ambient);
      // Ceres' parameter tolerance: a step below 1e-8 (|x| + 1e-8) ends the solve, not taken.
      if (delta.norm() <= kParameterTolerance * (x0.norm() + kParameterTolerance)) {
        s.converged = true;
        s.termination = "parameter tolerance reached";
        --s.iterations;  // as Ceres, the step not taken is not an iteration
        break;
      }
      manifold->Plus(x0.data(), delta.data(), x1.data());
      Eigen::Map<Eigen::VectorXd>(x, ambient) = x1;
      const double model_decrease = -(sys.g.dot(delta) + 0.5 * delta.dot(sys.H * delta));
      const bool evaluated = poseSystem(factors, x, &trial);
      // Ceres' function tolerance: a cost change (either sign) below 1e-6 of the cost ends the
      // solve before the step is taken.
      if (evaluated && std::abs(sys.cost - trial.cost) <= kFunctionTolerance * sys.cost) {
        Eigen::Map<Eigen::VectorXd>(x, ambient) = x0;
        s.converged = true;
        s.termination = "function tolerance reached";
        --s.iterations;
        break;
      }
      if (evaluated && model_decrease > 0.0) rho = (sys.cost - trial.cost) / model_decrease;
      accepted = rho > kMinRelativeDecrease;
      if (!accepted) Eigen::Map<Eigen::VectorXd>(x, ambient) = x0;  // back to the last pose
    }
    if (!accepted) {
      radius /= v;
      v *= 2.0;
      continue;
    }
    sys = trial;
    s.final_cost = sys.cost;
    radius /= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
    v = 2.0;
  }
  if (s.termination.empty()) s.termination = "iteration cap reached";
  s.residual_blocks = static_cast<int>(factors.size());
  s.parameter_blocks = 1;
  return s;
}

}  // namespace

Correspondences lineCorrespondences(const LineMapTerm& lines, const Eigen::Isometry3d& T_w_b,
                                    const Eigen::Isometry3d& T_b_l, const CorrespondenceConfig& config,
                                    CorrespondenceSearch* search, ThreadPool* pool) {
  if (!lines.map || !lines.points_l)
    throw std::invalid_argument("lidar: a LineMapTerm needs both a map and its points");
  Correspondences c =
      findCorrespondences(*lines.map, *lines.points_l, {}, T_w_b, T_b_l, config, search ? search : lines.search, pool);
  if (lines.vertical_only) {
    c.planes = verticalPlanesOfLines(c.edges, lines.up_w);
    c.edges.clear();
  }
  return c;
}

RegistrationResult registerScanToMap(const LocalMap& map, const std::vector<Eigen::Vector3d>& edges_l,
                                     const std::vector<Eigen::Vector3d>& planes_l,
                                     const Eigen::Isometry3d& T_w_b_guess, const Eigen::Isometry3d& T_b_l,
                                     const RegistrationConfig& config, CorrespondenceSearch* search,
                                     const LineMapTerm* lines, ThreadPool* pool) {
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
  CorrespondenceSearch own_search;  // outer iterations move the pose by mm: most neighbour sets stay
  if (!search) search = &own_search;
  CorrespondenceSearch own_line_search;
  CorrespondenceSearch* line_search = lines && lines->search ? lines->search : &own_line_search;
  for (int outer = 0; outer < config.max_outer_iterations; ++outer) {
    const Eigen::Isometry3d T_before = values.pose(kPoseKey);
    Correspondences c =
        findCorrespondences(map, edges_l, planes_l, T_before, T_b_l, config.correspondence, search, pool);
    result.last_stats = c.stats;
    result.num_edges = static_cast<int>(c.edges.size());
    result.num_planes = static_cast<int>(c.planes.size());
    if (lines) {
      const Correspondences cl =
          lineCorrespondences(*lines, T_before, T_b_l, config.correspondence, line_search, pool);
      result.num_lines = static_cast<int>(cl.edges.size() + cl.planes.size());
      c.edges.insert(c.edges.end(), cl.edges.begin(), cl.edges.end());
      c.planes.insert(c.planes.end(), cl.planes.begin(), cl.planes.end());
    }
    const int n = result.num_edges + result.num_planes + result.num_lines;
    if (n < config.min_correspondences) {
      result.message = "registration: " + std::to_string(n) + " correspondences in outer iteration " +
                       std::to_string(outer + 1) + ", fewer than min_correspondences = " +
                       std::to_string(config.min_correspondences) + " (" + c.stats.summary() + ")";
      result.T_w_b = T_before;
      result.outer_iterations = outer + 1;
      return result;
    }
    factors = makeLidarFactors(c, kPoseKey, T_b_l, config.correspondence);
    SolveSummary summary;
    if (config.solver == "ceres") {
      FactorGraph graph;
      for (const FactorPtr& f : factors) graph.add(f);
      summary = graph.solve(values, options);
    } else {
      summary = solvePoseLm(factors, values, config.solver_iterations);
    }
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
