// Tests of VisualPointFactor (inverse-depth reprojection) and its AutoDiff reference functor.
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "autodiff_vision.h"
#include "raillomer/factors/visual_point.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "vision_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

// Catch through the wrapper that keeps glog's CHECK from replacing Catch's (tests/support).

namespace {

using raillomer::test::randn3;
using raillomer::test::uniform;
using raillomer::test::randomRotation;
using raillomer::test::makePose;
using raillomer::test::forwardCamera;

using raillomer::Key;
using raillomer::X;
using raillomer::factors::VisualPointFactor;

// A point seen by two cameras: anchor pose, observer pose, extrinsic, the point in both camera
// frames (z-depth d_a in the anchor camera), exact measurements.
struct Scene {
  Eigen::Isometry3d T_w_ba, T_w_bj, T_b_c;
  Eigen::Vector2d uv_a, uv_j;
  double rho = 0.0;
};

// p_cj is the point in camera j; the scene is built backwards so that it is in front of both
// cameras whatever the (large) rotations.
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
  s.uv_j = p_cj.head<2>() / p_cj.z();
  return s;
}

// A far point (rho ~ 1e-4 1/m) seen from a nearby observer (baseline ~ baseline_m, relative
// rotation < 0.1 rad), as in a sliding window; absolute rotations up to max_angle.
Scene makeFarScene(std::mt19937_64& rng, double depth_a, double baseline_m, double max_angle) {
  Scene s;
  s.T_b_c = makePose(randomRotation(rng, max_angle), 0.5 * randn3(rng));
  s.T_w_ba = makePose(randomRotation(rng, max_angle), 20.0 * randn3(rng));
  s.uv_a = Eigen::Vector2d(uniform(rng, -0.7, 0.7), uniform(rng, -0.5, 0.5));
  s.rho = 1.0 / depth_a;
  const Eigen::Isometry3d T_w_ca = s.T_w_ba * s.T_b_c;
  const Eigen::Vector3d p_w = T_w_ca * (depth_a * Eigen::Vector3d(s.uv_a.x(), s.uv_a.y(), 1.0));
  const Eigen::Isometry3d T_w_cj = T_w_ca * makePose(randomRotation(rng, 0.1), baseline_m * randn3(rng));
  s.T_w_bj = T_w_cj * s.T_b_c.inverse();
  const Eigen::Vector3d p_cj = T_w_cj.inverse() * p_w;
  s.uv_j = p_cj.head<2>() / p_cj.z();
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

std::shared_ptr<VisualPointFactor> makeFactor(const Scene& s, const Eigen::Vector2d& uv_j) {
  return std::make_shared<VisualPointFactor>(X(0), X(1), raillomer::L(0), s.uv_a, uv_j, s.T_b_c,
                                             raillomer::NoiseModel::isotropic(2, 1e-3));
}

// Default checker tolerances (abs 1e-6, rel 1e-5, h = 1e-6): residuals here are O(1e-3..1) in
// normalized units (O(1e3) in the clamped branch, covered by rel_tol); central differences are
// then accurate to ~1e-8, far below the O(1) error a wrong Jacobian entry makes.
const raillomer::JacobianCheckOptions kCheck{};

}  // namespace

TEST_CASE("visual_point: analytic Jacobians match central differences at 120+ random points", "[factors]") {
  std::mt19937_64 rng(20261213);
  int points = 0;
  for (int scene = 0; scene < 64; ++scene) {
    // Alternate small and large rotations, near and far points (far: rho ~ 1e-4, near
    // infinity), and noisy observations so the residual is not zero.
    const double max_angle = scene % 2 == 0 ? 0.1 : M_PI;
    const bool far = scene % 4 == 3;
    const Scene s = far ? makeFarScene(rng, uniform(rng, 2e3, 1e4), 10.0, max_angle)
                        : makeScene(rng, uniform(rng, 0.5, 60.0), randomPointInView(rng, 0.5, 60.0), max_angle);
    const Eigen::Vector2d uv_noisy = s.uv_j + 0.01 * Eigen::Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1));
    const auto f = makeFactor(s, uv_noisy);
    // Perturbations of 0.01 m / rad and 5 % of rho keep the point well in front of both cameras;
    // much larger ones with 60 m baselines can bring it within centimetres of camera j's focal
    // plane, where central differences themselves lose accuracy (truncation ~ h^2 (|t|/h_z)^2).
    const auto report = raillomer::checkJacobiansAtRandomPoints(*f, basePoint(s, false), {0.01, 0.01, 0.05 * s.rho},
                                                                2, 1000 + scene, kCheck);
    const auto bp = basePoint(s, false);
    const double* bptr[3] = {bp[0].data(), bp[1].data(), bp[2].data()};
    INFO("scene " << scene << " rho " << s.rho << " h " << f->homogeneousPointInObserver(bptr).transpose()
                  << " baseline " << (s.T_w_ba.translation() - s.T_w_bj.translation()).norm() << "\n"
                  << report.summary());
    REQUIRE(report.evaluated);
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 120);
}

TEST_CASE("visual_point: Jacobians are right at rho = 0, tiny parallax and in the cheirality clamp", "[factors]") {
  std::mt19937_64 rng(7);
  for (int k = 0; k < 30; ++k) {
    Scene s = makeScene(rng, uniform(rng, 1.0, 30.0), randomPointInView(rng, 1.0, 30.0), M_PI);
    const auto f = makeFactor(s, s.uv_j);
    std::vector<Eigen::VectorXd> base = basePoint(s, false);
    // (a) point at infinity: rho = 0 exactly (h = R u_a, still smooth).
    base[2][0] = 0.0;
    auto report = raillomer::checkJacobians(*f, {base[0].data(), base[1].data(), base[2].data()}, kCheck);
    INFO("rho = 0, case " << k << "\n" << report.summary());
    REQUIRE(report.ok);
    // (b) observer 1 mm from the anchor with the same orientation: almost no parallax.
    std::vector<Eigen::VectorXd> near = basePoint(s, false);
    near[1] = near[0];
    near[1].head<3>() += 1e-3 * randn3(rng).normalized();
    report = raillomer::checkJacobians(*f, {near[0].data(), near[1].data(), near[2].data()}, kCheck);
    INFO("tiny parallax, case " << k << "\n" << report.summary());
    REQUIRE(report.ok);
    // (c) observer moved 2 depths ahead along the anchor camera's axis: the point is behind
    // camera j (h_z < 0), the clamped branch.
    std::vector<Eigen::VectorXd> behind = basePoint(s, false);
    behind[1] = behind[0];
    behind[1].head<3>() += raillomer::ambientToPose(behind[0].data()).linear() * s.T_b_c.linear() *
                           Eigen::Vector3d(0.0, 0.0, 2.0 / s.rho);
    const double* ptrs[3] = {behind[0].data(), behind[1].data(), behind[2].data()};
    REQUIRE(f->homogeneousPointInObserver(ptrs).z() < 0.0);
    REQUIRE_FALSE(f->inFrontOfObserver(ptrs));
    report = raillomer::checkJacobians(*f, {ptrs[0], ptrs[1], ptrs[2]}, kCheck);
    INFO("clamped, case " << k << "\n" << report.summary());
    REQUIRE(report.ok);
  }
}

TEST_CASE("visual_point: estimated-extrinsic variant has correct Jacobians for all four blocks", "[factors]") {
  std::mt19937_64 rng(99);
  int points = 0;
  for (int scene = 0; scene < 50; ++scene) {
    const Scene s = makeScene(rng, uniform(rng, 0.5, 60.0), randomPointInView(rng, 0.5, 60.0),
                              scene % 2 ? M_PI : 0.1);
    const Eigen::Vector2d uv_noisy = s.uv_j + 0.01 * Eigen::Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1));
    const VisualPointFactor f(X(0), X(1), raillomer::L(0), raillomer::X(99), s.uv_a, uv_noisy,
                              raillomer::NoiseModel::isotropic(2, 1e-3));
    REQUIRE(f.numBlocks() == 4);
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, basePoint(s, true),
                                                                {0.01, 0.01, 0.05 * s.rho, 0.01}, 2, 5000 + scene, kCheck);
    INFO("scene " << scene << "\n" << report.summary());
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 100);
}

TEST_CASE("visual_point: exact synthetic measurements give zero residual", "[factors]") {
  std::mt19937_64 rng(3);
  for (int k = 0; k < 50; ++k) {
    const Scene s = makeScene(rng, uniform(rng, 0.5, 200.0), randomPointInView(rng, 0.5, 200.0), M_PI);
    const auto f = makeFactor(s, s.uv_j);
    const auto base = basePoint(s, false);
    const double* ptrs[3] = {base[0].data(), base[1].data(), base[2].data()};
    Eigen::Vector2d r;
    REQUIRE(f->evaluate(ptrs, r.data(), nullptr));
    // The scene is built with ~1e2 m coordinates: round-off in the transform chain is
    // ~1e-16 * 1e2 / depth, so 1e-10 in normalized units is a generous bound.
    CHECK(r.norm() < 1e-10);
    CHECK(f->inFrontOfObserver(ptrs));
    // Same with the extrinsic as a block.
    const VisualPointFactor fe(X(0), X(1), raillomer::L(0), X(9), s.uv_a, s.uv_j, nullptr);
    const auto base_e = basePoint(s, true);
    const double* ptrs_e[4] = {base_e[0].data(), base_e[1].data(), base_e[2].data(), base_e[3].data()};
    REQUIRE(fe.evaluate(ptrs_e, r.data(), nullptr));
    CHECK(r.norm() < 1e-10);
  }
}

TEST_CASE("visual_point: anchor == observer and repeated keys are refused", "[factors]") {
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  CHECK_THROWS_AS(VisualPointFactor(X(3), X(3), raillomer::L(1), Eigen::Vector2d(0.1, 0.2),
                                    Eigen::Vector2d(0.1, 0.2), I, nullptr),
                  std::invalid_argument);
  CHECK_THROWS_AS(VisualPointFactor(X(3), X(4), raillomer::L(1), X(4), Eigen::Vector2d(0.1, 0.2),
                                    Eigen::Vector2d(0.1, 0.2), nullptr),
                  std::invalid_argument);
  CHECK_THROWS_AS(VisualPointFactor(X(3), X(4), raillomer::L(1), Eigen::Vector2d(NAN, 0.2),
                                    Eigen::Vector2d(0.1, 0.2), I, nullptr),
                  std::invalid_argument);
  raillomer::factors::VisualPointOptions bad;
  bad.min_cos_off_axis = 0.0;
  CHECK_THROWS_AS(VisualPointFactor(X(3), X(4), raillomer::L(1), Eigen::Vector2d(0.1, 0.2),
                                    Eigen::Vector2d(0.1, 0.2), I, nullptr, nullptr, bad),
                  std::invalid_argument);
  CHECK_NOTHROW(VisualPointFactor(X(3), X(4), raillomer::L(1), Eigen::Vector2d(0.1, 0.2),
                                  Eigen::Vector2d(0.1, 0.2), I, nullptr));
}

TEST_CASE("visual_point: a point behind the observer gives a finite residual, not a crash", "[factors]") {
  std::mt19937_64 rng(11);
  for (int k = 0; k < 20; ++k) {
    // Build the point in front of camera j, then mirror it through camera j's centre.
    Scene s = makeScene(rng, uniform(rng, 1.0, 30.0), randomPointInView(rng, 1.0, 30.0), M_PI);
    const Eigen::Vector3d p_w = s.T_w_ba * s.T_b_c * (Eigen::Vector3d(s.uv_a.x(), s.uv_a.y(), 1.0) / s.rho);
    const Eigen::Isometry3d T_w_cj = s.T_w_bj * s.T_b_c;
    // Move camera j forward along its axis past the point: now the point is behind it.
    Eigen::Isometry3d T_w_cj_ahead = T_w_cj;
    const double z_cj = (T_w_cj.inverse() * p_w).z();
    T_w_cj_ahead.translation() += T_w_cj.linear() * Eigen::Vector3d(0.0, 0.0, 2.0 * z_cj);
    s.T_w_bj = T_w_cj_ahead * s.T_b_c.inverse();
    const auto f = makeFactor(s, Eigen::Vector2d(0.05, -0.02));
    const auto base = basePoint(s, false);
    const double* ptrs[3] = {base[0].data(), base[1].data(), base[2].data()};
    REQUIRE(f->homogeneousPointInObserver(ptrs).z() < 0.0);
    CHECK_FALSE(f->inFrontOfObserver(ptrs));
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, 6, Eigen::RowMajor> Ja, Jj;
    Eigen::Vector2d Jr;
    double* jac[3] = {Ja.data(), Jj.data(), Jr.data()};
    REQUIRE(f->evaluate(ptrs, r.data(), jac));
    CHECK(r.allFinite());
    CHECK(Ja.allFinite());
    CHECK(Jj.allFinite());
    CHECK(Jr.allFinite());
    // Bounded by the clamp: |h_xy| / (c |h|) <= 1/c, plus the measurement.
    CHECK(r.norm() <= 1.0 / raillomer::factors::VisualPointOptions{}.min_cos_off_axis + 1.0);
  }
}

TEST_CASE("visual_point: the AutoDiff reference functor computes the same residual", "[factors]") {
  std::mt19937_64 rng(5);
  for (int k = 0; k < 100; ++k) {
    const Scene s = makeScene(rng, uniform(rng, 0.5, 60.0), randomPointInView(rng, 0.5, 60.0), M_PI);
    const Eigen::Vector2d uv_noisy = s.uv_j + 0.01 * Eigen::Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1));
    const auto f = makeFactor(s, uv_noisy);
    auto base = basePoint(s, false);
    if (k % 5 == 0) base[2][0] = -base[2][0];  // also the clamped branch
    const double* ptrs[3] = {base[0].data(), base[1].data(), base[2].data()};
    Eigen::Vector2d r_analytic, r_auto;
    REQUIRE(f->evaluate(ptrs, r_analytic.data(), nullptr));
    const raillomer::bench::VisualPointAutoDiff functor(s.uv_a, uv_noisy, s.T_b_c,
                                                        raillomer::factors::VisualPointOptions{}.min_cos_off_axis);
    REQUIRE(functor(ptrs[0], ptrs[1], ptrs[2], r_auto.data()));
    // Same arithmetic in a slightly different order: agreement to round-off (1e-10 absolute on
    // residuals of O(1), up to 1e3 in the clamp).
    CHECK((r_analytic - r_auto).norm() < 1e-10 * std::max(1.0, r_analytic.norm()));
  }
}

TEST_CASE("visual_point: a small solve recovers the observer pose and the inverse depths", "[factors]") {
  std::mt19937_64 rng(42);
  // Three keyframes 2 m apart along a gently curving track, camera looking forward, tilted down.
  const Eigen::Isometry3d T_b_c =
makePose(forwardCamera(0.1), Eigen::Vector3d(1.5, 0.2, 2.0));
  std::vector<Eigen::Isometry3d> T_w_b;
  for (int i = 0; i < 3; ++i)
    T_w_b.push_back(makePose(raillomer::so3::exp<double>(Eigen::Vector3d(0.0, 0.0, 0.03 * i)),
                             Eigen::Vector3d(2.0 * i, 0.1 * i * i, 0.02 * i)));
  raillomer::Values values;
  raillomer::FactorGraph graph;
  for (int i = 0; i < 3; ++i) values.insertPose(X(i), T_w_b[i]);
  // Keyframes 0 and 1 fixed: removes the 7-DoF gauge (scale included) of monocular vision.
  values.setConstant(X(0), true);
  values.setConstant(X(1), true);
  const int n_points = 40;
  std::vector<double> rho_true;
  for (int p = 0; p < n_points; ++p) {
    const Eigen::Vector3d p_c0 = randomPointInView(rng, 5.0, 40.0);
    const Eigen::Vector3d p_w = T_w_b[0] * T_b_c * p_c0;
    const Eigen::Vector2d uv0 = p_c0.head<2>() / p_c0.z();
    rho_true.push_back(1.0 / p_c0.z());
    values.insertVector(raillomer::L(p), Eigen::VectorXd::Constant(1, rho_true.back() * uniform(rng, 0.7, 1.3)));
    for (int j = 1; j < 3; ++j) {
      const Eigen::Vector3d p_cj = (T_w_b[j] * T_b_c).inverse() * p_w;
      REQUIRE(p_cj.z() > 0.0);
      graph.add(std::make_shared<VisualPointFactor>(X(0), X(j), raillomer::L(p), uv0, p_cj.head<2>() / p_cj.z(),
                                                    T_b_c, raillomer::NoiseModel::isotropic(2, 1e-3)));
    }
  }
  // Perturb the free pose by ~0.3 m and ~3 deg.
  values.retract(X(2), (Eigen::VectorXd(6) << 0.2, -0.15, 0.1, 0.03, -0.04, 0.05).finished());
  REQUIRE(graph.cost(values) > 1.0);
  raillomer::SolverOptions opts;
  opts.max_iterations = 50;
  opts.max_time_s = 10.0;
  opts.function_tolerance = 1e-14;
  opts.parameter_tolerance = 1e-14;
  const auto summary = graph.solve(values, opts);
  INFO(summary.report);
  REQUIRE(summary.usable);
  // Noise-free data: the optimum is the truth; 1e-6 m / rad / (1/m) leaves room for the
  // solver's stopping tolerances on a problem whose scale is ~1e1 m.
  const Eigen::Isometry3d T2 = values.pose(X(2));
  CHECK((T2.translation() - T_w_b[2].translation()).norm() < 1e-6);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_w_b[2].linear().transpose() * T2.linear())).norm() < 1e-6);
  for (int p = 0; p < n_points; ++p) CHECK(std::abs(values.vector(raillomer::L(p))[0] - rho_true[p]) < 1e-6);
  CHECK(summary.final_cost < 1e-12);
}

TEST_CASE("visual_point: a small solve recovers an estimated camera extrinsic from known keyframes",
          "[factors]") {
  std::mt19937_64 rng(43);
  const Eigen::Isometry3d T_b_c_true = makePose(forwardCamera(0.08), Eigen::Vector3d(1.5, 0.2, 2.0));
  // Five known keyframes with rotation about all three axes (hand-eye observability).
  std::vector<Eigen::Isometry3d> T_w_b;
  raillomer::Values values;
  raillomer::FactorGraph graph;
  for (int i = 0; i < 5; ++i) {
    T_w_b.push_back(makePose(raillomer::so3::exp<double>(Eigen::Vector3d(0.04 * std::sin(i), 0.05 * std::cos(2.0 * i),
                                                                         0.15 * i - 0.3)),
                             Eigen::Vector3d(1.5 * i, 0.3 * std::sin(i), 0.1 * i)));
    values.insertPose(X(i), T_w_b.back());
    values.setConstant(X(i), true);
  }
  const Key E = X(100);
  const int n_points = 40;
  std::vector<double> rho_true;
  for (int p = 0; p < n_points; ++p) {
    const Eigen::Vector3d p_c0 = randomPointInView(rng, 4.0, 30.0);
    const Eigen::Vector3d p_w = T_w_b[0] * T_b_c_true * p_c0;
    rho_true.push_back(1.0 / p_c0.z());
    values.insertVector(raillomer::L(p), Eigen::VectorXd::Constant(1, rho_true.back() * uniform(rng, 0.8, 1.2)));
    for (int j = 1; j < 5; ++j) {
      const Eigen::Vector3d p_cj = (T_w_b[j] * T_b_c_true).inverse() * p_w;
      if (p_cj.z() < 1.0) continue;  // not in view of keyframe j
      graph.add(std::make_shared<VisualPointFactor>(X(0), X(j), raillomer::L(p), E, p_c0.head<2>() / p_c0.z(),
                                                    p_cj.head<2>() / p_cj.z(),
                                                    raillomer::NoiseModel::isotropic(2, 1e-3)));
    }
  }
  REQUIRE(graph.size() > 100);
  values.insertPose(E, T_b_c_true);
  values.retract(E, (Eigen::VectorXd(6) << 0.05, -0.04, 0.03, 0.02, -0.015, 0.01).finished());
  REQUIRE(graph.cost(values) > 1.0);
  raillomer::SolverOptions opts;
  opts.max_iterations = 100;
  opts.max_time_s = 10.0;
  opts.function_tolerance = 1e-16;
  opts.parameter_tolerance = 1e-16;
  opts.gradient_tolerance = 1e-16;
  const auto summary = graph.solve(values, opts);
  INFO(summary.report);
  REQUIRE(summary.usable);
  const Eigen::Isometry3d T_b_c = values.pose(E);
  // Noise-free, consistent data: truth is the optimum. 1e-6 m / rad: the lever arm is less
  // well observed than the poses (rotations of at most ~0.6 rad), still well inside this.
  CHECK((T_b_c.translation() - T_b_c_true.translation()).norm() < 1e-6);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_b_c_true.linear().transpose() * T_b_c.linear())).norm() <
        1e-6);
  for (int p = 0; p < n_points; ++p) CHECK(std::abs(values.vector(raillomer::L(p))[0] - rho_true[p]) < 1e-6);
}
