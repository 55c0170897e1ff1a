#include "raillomer/factors/between_pose.h"

#include "raillomer/graph/so3.h"

namespace raillomer::factors {

BetweenPoseFactor::BetweenPoseFactor(Key pose_i, Key pose_j, const Eigen::Isometry3d& T_i_j, NoiseModelPtr noise,
                                     RobustKernelPtr robust)
    : Factor({pose_i, pose_j}, {manifolds::pose(), manifolds::pose()}, 6, std::move(noise), std::move(robust)),
      T_i_j_(T_i_j),
      R_m_t_(T_i_j.rotation().transpose()) {}

bool BetweenPoseFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_i(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_i(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> p_j(parameters[1]);
  const Eigen::Map<const Eigen::Quaterniond> q_j(parameters[1] + 3);
  const Eigen::Matrix3d R_i_t = q_i.toRotationMatrix().transpose();
  const Eigen::Matrix3d R_ij = R_i_t * q_j.toRotationMatrix();
  const Eigen::Vector3d p_ij = R_i_t * (p_j - p_i);

  Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residual);
  r.head<3>() = R_m_t_ * (p_ij - T_i_j_.translation());
  const Eigen::Vector3d r_theta = so3::log<double>(R_m_t_ * R_ij);
  r.tail<3>() = r_theta;

  if (jacobians) {
    const Eigen::Matrix3d Jr_inv = so3::rightJacobianInverse(r_theta);
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> J(jacobians[0]);
      J.topLeftCorner<3, 3>() = -R_m_t_ * R_i_t;
      J.topRightCorner<3, 3>() = R_m_t_ * so3::hat(p_ij);
      J.bottomLeftCorner<3, 3>().setZero();
      J.bottomRightCorner<3, 3>() = -Jr_inv * R_ij.transpose();
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> J(jacobians[1]);
      J.topLeftCorner<3, 3>() = R_m_t_ * R_i_t;
      J.topRightCorner<3, 3>().setZero();
      J.bottomLeftCorner<3, 3>().setZero();
      J.bottomRightCorner<3, 3>() = Jr_inv;
    }
  }
  return true;
}

}  // namespace raillomer::factors
