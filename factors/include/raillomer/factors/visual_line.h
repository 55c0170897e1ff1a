#pragma once
// Line reprojection (paper eq. 16, term r_S): a 3-D line landmark in W in the 4-DoF orthonormal
// representation (LineManifold [qU, phi], graph/manifold.h) observed as a detected image segment
// (LSD) with endpoints s and e. Blocks: pose x_j = T_w_b, line L and, optionally, the camera
// extrinsic T_b_c as a pose block (else a fixed member).
//
// Geometry (Plücker moment m = p x d, direction d, lineToPlucker):
//     m_w = cos(phi) u1,  d_w = sin(phi) u2           (u_k = U e_k)
//     m_b = R_w_b^T (m_w - p_w_b x d_w),  d_b = R_w_b^T d_w          (Plücker into B)
//     m_c = R_c_b (m_b - t_b_c x d_b)                                  (into C; d_c not needed)
//     l   = m_c        image line on the NORMALIZED plane (x^T l = 0 for points x = [u, v, 1])
//     r_k = x_k^T l / sqrt(l1^2 + l2^2),   x_k in {s, e} = [u, v, 1]   (2-D residual)
// r_k is the signed distance of endpoint k from the projected line, in normalized-plane units
// (sigma = sigma_px / f). It is invariant to the scale of l, and flips sign with (m, d) ->
// (-m, -d) (the same line), which leaves the cost unchanged.
//
// Jacobians (GTSAM-style chain; right perturbation, pose tangent [dp, dtheta], line tangent
// [dtheta_U, dphi] with U (+) d = U Exp(d), phi + dphi):
//  residual wrt l:   dr_k/dl = x_k^T / n - (x_k^T l) / n^3 [l1, l2, 0],  n = sqrt(l1^2 + l2^2)
//  pose:   m_b wrt dp = R_w_b^T [d_w]x   (-(dp x d) = d x dp);  m_b wrt dtheta = [m_b]x,
//          d_b wrt dtheta = [d_b]x        ((R Exp(d))^T v ~= R^T v + [R^T v]x d)
//          dl/ddp = R_c_b R_w_b^T [d_w]x,   dl/ddtheta = R_c_b ([m_b]x - [t_b_c]x [d_b]x)
//  line:   dm_w/ddtheta_U = -cos(phi) U [e1]x,  dm_w/dphi = -sin(phi) u1
//          dd_w/ddtheta_U = -sin(phi) U [e2]x,  dd_w/dphi =  cos(phi) u2   (U Exp(d) e ~= U e - U [e]x d)
//          dl/dm_w = M1 = R_c_b R_w_b^T,   dl/dd_w = M2 = -R_c_b (R_w_b^T [p_w_b]x + [t_b_c]x R_w_b^T)
//  extrinsic: dl/ddp_bc = R_c_b [d_b]x,   dl/ddtheta_bc = [m_c]x   (R_c_b -> Exp(-d) R_c_b)
//
// Departure from the paper: eq. 16 uses the segment midpoint only (one residual per segment),
// which constrains the line's offset in the image but not its image orientation; both
// endpoints give the full 2-DoF image-line constraint (as in PL-VIO, Structure-PLP-SLAM).
// The segment's length along the line is not constrained (a detected segment is a partial
// view of the infinite line). Degenerate case: l1 = l2 = 0 to round-off (the line lies in the
// camera's focal plane, or passes through the camera centre): no image line exists, evaluate
// returns false. Conditioning: the orthonormal representation is expressed in W, so for a line
// far from W's origin a unit tangent step moves it a lot (phi ~ 1/distance); the Jacobians stay
// exact, but an anchored (keyframe-relative) line parameterization would be better conditioned.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class VisualLineFactor final : public Factor {
 public:
  // Endpoints on the normalized image plane of camera j. Fixed extrinsic T_b_c.
  // Blocks: [pose, line]. Throws std::invalid_argument on non-finite or coincident endpoints.
  VisualLineFactor(Key pose, Key line, const Eigen::Vector2d& start_uv, const Eigen::Vector2d& end_uv,
                   const Eigen::Isometry3d& T_b_c, NoiseModelPtr noise, RobustKernelPtr robust = nullptr);
  // Estimated extrinsic pose block T_b_c. Blocks: [pose, line, extrinsic].
  VisualLineFactor(Key pose, Key line, Key extrinsic, const Eigen::Vector2d& start_uv, const Eigen::Vector2d& end_uv,
                   NoiseModelPtr noise, RobustKernelPtr robust = nullptr);

  std::string name() const override { return "visual_line"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  bool estimatesExtrinsic() const { return estimate_extrinsic_; }
  const Eigen::Vector3d& start() const { return s_; }  // [u, v, 1]
  const Eigen::Vector3d& end() const { return e_; }
  const Eigen::Isometry3d& extrinsic() const { return T_b_c_; }

 private:
  Eigen::Vector3d s_;
  Eigen::Vector3d e_;
  Eigen::Isometry3d T_b_c_ = Eigen::Isometry3d::Identity();
  bool estimate_extrinsic_ = false;
};

}  // namespace raillomer::factors
