#pragma once
// LiDAR frames as binary PCD v0.7 files (the Point Cloud Library format), one frame per file.
// Layout (docs/DATASET.md "lidar/"): the text header
//   # .PCD v0.7 - Point Cloud Data file format
//   VERSION 0.7
//   FIELDS x y z intensity t
//   SIZE 4 4 4 4 4
//   TYPE F F F F F
//   COUNT 1 1 1 1 1
//   WIDTH <n>
//   HEIGHT 1
//   VIEWPOINT 0 0 0 1 0 0 0
//   POINTS <n>
//   DATA binary
// followed by exactly n * 20 bytes (the reader also accepts the zero padding PCL appends): per point x, y, z (m, in L), intensity, t = time offset
// from the frame start (s), each a little-endian IEEE-754 float32. pcl::io::loadPCDFile reads
// these files. The frame's start time and duration are not in the file: the dataset index
// lidar.csv holds them (t_ns, duration_ns).
#include <string>
#include <vector>

#include "raillomer/io/messages.h"

namespace raillomer::io {

// Whether a point's time offset is valid for a frame of duration_s: 0 <= t <= duration_s, the
// comparison made in float32 (t is stored as float32, so the bound is duration_s rounded to
// float32; rounding is monotonic, so any true offset in [0, duration_s] passes).
bool pcdTimeOffsetInRange(float time_offset_s, double duration_s);

// Writes frame.points to path (frame.t and frame.duration_s are not stored in the file).
// Throws std::invalid_argument (a caller bug: the file would be unreadable) for a non-finite
// coordinate, intensity or duration, a negative duration, or a time offset outside
// [0, frame.duration_s]; DataError(path, 0, ...) when the file cannot be written.
void writePcd(const std::string& path, const std::vector<LidarPoint>& points, double duration_s);
inline void writePcd(const std::string& path, const LidarFrame& frame) {
  writePcd(path, frame.points, frame.duration_s);
}

// Reads a binary PCD file of the layout above (comment lines starting with '#' are allowed in
// the header, as PCL writes one). Returns the frame with t = t_s, duration_s = duration_s.
// Strict: every problem is a DataError naming path and the 1-based header line (a missing or
// unexpected header line, FIELDS/SIZE/TYPE/COUNT other than above, HEIGHT != 1, WIDTH != POINTS,
// a VIEWPOINT other than the identity, DATA other than binary), or, for the data, line 0 and the
// 0-based point index (truncated data, bytes after the last point other than PCL's zero padding
// of less than 64 KiB, a non-finite value, a time offset outside [0, duration_s] per
// pcdTimeOffsetInRange).
LidarFrame readPcd(const std::string& path, double t_s, double duration_s);

}  // namespace raillomer::io
