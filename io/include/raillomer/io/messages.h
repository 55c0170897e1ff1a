#pragma once
// Sensor messages shared by the dataset reader, the simulator and the pipelines.
// Frames and units follow docs/CONVENTIONS.md: B is the IMU body frame, W the local ENU frame,
// SI units, timestamps in seconds (double) on the sensor's own clock after any configured offset.
#include <cstdint>
#include <string>
#include <variant>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::io {

// One IMU sample: angular rate and specific force in B (a stationary IMU reads about +9.81 on
// its up axis, paper eq. 5).
struct ImuSample {
  double t = 0.0;                               // s
  Eigen::Vector3d gyro_b = Eigen::Vector3d::Zero();   // rad/s
  Eigen::Vector3d accel_b = Eigen::Vector3d::Zero();  // m/s^2
};

// Wheel odometer: signed speed along the odometer's x axis (negative when moving backward).
struct OdometerSample {
  double t = 0.0;      // s
  double speed = 0.0;  // m/s
};

// GNSS single-point fix in WGS84 with the receiver's reported covariance in local ENU.
struct GnssFix {
  double t = 0.0;           // s
  double lat_deg = 0.0;     // deg
  double lon_deg = 0.0;     // deg
  double height_m = 0.0;    // ellipsoidal height, m
  Eigen::Matrix3d cov_enu = Eigen::Matrix3d::Identity();  // m^2, reported (may be optimistic)
};

// Ground-truth state of B at one instant (exact in simulation).
struct GroundTruthState {
  double t = 0.0;
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  // m/s^2
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();   // rad/s
  double odom_scale = 1.0;  // c in paper eq. (6): true speed = c * measured speed
};

}  // namespace raillomer::io

namespace raillomer::io {

// Every message a SensorStream yields. Part 2 of the simulator adds LiDAR frames and images.
using SensorMessage = std::variant<ImuSample, OdometerSample, GnssFix>;

// Time of any message.
inline double messageTime(const SensorMessage& m) {
  return std::visit([](const auto& x) { return x.t; }, m);
}

}  // namespace raillomer::io
