#include "raillomer/pipeline/wheel_slip.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace raillomer::pipeline {

WheelSlipDetector::WheelSlipDetector(const WheelSlipConfig& config) : config_(config) {
  if (!(config.horizon_s > 0.0) || !(config.speed_average_s >= 0.0) || !(config.threshold_mps > 0.0) ||
      !(config.release_mps > 0.0) || config.release_mps > config.threshold_mps || !(config.release_hold_s >= 0.0) || !(config.accel_error_mps2 >= 0.0) ||
      !(config.max_hold_s > config.horizon_s))
    throw std::invalid_argument(
        "WheelSlipDetector: need horizon_s > 0, speed_average_s >= 0, 0 < release_mps <= threshold_mps, "
        "release_hold_s >= 0, accel_error_mps2 >= 0 and max_hold_s > horizon_s");
}

std::size_t WheelSlipDetector::indexAtOrBefore(double t) const {
  // Samples are few (horizon / IMU period): a backward scan is cheap and cache friendly.
  std::size_t i = samples_.size() - 1;
  while (i > 0 && samples_[i].t > t) --i;
  return i;
}

double WheelSlipDetector::averagedSpeed(std::size_t last) const {
  const double t_end = samples_[last].t;
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = last + 1; i-- > 0;) {
    if (t_end - samples_[i].t > config_.speed_average_s) break;
    sum += samples_[i].speed;
    ++n;
  }
  return sum / n;
}

bool WheelSlipDetector::add(double t, double scaled_speed_mps, double accel_along_mps2) {
  if (!config_.enabled) return false;
  if (!std::isfinite(t) || !std::isfinite(scaled_speed_mps) || !std::isfinite(accel_along_mps2))
    throw std::invalid_argument("WheelSlipDetector::add: non-finite sample");
  if (!samples_.empty() && !(t > samples_.back().t))
    throw std::invalid_argument("WheelSlipDetector::add: times must increase");
  double integral = 0.0;
  if (!samples_.empty()) {
    // Trapezoid needs the previous acceleration: keep it implicitly as a rectangle of the newest
    // value; at 100-400 Hz the difference is far below the odometer noise.
    integral = samples_.back().integral + accel_along_mps2 * (t - samples_.back().t);
  } else {
    anchor_t_ = t;
  }
  samples_.push_back({t, scaled_speed_mps, integral});

  // Trailing anchor while the wheel rolls.
  if (!frozen_) anchor_t_ = std::max(anchor_t_, t - config_.horizon_s);
  // Drop samples older than what the anchor and its speed average need.
  while (samples_.size() > 2 && samples_[1].t < anchor_t_ - config_.speed_average_s) samples_.pop_front();

  const std::size_t ia = indexAtOrBefore(anchor_t_);
  const std::size_t in = samples_.size() - 1;
  d_ = (averagedSpeed(in) - averagedSpeed(ia)) - (samples_[in].integral - samples_[ia].integral);

  if (!slipping_) {
    if (std::abs(d_) > config_.threshold_mps) {
      slipping_ = true;
      frozen_ = true;
      below_since_ = -1.0;
      ++episodes_;
    }
  } else {
    if (std::abs(d_) < config_.release_mps + config_.accel_error_mps2 * (t - anchor_t_)) {
      if (below_since_ < 0.0) below_since_ = t;
      if (t - below_since_ >= config_.release_hold_s) slipping_ = false;
    } else {
      below_since_ = -1.0;
    }
    if (t - anchor_t_ > config_.max_hold_s) slipping_ = false;
    if (!slipping_) {
      // A fresh anchor at the release: one trailing into the episode would see its speed change
      // as a new slip.
      frozen_ = false;
      anchor_t_ = t;
    }
  }
  return slipping_;
}

}  // namespace raillomer::pipeline
