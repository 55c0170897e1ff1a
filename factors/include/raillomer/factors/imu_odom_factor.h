#pragma once
// IMU/odometer preintegration factor (paper eq. 9) between keyframes i and j, over a
// PreintegratedImuOdom measurement (preintegrated_imu_odom.h; derivation in
// docs/preintegration.md).
//
// Blocks, with odometer:   x_i v_i b_i c_i x_j v_j b_j c_j     residual 19
//          IMU-only twin:  x_i v_i b_i     x_j v_j b_j         residual 15 (the first 15 rows)
// (pose [p q] 7/6 right perturbation, v_w 3, b = [b_a, b_g] 6, odometer scale c 1). The IMU-only
// twin is the same class over a measurement with params.use_odometer = false, so "w/o ODO"
// removes exactly the rows d_phi, d_c and the c blocks, nothing else.
//
// Residual, with dT = t_j - t_i, g^W = [0, 0, g], db = b_i - b_lin and the corrected deltas
// (alpha_c, beta_c, gamma_c, phi_c) = measurement().corrected(b_i):
//   r_alpha = R_i^T (p_j - p_i - v_i dT + 1/2 g^W dT^2) - alpha_c
//   r_beta  = R_i^T (v_j - v_i + g^W dT) - beta_c
//   r_theta = Log(gamma_c^T R_i^T R_j)                  (3-D Log, exact at any angle)
//   r_ba    = b_a,j - b_a,i      r_bg = b_g,j - b_g,i
//   r_phi   = (c_lin / c_i) D - c_lin phi_c,   D = R_i^T (p_j + R_j p_b_o - p_i) - p_b_o
//   r_c     = c_j - c_i
// with c_lin = measurement().scaleLin(), the scale at which the covariance was propagated.
// Departures from the paper's eq. 9: (1) r_theta is Log(.) instead of 2 vec(q_i^-1 q_j gamma^-1),
// which is only small-angle exact and puts the error on the other side; (2) r_phi keeps BOTH
// lever-arm terms: the odometer integrates the velocity of point O = p + R p_b_o, so the
// displacement it sees is R_i^T ((p_j + R_j p_b_o) - (p_i + R_i p_b_o)); the paper's single
// term R_j p_b_o omits -R_i p_b_o (a constant 1-2 m bias for a real lever arm); (3) the scale
// multiplies the unscaled integral (phi linear in c) instead of being integrated in; (4) r_phi
// compares D / c_i with the measured integral, i.e. in the odometer's own (measured) units,
// times the constant c_lin so that at c_i = c_lin it equals D - c_i phi_c with the covariance
// propagated at c_lin. The form D - c_i phi_c has d r / d c = -phi_c, the MEASURED integral:
// at standstill phi_c is pure noise, and least squares then shrinks c towards 0 (errors in
// variables: on the simulated twins the estimate fell 4-8 % below its prior over the 10-20 s
// dwells before the train moved). Here d r / d c = -c_lin D / c_i^2 comes from the states, which a standstill
// holds at D = 0, so a standstill says nothing about c (test "standstill leaves the odometer
// scale at its prior ...").
// c_i < kMinScale is rejected (evaluate returns false: the solver shortens the step).
//
// Jacobians (tangent order; E = gamma_c^T R_i^T R_j, Jr^-1 = Jr^-1(r_theta), A, B, D the
// bracketed vectors of r_alpha, r_beta, r_phi; R (+) d = R Exp(d) => (R Exp(d))^T y ~= R^T y +
// [R^T y]x d):
//   x_i: r_alpha [-R_i^T, [R_i^T A]x]   r_beta [0, [R_i^T B]x]   r_theta [0, -Jr^-1 R_j^T R_i]
//        r_phi   k [-R_i^T, [RD]x]   (k = c_lin / c_i, RD = D + p_b_o)
//   v_i: r_alpha -R_i^T dT   r_beta -R_i^T
//   b_i: r_alpha [-J_alpha_ba, -J_alpha_bg]  r_beta [-J_beta_ba, -J_beta_bg]
//        r_theta [0, -Jr^-1 E^T Jr(J_gamma_bg db_g) J_gamma_bg]  r_ba [-I, 0]  r_bg [0, -I]
//        r_phi   [0, -c_lin J_phi_bg]
//   c_i: r_phi -(k / c_i) D    r_c -1
//   x_j: r_alpha [R_i^T, 0]   r_theta [0, Jr^-1]   r_phi k [R_i^T, -R_i^T R_j [p_b_o]x]
//   v_j: r_beta R_i^T     b_j: r_ba [I, 0], r_bg [0, I]     c_j: r_c 1
//
// Noise model: NoiseModel::covariance of the measurement's propagated covariance (including the
// bias and scale random walks over dT and the stated floor). The factor is immutable: it never
// re-integrates; relinearized() returns a new factor over a re-integrated copy.
#include <cstdint>
#include <memory>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/factors/preintegrated_imu_odom.h"
#include "raillomer/graph/factor.h"
#include "raillomer/graph/so3.h"

namespace raillomer::factors {

class ImuOdomFactor final : public Factor {
 public:
  using Vector6d = PreintegratedImuOdom::Vector6d;
  static constexpr double kMinScale = 0.01;  // r_phi divides by c_i (a wheel scale is ~1)

  // Keyframe indices i, j: blocks X(i) V(i) B(i) [C(i)] X(j) V(j) B(j) [C(j)].
  ImuOdomFactor(std::uint64_t i, std::uint64_t j, std::shared_ptr<const PreintegratedImuOdom> measurement,
                RobustKernelPtr robust = nullptr);

  std::string name() const override {
    return measurement_->usesOdometer() ? "imu_odom_preintegration" : "imu_preintegration";
  }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  const PreintegratedImuOdom& measurement() const { return *measurement_; }
  const std::shared_ptr<const PreintegratedImuOdom>& measurementPtr() const { return measurement_; }
  std::uint64_t indexI() const { return i_; }
  std::uint64_t indexJ() const { return j_; }

  // Re-integration policy, outside any solve: when b_i has left the measurement's threshold box,
  // build a new factor over a re-integrated copy (linearized at b_i, covariance at scale c_i).
  bool needsRelinearization(const Vector6d& bias_i) const { return measurement_->needsRepropagation(bias_i); }
  std::shared_ptr<ImuOdomFactor> relinearized(const Vector6d& bias_i, double scale_i) const;

  // The same residual templated on the scalar, on the same ambient blocks (pose 7, v 3, bias 6,
  // scale 1): the AutoDiff reference used by the tests and the benchmark. Not the hot path.
  template <typename T>
  bool residualTemplated(const T* const* parameters, T* residual) const;

 private:
  template <int kRows>
  bool evaluateImpl(const double* const* parameters, double* residual, double** jacobians) const;

  std::uint64_t i_, j_;
  std::shared_ptr<const PreintegratedImuOdom> measurement_;
};

template <typename T>
bool ImuOdomFactor::residualTemplated(const T* const* parameters, T* residual) const {
  using V3 = Eigen::Matrix<T, 3, 1>;
  using Q = Eigen::Quaternion<T>;
  const PreintegratedImuOdom& m = *measurement_;
  const bool odo = m.usesOdometer();
  const int j0 = odo ? 4 : 3;  // first block of state j
  const Eigen::Map<const V3> p_i(parameters[0]);
  const Eigen::Map<const Q> q_i(parameters[0] + 3);
  const Eigen::Map<const V3> v_i(parameters[1]);
  const Eigen::Map<const V3> ba_i(parameters[2]);
  const Eigen::Map<const V3> bg_i(parameters[2] + 3);
  const Eigen::Map<const V3> p_j(parameters[j0]);
  const Eigen::Map<const Q> q_j(parameters[j0] + 3);
  const Eigen::Map<const V3> v_j(parameters[j0 + 1]);
  const Eigen::Map<const V3> ba_j(parameters[j0 + 2]);
  const Eigen::Map<const V3> bg_j(parameters[j0 + 2] + 3);

  const V3 dba = ba_i - m.biasLin().head<3>().cast<T>();
  const V3 dbg = bg_i - m.biasLin().tail<3>().cast<T>();
  const V3 alpha_c = m.alpha().cast<T>() + m.J_alpha_ba().cast<T>() * dba + m.J_alpha_bg().cast<T>() * dbg;
  const V3 beta_c = m.beta().cast<T>() + m.J_beta_ba().cast<T>() * dba + m.J_beta_bg().cast<T>() * dbg;
  const Q gamma_c = m.gamma().cast<T>() * so3::expQuat<T>(V3(m.J_gamma_bg().cast<T>() * dbg));

  const T dT(m.deltaT());
  const V3 g(T(0), T(0), T(m.params().gravity_mps2));
  const Eigen::Matrix<T, 3, 3> R_i_t = q_i.toRotationMatrix().transpose();
  Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, 1>> r(residual, m.residualDim());
  r.template segment<3>(0) = R_i_t * (p_j - p_i - v_i * dT + T(0.5) * g * dT * dT) - alpha_c;
  r.template segment<3>(3) = R_i_t * (v_j - v_i + g * dT) - beta_c;
  r.template segment<3>(6) = so3::logQuat<T>(gamma_c.conjugate() * q_i.conjugate() * q_j);
  r.template segment<3>(9) = ba_j - ba_i;
  r.template segment<3>(12) = bg_j - bg_i;
  if (odo) {
    const T c_i = parameters[3][0];
    const T c_j = parameters[7][0];
    if (!(c_i >= T(kMinScale))) return false;
    const T c_lin(m.scaleLin());
    const V3 p_b_o = m.params().p_b_o.cast<T>();
    const V3 phi_c = m.phiUnscaled().cast<T>() + m.J_phi_bg().cast<T>() * dbg;
    const V3 D = R_i_t * (p_j + q_j.toRotationMatrix() * p_b_o - p_i) - p_b_o;
    r.template segment<3>(15) = (c_lin / c_i) * D - c_lin * phi_c;
    r(18) = c_j - c_i;
  }
  return true;
}

}  // namespace raillomer::factors
