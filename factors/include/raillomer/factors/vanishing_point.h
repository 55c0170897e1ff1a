#pragma once
// Vanishing-point factor (paper eq. 17, term r_V): a vanishing-direction landmark n_w (unit
// vector on S^2, UnitVectorManifold) seen in camera j as the detected unit direction n_c
// (n_c = normalize(K^-1 v) for the vanishing point v, in C: x right, y down, z forward).
// Blocks: pose x_j = T_w_b, direction landmark n_w and, optionally, the extrinsic T_b_c as a
// pose block (else a fixed member). The residual constrains rotation only.
//
// Residual (2-D, dimensionless):
//     y   = R_c_w n_w = R_c_b R_w_b^T n_w
//     s   = +1 if n_c . y >= 0 else -1          (sign of the vanishing direction, see below)
//     r   = s B(n_c)^T (n_c x y)
// B(n_c) is UnitVectorManifold::tangentBasis(n_c) (3x2), fixed at construction. n_c x y is
// orthogonal to n_c, so projecting it on B(n_c) keeps all of eq. 17 and drops the always-zero
// component that makes the 3-D form rank-deficient. No acos of a dot product: r is smooth at
// zero error, where the acos form has an infinite derivative.
//
// Sign ambiguity: n and -n are the same vanishing point. The residual is made sign-invariant
// by s: r(-n_w) = r(n_w) exactly, and a flipped detection -n_c gives the same |r| (hence the
// same cost; B(-n_c) spans the same tangent plane as B(n_c), in other axes). s switches only
// where n_c . y = 0 (directions 90 deg apart), the maximum of the cost sin^2; both sides give
// |r| = 1, so the cost stays continuous (and smooth) there and the switch is never met from a
// start within 90 deg of the truth. |r| is the sine of the angle between the two LINES (at
// most 90 deg). This was preferred to flipping n_c at construction, which needs the
// landmark's value when the factor is built and breaks if the landmark later flips.
//
// Jacobians (right perturbation; pose tangent [dp, dtheta]; S^2 tangent n (+) d = Exp_n(B(n) d)),
// with P = s B(n_c)^T [n_c]x (2x3, fixed up to s):
//     dr/ddp      = 0
//     dr/ddtheta  = P R_c_b [y_b]x,  y_b = R_w_b^T n_w       ((R Exp(d))^T v ~= R^T v + [R^T v]x d)
//     dr/ddn      = P R_c_w B(n_w)                             (d Exp_n(B d)/dd at 0 = B(n))
//     extrinsic:  dr/ddp_bc = 0,  dr/ddtheta_bc = P [y]x        (R_c_b -> Exp(-d) R_c_b)
//
// Departure from the paper: eq. 17's 3-vector is expressed in 2 tangent coordinates (its rank),
// and made sign-invariant; otherwise the same residual.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class VanishingPointFactor final : public Factor {
 public:
  // n_c: detected direction in camera j, any positive length (normalized here); throws
  // std::invalid_argument if it is not finite or zero.
  // Fixed extrinsic T_b_c. Blocks: [pose, direction].
  VanishingPointFactor(Key pose, Key direction, const Eigen::Vector3d& n_c, const Eigen::Isometry3d& T_b_c,
                       NoiseModelPtr noise, RobustKernelPtr robust = nullptr);
  // Estimated extrinsic pose block T_b_c. Blocks: [pose, direction, extrinsic].
  VanishingPointFactor(Key pose, Key direction, Key extrinsic, const Eigen::Vector3d& n_c, NoiseModelPtr noise,
                       RobustKernelPtr robust = nullptr);

  std::string name() const override { return "vanishing_point"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  bool estimatesExtrinsic() const { return estimate_extrinsic_; }
  const Eigen::Vector3d& measurement() const { return n_c_; }
  const Eigen::Isometry3d& extrinsic() const { return T_b_c_; }
  // B(n_c)^T [n_c]x, the fixed 2x3 map from y to the residual (before the sign s).
  const Eigen::Matrix<double, 2, 3>& residualMap() const { return P_; }

 private:
  Eigen::Vector3d n_c_;
  Eigen::Matrix<double, 2, 3> P_;
  Eigen::Isometry3d T_b_c_ = Eigen::Isometry3d::Identity();
  bool estimate_extrinsic_ = false;
};

}  // namespace raillomer::factors
