// Tests of the heading factor (factors/heading.h): generic Jacobian check, zero residual on exact
// data, the angle wrap, invariance to roll about the axis, and a small solve in which the heading
// factors fix the one rotation the position fixes leave free.
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

// Ceres headers bring glog, whose CHECK() macro replaces Catch's CHECK (a failure would abort
// instead of being reported): this file uses REQUIRE only.
#include <ceres/autodiff_cost_function.h>

#include "autodiff_references.h"
#include "raillomer/factors/heading.h"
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

// The forward axis of the odometer frames the rigs use (x of B, and a mounting turned by 90 deg
// and tilted), and an arbitrary non-unit one.
const std::vector<Eigen::Vector3d> kAxes{Eigen::Vector3d::UnitX(), Eigen::Vector3d(0.0, -1.0, 0.05),
                                         Eigen::Vector3d(2.0, 1.0, -0.5)};
constexpr double kSigma = 0.002;  // rad: the straight-track sigma OLIS ships

// Length of the horizontal part of the unit axis in W: the heading is well defined when it is
// not small.
double horizontalLength(const Eigen::Isometry3d& T, const Eigen::Vector3d& axis) {
  return (T.linear() * axis.normalized()).head<2>().norm();
}

double residualAt(const factors::HeadingFactor& f, const Eigen::Isometry3d& T) { return test::scalarResidualAt(f, T); }

}  // namespace

TEST_CASE("heading Jacobians pass the generic checker at small and large rotations", "[factors][heading]") {
  std::mt19937_64 rng(901);
  for (const Eigen::Vector3d& axis : kAxes) {
    for (double rot_sigma : {0.05, 0.5}) {
      // Base attitudes anywhere but with the axis well away from vertical (|d_xy| > 0.5), and
      // the reference 0.3 rad from the base heading: the residual stays away from the wrap at
      // +-pi at every sampled point (0.3 + 3 x 0.5 rad < pi), where it is not differentiable.
      Eigen::Isometry3d base;
      do {
        base = randomPose(rng, 100.0, 2.0);
      } while (horizontalLength(base, axis) < 0.5);
      const double ref = factors::headingOf(base.linear(), axis) + 0.3;
      factors::HeadingFactor f(X(2), axis, ref, NoiseModel::isotropic(1, kSigma));
      INFO("axis " << axis.transpose());
      // Default tolerances (abs 1e-6, rel 1e-5; jacobian_checker.h): atan2 of a unit vector
      // whose horizontal part is >= ~0.1 at the sampled points has curvature <= ~1e2, so
      // central differences are good to ~1e-8.
      test::requirePoseJacobiansPass(f, X(2), base, rot_sigma, 902);
    }
  }
}

TEST_CASE("heading residual is zero on exact data, the offset otherwise, and wraps", "[factors][heading]") {
  std::mt19937_64 rng(903);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d& axis = kAxes[i % kAxes.size()];
    const Eigen::Isometry3d T = randomPose(rng, 1000.0, 2.0);
    if (horizontalLength(T, axis) < 0.1) continue;
    const double psi = factors::headingOf(T.linear(), axis);
    factors::HeadingFactor exact(X(0), axis, psi, NoiseModel::isotropic(1, kSigma));
    // atan2 of the same numbers: exact to round-off.
    REQUIRE(std::abs(residualAt(exact, T)) < 1e-12);
    // The same reference given 2 pi k away: the same residual (wrap).
    factors::HeadingFactor turned(X(0), axis, psi + 4.0 * M_PI, NoiseModel::isotropic(1, kSigma));
    REQUIRE(std::abs(residualAt(turned, T)) < 1e-12);
    // A reference off by e gives r = -e; whitened r / sigma.
    const double e = u(rng);
    factors::HeadingFactor off(X(0), axis, psi + e, NoiseModel::isotropic(1, kSigma));
    REQUIRE(std::abs(residualAt(off, T) + e) < 1e-12);
    const Eigen::Matrix<double, 7, 1> x = poseToAmbient(T);
    const double* params[] = {x.data()};
    double rw = NAN;
    REQUIRE(off.evaluateWhitened(params, &rw, nullptr));
    REQUIRE(std::abs(rw + e / kSigma) < 1e-9);
    // Turning the body about W's z by a changes the heading by a, wrapped into (-pi, pi].
    const double a = 3.0;
    Eigen::Isometry3d Tz = T;
    Tz.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
    const double r = residualAt(exact, Tz);
    REQUIRE(std::abs(r - a) < 1e-9);
    Tz.linear() = Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
    REQUIRE(std::abs(residualAt(exact, Tz) + a) < 1e-9);
    // Roll about the axis itself leaves the heading unchanged.
    Eigen::Isometry3d Tr = T;
    Tr.linear() = T.linear() * Eigen::AngleAxisd(0.7, axis.normalized()).toRotationMatrix();
    REQUIRE(std::abs(residualAt(exact, Tr)) < 1e-9);
  }
  // The wrap itself: x - y lands in (-pi, pi].
  REQUIRE(factors::angleDifference(M_PI, -M_PI) == 0.0);
  REQUIRE(std::abs(factors::angleDifference(3.0, -3.0) - (6.0 - 2.0 * M_PI)) < 1e-15);
  REQUIRE(factors::angleDifference(-M_PI, 0.0) == M_PI);
}

TEST_CASE("heading factor rejects bad input and a vertical axis", "[factors][heading]") {
  REQUIRE_THROWS_AS(factors::HeadingFactor(X(0), Eigen::Vector3d::Zero(), 0.0, NoiseModel::isotropic(1, kSigma)),
                    std::invalid_argument);
  REQUIRE_THROWS_AS(factors::HeadingFactor(X(0), Eigen::Vector3d(NAN, 0.0, 0.0), 0.0, NoiseModel::isotropic(1, kSigma)),
                    std::invalid_argument);
  REQUIRE_THROWS_AS(factors::HeadingFactor(X(0), Eigen::Vector3d::UnitX(), INFINITY, NoiseModel::isotropic(1, kSigma)),
                    std::invalid_argument);
  // The body axis z of B points up at the identity: no heading, evaluate() says so.
  factors::HeadingFactor up(X(0), Eigen::Vector3d::UnitZ(), 0.0, NoiseModel::isotropic(1, kSigma));
  const Eigen::Matrix<double, 7, 1> x = poseToAmbient(Eigen::Isometry3d::Identity());
  const double* params[] = {x.data()};
  double r = 0.0;
  REQUIRE_FALSE(up.evaluate(params, &r, nullptr));
}

TEST_CASE("heading factors fix the rotation that two position fixes leave free: solve recovers the truth",
          "[factors][heading]") {
  // Five poses along a curve (0.2 rad of yaw per step), exact between factors, GNSS-like fixes
  // of pose 0 and pose 4 only. The fixes leave the rotation of the whole chain about the chord
  // p0-p4 free; the forward axes are not along the chord, so the heading factors fix it.
  std::mt19937_64 rng(904);
  const Eigen::Vector3d axis = kAxes[0];
  std::vector<Eigen::Isometry3d> truth;
  Eigen::Isometry3d cur = randomPose(rng, 10.0, 0.05);
  for (int i = 0; i < 5; ++i) {
    truth.push_back(cur);
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    step.translation() = Eigen::Vector3d(8.0, 0.0, 0.1);
    step.linear() = so3::exp<double>(Eigen::Vector3d(0.0, 0.0, 0.2));
    cur = cur * step;
  }
  test::requireFactorFixesTheFreeDirection(
      truth, [](int i) { return i == 0 || i == 4; },
      [&](int i) -> FactorPtr {
        return std::make_shared<factors::HeadingFactor>(X(i), axis, factors::headingOf(truth[i].linear(), axis),
                                                        NoiseModel::isotropic(1, kSigma));
      },
      // Start ~0.1 m and ~0.05 rad per axis off.
      [&](int i) { return truth[i] * randomPose(rng, 0.1, 0.05); });
}

TEST_CASE("heading analytic and AutoDiff reference agree on residual and ambient Jacobian", "[factors][heading]") {
  // The pair bench_graph_factors times. References on both sides of the wrap at +-pi included.
  std::mt19937_64 rng(905);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d& axis = kAxes[i % kAxes.size()];
    const Eigen::Isometry3d T = randomPose(rng, 50.0, 2.0);
    if (horizontalLength(T, axis) < 0.1) continue;
    const double ref = factors::headingOf(T.linear(), axis) + u(rng) + (i % 2 ? 2.0 * M_PI : 0.0);
    auto f = std::make_shared<factors::HeadingFactor>(X(0), axis, ref, NoiseModel::isotropic(1, kSigma));
    const FactorCostFunction analytic(f);
    ceres::AutoDiffCostFunction<reference::HeadingResidual, 1, 7> autodiff(
        new reference::HeadingResidual{axis.normalized(), ref, 1.0 / kSigma});
    INFO("point " << i);
    // Same arithmetic up to the order of operations; whitened entries up to ~1/(0.1 sigma) = 5e3,
    // so 1e-10 relative to the entry size.
    test::requireSameOnPose<1>(analytic, autodiff, poseToAmbient(T));
  }
}
