#include "raillomer/factors/lidar_depth.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {
namespace {

using Row3 = Eigen::Matrix<double, 1, 3>;
using Row6 = Eigen::Matrix<double, 1, 6>;

double checkedDepth(double depth_m) {
  if (!(std::isfinite(depth_m) && depth_m > 0.0))
    throw std::invalid_argument("LidarDepthFactor: depth_m must be finite and > 0, got " + std::to_string(depth_m));
  return depth_m;
}

void checkInputs(const std::vector<Key>& keys, const Eigen::Vector2d& uv_anchor, const LidarDepthOptions& o) {
  for (size_t i = 0; i < keys.size(); ++i)
    for (size_t k = i + 1; k < keys.size(); ++k)
      if (keys[i] == keys[k])
        throw std::invalid_argument("LidarDepthFactor: block " + std::to_string(i) + " and block " +
                                    std::to_string(k) + " share key " + keyString(keys[i]) +
                                    " (for a depth measured in the anchor frame use DepthPriorFactor; the "
                                    "extrinsic is its own block)");
  if (!uv_anchor.allFinite())
    throw std::invalid_argument("LidarDepthFactor: anchor normalized image point must be finite");
  if (!(o.min_cos_off_axis > 0.0 && o.min_cos_off_axis < 1.0))
    throw std::invalid_argument("LidarDepthFactor: min_cos_off_axis must be in (0, 1), got " +
                                std::to_string(o.min_cos_off_axis));
}

}  // namespace

LidarDepthFactor::LidarDepthFactor(Key anchor_pose, Key frame_pose, Key inverse_depth, const Eigen::Vector2d& uv_anchor,
                                   double depth_m, const Eigen::Isometry3d& T_b_c, NoiseModelPtr noise,
                                   RobustKernelPtr robust, const LidarDepthOptions& options)
    : Factor({anchor_pose, frame_pose, inverse_depth}, {manifolds::pose(), manifolds::pose(), manifolds::vector(1)}, 1,
             std::move(noise), std::move(robust)),
      u_a_(uv_anchor.x(), uv_anchor.y(), 1.0),
      depth_m_(checkedDepth(depth_m)),
      inv_depth_(1.0 / depth_m_),
      T_b_c_(T_b_c),
      estimate_extrinsic_(false),
      options_(options) {
  checkInputs(keys(), uv_anchor, options);
  if (!T_b_c.matrix().allFinite()) throw std::invalid_argument("LidarDepthFactor: T_b_c must be finite");
}

LidarDepthFactor::LidarDepthFactor(Key anchor_pose, Key frame_pose, Key inverse_depth, Key extrinsic,
                                   const Eigen::Vector2d& uv_anchor, double depth_m, NoiseModelPtr noise,
                                   RobustKernelPtr robust, const LidarDepthOptions& options)
    : Factor({anchor_pose, frame_pose, inverse_depth, extrinsic},
             {manifolds::pose(), manifolds::pose(), manifolds::vector(1), manifolds::pose()}, 1, std::move(noise),
             std::move(robust)),
      u_a_(uv_anchor.x(), uv_anchor.y(), 1.0),
      depth_m_(checkedDepth(depth_m)),
      inv_depth_(1.0 / depth_m_),
      estimate_extrinsic_(true),
      options_(options) {
  checkInputs(keys(), uv_anchor, options);
}

bool LidarDepthFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_w_a(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_a(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> p_w_j(parameters[1]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_j(parameters[1] + 3);
  const double rho = parameters[2][0];
  Eigen::Matrix3d R_b_c;
  Eigen::Vector3d t_b_c;
  if (estimate_extrinsic_) {
    t_b_c = Eigen::Map<const Eigen::Vector3d>(parameters[3]);
    R_b_c = Eigen::Map<const Eigen::Quaterniond>(parameters[3] + 3).toRotationMatrix();
  } else {
    t_b_c = T_b_c_.translation();
    R_b_c = T_b_c_.rotation();
  }
  const Eigen::Matrix3d R_w_a = q_w_a.toRotationMatrix();
  const Eigen::Matrix3d R_j_w = q_w_j.toRotationMatrix().transpose();
  const Eigen::Matrix3d R_c_b = R_b_c.transpose();

  const Eigen::Vector3d g_ba = R_b_c * u_a_ + rho * t_b_c;
  const Eigen::Vector3d g_w = R_w_a * g_ba + rho * (p_w_a - p_w_j);
  const Eigen::Vector3d g_bj = R_j_w * g_w;
  const Eigen::Vector3d h = R_c_b * (g_bj - rho * t_b_c);

  // w = 1 / z with z = max(h_z, c |h|) (cheirality clamp); dw/dh.
  const double n = h.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return false;
  const double z_min = options_.min_cos_off_axis * n;
  const bool clamped = h.z() < z_min;
  const double z = clamped ? z_min : h.z();
  const double w = 1.0 / z;
  residual[0] = rho * w - inv_depth_;
  if (!jacobians) return true;

  Row3 dw_dh;
  if (clamped)
    dw_dh = -(w * w * options_.min_cos_off_axis / n) * h.transpose();  // d(1/(c|h|)) = -c h^T / (|h| (c|h|)^2)
  else
    dw_dh << 0.0, 0.0, -w * w;
  const Row3 e = rho * dw_dh;  // dr/dh
  const Row3 e_R_c_b = e * R_c_b;
  const Row3 A = e_R_c_b * R_j_w;
  if (jacobians[0]) {
    Eigen::Map<Row6> J(jacobians[0]);
    J.head<3>() = rho * A;
    J.tail<3>() = -A * R_w_a * so3::hat(g_ba);
  }
  if (jacobians[1]) {
    Eigen::Map<Row6> J(jacobians[1]);
    J.head<3>() = -rho * A;
    J.tail<3>() = e_R_c_b * so3::hat(g_bj);
  }
  if (jacobians[2]) jacobians[2][0] = w + e_R_c_b.dot(R_j_w * (R_w_a * t_b_c + p_w_a - p_w_j) - t_b_c);
  if (estimate_extrinsic_ && jacobians[3]) {
    Eigen::Map<Row6> J(jacobians[3]);
    const Row3 A_w_a = A * R_w_a;  // e R_c_b R_j_w R_w_a
    J.head<3>() = rho * (A_w_a - e_R_c_b);
    J.tail<3>() = e * so3::hat(h) - A_w_a * R_b_c * so3::hat(u_a_);
  }
  return true;
}

bool LidarDepthFactor::inFrontOfCamera(const double* const* parameters) const {
  const Eigen::Map<const Eigen::Vector3d> p_w_a(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_a(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> p_w_j(parameters[1]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_j(parameters[1] + 3);
  const double rho = parameters[2][0];
  Eigen::Matrix3d R_b_c = T_b_c_.rotation();
  Eigen::Vector3d t_b_c = T_b_c_.translation();
  if (estimate_extrinsic_) {
    t_b_c = Eigen::Map<const Eigen::Vector3d>(parameters[3]);
    R_b_c = Eigen::Map<const Eigen::Quaterniond>(parameters[3] + 3).toRotationMatrix();
  }
  const Eigen::Vector3d g_ba = R_b_c * u_a_ + rho * t_b_c;
  const Eigen::Vector3d g_w = q_w_a * g_ba + rho * (p_w_a - p_w_j);
  const Eigen::Vector3d h = R_b_c.transpose() * (q_w_j.conjugate() * g_w - rho * t_b_c);
  return rho > 0.0 && h.z() > 0.0;
}

}  // namespace raillomer::factors
