#pragma once
// Degeneracy of a LiDAR scan registration (issue 7; Zhang, Kaess, Singh, "On degeneracy of
// optimization-based state estimation problems", ICRA 2016).
//
// The LiDAR factors of one scan (eq. 10-11) constrain its pose T_w_b through their Jacobians J
// w.r.t. the pose tangent [dp (m, in W), dtheta (rad, right perturbation)]. The information
// H = sum J^T J (whitened J) has eigenvalues lambda_1 <= ... <= lambda_6: a direction whose
// eigenvalue is small is one the LiDAR cannot constrain. In a tunnel with smooth walls this is
// translation along the track: every wall normal is orthogonal to the axis. The report lists
// eigenvalues and eigenvectors, flags the directions below config.min_eigenvalue, and gives
//  - the projection P onto the well-constrained subspace (Zhang's solution remapping: apply
//    dx_remapped = P dx to a Gauss-Newton update, so the LiDAR moves the pose only where it
//    can), and
//  - the degenerate directions, so the pipeline can lean on the odometer along them.
//
// Units and threshold: translation and rotation rows of H differ (1/m^2 vs m^2/rad^2 via the
// lever arms of the points), so eigenvalues of the raw H compare apples and oranges. With
// rotation_length_scale_m = l the analysis uses the tangent [dp, l dtheta] (metres both), i.e.
// H_s = S H S, S = diag(1,1,1, 1/l,1/l,1/l). An absolute eigenvalue threshold (Zhang et al.
// used 100 on LOAM's unwhitened rows) depends on the feature count, the whitening and the
// scene, so the default test is relative: nu_i = lambda_i / trace(H_tt), H_tt the translation
// block. For point-to-plane rows trace(H_tt) = sum of the row weights, so nu_i is the share of
// the scan's (weighted) features whose normals face direction i (cos^2-weighted): 1/3 for a
// perfect cube, 0 along a tunnel's axis. It is invariant to the count and to whitening.
// Eigenvectors are reported back in the pose tangent [dp, dtheta] (normalized).
#include <array>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/graph/key.h"

namespace raillomer {
class Factor;
class Values;
}  // namespace raillomer

namespace raillomer::lidar {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct DegeneracyConfig {
  // nu_i below this flags direction i. 0.01: fewer than 1 % of the features' information faces
  // it. Synthetic scans (tests): a box room seen by an 81.7 x 25.1 deg Livox has its weakest
  // direction (vertical: only the FoV's top and bottom rows hit floor and ceiling) at ~0.025;
  // a smooth tunnel's axis at ~0.001 (not 0: normals fitted to 2 cm-noise points).
  double min_relative_eigenvalue = 0.01;
  // Optional absolute threshold on lambda_i(H_s) (0 = off), in H's own units: with rows
  // whitened by sigma, Zhang's 100 becomes 100 / sigma^2.
  double min_eigenvalue = 0.0;
  // m. l above: 10 m, the typical range of the features in a rail corridor (3-50 m), makes a
  // rotation of 0.1 rad count like a 1 m translation.
  double rotation_length_scale_m = 10.0;

  void validate(const std::string& source = "<lidar degeneracy config>",
                const std::string& key_prefix = "lidar.degeneracy") const;
};

struct DegeneracyReport {
  Vector6d eigenvalues = Vector6d::Zero();    // of H_s, ascending
  Vector6d relative_eigenvalues = Vector6d::Zero();  // nu_i = lambda_i / trace(H_tt)
  Matrix6d eigenvectors = Matrix6d::Zero();   // column i: direction of eigenvalue i, in [dp, dtheta], unit
  std::array<bool, 6> degenerate{};           // nu_i or lambda_i below its threshold
  int num_degenerate = 0;
  Matrix6d projection = Matrix6d::Identity();  // P: pose tangent -> well-constrained part

  bool isDegenerate() const { return num_degenerate > 0; }
  // Columns: the degenerate directions (unit, pose tangent), smallest eigenvalue first.
  Eigen::Matrix<double, 6, Eigen::Dynamic> degenerateDirections() const;
  Vector6d projectUpdate(const Vector6d& dx) const { return projection * dx; }
  // Fraction (0..1) of the unit tangent direction d lying in the degenerate subspace, e.g.
  // d = [track direction in W, 0]: near 1 means "the LiDAR cannot see motion along the track".
  double degenerateFraction(const Vector6d& d) const;
  // Condition number lambda_max / lambda_min (infinite when lambda_min <= 0).
  double conditionNumber() const;
};

DegeneracyReport analyzeDegeneracy(const Matrix6d& information, const DegeneracyConfig& config);

// Rows J (k x 6, pose tangent [dp, dtheta] at a pose with rotation R_w_b) of a linear prior whose
// information J^T J is `share` times what H says about the kept coordinates whatever the others:
// in the tangent x_w = [dp, R_w_b dtheta] (translation and rotation vector in W), H_w
// marginalised (Schur complement) over the coordinates whose keep_w is false. k = the number
// kept (1 to 5; else std::invalid_argument). J is zero along the marginalised coordinates. Its
// rows are sqrt(lambda) u^T over the eigen-directions of the marginal that hold information (so
// a rank-deficient H, e.g. a degenerate scan's, gives fewer rows; the pseudo-inverse stands for
// the inverse where H says nothing about a marginalised coordinate). std::nullopt when the
// marginal holds nothing.
std::optional<Eigen::MatrixXd> marginalRowsW(const Matrix6d& H, const Eigen::Matrix3d& R_w_b,
                                             const std::array<bool, 6>& keep_w, double share);

// The same with the translation in other axes: the tangent x_a = [R_w_a^T dp, R_w_b dtheta],
// R_w_a orthonormal (its columns the axes in W), e.g. the track's forward, left and up axes to
// marginalise over the position along the track alone. marginalRowsW is R_w_a = I. Throws
// std::invalid_argument also when R_w_a is not orthonormal (to 1e-9).
std::optional<Eigen::MatrixXd> marginalRows(const Matrix6d& H, const Eigen::Matrix3d& R_w_a,
                                            const Eigen::Matrix3d& R_w_b, const std::array<bool, 6>& keep_a,
                                            double share);

// u^T H_tt u / trace(H_tt): the share of H's translation information that faces the unit axis u
// (W), in [0, 1]; for point-to-plane rows the cos^2-weighted share of the normals along u. 0 when
// H holds no translation information. Throws std::invalid_argument if u is not a finite non-zero
// vector (it is normalised).
double translationInformationShare(const Matrix6d& H, const Eigen::Vector3d& u_w);

// The horizontal track frame in W of a forward axis forward_w: columns along (its horizontal
// part, normalised), left (along turned 90 deg about W's z), up (W's z). Empty when forward_w has
// no horizontal part (or is not finite).
std::optional<Eigen::Matrix3d> horizontalTrackFrame(const Eigen::Vector3d& forward_w);

// A corridor: H's translation information along the track (the horizontal part of forward_w, W's
// z up) less than `ratio` times that across it (horizontal, left of it), by
// translationInformationShare. Tunnel walls give ~0.01 along and ~0.7 across; open country's bed
// faces up, both small. False when forward_w has no horizontal part or ratio <= 0.
bool isCorridor(const Matrix6d& H, const Eigen::Vector3d& forward_w, double ratio);

// Accumulates H = sum J^T J of the 6-DoF pose block.
class PoseInformation {
 public:
  // Whitened Jacobian rows w.r.t. the pose tangent (any number of rows).
  void addJacobian(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 6>>& J);
  // One point-to-plane row of a point p_w on the plane of unit normal n_w, pose T_w_b with
  // p_b the point in B (paper eq. 11 Jacobian: [n^T, -n^T R_w_b [p_b]x]), weight 1/sigma^2.
  void addPlanePoint(const Eigen::Vector3d& n_w, const Eigen::Matrix3d& R_w_b, const Eigen::Vector3d& p_b,
                     double weight = 1.0);
  // Evaluates f at `parameters` (whitened, no robust kernel) and adds the rows of block
  // `block`; false if it cannot evaluate or the block's tangent is not 6-D.
  bool addFactor(const Factor& f, const double* const* parameters, int block);
  // Every factor involving `pose`, evaluated at `values`; returns how many were added.
  std::size_t addFactors(const std::vector<std::shared_ptr<Factor>>& factors, Key pose, const Values& values);

  const Matrix6d& matrix() const { return H_; }
  std::size_t rows() const { return rows_; }

 private:
  Matrix6d H_ = Matrix6d::Zero();
  std::size_t rows_ = 0;
};

}  // namespace raillomer::lidar
