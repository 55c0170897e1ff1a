#pragma once
// Trajectories in the TUM RGB-D format: one pose per line, `t x y z qx qy qz qw` separated by
// blanks, t in seconds, position in metres, Hamilton quaternion in [x y z w] order; lines
// starting with '#' are comments. The pose is T_w_x: the trajectory frame in the world frame.
// Also the EuRoC ground-truth CSV (integer ns, quaternion w x y z), converted to the same type.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::io {

struct StampedPose {
  double t = 0.0;                                          // s
  Eigen::Vector3d p = Eigen::Vector3d::Zero();             // m, position in the world frame
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();   // orientation, world <- frame
};

// Options of readTum. The default tolerance admits the 4-decimal quaternions of the TUM RGB-D
// ground truths (rounding moves the norm by up to 2 * 0.5e-4 = 1e-4); quaternions are
// normalized after the check.
struct TumReadOptions {
  double quaternion_norm_tolerance = 1e-3;
  // A line whose time equals the previous line's is an error by default. When true it is
  // dropped (the first pose of that time is kept) and its line number reported through
  // readTum's dropped_lines: real files have this defect (fr2_desk_groundtruth.txt line 10863,
  // times rounded to 0.1 ms at 300 Hz). Times going backwards are always an error.
  bool drop_duplicate_times = false;
};

// Reads a TUM file. Throws DataError (file, line, expectation) on a missing file, a line that is
// not 8 numbers, NaN/Inf, a non-unit quaternion, times not strictly increasing, a truncated last
// line, or a file without any pose.
// dropped_lines (optional) receives the 1-based lines dropped under drop_duplicate_times.
std::vector<StampedPose> readTum(const std::string& path, const TumReadOptions& options = {},
                                 std::vector<long>* dropped_lines = nullptr);

// Writes a TUM file: a '#' header line, times with exactly 9 decimals, other numbers in the
// shortest form that parses back to the same double. Throws DataError if the file cannot be
// written, std::invalid_argument for non-finite values or non-increasing times.
void writeTum(const std::string& path, const std::vector<StampedPose>& poses);

// Reads EuRoC `state_groundtruth_estimate0/data.csv` (or its first 8 columns in any EuRoC
// pose CSV): `#timestamp [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z, ...`; t = ns / 1e9.
std::vector<StampedPose> readEurocPoses(const std::string& path);

}  // namespace raillomer::io
