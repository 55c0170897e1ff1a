// Tests of the GNSS position factor with lever arm (factors/gnss_position.h):
// generic Jacobian check, exact-measurement residual, a small solve, and agreement with the
// AutoDiff reference the benchmark times.
#include <cmath>
#include <memory>
#include <random>
#include <vector>

// Ceres headers bring glog, whose CHECK() macro replaces Catch's CHECK (a failure would abort
// instead of being reported): this file uses REQUIRE only.
#include <ceres/autodiff_cost_function.h>

#include "autodiff_references.h"
#include "raillomer/factors/between_pose.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "solve_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using namespace raillomer;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Eigen::Isometry3d randomPose(std::mt19937_64& rng, double pos_sigma_m, double rot_sigma_rad) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = pos_sigma_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
  T.linear() = so3::exp<double>(rot_sigma_rad * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  return T;
}

double rotationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return so3::log<double>(Eigen::Matrix3d(a.linear().transpose() * b.linear())).norm();
}

const Eigen::Vector3d kSigmas(0.02, 0.02, 0.05);  // m, horizontal / vertical fix noise

// Lever arms: none, a roof antenna, and a long one (10 m, the rotation Jacobian scales with it).
const std::vector<Eigen::Vector3d> kLeverArms{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.5, -0.3, 1.8),
                                              Eigen::Vector3d(-10.0, 2.0, 3.0)};

}  // namespace

TEST_CASE("gnss_position Jacobians pass the generic checker at small and large rotations", "[factors][gnss]") {
  std::mt19937_64 rng(401);
  for (const Eigen::Vector3d& lever : kLeverArms) {
    // Small rotations: linearization points within ~0.05 rad of identity.
    // Large rotations: any attitude (base point itself random, 1.5 rad sigma around it).
    for (double rot_sigma : {0.05, 1.5}) {
      const Eigen::Isometry3d base = randomPose(rng, 100.0, rot_sigma < 1.0 ? 0.0 : 2.0);
      const Eigen::Vector3d z = base * lever + Eigen::Vector3d(1.0, -2.0, 0.5);
      factors::GnssPositionFactor f(X(3), z, lever, NoiseModel::diagonal(kSigmas));
      const JacobianCheckReport report = checkJacobiansAtRandomPoints(
          f, {Eigen::VectorXd(poseToAmbient(base))}, {rot_sigma}, 100, 402);
      INFO("lever " << lever.transpose() << " sigma " << rot_sigma << "\n" << report.summary());
      // Default tolerances (abs 1e-6, rel 1e-5; see jacobian_checker.h): the residual is
      // smooth with curvature |p_ant| <= 11 m, so central differences are good to ~1e-8.
      REQUIRE(report.ok);
      REQUIRE(report.points == 100);
      REQUIRE(report.blocks.size() == 1);
      REQUIRE(report.blocks[0].key == X(3));
    }
  }
}

TEST_CASE("gnss_position residual is zero on an exact fix and equals the fix offset otherwise", "[factors][gnss]") {
  std::mt19937_64 rng(403);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Isometry3d T = randomPose(rng, 1000.0, 2.0);
    const Eigen::Vector3d& lever = kLeverArms[i % kLeverArms.size()];
    const Eigen::Vector3d z = T * lever;  // exact antenna position in W
    factors::GnssPositionFactor exact(X(0), z, lever, NoiseModel::diagonal(kSigmas));
    const Eigen::Matrix<double, 7, 1> x = poseToAmbient(T);
    const double* params[] = {x.data()};
    Eigen::Vector3d r;
    REQUIRE(exact.evaluate(params, r.data(), nullptr));
    // Positions up to ~3 km: round-off of a few ulp of 3e3 m, i.e. ~1e-12 m; 1e-9 m allows it.
    REQUIRE(r.norm() < 1e-9);
    // A fix displaced by e gives r = -e (residual = predicted - measured), whitened by 1/sigma.
    const Eigen::Vector3d e(0.3, -0.1, 0.2);
    factors::GnssPositionFactor off(X(0), z + e, lever, NoiseModel::diagonal(kSigmas));
    REQUIRE(off.evaluate(params, r.data(), nullptr));
    REQUIRE((r + e).norm() < 1e-9);
    REQUIRE(off.evaluateWhitened(params, r.data(), nullptr));
    REQUIRE((r + e.cwiseQuotient(kSigmas)).norm() < 1e-7);
  }
}

TEST_CASE("gnss_position with lever arm and between factors: solve recovers the truth", "[factors][gnss]") {
  // Six poses along a curve; every pose has a GNSS fix of a roof antenna, consecutive poses a
  // between factor. The lever arm makes attitude observable through GNSS too.
  std::mt19937_64 rng(404);
  const Eigen::Vector3d lever(0.5, -0.3, 1.8);
  std::vector<Eigen::Isometry3d> truth;
  Eigen::Isometry3d cur = randomPose(rng, 10.0, 1.0);
  for (int i = 0; i < 6; ++i) {
    truth.push_back(cur);
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    step.translation() = Eigen::Vector3d(8.0, 0.5, 0.1);
    step.linear() = so3::exp<double>(Eigen::Vector3d(0.01, 0.02, 0.2));
    cur = cur * step;
  }
  FactorGraph g;
  Values v;
  for (int i = 0; i < 6; ++i) {
    g.add(std::make_shared<factors::GnssPositionFactor>(X(i), truth[i] * lever, lever, NoiseModel::diagonal(kSigmas)));
    if (i > 0)
      g.add(std::make_shared<factors::BetweenPoseFactor>(X(i - 1), X(i), truth[i - 1].inverse() * truth[i],
                                                         NoiseModel::isotropic(6, 0.05)));
    // Start 0.5 m and ~0.35 rad (20 deg) off on average.
    v.insertPose(X(i), truth[i] * randomPose(rng, 0.3, 0.2));
  }
  const SolveSummary s = g.solve(v, test::exactSolveOptions());
  INFO(s.report);
  REQUIRE(s.usable);
  for (int i = 0; i < 6; ++i) {
    INFO("pose " << i);
    // Exact measurements: the optimum is the truth; the converged solve reaches it to ~1e-9.
    REQUIRE((v.pose(X(i)).translation() - truth[i].translation()).norm() < 1e-6);  // m
    REQUIRE(rotationError(v.pose(X(i)), truth[i]) < 1e-6);                        // rad
  }
}

TEST_CASE("gnss_position analytic and AutoDiff reference agree on residual and ambient Jacobian", "[factors][gnss]") {
  std::mt19937_64 rng(405);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Isometry3d T = randomPose(rng, 50.0, 2.0);
    const Eigen::Vector3d& lever = kLeverArms[i % kLeverArms.size()];
    const Eigen::Vector3d z = T * lever + randomPose(rng, 1.0, 0.0).translation();
    auto f = std::make_shared<factors::GnssPositionFactor>(X(0), z, lever, NoiseModel::diagonal(kSigmas));
    const FactorCostFunction analytic(f);
    ceres::AutoDiffCostFunction<reference::GnssPositionResidual, 3, 7> autodiff(
        new reference::GnssPositionResidual{z, lever, kSigmas.cwiseInverse()});
    const Eigen::Matrix<double, 7, 1> x = poseToAmbient(T);
    const double* params[] = {x.data()};
    Eigen::Vector3d ra, rd;
    Eigen::Matrix<double, 3, 7, Eigen::RowMajor> Ja, Jd;
    double* ja[] = {Ja.data()};
    double* jd[] = {Jd.data()};
    REQUIRE(analytic.Evaluate(params, ra.data(), ja));
    REQUIRE(autodiff.Evaluate(params, rd.data(), jd));
    INFO("point " << i << "\nanalytic\n" << Ja << "\nautodiff\n" << Jd);
    // Same arithmetic up to the order of operations; whitened entries up to ~|p_ant|/sigma ~ 5e2,
    // so 1e-10 relative to the entry size (never below 1e-10 absolute).
    REQUIRE((ra - rd).cwiseAbs().maxCoeff() < 1e-10 * (1.0 + rd.cwiseAbs().maxCoeff()));
    REQUIRE((Ja - Jd).cwiseAbs().maxCoeff() < 1e-10 * (1.0 + Jd.cwiseAbs().maxCoeff()));
  }
}
