#pragma once
// LiDAR point-to-plane factor, paper eq. (11).
//
// A feature point p_l of scan k (LiDAR frame L) matched to a plane of the map, given as unit
// normal n_w and offset d_w in W (n_w . x + d_w = 0, PlaneManifold's convention; fitted to the
// 5 nearest map planar points). The point reaches W through the state pose T_w_b (block x_k)
// and the LiDAR extrinsic T_b_l:
//     p_b = R_b_l p_l + t_b_l,      p_w = R_w_b p_b + p_w_b.
// Two variants (same class, chosen by the constructor):
//     "lidar_plane"           blocks {x_k}          T_b_l fixed (given at construction)
//     "lidar_plane_extrinsic" blocks {x_k, T_b_l}   T_b_l estimated as its own pose block (7/6)
//
// Residual (1-D, metres): the signed distance  r = n_w . p_w + d_w.
// This is eq. (11) with the plane written as (n, d) instead of three points: with
// n = (rho1-rho2)x(rho1-rho3)/|...| and d = -n.rho1, eq. (11) is n.(p_w - rho1) = n.p_w + d.
// It is signed (smooth through zero), so no departure from the paper is needed. The normal is
// normalized at construction (a plane fitted by least squares may not be exactly unit).
//
// Jacobians (right perturbation R (+) d = R Exp(d), tangent [dp, dtheta]):
//     dr/dp_w = n_w^T
//     dp_w/ddp_w_b = I                  dp_w/ddtheta_w_b = -R_w_b [p_b]x
//     dp_w/ddt_b_l = R_w_b              dp_w/ddtheta_b_l = -R_w_b R_b_l [p_l]x
//  => J_x = [n^T, -n^T R_w_b [p_b]x],   J_ext = n^T R_w_b [I, -R_b_l [p_l]x].
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class LidarPlaneFactor final : public Factor {
 public:
  // Extrinsic fixed. Throws std::invalid_argument if |n_w| is zero or not finite.
  LidarPlaneFactor(Key pose, const Eigen::Vector3d& p_l, const Eigen::Vector3d& n_w, double d_w,
                   const Eigen::Isometry3d& T_b_l, NoiseModelPtr noise, RobustKernelPtr robust = nullptr);
  // Extrinsic estimated: block 1 is the pose block T_b_l.
  LidarPlaneFactor(Key pose, Key extrinsic, const Eigen::Vector3d& p_l, const Eigen::Vector3d& n_w, double d_w,
                   NoiseModelPtr noise, RobustKernelPtr robust = nullptr);

  std::string name() const override { return estimates_extrinsic_ ? "lidar_plane_extrinsic" : "lidar_plane"; }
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
  const Eigen::Vector3d& normalW() const { return n_w_; }  // unit
  double offsetW() const { return d_w_; }                  // m, after normalization

 private:
  void init(const Eigen::Vector3d& n_w, double d_w);
  bool estimates_extrinsic_;
  Eigen::Vector3d p_l_;
  Eigen::Vector3d n_w_;
  double d_w_ = 0.0;
  Eigen::Matrix3d R_b_l_;  // fixed extrinsic (variant 1)
  Eigen::Vector3d t_b_l_;
};

}  // namespace raillomer::factors
