#pragma once
// Visual point reprojection with inverse depth anchored in the first observing keyframe
// (paper eq. 4, term r_M; the paper gives no formula of its own, this is the VINS-Mono form).
// Blocks: anchor pose x_a = T_w_ba, observing pose x_j = T_w_bj, inverse depth rho (vector1)
// and, optionally, the camera extrinsic T_b_c as its own pose block (else a fixed member).
//
// Measurements, both on the NORMALIZED image plane of the undistorted camera (C: x right,
// y down, z forward): u_a = [x_a, y_a, 1] in the anchor image and z_j = [x_j, y_j] in image j.
// rho is the inverse of the point's z-depth in the anchor camera: p_ca = u_a / rho [m].
//
// Why the normalized plane and not pixels: the factor then needs no intrinsics or distortion
// model (the frontend undistorts once, where the camera model lives), and for a pinhole camera
// the two differ only by the constant scaling diag(fx, fy): use sigma = sigma_px / f, or a
// diagonal noise model [sigma_px/fx, sigma_px/fy] for anisotropic pixels. z-depth (not range)
// because LiDAR depth association projects LiDAR points into the image and reads their z, so
// DepthPriorFactor's 1/depth is the same quantity as this rho.
//
// Residual (2-D, normalized plane units). Written homogeneously, h = rho p_cj, so that it is
// smooth through rho = 0 (a point at infinity) and needs no 1/rho:
//     g_ba = R_b_c u_a + rho t_b_c                         (= rho p_ba)
//     g_w  = R_w_a g_ba + rho (p_w_a - p_w_j)              (= rho (p_w - p_w_j))
//     g_bj = R_w_j^T g_w                                    (= rho p_bj)
//     h    = R_c_b (g_bj - rho t_b_c)                       (= rho p_cj)
//     r    = pi(h) - z_j,   pi(h) = [h_x, h_y] / h_z
// Jacobians (right perturbation R (+) d = R Exp(d), additive position; tangent [dp, dtheta]),
// with D = dpi/dh = [1/h_z, 0, -h_x/h_z^2; 0, 1/h_z, -h_y/h_z^2] and A = D R_c_b R_w_j^T:
//     dr/ddp_a     =  rho A
//     dr/ddtheta_a = -A R_w_a [g_ba]x                (R_w_a Exp(d) g ~= R_w_a g - R_w_a [g]x d)
//     dr/ddp_j     = -rho A
//     dr/ddtheta_j =  D R_c_b [g_bj]x                ((R Exp(d))^T v ~= R^T v + [R^T v]x d)
//     dr/drho      =  D R_c_b (R_w_j^T (R_w_a t_b_c + p_w_a - p_w_j) - t_b_c)
//     extrinsic:  dr/ddp_bc = rho D R_c_b (R_w_j^T R_w_a - I)
//                 dr/ddtheta_bc = D ([h]x - R_c_b R_w_j^T R_w_a R_b_c [u_a]x)
//                 (R_c_b appears outside, giving [h]x, and inside g_ba, giving the second term)
//
// Degenerate cases:
//  - anchor == observer: the residual would not depend on rho; the constructor throws
//    std::invalid_argument (so does any repeated key among the blocks).
//  - points behind (or beside) the observing camera, h_z < c |h| with c = min_cos_off_axis:
//    evaluate still returns true with a finite residual and Jacobians, computed with h_z
//    replaced by c |h| (a continuous, piecewise-smooth clamp: the residual is bounded by about
//    |h_xy| / (c |h|) <= 1/c). This keeps the solver running; it does NOT make a behind-camera
//    point a good fit (though a point right behind the camera, h_xy ~ 0, observed near the
//    image centre gives a small residual), so the frontend must drop observations for which
//    inFrontOfObserver() is false after a solve (and use a robust kernel), as VINS-Mono drops
//    features with negative estimated depth.
//  - rho < 0 is no physical point (it lies on the backward extension of the anchor ray); the
//    h-form continues smoothly through rho = 0 (pi(rho p) = pi(p) for rho != 0), the clamp
//    applies whenever h_z < c |h|, and inFrontOfObserver() reports false, so frontends drop it.
//  - h = 0 (the point is the observer's camera centre): projection undefined, returns false.
//
// Departure from the paper: none in the residual; the homogeneous form and the cheirality
// clamp are additions for robustness.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

struct VisualPointOptions {
  // Cheirality clamp: observations whose ray makes a cosine below this with the optical axis
  // of camera j (behind it, or more than ~89.94 deg off-axis for 1e-3) are projected with
  // h_z = c |h|. Dimensionless. 1e-3: no real camera's field of view reaches that far, so a
  // valid observation is never clamped, while the residual stays below ~1/c = 1e3.
  double min_cos_off_axis = 1e-3;
};

class VisualPointFactor final : public Factor {
 public:
  // Fixed extrinsic T_b_c. Blocks: [anchor_pose, observer_pose, inverse_depth].
  VisualPointFactor(Key anchor_pose, Key observer_pose, Key inverse_depth, const Eigen::Vector2d& uv_anchor,
                    const Eigen::Vector2d& uv_observer, const Eigen::Isometry3d& T_b_c, NoiseModelPtr noise,
                    RobustKernelPtr robust = nullptr, const VisualPointOptions& options = {});
  // Estimated extrinsic: a pose block T_b_c [p_b_c, q_b_c]. Blocks: [anchor_pose, observer_pose,
  // inverse_depth, extrinsic].
  VisualPointFactor(Key anchor_pose, Key observer_pose, Key inverse_depth, Key extrinsic,
                    const Eigen::Vector2d& uv_anchor, const Eigen::Vector2d& uv_observer, NoiseModelPtr noise,
                    RobustKernelPtr robust = nullptr, const VisualPointOptions& options = {});

  std::string name() const override { return "visual_point"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  // h = rho p_cj at the given blocks (same layout as evaluate); the point is in front of camera
  // j when h_z > 0 and rho > 0. Frontends use it to drop behind-camera observations.
  Eigen::Vector3d homogeneousPointInObserver(const double* const* parameters) const;
  bool inFrontOfObserver(const double* const* parameters) const;

  bool estimatesExtrinsic() const { return estimate_extrinsic_; }
  const Eigen::Vector3d& anchorPoint() const { return u_a_; }  // [x_a, y_a, 1]
  const Eigen::Vector2d& observation() const { return z_j_; }
  const Eigen::Isometry3d& extrinsic() const { return T_b_c_; }  // used when not estimated

 private:
  Eigen::Vector3d u_a_;
  Eigen::Vector2d z_j_;
  Eigen::Isometry3d T_b_c_ = Eigen::Isometry3d::Identity();
  bool estimate_extrinsic_ = false;
  VisualPointOptions options_;
};

}  // namespace raillomer::factors
