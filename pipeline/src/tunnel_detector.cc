#include "raillomer/pipeline/tunnel_detector.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace raillomer::pipeline {

TunnelDetector::TunnelDetector(const TunnelConfig& config) : config_(config) {
  if (!(config.window_m > 0.0) || !std::isfinite(config.window_m))
    throw std::invalid_argument("TunnelDetector: window_m must be > 0, got " + std::to_string(config.window_m));
  if (!(config.min_corridor_fraction > 0.0 && config.min_corridor_fraction <= 1.0))
    throw std::invalid_argument("TunnelDetector: min_corridor_fraction must be in (0, 1], got " +
                                std::to_string(config.min_corridor_fraction));
}

bool TunnelDetector::update(double ds, bool corridor) {
  if (!(ds >= 0.0) || !std::isfinite(ds))
    throw std::invalid_argument("TunnelDetector::update: ds must be finite and >= 0, got " + std::to_string(ds));
  if (ds > 0.0) {  // a standing frame adds nothing: the share stays that of the approach
    steps_.push_back({ds, corridor});
    total_m_ += ds;
    if (corridor) corridor_m_ += ds;
  }
  // Drop the oldest steps while the rest still cover the window.
  while (steps_.size() > 1 && total_m_ - steps_.front().ds >= config_.window_m) {
    total_m_ -= steps_.front().ds;
    if (steps_.front().corridor) corridor_m_ -= steps_.front().ds;
    steps_.pop_front();
  }
  return corridor && corridorShare() >= config_.min_corridor_fraction;
}

double TunnelDetector::corridorShare() const {
  if (total_m_ <= 0.0) return 0.0;
  // The oldest step may reach past the window: count only its part inside it.
  const double excess = std::max(0.0, total_m_ - config_.window_m);
  const double corridor_in = corridor_m_ - (steps_.front().corridor ? std::min(excess, steps_.front().ds) : 0.0);
  return corridor_in / std::min(total_m_, config_.window_m);
}

}  // namespace raillomer::pipeline
