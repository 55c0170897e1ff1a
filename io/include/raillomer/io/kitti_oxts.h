#pragma once
// Reader of the KITTI raw OXTS RT3003 GNSS/INS records (Geiger et al., IJRR 2013), "sync" layout:
// <oxts>/timestamps.txt (one `YYYY-MM-DD HH:MM:SS.fffffffff` line per frame) and
// <oxts>/data/NNNNNNNNNN.txt (one line of 30 blank-separated numbers per frame, fields as in
// <oxts>/dataformat.txt), as in ../shared/data/kitti_raw_2011_10_03_drive_0027_oxts_sync/oxts.
//
// Clock: t is seconds of the day on the clock of timestamps.txt (KITTI's logging PC, the same
// seconds-of-day clock as GTSAM's KittiGps_converted.txt; not GPS time), counted from midnight
// of the first frame's date (a frame on a later date adds 86400 s per day). The stamps are
// quantised to the 100 Hz OXTS packet grid (dt 0.08-0.12 s); they are returned as written.
//
// Frames: the OXTS body frame B is x forward, y left, z up (FLU). ax ay az (specific force,
// +9.8 on z at rest) and wx wy wz are in B; af al au, wf wl wu and vf vl vu are in the level
// frame (forward/left along the earth surface, up). roll/pitch/yaw (rad) follow the KITTI devkit:
// R_enu_b = Rz(yaw) Ry(pitch) Rx(roll), yaw 0 = east, counter-clockwise positive, in the local
// ENU frame at the vehicle's own position.
//
// Mode flags (KITTI gps_mode_to_string): 0 no solution, 4 differential, 5 RTK float, 6 RTK
// integer, -1 no data: the frame's values were filled in (interpolated across missing OXTS
// packets, SOURCE.md check 3). Such frames must be masked, never trusted as measurements.
//
// Errors: a missing timestamps.txt or data file, a timestamp line not in the format above, times
// not strictly increasing, a data file that is not exactly one line of 30 finite numbers, a
// non-integer mode field, an accuracy <= 0, or a latitude/longitude out of range throw DataError naming the file
// and the 1-based line. An extra data file beyond the frames listed in timestamps.txt is an error.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/io/geodesy.h"
#include "raillomer/io/messages.h"

namespace raillomer::io {

// The 30 fields of one OXTS record, verbatim.
struct OxtsRecord {
  double lat_deg = 0.0, lon_deg = 0.0, alt_m = 0.0;                // WGS84; alt as the OXTS reports it
  double roll_rad = 0.0, pitch_rad = 0.0, yaw_rad = 0.0;
  double vn_m_s = 0.0, ve_m_s = 0.0;                                // north, east
  Eigen::Vector3d v_level_m_s = Eigen::Vector3d::Zero();            // vf vl vu
  Eigen::Vector3d accel_b_m_s2 = Eigen::Vector3d::Zero();           // ax ay az (specific force)
  Eigen::Vector3d accel_level_m_s2 = Eigen::Vector3d::Zero();       // af al au
  Eigen::Vector3d gyro_b_rad_s = Eigen::Vector3d::Zero();           // wx wy wz
  Eigen::Vector3d gyro_level_rad_s = Eigen::Vector3d::Zero();       // wf wl wu
  double pos_accuracy_m = 0.0;      // horizontal (north/east) position accuracy, 1 sigma
  double vel_accuracy_m_s = 0.0;    // horizontal velocity accuracy
  int navstat = 0, numsats = 0, posmode = 0, velmode = 0, orimode = 0;
};

// The KITTI "no data" value of posmode/velmode/orimode.
inline constexpr int kOxtsModeNoData = -1;

struct KittiOxtsFrame {
  std::int64_t t_ns = 0;  // exact, ns since midnight of the first frame's date
  double t = 0.0;         // s, = t_ns / 1e9
  OxtsRecord oxts;
  bool positionFilledIn() const { return oxts.posmode == kOxtsModeNoData; }
  bool velocityFilledIn() const { return oxts.velmode == kOxtsModeNoData; }
  bool orientationFilledIn() const { return oxts.orimode == kOxtsModeNoData; }
  bool anyFilledIn() const { return positionFilledIn() || velocityFilledIn() || orientationFilledIn(); }
};

struct KittiOxtsLog {
  std::string directory;   // the oxts_dir it was read from (for messages)
  std::string first_date;  // "YYYY-MM-DD" of frame 0
  std::vector<KittiOxtsFrame> frames;  // frames[i] is data/<i>.txt
};

// Reads <oxts_dir>/timestamps.txt and every <oxts_dir>/data/<10-digit index>.txt it implies.
KittiOxtsLog readKittiOxts(const std::string& oxts_dir);

// The 10 Hz OXTS IMU in B (FLU): gyro_b = (wx, wy, wz), accel_b = (ax, ay, az). No axis change.
ImuSample kittiOxtsImu(const KittiOxtsFrame& frame);
// The forward speed vf (signed, m/s) as an odometer stand-in (SOURCE.md: "vf as a wheel-odometer").
OdometerSample kittiOxtsForwardSpeed(const KittiOxtsFrame& frame);
// A GNSS fix from lat/lon/alt, or nullopt when the frame has no GPS solution behind it
// (posmode -1 = filled in, or 0 = none). cov_enu = diag(s^2, s^2, (r s)^2) with s =
// pos_accuracy_m and r = vertical_to_horizontal_sigma_ratio (the OXTS reports only a horizontal
// accuracy, so the caller's configuration supplies r). Throws std::invalid_argument unless r is
// finite and > 0 (a caller bug; the record itself was validated when read).
std::optional<GnssFix> kittiOxtsGnssFix(const KittiOxtsFrame& frame, double vertical_to_horizontal_sigma_ratio);

// Ground truth from the OXTS solution in the local ENU frame W at `origin` (WGS84 through
// GeographicLib): p_w_b = ENU of (lat, lon, alt); q_w_b = R_w_n * R_n_b where R_n_b is the devkit
// rotation above in the local ENU frame n at the vehicle and R_w_n corrects for the meridian
// convergence between n and W (exact, tiny over a few km); v_w = R_w_n * (ve, vn, vu). Biases are
// unknown (0), odom_scale 1. The level-frame rates/accels and the masks come along per state.
struct KittiOxtsState {
  GroundTruthState state;
  Eigen::Vector3d v_level_m_s = Eigen::Vector3d::Zero();       // vf vl vu
  Eigen::Vector3d gyro_level_rad_s = Eigen::Vector3d::Zero();  // wf wl wu
  Eigen::Vector3d accel_level_m_s2 = Eigen::Vector3d::Zero();  // af al au
  bool filled_in = false;  // any of posmode/velmode/orimode == -1: mask, do not trust
};
struct KittiOxtsGroundTruth {
  Geodetic origin;
  std::vector<KittiOxtsState> states;  // one per frame, same order
};
KittiOxtsGroundTruth kittiOxtsToGroundTruth(const KittiOxtsLog& log, const Geodetic& origin);
// The position of the first frame whose posmode is a GPS solution (> 0), the natural W origin
// (frame 0 of a drive is often filled in). Throws DataError(log.directory, 0) if there is none.
Geodetic kittiOxtsFirstFixOrigin(const KittiOxtsLog& log);

}  // namespace raillomer::io
