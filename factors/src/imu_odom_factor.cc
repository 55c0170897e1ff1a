#include "raillomer/factors/imu_odom_factor.h"

#include <stdexcept>
#include <utility>
#include <vector>

#include "raillomer/graph/key.h"

namespace raillomer::factors {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

std::vector<Key> blockKeys(std::uint64_t i, std::uint64_t j, bool odo) {
  if (odo) return {X(i), V(i), B(i), C(i), X(j), V(j), B(j), C(j)};
  return {X(i), V(i), B(i), X(j), V(j), B(j)};
}

std::vector<ManifoldPtr> blockManifolds(bool odo) {
  const ManifoldPtr& pose = manifolds::pose();
  const ManifoldPtr v3 = manifolds::vector(3);
  const ManifoldPtr v6 = manifolds::vector(6);
  const ManifoldPtr v1 = manifolds::vector(1);
  if (odo) return {pose, v3, v6, v1, pose, v3, v6, v1};
  return {pose, v3, v6, pose, v3, v6};
}

const PreintegratedImuOdom& checked(const std::shared_ptr<const PreintegratedImuOdom>& m) {
  if (!m) throw std::invalid_argument("ImuOdomFactor: null measurement");
  return *m;
}

}  // namespace

ImuOdomFactor::ImuOdomFactor(std::uint64_t i, std::uint64_t j, std::shared_ptr<const PreintegratedImuOdom> measurement,
                             RobustKernelPtr robust)
    : Factor(blockKeys(i, j, checked(measurement).usesOdometer()), blockManifolds(measurement->usesOdometer()),
             measurement->residualDim(), NoiseModel::covariance(measurement->residualCovariance()), std::move(robust)),
      i_(i),
      j_(j),
      measurement_(std::move(measurement)) {}

std::shared_ptr<ImuOdomFactor> ImuOdomFactor::relinearized(const Vector6d& bias_i, double scale_i) const {
  auto m = std::make_shared<PreintegratedImuOdom>(*measurement_);
  m->repropagate(bias_i, scale_i);
  return std::make_shared<ImuOdomFactor>(i_, j_, std::move(m), robust());
}

bool ImuOdomFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  if (measurement_->usesOdometer())
    return evaluateImpl<PreintegratedImuOdom::kFullDim>(parameters, residual, jacobians);
  return evaluateImpl<PreintegratedImuOdom::kBa + 6>(parameters, residual, jacobians);
}

template <int kRows>
bool ImuOdomFactor::evaluateImpl(const double* const* parameters, double* residual, double** jacobians) const {
  constexpr bool kOdo = kRows == PreintegratedImuOdom::kFullDim;
  constexpr int kA = PreintegratedImuOdom::kAlpha, kB = PreintegratedImuOdom::kBeta,
                kT = PreintegratedImuOdom::kTheta, kBa = PreintegratedImuOdom::kBa,
                kBg = PreintegratedImuOdom::kBg, kP = PreintegratedImuOdom::kPhi, kC = PreintegratedImuOdom::kC;
  constexpr int bXi = 0, bVi = 1, bBi = 2, bCi = 3;
  constexpr int bXj = kOdo ? 4 : 3, bVj = bXj + 1, bBj = bXj + 2, bCj = 7;
  const PreintegratedImuOdom& m = *measurement_;

  const Eigen::Map<const Vector3d> p_i(parameters[bXi]);
  const Eigen::Map<const Eigen::Quaterniond> q_i(parameters[bXi] + 3);
  const Eigen::Map<const Vector3d> v_i(parameters[bVi]);
  const Eigen::Map<const Vector6d> b_i(parameters[bBi]);
  const Eigen::Map<const Vector3d> p_j(parameters[bXj]);
  const Eigen::Map<const Eigen::Quaterniond> q_j(parameters[bXj] + 3);
  const Eigen::Map<const Vector3d> v_j(parameters[bVj]);
  const Eigen::Map<const Vector6d> b_j(parameters[bBj]);

  const Vector6d bias_i = b_i;
  const PreintegratedImuOdom::Corrected d = m.corrected(bias_i);
  const double dT = m.deltaT();
  const Vector3d g(0.0, 0.0, m.params().gravity_mps2);
  const Matrix3d R_i = q_i.toRotationMatrix();
  const Matrix3d R_j = q_j.toRotationMatrix();
  const Matrix3d R_i_t = R_i.transpose();
  const Matrix3d R_c = d.gamma.toRotationMatrix();

  const Vector3d RA = R_i_t * (p_j - p_i - v_i * dT + 0.5 * g * dT * dT);
  const Vector3d RB = R_i_t * (v_j - v_i + g * dT);
  const Matrix3d R_ij = R_i_t * R_j;
  const Matrix3d E = R_c.transpose() * R_ij;
  const Vector3d r_theta = so3::log<double>(E);

  Eigen::Map<Eigen::Matrix<double, kRows, 1>> r(residual);
  r.template segment<3>(kA) = RA - d.alpha;
  r.template segment<3>(kB) = RB - d.beta;
  r.template segment<3>(kT) = r_theta;
  r.template segment<3>(kBa) = b_j.head<3>() - b_i.head<3>();
  r.template segment<3>(kBg) = b_j.tail<3>() - b_i.tail<3>();

  double c_i = 0.0, k = 0.0;  // k = c_lin / c_i (header: the odometer row in measured units)
  const double c_lin = m.scaleLin();
  Vector3d RD = Vector3d::Zero(), D = Vector3d::Zero();
  const Vector3d& p_b_o = m.params().p_b_o;
  if constexpr (kOdo) {
    c_i = parameters[bCi][0];
    if (!(c_i >= kMinScale)) return false;
    const double c_j = parameters[bCj][0];
    k = c_lin / c_i;
    RD = R_i_t * (p_j + R_j * p_b_o - p_i);
    D = RD - p_b_o;
    r.template segment<3>(kP) = k * D - c_lin * d.phi_unscaled;
    r(kC) = c_j - c_i;
  }
  if (!jacobians) return true;

  const Matrix3d Jr_inv = so3::rightJacobianInverse(r_theta);
  const Matrix3d I = Matrix3d::Identity();
  using Row6 = Eigen::Matrix<double, kRows, 6, Eigen::RowMajor>;
  using Row3 = Eigen::Matrix<double, kRows, 3, Eigen::RowMajor>;

  if (jacobians[bXi]) {
    Eigen::Map<Row6> J(jacobians[bXi]);
    J.setZero();
    J.template block<3, 3>(kA, 0) = -R_i_t;
    J.template block<3, 3>(kA, 3) = so3::hat(RA);
    J.template block<3, 3>(kB, 3) = so3::hat(RB);
    J.template block<3, 3>(kT, 3) = -Jr_inv * R_ij.transpose();
    if constexpr (kOdo) {
      J.template block<3, 3>(kP, 0) = -k * R_i_t;
      J.template block<3, 3>(kP, 3) = k * so3::hat(RD);
    }
  }
  if (jacobians[bVi]) {
    Eigen::Map<Row3> J(jacobians[bVi]);
    J.setZero();
    J.template block<3, 3>(kA, 0) = -R_i_t * dT;
    J.template block<3, 3>(kB, 0) = -R_i_t;
  }
  if (jacobians[bBi]) {
    Eigen::Map<Row6> J(jacobians[bBi]);
    J.setZero();
    J.template block<3, 3>(kA, 0) = -m.J_alpha_ba();
    J.template block<3, 3>(kA, 3) = -m.J_alpha_bg();
    J.template block<3, 3>(kB, 0) = -m.J_beta_ba();
    J.template block<3, 3>(kB, 3) = -m.J_beta_bg();
    const Vector3d dbg = bias_i.tail<3>() - m.biasLin().tail<3>();
    J.template block<3, 3>(kT, 3) =
        -Jr_inv * E.transpose() * so3::rightJacobian(m.J_gamma_bg() * dbg) * m.J_gamma_bg();
    J.template block<3, 3>(kBa, 0) = -I;
    J.template block<3, 3>(kBg, 3) = -I;
    if constexpr (kOdo) J.template block<3, 3>(kP, 3) = -c_lin * m.J_phi_bg();
  }
  if (jacobians[bXj]) {
    Eigen::Map<Row6> J(jacobians[bXj]);
    J.setZero();
    J.template block<3, 3>(kA, 0) = R_i_t;
    J.template block<3, 3>(kT, 3) = Jr_inv;
    if constexpr (kOdo) {
      J.template block<3, 3>(kP, 0) = k * R_i_t;
      J.template block<3, 3>(kP, 3) = -k * R_ij * so3::hat(p_b_o);
    }
  }
  if (jacobians[bVj]) {
    Eigen::Map<Row3> J(jacobians[bVj]);
    J.setZero();
    J.template block<3, 3>(kB, 0) = R_i_t;
  }
  if (jacobians[bBj]) {
    Eigen::Map<Row6> J(jacobians[bBj]);
    J.setZero();
    J.template block<3, 3>(kBa, 0) = I;
    J.template block<3, 3>(kBg, 3) = I;
  }
  if constexpr (kOdo) {
    if (jacobians[bCi]) {
      Eigen::Map<Eigen::Matrix<double, kRows, 1>> J(jacobians[bCi]);
      J.setZero();
      J.template segment<3>(kP) = -(k / c_i) * D;
      J(kC) = -1.0;
    }
    if (jacobians[bCj]) {
      Eigen::Map<Eigen::Matrix<double, kRows, 1>> J(jacobians[bCj]);
      J.setZero();
      J(kC) = 1.0;
    }
  }
  return true;
}

}  // namespace raillomer::factors
