// Registration on synthetic scenes with known answers: scan-to-scan and scan-to-map recover a
// known transform; the information matrix shows the degenerate direction of a corridor;
// registration without overlap fails with a message instead of returning the guess as a result.
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>

#include "raillomer/graph/errors.h"
#include "raillomer/lidar/registration.h"
#include "raillomer_catch.h"

using namespace raillomer::lidar;

namespace {

// Range noise of the synthetic points, 1 sigma per axis, m (a typical spinning LiDAR's 2 cm).
constexpr double kNoiseM = 0.02;

struct Scene {
  // Surfaces as sample generators in W.
  struct Plane {
    Eigen::Vector3d origin, a, b;  // points origin + s a + t b, s, t in [0, 1]
  };
  struct Line {
    Eigen::Vector3d from, to;
  };
  std::vector<Plane> planes;
  std::vector<Line> lines;
};

// A street-like scene: ground, two facades, an end wall, a slanted roof-like plane; poles and
// the wall/ground corner lines as edges.
Scene streetScene() {
  Scene s;
  s.planes.push_back({{-30, -12, -1.8}, {60, 0, 0}, {0, 24, 0}});   // ground
  s.planes.push_back({{-30, -8, -1.8}, {60, 0, 0}, {0, 0, 8}});     // facade y = -8
  s.planes.push_back({{-30, 9, -1.8}, {60, 0, 0}, {0, 0, 7}});      // facade y = 9
  s.planes.push_back({{25, -8, -1.8}, {0, 17, 0}, {0, 0, 6}});      // end wall x = 25
  s.planes.push_back({{-10, 4, 2.0}, {8, 0, 0}, {0, 3, 2}});         // slanted awning
  for (double x : {-12.0, -3.0, 6.0, 14.0}) s.lines.push_back({{x, 6.5, -1.8}, {x, 6.5, 4.0}});    // poles
  for (double x : {-7.0, 10.0}) s.lines.push_back({{x, -6.0, -1.8}, {x, -6.0, 3.5}});
  s.lines.push_back({{-30, -8, -1.8}, {25, -8, -1.8}});  // facade/ground corners
  s.lines.push_back({{-30, 9, -1.8}, {25, 9, -1.8}});
  s.lines.push_back({{-30, -8, 6.2}, {25, -8, 6.2}});    // roof line
  return s;
}

// A corridor: ground and two side walls, all parallel to x, nothing that fixes x.
Scene corridorScene() {
  Scene s;
  s.planes.push_back({{-60, -3, -1.8}, {120, 0, 0}, {0, 6, 0}});
  s.planes.push_back({{-60, -3, -1.8}, {120, 0, 0}, {0, 0, 5}});
  s.planes.push_back({{-60, 3, -1.8}, {120, 0, 0}, {0, 0, 5}});
  return s;
}

struct Features {
  std::vector<Eigen::Vector3d> edges, planes;
};

// Independent random samples of the scene's surfaces seen from T_w_l (points within
// max_range_m), returned in L with noise. Two calls give different points of the same
// surfaces, as two real scans do. Densities per m^2 of plane and per m of line.
Features sampleScan(const Scene& scene, const Eigen::Isometry3d& T_w_l, std::mt19937& rng, double plane_density_m2,
                    double line_density_m, double max_range_m) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, kNoiseM);
  const Eigen::Isometry3d T_l_w = T_w_l.inverse();
  Features f;
  auto keep = [&](const Eigen::Vector3d& p_w, std::vector<Eigen::Vector3d>& out) {
    if ((p_w - T_w_l.translation()).norm() > max_range_m) return;
    out.push_back(T_l_w * p_w + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  };
  for (const auto& pl : scene.planes) {
    const int n = static_cast<int>(plane_density_m2 * pl.a.cross(pl.b).norm());
    for (int i = 0; i < n; ++i) keep(pl.origin + u(rng) * pl.a + u(rng) * pl.b, f.planes);
  }
  for (const auto& ln : scene.lines) {
    const int n = static_cast<int>(line_density_m * (ln.to - ln.from).norm());
    for (int i = 0; i < n; ++i) keep(ln.from + u(rng) * (ln.to - ln.from), f.edges);
  }
  return f;
}

constexpr double kMapDensityM2 = 6.0, kMapLineDensityM = 10.0;
constexpr double kScanDensityM2 = 1.0, kScanLineDensityM = 2.0;

Eigen::Isometry3d pose(double x, double y, double z, double roll_deg, double pitch_deg, double yaw_deg) {
  const double d = M_PI / 180.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * d, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch_deg * d, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll_deg * d, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

std::vector<Eigen::Vector3d> transformed(const std::vector<Eigen::Vector3d>& pts, const Eigen::Isometry3d& T) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.push_back(T * p);
  return out;
}

struct PoseError {
  double translation_m, rotation_deg;
};
PoseError poseError(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth) {
  const Eigen::Isometry3d d = truth.inverse() * estimate;
  return {d.translation().norm(), Eigen::AngleAxisd(d.rotation()).angle() * 180.0 / M_PI};
}

}  // namespace

// Tolerances of the synthetic recoveries: 2 cm and 0.05 deg. About 2500 correspondences with
// 2 cm noise leave a statistical error whose 1-sigma, from the information matrix with the
// factors' 5 cm sigma (an over-estimate of the ~3 cm residual RMS), is <= 4 mm in translation
// and 0.005 deg in rotation (printed by the scan-to-scan case). The bounds are >= 5 sigma and
// 40 x below the initial errors (0.8 m, 2 deg), so a registration that stops early or
// settles on wrong associations fails them.
constexpr double kTolTranslationM = 0.02;
constexpr double kTolRotationDeg = 0.05;

TEST_CASE("scan-to-scan registration recovers a known transform of a synthetic street", "[lidar]") {
  std::mt19937 rng(21);
  const Scene scene = streetScene();
  const Eigen::Isometry3d T_w_target = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d T_w_source = pose(0.8, 0.15, 0.05, 0.3, -0.5, 2.0);
  // Map points denser than the scan's: 6 per m^2 (a map voxelized at ~0.4 m) and 10 per m of
  // edge; the scan's features sparser (1 per m^2, 2 per m), as feature extraction keeps few.
  const Features target = sampleScan(scene, T_w_target, rng, kMapDensityM2, kMapLineDensityM, 40.0);
  const Features source = sampleScan(scene, T_w_source, rng, kScanDensityM2, kScanLineDensityM, 40.0);
  const Eigen::Isometry3d T_target_source = T_w_target.inverse() * T_w_source;

  const RegistrationConfig cfg;
  const RegistrationResult r = registerScanToScan(target.edges, target.planes, source.edges, source.planes,
                                                  Eigen::Isometry3d::Identity(), cfg);
  const PoseError e = poseError(r.T_w_b, T_target_source);
  const Eigen::Matrix<double, 6, 6> cov = r.information.inverse();
  INFO("message: " << r.message);
  WARN("scan-to-scan synthetic: error " << e.translation_m * 100 << " cm, " << e.rotation_deg << " deg; outer " << r.outer_iterations
                << " solver " << r.solver_iterations << "; edges " << r.num_edges << " planes " << r.num_planes
                << "; plane residual rms " << r.plane_residuals.rms_m << " m, edge rms " << r.edge_residuals.rms_m
                << " m; 1-sigma x " << std::sqrt(cov(0, 0)) << " m, yaw " << std::sqrt(cov(5, 5)) * 180 / M_PI
                << " deg; " << r.last_stats.summary());
  REQUIRE(r.ok);
  REQUIRE(r.converged);
  REQUIRE(e.translation_m < kTolTranslationM);
  REQUIRE(e.rotation_deg < kTolRotationDeg);
  // Edges and planes both contribute.
  REQUIRE(r.num_edges > 50);
  REQUIRE(r.num_planes > 1000);
  // Nearly every plane query of this clean scene is accepted (the rest lie at plane junctions).
  REQUIRE(r.num_planes > 0.9 * r.last_stats.plane_queries);
  // At the solution the residuals are at the noise level: plane RMS ~ the 2 cm point noise
  // (plus the map fit's error), far below the 0.1 m robust scale. Bound 2 x the noise.
  REQUIRE(r.plane_residuals.rms_m < 2.0 * kNoiseM);
  REQUIRE(r.final_cost < r.initial_cost);
  // The information matrix is symmetric and positive definite for a scene that constrains
  // every direction.
  REQUIRE((r.information - r.information.transpose()).norm() <= 1e-9 * r.information.norm());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(r.information);
  REQUIRE(es.eigenvalues().minCoeff() > 0.0);
}

TEST_CASE("scan-to-map registration against a window of keyframes recovers the next pose", "[lidar]") {
  std::mt19937 rng(33);
  const Scene scene = streetScene();
  LocalMapConfig map_cfg;
  map_cfg.max_keyframes = 3;
  LocalMap map(map_cfg);
  // Keyframes at 0.8 m spacing with small rotations, their features put into W at their true
  // poses (as an estimator would, with its estimates).
  for (int k = 0; k < 4; ++k) {
    const Eigen::Isometry3d T_w_l = pose(0.8 * k, 0.05 * k, 0.0, 0.1 * k, -0.1 * k, 0.5 * k);
    const Features f = sampleScan(scene, T_w_l, rng, kMapDensityM2 / 3, kMapLineDensityM / 3, 40.0);
    map.insertKeyframe(static_cast<std::uint64_t>(k), transformed(f.edges, T_w_l), transformed(f.planes, T_w_l));
  }
  REQUIRE(map.keyframeIds() == std::vector<std::uint64_t>{1, 2, 3});
  // The new scan at k = 4 with an extrinsic (B != L): the estimated block is T_w_b.
  const Eigen::Isometry3d T_b_l = pose(0.3, 0.0, 1.2, 0.0, 2.0, 0.0);
  const Eigen::Isometry3d T_w_l4 = pose(3.2, 0.2, 0.02, 0.4, -0.4, 2.0);
  const Eigen::Isometry3d T_w_b4 = T_w_l4 * T_b_l.inverse();
  const Features scan = sampleScan(scene, T_w_l4, rng, kScanDensityM2, kScanLineDensityM, 40.0);
  // Guess: constant velocity from the previous keyframes, wrong by ~0.3 m and 1 deg.
  const Eigen::Isometry3d guess = pose(2.95, 0.1, 0.0, 0.3, -0.3, 1.0) * T_b_l.inverse();
  const RegistrationResult r = registerScanToMap(map, scan.edges, scan.planes, guess, T_b_l, RegistrationConfig());
  const PoseError e = poseError(r.T_w_b, T_w_b4);
  WARN("scan-to-map synthetic: error " << e.translation_m * 100 << " cm, " << e.rotation_deg << " deg; outer "
                << r.outer_iterations << "; edges " << r.num_edges << " planes " << r.num_planes << "; " << r.message);
  REQUIRE(r.ok);
  REQUIRE(e.translation_m < kTolTranslationM);
  REQUIRE(e.rotation_deg < kTolRotationDeg);
}

TEST_CASE("the registration information matrix exposes the free direction of a corridor", "[lidar]") {
  std::mt19937 rng(44);
  const Scene scene = corridorScene();
  const Eigen::Isometry3d T_w_source = pose(0.5, 0.1, 0.0, 0.0, 0.0, 1.0);
  const Features target = sampleScan(scene, Eigen::Isometry3d::Identity(), rng, kMapDensityM2, 0.0, 40.0);
  const Features source = sampleScan(scene, T_w_source, rng, kScanDensityM2, 0.0, 40.0);
  const RegistrationResult r =
      registerScanToScan(target.edges, target.planes, source.edges, source.planes, Eigen::Isometry3d::Identity(),
                         RegistrationConfig());
  REQUIRE(r.ok);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(r.information);
  const Eigen::Matrix<double, 6, 1> v_min = es.eigenvectors().col(0);
  WARN("corridor information eigenvalues " << es.eigenvalues().transpose() << "; weakest direction " << v_min.transpose());
  // Planes parallel to x say nothing about x: the weakest direction is translation along x
  // (the tangent's first coordinate, the pose translation is perturbed in W) ...
  REQUIRE(std::abs(v_min(0)) > 0.999);
  // ... with an information far below the others. It is not zero: the map's 5-point normals
  // tilt by ~3 deg (test_correspondence.cc), so each plane factor leaks n_x^2 ~ (0.05)^2 =
  // 2.5e-3 of its weight into x, against ~1/3 for y and z: a ratio of ~1e-2. Bound 0.1.
  REQUIRE(es.eigenvalues()(0) < 0.1 * es.eigenvalues()(1));
  // The well-constrained directions are recovered: y, z and the rotations (the x error is
  // free, and not tested).
  const Eigen::Isometry3d d = T_w_source.inverse() * r.T_w_b;
  REQUIRE(std::abs((r.T_w_b.translation() - T_w_source.translation()).y()) < kTolTranslationM);
  REQUIRE(std::abs((r.T_w_b.translation() - T_w_source.translation()).z()) < kTolTranslationM);
  REQUIRE(Eigen::AngleAxisd(d.rotation()).angle() * 180.0 / M_PI < kTolRotationDeg);
}

TEST_CASE("registration without overlap fails with a message naming the correspondence count", "[lidar]") {
  std::mt19937 rng(55);
  const Scene scene = streetScene();
  const Features target = sampleScan(scene, Eigen::Isometry3d::Identity(), rng, kMapDensityM2, kMapLineDensityM, 40.0);
  const Features source = sampleScan(scene, Eigen::Isometry3d::Identity(), rng, kScanDensityM2, kScanLineDensityM, 40.0);
  // A guess 100 m away: no map point within 1 m of any scan point.
  const RegistrationResult r = registerScanToScan(target.edges, target.planes, source.edges, source.planes,
                                                  pose(100, 0, 0, 0, 0, 0), RegistrationConfig());
  REQUIRE_FALSE(r.ok);
  REQUIRE_THAT(r.message, Catch::Contains("fewer than min_correspondences"));
  REQUIRE(r.T_w_b.translation().x() == Approx(100.0));
  RegistrationConfig bad;
  bad.max_outer_iterations = 0;
  REQUIRE_THROWS_AS(registerScanToScan(target.edges, target.planes, source.edges, source.planes,
                                       Eigen::Isometry3d::Identity(), bad),
                    raillomer::ConfigError);
}

TEST_CASE("the dense Levenberg-Marquardt and the Ceres solver give the same registration", "[lidar]") {
  std::mt19937 rng(35);
  const Scene scene = streetScene();
  LocalMap map;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d T_w_l = pose(0.8 * k, 0.05 * k, 0.0, 0.1 * k, -0.1 * k, 0.5 * k);
    const Features f = sampleScan(scene, T_w_l, rng, kMapDensityM2 / 3, kMapLineDensityM / 3, 40.0);
    map.insertKeyframe(static_cast<std::uint64_t>(k), transformed(f.edges, T_w_l), transformed(f.planes, T_w_l));
  }
  const Eigen::Isometry3d T_w_l3 = pose(2.4, 0.15, 0.01, 0.3, -0.3, 1.5);
  const Features scan = sampleScan(scene, T_w_l3, rng, kScanDensityM2, kScanLineDensityM, 40.0);
  const Eigen::Isometry3d guess = pose(2.2, 0.1, 0.0, 0.2, -0.2, 1.0);
  RegistrationConfig lm_cfg, ceres_cfg;
  lm_cfg.solver = "dense_lm";
  ceres_cfg.solver = "ceres";
  const RegistrationResult lm = registerScanToMap(map, scan.edges, scan.planes, guess, Eigen::Isometry3d::Identity(), lm_cfg);
  const RegistrationResult cs =
      registerScanToMap(map, scan.edges, scan.planes, guess, Eigen::Isometry3d::Identity(), ceres_cfg);
  REQUIRE(lm.ok);
  REQUIRE(cs.ok);
  REQUIRE(lm.converged);
  REQUIRE(cs.converged);
  CHECK(poseError(lm.T_w_b, T_w_l3).translation_m < kTolTranslationM);
  CHECK(poseError(lm.T_w_b, T_w_l3).rotation_deg < kTolRotationDeg);
  // Same cost, same correspondences, same trust-region rules and stopping tests: the two differ
  // only by the rounding of sums in another order (1e-6 m / 1e-6 deg: far below any outer
  // update, 1e4 x below the error budget).
  const PoseError d = poseError(lm.T_w_b, cs.T_w_b);
  CHECK(d.translation_m < 1e-6);
  CHECK(d.rotation_deg < 1e-6);
  CHECK(lm.outer_iterations == cs.outer_iterations);
  CHECK(lm.solver_iterations == cs.solver_iterations);
  // The same information matrix within the pose difference's effect (1 %).
  CHECK((lm.information - cs.information).norm() < 0.01 * cs.information.norm());
  RegistrationConfig bad;
  bad.solver = "gauss";
  CHECK_THROWS_AS(registerScanToMap(map, scan.edges, scan.planes, guess, Eigen::Isometry3d::Identity(), bad),
                  raillomer::ConfigError);
}

TEST_CASE("a line map term (rail heads) fixes the lateral position and yaw that ground and an end wall leave free",
          "[lidar]") {
  std::mt19937 rng(66);
  // Main map: flat ground and a 2 m wide end wall (x, z, roll, pitch; the wall's lever arm
  // gives yaw only a weak hold); nothing fixes y. The rails: two lines 1.5 m apart along x at
  // rail height, in a map of their own.
  Scene ground;
  ground.planes.push_back({{-5, -10, -1.8}, {40, 0, 0}, {0, 20, 0}});
  ground.planes.push_back({{30, -1, -1.8}, {0, 2, 0}, {0, 0, 3}});
  Scene rails;
  rails.lines.push_back({{-5, -0.75, -1.62}, {30, -0.75, -1.62}});
  rails.lines.push_back({{-5, 0.75, -1.62}, {30, 0.75, -1.62}});
  LocalMap map, rail_map;
  const Eigen::Isometry3d T_w_l0 = Eigen::Isometry3d::Identity();
  const Features g0 = sampleScan(ground, T_w_l0, rng, kMapDensityM2, 0.0, 40.0);
  const Features r0 = sampleScan(rails, T_w_l0, rng, 0.0, kMapLineDensityM, 40.0);
  map.insertKeyframe(0, g0.edges, g0.planes);
  rail_map.insertKeyframe(0, r0.edges, {});
  const Eigen::Isometry3d T_w_l1 = pose(2.0, 0.05, 0.0, 0.0, 0.0, 0.5);
  const Features g1 = sampleScan(ground, T_w_l1, rng, kScanDensityM2, 0.0, 40.0);
  const Features r1 = sampleScan(rails, T_w_l1, rng, 0.0, kScanLineDensityM, 40.0);
  // The guess is 0.3 m off sideways and 1 deg off in yaw.
  const Eigen::Isometry3d guess = pose(2.0, 0.35, 0.0, 0.0, 0.0, 1.5);
  const Eigen::Isometry3d T_b_l = Eigen::Isometry3d::Identity();
  RegistrationConfig cfg;
  cfg.max_outer_iterations = 10;

  const RegistrationResult without = registerScanToMap(map, g1.edges, g1.planes, guess, T_b_l, cfg);
  REQUIRE(without.ok);
  REQUIRE(without.num_lines == 0);
  // Without the rails y stays where the guess put it (the information has no y row to move it).
  REQUIRE(std::abs(without.T_w_b.translation().y() - T_w_l1.translation().y()) > 0.2);

  const LineMapTerm term{&rail_map, &r1.edges, nullptr};
  const RegistrationResult with = registerScanToMap(map, g1.edges, g1.planes, guess, T_b_l, cfg, nullptr, &term);
  const PoseError e = poseError(with.T_w_b, T_w_l1);
  WARN("line map term: error " << e.translation_m * 100 << " cm, " << e.rotation_deg << " deg; lines " << with.num_lines
                               << " of " << r1.edges.size() << ", planes " << with.num_planes);
  REQUIRE(with.ok);
  // Rail points 1 m+ apart along each rail are matched nearly all (the 5 nearest map points of
  // one clean line pass every shape test); their count is reported apart from the edges.
  REQUIRE(with.num_lines > 0.9 * static_cast<double>(r1.edges.size()));
  REQUIRE(with.num_edges == 0);
  REQUIRE(e.translation_m < kTolTranslationM);
  REQUIRE(e.rotation_deg < kTolRotationDeg);
  // The information now holds y.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(with.information);
  REQUIRE(es.eigenvalues().minCoeff() > 0.0);

  const LineMapTerm incomplete{&rail_map, nullptr, nullptr};
  REQUIRE_THROWS_AS(registerScanToMap(map, g1.edges, g1.planes, guess, T_b_l, cfg, nullptr, &incomplete),
                    std::invalid_argument);
}
