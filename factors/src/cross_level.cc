#include "raillomer/factors/cross_level.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {

Eigen::Vector3d planeLateralAxis(const Eigen::Vector3d& n, const Eigen::Vector3d& t) {
  const Eigen::Vector3d l = n.cross(t);
  // |n x t| = sin(angle) |n| |t|: below 1e-6 of |n| |t| the two are parallel to a micro-radian.
  if (!l.allFinite() || !(l.norm() > 1e-6 * n.norm() * t.norm()))
    throw std::invalid_argument("planeLateralAxis: the normal and the direction must be finite and not parallel");
  return l.normalized();
}

double crossLevelOf(const Eigen::Matrix3d& R_w_b, const Eigen::Vector3d& l_b) {
  return R_w_b.row(2).dot(l_b.normalized());
}

CrossLevelFactor::CrossLevelFactor(Key pose, const Eigen::Vector3d& l_b, double c_ref, NoiseModelPtr noise,
                                   RobustKernelPtr robust)
    : Factor({pose}, {manifolds::pose()}, 1, std::move(noise), std::move(robust)), c_ref_(c_ref) {
  if (!l_b.allFinite() || !(l_b.norm() > 0.0))
    throw std::invalid_argument("CrossLevelFactor: the lateral axis must be finite and non-zero");
  if (!std::isfinite(c_ref) || !(std::abs(c_ref) < 1.0))
    throw std::invalid_argument("CrossLevelFactor: the reference cross level must be finite and in (-1, 1)");
  l_b_ = l_b.normalized();
}

bool CrossLevelFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Matrix3d R_w_b = q_w_b.toRotationMatrix();
  const Eigen::RowVector3d ez_R = R_w_b.row(2);  // e_z^T R_w_b
  residual[0] = ez_R.dot(l_b_) - c_ref_;
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 1, 6, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>().setZero();
    J.rightCols<3>() = -ez_R * so3::hat(l_b_);
  }
  return true;
}

}  // namespace raillomer::factors
