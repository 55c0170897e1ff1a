#include "raillomer/factors/vanishing_point.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {
namespace {

Eigen::Vector3d checkedDirection(const Eigen::Vector3d& n_c) {
  const double norm = n_c.norm();
  if (!n_c.allFinite() || !(norm > 0.0))
    throw std::invalid_argument("VanishingPointFactor: detected direction n_c must be finite and non-zero");
  return n_c / norm;
}

void checkKeysDistinct(const std::vector<Key>& keys) {
  for (size_t i = 0; i < keys.size(); ++i)
    for (size_t k = i + 1; k < keys.size(); ++k)
      if (keys[i] == keys[k])
        throw std::invalid_argument("VanishingPointFactor: blocks " + std::to_string(i) + " and " +
                                    std::to_string(k) + " share key " + keyString(keys[i]));
}

}  // namespace

VanishingPointFactor::VanishingPointFactor(Key pose, Key direction, const Eigen::Vector3d& n_c,
                                           const Eigen::Isometry3d& T_b_c, NoiseModelPtr noise,
                                           RobustKernelPtr robust)
    : Factor({pose, direction}, {manifolds::pose(), manifolds::unitVector()}, 2, std::move(noise), std::move(robust)),
      n_c_(checkedDirection(n_c)),
      P_(UnitVectorManifold::tangentBasis(n_c_).transpose() * so3::hat(n_c_)),
      T_b_c_(T_b_c),
      estimate_extrinsic_(false) {
  checkKeysDistinct(keys());
  if (!T_b_c.matrix().allFinite()) throw std::invalid_argument("VanishingPointFactor: T_b_c must be finite");
}

VanishingPointFactor::VanishingPointFactor(Key pose, Key direction, Key extrinsic, const Eigen::Vector3d& n_c,
                                           NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose, direction, extrinsic}, {manifolds::pose(), manifolds::unitVector(), manifolds::pose()}, 2,
             std::move(noise), std::move(robust)),
      n_c_(checkedDirection(n_c)),
      P_(UnitVectorManifold::tangentBasis(n_c_).transpose() * so3::hat(n_c_)),
      estimate_extrinsic_(true) {
  checkKeysDistinct(keys());
}

bool VanishingPointFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> n_w(parameters[1]);
  const Eigen::Matrix3d R_c_b = estimate_extrinsic_
                                    ? Eigen::Matrix3d(Eigen::Map<const Eigen::Quaterniond>(parameters[2] + 3)
                                                          .toRotationMatrix()
                                                          .transpose())
                                    : Eigen::Matrix3d(T_b_c_.rotation().transpose());
  const Eigen::Matrix3d R_b_w = q_w_b.toRotationMatrix().transpose();
  const Eigen::Vector3d y_b = R_b_w * n_w;
  const Eigen::Vector3d y = R_c_b * y_b;
  const double s = n_c_.dot(y) >= 0.0 ? 1.0 : -1.0;
  const Eigen::Matrix<double, 2, 3> P = s * P_;
  Eigen::Map<Eigen::Vector2d>{residual} = P * y;
  if (!jacobians) return true;

  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>().setZero();
    J.rightCols<3>() = P * R_c_b * so3::hat(y_b);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 2, 2, Eigen::RowMajor>> J(jacobians[1]);
    J = P * R_c_b * R_b_w * UnitVectorManifold::tangentBasis(n_w);
  }
  if (estimate_extrinsic_ && jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J(jacobians[2]);
    J.leftCols<3>().setZero();
    J.rightCols<3>() = P * so3::hat(y);
  }
  return true;
}

}  // namespace raillomer::factors
