#pragma once
// Motion of the vehicle body and of the IMU along the track. The body rides the track: its pose
// is a smooth function of chainage s(t) (track heading; pitch and roll of a car body resting on
// two bogies, i.e. the chord grade and the mean cant between them; irregularities, rail-joint
// dips, and a small suspension motion excited along the chainage, so a standing vehicle is
// still), composed with the IMU mounting T_v_b. The bogie averaging matters: the design cant and
// grade have kinks (linear ramps, parabolic vertical curves) where the track frame's roll/pitch
// rate jumps, which would make the velocity of an IMU mounted above the rails jump; the averaged
// body attitude is C1, so the ideal angular rate is continuous and the acceleration bounded. Velocity, acceleration and angular rate are derivatives of that same pose
// function, taken by 5-point central differences (error O(h^4)) with step h = 1 ms: truncation
// error ~ h^4 f^(6) / 90 stays below 1e-3 m/s^2 even on a rail-joint spike at 80 km/h, and the
// round-off ~ 64 eps |p| / (12 h^2) is ~3e-5 m/s^2 at 25 km from the origin, both far below the
// IMU white noise (~1e-2 m/s^2 per sample). The angular rate differentiates
// Log(R(t)^T R(t + tau)), whose derivative at tau = 0 is exactly omega_b.
// Vehicle frame V: origin on the (irregular) rail-level centreline, x the body's front, y left,
// z up; with RunConfig::backward the body's x points against the motion.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/sim/speed_profile.h"
#include "raillomer/sim/track.h"

namespace raillomer::sim {

struct SuspensionConfig {
  double bounce_m = 0.0;      // amplitude of the vertical body motion
  double sway_m = 0.0;        // amplitude of the lateral body motion
  double roll_rad = 0.0;      // amplitude of the body roll
  double pitch_rad = 0.0;     // amplitude of the body pitch
  double wavelength_m = 20.0; // excitation wavelength along the track (frequency ~ speed / wavelength)
  double bogie_spacing_m = 10.0;  // distance between the bogie centres of the car body
};

struct KinematicState {
  double t = 0.0;            // s (true time)
  double chainage_m = 0.0;
  double speed_mps = 0.0;    // along increasing chainage
  double accel_mps2 = 0.0;   // along increasing chainage
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();        // m/s
  Eigen::Vector3d a_w = Eigen::Vector3d::Zero();        // m/s^2, kinematic acceleration
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();    // rad/s, ideal gyroscope
  Eigen::Vector3d specific_force_b = Eigen::Vector3d::Zero();  // m/s^2, ideal accelerometer
};

class Trajectory {
 public:
  // Keeps references to track and profile: they must outlive the trajectory.
  Trajectory(const Track& track, const SpeedProfile& profile, const SuspensionConfig& suspension,
             const Eigen::Isometry3d& T_v_b, double gravity_mps2, unsigned long long seed);

  Eigen::Isometry3d vehiclePose(double t) const;  // T_w_v
  Eigen::Isometry3d imuPose(double t) const;      // T_w_b
  KinematicState state(double t) const;

  // Differentiation step (s).
  static constexpr double kStepS = 1e-3;

  const Track& track() const { return track_; }
  const SpeedProfile& profile() const { return profile_; }
  const Eigen::Isometry3d& T_v_b() const { return T_v_b_; }

 private:
  const Track& track_;
  const SpeedProfile& profile_;
  SuspensionConfig suspension_;
  Eigen::Isometry3d T_v_b_;
  double gravity_;
  double phase_[4] = {0.0, 0.0, 0.0, 0.0};  // bounce, sway, roll, pitch
  double k_[4] = {0.0, 0.0, 0.0, 0.0};      // rad/m
};

}  // namespace raillomer::sim
