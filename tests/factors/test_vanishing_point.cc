// Tests of VanishingPointFactor (paper eq. 17 in tangent coordinates, sign-invariant).
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "autodiff_vision.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/factors/vanishing_point.h"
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
using raillomer::factors::VanishingPointFactor;

struct Scene {
  Eigen::Isometry3d T_w_b, T_b_c;
  Eigen::Vector3d n_w, n_c;  // exact: n_c = R_c_w n_w
};

Scene makeScene(std::mt19937_64& rng, double max_angle) {
  Scene s;
  s.T_b_c = makePose(randomRotation(rng, max_angle), 0.5 * randn3(rng));
  s.T_w_b = makePose(randomRotation(rng, max_angle), 50.0 * randn3(rng));
  s.n_w = randn3(rng).normalized();
  s.n_c = (s.T_w_b * s.T_b_c).linear().transpose() * s.n_w;
  return s;
}

// The detected direction: the exact one rotated by up to `angle` and given a random sign.
Eigen::Vector3d noisyDetection(std::mt19937_64& rng, const Eigen::Vector3d& n_c, double angle) {
  const Eigen::Vector3d v = randomRotation(rng, angle) * n_c;
  return uniform(rng, 0.0, 1.0) < 0.5 ? Eigen::Vector3d(-v) : v;
}

// Default checker tolerances (abs 1e-6, rel 1e-5, h = 1e-6): residuals are sines, O(1e-3..1),
// smooth (the sign switch is 90 deg away from every point checked here).
const raillomer::JacobianCheckOptions kCheck{};

}  // namespace

TEST_CASE("vanishing_point: analytic Jacobians match central differences at 120+ random points", "[factors]") {
  std::mt19937_64 rng(171717);
  int points = 0;
  for (int scene = 0; scene < 64; ++scene) {
    const double max_angle = scene % 2 == 0 ? 0.1 : M_PI;
    const Scene s = makeScene(rng, max_angle);
    // Detection errors up to 0.3 rad (far larger than real ones), random sign.
    const VanishingPointFactor f(X(0), L(0), noisyDetection(rng, s.n_c, 0.3), s.T_b_c,
                                 raillomer::NoiseModel::isotropic(2, 0.01));
    const std::vector<Eigen::VectorXd> base{raillomer::poseToAmbient(s.T_w_b), s.n_w};
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, base, {0.05, 0.05}, 2, 40 + scene, kCheck);
    INFO("scene " << scene << "\n" << report.summary());
    REQUIRE(report.evaluated);
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 120);
}

TEST_CASE("vanishing_point: estimated-extrinsic variant has correct Jacobians for all three blocks", "[factors]") {
  std::mt19937_64 rng(272727);
  int points = 0;
  for (int scene = 0; scene < 50; ++scene) {
    const Scene s = makeScene(rng, scene % 2 ? M_PI : 0.1);
    const VanishingPointFactor f(X(0), L(0), X(77), noisyDetection(rng, s.n_c, 0.3),
                                 raillomer::NoiseModel::isotropic(2, 0.01));
    REQUIRE(f.numBlocks() == 3);
    const std::vector<Eigen::VectorXd> base{raillomer::poseToAmbient(s.T_w_b), s.n_w,
                                            raillomer::poseToAmbient(s.T_b_c)};
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, base, {0.05, 0.05, 0.05}, 2, 80 + scene, kCheck);
    INFO("scene " << scene << "\n" << report.summary());
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 100);
}

TEST_CASE("vanishing_point: exact directions give zero residual and |r| is the sine of the error",
          "[factors]") {
  std::mt19937_64 rng(12);
  for (int k = 0; k < 50; ++k) {
    const Scene s = makeScene(rng, M_PI);
    const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(s.T_w_b);
    const double* ptrs[2] = {x.data(), s.n_w.data()};
    Eigen::Vector2d r;
    const VanishingPointFactor f(X(0), L(0), s.n_c, s.T_b_c, nullptr);
    REQUIRE(f.evaluate(ptrs, r.data(), nullptr));
    // Unit vectors through two rotations: round-off ~1e-15.
    CHECK(r.norm() < 1e-12);
    // A detection off by a known angle (about an axis orthogonal to n_c): |r| = sin(angle).
    const double angle = uniform(rng, 0.01, 1.2);
    const Eigen::Vector3d axis = s.n_c.cross(randn3(rng)).normalized();
    const Eigen::Vector3d n_off = raillomer::so3::exp<double>(Eigen::Vector3d(angle * axis)) * s.n_c;
    const VanishingPointFactor f_off(X(0), L(0), n_off, s.T_b_c, nullptr);
    REQUIRE(f_off.evaluate(ptrs, r.data(), nullptr));
    CHECK(std::abs(r.norm() - std::sin(angle)) < 1e-12);
  }
}

TEST_CASE("vanishing_point: n and -n give the same residual (landmark and detection)", "[factors]") {
  std::mt19937_64 rng(13);
  for (int k = 0; k < 50; ++k) {
    const Scene s = makeScene(rng, M_PI);
    const Eigen::Vector3d n_det = noisyDetection(rng, s.n_c, 0.2);
    const VanishingPointFactor f(X(0), L(0), n_det, s.T_b_c, nullptr);
    const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(s.T_w_b);
    const Eigen::Vector3d n_neg = -s.n_w;
    const double* p_pos[2] = {x.data(), s.n_w.data()};
    const double* p_neg[2] = {x.data(), n_neg.data()};
    Eigen::Vector2d r_pos, r_neg;
    REQUIRE(f.evaluate(p_pos, r_pos.data(), nullptr));
    REQUIRE(f.evaluate(p_neg, r_neg.data(), nullptr));
    // Exact negation of every product: identical to round-off.
    CHECK((r_pos - r_neg).norm() < 1e-14);
    // A flipped detection gives the same residual magnitude (the cost is sign-invariant).
    const VanishingPointFactor f_flip(X(0), L(0), -n_det, s.T_b_c, nullptr);
    Eigen::Vector2d r_flip;
    REQUIRE(f_flip.evaluate(p_pos, r_flip.data(), nullptr));
    CHECK(std::abs(r_flip.norm() - r_pos.norm()) < 1e-14);
  }
}

TEST_CASE("vanishing_point: bad detections and repeated keys are refused", "[factors]") {
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  CHECK_THROWS_AS(VanishingPointFactor(X(0), L(0), Eigen::Vector3d::Zero(), I, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(VanishingPointFactor(X(0), L(0), Eigen::Vector3d(NAN, 0, 1), I, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(VanishingPointFactor(X(0), L(0), X(0), Eigen::Vector3d(0, 0, 1), nullptr), std::invalid_argument);
  // Any positive length is accepted and normalized.
  const VanishingPointFactor f(X(0), L(0), Eigen::Vector3d(0, 0, 5), I, nullptr);
  CHECK(f.measurement().isApprox(Eigen::Vector3d(0, 0, 1)));
}

TEST_CASE("vanishing_point: the AutoDiff reference functor computes the same residual", "[factors]") {
  std::mt19937_64 rng(14);
  for (int k = 0; k < 100; ++k) {
    const Scene s = makeScene(rng, M_PI);
    const Eigen::Vector3d n_det = noisyDetection(rng, s.n_c, 0.3);
    const VanishingPointFactor f(X(0), L(0), n_det, s.T_b_c, nullptr);
    const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(s.T_w_b);
    const double* ptrs[2] = {x.data(), s.n_w.data()};
    Eigen::Vector2d r_analytic, r_auto;
    REQUIRE(f.evaluate(ptrs, r_analytic.data(), nullptr));
    const raillomer::bench::VanishingPointAutoDiff functor(n_det, s.T_b_c);
    REQUIRE(functor(ptrs[0], ptrs[1], r_auto.data()));
    // The functor forms n_c x y explicitly, the factor a precomputed B^T [n_c]x: round-off only.
    CHECK((r_analytic - r_auto).norm() < 1e-10);
  }
}

TEST_CASE("vanishing_point: a small solve recovers keyframe rotation from two known directions", "[factors]") {
  const Eigen::Isometry3d T_b_c = makePose(forwardCamera(0.05), Eigen::Vector3d(1.5, 0.0, 2.0));
  const Eigen::Isometry3d T_w_b_true =
      makePose(raillomer::so3::exp<double>(Eigen::Vector3d(0.02, -0.01, 0.4)), Eigen::Vector3d(5.0, 2.0, 0.3));
  // Track direction (along the rails, slightly climbing) and the vertical (poles): two
  // non-parallel directions fix the rotation fully.
  const std::vector<Eigen::Vector3d> dirs{Eigen::Vector3d(0.9, 0.43, 0.01).normalized(), Eigen::Vector3d::UnitZ()};
  raillomer::Values values;
  raillomer::FactorGraph graph;
  const Eigen::Matrix3d R_c_w = (T_w_b_true * T_b_c).linear().transpose();
  for (size_t k = 0; k < dirs.size(); ++k) {
    values.insert(L(k), dirs[k], raillomer::manifolds::unitVector());
    values.setConstant(L(k), true);
    // The detection is reported with the sign opposite to the landmark for one of them.
    const Eigen::Vector3d n_c = (k == 1 ? -1.0 : 1.0) * (R_c_w * dirs[k]);
    graph.add(std::make_shared<VanishingPointFactor>(X(0), L(k), n_c, T_b_c, raillomer::NoiseModel::isotropic(2, 0.01)));
  }
  // Vanishing points do not see position: a GNSS-like prior holds it.
  graph.add(std::make_shared<raillomer::factors::GnssPositionFactor>(
      X(0), T_w_b_true.translation(), Eigen::Vector3d::Zero(), raillomer::NoiseModel::isotropic(3, 0.1)));
  values.insertPose(X(0), T_w_b_true);
  values.retract(X(0), (Eigen::VectorXd(6) << 0.5, -0.3, 0.2, 0.1, -0.08, 0.15).finished());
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
  const Eigen::Isometry3d T = values.pose(X(0));
  // Noise-free data: the truth is the optimum; 1e-8 rad / m, well inside the solver's tolerances.
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_w_b_true.linear().transpose() * T.linear())).norm() < 1e-8);
  CHECK((T.translation() - T_w_b_true.translation()).norm() < 1e-8);
}

TEST_CASE("vanishing_point: a small solve recovers a direction landmark from fixed keyframes", "[factors]") {
  std::mt19937_64 rng(15);
  const Eigen::Isometry3d T_b_c = makePose(forwardCamera(0.05), Eigen::Vector3d(1.5, 0.0, 2.0));
  const Eigen::Vector3d n_true = Eigen::Vector3d(0.95, -0.3, 0.02).normalized();
  raillomer::Values values;
  raillomer::FactorGraph graph;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Isometry3d T_w_b =
        makePose(raillomer::so3::exp<double>(Eigen::Vector3d(0.0, 0.01 * i, -0.3 + 0.05 * i)),
                 Eigen::Vector3d(4.0 * i, -1.2 * i, 0.0));
    values.insertPose(X(i), T_w_b);
    values.setConstant(X(i), true);
    const Eigen::Vector3d n_c = (T_w_b * T_b_c).linear().transpose() * n_true;
    graph.add(std::make_shared<VanishingPointFactor>(X(i), L(0), (i % 2 ? -1.0 : 1.0) * n_c, T_b_c,
                                                     raillomer::NoiseModel::isotropic(2, 0.01)));
  }
  // Start 0.2 rad away and with the opposite sign: the sign-invariant residual accepts either.
  const Eigen::Vector3d start = -(randomRotation(rng, 0.2) * n_true);
  values.insert(L(0), start, raillomer::manifolds::unitVector());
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
  const Eigen::Vector3d n_est = values.vector(L(0));
  // Same direction up to sign, to 1e-8 rad.
  CHECK(n_est.cross(n_true).norm() < 1e-8);
  CHECK(std::abs(n_est.norm() - 1.0) < 1e-12);
}
