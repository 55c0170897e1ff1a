#pragma once
// LiDAR preprocessing (paper IV-B, first step; issue 7): drop returns that cannot be used before
// deskewing and feature extraction, and count every dropped return by reason.
//
//  - non-finite coordinates (NaN/Inf from a driver or a corrupted file): counted, never silently
//    dropped;
//  - too near: "the range measuring error in the axial direction is large for short-distance"
//    (paper IV-B), and returns from the vehicle body / the sensor window are near too;
//  - too far: beyond the sensor's specified range the return is noise or a multipath ghost;
//  - optionally, intensity outside [min_intensity, max_intensity] (e.g. retro-reflector blooming).
//
// The kept points stay in their original order (the scan sequence) and each keeps the index of
// its slot in the input frame, so that feature extraction can tell that two points adjacent in
// the output were not adjacent in the scan (a removed return in between).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "raillomer/io/messages.h"

namespace raillomer::lidar {

struct PreprocessConfig {
  // m. Livox Horizon: blind zone 0.5 m and a range error that grows near it; 1.0 m also removes
  // returns from a sensor housing or a windscreen wiper in front of the window.
  double min_range_m = 1.0;
  // m. Livox Horizon: 260 m at 80 % reflectivity is its specified maximum; farther returns are
  // not specified (noise, multipath).
  double max_range_m = 260.0;
  // Intensity filter on the 0-255 reflectivity scale, off by default (the full scale is kept).
  bool intensity_filter = false;
  float min_intensity = 0.f;
  float max_intensity = 255.f;

  // Throws raillomer::ConfigError naming `key_prefix`.<field> and the expected value.
  void validate(const std::string& source = "<lidar preprocess config>",
                const std::string& key_prefix = "lidar.preprocess") const;
};

struct PreprocessStats {
  std::size_t input = 0;
  std::size_t non_finite = 0;     // any of x, y, z, intensity or time_offset_s not finite
  std::size_t too_near = 0;       // range < min_range_m
  std::size_t too_far = 0;        // range > max_range_m
  std::size_t intensity_out = 0;  // outside [min_intensity, max_intensity] (filter on)
  std::size_t kept = 0;
  std::size_t dropped() const { return non_finite + too_near + too_far + intensity_out; }
};

// A preprocessed frame: the kept points in scan order, slot[i] = index of points[i] in the
// input frame (strictly increasing).
struct PreprocessedFrame {
  double t = 0.0;           // s, frame start (as the input)
  double duration_s = 0.0;  // s
  std::vector<io::LidarPoint> points;
  std::vector<std::uint32_t> slot;
  PreprocessStats stats;
};

PreprocessedFrame preprocess(const io::LidarFrame& frame, const PreprocessConfig& config);

}  // namespace raillomer::lidar
