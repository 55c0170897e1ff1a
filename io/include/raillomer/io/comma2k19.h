#pragma once
// Readers of the comma2k19 dataset (Schafer et al., arXiv:1812.05752; a Toyota RAV4 with a comma
// EON phone IMU, a u-blox GNSS and the car's CAN bus), in the csv copies of
// ../shared/data/comma2k19_rav4_highway_imu_can_gnss_60s/csv, and a NumPy .npy reader for the
// original arrays under npy/.
//
// Clock: `t` of every file is the EON's *boot time* in seconds (one clock for IMU, CAN, GNSS and
// the reference poses). It is returned unchanged: no latency or clock correction is applied.
// In particular the u-blox fixes lag the other sensors by ~60 ms (SOURCE.md check 5): that is a
// calibration for the caller (Calibration::gnss_latency_s), not a reader's business. GPS time of
// a reference pose is in Comma2k19Pose (week, time of week); SOURCE.md: GPS TOW = t_boot +
// 357697.849502 s. UTC of a fix is utc_ms (ms of the UNIX epoch, as the receiver reported).
//
// Frames: the IMU is in the EON device frame D = [forward, right, down] (FRD). No axis
// conversion is applied: ImuSample::gyro_b and accel_b are in D. At rest the accelerometer reads
// about (0, 0, -9.8) m/s^2: specific force points up, i.e. along -z of D, which is the
// project's convention (+g on the up axis) expressed in a z-down frame. To get a z-up FLU frame,
// use R_flu_frd() = diag(1, -1, -1) below. The reference poses are of the
// road camera C, also FRD, within 0.68 deg of D (SOURCE.md check 3).
//
// Errors: a missing file, a header that is not the expected one, a wrong column count, a
// non-numeric or non-finite field, times not strictly increasing, an implausible value (latitude
// or longitude out of range, negative speed, non-unit quaternion, non-integer GPS week) or a
// truncated last line throw DataError naming the file and the 1-based line.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/geodesy.h"
#include "raillomer/io/messages.h"

namespace raillomer::io {

// Rotation taking FRD (forward, right, down) coordinates to FLU (forward, left, up).
inline Eigen::Matrix3d R_flu_frd() { return Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal(); }

// ---- IMU: csv/imu.csv, header `t_boot_s,acc_fwd_mps2,acc_right_mps2,acc_down_mps2,gyro_fwd_radps,
// gyro_right_radps,gyro_down_radps,gyro_uncal_fwd_radps,gyro_uncal_right_radps,gyro_uncal_down_radps`.
// Which of the two gyro outputs goes into ImuSample::gyro_b: Android's bias-corrected `gyro`
// (= gyro_uncal - one constant bias estimate), or the raw `gyro_uncal`.
enum class Comma2k19Gyro { kBiasCorrected, kUncalibrated };
std::vector<ImuSample> readComma2k19Imu(const std::string& path, Comma2k19Gyro gyro);

// ---- CAN speeds: csv/can_speed.csv, `t_boot_s,car_speed_mps,wheel_fl_mps,wheel_fr_mps,
// wheel_rl_mps,wheel_rr_mps`. The Toyota CAN speeds are magnitudes (>= 0; the reader rejects a
// negative one): the car cannot report reversing here. This segment drives forward throughout.
struct Comma2k19CanSpeed {
  double t = 0.0;                  // s, boot time
  double car_speed_m_s = 0.0;      // the car's speed signal (= mean of the 4 wheels)
  std::array<double, 4> wheel_m_s{};  // front-left, front-right, rear-left, rear-right
};
std::vector<Comma2k19CanSpeed> readComma2k19CanSpeed(const std::string& path);
// OdometerSample per row from car_speed_m_s (forward driving: speed >= 0 is the signed speed).
std::vector<OdometerSample> comma2k19Odometer(const std::vector<Comma2k19CanSpeed>& can);

// ---- GNSS fixes: csv/gnss_ublox_fix.csv or gnss_qcom_fix.csv, `t_boot_s,lat_deg,lon_deg,
// speed_mps,utc_timestamp_ms,altitude_m,bearing_deg`. altitude_m is the *ellipsoidal* height
// (SOURCE.md check 5), bearing is degrees clockwise from north.
struct Comma2k19Fix {
  double t = 0.0;            // s, boot time (raw: the ~60 ms latency is not removed)
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double speed_m_s = 0.0;
  double utc_ms = 0.0;       // ms of the UNIX epoch
  double height_m = 0.0;     // ellipsoidal
  double bearing_deg = 0.0;  // from north, clockwise
};
std::vector<Comma2k19Fix> readComma2k19GnssFixes(const std::string& path);
// These logs carry no accuracy estimate, so the caller states one (from its configuration):
// cov_enu = diag(sigma_h^2, sigma_h^2, sigma_v^2). Throws std::invalid_argument unless both
// sigmas are finite and > 0.
GnssFix toGnssFix(const Comma2k19Fix& fix, double sigma_horizontal_m, double sigma_vertical_m);

// ---- Reference poses: csv/groundtruth_pose_ecef.csv, `t_boot_s,gps_week,gps_tow_s,x_ecef_m,
// y_ecef_m,z_ecef_m,vx_ecef_mps,vy_ecef_mps,vz_ecef_mps,qw,qx,qy,qz`: the road camera C in ECEF;
// q maps C vectors into ECEF (v_ecef = R(q) v_c, SOURCE.md check 2). A fused INS/GNSS/vision
// estimate by comma, not survey-grade truth.
struct Comma2k19Pose {
  double t = 0.0;          // s, boot time
  int gps_week = 0;
  double gps_tow_s = 0.0;  // GPS time of week
  Eigen::Vector3d p_ecef_c = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v_ecef = Eigen::Vector3d::Zero();    // m/s
  Eigen::Quaterniond q_ecef_c = Eigen::Quaterniond::Identity();  // normalized after a norm check
};
std::vector<Comma2k19Pose> readComma2k19GroundTruth(const std::string& path);

// The poses in the local ENU frame W whose origin is the first pose (WGS84 through GeographicLib):
// p_w_b = ENU of p_ecef_c, q_w_b = R_w_ecef * q_ecef_c, v_w = R_w_ecef * v_ecef, with R_w_ecef
// the ENU rotation at the origin (W is one fixed frame, not re-levelled per pose), B = the
// camera frame C (FRD). Biases are unknown (left 0) and odom_scale = 1. Empty input -> error.
struct Comma2k19GroundTruthEnu {
  Geodetic origin;
  std::vector<GroundTruthState> states;
};
Comma2k19GroundTruthEnu comma2k19GroundTruthToEnu(const std::vector<Comma2k19Pose>& poses);

// ---- NumPy .npy (format version 1.0/2.0/3.0) holding little-endian float64 ('<f8'), any
// shape. data is returned in C (row-major) order whatever the file's fortran_order: element
// (i, j) of a 2-D array is data[i * shape[1] + j]. Throws DataError (file, line 0, byte offset
// in the message) on a bad magic, an unsupported dtype, a malformed header dict or a size that
// does not match the shape.
struct NpyArray {
  std::vector<std::size_t> shape;
  std::vector<double> data;  // C order
  bool file_was_fortran_order = false;
  double at(std::size_t i, std::size_t j) const { return data[i * shape.at(1) + j]; }
};
NpyArray readNpyFloat64(const std::string& path);

// ---- The original .npy layout of a comma2k19 segment folder (`npy/` here; `<route>/<segment>/`
// in the dataset): processed_log/IMU/{accelerometer,gyro,gyro_uncalibrated}/{t,value},
// processed_log/CAN/{speed,wheel_speed}/{t,value}, processed_log/GNSS/live_gnss_{ublox,qcom}/
// {t,value}, global_pose/frame_{times,gps_times,positions,velocities,orientations}. The same
// records and checks as the csv readers; the arrays of one record must share one time base
// (e.g. accelerometer/t == gyro/t). Errors name the .npy file, line 0, and the 1-based row and
// column in the message (a wrong shape, a non-finite value, a time not strictly increasing).
std::vector<ImuSample> readComma2k19ImuNpy(const std::string& segment_dir, Comma2k19Gyro gyro);
std::vector<Comma2k19CanSpeed> readComma2k19CanSpeedNpy(const std::string& segment_dir);
enum class Comma2k19Receiver { kUblox, kQcom };
std::vector<Comma2k19Fix> readComma2k19GnssFixesNpy(const std::string& segment_dir, Comma2k19Receiver receiver);
std::vector<Comma2k19Pose> readComma2k19GroundTruthNpy(const std::string& segment_dir);

}  // namespace raillomer::io
