#include "raillomer/factors/gnss_position.h"

#include <Eigen/Geometry>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {

GnssPositionFactor::GnssPositionFactor(Key pose, const Eigen::Vector3d& z_w, const Eigen::Vector3d& p_b_ant,
                                       NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose}, {manifolds::pose()}, 3, std::move(noise), std::move(robust)), z_w_(z_w), p_b_ant_(p_b_ant) {}

bool GnssPositionFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_w_b(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Matrix3d R_w_b = q_w_b.toRotationMatrix();
  Eigen::Map<Eigen::Vector3d>{residual} = p_w_b + R_w_b * p_b_ant_ - z_w_;
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>().setIdentity();
    J.rightCols<3>() = -R_w_b * so3::hat(p_b_ant_);
  }
  return true;
}

}  // namespace raillomer::factors
