// WheelSlipDetector (pipeline/wheel_slip.h): the odometer against the accelerometer.
// Synthetic streams at 400 Hz (IMU) with the odometer sampled and held at 50 Hz, noise as the
// simulator's rigs (0.02 m/s white + 0.01 m/s quantization) and an accelerometer error of
// 0.02 m/s^2 (bias + 0.1 deg of attitude error), the worst case the threshold is set for.
#include <cmath>
#include <random>

#include "raillomer/pipeline/wheel_slip.h"

#include "raillomer_catch.h"

namespace {

using raillomer::pipeline::WheelSlipConfig;
using raillomer::pipeline::WheelSlipDetector;

constexpr double kPi = 3.14159265358979323846;

struct Burst {
  double begin_s = 0.0, duration_s = 0.0, magnitude = 0.0;  // relative excess speed (slide < 0)
  double at(double t) const {
    if (t < begin_s || t >= begin_s + duration_s) return 0.0;
    return magnitude * std::sin(kPi * (t - begin_s) / duration_s);
  }
};

// Runs t in [0, T) with true speed v(t) = v0 + a t; returns the times at which the detector
// reported slipping (sampled every IMU period).
struct Run {
  std::vector<double> flagged_t;
  int episodes = 0;
};
Run simulate(double T, double v0, double a, const Burst& burst, double accel_error, unsigned seed) {
  WheelSlipDetector det{WheelSlipConfig{}};
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Run r;
  double held = 0.0;
  for (int i = 0; i * 0.0025 < T; ++i) {
    const double t = i * 0.0025;
    const double v = v0 + a * t;
    if (i % 8 == 0) {  // 50 Hz odometer, held between samples
      const double m = v * (1.0 + burst.at(t)) + 0.02 * n(rng);
      held = std::round(m / 0.01) * 0.01;
    }
    if (det.add(t, held, a + accel_error + 0.003 * n(rng))) r.flagged_t.push_back(t);
  }
  r.episodes = det.episodes();
  return r;
}

}  // namespace

TEST_CASE("no false alarm over 10 minutes of clean odometer data, accelerating and cruising", "[pipeline][slip]") {
  // d without slip: odometer noise at both ends (0.0065 m/s each after the 0.2 s average of 10
  // samples) and 0.02 m/s^2 x 1 s of accelerometer error: the 0.08 m/s threshold is 6.5 sigma
  // away, so a false alarm in these 1200 s would be a real defect.
  for (double accel_error : {0.02, -0.02}) {
    const Run cruise = simulate(300.0, 20.0, 0.0, Burst{}, accel_error, 7);
    const Run accel = simulate(300.0, 0.0, 0.1, Burst{}, accel_error, 8);
    CHECK(cruise.episodes == 0);
    CHECK(accel.episodes == 0);
  }
}

TEST_CASE("a 5 % traction slip at 9 m/s is flagged early in the burst and released after it", "[pipeline][slip]") {
  const Burst b{20.0, 2.0, 0.05};  // peak excess 0.45 m/s
  const Run r = simulate(40.0, 9.0, 0.0, b, 0.02, 11);
  REQUIRE(r.episodes == 1);
  REQUIRE_FALSE(r.flagged_t.empty());
  // e(t) = 0.05 sin(pi t / 2): 0.08 m/s of excess at 9 m/s is reached 0.11 s into the burst; the
  // 0.2 s speed average delays it by <= 0.2 s: flagged before 0.35 s.
  CHECK(r.flagged_t.front() >= b.begin_s);
  CHECK(r.flagged_t.front() < b.begin_s + 0.35);
  // Flagged through the burst's peak and released within 1 s after its end (release hold 0.3 s
  // plus the 0.2 s average, with margin).
  CHECK(r.flagged_t.back() > b.begin_s + 1.0);
  CHECK(r.flagged_t.back() < b.begin_s + b.duration_s + 1.0);
}

TEST_CASE("a long slide while braking is flagged for its whole middle", "[pipeline][slip]") {
  // 20 % slide over 4 s while braking at 0.4 m/s^2 from 10 m/s: in the middle the excess is
  // nearly constant, which a fixed-horizon difference would miss; the frozen anchor does not.
  const Burst b{10.0, 4.0, -0.20};
  const Run r = simulate(20.0, 10.0, -0.4, b, -0.02, 12);
  REQUIRE(r.episodes >= 1);
  // Every IMU sample in [begin + 0.5 s, begin + 3.5 s) is flagged: 3 s at 400 Hz.
  int in_middle = 0;
  for (double t : r.flagged_t)
    if (t >= b.begin_s + 0.5 && t < b.begin_s + 3.5) ++in_middle;
  CHECK(std::abs(in_middle - 1200) <= 1);  // +-1: sample times on the interval's ends
}

TEST_CASE("the slip detector rejects inconsistent settings and samples", "[pipeline][slip]") {
  WheelSlipConfig c;
  c.release_mps = c.threshold_mps * 2.0;
  CHECK_THROWS_AS(WheelSlipDetector{c}, std::invalid_argument);
  c = WheelSlipConfig{};
  c.max_hold_s = c.horizon_s;
  CHECK_THROWS_AS(WheelSlipDetector{c}, std::invalid_argument);
  WheelSlipDetector d{WheelSlipConfig{}};
  d.add(1.0, 5.0, 0.0);
  CHECK_THROWS_AS(d.add(1.0, 5.0, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(d.add(2.0, NAN, 0.0), std::invalid_argument);
}
