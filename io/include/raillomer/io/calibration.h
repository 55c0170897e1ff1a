#pragma once
// The sensor rig of one dataset: mountings, noise models and rates, as written to
// calibration.yaml in a dataset folder (docs/DATASET.md) and read back by the reader.
// T_b_x maps coordinates in frame x into the IMU body frame B (p_b = T_b_x * p_x).
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::io {

struct ImuNoise {
  double gyro_noise_density = 0.0;    // rad/s/sqrt(Hz)
  double accel_noise_density = 0.0;   // m/s^2/sqrt(Hz)
  double gyro_bias_random_walk = 0.0;   // rad/s^2/sqrt(Hz)
  double accel_bias_random_walk = 0.0;  // m/s^3/sqrt(Hz)
};

struct Calibration {
  std::string rig_name;             // e.g. "hq-longitudinal", "ch-lateral"
  double gravity = 9.80665;         // m/s^2, magnitude of g^W
  double imu_rate_hz = 400.0;
  ImuNoise imu;
  double odom_rate_hz = 100.0;
  double odom_speed_noise = 0.0;    // m/s, 1-sigma per sample
  double odom_scale_random_walk = 0.0;  // 1/sqrt(s)
  Eigen::Isometry3d T_b_o = Eigen::Isometry3d::Identity();   // odometer frame O in B
  double gnss_rate_hz = 1.0;
  Eigen::Vector3d p_b_ant = Eigen::Vector3d::Zero();        // antenna phase centre in B, m
  double gnss_latency_s = 0.0;      // fix time minus true epoch, s
  Eigen::Isometry3d T_b_l = Eigen::Isometry3d::Identity();   // LiDAR (part 2)
  // Point slots per second of the LiDAR's firing schedule (returns and misses), from which a
  // point's slot is recovered from its time; 0 = not stated (optional key lidar.slot_rate_hz).
  double lidar_slot_rate_hz = 0.0;
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();   // camera (part 2)
  // Local ENU origin (WGS84), the W frame of this dataset.
  double origin_lat_deg = 0.0;
  double origin_lon_deg = 0.0;
  double origin_height_m = 0.0;
};

}  // namespace raillomer::io
