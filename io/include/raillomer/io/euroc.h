#pragma once
// Readers of the EuRoC MAV dataset files (Burri et al., IJRR 2016; layout mav0/<sensor>/data.csv),
// as in ../shared/data/euroc_v102_imu0_first40s and euroc_tum_groundtruth_trajectories.
//
// Clock: every EuRoC timestamp is integer nanoseconds of the UNIX epoch (UTC-based, the
// recording PC's clock, shared by the IMU and the ground truth). The readers parse it as int64
// (a double parse would lose ~256 ns) and return t = t_ns / 1e9 seconds, the nearest double
// (spacing 2.4e-7 s at 1.4e9 s); the exact stamps are kept in the *_ns vectors.
//
// Frames: S is the ADIS16448 IMU body frame (x/y/z as printed on the sensor; no axis conversion
// is applied), R the Vicon/Leica world frame of the ground truth, z up: a stationary IMU reads
// |specific force| ~ 9.81 along the R-up direction expressed in S. R is *not* a geographic ENU
// frame (its heading is arbitrary); it plays the role of W for these files.
//
// Errors: a missing file, a wrong header, a wrong column count, a field that is not a number or
// not finite, a timestamp that is not an integer or does not strictly increase, a non-unit
// quaternion, or a truncated last line throw DataError naming the file and the 1-based line.
#include <cstdint>
#include <string>
#include <vector>

#include "raillomer/io/messages.h"

namespace raillomer::io {

// `mav0/imu0/data.csv`: `#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y,w_RS_S_z,a_RS_S_x [m s^-2],
// a_RS_S_y,a_RS_S_z`. gyro_b = w_RS_S (rad/s), accel_b = a_RS_S (specific force, m/s^2), in S.
struct EurocImuLog {
  std::vector<std::int64_t> t_ns;   // exact stamps, UNIX epoch ns
  std::vector<ImuSample> samples;   // samples[i].t = t_ns[i] / 1e9
};
EurocImuLog readEurocImu(const std::string& path);

// `mav0/state_groundtruth_estimate0/data.csv` (17 columns): p_RS_R (m), q_RS (w x y z, Hamilton,
// R <- S), v_RS_R (m/s), b_w_RS_S (rad/s), b_a_RS_S (m/s^2). Mapped to GroundTruthState with
// W = R and B = S: p_w_b = p_RS_R, q_w_b = q_RS (normalized after a norm check), v_w = v_RS_R,
// gyro_bias = b_w, accel_bias = b_a, odom_scale = 1 (EuRoC has no odometer).
// The biases are the EuRoC authors' estimates (their GT is an IMU + Vicon fusion).
struct EurocGroundTruthLog {
  std::vector<std::int64_t> t_ns;        // exact stamps, UNIX epoch ns
  std::vector<GroundTruthState> states;  // states[i].t = t_ns[i] / 1e9
};
EurocGroundTruthLog readEurocGroundTruthStates(const std::string& path);

}  // namespace raillomer::io
