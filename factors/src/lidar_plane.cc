#include "raillomer/factors/lidar_plane.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "raillomer/factors/lidar_point.h"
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
  const bool want_pose = jacobians && jacobians[0];
  const bool want_ext = jacobians && estimates_extrinsic_ && jacobians[1];
  const LidarPointInWorld pt = lidarPointInWorld(parameters[0], estimates_extrinsic_ ? parameters[1] : nullptr, R_b_l_,
                                                 t_b_l_, p_l_, want_pose, want_ext);
  residual[0] = n_w_.dot(pt.p_w) + d_w_;
  if (want_pose) Eigen::Map<Eigen::Matrix<double, 1, 6>>{jacobians[0]} = n_w_.transpose() * pt.J_pose;
  if (want_ext) Eigen::Map<Eigen::Matrix<double, 1, 6>>{jacobians[1]} = n_w_.transpose() * pt.J_extrinsic;
  return true;
}

}  // namespace raillomer::factors
