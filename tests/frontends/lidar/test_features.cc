// Feature extraction on Livox-like rosette scans of analytic scenes: edges lie on the scene's
// creases and silhouettes, planes on its faces; occluded and grazing returns are never features;
// the region caps bound the counts; the spatial alternative agrees.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <future>
#include <thread>
#include <vector>

#include "raillomer/graph/errors.h"
#include "raillomer/graph/thread_pool.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/preprocess.h"
#include "synthetic_scans.h"
#include "raillomer_catch.h"

using namespace raillomer;
using namespace raillomer::lidar;
namespace lt = raillomer::lidar::test;

namespace {

// Box room of synthetic_scans.h, seen from the origin.
const Eigen::Vector3d kLo(-6, -7, -2), kHi(24, 7, 4);

// Distance to the nearest face, and to the nearest crease (two faces of different axes).
void boxDistances(const Eigen::Vector3f& pf, double* to_face, double* to_crease) {
  const Eigen::Vector3d p = pf.cast<double>();
  Eigen::Vector3d d;  // per axis: distance to the nearer of its two faces
  for (int a = 0; a < 3; ++a) d[a] = std::min(std::fabs(p[a] - kLo[a]), std::fabs(kHi[a] - p[a]));
  std::sort(d.data(), d.data() + 3);
  *to_face = d[0];
  *to_crease = std::hypot(d[0], d[1]);
}

struct Fractions {
  double planes_on_face = 0, edges_on_crease = 0;
};

Fractions boxFractions(const FeatureSet& f, double face_tol_m, double crease_tol_m) {
  Fractions r;
  for (const auto& p : f.planes_l) {
    double face, crease;
    boxDistances(p, &face, &crease);
    r.planes_on_face += face < face_tol_m;
  }
  for (const auto& p : f.edges_l) {
    double face, crease;
    boxDistances(p, &face, &crease);
    r.edges_on_crease += crease < crease_tol_m;
  }
  r.planes_on_face /= std::max<double>(1.0, double(f.planes_l.size()));
  r.edges_on_crease /= std::max<double>(1.0, double(f.edges_l.size()));
  return r;
}

PreprocessedFrame scanOf(const lt::Scene& scene, double noise_m, std::uint64_t seed = 3) {
  lt::ScanConfig c;
  c.range_noise_m = noise_m;
  c.seed = seed;
  return preprocess(lt::scan(scene, lt::staticPose(Eigen::Isometry3d::Identity()), 0.0, c), PreprocessConfig{});
}

void report(const char* what, const FeatureSet& f, const Fractions& fr) {
  char line[400];
  std::snprintf(line, sizeof line,
                "%s: %zu pts, %zu segments, occluded %zu, grazing %zu, no-nbhd %zu; candidates edge %zu plane %zu; "
                "selected edge %zu plane %zu; after voxel edge %zu plane %zu; planes on a face %.3f, edges on a "
                "crease %.3f",
                what, f.stats.input, f.stats.segments, f.stats.occluded, f.stats.grazing, f.stats.no_neighbourhood,
                f.stats.edge_candidates, f.stats.plane_candidates, f.stats.edges_selected, f.stats.planes_selected,
                f.edges_l.size(), f.planes_l.size(), fr.planes_on_face, fr.edges_on_crease);
  WARN(line);
}

}  // namespace

TEST_CASE("sequence features in a box room: edges on creases, planes on faces", "[lidar][features]") {
  FeatureConfig cfg = lt::featureConfig();
  for (double noise : {0.0, 0.02}) {
    const FeatureSet f = extractFeatures(scanOf(lt::boxRoom(), noise), cfg);
    const Fractions fr = boxFractions(f, 0.02 + 3 * noise, 0.3);
    report(noise > 0 ? "box, 2 cm noise, sequence" : "box, no noise, sequence", f, fr);
    CHECK(f.edges_l.size() > 20u);
    CHECK(f.planes_l.size() > 200u);
    CHECK(fr.planes_on_face > 0.95);
    CHECK(fr.edges_on_crease > 0.9);
  }
}

TEST_CASE("spatial features in a box room: planes on faces, edges within a patch radius of a crease", "[lidar][features]") {
  FeatureConfig cfg = lt::featureConfig();
  cfg.method = FeatureMethod::kSpatial;
  const FeatureSet f = extractFeatures(scanOf(lt::boxRoom(), 0.02), cfg);
  const Fractions fr = boxFractions(f, 0.08, 0.3);
  report("box, 2 cm noise, spatial", f, fr);

  CHECK(f.planes_l.size() > 200u);
  CHECK(fr.planes_on_face > 0.95);  // as the sequence method: 0.02 m + 3 sigma
  CHECK(f.edges_l.size() > 10u);
  // A k-NN patch reaches a crease from up to its radius away (sparse far floor: elongated
  // patches), so spatial edges are localized to spatial_max_radius_m, not to the 0.3 m of the
  // sequence window: the sequence method localizes creases better (the reason it is default).
  const Fractions loose = boxFractions(f, 0.08, cfg.spatial_max_radius_m);
  CHECK(loose.edges_on_crease > 0.95);
}

TEST_CASE("a pole in front of a wall: edges on its silhouette, none in its shadow", "[lidar][features]") {
  // Wall 30 m ahead, vertical pole (radius 0.15 m) 10 m ahead, 1 m to the left.
  lt::Scene s;
  s.parts.push_back(std::make_shared<lt::Plane>(Eigen::Vector3d::UnitX(), -30.0));
  const Eigen::Vector3d axis_point(10.0, 1.0, 0.0);
  s.parts.push_back(std::make_shared<lt::Cylinder>(axis_point, Eigen::Vector3d::UnitZ(), 0.15, false));
  const PreprocessedFrame pre = scanOf(s, 0.02);
  FeatureConfig cfg = lt::featureConfig();
  const FeatureSet f = extractFeatures(pre, cfg);
  report("pole before a wall, sequence", f, Fractions{});
  CHECK(f.stats.occluded > 0u);
  REQUIRE(f.edges_l.size() > 3u);
  std::size_t on_pole = 0, on_wall = 0;
  for (const auto& e : f.edges_l) {
    const double radial = std::hypot(double(e.x()) - axis_point.x(), double(e.y()) - axis_point.y());
    on_pole += radial < 0.15 + 0.1;  // voxel centroid of silhouette points: within a 0.2 m leaf
    on_wall += std::fabs(double(e.x()) - 30.0) < 0.5;
  }
  CHECK(on_pole == f.edges_l.size());  // the wall is flat: its only "edges" would be the shadow
  CHECK(on_wall == 0u);
  // Without occlusion handling, the shadow's border on the wall would be a depth edge too:
  // the near side is what the config switches.
  cfg.depth_edges_are_edges = false;
  CHECK(extractFeatures(pre, cfg).edges_l.size() < f.edges_l.size());
}

TEST_CASE("thin structures give edges on their axes, wide silhouettes none", "[lidar][features]") {
  // A catenary-like scene: masts (radius 0.15 m) at 20 and 35 m, a cable (radius 20 mm: this
  // rosette's 24000 beams return 4 points from a 6 mm wire) 3 m up along the line of sight,
  // and a wide pillar (radius 1.5 m), in front of the ground below the horizon and of the sky
  // (missed returns) above it.
  lt::Scene s;
  s.parts.push_back(std::make_shared<lt::Plane>(Eigen::Vector3d::UnitZ(), 2.0));  // ground 2 m below
  const std::vector<Eigen::Vector2d> masts = {{20.0, 2.0}, {35.0, -3.0}};
  for (const auto& m : masts)
    s.parts.push_back(std::make_shared<lt::Cylinder>(Eigen::Vector3d(m.x(), m.y(), 0.0), Eigen::Vector3d::UnitZ(), 0.15, false));
  const Eigen::Vector2d pillar(25.0, 8.0);
  s.parts.push_back(std::make_shared<lt::Cylinder>(Eigen::Vector3d(pillar.x(), pillar.y(), 0.0), Eigen::Vector3d::UnitZ(), 1.5, false));
  const double wire_y = 0.5, wire_z = 3.0;
  s.parts.push_back(std::make_shared<lt::Cylinder>(Eigen::Vector3d(0.0, wire_y, wire_z), Eigen::Vector3d::UnitX(), 0.02, false));
  const PreprocessedFrame pre = scanOf(s, 0.02);
  FeatureConfig cfg = lt::featureConfig();
  cfg.depth_edges_are_edges = false;
  struct Tally {
    std::size_t mast = 0, mast_above_foot = 0, wire = 0, pillar = 0, total = 0;
    std::vector<double> mast_radial;  // distance of the mast edges (above the foot) from the axis, m
  };
  const auto tally = [&](const FeatureSet& f) {
    Tally t;
    t.total = f.edges_l.size();
    for (const auto& e : f.edges_l) {
      const Eigen::Vector2d h(double(e.x()), double(e.y()));
      for (const auto& m : masts) {
        const bool on = (h - m).norm() < 0.15 + 0.1;  // within half a 0.2 m edge leaf of the surface
        t.mast += on;
        const bool above_foot = on && e.z() > -1.5f;  // the foot's crease with the ground is an edge anyway
        t.mast_above_foot += above_foot;
        if (above_foot) t.mast_radial.push_back((h - m).norm());
      }
      t.wire += std::hypot(double(e.y()) - wire_y, double(e.z()) - wire_z) < 0.02 + 0.1;
      t.pillar += (h - pillar).norm() < 1.5 + 0.3;  // on it or inside (where a "thin" push would take it)
    }
    return t;
  };
  const FeatureSet f_off = extractFeatures(pre, cfg);
  const Tally off = tally(f_off);
  cfg.thin_max_width_m = 0.5;
  const FeatureSet f_on = extractFeatures(pre, cfg);
  const Tally on = tally(f_on);
  WARN("edges on masts (above the foot) / wire / pillar of all: off " << off.mast << " (" << off.mast_above_foot
       << ") / " << off.wire << " / " << off.pillar << " of " << off.total << ", on " << on.mast << " ("
       << on.mast_above_foot << ") / " << on.wire << " / " << on.pillar << " of " << on.total << "; thin segments "
       << f_on.stats.thin);
  CHECK(f_off.stats.thin == 0u);
  // Off, a mast's crossing (a few beams at 20-35 m) is too short for the window: no edge on it
  // above the foot, none on the cable.
  CHECK(off.mast_above_foot == 0u);
  CHECK(off.wire == 0u);
  // On, both masts and the cable give edges; every added edge lies on a thin structure, none
  // on the pillar's silhouette (3 m wide: its segments exceed the width).
  CHECK(on.mast_above_foot >= 10u);
  CHECK(on.wire >= 2u);  // of the cable's 4 crossings, 2 run along it for 0.7 and 1.1 m: too wide
  CHECK(on.pillar == off.pillar);
  // On the axis, not on the surface the beam hit: the middle point is pushed along its beam by
  // half the crossing's width (n points over n - 1 steps). The surface is 0.15 m from the axis;
  // the median edge (a voxel centroid) comes within half of that: the width is read to about a
  // beam step (0.24 deg: 0.08 m at 20 m, 0.15 m at 35 m, half of it in the push).
  std::vector<double> radial = on.mast_radial;
  REQUIRE(!radial.empty());
  std::nth_element(radial.begin(), radial.begin() + std::ptrdiff_t(radial.size() / 2), radial.end());
  const double median_radial = radial[radial.size() / 2];
  WARN("median distance of the mast edges from the axis " << median_radial << " m");
  CHECK(median_radial < 0.075);
  CHECK(on.total - on.mast - on.wire <= off.total - off.mast - off.wire);
  // The moved points go through a reused workspace and a pool unchanged.
  {
    FeatureWorkspace ws;
    ThreadPool pool2(2);
    (void)extractFeatures(scanOf(lt::boxRoom(), 0.02), cfg, &ws);
    const FeatureSet again = extractFeatures(pre, cfg, &ws, &pool2);
    CHECK(again.edges_l == f_on.edges_l);
    CHECK(again.planes_l == f_on.planes_l);
    CHECK(again.stats.thin == f_on.stats.thin);
  }
  // The width is what keeps the pillar out: at 4 m its crossings count as thin too.
  FeatureConfig wide = cfg;
  wide.thin_max_width_m = 4.0;
  CHECK(tally(extractFeatures(pre, wide)).pillar > on.pillar);
}

TEST_CASE("grazing returns are flagged on a far floor, not on a facing wall", "[lidar][features]") {
  lt::Scene floor;
  floor.parts.push_back(std::make_shared<lt::Plane>(Eigen::Vector3d::UnitZ(), 0.6));  // 0.6 m below
  lt::Scene wall;
  wall.parts.push_back(std::make_shared<lt::Plane>(Eigen::Vector3d::UnitX(), -15.0));
  FeatureStats sf, sw;
  FeatureConfig cfg = lt::featureConfig();
  sequenceRoughness(scanOf(floor, 0.0), cfg, &sf);
  sequenceRoughness(scanOf(wall, 0.0), cfg, &sw);
  CHECK(sf.grazing > 100u);
  CHECK(sw.grazing == 0u);
}

TEST_CASE("a dropped return splits the scan sequence", "[lidar][features]") {
  lt::Scene wall;
  wall.parts.push_back(std::make_shared<lt::Plane>(Eigen::Vector3d::UnitX(), -15.0));
  lt::ScanConfig c;
  io::LidarFrame frame = lt::scan(wall, lt::staticPose(Eigen::Isometry3d::Identity()), 0.0, c);
  FeatureConfig cfg = lt::featureConfig();
  FeatureStats before, after;
  sequenceRoughness(preprocess(frame, PreprocessConfig{}), cfg, &before);
  for (std::size_t k : {5000u, 12000u, 20000u}) frame.points[k].x = frame.points[k].y = frame.points[k].z = 0.f;
  sequenceRoughness(preprocess(frame, PreprocessConfig{}), cfg, &after);
  CHECK(after.segments == before.segments + 3);
}

TEST_CASE("region caps bound the feature counts and keep them spread", "[lidar][features]") {
  FeatureConfig cfg = lt::featureConfig();
  cfg.max_planes_per_region = 5;
  cfg.max_edges_per_region = 1;
  const FeatureSet f = extractFeatures(scanOf(lt::boxRoom(), 0.02), cfg);
  const std::size_t cells = std::size_t(cfg.region_azimuth_bins * cfg.region_elevation_bins);
  CHECK(f.stats.planes_selected <= 5 * cells);
  CHECK(f.stats.edges_selected <= cells);
  // Spread: the smoothest-first choice per cell gives planes in most cells (all 24 cells see a
  // face of the room), not 120 planes on the front wall.
  CHECK(f.stats.planes_selected >= 5 * cells * 3 / 4);
  CHECK(f.stats.edges_selected > 0u);
}

TEST_CASE("feature config errors name the key", "[lidar][features]") {
  FeatureConfig c;
  c.plane_max_residual_m = 0.1;  // above the edge threshold
  try {
    c.validate("est.yaml", "lidar.features");
    FAIL("expected ConfigError");
  } catch (const ConfigError& e) {
    CHECK(e.key() == "lidar.features.edge_min_residual_m");
  }
  c = lt::featureConfig();
  c.max_half_window = 1;
  CHECK_THROWS_AS(c.validate(), ConfigError);
  c = lt::featureConfig();
  c.thin_max_width_m = -0.1;
  try {
    c.validate("est.yaml", "lidar.features");
    FAIL("expected ConfigError");
  } catch (const ConfigError& e) {
    CHECK(e.key() == "lidar.features.thin_max_width_m");
  }
  CHECK_NOTHROW(lt::featureConfig().validate());
}

TEST_CASE("a reused workspace, a thread pool or shuffled input order give the same features", "[lidar][features]") {
  const PreprocessedFrame pre = scanOf(lt::boxRoom(), 0.02);
  // Enough points for several pieces per pass (1000 points each) on the pools below.
  REQUIRE(pre.points.size() >= 8000);
  ThreadPool pool2(2), pool3(3);
  for (int lines : {1, 6}) {
    FeatureConfig cfg = lt::featureConfig();
    cfg.interleaved_lines = lines;
    const FeatureSet ref = extractFeatures(pre, cfg);
    INFO("interleaved lines " << lines);
    REQUIRE(ref.edges_l.size() > 10);  // the comparisons below are not between empty sets
    REQUIRE(ref.planes_l.size() > 100);
    auto same = [&](const FeatureSet& f) {
      return f.edges_l == ref.edges_l && f.planes_l == ref.planes_l && f.stats.segments == ref.stats.segments &&
             f.stats.occluded == ref.stats.occluded && f.stats.grazing == ref.stats.grazing &&
             f.stats.no_neighbourhood == ref.stats.no_neighbourhood &&
             f.stats.edge_candidates == ref.stats.edge_candidates &&
             f.stats.plane_candidates == ref.stats.plane_candidates;
    };
    // One workspace over frames of different sizes (it must not keep state that matters).
    FeatureWorkspace ws;
    PreprocessedFrame half = pre;
    half.points.resize(pre.points.size() / 2);
    half.slot.resize(pre.slot.size() / 2);
    CHECK(same(extractFeatures(pre, cfg, &ws)));
    (void)extractFeatures(half, cfg, &ws);
    CHECK(same(extractFeatures(pre, cfg, &ws)));
    // The pools split only independent per-point work (and the per-cell sorts).
    CHECK(same(extractFeatures(pre, cfg, &ws, &pool2)));
    CHECK(same(extractFeatures(pre, cfg, &ws, &pool3)));
    // Busy with a job that waits until the pass is over, pool2's only worker takes no piece.
    std::atomic<bool> pass_done{false};
    std::future<void> job = pool2.submit([&] {
      while (!pass_done) std::this_thread::yield();
    });
    CHECK(same(extractFeatures(pre, cfg, &ws, &pool2)));
    pass_done = true;
    job.get();
    // The per-laser sequence comes from the point times: reversing the input order (so that
    // every laser needs the in-laser sort) changes nothing.
    PreprocessedFrame reversed = pre;
    std::reverse(reversed.points.begin(), reversed.points.end());
    CHECK(same(extractFeatures(reversed, cfg)));
  }
  // The spatial method's k-NN neighbourhoods on the pool, too.
  FeatureConfig spatial = lt::featureConfig();
  spatial.method = FeatureMethod::kSpatial;
  const FeatureSet ref = extractFeatures(pre, spatial);
  REQUIRE(ref.planes_l.size() > 100);
  FeatureWorkspace ws;
  const FeatureSet pooled = extractFeatures(pre, spatial, &ws, &pool2);
  CHECK(pooled.edges_l == ref.edges_l);
  CHECK(pooled.planes_l == ref.planes_l);
  CHECK(pooled.stats.no_neighbourhood == ref.stats.no_neighbourhood);
  CHECK(pooled.stats.edge_candidates == ref.stats.edge_candidates);
}

TEST_CASE("a field of view reaching behind the sensor (x <= 0) gives the same features, turned", "[lidar][features]") {
  // The FoV cells are found from tangent ratios when every point is ahead (x > 0), from the angles
  // themselves otherwise. Turning the box-room scan by +90 deg about z (exact in float: (x, y) ->
  // (-y, x)) puts half of it behind; ranges, beam angles and elevations are unchanged and the
  // azimuths shift by 90 deg, so the cells, and hence the features turned back, must be the same.
  const PreprocessedFrame ahead = scanOf(lt::boxRoom(), 0.02);
  PreprocessedFrame turned = ahead;
  std::size_t behind = 0;
  for (auto& p : turned.points) {
    const float x = p.x, y = p.y;
    p.x = -y;
    p.y = x;
    behind += !(p.x > 0.f);
  }
  REQUIRE(behind > turned.points.size() / 4);
  const FeatureConfig cfg = lt::featureConfig();
  const FeatureSet a = extractFeatures(ahead, cfg);
  const FeatureSet t = extractFeatures(turned, cfg);
  REQUIRE(a.planes_l.size() > 100);
  REQUIRE(a.edges_l.size() > 10);
  REQUIRE(t.planes_l.size() == a.planes_l.size());
  REQUIRE(t.edges_l.size() == a.edges_l.size());
  auto back = [](const Eigen::Vector3f& p) { return Eigen::Vector3f(p.y(), -p.x(), p.z()); };
  // The voxel centroids are sums in the same order: equal to float rounding of the turned sums.
  for (std::size_t i = 0; i < a.planes_l.size(); ++i) CHECK((back(t.planes_l[i]) - a.planes_l[i]).norm() < 1e-5f);
  for (std::size_t i = 0; i < a.edges_l.size(); ++i) CHECK((back(t.edges_l[i]) - a.edges_l[i]).norm() < 1e-5f);
}
