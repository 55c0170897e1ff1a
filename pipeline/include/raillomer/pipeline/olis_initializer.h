#pragma once
// Initialization of the OLIS state while moving, on a grade and inside a canted curve (paper
// V-B.1: a start "at a big turning" is where the compared methods fail, because the two rails are
// not of the same height and the gravity direction cannot be initialized from the accelerometer
// alone).
//
// With the odometer. Over a span [t_a, t_b] (t_b = the first state's time) the IMU is
// preintegrated at zero bias: beta (velocity increment in B_a) and gamma = R_{B_a B_b}. The body
// velocity at each end comes from the odometer (rail vehicles have no side slip, so the velocity
// of the odometer point O is along O's x axis):
//     v_b = R_b_o [s, 0, 0] - omega_b x p_b_o          (s: speed averaged around the end time)
// Preintegration (eq. 8) gives R_{W B_a}^T (v_w,b - v_w,a + g^W T) = beta, i.e. with
// v_w = R_{W B} v_b:
//     g_{B_a} T = beta - gamma v_b(t_b) + v_b(t_a)            (T = t_b - t_a)
// This is the integral of g_b = f_b - (dv_b/dt + omega x v_b): the centripetal term omega x v
// of a curve and the along-track acceleration are removed exactly, with no differentiation of
// the noisy odometer speed (only its end values enter, averaged). g_{B_b} = gamma^T g_{B_a}
// fixes roll and pitch of B at t_b; yaw and position are free (set 0: W is the first state's
// level frame; trajectory evaluation aligns SE(3)). v_w = R_{W B_b} v_b(t_b).
// The unknown odometer scale (c = 1 assumed here, a few percent off) scales only the velocity
// difference term: a 2 % scale error at 1 m/s^2 of speed change over the span tilts the estimate
// by ~2 mrad; the window estimates c afterwards.
//
// Standing still (RMS odometer speed over the span below stationary_speed_mps): also the gyroscope bias, as the
// mean gyroscope reading (earth rate, 7e-5 rad/s, is below the bias spread and is ignored).
//
// Without the odometer (the "w/o ODO" ablation), the static / low-dynamics assumption: the world
// velocity is taken constant over the span, so g_{B_a} T = beta and v_w = 0 with a wide prior.
// In a curve at speed this is off by the centripetal acceleration (v^2 / R: 0.5 m/s^2 = 2.8 deg
// at 50 km/h on R = 400 m), exactly the peers' failure the paper describes.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/messages.h"

namespace raillomer::pipeline {

struct GravityInitOptions {
  double duration_s = 1.0;           // T = t_b - t_a
  double speed_average_s = 0.1;      // odometer averaging window at each end
  double stationary_speed_mps = 0.05;
  bool use_odometer = true;
  double gravity_mps2 = 9.81;
  Eigen::Matrix3d R_b_o = Eigen::Matrix3d::Identity();  // odometer frame O in B
  Eigen::Vector3d p_b_o = Eigen::Vector3d::Zero();      // O's origin in B, m
};

struct GravityInitResult {
  double t = 0.0;                                          // t_b, s
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();  // roll/pitch estimated, yaw 0
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();           // m/s
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();     // rad/s (stationary only, else 0)
  Eigen::Vector3d g_b = Eigen::Vector3d::Zero();           // estimated gravity ("up" specific force) in B_b, m/s^2
  double gravity_norm_error_mps2 = 0.0;                    // |g_b| - gravity: a consistency figure
  bool stationary = false;
  bool used_odometer = false;
  double speed_mps = 0.0;                                  // odometer speed at t_b (0 without)
  std::string summary() const;
};

// Samples sorted by time. Needs IMU samples covering [t_b - duration_s - speed_average_s/2,
// t_b + speed_average_s/2] and, with the odometer, odometer samples over the same span. Throws
// std::invalid_argument naming the missing span.
GravityInitResult initializeGravity(const std::vector<io::ImuSample>& imu, const std::vector<io::OdometerSample>& odo,
                                    double t_b, const GravityInitOptions& options);

// Roll and pitch error between two attitudes: the angle between their gravity ("up") directions
// in B, rad. Yaw-independent.
double tiltError(const Eigen::Quaterniond& q_w_b_est, const Eigen::Quaterniond& q_w_b_true);

}  // namespace raillomer::pipeline
