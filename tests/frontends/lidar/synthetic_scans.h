#pragma once
// Synthetic LiDAR scans for the front-end tests: analytic scenes (box room, tunnel, pole, wall),
// ray-cast exactly, scanned along a Livox-like rosette (two counter-rotating circles, scaled to
// an 81.7 x 25.1 deg field of view, 240,000 slots/s) from a possibly moving sensor. A slot whose
// ray hits nothing within max_range_m yields a zero point (as a Livox driver does), which
// preprocess() drops as too near, so the slot numbering stays intact.
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/messages.h"
#include "raillomer/lidar/features.h"

namespace raillomer::lidar::test {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNoHit = std::numeric_limits<double>::infinity();

struct Hit {
  double t = kNoHit;  // m along the unit ray
  Eigen::Vector3d n_w = Eigen::Vector3d::Zero();
};

struct Primitive {
  virtual ~Primitive() = default;
  virtual Hit intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const = 0;
};

// Inside of an axis-aligned box (a room): the ray leaves through the nearest face.
struct BoxInterior final : Primitive {
  Eigen::Vector3d lo, hi;
  BoxInterior(const Eigen::Vector3d& l, const Eigen::Vector3d& h) : lo(l), hi(h) {}
  Hit intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const override {
    Hit h;
    for (int a = 0; a < 3; ++a) {
      if (std::fabs(d[a]) < 1e-12) continue;
      const double t = ((d[a] > 0 ? hi[a] : lo[a]) - o[a]) / d[a];
      if (t > 0 && t < h.t) {
        h.t = t;
        h.n_w = Eigen::Vector3d::Zero();
        h.n_w[a] = d[a] > 0 ? -1.0 : 1.0;  // pointing into the room
      }
    }
    return h;
  }
};

// Plane n . x + c = 0 (one-sided is not needed: any hit in front counts).
struct Plane final : Primitive {
  Eigen::Vector3d n;
  double c;
  Plane(const Eigen::Vector3d& n_, double c_) : n(n_.normalized()), c(c_ / n_.norm()) {}
  Hit intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const override {
    Hit h;
    const double den = n.dot(d);
    if (std::fabs(den) < 1e-12) return h;
    const double t = -(n.dot(o) + c) / den;
    if (t > 0) {
      h.t = t;
      h.n_w = den < 0 ? n : Eigen::Vector3d(-n);
    }
    return h;
  }
};

// Infinite cylinder with axis through `point` along unit `axis`: inside (a tunnel) or outside
// (a pole).
struct Cylinder final : Primitive {
  Eigen::Vector3d point, axis;
  double radius;
  bool inside;
  Cylinder(const Eigen::Vector3d& p, const Eigen::Vector3d& a, double r, bool in)
      : point(p), axis(a.normalized()), radius(r), inside(in) {}
  Hit intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const override {
    Hit h;
    const Eigen::Vector3d w = o - point;
    const Eigen::Vector3d dp = d - d.dot(axis) * axis, wp = w - w.dot(axis) * axis;
    const double A = dp.squaredNorm(), B = 2 * dp.dot(wp), C = wp.squaredNorm() - radius * radius;
    if (A < 1e-15) return h;
    const double disc = B * B - 4 * A * C;
    if (disc < 0) return h;
    const double s = std::sqrt(disc);
    const double t1 = (-B - s) / (2 * A), t2 = (-B + s) / (2 * A);
    const double t = inside ? t2 : (t1 > 0 ? t1 : kNoHit);
    if (!(t > 0) || t == kNoHit) return h;
    h.t = t;
    const Eigen::Vector3d q = o + t * d - point;
    const Eigen::Vector3d radial = (q - q.dot(axis) * axis).normalized();
    h.n_w = inside ? Eigen::Vector3d(-radial) : radial;
    return h;
  }
};

struct Scene {
  std::vector<std::shared_ptr<Primitive>> parts;
  Hit cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    Hit best;
    for (const auto& p : parts) {
      const Hit h = p->intersect(o, d);
      if (h.t < best.t) best = h;
    }
    return best;
  }
};

struct ScanConfig {
  std::size_t points = 24000;         // slots per frame (0.1 s at 240,000 /s)
  double slot_dt_s = 1.0 / 240000.0;  // s
  double fov_h_deg = 81.7, fov_v_deg = 25.1;
  double range_noise_m = 0.0;         // 1-sigma along the beam
  double max_range_m = 200.0;
  std::uint64_t seed = 1;
  std::uint64_t first_slot = 0;
};

// Unit direction in L of slot k: two counter-rotating circles (a Risley-prism rosette).
inline Eigen::Vector3d rosetteDirection(std::uint64_t k, const ScanConfig& c) {
  const double t = double(k) * c.slot_dt_s;
  const double w1 = 1100.0, w2 = -1737.0;  // rad/s, incommensurate: the pattern never repeats
  const double ux = 0.5 * (std::cos(w1 * t) + std::cos(w2 * t));
  const double uy = 0.5 * (std::sin(w1 * t) + std::sin(w2 * t));
  const double az = 0.5 * c.fov_h_deg * kPi / 180.0 * ux;
  const double el = 0.5 * c.fov_v_deg * kPi / 180.0 * uy;
  return Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
}

// A frame starting at t0: slot k is cast from T_w_l(t0 + k dt) and returned in that L.
// normals_w (optional) receives the surface normal per slot (zero for a miss).
inline io::LidarFrame scan(const Scene& scene, const std::function<Eigen::Isometry3d(double)>& T_w_l, double t0,
                           const ScanConfig& c, std::vector<Eigen::Vector3d>* normals_w = nullptr) {
  io::LidarFrame f;
  f.t = t0;
  f.duration_s = double(c.points) * c.slot_dt_s;
  f.points.reserve(c.points);
  std::mt19937_64 rng(c.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  if (normals_w) normals_w->clear();
  for (std::size_t k = 0; k < c.points; ++k) {
    const double dt = double(k) * c.slot_dt_s;
    const Eigen::Isometry3d T = T_w_l(t0 + dt);
    const Eigen::Vector3d d_l = rosetteDirection(c.first_slot + k, c);
    const Hit h = scene.cast(T.translation(), T.linear() * d_l);
    io::LidarPoint p;
    p.time_offset_s = float(dt);
    const double n = noise(rng);
    if (h.t < c.max_range_m) {
      const Eigen::Vector3d q = d_l * (h.t + c.range_noise_m * n);
      p.x = float(q.x());
      p.y = float(q.y());
      p.z = float(q.z());
      p.intensity = 100.f;
    }
    f.points.push_back(p);
    if (normals_w) normals_w->push_back(h.t < c.max_range_m ? h.n_w : Eigen::Vector3d::Zero());
  }
  return f;
}

// Feature settings for these scans: one laser (the rosette above is a single beam path).
inline FeatureConfig featureConfig() {
  FeatureConfig c;
  c.interleaved_lines = 1;
  return c;
}

inline std::function<Eigen::Isometry3d(double)> staticPose(const Eigen::Isometry3d& T) {
  return [T](double) { return T; };
}

// Box room 30 x 14 x 6 m, the sensor 6 m from the back wall, 2 m above the floor.
inline Scene boxRoom() {
  Scene s;
  s.parts.push_back(std::make_shared<BoxInterior>(Eigen::Vector3d(-6, -7, -2), Eigen::Vector3d(24, 7, 4)));
  return s;
}

// Tunnel along x: a circular arch of radius 5 m (axis at the sensor height + z_axis_m) and,
// if with_floor, a flat track bed 2 m below the sensor.
inline Scene tunnel(bool with_floor, double z_axis_m = 0.5) {
  Scene s;
  s.parts.push_back(
      std::make_shared<Cylinder>(Eigen::Vector3d(0, 0, z_axis_m), Eigen::Vector3d::UnitX(), 5.0, true));
  if (with_floor) s.parts.push_back(std::make_shared<Plane>(Eigen::Vector3d::UnitZ(), 2.0));
  return s;
}

}  // namespace raillomer::lidar::test
