#pragma once
// Sensor messages shared by the dataset reader, the simulator and the pipelines.
// Frames and units follow docs/CONVENTIONS.md: B is the IMU body frame, W the local ENU frame,
// SI units, timestamps in seconds (double) on the sensor's own clock after any configured offset.
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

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

// One LiDAR return in the LiDAR frame L. float is enough: a point is within ~300 m of the
// sensor (float resolution there < 0.03 mm, far below the 2 cm range noise) and its time offset
// within one frame (< 1 s, resolution < 0.1 us).
struct LidarPoint {
  float x = 0.f, y = 0.f, z = 0.f;  // m, in L
  float intensity = 0.f;            // calibrated reflectivity scaled to [0, 255]
  float time_offset_s = 0.f;        // s, point time minus LidarFrame::t (>= 0)
};

// One LiDAR frame: points in L, each with its own time (t + time_offset_s); the sensor moved
// during the frame (points are NOT deskewed). t is the time of the frame's first point slot.
struct LidarFrame {
  double t = 0.0;         // s, frame start
  double duration_s = 0.0;  // s, integration time of the frame (e.g. 0.1)
  std::vector<LidarPoint> points;
};

// One global-shutter 8-bit grayscale image from camera C; t = mid-exposure time.
struct CameraImage {
  double t = 0.0;  // s
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  // row-major, width * height bytes
};

}  // namespace raillomer::io

namespace raillomer::io {

// Every message a SensorStream yields.
using SensorMessage = std::variant<ImuSample, OdometerSample, GnssFix, LidarFrame, CameraImage>;

// Time of any message.
inline double messageTime(const SensorMessage& m) {
  return std::visit([](const auto& x) { return x.t; }, m);
}

}  // namespace raillomer::io
