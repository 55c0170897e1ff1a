#include "raillomer/factors/lidar_plane.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {

LidarPlaneFactor::LidarPlaneFactor(Key pose, const Eigen::Vector3d& p_l, const Eigen::Vector3d& n_w, double d_w,
                                   const Eigen::Isometry3d& T_b_l, NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose}, {manifolds::pose()}, 1, std::move(noise), std::move(robust)),
      estimates_extrinsic_(false),
      p_l_(p_l),
      R_b_l_(T_b_l.rotation()),
      t_b_l_(T_b_l.translation()) {
  init(n_w, d_w);
}

LidarPlaneFactor::LidarPlaneFactor(Key pose, Key extrinsic, const Eigen::Vector3d& p_l, const Eigen::Vector3d& n_w,
                                   double d_w, NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose, extrinsic}, {manifolds::pose(), manifolds::pose()}, 1, std::move(noise), std::move(robust)),
      estimates_extrinsic_(true),
      p_l_(p_l),
      R_b_l_(Eigen::Matrix3d::Identity()),
      t_b_l_(Eigen::Vector3d::Zero()) {
  init(n_w, d_w);
}

void LidarPlaneFactor::init(const Eigen::Vector3d& n_w, double d_w) {
  const double len = n_w.norm();
  if (!(len > 0.0) || !std::isfinite(len) || !std::isfinite(d_w)) {
    std::ostringstream os;
    os << "lidar_plane: plane normal n_w = [" << n_w.transpose() << "], d_w = " << d_w
       << "; expected a finite non-zero normal and a finite offset";
    throw std::invalid_argument(os.str());
  }
  n_w_ = n_w / len;
  d_w_ = d_w / len;
}

bool LidarPlaneFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_w_b(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Matrix3d R_w_b = q_w_b.toRotationMatrix();
  Eigen::Matrix3d R_b_l = R_b_l_;
  Eigen::Vector3d t_b_l = t_b_l_;
  if (estimates_extrinsic_) {
    R_b_l = Eigen::Map<const Eigen::Quaterniond>(parameters[1] + 3).toRotationMatrix();
    t_b_l = Eigen::Map<const Eigen::Vector3d>(parameters[1]);
  }
  const Eigen::Vector3d p_b = R_b_l * p_l_ + t_b_l;
  const Eigen::Vector3d p_w = R_w_b * p_b + p_w_b;
  residual[0] = n_w_.dot(p_w) + d_w_;

  if (jacobians) {
    const Eigen::RowVector3d nR = n_w_.transpose() * R_w_b;
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 1, 6>> J(jacobians[0]);
      J.head<3>() = n_w_.transpose();
      J.tail<3>() = -nR * so3::hat<double>(p_b);
    }
    if (estimates_extrinsic_ && jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 1, 6>> J(jacobians[1]);
      J.head<3>() = nR;
      J.tail<3>() = -(nR * R_b_l) * so3::hat<double>(p_l_);
    }
  }
  return true;
}

}  // namespace raillomer::factors
