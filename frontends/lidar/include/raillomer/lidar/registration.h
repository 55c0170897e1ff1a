#pragma once
// Scan registration with the LiDAR edge and plane factors (paper IV-B, eq. 10-12): scan-to-map
// against a LocalMap, and scan-to-scan (a map of one scan).
//
// Outer loop (ICP-style): find correspondences at the current pose (correspondence.h), build
// the edge/plane factors on one pose block x0 = T_w_b (extrinsic T_b_l fixed), solve (a dense
// 6-DoF Levenberg-Marquardt, or Ceres through raillomer::FactorGraph; robust kernel from the
// config), and repeat with the new
// pose until the pose update of an outer iteration is below the convergence thresholds or the
// iteration cap is reached. Correspondences are re-found every outer iteration because the
// nearest neighbours depend on the pose.
//
// The result carries the pose, iteration counts, residual statistics at the solution and the
// 6x6 information matrix of the pose (whitened, robust-weighted J^T J over the tangent
// [dp, dtheta], right perturbation, at the final correspondences), so that a degeneracy check
// can look at its eigenvalues.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/lidar/correspondence.h"
#include "raillomer/lidar/local_map.h"

namespace raillomer::lidar {

struct RegistrationConfig {
  CorrespondenceConfig correspondence;
  // Outer iterations (re-association + solve), count. Each re-association can move a
  // neighbourhood by one map spacing; from a guess within ~1 m / a few degrees (a constant-
  // velocity or odometer prediction) LOAM-style registration settles within 5-10 rounds.
  int max_outer_iterations = 15;
  // Levenberg-Marquardt iterations per outer iteration, count. The correspondences are
  // approximate until the last rounds, so solving each round to full precision is wasted work.
  int solver_iterations = 6;
  // Convergence: pose change of one outer iteration below both, m and rad. 1 mm and 0.001 deg
  // (1.7e-5 rad) are well below the 2 cm range noise; rotation at 50 m lever: 0.9 mm.
  double converged_translation_m = 1e-3;
  double converged_rotation_rad = 1.7e-5;
  // Fewest accepted correspondences for a solve, count. A pose has 6 DoF and each
  // correspondence constrains 1-2 of them; fewer than this means the map and the scan do not
  // overlap (or the guess is far off): registration fails rather than return a guess.
  int min_correspondences = 30;
  // Ceres threads per solve.
  int threads = 1;
  // Solver of each outer iteration's pose problem: "dense_lm" (Levenberg-Marquardt on the 6x6
  // normal equations from raillomer::linearize, the same cost, robust correction and manifold
  // as the Ceres path, ~10 us per iteration) or "ceres" (FactorGraph::solve, DenseQR: a Ceres
  // problem built per outer iteration, ~0.3 ms for 300 correspondences). Both stop after
  // solver_iterations steps or a relative cost decrease below 1e-6 (Ceres' function tolerance).
  std::string solver = "dense_lm";
};

// Throws ConfigError (file "RegistrationConfig") naming the field.
void validate(const RegistrationConfig& config);

struct ResidualStats {
  int count = 0;
  double rms_m = 0.0;         // unwhitened residual norm (edge: distance to the line; plane: |signed distance|)
  double median_abs_m = 0.0;
  double max_abs_m = 0.0;
};

struct RegistrationResult {
  bool ok = false;              // enough correspondences in every round and every solve usable
  bool converged = false;       // the last outer update was below the thresholds
  std::string message;          // why it failed (empty when ok)
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();  // estimate (guess when it failed early)
  int outer_iterations = 0;
  int solver_iterations = 0;    // total over the outer iterations
  int num_edges = 0;            // correspondences in the last round
  int num_planes = 0;
  int num_lines = 0;            // matches of the LineMapTerm in the last round
  ResidualStats edge_residuals;   // at the final pose, last correspondences
  ResidualStats plane_residuals;
  double initial_cost = 0.0;      // first round's cost at the guess (1/2 sum rho)
  double final_cost = 0.0;        // last round's cost at the estimate
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();  // [dp, dtheta]
  CorrespondenceStats last_stats;
};

// A second set of line features matched against a map of their own (e.g. the rail heads: in the
// general map their nearest neighbours mix with the sleeper and ballast edges around them, and
// the line fit fails). Its points are queried as edges of `map` only; the resulting point-to-line
// factors join the main map's in the same solve. `search`: an optional neighbour cache for it.
struct LineMapTerm {
  const LocalMap* map = nullptr;
  const std::vector<Eigen::Vector3d>* points_l = nullptr;
  CorrespondenceSearch* search = nullptr;
  // Only the height of the points over their lines (verticalPlanesOfLines with up_w): for lines
  // whose sideways position depends on the viewpoint (a rail head seen at grazing incidence).
  bool vertical_only = false;
  Eigen::Vector3d up_w = Eigen::Vector3d::UnitZ();
};

// The term's matches at T_w_b: its points queried as edges of its map, as edge
// correspondences, or with vertical_only as the planes of verticalPlanesOfLines. `search`: the
// neighbour cache to use (the term's own when null and the term has one). `pool`: as in
// findCorrespondences.
Correspondences lineCorrespondences(const LineMapTerm& lines, const Eigen::Isometry3d& T_w_b,
                                    const Eigen::Isometry3d& T_b_l, const CorrespondenceConfig& config,
                                    CorrespondenceSearch* search = nullptr, ThreadPool* pool = nullptr);

// Registers scan features (in L) to the map, from the guess T_w_b; T_b_l is the LiDAR extrinsic
// (identity for a LiDAR-only problem where B = L).
// `search` (optional): the neighbour cache of the outer iterations (see CorrespondenceSearch);
// pass one to reuse it in a findCorrespondences call on the same map and features afterwards.
// `lines` (optional): the extra line term above; its matches are counted in num_lines (not in
// num_edges) and count towards min_correspondences.
// `pool` (optional): the correspondence searches run on its threads (findCorrespondences; the
// same result).
RegistrationResult registerScanToMap(const LocalMap& map, const std::vector<Eigen::Vector3d>& edges_l,
                                     const std::vector<Eigen::Vector3d>& planes_l,
                                     const Eigen::Isometry3d& T_w_b_guess, const Eigen::Isometry3d& T_b_l,
                                     const RegistrationConfig& config, CorrespondenceSearch* search = nullptr,
                                     const LineMapTerm* lines = nullptr, ThreadPool* pool = nullptr);

// Scan-to-scan: the target scan's features (in its own LiDAR frame, which plays W) form a map
// of one scan; returns T_target_source in result.T_w_b (B = L).
RegistrationResult registerScanToScan(const std::vector<Eigen::Vector3d>& target_edges,
                                      const std::vector<Eigen::Vector3d>& target_planes,
                                      const std::vector<Eigen::Vector3d>& source_edges,
                                      const std::vector<Eigen::Vector3d>& source_planes,
                                      const Eigen::Isometry3d& T_target_source_guess, const RegistrationConfig& config,
                                      const LocalMapConfig& map_config = LocalMapConfig());

// Residual statistics of a set of values (absolute values taken).
ResidualStats residualStats(std::vector<double> abs_residuals_m);

}  // namespace raillomer::lidar
