#pragma once
// A reusable sliding-window inertial estimator: IMU + optional odometer + optional GNSS fixes
// (paper Sec. III-C eq. 4 with the IMU/ODO preintegration of eq. 5-9 and the GNSS term of
// Sec. IV-D), without LiDAR or camera. It is what the "w/o LiDAR/vision" part of RailLoMer-V
// reduces to, and what the real-log runs (comma2k19, KITTI OXTS) exercise.
//
// Keyframes. A keyframe is created on the IMU sample that is the first at least
// keyframe_interval_s after the previous keyframe. State per keyframe i: X(i) = T_w_b, V(i) =
// v_w, B(i) = [b_a, b_g], and with the odometer C(i) = scale c (true speed = c * measured).
// Between consecutive keyframes: one factors::ImuOdomFactor (19 rows with odometer, 15 without).
//
// GNSS. A fix stamped t_fix is taken to be valid at t_g = t_fix - gnss.latency_s (the receiver's
// output latency, from the rig file). It becomes a factors::GnssPreintegratedFactor (bias
// variant, blocks X V B of the last keyframe k <= t_g) through the partial preintegration from
// t_k to t_g: the IMU (and odometer) samples are linearly interpolated at t_g and the running
// preintegration is split there, so the partial deltas are those of the same discrete scheme. A
// fix exactly at a keyframe time gives dt = 0: the factor is then a plain lever-arm position
// factor on that keyframe. Its covariance is the fix covariance (from the caller) plus the
// propagated alpha covariance rotated into W (GnssPreintegratedFactor::combinedCovariance).
//
// Odometer. Speeds are linearly interpolated to the IMU sample times (the preintegration needs
// one speed per IMU sample). An IMU sample outside the odometer's time span has no speed: the
// estimator throws std::runtime_error naming the time (no silent hold or zero).
//
// Initialization: from a given initial state (for the real-log runs the reference pose and
// velocity at t0, biases 0, scale 1) with a Gaussian prior whose sigmas are in the rig file.
// This is not a stand-alone initializer (no static alignment, no GNSS heading): the runs
// borrow the reference's first state, and say so.
//
// Window: when it holds more than window_keyframes states the oldest keyframe is marginalized
// (Schur complement, graph/marginalization.h). Its estimate at that moment is its final
// ("smoothed") estimate; the newest keyframe's estimate right after its own optimization is the
// "online" one (what a real-time user sees; used for drift at the end of an outage).
//
// Re-linearization policy (stated): a new preintegration starts at the newest bias estimate;
// factors already in the window are not re-integrated (the window spans seconds and the bias
// correction is first order within the thresholds of preintegrated_imu_odom.h).
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/factors/preintegrated_imu_odom.h"
#include "raillomer/graph/solver_options.h"
#include "raillomer/io/messages.h"

namespace raillomer::pipeline {

// Everything a rig file (config/rigs/<rig>.yaml) sets; no field has a default that is used
// silently: loadInertialGnssRig requires every key.
struct InertialGnssRig {
  std::string name;
  std::string source_file;  // the YAML path it was read from
  factors::ImuOdomParams imu;  // densities, gravity, odometer mounting (use_odometer set per run)
  Eigen::Vector3d p_b_ant_m = Eigen::Vector3d::Zero();  // antenna phase centre in B
  double gnss_latency_s = 0.0;       // fix time - validity time, s
  double gnss_horizontal_sigma_m = 0.0;  // per axis, 1 sigma
  double gnss_vertical_sigma_m = 0.0;
  double keyframe_interval_s = 0.0;
  int window_keyframes = 0;
  // Prior on the first keyframe around the given initial state (1 sigma per axis).
  double init_position_sigma_m = 0.0;
  double init_rotation_sigma_rad = 0.0;
  double init_velocity_sigma_mps = 0.0;
  double init_accel_bias_sigma_mps2 = 0.0;
  double init_gyro_bias_sigma_radps = 0.0;
  double init_odom_scale_sigma = 0.0;
  SolverOptions solver;
};

// Reads a rig file. Throws ConfigError (graph/errors.h) naming the file, the line and the full
// key, with what was expected, for a missing file, a YAML syntax error, a missing key, a wrong
// type or an out-of-range value.
InertialGnssRig loadInertialGnssRig(const std::string& path);

struct InitialState {
  double t = 0.0;  // s
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  double odom_scale = 1.0;
};

// A GNSS fix already in W (local ENU), at its raw time stamp (latency not yet removed).
struct GnssFixEnu {
  double t = 0.0;  // s, as the receiver stamped it
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_w = Eigen::Matrix3d::Identity();  // m^2
};

struct KeyframeEstimate {
  double t = 0.0;
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  double odom_scale = 1.0;
};

struct InertialGnssResult {
  std::vector<KeyframeEstimate> smoothed;  // final estimate of every keyframe (marginalization / end)
  std::vector<KeyframeEstimate> online;    // newest keyframe right after its optimization
  std::vector<double> update_time_ms;      // per keyframe: optimize + marginalize, wall clock
  int gnss_factors = 0;
  int failed_solves = 0;  // solves Ceres reported unusable (estimate kept from the prediction)
};

struct RunOptions {
  bool use_odometer = true;
  bool use_gnss = true;
  double t_end = 0.0;  // s; IMU samples after it are ignored (<= t0: use all)
};

// Runs the estimator over time-sorted IMU samples (first sample at or after initial.t is the
// first keyframe), odometer samples (needed when options.use_odometer) and fixes (raw stamps).
// Throws std::invalid_argument / std::runtime_error on unsorted input or missing odometer.
InertialGnssResult runInertialGnss(const InertialGnssRig& rig, const InitialState& initial,
                                   const std::vector<io::ImuSample>& imu, const std::vector<io::OdometerSample>& odometer,
                                   const std::vector<GnssFixEnu>& fixes, const RunOptions& options);

// ---- Evaluation helpers shared by the examples and the data test.

// Reference positions with times, strictly increasing.
struct ReferenceTrack {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> p_w;
  // Linear interpolation; false outside [t.front(), t.back()].
  bool interpolate(double time, Eigen::Vector3d* p) const;
  // Path length between two times (piecewise linear), m.
  double pathLength(double t0, double t1) const;
};

struct PositionErrorStats {
  int count = 0;
  double rmse_m = 0.0;
  double max_m = 0.0;
};

// Error of positions (at their times) against the reference interpolated at those times, after
// SE(3) Umeyama alignment (aligned = true) or in W as they are. Points outside the reference
// span are skipped. Throws std::invalid_argument with fewer than 3 points left.
PositionErrorStats positionError(const std::vector<double>& t, const std::vector<Eigen::Vector3d>& p,
                                 const ReferenceTrack& reference, bool aligned);

}  // namespace raillomer::pipeline
