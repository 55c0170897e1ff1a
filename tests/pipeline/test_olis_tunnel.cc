// TunnelDetector (pipeline/tunnel_detector.h): a corridor frame is in a tunnel when corridor frames
// cover at least min_corridor_fraction of the last window_m metres. Synthetic sequences of frames
// (0.1 s each) with the corridor patterns that the twins' registrations produce: a tunnel, where
// 91 % of the frames are corridor frames in a stable pseudo-random order, and the platform and
// noise-wall stretches of the open-country twins, up to 37 frames (78 m at 21 m/s) of which up to
// 70 % are corridor frames (benchmarks/RESULTS.md, "The LiDAR's height and tilt in tunnels only").
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "raillomer/pipeline/tunnel_detector.h"

#include "raillomer_catch.h"

namespace {

using raillomer::pipeline::TunnelConfig;
using raillomer::pipeline::TunnelDetector;

struct Frame {
  double ds;
  bool corridor;
};

// `n` frames at `speed_mps`, each a corridor frame with probability `p` (fixed seed).
std::vector<Frame> stretch(int n, double speed_mps, double p, unsigned seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution corridor(p);
  std::vector<Frame> f;
  for (int i = 0; i < n; ++i) f.push_back({0.1 * speed_mps, corridor(rng)});
  return f;
}

void append(std::vector<Frame>& a, const std::vector<Frame>& b) { a.insert(a.end(), b.begin(), b.end()); }

}  // namespace

TEST_CASE("a tunnel's corridor frames are in the tunnel once they cover half of the last 200 m",
          "[pipeline][olis][tunnel]") {
  TunnelDetector det(TunnelConfig{200.0, 0.5});
  // 200 m of open country at 10 m/s, then a 1 km tunnel with 91 % corridor frames.
  std::vector<Frame> frames = stretch(200, 10.0, 0.0, 1);
  const std::size_t entry = frames.size();
  append(frames, stretch(1000, 10.0, 0.91, 2));
  std::size_t first_in = 0, corridor_after_140m = 0, in_after_140m = 0, in_open = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const bool in = det.update(frames[i].ds, frames[i].corridor);
    if (in) CHECK(frames[i].corridor);  // only a corridor frame is in a tunnel
    if (i < entry) in_open += in;
    if (in && first_in == 0) first_in = i;
    if (i >= entry + 140) {  // 140 m in: the corridor frames cover ~64 % of the last 200 m
      corridor_after_140m += frames[i].corridor;
      in_after_140m += in;
    }
  }
  CHECK(in_open == 0);
  // The share passes 0.5 once 100 m of corridor frames are in: after ~110 frames of 91 %. At
  // least 100 frames; by 125 the draw has 100 corridor frames unless it falls 4 sigma short
  // (mean 114, sigma 3.2).
  INFO("first frame in the tunnel " << first_in - entry << " frames after the entry");
  CHECK(first_in >= entry + 100);
  CHECK(first_in <= entry + 125);
  // Inside, every corridor frame is in the tunnel (the share stays > 0.6, 10 sigma above 0.5).
  CHECK(in_after_140m == corridor_after_140m);
  CHECK(det.corridorShare() == Approx(0.91).margin(0.1));  // the last 200 frames' draw
}

TEST_CASE("a platform's or noise wall's corridor frames are never in a tunnel", "[pipeline][olis][tunnel]") {
  // The longest non-tunnel stretch of the twins: 37 frames, 70 % of them corridor frames, at the
  // start's 3-5 m/s and at 21 m/s (78 m); also all 37 corridor frames. Before and after, open
  // country; and a stop in the middle. Any corridor stretch shorter than window_m x fraction
  // (100 m) stays out.
  for (const double speed : {3.0, 5.0, 21.0}) {
    for (const double p : {0.7, 1.0}) {
      TunnelDetector det(TunnelConfig{200.0, 0.5});
      std::vector<Frame> frames = stretch(100, speed, 0.0, 3);
      append(frames, stretch(18, speed, p, 4));
      append(frames, stretch(50, 0.0, 1.0, 5));  // standing at the platform: no travel
      append(frames, stretch(19, speed, p, 6));
      append(frames, stretch(300, speed, 0.0, 7));
      int in = 0, corridor = 0;
      for (const Frame& f : frames) {
        in += det.update(f.ds, f.corridor);
        corridor += f.corridor;
      }
      INFO("speed " << speed << " m/s, corridor probability " << p << ", corridor frames " << corridor);
      CHECK(corridor > 70);  // the stretch had its corridor frames (50 of them standing)
      CHECK(in == 0);
    }
  }
}

TEST_CASE("the corridor share counts distance, not frames, and only the last window_m", "[pipeline][olis][tunnel]") {
  TunnelDetector det(TunnelConfig{10.0, 0.5});
  CHECK(det.corridorShare() == 0.0);
  CHECK_FALSE(det.update(0.0, true));  // no travel yet: no share
  // 4 m of corridor, then 4 m open: 50 % of 8 m.
  CHECK(det.update(4.0, true));  // 100 % of 4 m
  CHECK_FALSE(det.update(4.0, false));
  CHECK(det.corridorShare() == Approx(0.5).epsilon(1e-12));
  // A 6 m open step: the last 10 m are 4 m + 6 m open, 0 % corridor.
  CHECK_FALSE(det.update(6.0, false));
  CHECK(det.corridorShare() == Approx(0.0).margin(1e-12));
  // 3 m of corridor: the last 10 m = 3 m corridor + 6 m open + 1 m of the older open step.
  CHECK_FALSE(det.update(3.0, true));
  CHECK(det.corridorShare() == Approx(0.3).epsilon(1e-12));
  // A standing corridor frame adds nothing.
  CHECK_FALSE(det.update(0.0, true));
  CHECK(det.corridorShare() == Approx(0.3).epsilon(1e-12));
  // 4 m more: 7 m corridor of the last 10 m.
  CHECK(det.update(4.0, true));
  CHECK(det.corridorShare() == Approx(0.7).epsilon(1e-12));
  // A step longer than the window: only its last 10 m count.
  CHECK_FALSE(det.update(25.0, false));
  CHECK(det.corridorShare() == Approx(0.0).margin(1e-12));
  CHECK(det.update(25.0, true));
  CHECK(det.corridorShare() == Approx(1.0).epsilon(1e-12));
}

TEST_CASE("the tunnel detector refuses bad settings and steps", "[pipeline][olis][tunnel]") {
  CHECK_THROWS_AS(TunnelDetector(TunnelConfig{0.0, 0.5}), std::invalid_argument);
  CHECK_THROWS_AS(TunnelDetector(TunnelConfig{-1.0, 0.5}), std::invalid_argument);
  CHECK_THROWS_AS(TunnelDetector(TunnelConfig{100.0, 0.0}), std::invalid_argument);
  CHECK_THROWS_AS(TunnelDetector(TunnelConfig{100.0, 1.5}), std::invalid_argument);
  TunnelDetector det(TunnelConfig{100.0, 1.0});
  CHECK_THROWS_AS(det.update(-0.1, true), std::invalid_argument);
  CHECK_THROWS_AS(det.update(std::nan(""), true), std::invalid_argument);
  // Fraction 1: only a window entirely of corridor frames is a tunnel.
  for (int i = 0; i < 200; ++i) CHECK(det.update(1.0, true));
  CHECK_FALSE(det.update(1.0, false));
  CHECK_FALSE(det.update(1.0, true));  // 99 of the last 100 m
}
