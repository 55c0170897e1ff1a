#pragma once
// Motion model over one LiDAR frame and per-point deskewing (paper IV-B: "we apply the
// IMU/odometer increment model to correct LiDAR point motion distortion with linear
// interpolation"; issue 7).
//
// Each point of a frame is measured in L(t_i), the LiDAR frame at its own time t_i. Deskewing
// expresses every point in one frame L(t_ref) (the frame end by default):
//     p_{L_ref} = T_{L_ref L(t_i)} p_{L(t_i)},
//     T_{L_ref L(t)} = T_b_l^-1 T_{B_ref B(t)} T_b_l.
// The body motion T_{B_0 B(t)} is integrated from body-frame samples (angular rate omega_b and
// the velocity v_b of B's origin, both in B) at the IMU sample times:
//     R_{k+1} = R_k Exp(w dt),  p_{k+1} = p_k + R_k Exp(w dt / 2) v dt   (w, v: interval means),
// exact to second order for a constant twist. Between knots the pose is interpolated in time to
// each point's timestamp, slerp for rotation and lerp for translation: full 6-DoF. The paper
// only says "linear interpolation"; we interpolate the whole pose, because at 30 m/s the
// translation over a 0.1 s frame (3 m) dwarfs the rotation's effect (tests show it).
//
// Velocity sources (builders below): the wheel odometer (signed speed along O's x axis, with the
// scale c of paper eq. 6 and the lever arm T_b_o), or an IMU-predicted velocity (world velocity
// at the frame start integrated with the accelerometer and gravity, paper eq. 5).
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/messages.h"
#include "raillomer/lidar/preprocess.h"

namespace raillomer {
class ThreadPool;  // raillomer/graph/thread_pool.h
}

namespace raillomer::lidar {

// Angular rate and velocity of B's origin, both in B, at time t.
struct BodyMotionSample {
  double t = 0.0;                                    // s
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();  // rad/s (bias removed)
  Eigen::Vector3d v_b = Eigen::Vector3d::Zero();      // m/s
};

struct MotionModelConfig {
  // s. How far the samples may end before (start after) the span the model must cover; the
  // gap is bridged at the nearest sample's constant twist. 0.02 s = 4 periods of a 200 Hz IMU:
  // covers clock jitter and a late sample, not a dropout (which must be an error, not a guess).
  double max_extrapolation_s = 0.02;
  // Ignore translation (the common rotation-only shortcut). Kept for comparison and ablation.
  bool rotation_only = false;

  void validate(const std::string& source = "<lidar deskew config>",
                const std::string& key_prefix = "lidar.deskew") const;
};

class MotionModel {
 public:
  // samples sorted by strictly increasing t; the model covers [t_begin, t_end] (t_begin <=
  // t_end). Throws std::invalid_argument when the samples are empty, unsorted, non-finite, or
  // do not reach [t_begin, t_end] within config.max_extrapolation_s (the message gives both
  // spans). T_b_l: LiDAR extrinsic. The reference time starts at t_end.
  MotionModel(const std::vector<BodyMotionSample>& samples, double t_begin, double t_end,
              const Eigen::Isometry3d& T_b_l, const MotionModelConfig& config);

  double tBegin() const { return t_begin_; }
  double tEnd() const { return t_end_; }
  double referenceTime() const { return t_ref_; }
  // Any time in [tBegin, tEnd]; throws std::out_of_range otherwise.
  void setReferenceTime(double t_ref);

  // T_{B_ref B(t)}, T_{L_ref L(t)} for t in [tBegin, tEnd] (clamped to it).
  Eigen::Isometry3d T_bref_b(double t) const;
  Eigen::Isometry3d T_lref_l(double t) const;
  // Every point p_l (at time frame_t + time_offset_s, clamped to the span) replaced by
  // T_lref_l(t) p_l, in place: what deskewPoints does, with the constant factors of T_lref_l
  // multiplied once (the same transform up to double rounding). Points are independent: with a
  // pool, pieces of the points run on its threads (the same result, bit for bit).
  void deskewInPlace(double frame_t, std::vector<io::LidarPoint>* points, ThreadPool* pool = nullptr) const;
  // Knots (times, T_{B_0 B(t_k)} with B_0 = B(tBegin)), for inspection.
  const std::vector<double>& knotTimes() const { return knot_t_; }

 private:
  Eigen::Isometry3d T_b0_b(double t) const;
  // knot_q_[k - 1].slerp(alpha, knot_q_[k]) with the interval's angle cached (Eigen's formula,
  // without its per-call acos), or, when the interval turns by less than kNlerpMaxTheta, the
  // normalized lerp: no sin per point. Between knots at the IMU rate (2.5 ms) the body turns by
  // ~1e-3 rad; nlerp departs from slerp by at most 0.016 theta^3 in quaternion angle (theta =
  // half the turn; maximum over alpha, computed), a rotation error of 3.2e-8 rad at the 0.01
  // threshold (8e-6 m at 260 m, below float rounding there, 3e-5 m) and ~1e-11 rad at a typical knot.
  Eigen::Quaterniond slerpKnots(std::size_t k, double alpha) const;
  static constexpr double kNlerpMaxTheta = 0.01;
  double t_begin_ = 0.0, t_end_ = 0.0, t_ref_ = 0.0;
  bool rotation_only_ = false;
  std::vector<double> knot_t_;
  std::vector<Eigen::Quaterniond> knot_q_;  // R_{B_0 B_k}
  std::vector<Eigen::Vector3d> knot_p_;     // p_{B_0 B_k}
  // Per knot interval k (index of its end knot): the dot product of its end rotations and, when
  // they differ, theta = acos(|dot|) and sin(theta) (the constant part of the slerp).
  std::vector<double> knot_dot_, knot_theta_, knot_sin_theta_;
  Eigen::Isometry3d T_b_l_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_l_b_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_bref_b0_ = Eigen::Isometry3d::Identity();
};

// Body samples from IMU gyro + wheel odometer, one per IMU sample: omega_b = gyro - gyro_bias;
// v_b = R_b_o [c * speed, 0, 0] - omega_b x t_b_o (the odometer measures the velocity of O's
// origin along O's x axis; odom_scale c as in paper eq. 6). The speed at an IMU time is
// interpolated linearly between odometer samples; an IMU time farther than
// max_extrapolation_s outside the odometer samples throws std::invalid_argument.
std::vector<BodyMotionSample> bodySamplesFromImuOdometer(const std::vector<io::ImuSample>& imu,
                                                         const std::vector<io::OdometerSample>& odometer,
                                                         const Eigen::Vector3d& gyro_bias_b, double odom_scale,
                                                         const Eigen::Isometry3d& T_b_o,
                                                         double max_extrapolation_s);

// Body samples from the IMU alone: the world velocity v_w0 and attitude R_w_b0 at imu[0].t
// (e.g. the estimator's prediction) propagated with a_w = R_w_b (f_b - b_a) - g_w (g_w =
// [0, 0, gravity_mps2], a stationary IMU reads +g up, paper eq. 5); v_b = R_w_b^T v_w.
std::vector<BodyMotionSample> bodySamplesFromImuVelocity(const std::vector<io::ImuSample>& imu,
                                                         const Eigen::Vector3d& gyro_bias_b,
                                                         const Eigen::Vector3d& accel_bias_b,
                                                         const Eigen::Quaterniond& q_w_b0,
                                                         const Eigen::Vector3d& v_w0, double gravity_mps2);

// Every point of `points` (times frame_t + time_offset_s) expressed in L(model.referenceTime()).
// Time offsets are kept unchanged; a point time outside the model's span is clamped to it
// (the model span should be the frame span).
// With a pool: on its threads (MotionModel::deskewInPlace), the same result.
std::vector<io::LidarPoint> deskewPoints(const std::vector<io::LidarPoint>& points, double frame_t,
                                         const MotionModel& model, ThreadPool* pool = nullptr);
// Convenience: the whole frame / a preprocessed frame, in place of the points.
io::LidarFrame deskew(const io::LidarFrame& frame, const MotionModel& model, ThreadPool* pool = nullptr);
PreprocessedFrame deskew(const PreprocessedFrame& frame, const MotionModel& model, ThreadPool* pool = nullptr);

}  // namespace raillomer::lidar
