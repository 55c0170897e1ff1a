#include "raillomer/pipeline/straight_track.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace raillomer::pipeline {

StraightTrackDetector::StraightTrackDetector(const StraightTrackConfig& config) : config_(config) {
  if (!(config.window_m > 0.0) || !(config.short_window_m > 0.0) || config.short_window_m > config.window_m)
    throw std::invalid_argument("StraightTrackDetector: need 0 < short_window_m <= window_m");
  if (!(config.max_span_rad > 0.0) || !(config.max_short_change_rad > 0.0) || !(config.sigma_rad > 0.0) ||
      !(config.max_bias_change_radps > 0.0) || !(config.min_speed_mps >= 0.0))
    throw std::invalid_argument("StraightTrackDetector: thresholds and sigma must be > 0");
}

bool StraightTrackDetector::spanOk() const {
  // history_ spans >= window_m: every sample within window_m of the newest, plus the one before.
  double lo = psi_dr_, hi = psi_dr_;
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    lo = std::min(lo, it->psi);
    hi = std::max(hi, it->psi);
    if (s_ - it->s >= config_.window_m) break;
  }
  return hi - lo <= config_.max_span_rad;
}

bool StraightTrackDetector::shortOk() const {
  // The newest sample at least short_window_m behind (the history always reaches that far once
  // window_m has been travelled).
  for (auto it = history_.rbegin(); it != history_.rend(); ++it)
    if (s_ - it->s >= config_.short_window_m) return std::abs(psi_dr_ - it->psi) <= config_.max_short_change_rad;
  return false;
}

std::optional<double> StraightTrackDetector::update(double ds, double dpsi, double speed, double psi, double bias_z) {
  if (!std::isfinite(ds) || ds < 0.0 || !std::isfinite(dpsi) || !std::isfinite(psi) || !std::isfinite(bias_z))
    throw std::invalid_argument("StraightTrackDetector: non-finite or negative input");
  s_ += ds;
  psi_dr_ += dpsi;
  history_.push_back({s_, psi_dr_});
  // Keep one sample at or beyond window_m behind the newest.
  while (history_.size() > 2 && s_ - history_[1].s >= config_.window_m) history_.pop_front();
  if (!(speed >= config_.min_speed_mps)) {
    moving_ = false;
    return std::nullopt;  // a stop keeps the straight; no factor at a crawl
  }
  if (!moving_) {
    moving_ = true;
    moving_since_s_ = s_ - ds;  // the run began with this step
  }
  if (on_) {
    Exit why = Exit::kNone;
    if (!spanOk())
      why = Exit::kSpan;
    else if (!shortOk())
      why = Exit::kShortChange;
    else if (std::abs(bias_z - bias_at_entry_) > config_.max_bias_change_radps)
      why = Exit::kBias;
    if (why == Exit::kNone) return ref_;
    on_ = false;
    last_exit_ = why;
    return std::nullopt;
  }
  // Entry: window_m travelled at speed, both tests pass.
  if (s_ - moving_since_s_ < config_.window_m || !spanOk() || !shortOk()) return std::nullopt;
  on_ = true;
  ++entered_;
  ref_ = psi;
  bias_at_entry_ = bias_z;
  return ref_;
}

}  // namespace raillomer::pipeline
