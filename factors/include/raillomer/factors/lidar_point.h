#pragma once
// A LiDAR point of scan k taken into W through the state pose and the extrinsic, with its own
// Jacobians (GTSAM-style geometry helper shared by the edge and plane factors, eq. 10-11):
//     p_b = R_b_l p_l + t_b_l,   p_w = R_w_b p_b + p_w_b
//     d p_w / d[dp, dtheta] (pose, right perturbation)      = [I,      -R_w_b [p_b]x]
//     d p_w / d[dt, dphi]   (extrinsic T_b_l, same manifold) = [R_w_b,  -R_w_b R_b_l [p_l]x]
// A residual r(p_w) then has Jacobians (dr/dp_w) * these, a chain of fixed-size products.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {

struct LidarPointInWorld {
  Eigen::Vector3d p_w;
  Eigen::Matrix<double, 3, 6> J_pose;       // filled when asked
  Eigen::Matrix<double, 3, 6> J_extrinsic;  // filled when asked and the extrinsic is a block
};

// pose: [p q] of T_w_b. extrinsic: [t q] of T_b_l when it is estimated, else nullptr and the
// fixed R_b_l, t_b_l are used.
inline LidarPointInWorld lidarPointInWorld(const double* pose, const double* extrinsic, const Eigen::Matrix3d& R_b_l_fixed,
                                           const Eigen::Vector3d& t_b_l_fixed, const Eigen::Vector3d& p_l,
                                           bool want_pose_jacobian, bool want_extrinsic_jacobian) {
  const Eigen::Map<const Eigen::Vector3d> p_w_b(pose);
  const Eigen::Matrix3d R_w_b = Eigen::Map<const Eigen::Quaterniond>(pose + 3).toRotationMatrix();
  Eigen::Matrix3d R_b_l = R_b_l_fixed;
  Eigen::Vector3d t_b_l = t_b_l_fixed;
  if (extrinsic) {
    R_b_l = Eigen::Map<const Eigen::Quaterniond>(extrinsic + 3).toRotationMatrix();
    t_b_l = Eigen::Map<const Eigen::Vector3d>(extrinsic);
  }
  LidarPointInWorld out;
  const Eigen::Vector3d p_b = R_b_l * p_l + t_b_l;
  out.p_w = R_w_b * p_b + p_w_b;
  if (want_pose_jacobian) {
    out.J_pose.leftCols<3>().setIdentity();
    out.J_pose.rightCols<3>() = -R_w_b * so3::hat<double>(p_b);
  }
  if (extrinsic && want_extrinsic_jacobian) {
    out.J_extrinsic.leftCols<3>() = R_w_b;
    out.J_extrinsic.rightCols<3>() = -(R_w_b * R_b_l) * so3::hat<double>(p_l);
  }
  return out;
}

}  // namespace raillomer::factors
