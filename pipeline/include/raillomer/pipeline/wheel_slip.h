#pragma once
// Wheel slip / slide detection: the odometer against the accelerometer.
//
// A driven or braked wheel on wet or icy rail turns faster (traction slip) or slower (slide)
// than the vehicle moves, for 0.5-4 s, by up to tens of percent. The odometer then reports a
// wrong speed while the IMU does not notice anything; inside the preintegration (paper eq. 6-8)
// the wrong speed pulls the velocity, the scale state and, through the centripetal term of a
// curve, even the gyroscope bias (yaw drift). This detector compares the change of the scaled
// odometer speed since an anchor time with the integral of the IMU's along-track acceleration
// over the same span:
//     d(t) = [c s(t) - c s(t_a)] - int_{t_a}^{t} a_x dt
// where a_x is the acceleration of the vehicle along the odometer's x axis (gravity removed with
// the estimated attitude). Without slip d is the odometer noise (both ends averaged) plus the
// integrated accelerometer error (bias and attitude error, ~0.01-0.02 m/s^2, times the span).
// The anchor trails the newest sample by `horizon_s` while |d| stays below `threshold_mps`; when
// |d| exceeds it, the anchor freezes at the last time the wheel was known to roll (a slip burst
// rises smoothly, so the frozen anchor stays before its start) and the odometer is reported as
// slipping until |d| falls back below `release_mps + accel_error_mps2 * (t - t_a)` (the
// integrated accelerometer error grows with the frozen span) for `release_hold_s`, or until
// `max_hold_s` has passed since the anchor (that error would then dominate d: re-anchor).
//
// It flags; it does not correct. The pipeline then gives the odometer's forward speed in the
// affected frames a large noise (the non-holonomic lateral and vertical constraints stay valid:
// the wheel still runs on the rail) and deskews those frames with the IMU-propagated velocity.
#include <deque>

namespace raillomer::pipeline {

struct WheelSlipConfig {
  bool enabled = true;
  double horizon_s = 1.0;          // s: span between the anchor and the newest sample
  double speed_average_s = 0.2;    // s: odometer speeds are averaged over this at both ends
  double threshold_mps = 0.08;     // m/s: |d| above this is slip
  double release_mps = 0.04;       // m/s: |d| below this (for release_hold_s) ends it...
  double accel_error_mps2 = 0.02;  // m/s^2: ...plus this times the frozen span
  double release_hold_s = 0.3;     // s
  double max_hold_s = 8.0;         // s: longest a frozen anchor is kept
};

class WheelSlipDetector {
 public:
  explicit WheelSlipDetector(const WheelSlipConfig& config);

  // One sample: time t (s, increasing), the scaled odometer speed c*s (m/s) and the vehicle's
  // acceleration along the odometer x axis (m/s^2), both at t. Returns slipping().
  bool add(double t, double scaled_speed_mps, double accel_along_mps2);

  bool slipping() const { return slipping_; }
  // d(t) of the newest sample (m/s), and the time it refers to.
  double discrepancy() const { return d_; }
  // Number of slip episodes started so far.
  int episodes() const { return episodes_; }

 private:
  struct Sample {
    double t, speed, integral;  // integral: int a_x dt from the first sample to t
  };
  double averagedSpeed(std::size_t last) const;  // mean speed over speed_average_s ending at index last
  std::size_t indexAtOrBefore(double t) const;

  WheelSlipConfig config_;
  std::deque<Sample> samples_;
  bool slipping_ = false;
  bool frozen_ = false;
  double anchor_t_ = 0.0;
  double below_since_ = -1.0;
  double d_ = 0.0;
  int episodes_ = 0;
};

}  // namespace raillomer::pipeline
