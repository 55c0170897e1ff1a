#include "raillomer/factors/lidar_edge.h"

#include <sstream>
#include <stdexcept>

#include "raillomer/factors/lidar_point.h"
#include "raillomer/graph/so3.h"

namespace raillomer::factors {

LidarEdgeFactor::LidarEdgeFactor(Key pose, const Eigen::Vector3d& p_l, const Eigen::Vector3d& e1_w,
                                 const Eigen::Vector3d& e2_w, const Eigen::Isometry3d& T_b_l, NoiseModelPtr noise,
                                 RobustKernelPtr robust, double min_line_length_m)
    : Factor({pose}, {manifolds::pose()}, 2, std::move(noise), std::move(robust)),
      estimates_extrinsic_(false),
      p_l_(p_l),
      e1_w_(e1_w),
      R_b_l_(T_b_l.rotation()),
      t_b_l_(T_b_l.translation()) {
  init(e2_w, min_line_length_m);
}

LidarEdgeFactor::LidarEdgeFactor(Key pose, Key extrinsic, const Eigen::Vector3d& p_l, const Eigen::Vector3d& e1_w,
                                 const Eigen::Vector3d& e2_w, NoiseModelPtr noise, RobustKernelPtr robust,
                                 double min_line_length_m)
    : Factor({pose, extrinsic}, {manifolds::pose(), manifolds::pose()}, 2, std::move(noise), std::move(robust)),
      estimates_extrinsic_(true),
      p_l_(p_l),
      e1_w_(e1_w),
      R_b_l_(Eigen::Matrix3d::Identity()),
      t_b_l_(Eigen::Vector3d::Zero()) {
  init(e2_w, min_line_length_m);
}

void LidarEdgeFactor::init(const Eigen::Vector3d& e2_w, double min_line_length_m) {
  const Eigen::Vector3d d = e1_w_ - e2_w;
  const double len = d.norm();
  if (!(len > min_line_length_m)) {
    std::ostringstream os;
    os << "lidar_edge: line points e1_w = [" << e1_w_.transpose() << "] and e2_w = [" << e2_w.transpose()
       << "] are " << len << " m apart; expected more than " << min_line_length_m
       << " m (two distinct points define the line)";
    throw std::invalid_argument(os.str());
  }
  u_w_ = d / len;
  Bt_ = UnitVectorManifold::tangentBasis(u_w_).transpose();
}

bool LidarEdgeFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const bool want_pose = jacobians && jacobians[0];
  const bool want_ext = jacobians && estimates_extrinsic_ && jacobians[1];
  const LidarPointInWorld pt = lidarPointInWorld(parameters[0], estimates_extrinsic_ ? parameters[1] : nullptr, R_b_l_,
                                                 t_b_l_, p_l_, want_pose, want_ext);
  Eigen::Map<Eigen::Vector2d>{residual} = Bt_ * (pt.p_w - e1_w_);
  if (want_pose) Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>>{jacobians[0]} = Bt_ * pt.J_pose;
  if (want_ext) Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>>{jacobians[1]} = Bt_ * pt.J_extrinsic;
  return true;
}

}  // namespace raillomer::factors
