// Tests of the Livox-Horizon-like LiDAR model (sim/lidar_model.h): slot timing, field of view,
// coverage growth of the non-repetitive pattern, range and angular noise, the reflectivity range
// limit, motion distortion, determinism, pose interpolation, and a frame of a real preset scene.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "raillomer/sim/config_error.h"
#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

using Pose = std::function<Eigen::Isometry3d(double)>;

Pose staticPose(const Eigen::Isometry3d& T = Eigen::Isometry3d::Identity()) {
  return [T](double) { return T; };
}

void addQuad(std::vector<SceneTriangle>* tris, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
             const Eigen::Vector3d& c, const Eigen::Vector3d& d, Surface s) {
  tris->push_back({a.cast<float>(), b.cast<float>(), c.cast<float>(), s});
  tris->push_back({a.cast<float>(), c.cast<float>(), d.cast<float>(), s});
}

// The plane x = distance (normal -x, facing a sensor at the origin), square of half-size half_m.
SceneView planeAhead(double distance_m, double half_m, Surface s) {
  std::vector<SceneTriangle> tris;
  const double x = distance_m, h = half_m;
  addQuad(&tris, {x, -h, -h}, {x, h, -h}, {x, h, h}, {x, -h, h}, s);
  return SceneView::fromTriangles(std::move(tris));
}

// A closed axis-aligned box [-h, h]^3 around the origin (every ray from inside hits it).
SceneView closedBox(double h, Surface s) {
  std::vector<SceneTriangle> tris;
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {-1.0, 1.0}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Eigen::Vector3d c[4];
      const double uu[4] = {-h, h, h, -h}, vv[4] = {-h, -h, h, h};
      for (int i = 0; i < 4; ++i) {
        c[i][axis] = sign * h;
        c[i][u] = uu[i];
        c[i][v] = vv[i];
      }
      addQuad(&tris, c[0], c[1], c[2], c[3], s);
    }
  }
  return SceneView::fromTriangles(std::move(tris));
}

double azimuthDeg(const Eigen::Vector3d& d) { return std::atan2(d.y(), d.x()) / kDeg; }
double elevationDeg(const Eigen::Vector3d& d) { return std::asin(d.z() / d.norm()) / kDeg; }

struct Stats {
  double mean = 0.0, stddev = 0.0;
  std::size_t n = 0;
};
Stats stats(const std::vector<double>& x) {
  Stats s;
  s.n = x.size();
  for (double v : x) s.mean += v;
  s.mean /= static_cast<double>(s.n);
  for (double v : x) s.stddev += (v - s.mean) * (v - s.mean);
  s.stddev = std::sqrt(s.stddev / static_cast<double>(s.n - 1));
  return s;
}

// Slot index of a point within its frame, from its time offset.
long slotIndex(const io::LidarPoint& p, const LidarModelConfig& c) {
  return std::lround(static_cast<double>(p.time_offset_s) * c.points_per_second);
}

}  // namespace

TEST_CASE("lidar frame has one slot per 1/pps with offsets from 0 to below the duration, strictly increasing",
          "[sim][lidar]") {
  LidarModelConfig cfg;
  const LidarModel lidar(cfg, 7);
  // Inside a closed 20 m box of 30 % reflectivity every slot returns: ranges <= 20 sqrt(3) m,
  // incidence <= ~55 deg on the walls the FoV sees, so maxRange(0.3 cos) >= 120 m.
  const SceneView box = closedBox(20.0, Surface::kBuilding);
  const double duration = 1.0 / cfg.rate_hz;
  const double t_start = 3 * duration;  // 0.30000000000000004: the rounding is absorbed
  const io::LidarFrame f = lidar.frame(t_start, box, staticPose());
  REQUIRE(lidar.slotsPerFrame() == 24000);
  REQUIRE(f.points.size() == 24000);
  CHECK(f.t == Approx(t_start).margin(1e-12));
  CHECK(f.duration_s == Approx(duration));
  // Float time offsets near 0.1 s resolve 7.5e-9 s: spacing 1/pps = 4.17e-6 s to within 2e-8 s.
  const double spacing = 1.0 / cfg.points_per_second;
  CHECK(f.points.front().time_offset_s == 0.0f);
  CHECK(f.points.back().time_offset_s < duration);
  for (std::size_t i = 1; i < f.points.size(); ++i) {
    REQUIRE(f.points[i].time_offset_s > f.points[i - 1].time_offset_s);
    REQUIRE(f.points[i].time_offset_s - f.points[i - 1].time_offset_s == Approx(spacing).margin(2e-8));
  }
  // Consecutive frames continue the slot counter: no slot lost or repeated.
  const io::LidarFrame g = lidar.frame(t_start + duration, box, staticPose());
  CHECK(g.t == Approx(f.t + duration).margin(1e-12));
  CHECK(g.points.size() == 24000);
  CHECK(lidar.firstSlotAtOrAfter(g.t) == lidar.firstSlotAtOrAfter(f.t) + 24000);
}

TEST_CASE("lidar nominal directions stay inside the 81.7 x 25.1 deg FoV and reach its edges", "[sim][lidar]") {
  LidarModelConfig cfg;
  const LidarModel lidar(cfg, 1);
  const double half_h = cfg.fov_horizontal_deg / 2, half_v = cfg.fov_vertical_deg / 2;
  double max_az = 0.0, max_el = 0.0;
  for (std::uint64_t k = 0; k < 240000; ++k) {  // one second of slots
    const Eigen::Vector3d d = lidar.patternDirection(k);
    REQUIRE(d.norm() == Approx(1.0).margin(1e-12));
    const double az = azimuthDeg(d), el = elevationDeg(d);
    REQUIRE(std::abs(az) <= half_h + 1e-9);
    REQUIRE(std::abs(el) <= half_v + 1e-9);
    max_az = std::max(max_az, std::abs(az));
    max_el = std::max(max_el, std::abs(el));
  }
  // The pattern uses the whole FoV (within 1 % of each half-angle).
  CHECK(max_az > 0.99 * half_h);
  CHECK(max_el > 0.99 * half_v);
  // The reported points of a frame lie along nominal directions: inside the FoV too.
  const io::LidarFrame f = lidar.frame(0.0, closedBox(20.0, Surface::kBuilding), staticPose());
  REQUIRE(f.points.size() == 24000);
  for (const io::LidarPoint& p : f.points) {
    const Eigen::Vector3d d(p.x, p.y, p.z);
    // float coordinates: direction resolution ~1e-7 rad = 6e-6 deg
    REQUIRE(std::abs(azimuthDeg(d)) <= half_h + 1e-4);
    REQUIRE(std::abs(elevationDeg(d)) <= half_v + 1e-4);
  }
}

TEST_CASE("lidar FoV coverage grows with integration time (non-repetitive pattern)", "[sim][lidar]") {
  LidarModelConfig cfg;
  const LidarModel lidar(cfg, 1);
  const int cols = static_cast<int>(std::floor(cfg.fov_horizontal_deg));  // whole 1 x 1 deg cells
  const int rows = static_cast<int>(std::floor(cfg.fov_vertical_deg));
  auto coverage = [&](std::uint64_t k_begin, double seconds) {
    std::vector<char> hit(static_cast<std::size_t>(cols * rows), 0);
    const std::uint64_t n = static_cast<std::uint64_t>(std::llround(seconds * cfg.points_per_second));
    for (std::uint64_t k = k_begin; k < k_begin + n; ++k) {
      const Eigen::Vector3d d = lidar.patternDirection(k);
      const int c = static_cast<int>(std::floor(azimuthDeg(d) + cfg.fov_horizontal_deg / 2));
      const int r = static_cast<int>(std::floor(elevationDeg(d) + cfg.fov_vertical_deg / 2));
      if (c >= 0 && c < cols && r >= 0 && r < rows) hit[static_cast<std::size_t>(r * cols + c)] = 1;
    }
    double covered = 0.0;
    for (char h : hit) covered += h;
    return covered / static_cast<double>(hit.size());
  };
  const double c01 = coverage(0, 0.1), c05 = coverage(0, 0.5), c1 = coverage(0, 1.0);
  // A later window (frame 1234) is no repetition of the first: same growth.
  const std::uint64_t later = 1234 * lidar.slotsPerFrame();
  const double l01 = coverage(later, 0.1), l1 = coverage(later, 1.0);
  std::printf("lidar coverage of %d x %d cells of 1 deg: 0.1 s %.3f, 0.5 s %.3f, 1 s %.3f "
              "(from frame 1234: 0.1 s %.3f, 1 s %.3f)\n",
              cols, rows, c01, c05, c1, l01, l1);
  CHECK(c01 < c05);
  CHECK(c05 < c1);
  // "0.1 s partial, ~1 s near complete" (issue 5).
  CHECK(c01 < 0.9);
  CHECK(c01 > 0.3);
  CHECK(c1 > 0.98);
  CHECK(l01 < 0.9);
  CHECK(l1 > 0.98);
}

TEST_CASE("lidar range noise on a plane has the configured 2 cm sigma and no bias", "[sim][lidar]") {
  LidarModelConfig cfg;
  cfg.angular_noise_deg = 0.0;  // isolate the range noise: the nominal beam is then the true beam
  const LidarModel lidar(cfg, 42);
  const double distance = 20.0;
  const SceneView plane = planeAhead(distance, 100.0, Surface::kBuilding);
  std::vector<double> residual;
  for (int frame = 0; frame < 2; ++frame) {
    const io::LidarFrame f = lidar.frame(frame * 0.1, plane, staticPose());
    for (const io::LidarPoint& p : f.points) {
      const Eigen::Vector3d q(p.x, p.y, p.z);
      const Eigen::Vector3d d = q.normalized();
      residual.push_back(q.norm() - distance / d.x());  // measured minus true range
    }
  }
  const Stats s = stats(residual);
  std::printf("lidar range noise: n %zu, mean %.5f m, std %.5f m (configured %.3f m)\n", s.n, s.mean, s.stddev,
              cfg.range_noise_m);
  REQUIRE(s.n >= 5000);
  // The sample std of N normal draws has relative standard error 1 / sqrt(2N) (0.5 % at
  // N = 48000, 1 % at 5000): +-10 % is > 10 standard errors, never a flake, yet catches a wrong
  // sigma (a unit slip, a sqrt(2) from a wrong Box-Muller) at once. Float points add ~1e-6 m.
  CHECK(s.stddev == Approx(cfg.range_noise_m).epsilon(0.10));
  // Bias: the mean of N draws has standard error sigma / sqrt(N) ~ 1e-4 m; allow 5 of them.
  CHECK(std::abs(s.mean) < 5.0 * cfg.range_noise_m / std::sqrt(static_cast<double>(s.n)));
}

TEST_CASE("lidar angular noise on a plane has the configured 0.05 deg sigma", "[sim][lidar]") {
  LidarModelConfig cfg;
  cfg.range_noise_m = 0.0;  // isolate the angular noise: the range is then the true-beam range
  const LidarModel lidar(cfg, 43);
  const double distance = 20.0;
  const SceneView plane = planeAhead(distance, 100.0, Surface::kBuilding);
  // On the plane x = D the true beam's cos(off-axis angle) is D / range; its deviation from the
  // nominal direction's, divided by sin(off-axis angle), is the noise's radial component, a
  // N(0, sigma) draw (second-order terms ~ sigma^2 / (2 tan) < 1e-6 rad beyond 10 deg).
  std::vector<double> radial_deg;
  for (int frame = 0; frame < 2; ++frame) {
    const io::LidarFrame f = lidar.frame(frame * 0.1, plane, staticPose());
    for (const io::LidarPoint& p : f.points) {
      const Eigen::Vector3d q(p.x, p.y, p.z);
      const double cos_nominal = q.x() / q.norm();
      const double off_axis = std::acos(cos_nominal);
      if (off_axis < 10.0 * kDeg) continue;
      const double cos_true = distance / q.norm();
      radial_deg.push_back((cos_nominal - cos_true) / std::sin(off_axis) / kDeg);
    }
  }
  const Stats s = stats(radial_deg);
  std::printf("lidar angular noise (radial component): n %zu, mean %.5f deg, std %.5f deg (configured %.3f)\n",
              s.n, s.mean, s.stddev, cfg.angular_noise_deg);
  REQUIRE(s.n >= 5000);
  // Same tolerance argument as the range noise (relative standard error 1 / sqrt(2N) < 1 %);
  // float coordinates at 20-30 m add ~1e-6 relative, i.e. ~6e-5 deg at 10 deg off-axis.
  CHECK(s.stddev == Approx(cfg.angular_noise_deg).epsilon(0.10));
  CHECK(std::abs(s.mean) < 5.0 * cfg.angular_noise_deg / std::sqrt(static_cast<double>(s.n)));
}

TEST_CASE("lidar maximum range follows the reflectivity: 90 m at 10 %, ~255 m at 80 %, capped", "[sim][lidar]") {
  LidarModelConfig cfg;
  const LidarModel lidar(cfg, 5);
  // The law itself: a 10 % target returns at 85 m but not at 95 m; 80 % returns at 250 m.
  CHECK(lidar.maxRange(0.10) == Approx(90.0));
  CHECK(lidar.maxRange(0.10) > 85.0);
  CHECK(lidar.maxRange(0.10) < 95.0);
  CHECK(lidar.maxRange(0.80) > 250.0);
  CHECK(lidar.maxRange(1.00) == Approx(cfg.max_range_cap_m));
  CHECK(lidar.maxRange(0.0) == 0.0);

  // Frames on planes of real scene surfaces, slot by slot: a slot returns iff the true beam's
  // range D / cos(a) is within maxRange(rho cos(a)). The angular noise (0.05 deg) can flip only
  // slots whose off-axis angle is near the boundary; slots more than 7 sigma = 0.35 deg from it
  // are decided, so they are checked exactly.
  struct Case {
    Surface surface;
    double distance_m;
    bool expect_returns;
  };
  const double rho_ballast = surfaceProperties(Surface::kBallast).reflectivity;  // 0.12
  const std::vector<Case> cases = {
      {Surface::kBallast, 0.95 * lidar.maxRange(rho_ballast), true},
      {Surface::kBallast, 1.05 * lidar.maxRange(rho_ballast), false},
      {Surface::kTunnelLamp, 250.0, true},  // reflectivity 0.8
      {Surface::kTunnelLamp, cfg.max_range_cap_m + 2.0, false},  // beyond the cap
  };
  for (const Case& c : cases) {
    const double rho = surfaceProperties(c.surface).reflectivity;
    const io::LidarFrame f = lidar.frame(0.0, planeAhead(c.distance_m, 400.0, c.surface), staticPose());
    std::vector<char> returned(lidar.slotsPerFrame(), 0);
    for (const io::LidarPoint& p : f.points) returned[static_cast<std::size_t>(slotIndex(p, cfg))] = 1;
    // Boundary: cos(a) where D / cos(a) = maxRange(rho cos(a)), by bisection (monotone in a).
    double lo = 0.0, hi = kPi / 2;
    for (int it = 0; it < 60; ++it) {
      const double a = 0.5 * (lo + hi);
      if (c.distance_m / std::cos(a) <= lidar.maxRange(rho * std::cos(a))) lo = a; else hi = a;
    }
    const double boundary = lo;  // 0 when no direction returns
    std::size_t decided = 0, mismatched = 0;
    for (std::uint64_t k = 0; k < lidar.slotsPerFrame(); ++k) {
      const double off_axis = std::acos(lidar.patternDirection(k).x());
      if (std::abs(off_axis - boundary) < 0.35 * kDeg) continue;
      ++decided;
      const bool predicted = off_axis < boundary;
      if (predicted != (returned[k] != 0)) ++mismatched;
    }
    std::printf("lidar range limit: %s (rho %.2f) at %.1f m: %zu returns, boundary %.2f deg off-axis, "
                "%zu decided slots, %zu mismatched\n",
                surfaceName(c.surface), rho, c.distance_m, f.points.size(), boundary / kDeg, decided, mismatched);
    CHECK(mismatched == 0);
    if (c.expect_returns) {
      CHECK(f.points.size() > 100);
    } else {
      CHECK(f.points.empty());
    }
  }
}

TEST_CASE("lidar points from a sensor moving at 30 m/s lie on the wall only with their own-time pose",
          "[sim][lidar]") {
  LidarModelConfig cfg;
  const LidarModel lidar(cfg, 9);
  // The sensor drives at 30 m/s towards a wall 25 m ahead (x = 25) while yawing at 0.3 rad/s.
  const double speed = 30.0, yaw_rate = 0.3, wall_x = 25.0;
  const Pose T_w_l = [&](double t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(yaw_rate * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(speed * t, 0.0, 0.0);
    return T;
  };
  const double t0 = 0.2;
  const io::LidarFrame f = lidar.frame(t0, planeAhead(wall_x, 200.0, Surface::kBuilding), T_w_l);
  REQUIRE(f.points.size() > 20000);
  std::vector<double> own, start;
  // Least-squares slope of (frame-start residual - own-time residual) against the time offset,
  // and its first-order prediction: translation -v tau, plus the yaw's x-shift omega tau y_w of a
  // point at world lateral position y_w (second order (omega tau)^2 x / 2 <= 1.1 cm, 0.4 % of v tau).
  double sum_tt = 0.0, sum_te = 0.0, sum_ty = 0.0;
  for (const io::LidarPoint& p : f.points) {
    const Eigen::Vector3d q(p.x, p.y, p.z);
    const double tau = p.time_offset_s;
    const Eigen::Vector3d p_own = T_w_l(f.t + tau) * q;
    const double r_own = p_own.x() - wall_x;
    const double r_start = (T_w_l(f.t) * q).x() - wall_x;
    own.push_back(r_own);
    start.push_back(r_start);
    sum_tt += tau * tau;
    sum_te += tau * (r_start - r_own);
    sum_ty += tau * tau * p_own.y();
  }
  const Stats s_own = stats(own), s_start = stats(start);
  const double rms_start = std::sqrt(s_start.mean * s_start.mean + s_start.stddev * s_start.stddev);
  const double slope = sum_te / sum_tt;
  const double slope_predicted = -speed + yaw_rate * sum_ty / sum_tt;
  std::printf("lidar motion: wall residual with own-time pose mean %.4f std %.4f m; with frame-start pose "
              "rms %.3f m; slope of the difference %.3f m/s (predicted %.3f, speed %.0f m/s)\n",
              s_own.mean, s_own.stddev, rms_start, slope, slope_predicted, speed);
  // Own-time pose: range noise 2 cm plus the angular noise's range effect (D tan(a) 0.05 deg,
  // <= 1.7 cm at 42 deg off-axis): std <= 3 cm, mean within 2 mm.
  CHECK(s_own.stddev < 0.03);
  CHECK(std::abs(s_own.mean) < 0.002);
  // Frame-start pose: the error grows as -v * offset (3 m by the frame end), with the predicted
  // slope to 1 % (the neglected second-order yaw term is 0.4 %).
  CHECK(rms_start > 1.0);
  CHECK(slope == Approx(slope_predicted).epsilon(0.01));
  CHECK(slope == Approx(-speed).epsilon(0.05));
}

TEST_CASE("lidar model rejects an invalid config naming the key", "[sim][lidar]") {
  auto message = [](const LidarModelConfig& c) {
    try {
      LidarModel m(c, 1);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  LidarModelConfig c;
  c.points_per_second = 0.0;
  CHECK_THAT(message(c), Catch::Contains("points_per_second"));
  c = LidarModelConfig{};
  c.threads = 0;
  CHECK_THAT(message(c), Catch::Contains("threads"));
  c = LidarModelConfig{};
  c.max_range_cap_m = 0.2;  // below min_range_m = 0.5
  CHECK_THAT(message(c), Catch::Contains("max_range_cap_m"));
  c = LidarModelConfig{};
  c.prism_rate2_hz = c.prism_rate1_hz;  // one prism rate: a repeating pattern
  CHECK_THAT(message(c), Catch::Contains("prism_rate"));
  CHECK(message(LidarModelConfig{}).empty());
}

TEST_CASE("lidar frames are deterministic per seed and independent of the thread count", "[sim][lidar]") {
  const Pose T_w_l = [](double t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.5 * t, Eigen::Vector3d(0.1, 0.2, 1.0).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(2.0 * t, 0.5 * t, 0.0);
    return T;
  };
  const SceneView box = closedBox(30.0, Surface::kSleeper);
  auto run = [&](int threads, std::uint64_t seed) {
    LidarModelConfig cfg;
    cfg.threads = threads;
    return LidarModel(cfg, seed).frame(1.0, box, T_w_l);
  };
  const io::LidarFrame a = run(1, 77), b = run(2, 77), c = run(3, 77), d = run(2, 77), e = run(2, 78);
  auto same = [](const io::LidarFrame& x, const io::LidarFrame& y) {
    if (x.t != y.t || x.points.size() != y.points.size()) return false;
    for (std::size_t i = 0; i < x.points.size(); ++i) {
      const io::LidarPoint &p = x.points[i], &q = y.points[i];
      if (p.x != q.x || p.y != q.y || p.z != q.z || p.intensity != q.intensity || p.time_offset_s != q.time_offset_s)
        return false;
    }
    return true;
  };
  REQUIRE(a.points.size() > 20000);
  CHECK(same(a, b));
  CHECK(same(a, c));
  CHECK(same(b, d));
  CHECK_FALSE(same(b, e));  // another seed, other noise
}

TEST_CASE("lidar pose interpolation every 1 ms is within 1 mm of exact per-slot poses on a preset run",
          "[sim][lidar]") {
  const Scenario sc = test::loadPreset("sim-test-straight");
  const World world(sc);
  const Eigen::Isometry3d T_b_l = sc.rig.T_b_l;
  const Pose T_w_l = [&](double t) { return world.trajectory().imuPose(t) * T_b_l; };
  // At t = 12 s the train cruises at 30 km/h over the jointed track (suspension bounce, joints).
  const double t0 = 12.0;
  const Eigen::Isometry3d T0 = T_w_l(t0);
  // A closed 40 m box around the sensor: the range is a continuous function of the beam, so
  // tiny pose differences give tiny point differences (no edge jumps).
  // (The box is centred on the sensor's start position: the poses are shifted, not the box.)
  const SceneView box = closedBox(40.0, Surface::kBuilding);
  const Pose T_box_l = [&](double t) {
    Eigen::Isometry3d T = T_w_l(t);
    T.translation() -= T0.translation();
    return T;
  };
  LidarModelConfig exact_cfg, interp_cfg;
  exact_cfg.pose_sample_interval_s = 0.0;
  const io::LidarFrame fe = LidarModel(exact_cfg, 3).frame(t0, box, T_box_l);
  const io::LidarFrame fi = LidarModel(interp_cfg, 3).frame(t0, box, T_box_l);
  REQUIRE(fe.points.size() == fi.points.size());
  REQUIRE(fe.points.size() == 24000);
  double max_diff = 0.0;
  for (std::size_t i = 0; i < fe.points.size(); ++i) {
    REQUIRE(fe.points[i].time_offset_s == fi.points[i].time_offset_s);
    const Eigen::Vector3d pe(fe.points[i].x, fe.points[i].y, fe.points[i].z);
    const Eigen::Vector3d pi(fi.points[i].x, fi.points[i].y, fi.points[i].z);
    max_diff = std::max(max_diff, (pe - pi).norm());
  }
  std::printf("lidar pose interpolation (1 ms) vs exact poses: max point difference %.2e m\n", max_diff);
  // Bound a dt^2 / 8 from the header (<= 3e-5 m for this run) plus float rounding of the points
  // (~4e-6 m at 70 m); 1 mm is 20x below the 2 cm range noise.
  CHECK(max_diff < 1e-3);
}

TEST_CASE("lidar frame on sim-test-straight: most slots return, rail heads bright, ballast dark", "[sim][lidar]") {
  const Scenario sc = test::loadPreset("sim-test-straight");
  const World world(sc);
  const Scene scene(world.track(), sc.scene, sc.seed);
  const Track& track = world.track();
  const LidarModel lidar(sc.rig.lidar, sc.seed);
  const Pose T_w_l = [&](double t) { return world.trajectory().imuPose(t) * sc.rig.T_b_l; };
  const double t0 = 12.0;  // cruising at 30 km/h
  const double s0 = world.trajectory().state(t0).chainage_m;
  const SceneView view = scene.view(s0 - 300.0, s0 + 300.0);
  const io::LidarFrame f = lidar.frame(t0, view, T_w_l);
  const double slots = static_cast<double>(lidar.slotsPerFrame());
  const double return_fraction = static_cast<double>(f.points.size()) / slots;

  // Classify points in the track frame at their chainage: rail heads (within 3 cm of a rail-head
  // centre laterally - the head is 73 mm wide - and 6 cm = 3 sigma of the top of rail) and the
  // ballast shoulder beyond the sleeper ends (|lateral| 1.45-1.75 m, below the sleeper top).
  const double half_rail = track.config().rail_head_distance_m / 2.0;
  std::vector<double> rail_intensity, ballast_intensity;
  for (const io::LidarPoint& p : f.points) {
    const Eigen::Vector3d p_w = T_w_l(f.t + p.time_offset_s) * Eigen::Vector3d(p.x, p.y, p.z);
    double s = s0;
    for (int it = 0; it < 3; ++it) s += (p_w - track.centreline(s)).dot(track.frame(s).col(0));
    const Eigen::Vector3d rel = track.frame(s).transpose() * (p_w - track.centreline(s));
    const double lateral = rel.y(), vertical = rel.z();
    if (std::abs(std::abs(lateral) - half_rail) < 0.03 && std::abs(vertical) < 0.06) {
      rail_intensity.push_back(p.intensity);
    } else if (std::abs(lateral) > 1.45 && std::abs(lateral) < 1.75 && vertical < -0.1 && vertical > -0.8) {
      ballast_intensity.push_back(p.intensity);
    }
  }
  REQUIRE(rail_intensity.size() >= 20);
  REQUIRE(ballast_intensity.size() >= 20);
  const Stats rail = stats(rail_intensity), ballast = stats(ballast_intensity);
  std::printf("lidar on sim-test-straight at t %.1f s (s %.1f m): %zu of %.0f slots return (%.1f %%); "
              "rail-head points %zu mean intensity %.1f, ballast points %zu mean intensity %.1f\n",
              t0, s0, f.points.size(), slots, 100.0 * return_fraction, rail.n, rail.mean, ballast.n, ballast.mean);
  CHECK(lidar.slotsPerFrame() == 24000);
  // The sky above the horizon gives no returns; everything below does: most slots return.
  CHECK(return_fraction > 0.5);
  // Rail heads (reflectivity 0.6) are much brighter than ballast (0.12).
  CHECK(rail.mean > 2.5 * ballast.mean);
  CHECK(ballast.mean < 255.0 * surfaceProperties(Surface::kBallast).reflectivity + 1.0);
}

TEST_CASE("lidar frame inside the sim-test-tunnel arch: nearly every slot returns", "[sim][lidar]") {
  const Scenario sc = test::loadPreset("sim-test-tunnel");
  const World world(sc);
  const Scene scene(world.track(), sc.scene, sc.seed);
  const LidarModel lidar(sc.rig.lidar, sc.seed);
  const Pose T_w_l = [&](double t) { return world.trajectory().imuPose(t) * sc.rig.T_b_l; };
  // 100 km/h from chainage 10 m: at 15.8 s the train is ~450 m, mid-way through the 300-600 m tunnel.
  const double t0 = 15.8;
  const double s0 = world.trajectory().state(t0).chainage_m;
  REQUIRE(world.track().inTunnel(s0));
  REQUIRE(world.track().inTunnel(s0 + 100.0));
  const io::LidarFrame f = lidar.frame(t0, scene.view(s0 - 300.0, s0 + 300.0), T_w_l);
  const double return_fraction = static_cast<double>(f.points.size()) / static_cast<double>(lidar.slotsPerFrame());
  double max_range = 0.0;
  for (const io::LidarPoint& p : f.points) max_range = std::max(max_range, std::hypot(double{p.x}, double{p.y}, double{p.z}));
  std::printf("lidar in sim-test-tunnel at t %.1f s (s %.1f m): %zu of %llu slots return (%.1f %%), max range %.1f m\n",
              t0, s0, f.points.size(), static_cast<unsigned long long>(lidar.slotsPerFrame()),
              100.0 * return_fraction, max_range);
  // No sky in a tunnel: only beams grazing the far walls (rho_eff = 0.35 cos(incidence) too weak
  // at their range) and those leaving through the portal 150 m ahead are lost.
  CHECK(return_fraction > 0.8);
}

}  // namespace raillomer::sim
