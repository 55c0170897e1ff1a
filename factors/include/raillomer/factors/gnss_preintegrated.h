#pragma once
// GNSS fix between keyframes through partial preintegration (the paper's GNSS equation,
// printed as the second eq. (16) in Sec. IV-D), with the antenna lever arm.
//
// A fix z_w (antenna position in W, local ENU) at time t_g in [t_k, t_{k+1}) is related to
// keyframe state k through the IMU preintegration from t_k to t_g ("partial" deltas alpha_kg,
// gamma_kg in B_k, dt = t_g - t_k). With g^W = [0, 0, g] and a_w = R (a_hat - b_a) - g^W
// (the accelerometer reads specific force), the antenna position at t_g is predicted as
//     p_ant(t_g) = p_k + v_k dt - 1/2 g^W dt^2 + R_k alpha_kg + R_k Gamma_kg p_b_ant
// and the residual (3-D, metres, in W) is
//     r = p_ant(t_g) - z_w.
// Variants (same class, chosen by the constructor):
//     "gnss_preintegrated"      blocks {x_k, v_k}        deltas used as given (bias at ba0, bg0)
//     "gnss_preintegrated_bias" blocks {x_k, v_k, b_k}   deltas corrected to first order in the
//                                                        bias b_k = [b_a, b_g] (vector 6):
//     alpha(b) = alpha + dalpha_dba (b_a - ba0) + dalpha_dbg (b_g - bg0)
//     Gamma(b) = Gamma Exp(dgamma_dbg (b_g - bg0))
//
// Departures from the paper, and why: the paper writes the residual in B_k and compares it
// with alpha_{k,k+1}: R_k^T (z - p_ant_offset - p_k + 1/2 g dt^2 - v_k dt) - alpha. That
// mixes the lever arm in W with a body-frame delta (p_W^B is a constant in W there, which is
// only right for a non-rotating vehicle), uses the full-interval alpha for a fix that is not
// at t_{k+1}, and puts the fix noise (naturally given in ENU) into B_k. We (1) use the partial
// deltas to t_g, (2) rotate the lever arm with the body at t_g (R_k Gamma_kg p_b_ant), and
// (3) state the residual in W, where the fix covariance lives. With p_b_ant = 0 and t_g =
// t_{k+1}, R_k times the paper's residual is -r.
//
// Noise model (combinedCovariance below): Sigma = Sigma_fix (W) + R_k Sigma_alpha R_k^T, the
// fix covariance plus the propagated preintegration position covariance (in B_k) rotated into
// W, with R_k the estimate at the time the factor is built. Like a preintegration factor's
// covariance it is then held fixed (the solver needs a constant metric; R_k changes little in
// one window and an isotropic Sigma_alpha makes it rotation independent). The partial
// rotation uncertainty's effect through the lever arm (|p_b_ant| * sigma_theta, millimetres)
// is not in the struct and is left out.
//
// Jacobians (right perturbation, tangent [dp, dtheta]; w = alpha(b) + Gamma(b) p_b_ant):
//     dr/ddp_k = I                      dr/ddtheta_k = -R_k [w]x
//     dr/dv_k  = dt I
//     dr/db_a  = R_k dalpha_dba
//     dr/db_g  = R_k (dalpha_dbg - Gamma(b) [p_b_ant]x Jr(phi) dgamma_dbg),  phi = dgamma_dbg (b_g - bg0)
//       (d(Exp(phi) v)/dphi = -Exp(phi) [v]x Jr(phi)).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

// Preintegrated deltas from keyframe time t_k to the fix time t_g, as plain inputs (filled from
// the IMU/odometer preintegration measurement, which this header does not depend on).
struct PartialPreintegration {
  double dt = 0.0;                                           // t_g - t_k, s
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();           // position delta in B_k, m
  Eigen::Quaterniond gamma = Eigen::Quaterniond::Identity(); // rotation B_k <- B(t_g)
  Eigen::Matrix3d dalpha_dba = Eigen::Matrix3d::Zero();      // s^2
  Eigen::Matrix3d dalpha_dbg = Eigen::Matrix3d::Zero();      // m s / rad
  Eigen::Matrix3d dgamma_dbg = Eigen::Matrix3d::Zero();      // s (right-perturbation Jacobian)
  Eigen::Vector3d ba0 = Eigen::Vector3d::Zero();             // linearization biases, m/s^2, rad/s
  Eigen::Vector3d bg0 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_alpha = Eigen::Matrix3d::Zero();       // covariance of alpha in B_k, m^2
};

class GnssPreintegratedFactor final : public Factor {
 public:
  // Without a bias block. gravity_mps2 is g in g^W = [0, 0, g] (from the rig config).
  // Throws std::invalid_argument for dt < 0 or non-finite, gravity <= 0, or a zero gamma.
  GnssPreintegratedFactor(Key pose_k, Key velocity_k, const PartialPreintegration& pre, const Eigen::Vector3d& z_w,
                          const Eigen::Vector3d& p_b_ant, double gravity_mps2, NoiseModelPtr noise,
                          RobustKernelPtr robust = nullptr);
  // With the bias block b_k = [b_a, b_g] (6).
  GnssPreintegratedFactor(Key pose_k, Key velocity_k, Key bias_k, const PartialPreintegration& pre,
                          const Eigen::Vector3d& z_w, const Eigen::Vector3d& p_b_ant, double gravity_mps2,
                          NoiseModelPtr noise, RobustKernelPtr robust = nullptr);

  std::string name() const override { return uses_bias_ ? "gnss_preintegrated_bias" : "gnss_preintegrated"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  bool usesBias() const { return uses_bias_; }
  const PartialPreintegration& preintegration() const { return pre_; }
  const Eigen::Vector3d& measurement() const { return z_w_; }
  const Eigen::Vector3d& leverArm() const { return p_b_ant_; }
  double gravity() const { return gravity_mps2_; }  // m/s^2

  // Sigma_fix_w + R_w_bk Sigma_alpha R_w_bk^T (see the header comment), m^2.
  static Eigen::Matrix3d combinedCovariance(const Eigen::Matrix3d& cov_fix_w, const Eigen::Matrix3d& R_w_bk,
                                            const PartialPreintegration& pre);

 private:
  void init(double gravity_mps2);
  bool uses_bias_;
  PartialPreintegration pre_;
  Eigen::Matrix3d Gamma_;  // rotation matrix of pre_.gamma
  Eigen::Vector3d z_w_;
  Eigen::Vector3d p_b_ant_;
  double gravity_mps2_ = 0.0;
  Eigen::Vector3d gravity_offset_w_;  // -1/2 g^W dt^2
};

}  // namespace raillomer::factors
