#pragma once
// A Livox-Horizon-like LiDAR (issue 5): 81.7 x 25.1 deg field of view, 240,000 points/s, frames of
// 0.1 s, a non-repetitive rosette-like pattern whose coverage grows with integration time, range
// noise, angular noise, a maximum range that depends on the surface reflectivity, and per-point
// timestamps. Each point is cast from the pose of the moving sensor at its own time, so frames
// carry real motion distortion.
//
// Frame L: x forward (boresight), y left, z up. Points are returned in L at their own time.
#include <cstdint>
#include <functional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/messages.h"
#include "raillomer/sim/scene.h"

namespace raillomer::sim {

struct LidarModelConfig {
  double rate_hz = 10.0;                 // frames per second (frame length 1 / rate)
  double points_per_second = 240000.0;   // point slots (returns + misses)
  double fov_horizontal_deg = 81.7;
  double fov_vertical_deg = 25.1;
  double range_noise_m = 0.02;           // 1-sigma
  double angular_noise_deg = 0.05;       // 1-sigma per axis
  double min_range_m = 0.5;
  // Maximum range at reflectivity rho: max_range_10pct_m * sqrt(rho / 0.1) (received power ~
  // rho / r^2), capped at max_range_cap_m: 90 m at 10 %, ~255 m at 80 %.
  double max_range_10pct_m = 90.0;
  double max_range_cap_m = 260.0;
  int threads = 2;                       // ray casting threads per frame (>= 1)

  // Scan pattern (a Risley-prism pair per emitter, see patternDirection): `emitters` lasers
  // stacked vertically, each scanning its own horizontal band of fov_vertical_deg / emitters;
  // slot k belongs to emitter k mod emitters. The two prism rates are incommensurate (their
  // ratio is the golden ratio, the "most irrational" number), so the pattern never repeats
  // and the FoV coverage grows with integration time: of the 1 x 1 deg cells, ~59 % are hit
  // in 0.1 s, ~85 % in 0.2 s, ~99.7 % in 0.5 s and all in 1 s (tests/sim/test_lidar_model.cc).
  int emitters = 6;
  double prism_rate1_hz = 15.450849718747371;  // = 25 Hz / golden ratio
  double prism_rate2_hz = -25.0;               // counter-rotating second prism
  double prism_amplitude1 = 0.5;  // share of the first prism in the deflection, (0, 1); 0.5 = rosette through the centre
  // Poses T_w_l(t) are evaluated every pose_sample_interval_s (rounded to whole slots, 0 =
  // every slot) and interpolated per point (slerp, computed as nlerp for steps < 0.01 rad where
  // the two agree to 4e-9 rad, + lerp). The interpolation error is below
  // a * dt^2 / 8 in position and alpha * dt^2 / 8 in attitude: with dt = 1 ms, even 200 m/s^2
  // (a rail-joint jolt) gives 2.5e-5 m and 10 rad/s^2 gives 1.3e-6 rad (0.3 mm at 260 m), all
  // far below the 2 cm range noise (measured on sim-test-straight at 30 km/h: 4e-6 m).
  double pose_sample_interval_s = 1e-3;
};

class LidarModel {
 public:
  LidarModel(const LidarModelConfig& config, std::uint64_t seed);

  // The frame starting at t_start (duration 1 / rate_hz), cast into `view` (which must cover
  // everything within max_range_cap_m of the sensor during the frame, e.g.
  // Scene::view(s - 300, s + 300)). T_w_l(t) is the LiDAR pose at time t (e.g.
  // Trajectory::imuPose(t) * T_b_l). Slot k of the whole run (k counts from time 0) has the
  // direction patternDirection(k), so consecutive frames continue the pattern. Deterministic:
  // the noise of slot k depends only on (seed, k), not on config().threads.
  // Slot k: pose T_w_l(t_k) (interpolated, see pose_sample_interval_s); the true beam is the
  // nominal direction perturbed by the angular noise, cast from the sensor origin; the slot is
  // dropped on no hit, a true range below min_range_m or beyond maxRange(rho_eff); otherwise the
  // point is the NOMINAL direction times (true range + range noise), in L at t_k, intensity
  // 255 * rho_eff, time_offset_s = t_k - frame.t. frame.t is the time of the first slot
  // (firstSlotAtOrAfter(t_start), equal to t_start up to rounding for aligned starts).
  io::LidarFrame frame(double t_start, const SceneView& view,
                       const std::function<Eigen::Isometry3d(double)>& T_w_l) const;

  // Unit direction in L of point slot k (the rosette-like pattern, without noise).
  Eigen::Vector3d patternDirection(std::uint64_t k) const;
  // Time of slot k (k / points_per_second) and the first slot at or after t (a t within
  // 1e-6 slot of a slot time counts as that slot, so frames starting at multiples of the frame
  // length get exactly slotsPerFrame() slots each).
  double slotTime(std::uint64_t k) const { return static_cast<double>(k) / config_.points_per_second; }
  std::uint64_t firstSlotAtOrAfter(double t) const;
  std::uint64_t slotsPerFrame() const { return slots_per_frame_; }
  // Reflectivity-limited maximum range for the effective reflectivity rho_eff = reflectivity *
  // cos(incidence): min(max_range_cap_m, max_range_10pct_m * sqrt(rho_eff / 0.1)).
  double maxRange(double rho_eff) const;
  const LidarModelConfig& config() const { return config_; }

 private:
  LidarModelConfig config_;
  std::uint64_t seed_;
  std::uint64_t noise_seed_;
  std::uint64_t slots_per_frame_;
};

}  // namespace raillomer::sim
