// Tests of LidarDepthFactor (LiDAR z-depth of a visual point measured in a later camera frame
// j, against the anchor-frame inverse depth of VisualPointFactor).
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "raillomer/factors/depth_prior.h"
#include "raillomer/factors/lidar_depth.h"
#include "raillomer/factors/visual_point.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "vision_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::test::forwardCamera;
using raillomer::test::makePose;
using raillomer::test::randn3;
using raillomer::test::randomRotation;
using raillomer::test::uniform;

using raillomer::L;
using raillomer::X;
using raillomer::factors::DepthPriorFactor;
using raillomer::factors::LidarDepthFactor;

// A point anchored in camera a (bearing uv_a, z-depth 1/rho) and seen by camera j at p_cj
// (its z is the exact LiDAR depth d_j); built backwards so that it is in front of both cameras
// whatever the rotations.
struct Scene {
  Eigen::Isometry3d T_w_ba, T_w_bj, T_b_c;
  Eigen::Vector2d uv_a;
  double rho = 0.0;
  double d_j = 0.0;
};

Scene makeScene(std::mt19937_64& rng, double depth_a, const Eigen::Vector3d& p_cj, double max_angle) {
  Scene s;
  s.T_b_c = makePose(randomRotation(rng, max_angle), 0.5 * randn3(rng));
  s.T_w_ba = makePose(randomRotation(rng, max_angle), 20.0 * randn3(rng));
  s.uv_a = Eigen::Vector2d(uniform(rng, -0.7, 0.7), uniform(rng, -0.5, 0.5));
  s.rho = 1.0 / depth_a;
  const Eigen::Vector3d p_w = s.T_w_ba * s.T_b_c * (depth_a * Eigen::Vector3d(s.uv_a.x(), s.uv_a.y(), 1.0));
  const Eigen::Matrix3d R_w_cj = randomRotation(rng, max_angle);
  const Eigen::Isometry3d T_w_cj = makePose(R_w_cj, p_w - R_w_cj * p_cj);
  s.T_w_bj = T_w_cj * s.T_b_c.inverse();
  s.d_j = p_cj.z();
  return s;
}

Eigen::Vector3d randomPointInView(std::mt19937_64& rng, double z_min, double z_max) {
  const double z = uniform(rng, z_min, z_max);
  return Eigen::Vector3d(uniform(rng, -0.8, 0.8) * z, uniform(rng, -0.6, 0.6) * z, z);
}

std::vector<Eigen::VectorXd> basePoint(const Scene& s, bool with_extrinsic) {
  std::vector<Eigen::VectorXd> base{raillomer::poseToAmbient(s.T_w_ba), raillomer::poseToAmbient(s.T_w_bj),
                                    Eigen::VectorXd::Constant(1, s.rho)};
  if (with_extrinsic) base.push_back(raillomer::poseToAmbient(s.T_b_c));
  return base;
}

std::vector<const double*> ptrsOf(const std::vector<Eigen::VectorXd>& v) {
  std::vector<const double*> p;
  for (const auto& x : v) p.push_back(x.data());
  return p;
}

// Central differences with h = 1e-6 on a residual of order 1/z (1/m, z in 0.5..60 m): round-off
// ~1e-16 |r| / h ~ 1e-10 and truncation ~h^2 |r'''| ~ 1e-12 * 6/z^4 <= 1e-10, so abs 1e-8 with
// the default rel 1e-5 is safe, and still far below the smallest Jacobian entries here
// (dr/dp ~ 1/z^2 >= 2.8e-4 at 60 m), which a wrong formula misses by O(1) relative.
raillomer::JacobianCheckOptions checkOptions() {
  raillomer::JacobianCheckOptions o;
  o.abs_tol = 1e-8;
  return o;
}

// The residual computed independently, through Isometry3d transforms: 1/z_j - 1/d_j.
double residualByTransforms(const Scene& s, double rho, double d_j) {
  const Eigen::Vector3d p_w = s.T_w_ba * s.T_b_c * (Eigen::Vector3d(s.uv_a.x(), s.uv_a.y(), 1.0) / rho);
  const Eigen::Vector3d p_cj = (s.T_w_bj * s.T_b_c).inverse() * p_w;
  return 1.0 / p_cj.z() - 1.0 / d_j;
}

}  // namespace

TEST_CASE("lidar_depth: analytic Jacobians match central differences at 120+ random points", "[factors]") {
  std::mt19937_64 rng(20261214);
  int points = 0;
  for (int scene = 0; scene < 64; ++scene) {
    const double max_angle = scene % 2 == 0 ? 0.1 : M_PI;  // small and large rotations
    const Scene s = makeScene(rng, uniform(rng, 0.5, 60.0), randomPointInView(rng, 0.5, 60.0), max_angle);
    // A LiDAR depth 5 % off, so that the residual is not zero.
    const LidarDepthFactor f(X(0), X(1), L(0), s.uv_a, s.d_j * uniform(rng, 0.95, 1.05), s.T_b_c,
                             DepthPriorFactor::inverseDepthNoise(s.d_j, 0.05));
    // 0.01 m / rad and 5 % of rho keep the point well in front of camera j (see visual_point).
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, basePoint(s, false), {0.01, 0.01, 0.05 * s.rho}, 2,
                                                                3000 + scene, checkOptions());
    INFO("scene " << scene << " rho " << s.rho << " d_j " << s.d_j << "\n" << report.summary());
    REQUIRE(report.evaluated);
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 120);
}

TEST_CASE("lidar_depth: estimated-extrinsic variant has correct Jacobians for all four blocks", "[factors]") {
  std::mt19937_64 rng(1214);
  int points = 0;
  for (int scene = 0; scene < 50; ++scene) {
    const Scene s = makeScene(rng, uniform(rng, 0.5, 60.0), randomPointInView(rng, 0.5, 60.0), scene % 2 ? M_PI : 0.1);
    const LidarDepthFactor f(X(0), X(1), L(0), X(99), s.uv_a, s.d_j * 1.03, nullptr);
    REQUIRE(f.numBlocks() == 4);
    REQUIRE(f.estimatesExtrinsic());
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, basePoint(s, true), {0.01, 0.01, 0.05 * s.rho, 0.01},
                                                                2, 4000 + scene, checkOptions());
    INFO("scene " << scene << "\n" << report.summary());
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 100);
}

TEST_CASE("lidar_depth: Jacobians are right at rho = 0 and in the cheirality clamp", "[factors]") {
  std::mt19937_64 rng(77);
  for (int k = 0; k < 30; ++k) {
    const Scene s = makeScene(rng, uniform(rng, 1.0, 30.0), randomPointInView(rng, 1.0, 30.0), M_PI);
    const LidarDepthFactor f(X(0), X(1), L(0), s.uv_a, s.d_j, s.T_b_c, nullptr);
    // (a) a point at infinity, rho = 0: r = -1/d_j, still smooth.
    std::vector<Eigen::VectorXd> base = basePoint(s, false);
    base[2][0] = 0.0;
    auto report = raillomer::checkJacobians(f, ptrsOf(base), checkOptions());
    INFO("rho = 0, case " << k << "\n" << report.summary());
    REQUIRE(report.ok);
    double r = 0.0;
    REQUIRE(f.evaluate(ptrsOf(base).data(), &r, nullptr));
    REQUIRE(std::abs(r + 1.0 / s.d_j) < 1e-15 / s.d_j);  // rho * w is exactly 0
    // (b) camera j moved two anchor depths ahead along the anchor camera's axis: the point is
    // behind it (h_z < 0), the clamped branch. Residual finite, Jacobians still right.
    std::vector<Eigen::VectorXd> behind = basePoint(s, false);
    behind[1] = behind[0];
    behind[1].head<3>() += raillomer::ambientToPose(behind[0].data()).linear() * s.T_b_c.linear() *
                           Eigen::Vector3d(0.0, 0.0, 2.0 / s.rho);
    REQUIRE_FALSE(f.inFrontOfCamera(ptrsOf(behind).data()));
    REQUIRE(f.evaluate(ptrsOf(behind).data(), &r, nullptr));
    REQUIRE(std::isfinite(r));
    // Central differences in the clamp: the residual is ~1/(c |p_cj|) there (up to ~1e3 1/m),
    // so the default absolute tolerance (1e-6) is the right scale, with the default relative one.
    report = raillomer::checkJacobians(f, ptrsOf(behind), raillomer::JacobianCheckOptions{});
    INFO("clamped, case " << k << "\n" << report.summary());
    REQUIRE(report.ok);
  }
}

TEST_CASE("lidar_depth: exact LiDAR depth gives zero residual, and the residual is 1/z_j - 1/d_j", "[factors]") {
  std::mt19937_64 rng(5);
  int compared = 0;
  for (int k = 0; k < 50; ++k) {
    const Scene s = makeScene(rng, uniform(rng, 0.5, 200.0), randomPointInView(rng, 0.5, 200.0), M_PI);
    const LidarDepthFactor f(X(0), X(1), L(0), s.uv_a, s.d_j, s.T_b_c, nullptr);
    const auto base = basePoint(s, false);
    double r = 1.0;
    REQUIRE(f.evaluate(ptrsOf(base).data(), &r, nullptr));
    REQUIRE(f.inFrontOfCamera(ptrsOf(base).data()));
    // Coordinates ~1e2 m: round-off in the transform chain ~1e-16 * 1e2 / z^2 in 1/m; 1e-12 is
    // generous for z >= 0.5 m.
    REQUIRE(std::abs(r) < 1e-12);
    // Same with the extrinsic as a block.
    const LidarDepthFactor fe(X(0), X(1), L(0), X(9), s.uv_a, s.d_j, nullptr);
    REQUIRE(fe.evaluate(ptrsOf(basePoint(s, true)).data(), &r, nullptr));
    REQUIRE(std::abs(r) < 1e-12);
    // At a wrong rho and another LiDAR depth, against the residual computed with Isometry3d.
    std::vector<Eigen::VectorXd> off = basePoint(s, false);
    off[2][0] = s.rho * uniform(rng, 0.7, 1.3);
    const double d_other = s.d_j * uniform(rng, 0.8, 1.2);
    const LidarDepthFactor g(X(0), X(1), L(0), s.uv_a, d_other, s.T_b_c, nullptr);
    REQUIRE(g.evaluate(ptrsOf(off).data(), &r, nullptr));
    // A wrong rho moves the point along the anchor ray; with large rotations that can take it
    // behind camera j (the clamp, not 1/z_j): compare only where it stays in front.
    if (!g.inFrontOfCamera(ptrsOf(off).data())) continue;
    ++compared;
    const double expected = residualByTransforms(s, off[2][0], d_other);
    // Two routes through ~1e2 m coordinates: agreement to ~1e-14 relative of 1/z_j.
    REQUIRE(std::abs(r - expected) < 1e-11 * (1.0 + std::abs(expected)));
  }
  REQUIRE(compared >= 25);  // most scenes stay in front
}

TEST_CASE("lidar_depth: with frame j at the anchor pose it is the depth prior rho - 1/d", "[factors]") {
  std::mt19937_64 rng(6);
  for (int k = 0; k < 30; ++k) {
    Scene s = makeScene(rng, uniform(rng, 0.5, 100.0), randomPointInView(rng, 0.5, 100.0), M_PI);
    s.T_w_bj = s.T_w_ba;  // another key, the same value
    const double d = uniform(rng, 0.5, 100.0);
    const LidarDepthFactor f(X(0), X(1), L(0), s.uv_a, d, s.T_b_c, nullptr);
    const DepthPriorFactor prior(L(0), d, nullptr);
    std::vector<Eigen::VectorXd> base = basePoint(s, false);
    base[2][0] = uniform(rng, 0.01, 2.0);
    double r = 0.0, r_prior = 0.0, J_rho = 0.0, J_prior = 0.0;
    double J_a[6], J_j[6];
    double* jac[3] = {J_a, J_j, &J_rho};
    REQUIRE(f.evaluate(ptrsOf(base).data(), &r, jac));
    const double* rho_ptr[1] = {base[2].data()};
    double* jac_prior[1] = {&J_prior};
    REQUIRE(prior.evaluate(rho_ptr, &r_prior, jac_prior));
    // h = u_a up to the round-off of rotating by R and back (~1e-15 relative).
    REQUIRE(std::abs(r - r_prior) < 1e-12 * (1.0 + std::abs(r_prior)));
    REQUIRE(std::abs(J_rho - J_prior) < 1e-12);
  }
}

TEST_CASE("lidar_depth: same keys, bad depths and bad options are refused", "[factors]") {
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const Eigen::Vector2d uv(0.1, -0.2);
  REQUIRE_THROWS_AS(LidarDepthFactor(X(0), X(0), L(0), uv, 10.0, I, nullptr), std::invalid_argument);
  REQUIRE_THROWS_AS(LidarDepthFactor(X(0), X(1), X(1), uv, 10.0, I, nullptr), std::invalid_argument);
  REQUIRE_THROWS_AS(LidarDepthFactor(X(0), X(1), L(0), X(0), uv, 10.0, nullptr), std::invalid_argument);
  for (const double d : {0.0, -2.0, static_cast<double>(INFINITY), static_cast<double>(NAN)})
    REQUIRE_THROWS_AS(LidarDepthFactor(X(0), X(1), L(0), uv, d, I, nullptr), std::invalid_argument);
  REQUIRE_THROWS_AS(LidarDepthFactor(X(0), X(1), L(0), Eigen::Vector2d(NAN, 0.0), 10.0, I, nullptr),
                    std::invalid_argument);
  raillomer::factors::LidarDepthOptions bad;
  bad.min_cos_off_axis = 0.0;
  REQUIRE_THROWS_AS(LidarDepthFactor(X(0), X(1), L(0), uv, 10.0, I, nullptr, nullptr, bad), std::invalid_argument);
  REQUIRE_NOTHROW(LidarDepthFactor(X(0), X(1), L(0), uv, 10.0, I, nullptr));
}

TEST_CASE("lidar_depth: LiDAR depths seen only in later frames fix the monocular scale in a small solve",
          "[factors]") {
  // Three keyframes, keyframe 0 fixed; 30 points anchored in keyframe 0 and observed in 1 and 2.
  // Each point's LiDAR depth is known only in keyframe 1 or 2 (never in the anchor), as with a
  // non-repetitive scan pattern. Vision alone leaves the scale free; the depth factors fix it.
  std::mt19937_64 rng(34);
  Eigen::Isometry3d T_b_c = makePose(forwardCamera(0.05), Eigen::Vector3d(1.5, 0.0, 2.0));
  std::vector<Eigen::Isometry3d> T_w_b(3, Eigen::Isometry3d::Identity());
  for (int i = 0; i < 3; ++i) {
    T_w_b[i].linear() = raillomer::so3::exp<double>(Eigen::Vector3d(0.0, 0.0, 0.02 * i));
    T_w_b[i].translation() = Eigen::Vector3d(2.5 * i, 0.05 * i * i, 0.0);
  }
  raillomer::Values values;
  raillomer::FactorGraph graph;
  for (int i = 0; i < 3; ++i) values.insertPose(X(i), T_w_b[i]);
  values.setConstant(X(0), true);
  std::vector<double> rho_true;
  for (int p = 0; p < 30; ++p) {
    const double z = uniform(rng, 5.0, 40.0);
    const Eigen::Vector3d p_c0(uniform(rng, -0.7, 0.7) * z, uniform(rng, -0.5, 0.5) * z, z);
    const Eigen::Vector3d p_w = T_w_b[0] * T_b_c * p_c0;
    rho_true.push_back(1.0 / z);
    values.insertVector(L(p), Eigen::VectorXd::Constant(1, rho_true.back() * 1.5));  // 50 % too close
    for (int j = 1; j < 3; ++j) {
      const Eigen::Vector3d p_cj = (T_w_b[j] * T_b_c).inverse() * p_w;
      graph.add(std::make_shared<raillomer::factors::VisualPointFactor>(
          X(0), X(j), L(p), p_c0.head<2>() / z, p_cj.head<2>() / p_cj.z(), T_b_c,
          raillomer::NoiseModel::isotropic(2, 1e-3)));
    }
    const int j = 1 + p % 2;
    const double d_j = ((T_w_b[j] * T_b_c).inverse() * p_w).z();
    graph.add(std::make_shared<LidarDepthFactor>(X(0), X(j), L(p), p_c0.head<2>() / z, d_j, T_b_c,
                                                 DepthPriorFactor::inverseDepthNoise(d_j, 0.05)));
  }
  // Baselines 30 % too short (a scale error) and a small rotation error.
  for (int j = 1; j < 3; ++j) {
    Eigen::Isometry3d T = T_w_b[j];
    T.translation() *= 0.7;
    T.linear() = T.linear() * raillomer::so3::exp<double>(Eigen::Vector3d(0.01, -0.01, 0.02));
    values.update(X(j), raillomer::poseToAmbient(T));
  }
  REQUIRE(graph.cost(values) > 1.0);
  raillomer::SolverOptions opts;
  opts.max_iterations = 50;
  opts.max_time_s = 10.0;
  opts.function_tolerance = 1e-16;
  opts.parameter_tolerance = 1e-16;
  opts.gradient_tolerance = 1e-16;
  const auto summary = graph.solve(values, opts);
  INFO(summary.report);
  REQUIRE(summary.usable);
  // Consistent noise-free data: the truth is the optimum; 1e-6 m over 2.5-5 m baselines.
  for (int j = 1; j < 3; ++j) REQUIRE((values.pose(X(j)).translation() - T_w_b[j].translation()).norm() < 1e-6);
  for (int p = 0; p < 30; ++p) REQUIRE(std::abs(values.vector(L(p))[0] - rho_true[p]) < 1e-7);
}
