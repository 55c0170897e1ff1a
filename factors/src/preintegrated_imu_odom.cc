#include "raillomer/factors/preintegrated_imu_odom.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Matrix19d = PreintegratedImuOdom::Matrix19d;
constexpr int kAlpha = PreintegratedImuOdom::kAlpha;
constexpr int kBeta = PreintegratedImuOdom::kBeta;
constexpr int kTheta = PreintegratedImuOdom::kTheta;
constexpr int kBa = PreintegratedImuOdom::kBa;
constexpr int kPhi = PreintegratedImuOdom::kPhi;
constexpr int kC = PreintegratedImuOdom::kC;

void requireNonNegative(double value, const char* key) {
  if (!(value >= 0.0) || !std::isfinite(value))
    throw std::invalid_argument(std::string("ImuOdomParams.") + key + " = " + std::to_string(value) +
                                ": expected a finite value >= 0");
}

// Block offsets inside d = [alpha beta theta phi] (12) and e = [b_a b_g c] (7).
constexpr int dA = 0, dB = 3, dT = 6, dP = 9;
constexpr int eBa = 0, eBg = 3, eC = 6;
using Matrix12d = Eigen::Matrix<double, 12, 12>;
using Matrix12x7d = Eigen::Matrix<double, 12, 7>;

// Applies the d-rows of F (alpha += dt beta + F_at theta, beta += F_bt theta, theta = F_tt theta,
// phi += F_pt theta) to the rows of X in place: X <- A X. F_at = dt/2 F_bt, so one product serves
// both rows.
template <typename Mat>
void applyRowsA(double dt, const Matrix3d& F_bt, const Matrix3d& F_tt, const Matrix3d& F_pt, Mat& X) {
  constexpr int n = Mat::ColsAtCompileTime;
  const Eigen::Matrix<double, 3, n> t = X.template middleRows<3>(dT);
  const Eigen::Matrix<double, 3, n> y = F_bt * t;
  X.template middleRows<3>(dA) += dt * X.template middleRows<3>(dB) + (0.5 * dt) * y;
  X.template middleRows<3>(dB) += y;
  X.template middleRows<3>(dP).noalias() += F_pt * t;
  X.template middleRows<3>(dT).noalias() = F_tt * t;
}

// The same on the columns: X <- X A^T (X is 12x12).
void applyColsAt(double dt, const Matrix3d& F_bt, const Matrix3d& F_tt, const Matrix3d& F_pt, Matrix12d& X) {
  const Eigen::Matrix<double, 12, 3> t = X.middleCols<3>(dT);
  const Eigen::Matrix<double, 12, 3> y = t * F_bt.transpose();
  X.middleCols<3>(dA) += dt * X.middleCols<3>(dB) + (0.5 * dt) * y;
  X.middleCols<3>(dB) += y;
  X.middleCols<3>(dP).noalias() += t * F_pt.transpose();
  X.middleCols<3>(dT).noalias() = t * F_tt.transpose();
}

// The one place where continuous-time densities become per-step variances. A white-noise
// density sigma [unit/sqrt(Hz)] held over a step of dt s: the sample variance is sigma^2/dt,
// its integral over the step has variance sigma^2 dt. A random walk sigma_w [unit/s/sqrt(Hz)]
// moves the state by a variance sigma_w^2 dt per step.
struct DiscreteNoise {
  double gyro_sample_var;   // (rad/s)^2, variance of one step's mean angular-rate noise
  double accel_int_var;     // (m/s)^2 per step: sigma_a^2 dt (integrated white noise)
  Vector3d odom_int_var;    // m^2 per step: sigma_o^2 dt per O axis (integrated velocity noise)
  double ba_var, bg_var, c_var;  // random-walk increments per step
};

DiscreteNoise discreteNoise(const ImuOdomParams& p, double dt) {
  DiscreteNoise n;
  n.gyro_sample_var = p.gyro_noise_density * p.gyro_noise_density / dt;
  n.accel_int_var = p.accel_noise_density * p.accel_noise_density * dt;
  n.odom_int_var = Vector3d(p.odom_speed_noise_density * p.odom_speed_noise_density,
                            p.odom_lateral_noise_density * p.odom_lateral_noise_density,
                            p.odom_vertical_noise_density * p.odom_vertical_noise_density) *
                   dt;
  n.ba_var = p.accel_bias_random_walk * p.accel_bias_random_walk * dt;
  n.bg_var = p.gyro_bias_random_walk * p.gyro_bias_random_walk * dt;
  n.c_var = p.odom_scale_random_walk * p.odom_scale_random_walk * dt;
  return n;
}

}  // namespace

PreintegratedImuOdom::PreintegratedImuOdom(const ImuOdomParams& params, const Vector6d& bias_lin, double scale_lin,
                                           const Vector3d& acc0_b, const Vector3d& gyro0_b, double speed0_o)
    : PreintegratedImuOdom(params, bias_lin, scale_lin, acc0_b, gyro0_b, Vector3d(speed0_o, 0.0, 0.0)) {}

PreintegratedImuOdom::PreintegratedImuOdom(const ImuOdomParams& params, const Vector6d& bias_lin, double scale_lin,
                                           const Vector3d& acc0_b, const Vector3d& gyro0_b, const Vector3d& v0_o)
    : params_(params), bias_lin_(bias_lin), scale_lin_(scale_lin) {
  if (!(params.gravity_mps2 > 0.0) || !std::isfinite(params.gravity_mps2))
    throw std::invalid_argument("ImuOdomParams.gravity_mps2 = " + std::to_string(params.gravity_mps2) +
                                ": expected g > 0 (g^W = [0, 0, g], ENU)");
  requireNonNegative(params.accel_noise_density, "accel_noise_density");
  requireNonNegative(params.gyro_noise_density, "gyro_noise_density");
  requireNonNegative(params.accel_bias_random_walk, "accel_bias_random_walk");
  requireNonNegative(params.gyro_bias_random_walk, "gyro_bias_random_walk");
  requireNonNegative(params.odom_speed_noise_density, "odom_speed_noise_density");
  requireNonNegative(params.odom_lateral_noise_density, "odom_lateral_noise_density");
  requireNonNegative(params.odom_vertical_noise_density, "odom_vertical_noise_density");
  requireNonNegative(params.odom_scale_random_walk, "odom_scale_random_walk");
  requireNonNegative(params.covariance_floor, "covariance_floor");
  // 1e-9: a rotation read from a calibration file with 9+ significant digits passes; a
  // transposed or scaled matrix (error O(1)) does not.
  const double ortho_error = (params.R_b_o.transpose() * params.R_b_o - Eigen::Matrix3d::Identity()).norm();
  if (!(ortho_error < 1e-9) || !(params.R_b_o.determinant() > 0.0))
    throw std::invalid_argument(
        "ImuOdomParams.R_b_o: expected a rotation matrix (R^T R = I, det +1), got |R^T R - I| = " +
        std::to_string(ortho_error));
  if (!params.p_b_o.allFinite()) throw std::invalid_argument("ImuOdomParams.p_b_o: expected a finite lever arm in m");
  if (params.reserve_samples > 0) samples_.reserve(static_cast<size_t>(params.reserve_samples));
  samples_.push_back(Sample{0.0, acc0_b, gyro0_b, params.use_odometer ? v0_o : Vector3d::Zero()});
  reset();
}

void PreintegratedImuOdom::reset() {
  dt_sum_ = 0.0;
  alpha_.setZero();
  beta_.setZero();
  phi_.setZero();
  gamma_.setIdentity();
  R_gamma_.setIdentity();
  J_alpha_ba_.setZero();
  J_alpha_bg_.setZero();
  J_beta_ba_.setZero();
  J_beta_bg_.setZero();
  J_gamma_bg_.setZero();
  J_phi_bg_.setZero();
  P_dd_.setZero();
  P_de_.setZero();
  p_ee_.setZero();
}

bool PreintegratedImuOdom::integrate(double dt_s, const Vector3d& acc_b, const Vector3d& gyro_b, double speed_o) {
  return integrate(dt_s, acc_b, gyro_b, Vector3d(speed_o, 0.0, 0.0));
}

bool PreintegratedImuOdom::integrate(double dt_s, const Vector3d& acc_b, const Vector3d& gyro_b, const Vector3d& v_o) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s) || !acc_b.allFinite() || !gyro_b.allFinite() || !v_o.allFinite())
    return false;
  samples_.push_back(Sample{dt_s, acc_b, gyro_b, params_.use_odometer ? v_o : Vector3d::Zero()});
  const size_t n = samples_.size();
  step(samples_[n - 2], samples_[n - 1]);
  return true;
}

bool PreintegratedImuOdom::needsRepropagation(const Vector6d& bias) const {
  const Vector6d d = bias - bias_lin_;
  return d.head<3>().cwiseAbs().maxCoeff() > params_.repropagate_accel_bias_threshold ||
         d.tail<3>().cwiseAbs().maxCoeff() > params_.repropagate_gyro_bias_threshold;
}

void PreintegratedImuOdom::repropagate(const Vector6d& bias_lin, double scale_lin) {
  bias_lin_ = bias_lin;
  scale_lin_ = scale_lin;
  reset();
  for (size_t k = 1; k < samples_.size(); ++k) step(samples_[k - 1], samples_[k]);
}

void PreintegratedImuOdom::step(const Sample& s0, const Sample& s1) {
  using so3::hat;
  const double dt = s1.dt_s;
  const Vector3d b_a = bias_lin_.head<3>();
  const Vector3d b_g = bias_lin_.tail<3>();

  // Rotation: midpoint rate over the step. Ra = R(gamma) is cached from the previous step.
  const Vector3d w_dt = (0.5 * (s0.gyro_b + s1.gyro_b) - b_g) * dt;
  const Eigen::Quaterniond dq = so3::expQuat<double>(w_dt);
  const Matrix3d dR = dq.toRotationMatrix();
  const Matrix3d Jr = so3::rightJacobian(w_dt);
  const Matrix3d& Ra = R_gamma_;
  Eigen::Quaterniond gamma_next = gamma_ * dq;
  gamma_next.normalize();
  const Matrix3d Rb = gamma_next.toRotationMatrix();

  // Specific force (trapezoid) and odometer velocity of O in B_i.
  const Vector3d Ra_a0 = Ra * (s0.acc_b - b_a);
  const Vector3d Rb_a1 = Rb * (s1.acc_b - b_a);
  const Vector3d f = 0.5 * (Ra_a0 + Rb_a1);
  const Vector3d Ra_u0 = Ra * (params_.R_b_o * s0.v_o);
  const Vector3d Rb_u1 = Rb * (params_.R_b_o * s1.v_o);
  const Vector3d dphi = 0.5 * (Ra_u0 + Rb_u1) * dt;
  const Matrix3d Rm = 0.5 * (Ra + Rb);
  const Matrix3d RbJr = Rb * Jr;
  const double dt2 = dt * dt;
  // Identities used below (R [a]x = [R a]x R, Rb dR^T = Ra):
  //   Ra [a0]x + Rb [a1]x dR^T = [Ra a0 + Rb a1]x Ra,   Rb [a1]x Jr = [Rb a1]x Rb Jr.

  // ---- Covariance: P' = F P F^T + Q, F = [A B_e; 0 I] on (d, e) (docs/preintegration.md).
  const Matrix3d dRt = dR.transpose();
  const Matrix3d df_dtheta = -hat(f) * Ra;                  // -1/2 (Ra [a0]x + Rb [a1]x dR^T)
  const Matrix3d df_dbg = (0.5 * dt) * hat(Rb_a1) * RbJr;  // through theta' = dR^T theta - Jr dt dbg
  const Matrix3d F_bt = df_dtheta * dt;
  // (alpha row: F_at = 1/2 df_dtheta dt^2 = dt/2 F_bt, applied inside applyRowsA.)
  const Matrix3d F_pt = -scale_lin_ * hat(dphi) * Ra;  // -1/2 (Ra [U0]x + Rb [U1]x dR^T) dt, U = c u
  // B_e blocks (d rows x e columns).
  const Matrix3d Be_a_ba = -0.5 * Rm * dt2, Be_b_ba = -Rm * dt;
  const Matrix3d Be_a_bg = 0.5 * df_dbg * dt2, Be_b_bg = df_dbg * dt, Be_t_bg = -Jr * dt;
  const Matrix3d Be_p_bg = (0.5 * scale_lin_ * dt2) * hat(Rb_u1) * RbJr;
  const Vector3d& Be_p_c = dphi;

  const DiscreteNoise q = discreteNoise(params_, dt);
  // X = A P_de, Z = X + B_e P_ee / 2; then P_dd' = A P_dd A^T + Z B_e^T + B_e Z^T and
  // P_de' = X + B_e P_ee (the cross terms of F P F^T with P_ee diagonal). P_dd_ holds an
  // unsymmetrized S with P_dd = (S + S^T)/2: the passes are linear, so adding 2 Z B_e^T to S adds
  // Z B_e^T + B_e Z^T to P_dd without forming a transpose on this hot path.
  // The gyro noise of the step (sample variance q_g) enters exactly like a b_g error with
  // covariance q_g I, G_g = B_e[:, b_g]: adding q_g B_e[:, b_g] to 2 Z[:, b_g] adds
  // q_g G_g G_g^T to P_dd, with no separate product.
  applyRowsA(dt, F_bt, dRt, F_pt, P_de_);
  Matrix12x7d BeP;  // B_e P_ee
  BeP.block<3, 3>(dA, eBa) = Be_a_ba * p_ee_.segment<3>(eBa).asDiagonal();
  BeP.block<3, 3>(dB, eBa) = Be_b_ba * p_ee_.segment<3>(eBa).asDiagonal();
  BeP.block<6, 3>(dT, eBa).setZero();
  BeP.block<3, 3>(dA, eBg) = Be_a_bg * p_ee_.segment<3>(eBg).asDiagonal();
  BeP.block<3, 3>(dB, eBg) = Be_b_bg * p_ee_.segment<3>(eBg).asDiagonal();
  BeP.block<3, 3>(dT, eBg) = Be_t_bg * p_ee_.segment<3>(eBg).asDiagonal();
  BeP.block<3, 3>(dP, eBg) = Be_p_bg * p_ee_.segment<3>(eBg).asDiagonal();
  BeP.block<9, 1>(dA, eC).setZero();
  BeP.block<3, 1>(dP, eC) = Be_p_c * p_ee_(eC);
  Matrix12x7d Z2 = 2.0 * P_de_ + BeP;  // 2 Z
  Z2.block<3, 3>(dA, eBg) += q.gyro_sample_var * Be_a_bg;
  Z2.block<3, 3>(dB, eBg) += q.gyro_sample_var * Be_b_bg;
  Z2.block<3, 3>(dT, eBg) += q.gyro_sample_var * Be_t_bg;
  Z2.block<3, 3>(dP, eBg) += q.gyro_sample_var * Be_p_bg;
  applyRowsA(dt, F_bt, dRt, F_pt, P_dd_);
  applyColsAt(dt, F_bt, dRt, F_pt, P_dd_);
  // 2 Z B_e^T by column blocks; B_e's alpha and beta blocks share the factors Rm and df_dbg.
  const Eigen::Matrix<double, 12, 3> ZDR = Z2.middleCols<3>(eBg).lazyProduct(df_dbg.transpose()) -
                                           Z2.middleCols<3>(eBa).lazyProduct(Rm.transpose());
  P_dd_.middleCols<3>(dA) += (0.5 * dt2) * ZDR;
  P_dd_.middleCols<3>(dB) += dt * ZDR;
  P_dd_.middleCols<3>(dT).noalias() += Z2.middleCols<3>(eBg).lazyProduct(Be_t_bg.transpose());
  P_dd_.middleCols<3>(dP).noalias() += Z2.middleCols<3>(eBg).lazyProduct(Be_p_bg.transpose());
  P_dd_.middleCols<3>(dP).noalias() += Z2.col(eC) * Be_p_c.transpose();
  P_de_ += BeP;

  // Accelerometer noise, exact integrated white noise for (alpha, beta) over the step.
  const Matrix3d S = q.accel_int_var * (Rm * Rm.transpose());
  P_dd_.block<3, 3>(dA, dA) += S * (dt2 / 3.0);
  P_dd_.block<3, 3>(dA, dB) += S * (0.5 * dt);
  P_dd_.block<3, 3>(dB, dA) += S * (0.5 * dt);
  P_dd_.block<3, 3>(dB, dB) += S;
  if (params_.use_odometer) {
    const Matrix3d RmRbo = Rm * params_.R_b_o;
    P_dd_.block<3, 3>(dP, dP).noalias() += RmRbo * q.odom_int_var.asDiagonal() * RmRbo.transpose();
  }
  p_ee_.segment<3>(eBa).array() += q.ba_var;
  p_ee_.segment<3>(eBg).array() += q.bg_var;
  p_ee_(eC) += q.c_var;

  // ---- Bias Jacobians: exact derivatives of the discrete scheme (old values on the right).
  //   d(R a)/db_g = -R [a]x J = -[R a]x R J.
  const Matrix3d J_gamma_next = dRt * J_gamma_bg_ - Jr * dt;
  const Matrix3d RaJ = Ra * J_gamma_bg_;
  const Matrix3d RbJ = Rb * J_gamma_next;
  const Matrix3d df_dbg_total = -0.5 * (hat(Ra_a0) * RaJ + hat(Rb_a1) * RbJ);
  J_alpha_ba_ += J_beta_ba_ * dt - (0.5 * dt2) * Rm;
  J_alpha_bg_ += J_beta_bg_ * dt + (0.5 * dt2) * df_dbg_total;
  J_beta_ba_ -= Rm * dt;
  J_beta_bg_ += df_dbg_total * dt;
  J_phi_bg_ -= (0.5 * dt) * (hat(Ra_u0) * RaJ + hat(Rb_u1) * RbJ);
  J_gamma_bg_ = J_gamma_next;
  R_gamma_ = Rb;

  // ---- Deltas.
  alpha_ += beta_ * dt + 0.5 * f * dt2;
  beta_ += f * dt;
  phi_ += dphi;
  gamma_ = gamma_next;
  dt_sum_ += dt;
}

PreintegratedImuOdom::Corrected PreintegratedImuOdom::corrected(const Vector6d& bias) const {
  const Vector3d dba = bias.head<3>() - bias_lin_.head<3>();
  const Vector3d dbg = bias.tail<3>() - bias_lin_.tail<3>();
  Corrected c;
  c.alpha = alpha_ + J_alpha_ba_ * dba + J_alpha_bg_ * dbg;
  c.beta = beta_ + J_beta_ba_ * dba + J_beta_bg_ * dbg;
  c.gamma = gamma_ * so3::expQuat<double>(J_gamma_bg_ * dbg);
  c.phi_unscaled = phi_ + J_phi_bg_ * dbg;
  return c;
}

PreintegratedImuOdom::Matrix19d PreintegratedImuOdom::covariance() const {
  // d = [alpha beta theta phi] -> residual rows 0..8 and 15..17; e = [b_a b_g c] -> 9..14, 18.
  const int d_to_r[4] = {kAlpha, kBeta, kTheta, kPhi};
  Matrix19d P = Matrix19d::Zero();
  const Eigen::Matrix<double, 12, 12> P_dd = 0.5 * (P_dd_ + P_dd_.transpose());  // see step()
  for (int bi = 0; bi < 4; ++bi) {
    for (int bj = 0; bj < 4; ++bj) P.block<3, 3>(d_to_r[bi], d_to_r[bj]) = P_dd.block<3, 3>(3 * bi, 3 * bj);
    P.block<3, 6>(d_to_r[bi], kBa) = P_de_.block<3, 6>(3 * bi, 0);
    P.block<3, 1>(d_to_r[bi], kC) = P_de_.block<3, 1>(3 * bi, 6);
  }
  for (int bi = 0; bi < 4; ++bi) {
    P.block<6, 3>(kBa, d_to_r[bi]) = P_de_.block<3, 6>(3 * bi, 0).transpose();
    P.block<1, 3>(kC, d_to_r[bi]) = P_de_.block<3, 1>(3 * bi, 6).transpose();
  }
  P.diagonal().segment<6>(kBa) = p_ee_.head<6>();
  P(kC, kC) = p_ee_(6);
  return P;
}

Eigen::MatrixXd PreintegratedImuOdom::residualCovariance() const {
  const int n = residualDim();
  Eigen::MatrixXd S = covariance().topLeftCorner(n, n);
  S = 0.5 * (S + S.transpose());  // exact symmetry for the Cholesky in NoiseModel::covariance
  S.diagonal().array() += params_.covariance_floor;
  return S;
}

}  // namespace raillomer::factors
