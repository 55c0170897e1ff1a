#pragma once
// Straight-track recognition for OLIS's heading constraint (factors/heading.h).
//
// Why. Without GNSS the heading of OLIS drifts with the yaw gyroscope bias: only the LiDAR's yaw
// against its own, drifting, local map observes that bias, and a 5-18 deg/h error persists for
// minutes (benchmarks/RESULTS.md, "Where the remaining ATE comes from"). A railway line is made
// of straights, transition spirals and circular curves, and along a straight the track's heading
// does not change. So while the vehicle is on a recognised straight, every new state gets a
// HeadingFactor that holds its forward axis at one reference heading: the gyro bias becomes
// observable there, and the heading stops drifting for as long as the straight lasts.
//
// How a straight is recognised, from the IMU alone (the LiDAR registration is what drifts; the
// constraint must not be judged by what it corrects). Each state adds the distance travelled
// since the previous one (ds, from the estimate) and the heading increment of the forward axis
// that the gyroscope gives over that frame with the current bias estimate (dpsi, the
// preintegrated rotation). Their running sum psi_dr(s) is a dead-reckoned heading over distance.
//   - Enter when the last `window_m` metres have been travelled at >= `min_speed_mps` and
//     psi_dr spans at most `max_span_rad` over them, and changed by at most
//     `max_short_change_rad` over the last `short_window_m`: a curve of radius R over L metres
//     turns by L / R (L = 100 m, R = 7000 m: 14 mrad), a straight by the gyro noise (0.37 mrad
//     over 100 m at 11 m/s with the rigs' 0.007 deg/s/sqrt(Hz)) and the bias error times the
//     time (18 deg/h over 100 m at 11 m/s: 0.8 mrad). The reference is the heading estimate of
//     the newest state at that moment.
//   - Leave as soon as either test fails. The span bounds how far the true heading has turned
//     from the straight when the factor stops: 2 mrad, reached ~120 m into a 500 m transition to
//     R = 7000 m and ~20 m into a 60 m one to R = 1500 m. The short change test adds nothing
//     there; it ends a straight quickly when a sharp turn starts within the span's window of a
//     previous wiggle.
//   - Leave too when the bias estimate's vertical component has moved by more than
//     `max_bias_change_radps` since the entry: the constraint must not make a curve look
//     straight by pulling the bias (a curve at 11 m/s and R = 7000 m needs 320 deg/h).
//   - Below `min_speed_mps` nothing is added and nothing changes: a stop on a straight keeps it.
// The sums use the estimate's own increments, never ground truth.
#include <cstddef>
#include <deque>
#include <optional>

namespace raillomer::pipeline {

struct StraightTrackConfig {
  bool enabled = false;
  double window_m = 100.0;             // m: span test length (and the distance needed to enter)
  double max_span_rad = 0.002;         // rad: max - min of psi_dr over window_m
  double short_window_m = 30.0;        // m: change test length
  double max_short_change_rad = 0.0015; // rad: |psi_dr(now) - psi_dr(now - short_window_m)|
  double min_speed_mps = 3.0;          // m/s
  double max_bias_change_radps = 1e-4; // rad/s (~20 deg/h)
  double sigma_rad = 0.002;            // rad: the HeadingFactor's sigma
  double huber_scale = 3.0;            // whitened residual beyond this is down-weighted
  // Whether a corridor frame (OLIS: lidar.along_track_corridor_ratio, on the registration's
  // information) gets the factor too. A tunnel's walls hold the heading; the entry's frozen
  // heading then only adds its own error (RESULTS, "Corridors": sim-ch-tunnel 0.104 -> 0.065 %).
  // The detector runs on either way.
  bool in_corridors = true;
};

class StraightTrackDetector {
 public:
  explicit StraightTrackDetector(const StraightTrackConfig& config);

  // One state: ds (m, >= 0) travelled since the previous state, dpsi (rad) the gyro's heading
  // increment of the forward axis over the same frame, speed (m/s) at the state, psi (rad) the
  // current heading estimate of the forward axis, bias_z (rad/s) the gyro bias estimate's
  // component about W's vertical. Returns the reference heading when the new state is on a
  // recognised straight (its HeadingFactor's psi_ref), nullopt otherwise.
  std::optional<double> update(double ds, double dpsi, double speed, double psi, double bias_z);

  bool onStraight() const { return on_; }
  int straightsEntered() const { return entered_; }
  // Why the last straight ended (for the scan report and the tests).
  enum class Exit { kNone, kSpan, kShortChange, kBias };
  Exit lastExit() const { return last_exit_; }

 private:
  struct Sample {
    double s, psi;  // cumulative distance (m) and dead-reckoned heading (rad)
  };
  bool spanOk() const;
  bool shortOk() const;

  StraightTrackConfig config_;
  std::deque<Sample> history_;  // covers at least window_m behind the newest sample
  double s_ = 0.0, psi_dr_ = 0.0;
  double moving_since_s_ = 0.0;  // distance at which the current run at >= min_speed began
  bool moving_ = false;
  bool on_ = false;
  double ref_ = 0.0, bias_at_entry_ = 0.0;
  int entered_ = 0;
  Exit last_exit_ = Exit::kNone;
};

}  // namespace raillomer::pipeline
