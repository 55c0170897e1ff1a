// Tests of VisualLineFactor (paper eq. 16 with both endpoints) and its AutoDiff reference.
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "autodiff_vision.h"
#include "raillomer/factors/visual_line.h"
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

using raillomer::L;
using raillomer::X;
using raillomer::factors::VisualLineFactor;

Eigen::Matrix<double, 5, 1> lineThrough(const Eigen::Vector3d& a_w, const Eigen::Vector3d& b_w) {
  const Eigen::Vector3d d = b_w - a_w;
  Eigen::Matrix<double, 5, 1> line;
  raillomer::lineFromPlucker(a_w.cross(d), d, line.data());
  return line;
}

Eigen::Vector2d project(const Eigen::Vector3d& p_c) { return p_c.head<2>() / p_c.z(); }

Eigen::Vector3d randomPointInView(std::mt19937_64& rng, double z_min, double z_max) {
  const double z = uniform(rng, z_min, z_max);
  return Eigen::Vector3d(uniform(rng, -0.8, 0.8) * z, uniform(rng, -0.6, 0.6) * z, z);
}

// A camera pose and a line seen by it: two points in front of the camera define the line; the
// exact endpoints are their projections.
struct Scene {
  Eigen::Isometry3d T_w_b, T_b_c;
  Eigen::Matrix<double, 5, 1> line;
  Eigen::Vector2d s_uv, e_uv;
};

// through_origin: the world line passes within 1 mm of W's origin (m_w ~ 0, phi ~ pi/2, the
// orthonormal representation's special case); otherwise the camera is ~30 m from the origin.
Scene makeScene(std::mt19937_64& rng, double max_angle, bool through_origin = false) {
  Scene sc;
  sc.T_b_c = makePose(randomRotation(rng, max_angle), 0.5 * randn3(rng));
  Eigen::Vector3d a_c, b_c;
  do {
    a_c = randomPointInView(rng, 1.0, 40.0);
    b_c = randomPointInView(rng, 1.0, 40.0);
    // Keep the image segment at least 0.05 long (~50 px): a shorter one is a poor detection.
  } while ((project(a_c) - project(b_c)).norm() < 0.05);
  const Eigen::Matrix3d R_w_c = randomRotation(rng, max_angle);
  const Eigen::Vector3d t_w_c = through_origin ? Eigen::Vector3d(-R_w_c * a_c + 1e-3 * randn3(rng))
                                               : Eigen::Vector3d(30.0 * randn3(rng));
  const Eigen::Isometry3d T_w_c = makePose(R_w_c, t_w_c);
  sc.T_w_b = T_w_c * sc.T_b_c.inverse();
  sc.line = lineThrough(T_w_c * a_c, T_w_c * b_c);
  sc.s_uv = project(a_c);
  sc.e_uv = project(b_c);
  return sc;
}

// Checker tolerances abs 1e-6, rel 1e-5 (defaults) but step h = 1e-7: the line tangent is
// poorly scaled for lines far from W's origin (dphi = 1e-6 moves a line 100 m away by 1 cm,
// and the residual's second derivative grows as 1/depth), so h = 1e-6 gives truncation errors
// up to ~1e-4 relative on the phi column for lines 1 m from the camera. With h = 1e-7 the
// truncation is 100x smaller and round-off (~eps |r| / h ~ 1e-9 on residuals of O(1)) stays
// far below abs_tol; a wrong Jacobian entry is still off by O(1).
const raillomer::JacobianCheckOptions kCheck{1e-7, 1e-6, 1e-5};

}  // namespace

TEST_CASE("visual_line: analytic Jacobians match central differences at 120+ random points", "[factors]") {
  std::mt19937_64 rng(161616);
  int points = 0;
  for (int scene = 0; scene < 64; ++scene) {
    // Small/large rotations; world lines far from the origin (50 m: phi ~ 0.02) and lines
    // through the world origin's vicinity (m_w ~ 0, the representation's special case).
    const double max_angle = scene % 2 == 0 ? 0.1 : M_PI;
    const Scene sc = makeScene(rng, max_angle, scene % 3 == 0);
    const Eigen::Vector2d s_noisy = sc.s_uv + 0.01 * Eigen::Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1));
    const Eigen::Vector2d e_noisy = sc.e_uv + 0.01 * Eigen::Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1));
    const VisualLineFactor f(X(0), L(0), s_noisy, e_noisy, sc.T_b_c, raillomer::NoiseModel::isotropic(2, 1e-3));
    // 0.01 rad/m on the pose and 0.01 on the line tangent: small enough that the line stays
    // well away from the camera centre.
    const std::vector<Eigen::VectorXd> base{raillomer::poseToAmbient(sc.T_w_b), sc.line};
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, base, {0.01, 0.01}, 2, 300 + scene, kCheck);
    INFO("scene " << scene << " phi " << sc.line[4] << "\n" << report.summary());
    REQUIRE(report.evaluated);
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 120);
}

TEST_CASE("visual_line: estimated-extrinsic variant has correct Jacobians for all three blocks", "[factors]") {
  std::mt19937_64 rng(777);
  int points = 0;
  for (int scene = 0; scene < 50; ++scene) {
    const Scene sc = makeScene(rng, scene % 2 ? M_PI : 0.1);
    const Eigen::Vector2d s_noisy = sc.s_uv + 0.01 * Eigen::Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1));
    const VisualLineFactor f(X(0), L(0), X(50), s_noisy, sc.e_uv, raillomer::NoiseModel::isotropic(2, 1e-3));
    REQUIRE(f.numBlocks() == 3);
    const std::vector<Eigen::VectorXd> base{raillomer::poseToAmbient(sc.T_w_b), sc.line,
                                            raillomer::poseToAmbient(sc.T_b_c)};
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, base, {0.01, 0.01, 0.01}, 2, 900 + scene, kCheck);
    INFO("scene " << scene << "\n" << report.summary());
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 100);
}

TEST_CASE("visual_line: exact endpoints give zero residual, offsets give their signed distance", "[factors]") {
  std::mt19937_64 rng(8);
  for (int k = 0; k < 50; ++k) {
    const Scene sc = makeScene(rng, M_PI);
    const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(sc.T_w_b);
    const double* ptrs[2] = {x.data(), sc.line.data()};
    Eigen::Vector2d r;
    const VisualLineFactor f(X(0), L(0), sc.s_uv, sc.e_uv, sc.T_b_c, nullptr);
    REQUIRE(f.evaluate(ptrs, r.data(), nullptr));
    // ~1e2 m coordinates: round-off in the Plücker transform is ~1e-14 relative; 1e-9 is generous.
    CHECK(r.norm() < 1e-9);
    // Move the start point by delta along the image-line normal: r[0] becomes +-delta, r[1] stays 0.
    const Eigen::Vector2d dir = (sc.e_uv - sc.s_uv).normalized();
    const Eigen::Vector2d normal(-dir.y(), dir.x());
    const double delta = 0.003;
    const VisualLineFactor f_off(X(0), L(0), sc.s_uv + delta * normal, sc.e_uv, sc.T_b_c, nullptr);
    REQUIRE(f_off.evaluate(ptrs, r.data(), nullptr));
    CHECK(std::abs(std::abs(r[0]) - delta) < 1e-9);
    CHECK(std::abs(r[1]) < 1e-9);
    // Moving a point ALONG the line changes nothing (a segment is a partial view of the line).
    const VisualLineFactor f_along(X(0), L(0), sc.s_uv - 0.2 * dir, sc.e_uv + 0.1 * dir, sc.T_b_c, nullptr);
    REQUIRE(f_along.evaluate(ptrs, r.data(), nullptr));
    CHECK(r.norm() < 1e-9);
  }
}

TEST_CASE("visual_line: degenerate segments and repeated keys are refused", "[factors]") {
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const Eigen::Vector2d a(0.1, 0.2);
  CHECK_THROWS_AS(VisualLineFactor(X(0), L(0), a, a, I, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(VisualLineFactor(X(0), L(0), a, Eigen::Vector2d(INFINITY, 0.0), I, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(VisualLineFactor(X(0), X(0), a, Eigen::Vector2d(0.3, 0.2), I, nullptr), std::invalid_argument);
  CHECK_NOTHROW(VisualLineFactor(X(0), L(0), a, Eigen::Vector2d(0.3, 0.2), I, nullptr));
  // A line through the camera centre has no image line: evaluate refuses instead of dividing by 0.
  const VisualLineFactor f(X(0), L(0), a, Eigen::Vector2d(0.3, 0.2), I, nullptr);
  const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(I);
  const Eigen::Matrix<double, 5, 1> line = lineThrough(Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0.2, 1.0));
  const double* ptrs[2] = {x.data(), line.data()};
  Eigen::Vector2d r;
  CHECK_FALSE(f.evaluate(ptrs, r.data(), nullptr));
}

TEST_CASE("visual_line: the AutoDiff reference functor computes the same residual", "[factors]") {
  std::mt19937_64 rng(6);
  for (int k = 0; k < 100; ++k) {
    const Scene sc = makeScene(rng, M_PI);
    const Eigen::Vector2d s_noisy = sc.s_uv + 0.01 * Eigen::Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1));
    const VisualLineFactor f(X(0), L(0), s_noisy, sc.e_uv, sc.T_b_c, nullptr);
    const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(sc.T_w_b);
    const double* ptrs[2] = {x.data(), sc.line.data()};
    Eigen::Vector2d r_analytic, r_auto;
    REQUIRE(f.evaluate(ptrs, r_analytic.data(), nullptr));
    const raillomer::bench::VisualLineAutoDiff functor(s_noisy, sc.e_uv, sc.T_b_c);
    REQUIRE(functor(ptrs[0], ptrs[1], r_auto.data()));
    // Same formula, same operation order up to Eigen's expression evaluation: round-off only.
    CHECK((r_analytic - r_auto).norm() < 1e-10);
  }
}

namespace {

// Direction and closest point to the origin of the line, with the direction's sign fixed.
void lineGeometry(const Eigen::Matrix<double, 5, 1>& line, Eigen::Vector3d* dir, Eigen::Vector3d* p0) {
  Eigen::Vector3d m, d;
  raillomer::lineToPlucker(line.data(), &m, &d);
  *p0 = d.cross(m) / d.squaredNorm();
  *dir = d.normalized();
  if (dir->x() + 1e-3 * dir->y() + 1e-6 * dir->z() < 0) *dir = -*dir;
}

}  // namespace

TEST_CASE("visual_line: a small solve recovers a line landmark from three fixed keyframes", "[factors]") {
  std::mt19937_64 rng(2024);
  const Eigen::Isometry3d T_b_c = makePose(forwardCamera(0.05), Eigen::Vector3d(1.5, 0.0, 2.0));
  // A rail-side cable 3 m left and 5 m up, along the track (x), seen from three keyframes.
  const Eigen::Vector3d a_w(0.0, 3.0, 5.0), b_w(100.0, 3.5, 5.2);
  const Eigen::Matrix<double, 5, 1> line_true = lineThrough(a_w, b_w);
  raillomer::Values values;
  raillomer::FactorGraph graph;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Isometry3d T_w_b =
        makePose(raillomer::so3::exp<double>(Eigen::Vector3d(0.0, 0.0, 0.02 * i)), Eigen::Vector3d(3.0 * i, 0.0, 0.0));
    values.insertPose(X(i), T_w_b);
    values.setConstant(X(i), true);
    const Eigen::Isometry3d T_c_w = (T_w_b * T_b_c).inverse();
    // Two points on the line in front of the camera (10 m and 30 m ahead of the keyframe).
    const Eigen::Vector3d p1 = T_c_w * (a_w + (3.0 * i + 10.0) / 100.0 * (b_w - a_w));
    const Eigen::Vector3d p2 = T_c_w * (a_w + (3.0 * i + 30.0) / 100.0 * (b_w - a_w));
    REQUIRE(p1.z() > 0.0);
    REQUIRE(p2.z() > 0.0);
    graph.add(std::make_shared<VisualLineFactor>(X(i), L(0), project(p1), project(p2), T_b_c,
                                                 raillomer::NoiseModel::isotropic(2, 1e-3)));
  }
  // Start from a line rotated by ~0.05 rad and shifted by ~1 m.
  Eigen::Matrix<double, 5, 1> line_start = lineThrough(a_w + Eigen::Vector3d(0.0, 0.8, -0.6), b_w + 2.0 * randn3(rng));
  values.insert(L(0), line_start, raillomer::manifolds::line());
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
  Eigen::Vector3d dir_est, p0_est, dir_true, p0_true;
  lineGeometry(values.vector(L(0)), &dir_est, &p0_est);
  lineGeometry(line_true, &dir_true, &p0_true);
  // Noise-free data: the optimum is the truth; 1e-6 rad / m within the solver's stopping
  // tolerance at 10-30 m range (3 views, 6 residuals for 4 DoF).
  CHECK((dir_est - dir_true).norm() < 1e-6);
  CHECK((p0_est - p0_true).norm() < 1e-6);
  CHECK(summary.final_cost < 1e-12);
}

TEST_CASE("visual_line: a small solve recovers a keyframe pose from six known lines", "[factors]") {
  const Eigen::Isometry3d T_b_c = makePose(forwardCamera(0.05), Eigen::Vector3d(1.5, 0.0, 2.0));
  const Eigen::Isometry3d T_w_b_true =
      makePose(raillomer::so3::exp<double>(Eigen::Vector3d(0.01, -0.02, 0.3)), Eigen::Vector3d(10.0, 1.0, 0.5));
  // Railway-like structure: two rails (along x), two cables, a pole (vertical), a gantry beam (y).
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> segments{
      {{15, -0.7, 0}, {60, -0.7, 0}}, {{15, 0.7, 0}, {60, 0.7, 0}},   {{15, 2, 6}, {60, 2.2, 6}},
      {{15, -3, 5.5}, {60, -3, 5.8}}, {{30, 4, 0}, {30, 4, 8}},       {{40, -5, 7}, {40, 5, 7}}};
  raillomer::Values values;
  raillomer::FactorGraph graph;
  const Eigen::Isometry3d T_c_w = (T_w_b_true * T_b_c).inverse();
  for (size_t k = 0; k < segments.size(); ++k) {
    values.insert(L(k), lineThrough(segments[k].first, segments[k].second), raillomer::manifolds::line());
    values.setConstant(L(k), true);
    const Eigen::Vector3d p1 = T_c_w * segments[k].first, p2 = T_c_w * segments[k].second;
    REQUIRE(p1.z() > 0.0);
    REQUIRE(p2.z() > 0.0);
    graph.add(std::make_shared<VisualLineFactor>(X(0), L(k), project(p1), project(p2), T_b_c,
                                                 raillomer::NoiseModel::isotropic(2, 1e-3)));
  }
  values.insertPose(X(0), T_w_b_true);
  values.retract(X(0), (Eigen::VectorXd(6) << 0.3, -0.2, 0.15, 0.02, -0.03, 0.04).finished());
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
  const Eigen::Isometry3d T = values.pose(X(0));
  // Noise-free data: truth is the optimum; 1e-6 m / rad with lines 15-60 m away.
  CHECK((T.translation() - T_w_b_true.translation()).norm() < 1e-6);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_w_b_true.linear().transpose() * T.linear())).norm() < 1e-6);
}
