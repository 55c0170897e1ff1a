#pragma once
// Tunnel recognition for OLIS's vertical-information rule (lidar.vertical_information_when:
// outside_tunnels; olis_config.h).
//
// Why. A frame whose LiDAR registration holds little translation information along the track
// and much across it is a corridor (lidar::isCorridor). Inside a tunnel, walls and roof all
// around give the LiDAR a good height and tilt, and the window keeps them. But station platforms,
// cuttings and noise walls make corridor frames too, a few seconds at a time, and there the
// LiDAR's height and tilt come from one wall and the ground at grazing angles. On sim-hq-long the
// 37 such frames at the start's platform pitched the estimate by 0.05 deg; the accelerometer bias
// followed (the pair that no track-relative measurement separates), and the height then drifted
// by 19 m over the 25 km run (benchmarks/RESULTS.md).
//
// How. Each frame adds the distance travelled since the previous one (ds, from the estimate) and
// whether it is a corridor frame. A frame is in a tunnel when it is a corridor frame and the
// corridor frames cover at least `min_corridor_fraction` of the last `window_m` metres of travel.
// A tunnel is hundreds of metres of corridor frames (91 % of them in sim-ch-tunnel's three, 0.7 to
// 1.7 km long); the platform, cutting and noise-wall stretches of the other twins last at most 37
// frames (78 m at 21 m/s), at most 70 % of them corridor frames. Any corridor stretch shorter than
// window_m x min_corridor_fraction (200 m x 0.5) stays out, and a tunnel is in after about 110 m.
// A window of 100 m passed one stretch of sim-hq-long at 21 m/s (16 frames). A standing vehicle
// adds no distance, so it keeps the verdict of its approach. The sums use the estimate's own
// increments, never ground truth.
#include <deque>

namespace raillomer::pipeline {

struct TunnelConfig {
  double window_m = 200.0;             // m: travel over which the corridor share is taken
  double min_corridor_fraction = 0.5;  // share of window_m covered by corridor frames, in (0, 1]
};

class TunnelDetector {
 public:
  // Throws std::invalid_argument on window_m <= 0 or a fraction outside (0, 1].
  explicit TunnelDetector(const TunnelConfig& config);

  // One frame: ds (m, >= 0) travelled since the previous frame, corridor its registration's
  // verdict. Returns whether the frame is in a tunnel.
  bool update(double ds, bool corridor);

  // Share of the last window_m metres covered by corridor frames (0 before any travel).
  double corridorShare() const;

 private:
  struct Step {
    double ds;
    bool corridor;
  };
  TunnelConfig config_;
  std::deque<Step> steps_;  // newest at the back; covers at least window_m when that much was travelled
  double total_m_ = 0.0, corridor_m_ = 0.0;
};

}  // namespace raillomer::pipeline
