#pragma once
// IMU/odometer preintegration between two keyframes i and j (paper eq. 5-8): the measurement
// half of the preintegration factor (the factor is imu_odom_factor.h). In the spirit of GTSAM's
// PreintegratedImuMeasurements: it accumulates samples, propagates the covariance of the deltas
// and keeps their bias Jacobians; the factor is a pure function of the states and this object.
// The derivation (residual, Jacobians, covariance, lever arm) is in docs/preintegration.md.
//
// Sensor models and conventions (docs/CONVENTIONS.md, paper eq. 5-6):
//   g^W = [0, 0, g] (W is ENU, g > 0). The accelerometer reads specific force,
//       a_hat = R_w_b^T (a_w + g^W) + b_a + n_a         (stationary IMU reads +g on its up axis)
//   so  a_w = R_w_b (a_hat - b_a - n_a) - g^W.
//       w_hat = w_b + b_g + n_g                          (body angular rate, rad/s)
//   Odometer: frame O with x along the track, mounted at R_b_o, lever arm p_b_o (O's origin in B).
//   Point O moves with v_o_w = v_w + R_w_b [w_b]x p_b_o. The odometer gives the SIGNED forward
//   speed of O along x_o (negative backward), scaled: c * s_hat = x_o^T R_w_o^T v_o_w + n_s (eq. 6).
//   Non-holonomic model (stated choice): the lateral (y_o) and vertical (z_o) velocity of O are
//   zero up to white noise, i.e. the 3-D velocity of O in O is
//       v_o = c * [s_hat, 0, 0] - eta,   eta ~ white, densities (forward, lateral, vertical).
//   The 3-D displacement phi therefore carries the non-holonomic constraint as well.
//
// Preintegrated quantities, all in B_i, at the linearization biases b_lin = [b_a, b_g]:
//   gamma = R_bi_bj,  beta = int gamma(t) (a_hat - b_a) dt,  alpha = double integral of the same,
//   phi_unscaled = int gamma(t) R_b_o [s_hat, 0, 0] dt   (the odometer scale c is NOT integrated:
//   phi is linear in c; the factor compares it with the states' displacement divided by c_i,
//   imu_odom_factor.h).
//   At the true states they satisfy (docs/preintegration.md):
//     alpha = R_i^T (p_j - p_i - v_i dT + 1/2 g^W dT^2)
//     beta  = R_i^T (v_j - v_i + g^W dT)
//     gamma = R_i^T R_j
//     c_i phi_unscaled = R_i^T (p_j + R_j p_b_o - p_i - R_i p_b_o)   (displacement of O in B_i)
//
// Integration scheme (stated): midpoint / trapezoid between consecutive samples,
//   w = (w_k + w_k+1)/2 - b_g, gamma' = gamma Exp(w dt),
//   f = (gamma (a_k - b_a) + gamma' (a_k+1 - b_a)) / 2, alpha' = alpha + beta dt + f dt^2/2,
//   beta' = beta + f dt, phi' = phi + (gamma u_k + gamma' u_k+1) dt / 2, u = R_b_o v_o_hat.
//   Local error O(dt^3), global O(dt^2): 1 s at 400 Hz on a smooth trajectory stays < 1e-5 m in
//   alpha (tested). The bias Jacobians are the exact derivatives of this discrete scheme.
//
// Covariance (19x19, residual order [alpha beta theta b_a b_g phi c]) is propagated jointly
// with the bias and scale random walks (their coupling into the deltas included), one step per
// sample pair, P' = F P F^T + Q_k, applied block-wise on the few non-identity blocks of F (the
// d = [alpha beta theta phi] and e = [b_a b_g c] partition). The continuous-to-discrete conversion happens in one place
// (discreteNoise in the .cc): a white-noise density sigma [unit/sqrt(Hz)] contributes
// sigma^2 dt to the integrated quantity per step (sample variance sigma^2/dt); a random walk
// sigma_w [unit/s/sqrt(Hz)] adds sigma_w^2 dt. The accelerometer term of one step uses the exact
// integrated-white-noise form [dt^3/3, dt^2/2; dt^2/2, dt] for (alpha, beta), so a single
// 2.5 ms step already gives a full-rank covariance.
//
// Re-integration policy: the factor never re-integrates. Call needsRepropagation(bias) and
// repropagate(bias, scale) between solves (ImuOdomFactor::relinearized does both for a factor).
//
// Hot path: integrate() uses fixed-size Eigen only. Samples are kept for re-integration in a
// buffer reserved at construction (params.reserve_samples); integrate() allocates only if a
// window holds more samples than reserved.
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::factors {

// Noise densities are continuous-time; units as written. Defaults are a mid-grade MEMS IMU and a
// wheel odometer; a rig's YAML (config/rigs) should set them.
struct ImuOdomParams {
  double gravity_mps2 = 9.81;                  // g in g^W = [0, 0, g], m/s^2
  double accel_noise_density = 2.0e-3;         // m/s^2/sqrt(Hz)  (velocity random walk)
  double gyro_noise_density = 2.0e-4;          // rad/s/sqrt(Hz)  (angle random walk)
  double accel_bias_random_walk = 4.0e-4;      // m/s^3/sqrt(Hz)  (b_a drift)
  double gyro_bias_random_walk = 2.0e-5;       // rad/s^2/sqrt(Hz) (b_g drift)

  bool use_odometer = true;                    // false: the IMU-only twin (residual 15, "w/o ODO")
  Eigen::Matrix3d R_b_o = Eigen::Matrix3d::Identity();  // odometer frame O in B
  Eigen::Vector3d p_b_o = Eigen::Vector3d::Zero();      // O's origin in B (lever arm), m
  double odom_speed_noise_density = 2.0e-2;    // forward speed, m/s/sqrt(Hz)
  double odom_lateral_noise_density = 1.0e-2;  // non-holonomic slack along y_o, m/s/sqrt(Hz)
  double odom_vertical_noise_density = 1.0e-2; // non-holonomic slack along z_o, m/s/sqrt(Hz)
  double odom_scale_random_walk = 1.0e-4;      // scale c drift, 1/sqrt(s)

  // Added to every diagonal entry of the residual covariance, in residual units^2 (m^2, (m/s)^2,
  // rad^2, ...). 1e-18 = (1 nm)^2: far below any real noise, it only keeps the whitening finite
  // when a user sets a density to zero or integrates no sample at all.
  double covariance_floor = 1.0e-18;
  // Re-integrate when the bias estimate moves this far from the linearization bias (max-norm).
  // The first-order correction error grows as |db|^2 dT^2; these keep it below the noise of a
  // 1 s interval with the default densities.
  double repropagate_accel_bias_threshold = 0.1;   // m/s^2
  double repropagate_gyro_bias_threshold = 0.01;   // rad/s
  int reserve_samples = 1024;                  // sample buffer reserved up front (2.5 s at 400 Hz)
};

class PreintegratedImuOdom {
 public:
  static constexpr int kAlpha = 0, kBeta = 3, kTheta = 6, kBa = 9, kBg = 12, kPhi = 15, kC = 18;
  static constexpr int kFullDim = 19;  // IMU+ODO residual; IMU-only is the first 15
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix19d = Eigen::Matrix<double, kFullDim, kFullDim>;

  // Starts at keyframe i with its first sample (acc, gyro, odometer) taken at t_i.
  // bias_lin = [b_a, b_g] (linearization point of the correction); scale_lin = c used only for
  // the covariance (phi itself is integrated unscaled). speed0_o is ignored when the odometer
  // is off. Throws std::invalid_argument on non-positive gravity or negative densities.
  PreintegratedImuOdom(const ImuOdomParams& params, const Vector6d& bias_lin, double scale_lin,
                       const Eigen::Vector3d& acc0_b, const Eigen::Vector3d& gyro0_b, double speed0_o);
  // The same with a 3-D odometer velocity of O in O (forward speed and the non-holonomic
  // pseudo-measurements, normally [s, 0, 0]); used by the Monte-Carlo test.
  PreintegratedImuOdom(const ImuOdomParams& params, const Vector6d& bias_lin, double scale_lin,
                       const Eigen::Vector3d& acc0_b, const Eigen::Vector3d& gyro0_b,
                       const Eigen::Vector3d& v0_o);

  // Adds the next sample, taken dt_s after the previous one. speed_o is the signed odometer
  // speed (ignored without odometer). Returns false, and integrates nothing, when dt_s <= 0 or a
  // value is not finite: the caller (which knows the file and line) reports it; the hot path
  // does not throw.
  bool integrate(double dt_s, const Eigen::Vector3d& acc_b, const Eigen::Vector3d& gyro_b, double speed_o);
  bool integrate(double dt_s, const Eigen::Vector3d& acc_b, const Eigen::Vector3d& gyro_b,
                 const Eigen::Vector3d& v_o);

  // True when bias is past the re-integration thresholds from biasLin().
  bool needsRepropagation(const Vector6d& bias) const;
  // Re-integrates the stored samples at a new linearization point.
  void repropagate(const Vector6d& bias_lin, double scale_lin);

  // First-order bias correction (GTSAM/Forster): with db = bias - biasLin(),
  //   alpha_c = alpha + J_alpha_ba db_a + J_alpha_bg db_g,  beta_c likewise,
  //   gamma_c = gamma Exp(J_gamma_bg db_g),  phi_c = phi_unscaled + J_phi_bg db_g.
  struct Corrected {
    Eigen::Vector3d alpha, beta, phi_unscaled;
    Eigen::Quaterniond gamma;
  };
  Corrected corrected(const Vector6d& bias) const;

  // Residual covariance (19x19 with odometer, else its leading 15x15) plus the floor.
  Eigen::MatrixXd residualCovariance() const;
  int residualDim() const { return params_.use_odometer ? kFullDim : kBa + 6; }

  const ImuOdomParams& params() const { return params_; }
  bool usesOdometer() const { return params_.use_odometer; }
  double deltaT() const { return dt_sum_; }
  int numSamples() const { return static_cast<int>(samples_.size()); }
  const Vector6d& biasLin() const { return bias_lin_; }
  double scaleLin() const { return scale_lin_; }
  const Eigen::Vector3d& alpha() const { return alpha_; }
  const Eigen::Vector3d& beta() const { return beta_; }
  const Eigen::Quaterniond& gamma() const { return gamma_; }
  const Eigen::Vector3d& phiUnscaled() const { return phi_; }
  const Eigen::Matrix3d& J_alpha_ba() const { return J_alpha_ba_; }
  const Eigen::Matrix3d& J_alpha_bg() const { return J_alpha_bg_; }
  const Eigen::Matrix3d& J_beta_ba() const { return J_beta_ba_; }
  const Eigen::Matrix3d& J_beta_bg() const { return J_beta_bg_; }
  const Eigen::Matrix3d& J_gamma_bg() const { return J_gamma_bg_; }
  const Eigen::Matrix3d& J_phi_bg() const { return J_phi_bg_; }
  // Full 19x19 covariance in residual order, without the floor (assembled from the blocks).
  Matrix19d covariance() const;

 private:
  struct Sample {
    double dt_s;  // time since the previous sample (0 for the first)
    Eigen::Vector3d acc_b, gyro_b, v_o;
  };
  void reset();
  void step(const Sample& s0, const Sample& s1);

  ImuOdomParams params_;
  Vector6d bias_lin_;
  double scale_lin_;
  std::vector<Sample> samples_;

  double dt_sum_ = 0.0;
  Eigen::Vector3d alpha_, beta_, phi_;
  Eigen::Quaterniond gamma_;
  Eigen::Matrix3d R_gamma_;  // R(gamma_), cached for the next step
  Eigen::Matrix3d J_alpha_ba_, J_alpha_bg_, J_beta_ba_, J_beta_bg_, J_gamma_bg_, J_phi_bg_;
  // Covariance kept in blocks: d = [alpha beta theta phi] (12), e = [b_a b_g c] (7). The
  // random-walk block P_ee stays diagonal (independent walks), so it is a vector.
  Eigen::Matrix<double, 12, 12> P_dd_;
  Eigen::Matrix<double, 12, 7> P_de_;
  Eigen::Matrix<double, 7, 1> p_ee_;
};

}  // namespace raillomer::factors
