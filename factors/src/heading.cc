#include "raillomer/factors/heading.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {
namespace {
// Below this squared horizontal length of the unit axis (|d_xy| < 1e-6, i.e. the axis within
// 1e-6 rad of vertical) the heading is not defined to better than a radian per micro-radian.
constexpr double kMinHorizontal2 = 1e-12;
}  // namespace

double angleDifference(double x, double y) {
  double d = std::remainder(x - y, 2.0 * M_PI);  // in [-pi, pi]
  if (d <= -M_PI) d += 2.0 * M_PI;
  return d;
}

double headingOf(const Eigen::Matrix3d& R_w_b, const Eigen::Vector3d& a_b) {
  const Eigen::Vector3d d = R_w_b * a_b;
  return std::atan2(d.y(), d.x());
}

HeadingFactor::HeadingFactor(Key pose, const Eigen::Vector3d& a_b, double psi_ref_rad, NoiseModelPtr noise,
                             RobustKernelPtr robust)
    : Factor({pose}, {manifolds::pose()}, 1, std::move(noise), std::move(robust)), psi_ref_(psi_ref_rad) {
  if (!a_b.allFinite() || !(a_b.norm() > 0.0))
    throw std::invalid_argument("HeadingFactor: the body axis must be finite and non-zero");
  if (!std::isfinite(psi_ref_rad)) throw std::invalid_argument("HeadingFactor: the reference heading must be finite");
  a_b_ = a_b.normalized();
}

bool HeadingFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Matrix3d R_w_b = q_w_b.toRotationMatrix();
  const Eigen::Vector3d d = R_w_b * a_b_;
  const double h2 = d.x() * d.x() + d.y() * d.y();
  if (!(h2 > kMinHorizontal2)) return false;
  residual[0] = angleDifference(std::atan2(d.y(), d.x()), psi_ref_);
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 1, 6, Eigen::RowMajor>> J(jacobians[0]);
    const Eigen::RowVector3d dr_dd(-d.y() / h2, d.x() / h2, 0.0);
    J.leftCols<3>().setZero();
    J.rightCols<3>() = -dr_dd * R_w_b * so3::hat(a_b_);
  }
  return true;
}

}  // namespace raillomer::factors
