#include "raillomer/factors/lidar_depth.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "anchored_point.h"

namespace raillomer::factors {
namespace {

using Row3 = Eigen::Matrix<double, 1, 3>;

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
  const detail::AnchoredPoint pt(parameters, estimate_extrinsic_, T_b_c_, u_a_);
  const Eigen::Vector3d& h = pt.h;
  const double rho = pt.rho;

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
  pt.chainJacobians<1>(e, u_a_, estimate_extrinsic_, jacobians);
  if (jacobians[2]) jacobians[2][0] += w;  // r = rho w: the direct term
  return true;
}

bool LidarDepthFactor::inFrontOfCamera(const double* const* parameters) const {
  const detail::AnchoredPoint pt(parameters, estimate_extrinsic_, T_b_c_, u_a_);
  return pt.rho > 0.0 && pt.h.z() > 0.0;
}

}  // namespace raillomer::factors
