// Speed profiles: acceleration limits, stops, consistency of s, v, a; the presets against the
// paper's Table II.

#include <cmath>

#include "raillomer/sim/speed_profile.h"
#include "raillomer/sim/track.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {

RunConfig testRun() {
  RunConfig r;
  r.start_m = 100.0;
  auto phase = [](SpeedPhase::Kind k) {
    SpeedPhase p;
    p.kind = k;
    return p;
  };
  SpeedPhase dwell = phase(SpeedPhase::Kind::kDwell);
  dwell.duration_s = 5.0;
  SpeedPhase up = phase(SpeedPhase::Kind::kChangeSpeed);
  up.speed_mps = 20.0;
  up.rate_mps2 = 0.5;
  SpeedPhase cruise = phase(SpeedPhase::Kind::kCruiseDistance);
  cruise.distance_m = 1000.0;
  SpeedPhase down = phase(SpeedPhase::Kind::kChangeSpeed);
  down.speed_mps = 10.0;
  down.rate_mps2 = 0.8;
  SpeedPhase stop = phase(SpeedPhase::Kind::kStopAt);
  stop.stop_at_m = 3000.0;
  stop.rate_mps2 = 0.6;
  stop.label = "B";
  SpeedPhase dwell2 = dwell;
  dwell2.duration_s = 20.0;
  r.phases = {dwell, up, cruise, down, stop, dwell2};
  return r;
}

TEST_CASE("no acceleration exceeds the configured maximum and s and v and a are consistent", "[sim]") {
  const SpeedProfile p(testRun());
  REQUIRE(p.maxConfiguredRate() == 0.8);
  const double dt = 0.01, h = 1e-4;
  double max_a = 0.0;
  for (double t = 0.0; t <= p.duration(); t += dt) {
    max_a = std::max(max_a, std::abs(p.acceleration(t)));
    // Central differences (error ~ h^2 v''' ~ 1e-9) check that v = ds/dt and a = dv/dt.
    CHECK((p.chainage(t + h) - p.chainage(t - h)) / (2 * h) == Approx(p.speed(t)).margin(1e-6));
    CHECK((p.speed(t + h) - p.speed(t - h)) / (2 * h) == Approx(p.acceleration(t)).margin(1e-6));
    CHECK(p.speed(t) >= -1e-12);
  }
  CHECK(max_a <= 0.8 * (1.0 + 1e-12));
  CHECK(max_a > 0.79);  // the peak is reached (half-cosine blends peak at the configured rate)
}

TEST_CASE("stops are honoured - the vehicle stands still at the station for the whole dwell", "[sim]") {
  const SpeedProfile p(testRun());
  const std::vector<SpeedProfile::Stop> stops = p.stops();
  REQUIRE(stops.size() == 2);
  CHECK(stops[1].at_m == Approx(3000.0).margin(1e-9));
  CHECK(stops[1].t_end - stops[1].t_begin == Approx(20.0));
  for (double t = stops[1].t_begin; t <= stops[1].t_end; t += 0.5) {
    CHECK(p.speed(t) == Approx(0.0).margin(1e-12));
    CHECK(p.chainage(t) == Approx(3000.0).margin(1e-9));
  }
  CHECK(p.endChainage() == Approx(3000.0).margin(1e-9));
  CHECK(p.speed(stops[1].t_begin - 1.0) > 0.0);  // it arrives moving, braking
}

TEST_CASE("a stop closer than the braking distance is rejected with the phase index", "[sim]") {
  RunConfig r = testRun();
  r.phases[4].stop_at_m = 1500.0;  // the vehicle is already past 1500 m by then
  try {
    const SpeedProfile p(r);
    FAIL("expected SpeedProfileError");
  } catch (const SpeedProfileError& e) {
    CHECK(e.phaseIndex() == 4);
    CHECK(std::string(e.what()).find("cannot stop") != std::string::npos);
  }
}

TEST_CASE("the presets reproduce the durations and distances of the paper's Table II", "[sim]") {
  struct Row {
    const char* name;
    double duration_s, distance_km;
  };
  // Table II of the paper (RailLoMer-V): the targets the presets mirror.
  const Row table[] = {{"sim-hq-long", 1325, 25.2}, {"sim-hq-short", 423, 6.3}, {"sim-ch-long", 715, 6.5},
                       {"sim-ch-short", 336, 2.4}, {"sim-ch-tunnel", 475, 4.2}};
  for (const Row& row : table) {
    INFO(row.name);
    const Scenario sc = test::loadPreset(row.name);
    const SpeedProfile p(sc.run);
    // "Within a few %": 3 %.
    CHECK(p.duration() == Approx(row.duration_s).epsilon(0.03));
    CHECK(p.distance() / 1000.0 == Approx(row.distance_km).epsilon(0.03));
  }
}

TEST_CASE("the presets have the features of their Table II sequences", "[sim]") {
  const Scenario hq_long = test::loadPreset("sim-hq-long");
  CHECK(hq_long.run.backward);
  CHECK(hq_long.track.joints.enabled);  // general-speed line: jointed rail
  CHECK_FALSE(hq_long.night);
  const Scenario ch_long = test::loadPreset("sim-ch-long");
  CHECK(ch_long.night);
  CHECK(ch_long.winter);
  CHECK_FALSE(ch_long.track.joints.enabled);
  CHECK(ch_long.slip().traction_bursts_per_min >= 5 * hq_long.slip().traction_bursts_per_min);
  // CH-Short starts inside a large curve with full cant.
  const Scenario ch_short = test::loadPreset("sim-ch-short");
  const Track short_track(ch_short.track, ch_short.seed);
  const double s0 = ch_short.run.start_m;
  CHECK(std::abs(short_track.curvature(s0)) > 0.0);
  CHECK(std::abs(short_track.cant(s0)) == Approx(0.150));
  CHECK(1.0 / std::abs(short_track.curvature(s0)) >= 5000.0);
  // CH-Tunnel: three consecutive tunnels, the longest 1.7 km, all inside the run.
  const Scenario ch_tunnel = test::loadPreset("sim-ch-tunnel");
  REQUIRE(ch_tunnel.track.tunnels.size() == 3);
  double longest = 0.0;
  for (const ChainageInterval& t : ch_tunnel.track.tunnels) {
    longest = std::max(longest, t.to_m - t.from_m);
    CHECK(t.from_m > ch_tunnel.run.start_m);
    CHECK(t.to_m < SpeedProfile(ch_tunnel.run).endChainage());
  }
  CHECK(longest == Approx(1700.0).epsilon(0.03));
  // Test presets are short.
  for (const char* name : {"sim-test-straight", "sim-test-curve", "sim-test-backward", "sim-test-tunnel"}) {
    INFO(name);
    CHECK(SpeedProfile(test::loadPreset(name).run).duration() <= 30.0);
  }
}

}  // namespace
}  // namespace raillomer::sim
