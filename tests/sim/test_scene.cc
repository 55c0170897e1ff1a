// Tests of the 3-D railway scene (sim/scene.h): ray casting against analytic surfaces, the BVH
// against brute force, and the procedurally generated railway on the test presets.
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <Eigen/Geometry>
#include <map>
#include <memory>

#include "raillomer/sim/random.h"
#include "raillomer/sim/scene.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Quad a-b-c-d as two triangles (vertices relative to the view origin).
void addQuad(std::vector<SceneTriangle>& out, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
             const Eigen::Vector3f& c, const Eigen::Vector3f& d, Surface surface) {
  out.push_back({a, b, c, surface});
  out.push_back({a, c, d, surface});
}

// Horizontal square of half-size h at height z.
void addHorizontalSquare(std::vector<SceneTriangle>& out, float h, float z, Surface surface) {
  addQuad(out, {-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}, surface);
}

// Axis-aligned box [lo, hi] as 12 triangles.
void addBox(std::vector<SceneTriangle>& out, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, Surface surface) {
  const auto p = [&](int i, int j, int k) {
    return Eigen::Vector3f(i ? hi.x() : lo.x(), j ? hi.y() : lo.y(), k ? hi.z() : lo.z());
  };
  addQuad(out, p(0, 0, 0), p(1, 0, 0), p(1, 1, 0), p(0, 1, 0), surface);
  addQuad(out, p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1), surface);
  addQuad(out, p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1), surface);
  addQuad(out, p(0, 1, 0), p(1, 1, 0), p(1, 1, 1), p(0, 1, 1), surface);
  addQuad(out, p(0, 0, 0), p(0, 1, 0), p(0, 1, 1), p(0, 0, 1), surface);
  addQuad(out, p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1), surface);
}

Eigen::Vector3d randomUnit(Random& rng) {
  for (;;) {
    const Eigen::Vector3d v(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const double n = v.norm();
    if (n > 0.1 && n <= 1.0) return v / n;
  }
}

// Double-precision Moller-Trumbore for the brute-force reference.
bool bruteForceRange(const std::vector<SceneTriangle>& tris, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                     double max_range, double* range) {
  double best = std::numeric_limits<double>::infinity();
  for (const SceneTriangle& t : tris) {
    const Eigen::Vector3d v0 = t.v0.cast<double>(), e1 = t.v1.cast<double>() - v0, e2 = t.v2.cast<double>() - v0;
    const Eigen::Vector3d p = d.cross(e2);
    const double det = e1.dot(p);
    if (det == 0.0) continue;
    const Eigen::Vector3d s = o - v0;
    const double u = s.dot(p) / det;
    if (u < 0.0 || u > 1.0) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0.0 || u + v > 1.0) continue;
    const double r = e2.dot(q) / det;
    if (r > 0.0 && r <= max_range && r < best) best = r;
  }
  *range = best;
  return best < std::numeric_limits<double>::infinity();
}

}  // namespace

TEST_CASE("castRay on a plane gives h / sin(elevation) at many angles, also far from W's origin", "[sim][scene]") {
  // Vertices are exact in float, so the double final range is exact to rounding; 1e-6 m allows
  // for the conversion of the ray origin to tile-relative coordinates.
  const double kTol = 1e-6;
  for (const Eigen::Vector3d& origin_w : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(25000.0, -3000.0, 120.0)}) {
    std::vector<SceneTriangle> tris;
    addHorizontalSquare(tris, 1000.0f, 0.0f, Surface::kBallast);
    const SceneView view = SceneView::fromTriangles(tris, origin_w);
    const double h = 2.5;
    int hits = 0;
    for (double elev_deg = 1.0; elev_deg <= 90.0; elev_deg += 1.0) {
      for (double az_deg = 0.0; az_deg < 360.0; az_deg += 30.0) {
        const double el = elev_deg * kPi / 180.0, az = az_deg * kPi / 180.0;
        const Eigen::Vector3d dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), -std::sin(el));
        const Eigen::Vector3d o = origin_w + Eigen::Vector3d(3.0, -7.0, h);
        RayHit hit;
        const double expected = h / std::sin(el);
        REQUIRE(view.castRay(o, dir, 1000.0, &hit));
        REQUIRE(hit.range_m == Approx(expected).margin(kTol));
        REQUIRE((hit.point_w - (o + expected * dir)).norm() < kTol);
        REQUIRE(hit.point_w.z() == Approx(origin_w.z()).margin(kTol));
        REQUIRE(hit.surface == Surface::kBallast);
        ++hits;
      }
    }
    REQUIRE(hits == 90 * 12);
  }
}

TEST_CASE("castRay finds the analytic exit from inside a box and the entry from outside", "[sim][scene]") {
  std::vector<SceneTriangle> tris;
  const Eigen::Vector3f lo(-2.0f, -3.0f, -1.0f), hi(4.0f, 5.0f, 2.0f);
  addBox(tris, lo, hi, Surface::kTunnelWall);
  const SceneView view = SceneView::fromTriangles(tris);
  const Eigen::Vector3d lo_d = lo.cast<double>(), hi_d = hi.cast<double>();
  Random rng(7);
  const double kTol = 1e-6;  // exact float vertices, double final range
  for (int i = 0; i < 500; ++i) {
    // Inside: the exit range is the smallest positive slab distance.
    const Eigen::Vector3d o(rng.uniform(-1.9, 3.9), rng.uniform(-2.9, 4.9), rng.uniform(-0.9, 1.9));
    const Eigen::Vector3d d = randomUnit(rng);
    double exit = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      if (d[a] > 0) exit = std::min(exit, (hi_d[a] - o[a]) / d[a]);
      if (d[a] < 0) exit = std::min(exit, (lo_d[a] - o[a]) / d[a]);
    }
    RayHit hit;
    REQUIRE(view.castRay(o, d, 100.0, &hit));
    REQUIRE(hit.range_m == Approx(exit).margin(kTol));
    REQUIRE(hit.normal_w.dot(d) < 0.0);
  }
  for (int i = 0; i < 500; ++i) {
    // Outside, aimed at a random point inside: the entry range is the largest near-slab distance.
    const Eigen::Vector3d target(rng.uniform(-1.5, 3.5), rng.uniform(-2.5, 4.5), rng.uniform(-0.5, 1.5));
    const Eigen::Vector3d o = target + 20.0 * randomUnit(rng);
    const Eigen::Vector3d d = (target - o).normalized();
    double entry = 0.0;
    for (int a = 0; a < 3; ++a) {
      if (d[a] != 0) entry = std::max(entry, std::min((lo_d[a] - o[a]) / d[a], (hi_d[a] - o[a]) / d[a]));
    }
    RayHit hit;
    REQUIRE(view.castRay(o, d, 100.0, &hit));
    REQUIRE(hit.range_m == Approx(entry).margin(kTol));
    // The surface normal of an axis-aligned box is an axis, facing the ray origin.
    REQUIRE(hit.normal_w.cwiseAbs().maxCoeff() == Approx(1.0).margin(1e-9));
    REQUIRE(hit.normal_w.dot(d) < 0.0);
  }
}

TEST_CASE("castRay misses when parallel, behind the origin, or beyond the maximum range", "[sim][scene]") {
  std::vector<SceneTriangle> tris;
  addHorizontalSquare(tris, 50.0f, 0.0f, Surface::kGround);
  const SceneView view = SceneView::fromTriangles(tris);
  RayHit hit;
  // Parallel to the plane, above it and inside it.
  REQUIRE_FALSE(view.castRay({0, 0, 1}, {1, 0, 0}, 100.0, &hit));
  REQUIRE_FALSE(view.castRay({0, 0, 1}, Eigen::Vector3d(1, 1, 0).normalized(), 100.0, &hit));
  // Pointing away: the plane is behind the origin.
  REQUIRE_FALSE(view.castRay({0, 0, 1}, {0, 0, 1}, 100.0, &hit));
  REQUIRE_FALSE(view.castRay({0, 0, -1}, {0, 0, -1}, 100.0, &hit));
  // Beyond the maximum range: the plane is 10 m away.
  REQUIRE_FALSE(view.castRay({0, 0, 10}, {0, 0, -1}, 9.999, &hit));
  REQUIRE(view.castRay({0, 0, 10}, {0, 0, -1}, 10.001, &hit));
  REQUIRE(hit.range_m == Approx(10.0).margin(1e-9));
  // Outside the square's extent.
  REQUIRE_FALSE(view.castRay({60, 0, 10}, {0, 0, -1}, 100.0, &hit));
  // An empty view never hits.
  REQUIRE_FALSE(SceneView::fromTriangles({}).castRay({0, 0, 1}, {0, 0, -1}, 100.0, &hit));
  REQUIRE_FALSE(SceneView().castRay({0, 0, 1}, {0, 0, -1}, 100.0, &hit));
}

TEST_CASE("castRay normal is unit and faces the ray origin from either side", "[sim][scene]") {
  std::vector<SceneTriangle> tris;
  addHorizontalSquare(tris, 10.0f, 0.0f, Surface::kPlatform);
  // The same plane with the opposite winding, shifted: the normal must not depend on winding.
  tris.push_back({{20, -10, 0}, {20, 10, 0}, {40, 10, 0}, Surface::kPlatform});
  const SceneView view = SceneView::fromTriangles(tris);
  RayHit hit;
  for (const double x : {0.0, 30.0}) {
    REQUIRE(view.castRay({x, 1, 5}, Eigen::Vector3d(0.1, 0, -1).normalized(), 20.0, &hit));
    REQUIRE((hit.normal_w - Eigen::Vector3d::UnitZ()).norm() < 1e-9);
    REQUIRE(view.castRay({x, 1, -5}, Eigen::Vector3d(0.1, 0, 1).normalized(), 20.0, &hit));
    REQUIRE((hit.normal_w + Eigen::Vector3d::UnitZ()).norm() < 1e-9);
  }
}

TEST_CASE("castRay returns the nearest of several surfaces, whatever their order", "[sim][scene]") {
  std::vector<SceneTriangle> tris;
  // Planes at z = 3, -1, 7, 0.5, 5 (shuffled) with distinct surfaces.
  const std::vector<std::pair<float, Surface>> planes = {{3.0f, Surface::kSleeper},
                                                         {-1.0f, Surface::kGround},
                                                         {7.0f, Surface::kContactWire},
                                                         {0.5f, Surface::kBallast},
                                                         {5.0f, Surface::kCantilever}};
  for (const auto& [z, s] : planes) addHorizontalSquare(tris, 20.0f, z, s);
  const SceneView view = SceneView::fromTriangles(tris);
  RayHit hit;
  REQUIRE(view.castRay({0, 0, 10}, {0, 0, -1}, 100.0, &hit));
  REQUIRE(hit.surface == Surface::kContactWire);
  REQUIRE(hit.range_m == Approx(3.0).margin(1e-9));
  REQUIRE(view.castRay({0, 0, 4}, {0, 0, -1}, 100.0, &hit));
  REQUIRE(hit.surface == Surface::kSleeper);
  REQUIRE(hit.range_m == Approx(1.0).margin(1e-9));
  REQUIRE(view.castRay({0, 0, 4}, {0, 0, 1}, 100.0, &hit));
  REQUIRE(hit.surface == Surface::kCantilever);
  REQUIRE(view.castRay({0, 0, -5}, {0, 0, 1}, 100.0, &hit));
  REQUIRE(hit.surface == Surface::kGround);
  REQUIRE(hit.range_m == Approx(4.0).margin(1e-9));
}

TEST_CASE("castRay through the BVH equals brute force over thousands of random triangles", "[sim][scene]") {
  Random rng(11);
  std::vector<SceneTriangle> tris;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3f c(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-10, 10));
    const float size = static_cast<float>(rng.uniform(0.05, 3.0));
    SceneTriangle t;
    t.v0 = c + size * randomUnit(rng).cast<float>();
    t.v1 = c + size * randomUnit(rng).cast<float>();
    t.v2 = c + size * randomUnit(rng).cast<float>();
    t.surface = static_cast<Surface>(i % static_cast<int>(Surface::kCount));
    tris.push_back(t);
  }
  const SceneView view = SceneView::fromTriangles(tris);
  REQUIRE(view.triangleCount() == tris.size());
  int hits = 0, mismatches = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d o(rng.uniform(-60, 60), rng.uniform(-60, 60), rng.uniform(-15, 15));
    const Eigen::Vector3d d = randomUnit(rng);
    double expected;
    const bool any = bruteForceRange(tris, o, d, 80.0, &expected);
    RayHit hit;
    const bool got = view.castRay(o, d, 80.0, &hit);
    // A ray grazing a triangle edge can be decided differently by the float test (its
    // barycentric slack is 1e-6): allow such disagreements only if they are very rare.
    if (got != any || (got && std::abs(hit.range_m - expected) > 1e-5)) {
      ++mismatches;
      continue;
    }
    if (got) ++hits;
  }
  REQUIRE(hits > 200);  // the random scene is dense enough to exercise the traversal
  REQUIRE(mismatches <= 2);
}

TEST_CASE("forEachTriangle visits every triangle once with the view origin", "[sim][scene]") {
  std::vector<SceneTriangle> tris;
  addBox(tris, {0, 0, 0}, {1, 2, 3}, Surface::kBuilding);
  addHorizontalSquare(tris, 5.0f, -1.0f, Surface::kGround);
  const Eigen::Vector3d origin(100.0, 200.0, 300.0);
  const SceneView view = SceneView::fromTriangles(tris, origin);
  std::size_t count = 0, buildings = 0;
  double area = 0.0;
  view.forEachTriangle([&](const SceneTriangle& t, const Eigen::Vector3d& o) {
    ++count;
    if (t.surface == Surface::kBuilding) ++buildings;
    REQUIRE((o - origin).norm() == 0.0);
    area += 0.5 * (t.v1 - t.v0).cross(t.v2 - t.v0).norm();
  });
  REQUIRE(count == tris.size());
  REQUIRE(view.triangleCount() == tris.size());
  REQUIRE(view.tileCount() == 1);
  REQUIRE(buildings == 12);
  // Box surface 2 (1*2 + 2*3 + 1*3) = 22 m^2 plus the 10 x 10 m square.
  REQUIRE(area == Approx(122.0).epsilon(1e-6));
}

TEST_CASE("surface names are unique and properties physically plausible", "[sim][scene]") {
  std::set<std::string> names;
  for (int i = 0; i < static_cast<int>(Surface::kCount); ++i) {
    const Surface s = static_cast<Surface>(i);
    names.insert(surfaceName(s));
    const SurfaceProperties& p = surfaceProperties(s);
    REQUIRE(p.reflectivity > 0.0f);
    REQUIRE(p.reflectivity <= 1.0f);
    REQUIRE(p.albedo > 0.0f);
    REQUIRE(p.albedo <= 1.0f);
    REQUIRE(p.texture_contrast >= 0.0f);
    REQUIRE(p.texture_scale_m > 0.0f);
  }
  REQUIRE(names.size() == static_cast<std::size_t>(Surface::kCount));
  REQUIRE(names.count("unknown") == 0);
  // The issue: rail heads high, ballast low.
  REQUIRE(surfaceProperties(Surface::kRailHead).reflectivity >
          3.0f * surfaceProperties(Surface::kBallast).reflectivity);
}

// ------------------------------------------------------------------------------------------------
// The generated railway on the test presets.

namespace {

struct World3d {
  Scenario scenario;
  std::unique_ptr<Track> track;
  std::unique_ptr<Scene> scene;
};

std::unique_ptr<World3d> makeWorld(const std::string& preset, std::uint64_t seed_offset = 0) {
  auto w = std::make_unique<World3d>();
  w->scenario = test::loadPreset(preset);
  w->track = std::make_unique<Track>(w->scenario.track, w->scenario.seed);
  w->scene = std::make_unique<Scene>(*w->track, w->scenario.scene, w->scenario.seed + seed_offset);
  return w;
}

// Rail-head frame: the track frame rolled by the cross-level irregularity (as in railHeadActual).
Eigen::Matrix3d railFrame(const Track& track, double s) {
  return track.frame(s) * Eigen::AngleAxisd(track.irregularity(s).z(), Eigen::Vector3d::UnitX()).toRotationMatrix();
}

// Level lateral direction (horizontal, to the left of the heading).
Eigen::Vector3d levelLeft(const Track& track, double s) {
  return Eigen::Vector3d(-std::sin(track.heading(s)), std::cos(track.heading(s)), 0.0);
}

bool isClutter(Surface s) {
  return s == Surface::kBuilding || s == Surface::kTreeTrunk || s == Surface::kTreeCrown || s == Surface::kFence ||
         s == Surface::kNoiseBarrier || s == Surface::kSignalPost;
}

}  // namespace

TEST_CASE("downward rays hit the rail heads at railHeadActual's height (straight and canted curve)", "[sim][scene]") {
  // (preset, chainage range away from stations and turnouts)
  const std::vector<std::tuple<std::string, double, double>> cases = {{"sim-test-straight", 400.0, 900.0},
                                                                      {"sim-test-curve", 20.0, 700.0}};
  for (const auto& [preset, s_a, s_b] : cases) {
    const auto w = makeWorld(preset);
    const SceneView view = w->scene->view(s_a, s_b);
    int checked = 0;
    for (double s = s_a; s <= s_b; s += 7.0) {  // whole metres: the rails' sweep rings
      for (const RailSide side : {RailSide::kLeft, RailSide::kRight}) {
        const Eigen::Vector3d head = w->track->railHeadActual(s, side);
        RayHit hit;
        REQUIRE(view.castRay(head + Eigen::Vector3d(0, 0, 0.5), -Eigen::Vector3d::UnitZ(), 2.0, &hit));
        REQUIRE(hit.surface == Surface::kRailHead);
        // At a ring the surface passes through railHeadActual up to float vertices relative to
        // a tile origin <= ~40 m away (ulp 4e-6 m): 2e-5 m.
        REQUIRE(hit.point_w.z() == Approx(head.z()).margin(2e-5));
        // Between rings the head is the chord: the irregularities' curvature (rms 1.5 mm at
        // >= 5 m wavelength, |z''| <~ 5e-3 /m) bends it by <= |z''| (1 m)^2 / 8 < 1e-3 m.
        const Eigen::Vector3d mid = w->track->railHeadActual(s + 0.5, side);
        REQUIRE(view.castRay(mid + Eigen::Vector3d(0, 0, 0.5), -Eigen::Vector3d::UnitZ(), 2.0, &hit));
        REQUIRE(hit.surface == Surface::kRailHead);
        REQUIRE(hit.point_w.z() == Approx(mid.z()).margin(1e-3));
        ++checked;
      }
    }
    REQUIRE(checked > 100);
  }
}

TEST_CASE("a scan across each rail finds the head edges at +-36.5 mm, also on the canted curve", "[sim][scene]") {
  const std::vector<std::tuple<std::string, double, double>> cases = {{"sim-test-straight", 500.0, 520.0},
                                                                      {"sim-test-curve", 200.0, 220.0}};
  const double kStep = 0.25e-3;  // scan step; the edge is found to within one step
  for (const auto& [preset, s_a, s_b] : cases) {
    const auto w = makeWorld(preset);
    if (preset == "sim-test-curve") REQUIRE(std::abs(w->track->cantRoll(s_a)) > 0.05);  // really canted
    const SceneView view = w->scene->view(s_a, s_b);
    for (double s = s_a; s <= s_b; s += 5.0) {
      for (const RailSide side : {RailSide::kLeft, RailSide::kRight}) {
        const Eigen::Vector3d head = w->track->railHeadActual(s, side);
        const Eigen::Vector3d ey = railFrame(*w->track, s).col(1);
        double lo = 1.0, hi = -1.0;
        for (double t = -0.06; t <= 0.06; t += kStep) {
          // A vertical ray above head + t * ey meets the running-surface plane at head + t * ey.
          RayHit hit;
          const Eigen::Vector3d o = head + t * ey + Eigen::Vector3d(0, 0, 0.3);
          if (view.castRay(o, -Eigen::Vector3d::UnitZ(), 1.0, &hit) && hit.surface == Surface::kRailHead) {
            lo = std::min(lo, t);
            hi = std::max(hi, t);
            REQUIRE((hit.point_w - (head + t * ey)).norm() < 2e-5);  // float vertices (see above)
          }
        }
        REQUIRE(lo == Approx(-0.0365).margin(kStep + 2e-5));
        REQUIRE(hi == Approx(0.0365).margin(kStep + 2e-5));
      }
    }
  }
}

TEST_CASE("sleepers repeat every sleeper_spacing_m with their top at rail-foot level", "[sim][scene]") {
  const auto w = makeWorld("sim-test-straight");
  const double spacing = w->scenario.scene.sleeper_spacing_m;
  const double width = w->scenario.scene.sleeper_width_m;
  const SceneView view = w->scene->view(600.0, 640.0);
  const double kStep = 0.005;  // chainage step of the scan; edges are found to within one step
  std::vector<double> rising;
  double run_start = -1.0;
  std::vector<double> runs;
  bool prev = true;  // edges count only after the first ballast sample
  for (double s = 600.0; s < 636.0; s += kStep) {
    // Between the rails, on the centreline: sleeper tops or the ballast a few cm lower.
    const Eigen::Vector3d c = w->track->centreline(s);
    RayHit hit;
    REQUIRE(view.castRay(c + Eigen::Vector3d(0, 0, 1.0), -Eigen::Vector3d::UnitZ(), 3.0, &hit));
    const bool sleeper = hit.surface == Surface::kSleeper;
    if (sleeper) {
      // Top at rail-foot level (176 mm below top of rail); 1e-3 m covers the grade's tilt of a
      // 0.3 m sleeper top (4 permille * 0.15 m = 0.6 mm).
      REQUIRE(hit.point_w.z() == Approx(c.z() - 0.176).margin(1e-3));
    } else {
      REQUIRE(hit.surface == Surface::kBallast);
      // Ballast top: below the sleeper top, by a few cm.
      REQUIRE(hit.point_w.z() < c.z() - 0.176 - 0.01);
      REQUIRE(hit.point_w.z() > c.z() - 0.176 - 0.10);
    }
    if (sleeper && !prev) {
      rising.push_back(s);
      run_start = s;
    }
    if (!sleeper && prev && run_start >= 0.0) runs.push_back(s - run_start);
    prev = sleeper;
  }
  REQUIRE(rising.size() >= 55);
  for (std::size_t i = 1; i < rising.size(); ++i) REQUIRE(rising[i] - rising[i - 1] == Approx(spacing).margin(2 * kStep));
  for (const double r : runs) REQUIRE(r == Approx(width).margin(2 * kStep));
  // Sleeper centres on the global grid k * spacing (rising edge = centre - width / 2).
  for (const double e : rising) {
    const double k = (e + 0.5 * width) / spacing;
    REQUIRE(std::abs(k - std::round(k)) * spacing < 2 * kStep);
  }
}

TEST_CASE("the contact wire hangs at contact_wire_height_m above top of rail", "[sim][scene]") {
  for (const std::string preset : {"sim-test-straight", "sim-test-curve", "sim-test-tunnel"}) {
    const auto w = makeWorld(preset);
    const double height = w->scenario.scene.contact_wire_height_m;
    int checked = 0;
    for (double s = 13.3; s < w->track->length() - 10.0; s += 61.7) {
      const SceneView view = w->scene->view(s - 1.0, s + 1.0);
      const Eigen::Vector3d c = w->track->centreline(s);
      RayHit hit;
      REQUIRE(view.castRay(c + Eigen::Vector3d(0, 0, 1.0), Eigen::Vector3d::UnitZ(), 20.0, &hit));
      REQUIRE(hit.surface == Surface::kContactWire);
      // Wire vertices at whole-metre rings; between them the chord follows the vertical curve
      // (|z''| <= 0.012 / 120 m) to < 1e-5 m; float vertices 2e-5 m.
      REQUIRE(hit.point_w.z() == Approx(c.z() + height).margin(5e-5));
      ++checked;
    }
    REQUIRE(checked >= 10);
  }
}

TEST_CASE("the tunnel arch has the configured clear area, walls at equal distances, no ground or clutter inside",
          "[sim][scene]") {
  const auto w = makeWorld("sim-test-tunnel");
  const double area = w->scenario.scene.tunnel_clear_area_m2;
  // Between cable brackets (every 1.5 m) and away from lamps (every 25 m) and hangers (every 50 m).
  const double s = 450.75 + 0.3;
  const SceneView view = w->scene->view(s - 1.0, s + 1.0);
  const Eigen::Vector3d c = w->track->centreline(s);
  const Eigen::Vector3d left = levelLeft(*w->track, s);
  // Horizontal rays at 1.2 m above top of rail hit vertical walls at the same distance each side.
  RayHit hl, hr;
  REQUIRE(view.castRay(c + Eigen::Vector3d(0, 0, 1.2), left, 50.0, &hl));
  REQUIRE(view.castRay(c + Eigen::Vector3d(0, 0, 1.2), -left, 50.0, &hr));
  REQUIRE(hl.surface == Surface::kTunnelWall);
  REQUIRE(hr.surface == Surface::kTunnelWall);
  REQUIRE(hl.range_m == Approx(hr.range_m).margin(1e-4));  // float vertices and 1 m chords of R = 5500 m
  REQUIRE(std::abs(hl.normal_w.dot(left)) == Approx(1.0).margin(1e-6));  // a vertical wall
  const double half_width = hl.range_m;
  // Clear area above top of rail: a fan of rays from 0.2 m above top of rail (above the rails)
  // plus the 0.2 m strip below; the fan skips the wires straight above.
  const double h0 = 0.2;
  std::vector<Eigen::Vector2d> poly;  // (lateral, height above top of rail)
  for (double deg = 0.0; deg <= 180.0; deg += 0.5) {
    if (std::abs(deg - 90.0) < 3.0) continue;
    const double a = deg * kPi / 180.0;
    const Eigen::Vector3d dir = std::cos(a) * left + std::sin(a) * Eigen::Vector3d::UnitZ();
    RayHit hit;
    REQUIRE(view.castRay(c + Eigen::Vector3d(0, 0, h0), dir, 50.0, &hit));
    REQUIRE(hit.point_w.z() - c.z() < 12.0);
    poly.emplace_back(std::cos(a) * hit.range_m, h0 + std::sin(a) * hit.range_m);
  }
  double fan = 0.0;  // shoelace over the fan centre and the hit points
  const Eigen::Vector2d o(0.0, h0);
  for (std::size_t i = 0; i + 1 < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i] - o, b = poly[i + 1] - o;
    fan += 0.5 * (a.x() * b.y() - a.y() * b.x());
  }
  // 2 %: the vault's 36-segment tessellation (-0.1 %), the 1 cm cable on the brackets' row and
  // the skipped +-3 deg wedge around the wires (interpolated by the shoelace chord).
  REQUIRE(fan + 2.0 * half_width * h0 == Approx(area).epsilon(0.02));

  // Inside the tunnel: walls, brackets and lamps; no ground, masts or clutter.
  const SceneView inside = w->scene->view(400.0, 449.0);
  std::map<Surface, int> count;
  inside.forEachTriangle([&](const SceneTriangle& t, const Eigen::Vector3d&) { ++count[t.surface]; });
  REQUIRE(count[Surface::kTunnelWall] > 0);
  REQUIRE(count[Surface::kCableBracket] > 0);
  REQUIRE(count[Surface::kTunnelLamp] > 0);
  REQUIRE(count[Surface::kGround] == 0);
  REQUIRE(count[Surface::kMast] == 0);
  for (const auto& [surf, n] : count) {
    if (isClutter(surf)) REQUIRE(n == 0);
  }
}

TEST_CASE("platforms and a diverging siding appear at stations", "[sim][scene]") {
  const auto w = makeWorld("sim-test-straight");
  const SceneConfig& cfg = w->scenario.scene;
  const double s = 250.3;  // within Halt (128 m) +- half_length 150 m, siding at full offset
  const SceneView view = w->scene->view(s - 1.0, s + 1.0);
  const Eigen::Vector3d c = w->track->centreline(s);
  const Eigen::Vector3d left = levelLeft(*w->track, s);
  RayHit hit;
  // Platform edge at platform_offset_m from the centreline, top at platform_height_m.
  REQUIRE(view.castRay(c + Eigen::Vector3d(0, 0, 0.3), left, 20.0, &hit));
  REQUIRE(hit.surface == Surface::kPlatform);
  REQUIRE(hit.range_m == Approx(cfg.platform_offset_m).margin(1e-4));  // float vertices
  REQUIRE(view.castRay(c + 3.0 * left + Eigen::Vector3d(0, 0, 2.0), -Eigen::Vector3d::UnitZ(), 5.0, &hit));
  REQUIRE(hit.surface == Surface::kPlatform);
  REQUIRE(hit.point_w.z() == Approx(c.z() + cfg.platform_height_m).margin(1e-4));
  // Beyond the platform's end there is none.
  const double s_out = 128.0 + cfg.station_half_length_m + 20.0;
  const SceneView v_out = w->scene->view(s_out - 1.0, s_out + 1.0);
  const Eigen::Vector3d c_out = w->track->centreline(s_out);
  if (v_out.castRay(c_out + Eigen::Vector3d(0, 0, 0.3), levelLeft(*w->track, s_out), 20.0, &hit)) {
    REQUIRE(hit.surface != Surface::kPlatform);
  }
  // The siding: two more rail heads to the right, at top-of-rail height, 1.5 m apart.
  int siding_heads = 0;
  for (double y = -2.0; y > -8.0; y -= 0.01) {
    if (view.castRay(c + y * left + Eigen::Vector3d(0, 0, 0.5), -Eigen::Vector3d::UnitZ(), 2.0, &hit) &&
        hit.surface == Surface::kRailHead) {
      REQUIRE(hit.point_w.z() == Approx(c.z()).margin(1e-4));  // design top of rail, no cant here
      ++siding_heads;
    }
  }
  // Two 73 mm heads scanned in 1 cm steps: 7 or 8 hits each.
  REQUIRE(siding_heads >= 14);
  REQUIRE(siding_heads <= 16);
  // Far from any station (sim-test-straight: 400 m on) the right side has no rail heads.
  const double s_far = 700.3;
  const SceneView v_far = w->scene->view(s_far - 1.0, s_far + 1.0);
  const Eigen::Vector3d c_far = w->track->centreline(s_far);
  for (double y = -2.0; y > -8.0; y -= 0.01) {
    if (v_far.castRay(c_far + y * levelLeft(*w->track, s_far) + Eigen::Vector3d(0, 0, 0.5), -Eigen::Vector3d::UnitZ(),
                      2.0, &hit)) {
      REQUIRE(hit.surface != Surface::kRailHead);
    }
  }
}

TEST_CASE("tiles are deterministic: same seed identical, rebuilt after eviction identical", "[sim][scene]") {
  Scenario sc = test::loadPreset("sim-test-straight");
  sc.scene.cache_tiles = 2;
  const Track track(sc.track, sc.seed);
  const Scene a(track, sc.scene, 5), b(track, sc.scene, 5), other(track, sc.scene, 6);
  auto collect = [](const SceneView& v) {
    std::vector<float> out;
    v.forEachTriangle([&](const SceneTriangle& t, const Eigen::Vector3d& o) {
      for (const Eigen::Vector3f* p : {&t.v0, &t.v1, &t.v2}) {
        for (int i = 0; i < 3; ++i) out.push_back(static_cast<float>(o[i] + (*p)[i]));
      }
      out.push_back(static_cast<float>(t.surface));
    });
    return out;
  };
  const std::vector<float> first = collect(a.view(460.0, 470.0));
  REQUIRE(!first.empty());
  REQUIRE(collect(b.view(460.0, 470.0)) == first);
  REQUIRE(collect(other.view(460.0, 470.0)) != first);  // the seed changes ballast and clutter
  const std::size_t built = a.tilesBuilt();
  for (double s = 0.0; s < 400.0; s += 50.0) a.view(s, s + 1.0);  // evicts tile 9
  const std::vector<float> again = collect(a.view(460.0, 470.0));
  REQUIRE(a.tilesBuilt() > built + 8);  // the tile really was rebuilt
  REQUIRE(again == first);
}

TEST_CASE("scene cost does not grow with line length: bounded tiles, fixed tile count per view", "[sim][scene]") {
  const auto w = makeWorld("sim-hq-short");
  const double tile = w->scenario.scene.tile_length_m;
  std::size_t max_tris = 0;
  for (double s = 0.0; s < w->track->length(); s += 1999.0) {
    const SceneView one = w->scene->view(s, s);
    REQUIRE(one.tileCount() == 1);
    max_tris = std::max(max_tris, one.triangleCount());
    // A view of 600 m of chainage has the same number of tiles wherever it is on the line.
    if (s + 600.0 < w->track->length()) REQUIRE(w->scene->view(s + 1.0, s + 601.0).tileCount() == 13);
  }
  // The budget of a 50 m tile (task: ~10-40k triangles per tile of open line).
  REQUIRE(max_tris > 5000);
  REQUIRE(max_tris < 40000 * tile / 50.0);
  // Clamped to the line.
  REQUIRE(w->scene->view(-500.0, -100.0).tileCount() == 1);
  REQUIRE(w->scene->view(w->track->length() + 100.0, w->track->length() + 900.0).tileCount() == 1);
}

TEST_CASE("clutter is denser in towns, never inside the clearance, never in tunnels", "[sim][scene]") {
  // A 2.5 km straight due east with one station at 500 m: town up to 500 + town_radius_m.
  TrackConfig tc;
  HorizontalElement e;
  e.length_m = 2500.0;
  tc.horizontal.push_back(e);
  tc.stations.push_back({"Town", 500.0});
  const Track track(tc, 3);
  SceneConfig cfg;  // defaults: 6 vs 1 objects per 100 m
  const Scene scene(track, cfg, 21);
  const double town_end = 500.0 + cfg.town_radius_m;
  // Fraction of horizontal lateral rays 1.5 m above ground (every 1 m, both sides) that hit clutter.
  auto blockedFraction = [&](double s_a, double s_b) {
    int blocked = 0, total = 0;
    for (double s = s_a; s < s_b; s += 1.0) {
      const SceneView v = scene.view(s, s);
      for (const double side : {1.0, -1.0}) {
        RayHit hit;
        const Eigen::Vector3d o(s, side * 4.5, 0.8);  // ground (formation) 0.676 m below top of rail
        ++total;
        if (v.castRay(o, Eigen::Vector3d(0, side, 0), 100.0, &hit) && isClutter(hit.surface)) ++blocked;
      }
    }
    return static_cast<double>(blocked) / total;
  };
  const double town = blockedFraction(100.0, town_end - 100.0);
  const double country = blockedFraction(town_end + 200.0, 2400.0);
  INFO("town " << town << " country " << country);
  REQUIRE(town > 0.1);
  REQUIRE(town > 2.0 * country);
  // Clearance: every clutter vertex at |y| >= clutter_min_offset_m (the line runs along W x).
  const SceneView all = scene.view(0.0, track.length());
  std::size_t clutter_tris = 0;
  all.forEachTriangle([&](const SceneTriangle& t, const Eigen::Vector3d& o) {
    if (!isClutter(t.surface)) return;
    ++clutter_tris;
    for (const Eigen::Vector3f* p : {&t.v0, &t.v1, &t.v2}) REQUIRE(std::abs(o.y() + (*p).y()) >= cfg.clutter_min_offset_m - 1e-4);
  });
  REQUIRE(clutter_tris > 100);
  // Tunnels: none on the tunnel preset's tile fully inside the tunnel (checked above) nor within
  // 30 m of its portals outside.
}

TEST_CASE("tunnel portals close the arch: a ray along the track beside the arch hits the portal face", "[sim][scene]") {
  const auto w = makeWorld("sim-test-tunnel");
  const double portal = w->track->config().tunnels.front().from_m;  // 300 m
  const double s = portal - 20.0;
  const SceneView view = w->scene->view(s - 1.0, portal + 1.0);
  const Eigen::Vector3d fwd(std::cos(w->track->heading(s)), std::sin(w->track->heading(s)), 0.0);
  const Eigen::Vector3d left = levelLeft(*w->track, s);
  // Inside the arch the ray enters the tunnel; beside it (in the 3 m portal collar) it stops at
  // the portal plane 20 m ahead. 5 cm: the track turns by ~2 mrad over those 20 m (transition
  // curve), tilting the portal plane by that much at the collar's lateral distance.
  RayHit hit;
  // On the centreline the ray passes the portal into the arch (the view ends 1 m inside).
  if (view.castRay(w->track->centreline(s) + Eigen::Vector3d(0, 0, 2.0), fwd, 100.0, &hit)) REQUIRE(hit.range_m > 20.5);
  bool collar_hit = false;
  for (double y = 4.0; y < 12.0; y += 0.5) {
    if (view.castRay(w->track->centreline(s) + y * left + Eigen::Vector3d(0, 0, 2.0), fwd, 100.0, &hit) &&
        hit.surface == Surface::kTunnelWall && std::abs(hit.range_m - 20.0) < 0.05) {
      collar_hit = true;
    }
  }
  REQUIRE(collar_hit);
}

TEST_CASE("Scene::view from two threads gives the same tiles as from one", "[sim][scene]") {
  Scenario sc = test::loadPreset("sim-test-curve");
  sc.scene.cache_tiles = 3;  // forces concurrent eviction and regeneration
  const Track track(sc.track, sc.seed);
  const Scene shared(track, sc.scene, 9), reference(track, sc.scene, 9);
  auto checksum = [](const SceneView& v) {
    double sum = 0.0;
    v.forEachTriangle([&](const SceneTriangle& t, const Eigen::Vector3d& o) {
      sum += (o + t.v0.cast<double>()).sum() + 3.0 * static_cast<int>(t.surface);
    });
    return sum;
  };
  std::vector<double> expected;
  for (int i = 0; i < 16; ++i) expected.push_back(checksum(reference.view(i * 50.0 + 5.0, i * 50.0 + 5.0)));
  std::vector<double> got_a(16), got_b(16);
  std::thread ta([&] {
    for (int i = 0; i < 16; ++i) got_a[i] = checksum(shared.view(i * 50.0 + 5.0, i * 50.0 + 5.0));
  });
  std::thread tb([&] {
    for (int i = 15; i >= 0; --i) got_b[i] = checksum(shared.view(i * 50.0 + 5.0, i * 50.0 + 5.0));
  });
  ta.join();
  tb.join();
  REQUIRE(got_a == expected);
  REQUIRE(got_b == expected);
}

TEST_CASE("catenary masts stand every mast_spacing_m at mast_offset_m on the left", "[sim][scene]") {
  const auto w = makeWorld("sim-test-straight");
  const SceneConfig& cfg = w->scenario.scene;
  const SceneView view = w->scene->view(400.0, 900.0);
  int masts = 0;
  for (double s = 400.013; s < 900.0; s += 0.05) {  // 5 cm steps across the 0.3 m section, off its faces
    const Eigen::Vector3d o = w->track->centreline(s) + Eigen::Vector3d(0, 0, 2.0);
    RayHit hit;
    if (view.castRay(o, levelLeft(*w->track, s), 5.0, &hit) && hit.surface == Surface::kMast) {
      // Mast face at mast_offset_m - half the section (0.15 m); float vertices 1e-4 m.
      INFO("s " << s << " normal " << hit.normal_w.transpose());
      REQUIRE(hit.range_m == Approx(cfg.mast_offset_m - 0.15).margin(1e-4));
      // Mast centred on chainage (k + 1/2) * mast_spacing_m, +- half its section.
      const double k = s / cfg.mast_spacing_m - 0.5;
      REQUIRE(std::abs(k - std::round(k)) * cfg.mast_spacing_m <= 0.15 + 1e-6);
      ++masts;
    }
  }
  // 10 masts in 500 m, each seen by 6 rays (0.3 m / 5 cm), +-1 at the edges.
  REQUIRE(masts >= 10 * 5);
  REQUIRE(masts <= 10 * 7);
}

}  // namespace raillomer::sim
