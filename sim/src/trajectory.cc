#include "raillomer/sim/trajectory.h"

#include <cmath>

#include "raillomer/sim/random.h"

namespace raillomer::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr std::uint64_t kStreamSuspension = 200;
// The four suspension channels get slightly different wavelengths (factors below) so that they do
// not move in lock-step.
constexpr double kChannelWavelengthFactor[4] = {1.0, 1.37, 0.83, 1.19};

Eigen::Vector3d logSo3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > kPi) {
    angle = 2.0 * kPi - angle;
    axis = -axis;
  }
  return angle * axis;
}
}  // namespace

Trajectory::Trajectory(const Track& track, const SpeedProfile& profile,
                       const SuspensionConfig& suspension, const Eigen::Isometry3d& T_v_b,
                       double gravity_mps2, unsigned long long seed)
    : track_(track), profile_(profile), suspension_(suspension), T_v_b_(T_v_b), gravity_(gravity_mps2) {
  Random rng(streamSeed(seed, kStreamSuspension));
  for (int i = 0; i < 4; ++i) {
    phase_[i] = rng.uniform(0.0, 2.0 * kPi);
    k_[i] = 2.0 * kPi / (suspension.wavelength_m * kChannelWavelengthFactor[i]);
  }
}

Eigen::Isometry3d Trajectory::vehiclePose(double t) const {
  const double s = profile_.chainage(t);
  const double half_spacing = 0.5 * suspension_.bogie_spacing_m;
  const double pitch_track = std::atan(track_.chordGrade(s, half_spacing));
  const double roll_track = -std::asin(track_.meanCant(s, half_spacing) / track_.config().rail_head_distance_m);
  const Eigen::Vector3d irr = track_.irregularity(s);
  const double bounce = suspension_.bounce_m * std::sin(k_[0] * s + phase_[0]);
  const double sway = suspension_.sway_m * std::sin(k_[1] * s + phase_[1]);
  const double roll = suspension_.roll_rad * std::sin(k_[2] * s + phase_[2]);
  const double pitch = suspension_.pitch_rad * std::sin(k_[3] * s + phase_[3]);
  const Eigen::Matrix3d R_w_body = (Eigen::AngleAxisd(track_.heading(s), Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(-pitch_track, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(roll_track, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = track_.centreline(s) + R_w_body * Eigen::Vector3d(0.0, irr.x() + sway, irr.y() + bounce);
  Eigen::Matrix3d R = R_w_body * Eigen::AngleAxisd(irr.z() + roll, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                      Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix();
  if (profile_.run().backward) R = R * Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.linear() = R;
  return T;
}

Eigen::Isometry3d Trajectory::imuPose(double t) const { return vehiclePose(t) * T_v_b_; }

KinematicState Trajectory::state(double t) const {
  const double h = kStepS;
  const Eigen::Isometry3d Tm2 = imuPose(t - 2 * h), Tm1 = imuPose(t - h), T0 = imuPose(t),
                          Tp1 = imuPose(t + h), Tp2 = imuPose(t + 2 * h);
  KinematicState st;
  st.t = t;
  st.chainage_m = profile_.chainage(t);
  st.speed_mps = profile_.speed(t);
  st.accel_mps2 = profile_.acceleration(t);
  st.p_w_b = T0.translation();
  st.q_w_b = Eigen::Quaterniond(T0.linear()).normalized();
  // Positions relative to p(t) before differencing (keeps the 25 km offset out of the sums).
  const Eigen::Vector3d dm2 = Tm2.translation() - st.p_w_b, dm1 = Tm1.translation() - st.p_w_b,
                        dp1 = Tp1.translation() - st.p_w_b, dp2 = Tp2.translation() - st.p_w_b;
  st.v_w = (8.0 * (dp1 - dm1) - (dp2 - dm2)) / (12.0 * h);
  st.a_w = (16.0 * (dp1 + dm1) - (dp2 + dm2)) / (12.0 * h * h);
  const Eigen::Matrix3d R0t = T0.linear().transpose();
  const Eigen::Vector3d rm2 = logSo3(R0t * Tm2.linear()), rm1 = logSo3(R0t * Tm1.linear()),
                        rp1 = logSo3(R0t * Tp1.linear()), rp2 = logSo3(R0t * Tp2.linear());
  st.omega_b = (8.0 * (rp1 - rm1) - (rp2 - rm2)) / (12.0 * h);
  st.specific_force_b = R0t * (st.a_w + Eigen::Vector3d(0.0, 0.0, gravity_));
  return st;
}

}  // namespace raillomer::sim
