// Rail extractor on synthetic frames (synthetic_track.h): plane accuracy against the known track
// plane, gauge, and refusal of bad planes (missing rail, platform edge, clutter, turnouts).

#include <cmath>
#include <cstdio>
#include <random>

#include "raillomer/rail/rail_extractor.h"
#include "synthetic_track.h"
#include "raillomer_catch.h"

namespace rr = raillomer::rail;
using rr::test::Box;
using rr::test::SyntheticTrackConfig;

namespace {

constexpr double kDeg = M_PI / 180.0;

// Extractor configured with the NOMINAL mounting of `nominal` (its LiDAR pose in the track frame).
rr::RailExtractorConfig configFor(const SyntheticTrackConfig& nominal) {
  rr::RailExtractorConfig c;
  c.T_track_l = rr::test::lidarPose(nominal);
  return c;
}

struct PlaneError {
  double angle_rad = 0.0;
  double offset_m = 0.0;
};

PlaneError planeError(const rr::RailDetection& det, const SyntheticTrackConfig& truth) {
  Eigen::Vector3d n;
  double d = 0.0;
  rr::test::truePlane(truth, &n, &d);
  PlaneError e;
  e.angle_rad = std::atan2(det.n_l.cross(n).norm(), det.n_l.dot(n));
  e.offset_m = std::abs(det.d_l - d);
  return e;
}

// Accuracy expected of a found plane on these frames. Per point the head-top height noise is
// ~9 mm (measured plane rms: 2 cm range noise at 10-20 deg incidence gives ~5 mm, 0.05 deg angular
// noise at ~8 m gives ~7 mm); a 0.1 s frame holds ~50 head points per rail over ~7 m, so the tilt
// about the track axis has sigma ~0.009 / (0.75 sqrt(100)) = 1.2 mrad and the LiDAR-height offset
// (lever arm ~9 m times the along-track tilt, plus the mean) ~3-4 mm. 5 mrad and 1.2 cm: >= 3.5 sigma.
constexpr double kMaxAngleErrorRad = 0.005;
constexpr double kMaxOffsetErrorM = 0.012;
// A "bad plane" is one returned as found but off by more than this (what the validity tests must
// prevent): beyond 5 statistical sigma of the fit and 3x / 2.5x the factor's floor sigmas.
constexpr double kBadAngleRad = 0.006;
constexpr double kBadOffsetM = 0.025;

void print(const char* what, const rr::RailDetection& det, const PlaneError& e) {
  std::printf("[rail] %-28s %-15s angle err %.2f mrad, offset err %.1f mm, gauge %.3f m, inliers L %zu R %zu, "
              "rms %.1f mm, seed %.1f m, sigma %.2f mrad / %.1f mm %s\n",
              what, rr::railStatusName(det.status), e.angle_rad * 1e3, e.offset_m * 1e3, det.gauge_m, det.left.inliers,
              det.right.inliers, det.plane_rms_m * 1e3, det.seed_start_m, det.sigma_angle_rad * 1e3,
              det.sigma_offset_m * 1e3, det.detail.c_str());
}

}  // namespace

TEST_CASE("rail plane on a straight track matches the true plane and the gauge", "[rail]") {
  SyntheticTrackConfig sc;
  const rr::RailExtractor ex(configFor(sc));
  int found = 0;
  const int frames = 10;
  for (int f = 0; f < frames; ++f) {
    sc.seed = 100 + static_cast<std::uint64_t>(f);
    const auto det = ex.extract(rr::test::syntheticFrame(sc));
    const PlaneError e = planeError(det, sc);
    print("straight", det, e);
    if (!det.found()) continue;
    ++found;
    CHECK(e.angle_rad < kMaxAngleErrorRad);
    CHECK(e.offset_m < kMaxOffsetErrorM);
    // Head-centre lines 1.5 m apart. A head point's lateral spread is the 73 mm head (sigma 21 mm)
    // plus ~1 cm noise: with ~50 points per rail each centre line is within ~3.3 mm (1-sigma), the
    // gauge within ~4.6 mm; 2 cm is > 4 sigma.
    CHECK(det.gauge_m == Approx(sc.rail_head_distance_m).margin(0.02));
    CHECK(det.line_angle_rad < 0.005);
    // The suggested sigmas cover the actual error (they include the model floors).
    CHECK(e.angle_rad < 3.0 * det.sigma_angle_rad);
    CHECK(e.offset_m < 3.0 * det.sigma_offset_m);
    // Lines in L: the left rail is at +0.75 m in G, the direction along G's x.
    const Eigen::Isometry3d T_g_l = rr::test::lidarPose(sc);
    const Eigen::Vector3d left_g = T_g_l * det.left.point_l;
    const Eigen::Vector3d right_g = T_g_l * det.right.point_l;
    CHECK(left_g.y() == Approx(0.75).margin(0.01));
    CHECK(right_g.y() == Approx(-0.75).margin(0.01));
    CHECK(std::abs(left_g.z()) < 0.01);
    CHECK((T_g_l.linear() * det.left.direction_l).x() > 0.999);
  }
  // Clean straight track, every frame must give the plane.
  CHECK(found == frames);
}

TEST_CASE("rail plane is found when the true mounting differs from the nominal", "[rail]") {
  // Vehicle rolled 2 deg on its suspension / cant, pitched 1 deg more, 5 cm lower, 3 cm sideways:
  // all within the validity limits (2.9 deg tilt, 0.1 m height).
  SyntheticTrackConfig nominal;
  SyntheticTrackConfig truth = nominal;
  truth.lidar_roll_rad = 2.0 * kDeg;
  truth.lidar_pitch_down_rad += 1.0 * kDeg;
  truth.lidar_height_m -= 0.05;
  truth.lidar_lateral_m = 0.03;
  truth.seed = 7;
  const rr::RailExtractor ex(configFor(nominal));
  const auto det = ex.extract(rr::test::syntheticFrame(truth));
  const PlaneError e = planeError(det, truth);
  print("mounting offset", det, e);
  REQUIRE(det.found());
  CHECK(e.angle_rad < kMaxAngleErrorRad);
  CHECK(e.offset_m < kMaxOffsetErrorM);
  CHECK(det.tilt_rad == Approx(std::hypot(2.0, 1.0) * kDeg).margin(0.003));
}

TEST_CASE("rail plane on a canted curve of 300 m radius", "[rail]") {
  // 120 mm cant on 1.5 m: roll 4.6 deg of the track; the vehicle rolls with it, so relative to the
  // vehicle the plane is level but the rails curve sideways ahead (x^2 / 2R: 0.27 m at 12.7 m).
  for (double radius : {300.0, -300.0, 600.0}) {
    SyntheticTrackConfig sc;
    sc.curve_radius_m = radius;
    sc.lidar_roll_rad = 0.5 * kDeg;  // residual carbody roll in the curve
    sc.seed = 21;
    SyntheticTrackConfig nominal;
    const rr::RailExtractor ex(configFor(nominal));
    const auto det = ex.extract(rr::test::syntheticFrame(sc));
    const PlaneError e = planeError(det, sc);
    print(radius > 0 ? "curve R=300 left / 600" : "curve R=300 right", det, e);
    REQUIRE(det.found());
    CHECK(e.angle_rad < kMaxAngleErrorRad);
    CHECK(e.offset_m < kMaxOffsetErrorM);
  }
}

TEST_CASE("rail plane with a level-mounted LiDAR starts the seed where the bed becomes visible", "[rail]") {
  // The simulator rig: LiDAR 1.7 m over the rails, level: the lower FoV edge (12.55 deg) meets the
  // rail plane at 1.7 / tan(12.55 deg) = 7.64 m.
  SyntheticTrackConfig sc;
  sc.lidar_height_m = 1.7;
  sc.lidar_pitch_down_rad = 0.0;
  sc.seed = 5;
  const rr::RailExtractor ex(configFor(sc));
  const auto det = ex.extract(rr::test::syntheticFrame(sc));
  const PlaneError e = planeError(det, sc);
  print("level LiDAR 1.7 m", det, e);
  REQUIRE(det.found());
  // First slice with candidates: within one slice (0.5 m) plus angular noise of the 7.64 m edge.
  CHECK(det.seed_start_m == Approx(7.64).margin(0.6));
  // Sparser and more grazing returns: twice the straight-track tolerances.
  CHECK(e.angle_rad < 2 * kMaxAngleErrorRad);
  CHECK(e.offset_m < 2 * kMaxOffsetErrorM);
}

TEST_CASE("rail extractor reports a missing rail instead of a plane", "[rail]") {
  SyntheticTrackConfig nominal;
  const rr::RailExtractor ex(configFor(nominal));
  SyntheticTrackConfig sc = nominal;
  sc.left_rail = false;
  auto det = ex.extract(rr::test::syntheticFrame(sc));
  print("left rail missing", det, planeError(det, sc));
  CHECK(det.status == rr::RailStatus::kNoLeftRail);
  CHECK_FALSE(det.valid_plane);
  sc.left_rail = true;
  sc.right_rail = false;
  det = ex.extract(rr::test::syntheticFrame(sc));
  print("right rail missing", det, planeError(det, sc));
  CHECK(det.status == rr::RailStatus::kNoRightRail);
  CHECK_FALSE(det.valid_plane);
}

TEST_CASE("rail extractor reports too few points when no track bed is in view", "[rail]") {
  SyntheticTrackConfig nominal;
  const rr::RailExtractor ex(configFor(nominal));
  CHECK(ex.extract(std::vector<raillomer::io::LidarPoint>{}).status == rr::RailStatus::kTooFewPoints);
  SyntheticTrackConfig sky = nominal;
  sky.lidar_pitch_down_rad = -30.0 * kDeg;  // looking up: only far ground, no bed in the region
  const auto det = ex.extract(rr::test::syntheticFrame(sky));
  CHECK(det.status == rr::RailStatus::kTooFewPoints);
  CHECK_FALSE(det.valid_plane);
}

TEST_CASE("rail plane is not disturbed by a platform beside the track", "[rail]") {
  // Platform 0.76 m above the rail top, edge 1.75 m from the centreline (outside the candidate
  // regions and the bed-level strip): the rails must still give the right plane.
  SyntheticTrackConfig sc;
  sc.boxes.push_back(Box{Eigen::Vector3d(-5, 1.75, -1.0), Eigen::Vector3d(60, 6.0, 0.76)});
  sc.seed = 31;
  const rr::RailExtractor ex(configFor(SyntheticTrackConfig{}));
  const auto det = ex.extract(rr::test::syntheticFrame(sc));
  const PlaneError e = planeError(det, sc);
  print("platform at 1.75 m", det, e);
  REQUIRE(det.found());
  CHECK(e.angle_rad < kMaxAngleErrorRad);
  CHECK(e.offset_m < kMaxOffsetErrorM);
}

TEST_CASE("rail extractor refuses a platform edge inside the candidate region", "[rail]") {
  // A platform edge 0.95 m from the centreline (over the left rail's candidate region, e.g. a
  // narrow-clearance maintenance walkway or a misplaced vehicle): the left region is obstructed.
  SyntheticTrackConfig sc;
  sc.boxes.push_back(Box{Eigen::Vector3d(-5, 0.95, -1.0), Eigen::Vector3d(60, 6.0, 0.76)});
  sc.left_rail = true;
  sc.seed = 32;
  const rr::RailExtractor ex(configFor(SyntheticTrackConfig{}));
  const auto det = ex.extract(rr::test::syntheticFrame(sc));
  print("platform edge at 0.95 m", det, planeError(det, sc));
  CHECK_FALSE(det.found());
  CHECK(det.status != rr::RailStatus::kTooFewPoints);
  // A low edge (0.1 m, a cable duct) at rail height next to the left rail: a second rail-like line.
  SyntheticTrackConfig duct;
  duct.boxes.push_back(Box{Eigen::Vector3d(-5, 0.3, -0.3), Eigen::Vector3d(60, 0.5, 0.0)});
  duct.left_rail = false;
  duct.seed = 33;
  const auto det2 = ex.extract(rr::test::syntheticFrame(duct));
  print("duct instead of left rail", det2, planeError(det2, duct));
  CHECK(det2.status == rr::RailStatus::kGaugeMismatch);
}

TEST_CASE("rail extractor never returns a bad plane in clutter", "[rail]") {
  // Random boxes (debris, equipment, people) in and beside the bed, many frames: a found plane
  // must be good; a frame may be refused. Seeds fixed.
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> ux(2.0, 20.0), uy(-2.0, 2.0), us(0.1, 1.0), uh(-0.15, 1.2);
  const rr::RailExtractor ex(configFor(SyntheticTrackConfig{}));
  int found = 0, bad = 0;
  const int frames = 30;
  for (int f = 0; f < frames; ++f) {
    SyntheticTrackConfig sc;
    sc.seed = 500 + static_cast<std::uint64_t>(f);
    const int n = 3 + f % 8;
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d lo(ux(rng), uy(rng), -0.3);
      const double s = us(rng);
      sc.boxes.push_back(Box{lo, lo + Eigen::Vector3d(s, s * 0.5, 0.3 + uh(rng))});
    }
    const auto det = ex.extract(rr::test::syntheticFrame(sc));
    const PlaneError e = planeError(det, sc);
    if (det.found()) {
      ++found;
      if (e.angle_rad > kBadAngleRad || e.offset_m > kBadOffsetM) {
        ++bad;
        print("BAD plane in clutter", det, e);
      }
    }
  }
  std::printf("[rail] clutter: %d of %d frames found, %d bad planes\n", found, frames, bad);
  CHECK(bad == 0);
  // Most frames still see both rails over part of the range: at least a third are found.
  CHECK(found >= frames / 3);
}

TEST_CASE("rail extractor at a turnout gives a good plane or refuses", "[rail]") {
  // Diverging rails (1:9) from a toe at several distances ahead: the diverging pair lies in the
  // same plane, so a found plane must be good; the lines must be the main rails when found.
  const rr::RailExtractor ex(configFor(SyntheticTrackConfig{}));
  int found = 0, refused = 0;
  for (double toe : {-10.0, 0.0, 3.0, 6.0, 9.0, 12.0}) {
    SyntheticTrackConfig sc;
    sc.turnout = true;
    sc.turnout_toe_m = toe;
    sc.seed = 600 + static_cast<std::uint64_t>(toe + 20);
    const auto det = ex.extract(rr::test::syntheticFrame(sc));
    const PlaneError e = planeError(det, sc);
    char what[64];
    std::snprintf(what, sizeof(what), "turnout toe at %.0f m", toe);
    print(what, det, e);
    if (det.found()) {
      ++found;
      CHECK(e.angle_rad < kBadAngleRad);
      CHECK(e.offset_m < kBadOffsetM);
      CHECK(det.gauge_m == Approx(1.5).margin(0.05));
    } else {
      ++refused;
      CHECK(det.status != rr::RailStatus::kTooFewPoints);
    }
  }
  std::printf("[rail] turnout: %d found, %d refused\n", found, refused);
  CHECK(found + refused == 6);
}

TEST_CASE("rail extractor is deterministic", "[rail]") {
  SyntheticTrackConfig sc;
  sc.seed = 77;
  const auto pts = rr::test::syntheticFrame(sc);
  const rr::RailExtractor ex(configFor(sc));
  const auto a = ex.extract(pts), b = ex.extract(pts);
  REQUIRE(a.found());
  CHECK(a.n_l == b.n_l);
  CHECK(a.d_l == b.d_l);
  CHECK(a.left.inliers == b.left.inliers);
  CHECK(a.right.inliers == b.right.inliers);
}

TEST_CASE("rail extractor config validation names the key", "[rail]") {
  rr::RailExtractorConfig c;
  c.T_track_l.translation() = Eigen::Vector3d(0, 0, 2.0);
  CHECK_NOTHROW(rr::RailExtractor(c));
  rr::RailExtractorConfig bad = c;
  bad.min_rail_height_m = 0.3;  // above max_rail_height_m
  CHECK_THROWS_WITH(rr::RailExtractor(bad), Catch::Contains("rail.min_rail_height_m"));
  bad = c;
  bad.T_track_l.translation().z() = -1.0;
  CHECK_THROWS_WITH(rr::RailExtractor(bad), Catch::Contains("rail.T_track_l"));
  bad = c;
  bad.max_line_length_m = 4.0;  // shorter than the 5 m seed area
  CHECK_THROWS_WITH(rr::RailExtractor(bad), Catch::Contains("rail.max_line_length_m"));
}

TEST_CASE("plane helpers: canonical form and transform", "[rail]") {
  Eigen::Vector3d n(0, 0, -2);
  double d = -4.0;
  rr::canonicalizePlane(&n, &d);
  CHECK(n.isApprox(Eigen::Vector3d(0, 0, 1)));
  CHECK(d == Approx(2.0));
  // Plane z = 0 in b; a is b shifted up by 1 (T_a_b translation (0,0,1)): plane z = 1 in a.
  Eigen::Isometry3d T_a_b = Eigen::Isometry3d::Identity();
  T_a_b.translation() = Eigen::Vector3d(0, 0, 1);
  Eigen::Vector3d n_a;
  double d_a = 0.0;
  rr::transformPlane(T_a_b, Eigen::Vector3d::UnitZ(), 0.0, &n_a, &d_a);
  CHECK(n_a.isApprox(Eigen::Vector3d::UnitZ()));
  CHECK(d_a == Approx(-1.0));  // z - 1 = 0
  std::vector<Eigen::Vector3d> pts = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  REQUIRE(rr::fitPlaneLeastSquares(pts, &n, &d));
  CHECK(std::abs(n.z()) == Approx(1.0));
  CHECK(d == Approx(1.0));  // canonical: n = -z, d = 1
  std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  CHECK_FALSE(rr::fitPlaneLeastSquares(line, &n, &d));
}
