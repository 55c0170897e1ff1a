// Tests of the cross-level factor (factors/cross_level.h): generic Jacobian check, zero residual
// on exact data and the offset otherwise, what it does and does not see (roll about the track
// axis, not yaw or grade), the lateral-axis helper, bad input, a small solve in which the
// cross-level factors fix the roll that position fixes leave free, and the AutoDiff reference
// the benchmark times.
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

// Ceres headers bring glog, whose CHECK() macro replaces Catch's CHECK (a failure would abort
// instead of being reported): this file uses REQUIRE only.
#include <ceres/autodiff_cost_function.h>

#include "autodiff_references.h"
#include "raillomer/factors/cross_level.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/so3.h"
#include "lidar_test_util.h"
#include "solve_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using namespace raillomer;

// Position sigma first, as the other factor tests write it (lidar_test_util.h takes rotation first).
Eigen::Isometry3d randomPose(std::mt19937_64& rng, double pos_sigma_m, double rot_sigma_rad) {
  return test::randomPose(rng, rot_sigma_rad, pos_sigma_m);
}

// Lateral axes in B: the longitudinal rig's left (y of B), the lateral rig's (x of B), and an
// arbitrary non-unit one.
const std::vector<Eigen::Vector3d> kAxes{Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX(),
                                         Eigen::Vector3d(0.5, 2.0, -0.3)};
constexpr double kSigma = 0.004;  // rad: twice the rail detection's 2 mrad floor, as OLIS weights it

double residualAt(const factors::CrossLevelFactor& f, const Eigen::Isometry3d& T) { return test::scalarResidualAt(f, T); }

}  // namespace

TEST_CASE("cross-level Jacobians pass the generic checker at small and large rotations", "[factors][cross_level]") {
  std::mt19937_64 rng(911);
  for (const Eigen::Vector3d& axis : kAxes) {
    for (double rot_sigma : {0.05, 0.5, 2.0}) {
      const Eigen::Isometry3d base = randomPose(rng, 100.0, 2.0);
      const double ref = 0.3 * std::tanh(factors::crossLevelOf(base.linear(), axis));  // any value in (-1, 1)
      factors::CrossLevelFactor f(X(3), axis, ref, NoiseModel::isotropic(1, kSigma));
      INFO("axis " << axis.transpose());
      // Default tolerances (abs 1e-6, rel 1e-5; jacobian_checker.h): the residual is a component
      // of a rotated unit vector, curvature <= 1, so central differences are good to ~1e-9.
      test::requirePoseJacobiansPass(f, X(3), base, rot_sigma, 912);
    }
  }
}

TEST_CASE("cross-level residual is zero on exact data, the offset otherwise, and sees roll only",
          "[factors][cross_level]") {
  std::mt19937_64 rng(913);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d& axis = kAxes[i % kAxes.size()];
    const Eigen::Isometry3d T = randomPose(rng, 1000.0, 2.0);
    const double c = factors::crossLevelOf(T.linear(), axis);
    REQUIRE(std::abs(c - (T.linear() * axis.normalized()).z()) < 1e-15);
    factors::CrossLevelFactor exact(X(0), axis, c, NoiseModel::isotropic(1, kSigma));
    REQUIRE(std::abs(residualAt(exact, T)) < 1e-15);
    // A reference off by e gives r = -e; whitened r / sigma.
    const double e = u(rng) * (1.0 - std::abs(c));
    factors::CrossLevelFactor off(X(0), axis, c + e, NoiseModel::isotropic(1, kSigma));
    REQUIRE(std::abs(residualAt(off, T) + e) < 1e-15);
    const Eigen::Matrix<double, 7, 1> x = poseToAmbient(T);
    const double* params[] = {x.data()};
    double rw = NAN;
    REQUIRE(off.evaluateWhitened(params, &rw, nullptr));
    REQUIRE(std::abs(rw + e / kSigma) < 1e-10);
    // Turning the body about W's z (yaw) or moving it leaves the residual unchanged.
    Eigen::Isometry3d Tz = T;
    Tz.linear() = Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
    Tz.translation() += Eigen::Vector3d(30.0, -4.0, 2.0);
    REQUIRE(std::abs(residualAt(exact, Tz)) < 1e-12);
    // Rotating about the lateral axis itself (the grade of the track) leaves it unchanged too.
    Eigen::Isometry3d Tg = T;
    Tg.linear() = T.linear() * Eigen::AngleAxisd(0.4, axis.normalized()).toRotationMatrix();
    REQUIRE(std::abs(residualAt(exact, Tg)) < 1e-12);
  }
  // A level track: B's y the left axis of a body at roll a (about x), any yaw and grade, gives
  // c = sin(a), the height difference of the rails over their distance.
  for (double roll : {-0.05, 0.0, 0.002, 0.1}) {
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(-0.01, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    REQUIRE(std::abs(factors::crossLevelOf(R, Eigen::Vector3d::UnitY()) - std::sin(roll) * std::cos(-0.01)) < 1e-15);
  }
}

TEST_CASE("plane lateral axis: unit, across the track, pointing left; bad input is refused",
          "[factors][cross_level]") {
  // A plane tilted 0.03 rad about x, the rails along x with a 0.01 rad grade inside the plane.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d n = R * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d t = 3.0 * (R * Eigen::Vector3d(std::cos(0.01), 0.0, std::sin(0.01)));
  const Eigen::Vector3d l = factors::planeLateralAxis(n, t);
  REQUIRE(std::abs(l.norm() - 1.0) < 1e-15);
  REQUIRE(std::abs(l.dot(n)) < 1e-15);
  REQUIRE(std::abs(l.dot(t)) < 1e-14);
  REQUIRE((l - R * Eigen::Vector3d::UnitY()).norm() < 1e-12);  // left
  REQUIRE_THROWS_AS(factors::planeLateralAxis(n, 2.0 * n), std::invalid_argument);
  REQUIRE_THROWS_AS(factors::planeLateralAxis(n, Eigen::Vector3d(NAN, 0.0, 0.0)), std::invalid_argument);
  REQUIRE_THROWS_AS(factors::CrossLevelFactor(X(0), Eigen::Vector3d::Zero(), 0.0, NoiseModel::isotropic(1, kSigma)),
                    std::invalid_argument);
  REQUIRE_THROWS_AS(
      factors::CrossLevelFactor(X(0), Eigen::Vector3d(0.0, INFINITY, 0.0), 0.0, NoiseModel::isotropic(1, kSigma)),
      std::invalid_argument);
  REQUIRE_THROWS_AS(factors::CrossLevelFactor(X(0), Eigen::Vector3d::UnitY(), 1.0, NoiseModel::isotropic(1, kSigma)),
                    std::invalid_argument);
  REQUIRE_THROWS_AS(factors::CrossLevelFactor(X(0), Eigen::Vector3d::UnitY(), NAN, NoiseModel::isotropic(1, kSigma)),
                    std::invalid_argument);
}

TEST_CASE("cross-level factors fix the roll that position fixes along a straight leave free: solve recovers the truth",
          "[factors][cross_level]") {
  // Five poses along a straight with a grade, a small roll each, exact between factors, and
  // position fixes of every pose: all on one line, so the rotation of the whole chain about that
  // line (the roll) is free. The cross-level factors fix it.
  std::mt19937_64 rng(914);
  const Eigen::Vector3d lateral = Eigen::Vector3d::UnitY();
  std::vector<Eigen::Isometry3d> truth;
  for (int i = 0; i < 5; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.01, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.001 * i, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(3.0, 1.0, 0.5) + 8.0 * i * (T.linear() * Eigen::Vector3d::UnitX());
    truth.push_back(T);
  }
  test::requireFactorFixesTheFreeDirection(
      truth, [](int) { return true; },
      [&](int i) -> FactorPtr {
        return std::make_shared<factors::CrossLevelFactor>(
            X(i), lateral, factors::crossLevelOf(truth[i].linear(), lateral), NoiseModel::isotropic(1, kSigma));
      },
      // Start ~0.1 m and ~0.05 rad per axis off.
      [&](int i) { return truth[i] * randomPose(rng, 0.1, 0.05); });
}

TEST_CASE("cross-level analytic and AutoDiff reference agree on residual and ambient Jacobian",
          "[factors][cross_level]") {
  // The pair bench_graph_factors times.
  std::mt19937_64 rng(915);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d axis = kAxes[i % kAxes.size()].normalized();
    const Eigen::Isometry3d T = randomPose(rng, 50.0, 2.0);
    const double ref = 0.8 * factors::crossLevelOf(T.linear(), axis) + u(rng);
    auto f = std::make_shared<factors::CrossLevelFactor>(X(0), axis, ref, NoiseModel::isotropic(1, kSigma));
    const FactorCostFunction analytic(f);
    ceres::AutoDiffCostFunction<reference::CrossLevelResidual, 1, 7> autodiff(
        new reference::CrossLevelResidual{axis, ref, 1.0 / kSigma});
    INFO("point " << i);
    // Same arithmetic up to the order of operations; whitened entries up to 1/sigma = 250.
    test::requireSameOnPose<1>(analytic, autodiff, poseToAmbient(T));
  }
}
