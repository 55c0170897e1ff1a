#pragma once
// Speed profile of a run along the track: a sequence of phases (speed changes, cruising, dwells,
// stops at stations) turned into chainage s(t), speed and acceleration as closed-form functions.
// Speed changes follow a half-cosine, v = v0 + dv (1 - cos(pi tau / T)) / 2, so the acceleration
// rises from zero, peaks at the configured rate in the middle and returns to zero: s(t) is C2
// (continuous acceleration, as a jerk-limited train), which keeps the ideal IMU signals
// continuous. T = pi |dv| / (2 rate) makes the peak acceleration exactly the configured rate.
//
// The speed here is along increasing chainage (>= 0: the vehicle runs from the start towards the
// end of the line). Whether the body faces forward or backward is RunConfig::backward.
#include <stdexcept>
#include <string>
#include <vector>

namespace raillomer::sim {

struct SpeedPhase {
  enum class Kind { kChangeSpeed, kCruiseDistance, kCruiseDuration, kDwell, kStopAt };
  Kind kind = Kind::kCruiseDuration;
  double speed_mps = 0.0;   // kChangeSpeed: target speed
  double rate_mps2 = 0.0;   // kChangeSpeed, kStopAt: peak acceleration / deceleration magnitude
  double distance_m = 0.0;  // kCruiseDistance
  double duration_s = 0.0;  // kCruiseDuration, kDwell
  double stop_at_m = 0.0;   // kStopAt: cruise at the current speed, then brake to stop exactly here
  std::string label;        // e.g. the station name, for messages
};

struct RunConfig {
  double start_m = 0.0;          // chainage at t = 0
  double start_speed_mps = 0.0;  // speed at t = 0
  bool backward = false;         // body x axis points against the motion (odometer reads < 0)
  std::vector<SpeedPhase> phases;
};

// A phase that cannot be run (e.g. a stop closer than the braking distance).
class SpeedProfileError : public std::invalid_argument {
 public:
  SpeedProfileError(std::size_t phase_index, const std::string& message)
      : std::invalid_argument(message), phase_index_(phase_index) {}
  std::size_t phaseIndex() const { return phase_index_; }

 private:
  std::size_t phase_index_;
};

class SpeedProfile {
 public:
  explicit SpeedProfile(const RunConfig& run);

  double duration() const { return duration_; }  // s
  double startChainage() const { return run_.start_m; }
  double endChainage() const;
  double distance() const { return endChainage() - startChainage(); }  // m

  // Outside [0, duration()] the speed at the nearest end is held (constant-speed extrapolation).
  double chainage(double t) const;      // m
  double speed(double t) const;         // m/s along increasing chainage
  double acceleration(double t) const;  // m/s^2

  struct Stop {
    double t_begin = 0.0, t_end = 0.0, at_m = 0.0;
    std::string label;
  };
  // Dwells (speed zero), for tests and the preview.
  std::vector<Stop> stops() const;
  // Largest configured acceleration/deceleration magnitude of any phase.
  double maxConfiguredRate() const { return max_rate_; }
  const RunConfig& run() const { return run_; }

 private:
  struct Segment {
    double t0 = 0.0, duration = 0.0, s0 = 0.0, v0 = 0.0, dv = 0.0;  // dv != 0: half-cosine blend
    bool dwell = false;
    std::string label;
  };
  const Segment& segmentAt(double t) const;
  RunConfig run_;
  std::vector<Segment> segments_;
  double duration_ = 0.0;
  double max_rate_ = 0.0;
};

}  // namespace raillomer::sim
