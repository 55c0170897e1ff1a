#pragma once
// Synthetic LiDAR frames over a simple track model, for the rail extractor tests: two rail-head
// strips (73 mm wide, centre lines +-rail_head_distance / 2, optionally curved) at z = 0 of the
// track frame G, sleeper tops 0.176 m below, a noisy ballast plane a few cm below the sleeper tops,
// ground beyond the ballast, optional diverging turnout rails, boxes (platforms, clutter). Rays in
// a Horizon-like field of view (uniform in azimuth / elevation), range and angular noise, first
// hit wins. The rail-head side faces are not modelled (rays pass the rail body to the bed below).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/messages.h"

namespace raillomer::rail::test {

struct Box {  // axis-aligned in G
  Eigen::Vector3d lo, hi;
};

struct SyntheticTrackConfig {
  // LiDAR pose in G: at (x, 0, height), pitched down by pitch_down_rad, rolled by roll_rad.
  double lidar_height_m = 2.0;
  double lidar_pitch_down_rad = 5.0 * M_PI / 180.0;
  double lidar_roll_rad = 0.0;
  double lidar_lateral_m = 0.0;
  // Track.
  double curve_radius_m = 0.0;  // 0: straight; > 0 curving left, < 0 right (y = x^2 / (2 R))
  double rail_head_distance_m = 1.5;
  double head_width_m = 0.073;
  double rail_height_m = 0.176;
  bool left_rail = true, right_rail = true;
  double sleeper_spacing_m = 0.6, sleeper_width_m = 0.3, sleeper_half_length_m = 1.3;
  double ballast_below_sleeper_m = 0.03;  // ballast top below the sleeper top
  double ballast_noise_m = 0.015;         // 1-sigma z roughness of the ballast surface
  double ballast_half_width_m = 1.8;
  double ground_below_m = 0.7;            // ground beyond the ballast, below the rail top
  // Turnout: diverging rails leave the main rails at x = turnout_toe_m with slope turnout_slope.
  bool turnout = false;
  double turnout_toe_m = 6.0;
  double turnout_slope = 1.0 / 9.0;
  std::vector<Box> boxes;
  // Sensor.
  int rays = 24000;
  double fov_h_deg = 81.7, fov_v_deg = 25.1;
  double range_noise_m = 0.02, angular_noise_deg = 0.05;
  double min_range_m = 0.5, max_range_m = 100.0;
  std::uint64_t seed = 1;
};

// T_g_l: LiDAR pose in the track frame G.
inline Eigen::Isometry3d lidarPose(const SyntheticTrackConfig& c) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.0, c.lidar_lateral_m, c.lidar_height_m);
  T.linear() = (Eigen::AngleAxisd(c.lidar_pitch_down_rad, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(c.lidar_roll_rad, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

inline double railCentreY(const SyntheticTrackConfig& c, double x, double side_sign) {
  const double bend = c.curve_radius_m == 0.0 ? 0.0 : x * x / (2.0 * c.curve_radius_m);
  return side_sign * 0.5 * c.rail_head_distance_m + bend;
}

// Ray parameter of the nearest hit with an axis-aligned box (slab test), or +inf.
inline double hitBox(const Box& b, const Eigen::Vector3d& o, const Eigen::Vector3d& v) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(v[a]) < 1e-12) {
      if (o[a] < b.lo[a] || o[a] > b.hi[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (b.lo[a] - o[a]) / v[a], tb = (b.hi[a] - o[a]) / v[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0 > 0.0 ? t0 : std::numeric_limits<double>::infinity();
}

// Nearest hit along o + t v in G (+inf: none).
inline double castRay(const SyntheticTrackConfig& c, const Eigen::Vector3d& o, const Eigen::Vector3d& v,
                      std::mt19937_64& rng, double* z_jitter) {
  const double inf = std::numeric_limits<double>::infinity();
  double best = inf;
  *z_jitter = 0.0;
  for (const Box& b : c.boxes) best = std::min(best, hitBox(b, o, v));
  if (v.z() >= 0.0) return best;
  // Rail heads at z = 0.
  {
    const double t = -o.z() / v.z();
    const Eigen::Vector3d p = o + t * v;
    const double hw = 0.5 * c.head_width_m;
    bool on_rail = false;
    if (p.x() > 0.0) {
      if (c.left_rail && std::abs(p.y() - railCentreY(c, p.x(), 1.0)) <= hw) on_rail = true;
      if (c.right_rail && std::abs(p.y() - railCentreY(c, p.x(), -1.0)) <= hw) on_rail = true;
      if (c.turnout && p.x() > c.turnout_toe_m) {
        const double off = (p.x() - c.turnout_toe_m) * c.turnout_slope;
        if (std::abs(p.y() - (0.5 * c.rail_head_distance_m + off)) <= hw) on_rail = true;
        if (std::abs(p.y() - (-0.5 * c.rail_head_distance_m + off)) <= hw) on_rail = true;
      }
    }
    if (on_rail && t < best) return t;
  }
  // Sleeper tops.
  {
    const double z = -c.rail_height_m;
    const double t = (z - o.z()) / v.z();
    const Eigen::Vector3d p = o + t * v;
    const double k = std::round(p.x() / c.sleeper_spacing_m);
    if (t > 0.0 && std::abs(p.x() - k * c.sleeper_spacing_m) <= 0.5 * c.sleeper_width_m &&
        std::abs(p.y()) <= c.sleeper_half_length_m)
      return std::min(best, t);
  }
  // Ballast (noisy) or ground beyond.
  {
    const double z_ballast = -c.rail_height_m - c.ballast_below_sleeper_m;
    double t = (z_ballast - o.z()) / v.z();
    Eigen::Vector3d p = o + t * v;
    if (std::abs(p.y()) <= c.ballast_half_width_m) {
      std::normal_distribution<double> n(0.0, c.ballast_noise_m);
      const double jitter = n(rng);
      if (t >= best) return best;
      *z_jitter = jitter;
      return t;
    }
    t = (-c.ground_below_m - o.z()) / v.z();
    return std::min(best, t);
  }
}

// One frame: points in L (no motion), and the true T_g_l.
inline std::vector<io::LidarPoint> syntheticFrame(const SyntheticTrackConfig& c) {
  std::mt19937_64 rng(c.seed);
  std::uniform_real_distribution<double> az(-0.5 * c.fov_h_deg, 0.5 * c.fov_h_deg);
  std::uniform_real_distribution<double> el(-0.5 * c.fov_v_deg, 0.5 * c.fov_v_deg);
  std::normal_distribution<double> ang(0.0, c.angular_noise_deg * M_PI / 180.0);
  std::normal_distribution<double> rn(0.0, c.range_noise_m);
  const Eigen::Isometry3d T_g_l = lidarPose(c);
  const Eigen::Vector3d o = T_g_l.translation();
  std::vector<io::LidarPoint> out;
  out.reserve(static_cast<std::size_t>(c.rays));
  for (int i = 0; i < c.rays; ++i) {
    const double a = az(rng) * M_PI / 180.0, e = el(rng) * M_PI / 180.0;
    const Eigen::Vector3d nominal(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
    const double a_true = a + ang(rng), e_true = e + ang(rng);
    const Eigen::Vector3d beam(std::cos(e_true) * std::cos(a_true), std::cos(e_true) * std::sin(a_true),
                               std::sin(e_true));
    double jitter = 0.0;
    const double t = castRay(c, o, T_g_l.linear() * beam, rng, &jitter);
    if (!std::isfinite(t)) continue;
    // Ballast roughness: move the hit along the beam to the rough surface height.
    const Eigen::Vector3d v_g = T_g_l.linear() * beam;
    const double t_rough = jitter != 0.0 ? t + jitter / v_g.z() : t;
    const double r = t_rough + rn(rng);
    if (r < c.min_range_m || r > c.max_range_m) continue;
    const Eigen::Vector3d p = nominal * r;
    io::LidarPoint q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
    q.intensity = 50.f;
    q.time_offset_s = static_cast<float>(0.1 * i / c.rays);
    out.push_back(q);
  }
  return out;
}

// The true rail plane (G's z = 0) in L, canonical (d >= 0).
inline void truePlane(const SyntheticTrackConfig& c, Eigen::Vector3d* n_l, double* d_l) {
  const Eigen::Isometry3d T_l_g = lidarPose(c).inverse();
  *n_l = T_l_g.linear() * Eigen::Vector3d::UnitZ();
  *d_l = 0.0 - n_l->dot(T_l_g.translation());
  if (*d_l < 0) {
    *n_l = -*n_l;
    *d_l = -*d_l;
  }
}

}  // namespace raillomer::rail::test
