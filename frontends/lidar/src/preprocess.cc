#include "raillomer/lidar/preprocess.h"

#include <cmath>
#include <limits>

#include "raillomer/graph/errors.h"

namespace raillomer::lidar {

void PreprocessConfig::validate(const std::string& source, const std::string& key_prefix) const {
  if (!(std::isfinite(min_range_m) && min_range_m >= 0.0))
    throw ConfigError(source, 0, key_prefix + ".min_range_m", "a finite range >= 0 m", std::to_string(min_range_m));
  if (!(std::isfinite(max_range_m) && max_range_m > min_range_m))
    throw ConfigError(source, 0, key_prefix + ".max_range_m", "a finite range > min_range_m (" +
                      std::to_string(min_range_m) + " m)", std::to_string(max_range_m));
  if (intensity_filter && !(std::isfinite(min_intensity) && std::isfinite(max_intensity) &&
                            min_intensity <= max_intensity))
    throw ConfigError(source, 0, key_prefix + ".max_intensity", "finite min_intensity <= max_intensity",
                      std::to_string(min_intensity) + " > " + std::to_string(max_intensity));
}

PreprocessedFrame preprocess(const io::LidarFrame& frame, const PreprocessConfig& config) {
  PreprocessedFrame out;
  out.t = frame.t;
  out.duration_s = frame.duration_s;
  out.points.reserve(frame.points.size());
  out.slot.reserve(frame.points.size());
  out.stats.input = frame.points.size();
  const double min_r2 = config.min_range_m * config.min_range_m;
  const double max_r2 = config.max_range_m * config.max_range_m;
  for (std::size_t i = 0; i < frame.points.size(); ++i) {
    const io::LidarPoint& p = frame.points[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.intensity) &&
          std::isfinite(p.time_offset_s))) {
      ++out.stats.non_finite;
      continue;
    }
    const double r2 = double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z;
    if (r2 < min_r2) {
      ++out.stats.too_near;
      continue;
    }
    if (r2 > max_r2) {
      ++out.stats.too_far;
      continue;
    }
    if (config.intensity_filter && (p.intensity < config.min_intensity || p.intensity > config.max_intensity)) {
      ++out.stats.intensity_out;
      continue;
    }
    out.points.push_back(p);
    out.slot.push_back(static_cast<std::uint32_t>(i));
  }
  out.stats.kept = out.points.size();
  return out;
}

}  // namespace raillomer::lidar
