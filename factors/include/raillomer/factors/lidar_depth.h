#pragma once
// LiDAR depth of a visual point measured in a LATER camera frame j than its anchor frame a
// (paper Sec. IV-C, "associate relative depth information to extracted feature points", after
// Huang et al. [17]). With a non-repetitive scan pattern (Livox) a feature's pixel is often hit
// by LiDAR points only some frames after the feature was first seen, so its depth d_j [m] is
// known in camera j, not in the anchor camera: DepthPriorFactor (a prior on rho, anchor frame
// only) cannot use it. This factor ties d_j to the same landmark parameterization as
// VisualPointFactor (visual_point.h): anchor bearing u_a = [x_a, y_a, 1] on the normalized
// plane, inverse z-depth rho in the anchor camera, p_ca = u_a / rho.
//
// Blocks: anchor pose x_a = T_w_ba, pose x_j = T_w_bj, inverse depth rho (vector1) and,
// optionally, the camera extrinsic T_b_c as its own pose block (else a fixed member), exactly
// as VisualPointFactor.
//
// Residual (1-D, inverse depth, units 1/m), with h = rho p_cj computed as in VisualPointFactor:
//     g_ba = R_b_c u_a + rho t_b_c,  g_w = R_w_a g_ba + rho (p_w_a - p_w_j),
//     g_bj = R_w_j^T g_w,            h = R_c_b (g_bj - rho t_b_c)
//     r    = rho / h_z - 1 / d_j                              (= 1/z_j - 1/d_j)
// Why inverse depth and not depth (z_j - d_j): (1) it matches the state rho and DepthPriorFactor
// (same units, same noise mapping, and with j = a it is exactly DepthPriorFactor's rho - 1/d);
// (2) it stays smooth at rho = 0 (a point at infinity has 1/z_j = 0) whereas z_j = h_z / rho is
// singular there; (3) a LiDAR depth error grows with range, and in inverse depth a far point
// pulls least. The depth sigma sigma_d [m] maps to first order to sigma = sigma_d / d_j^2 [1/m]:
// use DepthPriorFactor::inverseDepthNoise(d_j, sigma_d).
//
// Jacobians (right perturbation, tangent [dp, dtheta] as VisualPointFactor). With e = dr/dh =
// [0, 0, -rho / h_z^2] and the dh/d(.) of VisualPointFactor:
//     dr/ddp_a     =  rho e R_c_b R_w_j^T
//     dr/ddtheta_a = -e R_c_b R_w_j^T R_w_a [g_ba]x
//     dr/ddp_j     = -rho e R_c_b R_w_j^T
//     dr/ddtheta_j =  e R_c_b [g_bj]x
//     dr/drho      =  1 / h_z + e R_c_b (R_w_j^T (R_w_a t_b_c + p_w_a - p_w_j) - t_b_c)
//     extrinsic:  dr/ddp_bc = rho e R_c_b (R_w_j^T R_w_a - I)
//                 dr/ddtheta_bc = e ([h]x - R_c_b R_w_j^T R_w_a R_b_c [u_a]x)
//
// Degenerate cases, as VisualPointFactor:
//  - anchor == frame j, or any repeated key: the constructor throws std::invalid_argument (for a
//    depth in the anchor frame use DepthPriorFactor).
//  - the point behind (or beside) camera j, h_z < c |h| with c = min_cos_off_axis: h_z is
//    replaced by c |h| (continuous, piecewise smooth), so the residual stays bounded by about
//    |rho| / (c |h|) ~ 1 / (c |p_cj|); the frontend drops such associations (inFrontOfCamera()).
//  - h = 0 (the point is camera j's centre): returns false.
//
// Departure from the paper: the paper does not write a LiDAR-depth residual; this is the
// cross-frame form of the standard inverse-depth prior.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

struct LidarDepthOptions {
  // Cheirality clamp, as VisualPointOptions::min_cos_off_axis (dimensionless; 1e-3 is ~89.94 deg
  // off the optical axis, beyond any real camera's field of view).
  double min_cos_off_axis = 1e-3;
};

class LidarDepthFactor final : public Factor {
 public:
  // Fixed extrinsic T_b_c. Blocks: [anchor_pose, frame_pose, inverse_depth]. uv_anchor: the
  // feature in the anchor image (normalized plane); depth_m: its LiDAR z-depth in camera j.
  // Throws std::invalid_argument unless depth_m is finite and > 0 and the inputs are finite.
  LidarDepthFactor(Key anchor_pose, Key frame_pose, Key inverse_depth, const Eigen::Vector2d& uv_anchor,
                   double depth_m, const Eigen::Isometry3d& T_b_c, NoiseModelPtr noise,
                   RobustKernelPtr robust = nullptr, const LidarDepthOptions& options = {});
  // Estimated extrinsic: a pose block T_b_c. Blocks: [anchor_pose, frame_pose, inverse_depth,
  // extrinsic].
  LidarDepthFactor(Key anchor_pose, Key frame_pose, Key inverse_depth, Key extrinsic, const Eigen::Vector2d& uv_anchor,
                   double depth_m, NoiseModelPtr noise, RobustKernelPtr robust = nullptr,
                   const LidarDepthOptions& options = {});

  std::string name() const override { return "lidar_depth"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  // True when the point is in front of camera j (h_z > 0) with rho > 0 at the given blocks.
  bool inFrontOfCamera(const double* const* parameters) const;

  bool estimatesExtrinsic() const { return estimate_extrinsic_; }
  const Eigen::Vector3d& anchorPoint() const { return u_a_; }  // [x_a, y_a, 1]
  double depth() const { return depth_m_; }
  const Eigen::Isometry3d& extrinsic() const { return T_b_c_; }  // used when not estimated

 private:
  Eigen::Vector3d u_a_;
  double depth_m_;
  double inv_depth_;
  Eigen::Isometry3d T_b_c_ = Eigen::Isometry3d::Identity();
  bool estimate_extrinsic_ = false;
  LidarDepthOptions options_;
};

}  // namespace raillomer::factors
