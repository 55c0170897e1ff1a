// StraightTrackDetector (pipeline/straight_track.h): straights recognised from the gyro's heading
// over distance. Synthetic lines of straights, clothoid transitions and circular curves, sampled
// once per LiDAR frame (0.1 s), with the simulator rigs' gyro white noise (0.007 deg/s/sqrt(Hz))
// and a yaw bias error left in the increments (the detector sees the gyro with the current bias
// estimate, so the error is what that estimate misses).
#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>
#include <vector>

#include "raillomer/pipeline/straight_track.h"

#include "raillomer_catch.h"

namespace {

using raillomer::pipeline::StraightTrackConfig;
using raillomer::pipeline::StraightTrackDetector;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 0.1;                                    // s per state
constexpr double kGyroNoise = 0.007 * kPi / 180.0;             // rad/s/sqrt(Hz)
constexpr double kDegPerHour = kPi / 180.0 / 3600.0;           // rad/s

// Horizontal alignment: a straight of `straight_m`, a transition of `transition_m` to radius
// R, a circular arc of `arc_m`, the transition out, and a second straight of `straight_m`.
struct Line {
  double straight_m, transition_m, radius_m, arc_m;
  double curvature(double s) const {
    const double k = 1.0 / radius_m;
    double x = s - straight_m;
    if (x < 0.0) return 0.0;
    if (x < transition_m) return k * x / transition_m;
    x -= transition_m;
    if (x < arc_m) return k;
    x -= arc_m;
    if (x < transition_m) return k * (1.0 - x / transition_m);
    return 0.0;
  }
  double curveBegin() const { return straight_m; }
  double curveEnd() const { return straight_m + 2.0 * transition_m + arc_m; }
  double length() const { return curveEnd() + straight_m; }
};

struct Trace {
  std::vector<double> s, psi_true;
  std::vector<std::optional<double>> ref;
  int entered = 0;
};

// Drives the detector along the line at `speed`; the bias error adds a steady heading rate.
Trace drive(const Line& line, double speed, double bias_error_radps, unsigned seed,
            const StraightTrackConfig& cfg = StraightTrackConfig{}) {
  StraightTrackDetector det(cfg);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Trace tr;
  double s = 0.0, psi = 0.3;
  const double ds = speed * kDt;
  while (s < line.length()) {
    // Midpoint rule for the turn over this step.
    const double dpsi_true = line.curvature(s + 0.5 * ds) * ds;
    s += ds;
    psi += dpsi_true;
    const double dpsi = dpsi_true + bias_error_radps * kDt + kGyroNoise * std::sqrt(kDt) * n(rng);
    tr.s.push_back(s);
    tr.psi_true.push_back(psi);
    tr.ref.push_back(det.update(ds, dpsi, speed, psi, 0.0));
  }
  tr.entered = det.straightsEntered();
  return tr;
}

}  // namespace

TEST_CASE("a straight is recognised after window_m and held without a false exit", "[pipeline][straight]") {
  // 3 km of straight. Over window_m = 100 m the heading random walk is 0.37 mrad (1 sigma at
  // 11 m/s, 9 s; 0.27 mrad at 21 m/s) and a bias error of b adds b x 100 m / v: 0.4 mrad for
  // 9 deg/h at 11 m/s, 0.4 mrad for 18 deg/h at 21 m/s. Against the 2 mrad span that leaves
  // >= 3.5 sigma of noise: no false exit in these runs. (18 deg/h at 11 m/s, 0.8 mrad, leaves
  // 3 sigma: the next case.)
  const Line straight{3000.0, 0.0, 1e9, 0.0};
  struct Case { double speed, bias_deg_h; };
  for (const Case c : {Case{11.0, 9.0}, Case{11.0, -9.0}, Case{21.0, 18.0}, Case{21.0, -18.0}, Case{5.5, 0.0}}) {
    for (unsigned seed : {1u, 2u, 3u}) {
      const Trace tr = drive(straight, c.speed, c.bias_deg_h * kDegPerHour, seed);
      INFO("speed " << c.speed << " bias " << c.bias_deg_h << " deg/h seed " << seed);
      REQUIRE(tr.entered == 1);
      size_t first = 0;
      while (!tr.ref[first]) ++first;
      // Entered once 100 m were travelled.
      REQUIRE(tr.s[first] >= 100.0 - 1e-9);
      REQUIRE(tr.s[first] <= 100.0 + 1.01 * c.speed * kDt);
      // The reference is the heading estimate at entry, and every later state keeps it.
      REQUIRE(*tr.ref[first] == tr.psi_true[first]);
      for (size_t i = first; i < tr.ref.size(); ++i) {
        REQUIRE(tr.ref[i].has_value());
        REQUIRE(*tr.ref[i] == *tr.ref[first]);
      }
    }
  }
}

TEST_CASE("with the worst bias error seen, a straight is still covered almost entirely", "[pipeline][straight]") {
  // 18 deg/h at 11 m/s (the window runs' worst before a straight has corrected the bias):
  // 0.8 mrad of drift per 100 m, so the span test is crossed now and then. The straight is
  // left and taken up again at once (the history still spans 100 m), so >= 95 % of its states
  // keep a factor; measured 100 % at seeds 1-5 with one re-entry among them.
  const Line straight{3000.0, 0.0, 1e9, 0.0};
  for (unsigned seed : {1u, 2u, 3u, 4u, 5u}) {
    const Trace tr = drive(straight, 11.0, 18.0 * kDegPerHour, seed);
    INFO("seed " << seed);
    size_t covered = 0, after_entry = 0;
    for (size_t i = 0; i < tr.s.size(); ++i) {
      if (tr.s[i] <= 100.0 + 1.1) continue;
      ++after_entry;
      if (tr.ref[i]) ++covered;
    }
    REQUIRE(covered >= 0.95 * after_entry);
    REQUIRE(tr.entered <= 3);
  }
}

TEST_CASE("the straight ends early in a transition, gentle or sharp, and never covers a curve",
          "[pipeline][straight]") {
  // The high-speed twins' gentle transitions (500 m to R = 7000 m at 11 m/s) are caught by the
  // span test, the general lines' sharp ones (60 m to 1500 m, 110 m to 450 m at 21 m/s) by the
  // short change test. Bound: the true heading of every state that got the factor is within
  // 2.5 mrad of the heading at its straight's entry (straight_track.h: 1.5-2.5 mrad at exit).
  struct Case { Line line; double speed; };
  for (const Case c : {Case{{1000.0, 500.0, 7000.0, 1400.0}, 11.0}, Case{{1000.0, 560.0, 5500.0, 1000.0}, 5.5},
                       Case{{1200.0, 60.0, 1500.0, 1200.0}, 21.0}, Case{{1200.0, 110.0, 450.0, 400.0}, 21.0},
                       Case{{800.0, 90.0, 500.0, 400.0}, 16.7}}) {
    for (unsigned seed : {4u, 5u}) {
      const Trace tr = drive(c.line, c.speed, 9.0 * kDegPerHour, seed);
      INFO("R " << c.line.radius_m << " transition " << c.line.transition_m << " m at " << c.speed << " m/s, seed "
                << seed);
      // Per recognised straight: the true heading of every state that got the factor stays
      // within 2.5 mrad of the true heading at the entry (the reference's meaning); no state in
      // the circular arc gets it; the first straight ends within the transition in.
      double worst = 0.0, psi_entry = 0.0, last_on_first_straight = 0.0;
      for (size_t i = 0; i < tr.s.size(); ++i) {
        if (!tr.ref[i]) continue;
        if (i == 0 || !tr.ref[i - 1]) psi_entry = tr.psi_true[i];
        worst = std::max(worst, std::abs(tr.psi_true[i] - psi_entry));
        const double arc_begin = c.line.curveBegin() + c.line.transition_m;
        REQUIRE_FALSE((tr.s[i] > arc_begin && tr.s[i] < arc_begin + c.line.arc_m));
        if (tr.s[i] < arc_begin) last_on_first_straight = tr.s[i];
      }
      INFO("last factor " << last_on_first_straight - c.line.curveBegin() << " m into the curve, heading "
                          << worst * 1e3 << " mrad off");
      REQUIRE(worst < 2.5e-3);
      // Both straights are used: of the states from 100 m into each straight to its end
      // (first) or to the line's end (second), >= 99 % have the factor at 11 m/s and above
      // (measured: all of them), >= 85 % at 5.5 m/s, where 9 deg/h of bias error drifts
      // 1.6 mrad per 100 m and a straight is left and taken up again now and then (measured
      // 89.9-100 %).
      size_t n1 = 0, c1 = 0, n2 = 0, c2 = 0;
      for (size_t i = 0; i < tr.s.size(); ++i) {
        if (tr.s[i] > 100.0 + c.speed * kDt && tr.s[i] < c.line.curveBegin()) {
          ++n1;
          if (tr.ref[i]) ++c1;
        }
        if (tr.s[i] > c.line.curveEnd() + 100.0 + c.speed * kDt) {
          ++n2;
          if (tr.ref[i]) ++c2;
        }
      }
      const double min_cover = c.speed > 10.0 ? 0.99 : 0.85;
      REQUIRE(c1 >= min_cover * n1);
      REQUIRE(c2 >= min_cover * n2);
    }
  }
}

TEST_CASE("a stop keeps the straight, the bias guard ends it, and bad input is refused", "[pipeline][straight]") {
  StraightTrackConfig cfg;
  StraightTrackDetector det(cfg);
  double psi = 1.0;
  std::optional<double> r;
  for (int i = 0; i < 100; ++i) r = det.update(1.1, 0.0, 11.0, psi, 0.0);  // 110 m at 11 m/s
  REQUIRE(r.has_value());
  REQUIRE(*r == 1.0);
  // Standing: no factor, still on the straight; moving again: the same reference at once.
  for (int i = 0; i < 50; ++i) REQUIRE_FALSE(det.update(0.0, 0.0, 0.0, psi + 0.01, 0.0).has_value());
  REQUIRE(det.onStraight());
  r = det.update(0.5, 0.0, 5.0, psi + 0.01, 0.0);
  REQUIRE(r.has_value());
  REQUIRE(*r == 1.0);
  // The bias estimate moves by 25 deg/h (> 1e-4 rad/s ~ 20.6 deg/h): the straight ends.
  r = det.update(1.1, 0.0, 11.0, psi, 25.0 * kDegPerHour);
  REQUIRE_FALSE(r.has_value());
  REQUIRE_FALSE(det.onStraight());
  REQUIRE(det.lastExit() == StraightTrackDetector::Exit::kBias);
  // Re-entry after a stop needs window_m at speed again (the history alone is not enough).
  for (int i = 0; i < 10; ++i) det.update(0.0, 0.0, 0.0, psi, 0.0);
  int steps = 0;
  while (!det.update(1.1, 0.0, 11.0, psi, 0.0)) ++steps;
  REQUIRE(steps == 90);  // the 91st step of 1.1 m reaches 100 m
  REQUIRE(det.straightsEntered() == 2);

  REQUIRE_THROWS_AS(det.update(-1.0, 0.0, 11.0, psi, 0.0), std::invalid_argument);
  REQUIRE_THROWS_AS(det.update(1.0, NAN, 11.0, psi, 0.0), std::invalid_argument);
  StraightTrackConfig bad = cfg;
  bad.short_window_m = 200.0;  // longer than window_m
  REQUIRE_THROWS_AS(StraightTrackDetector(bad), std::invalid_argument);
  bad = cfg;
  bad.sigma_rad = 0.0;
  REQUIRE_THROWS_AS(StraightTrackDetector(bad), std::invalid_argument);
}
