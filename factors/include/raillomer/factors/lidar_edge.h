#pragma once
// LiDAR point-to-line (edge) factor, paper eq. (10).
//
// A feature point p_l of scan k (LiDAR frame L) matched to a line of the map through the two
// points e1_w, e2_w (W, from the 5 nearest map edge points). The point reaches W through the
// state pose T_w_b (block x_k) and the LiDAR extrinsic T_b_l:
//     p_b = R_b_l p_l + t_b_l,      p_w = R_w_b p_b + p_w_b.
// Two variants (same class, chosen by the constructor):
//     "lidar_edge"           blocks {x_k}          T_b_l fixed (given at construction)
//     "lidar_edge_extrinsic" blocks {x_k, T_b_l}   T_b_l estimated as its own pose block (7/6)
//
// Residual (2-D, metres): the offset of p_w from the line, in the plane orthogonal to it,
//     u = (e1_w - e2_w)/|e1_w - e2_w|,   B = [b1 b2] (3x2) an orthonormal basis of u's
//     orthogonal complement (UnitVectorManifold::tangentBasis(u), fixed at construction),
//     r = B^T (p_w - e1_w).
// |r| = |(p_w - e1) x (p_w - e2)| / |e1 - e2| is exactly the paper's d_eps (eq. 10).
//
// Departure from the paper, and why: eq. (10) uses the distance d_eps itself (1-D). A norm is
// not differentiable where it vanishes, i.e. at the solution, and its gradient direction
// flips there, so Gauss-Newton on d_eps has a Jacobian that is undefined at the optimum and
// rank-1 everywhere. The alternative 3-D cross-product vector (p_w-e1)x(p_w-e2)/|e1-e2| is
// smooth but has a rank-2 Jacobian with one redundant residual (its component along u is
// always zero). The 2-D form is minimal (2 residuals for the 2 DoF a line constrains), linear
// in p_w (so the only non-linearity is the pose), full rank, and its whitened squared norm
// with an isotropic sigma equals (d_eps/sigma)^2, so the cost is eq. (12)'s term unchanged.
//
// Jacobians (right perturbation R (+) d = R Exp(d), tangent [dp, dtheta]):
//     dr/dp_w = B^T (constant, 2x3)
//     dp_w/ddp_w_b = I                  dp_w/ddtheta_w_b = -R_w_b [p_b]x
//     dp_w/ddt_b_l = R_w_b              dp_w/ddtheta_b_l = -R_w_b R_b_l [p_l]x
//  => J_x = B^T [I, -R_w_b [p_b]x],   J_ext = B^T R_w_b [I, -R_b_l [p_l]x].
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class LidarEdgeFactor final : public Factor {
 public:
  // Extrinsic fixed. Throws std::invalid_argument if e1_w and e2_w coincide (|e1-e2| not above
  // min_line_length_m: the line direction is undefined). The default 1e-9 m only guards the
  // division; a frontend rejects short or badly conditioned lines with its own configured
  // threshold before building the factor.
  LidarEdgeFactor(Key pose, const Eigen::Vector3d& p_l, const Eigen::Vector3d& e1_w, const Eigen::Vector3d& e2_w,
                  const Eigen::Isometry3d& T_b_l, NoiseModelPtr noise, RobustKernelPtr robust = nullptr,
                  double min_line_length_m = 1e-9);
  // Extrinsic estimated: block 1 is the pose block T_b_l.
  LidarEdgeFactor(Key pose, Key extrinsic, const Eigen::Vector3d& p_l, const Eigen::Vector3d& e1_w,
                  const Eigen::Vector3d& e2_w, NoiseModelPtr noise, RobustKernelPtr robust = nullptr,
                  double min_line_length_m = 1e-9);

  std::string name() const override { return estimates_extrinsic_ ? "lidar_edge_extrinsic" : "lidar_edge"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  bool estimatesExtrinsic() const { return estimates_extrinsic_; }
  // The fixed T_b_l (variant 1; identity when the extrinsic is estimated).
  Eigen::Isometry3d fixedExtrinsic() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R_b_l_;
    T.translation() = t_b_l_;
    return T;
  }
  const Eigen::Vector3d& pointL() const { return p_l_; }
  const Eigen::Vector3d& lineOriginW() const { return e1_w_; }
  const Eigen::Vector3d& lineDirectionW() const { return u_w_; }
  // B^T: rows span the plane orthogonal to the line (2x3).
  const Eigen::Matrix<double, 2, 3>& orthogonalBasisT() const { return Bt_; }

 private:
  void init(const Eigen::Vector3d& e2_w, double min_line_length_m);
  bool estimates_extrinsic_;
  Eigen::Vector3d p_l_;
  Eigen::Vector3d e1_w_;
  Eigen::Vector3d u_w_;
  Eigen::Matrix<double, 2, 3> Bt_;
  Eigen::Matrix3d R_b_l_;  // fixed extrinsic (variant 1)
  Eigen::Vector3d t_b_l_;
};

}  // namespace raillomer::factors
