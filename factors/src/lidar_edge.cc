#include "raillomer/factors/lidar_edge.h"

#include <sstream>
#include <stdexcept>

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
  Eigen::Map<Eigen::Vector2d>{residual} = Bt_ * (p_w - e1_w_);

  if (jacobians) {
    const Eigen::Matrix<double, 2, 3> BtR = Bt_ * R_w_b;
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J(jacobians[0]);
      J.leftCols<3>() = Bt_;
      J.rightCols<3>() = -BtR * so3::hat<double>(p_b);
    }
    if (estimates_extrinsic_ && jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J(jacobians[1]);
      J.leftCols<3>() = BtR;
      J.rightCols<3>() = -(BtR * R_b_l) * so3::hat<double>(p_l_);
    }
  }
  return true;
}

}  // namespace raillomer::factors
