#include "raillomer/factors/visual_point.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "anchored_point.h"

namespace raillomer::factors {
namespace {

using Mat23 = Eigen::Matrix<double, 2, 3>;

void checkMeasurement(const Eigen::Vector2d& z, const char* what) {
  if (!z.allFinite())
    throw std::invalid_argument(std::string("VisualPointFactor: ") + what +
                                " normalized image point must be finite");
}

void checkKeysDistinct(const std::vector<Key>& keys) {
  for (size_t i = 0; i < keys.size(); ++i)
    for (size_t k = i + 1; k < keys.size(); ++k)
      if (keys[i] == keys[k])
        throw std::invalid_argument("VisualPointFactor: block " + std::to_string(i) + " and block " +
                                    std::to_string(k) + " share key " + keyString(keys[i]) +
                                    " (anchor and observer must be different keyframes; the extrinsic its own "
                                    "block)");
}

void checkOptions(const VisualPointOptions& o) {
  if (!(o.min_cos_off_axis > 0.0 && o.min_cos_off_axis < 1.0))
    throw std::invalid_argument("VisualPointFactor: min_cos_off_axis must be in (0, 1), got " +
                                std::to_string(o.min_cos_off_axis));
}

// pi(h) = h_xy / z with z = max(h_z, c |h|) (cheirality clamp); D = d pi / d h.
// Returns false when h = 0.
bool projectClamped(const Eigen::Vector3d& h, double c, Eigen::Vector2d* uv, Mat23* D) {
  const double n = h.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return false;
  const double z_min = c * n;
  if (h.z() >= z_min) {
    const double inv_z = 1.0 / h.z();
    *uv = h.head<2>() * inv_z;
    if (D) *D << inv_z, 0.0, -h.x() * inv_z * inv_z, 0.0, inv_z, -h.y() * inv_z * inv_z;
  } else {
    const double inv_z = 1.0 / z_min;
    *uv = h.head<2>() * inv_z;
    if (D) {
      // d(h_xy / (c|h|)) = I_xy / (c|h|) - h_xy (c h^T / |h|) / (c|h|)^2
      D->setZero();
      (*D)(0, 0) = inv_z;
      (*D)(1, 1) = inv_z;
      *D -= (*uv) * (c / n * inv_z) * h.transpose();
    }
  }
  return true;
}

}  // namespace

VisualPointFactor::VisualPointFactor(Key anchor_pose, Key observer_pose, Key inverse_depth,
                                     const Eigen::Vector2d& uv_anchor, const Eigen::Vector2d& uv_observer,
                                     const Eigen::Isometry3d& T_b_c, NoiseModelPtr noise, RobustKernelPtr robust,
                                     const VisualPointOptions& options)
    : Factor({anchor_pose, observer_pose, inverse_depth}, {manifolds::pose(), manifolds::pose(), manifolds::vector(1)},
             2, std::move(noise), std::move(robust)),
      u_a_(uv_anchor.x(), uv_anchor.y(), 1.0),
      z_j_(uv_observer),
      T_b_c_(T_b_c),
      estimate_extrinsic_(false),
      options_(options) {
  checkKeysDistinct(keys());
  checkMeasurement(uv_anchor, "anchor");
  checkMeasurement(uv_observer, "observer");
  checkOptions(options);
  if (!T_b_c.matrix().allFinite()) throw std::invalid_argument("VisualPointFactor: T_b_c must be finite");
}

VisualPointFactor::VisualPointFactor(Key anchor_pose, Key observer_pose, Key inverse_depth, Key extrinsic,
                                     const Eigen::Vector2d& uv_anchor, const Eigen::Vector2d& uv_observer,
                                     NoiseModelPtr noise, RobustKernelPtr robust, const VisualPointOptions& options)
    : Factor({anchor_pose, observer_pose, inverse_depth, extrinsic},
             {manifolds::pose(), manifolds::pose(), manifolds::vector(1), manifolds::pose()}, 2, std::move(noise),
             std::move(robust)),
      u_a_(uv_anchor.x(), uv_anchor.y(), 1.0),
      z_j_(uv_observer),
      estimate_extrinsic_(true),
      options_(options) {
  checkKeysDistinct(keys());
  checkMeasurement(uv_anchor, "anchor");
  checkMeasurement(uv_observer, "observer");
  checkOptions(options);
}

Eigen::Vector3d VisualPointFactor::homogeneousPointInObserver(const double* const* parameters) const {
  return detail::AnchoredPoint(parameters, estimate_extrinsic_, T_b_c_, u_a_).h;
}

bool VisualPointFactor::inFrontOfObserver(const double* const* parameters) const {
  return parameters[2][0] >= 0.0 && homogeneousPointInObserver(parameters).z() > 0.0;
}

bool VisualPointFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const detail::AnchoredPoint pt(parameters, estimate_extrinsic_, T_b_c_, u_a_);
  Eigen::Vector2d uv;
  Mat23 D;
  if (!projectClamped(pt.h, options_.min_cos_off_axis, &uv, jacobians ? &D : nullptr)) return false;
  Eigen::Map<Eigen::Vector2d>{residual} = uv - z_j_;
  if (jacobians) pt.chainJacobians<2>(D, u_a_, estimate_extrinsic_, jacobians);
  return true;
}

}  // namespace raillomer::factors
