#pragma once
// Readers of real recordings that nobody in this project made (formats and defects in the
// SOURCE.md of each folder under ../shared/data). They load the whole (small) file and throw
// DataError with file, line and expectation on anything unexpected.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace raillomer::io {

// ---- GTSAM's KITTI example: KittiGps_converted.txt (CSV `Time,X,Y,Z`).
// t: seconds of the UTC day. X/Y/Z: local east/north/up in metres (with the small scale errors
// documented in SOURCE.md: -0.376 % east, -0.091 % north). Times strictly increase.
struct KittiGpsPoint {
  double t = 0.0;                                   // s of day
  Eigen::Vector3d p_enu_m = Eigen::Vector3d::Zero();  // m
};
std::vector<KittiGpsPoint> readKittiGpsConverted(const std::string& path);

// ---- smartLoc (TU Chemnitz), RTKLIB version: space-separated records, first token the type.
// Ground truth `point3 t X Y Z c11..c33`: antenna position in ECEF metres, 9 (zero) covariances.
struct SmartLocPoint {
  double t = 0.0;                                    // s from the start of the run
  Eigen::Vector3d p_ecef_m = Eigen::Vector3d::Zero();
};
// Odometry `odom3 t vx vy vz wx wy wz cov_vx cov_vy cov_vz cov_wx cov_wy cov_wz` in the vehicle
// frame (x forward): wheel speed and yaw-rate sensor.
struct SmartLocOdometry {
  double t = 0.0;
  Eigen::Vector3d v_vehicle_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_vehicle_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d var_v_m2_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d var_w_rad2_s2 = Eigen::Vector3d::Zero();
};
// Pseudorange `pseudorange3 t rho var satX satY satZ satID system elev CN0`; rho has the
// atmosphere and satellite clock removed; system 1 GPS, 2 SBAS, 4 GLONASS, 8 Galileo, 16 QZSS,
// 32 BeiDou.
struct SmartLocPseudorange {
  double t = 0.0;
  double range_m = 0.0;
  double var_m2 = 0.0;
  Eigen::Vector3d p_sat_ecef_m = Eigen::Vector3d::Zero();
  int sat_id = 0;
  int system = 0;
  double elevation_deg = 0.0;
  double cn0_dbhz = 0.0;
};
struct SmartLocInput {
  std::vector<SmartLocOdometry> odometry;          // strictly increasing t
  std::vector<SmartLocPseudorange> pseudoranges;   // non-decreasing t (many per epoch)
};

// Reads a `*_GT.txt` file (only point3 records allowed; times strictly increasing).
std::vector<SmartLocPoint> readSmartLocGroundTruth(const std::string& path);
// Reads a `*_Input.txt` file (odom3 and pseudorange3 records, each type in time order; the file
// lists all odom3 records first). Any other record type is an error.
SmartLocInput readSmartLocInput(const std::string& path);

}  // namespace raillomer::io
