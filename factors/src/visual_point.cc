#include "raillomer/factors/visual_point.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {
namespace {

using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat26 = Eigen::Matrix<double, 2, 6, Eigen::RowMajor>;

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
  return R_b_c.transpose() * (q_w_j.conjugate() * g_w - rho * t_b_c);
}

bool VisualPointFactor::inFrontOfObserver(const double* const* parameters) const {
  return parameters[2][0] >= 0.0 && homogeneousPointInObserver(parameters).z() > 0.0;
}

bool VisualPointFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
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

  Eigen::Vector2d uv;
  Mat23 D;
  if (!projectClamped(h, options_.min_cos_off_axis, &uv, jacobians ? &D : nullptr)) return false;
  Eigen::Map<Eigen::Vector2d>{residual} = uv - z_j_;
  if (!jacobians) return true;

  const Mat23 D_R_c_b = D * R_c_b;
  const Mat23 A = D_R_c_b * R_j_w;
  if (jacobians[0]) {
    Eigen::Map<Mat26> J(jacobians[0]);
    J.leftCols<3>() = rho * A;
    J.rightCols<3>() = -A * R_w_a * so3::hat(g_ba);
  }
  if (jacobians[1]) {
    Eigen::Map<Mat26> J(jacobians[1]);
    J.leftCols<3>() = -rho * A;
    J.rightCols<3>() = D_R_c_b * so3::hat(g_bj);
  }
  if (jacobians[2]) {
    Eigen::Map<Eigen::Vector2d> J(jacobians[2]);
    J = D_R_c_b * (R_j_w * (R_w_a * t_b_c + p_w_a - p_w_j) - t_b_c);
  }
  if (estimate_extrinsic_ && jacobians[3]) {
    Eigen::Map<Mat26> J(jacobians[3]);
    const Mat23 A_w_a = A * R_w_a;  // D R_c_b R_j_w R_w_a
    J.leftCols<3>() = rho * (A_w_a - D_R_c_b);
    J.rightCols<3>() = D * so3::hat(h) - A_w_a * R_b_c * so3::hat(u_a_);
  }
  return true;
}

}  // namespace raillomer::factors
