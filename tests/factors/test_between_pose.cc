// Tests of the relative-pose factor (factors/between_pose.h): generic Jacobian check, exact
// and offset measurements, a small solve with a loop closure, and agreement with the AutoDiff
// reference the benchmark times.
#include <cmath>
#include <memory>
#include <random>
#include <vector>

// Ceres headers bring glog, whose CHECK() macro replaces Catch's CHECK (a failure would abort
// instead of being reported): this file uses REQUIRE only.
#include <ceres/autodiff_cost_function.h>

#include "autodiff_references.h"
#include "raillomer/factors/between_pose.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "solve_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using namespace raillomer;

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

// m, m, m, rad, rad, rad
const Eigen::Matrix<double, 6, 1> kSigmas =
    (Eigen::Matrix<double, 6, 1>() << 0.05, 0.05, 0.1, 0.01, 0.01, 0.02).finished();

}  // namespace

TEST_CASE("between_pose Jacobians pass the generic checker at small and large rotations", "[factors][between]") {
  std::mt19937_64 rng(501);
  struct Regime {
    const char* label;
    double base_rot_rad;   // attitude of the base poses (0: near identity)
    double rel_rot_rad;    // rotation of the measured T_i_j
    double point_sigma;    // tangent sigma of the random points around the base
  };
  // Small: everything near identity. Large: arbitrary attitudes, a 2 rad relative rotation, and
  // points spread 0.6 rad around the base, so residual angles reach ~2 rad (Jr^-1 far from I).
  const Regime regimes[] = {{"small", 0.0, 0.05, 0.02}, {"large", 2.0, 2.0, 0.6}};
  for (const Regime& reg : regimes) {
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::Isometry3d Ti = randomPose(rng, 50.0, reg.base_rot_rad);
      Eigen::Isometry3d T_m = randomPose(rng, 10.0, 0.0);
      const Eigen::Vector3d axis = randomPose(rng, 1.0, 0.0).translation().normalized();
      T_m.linear() = so3::exp<double>(Eigen::Vector3d(reg.rel_rot_rad * axis));
      const Eigen::Isometry3d Tj = Ti * T_m * randomPose(rng, 0.2, 0.05);
      factors::BetweenPoseFactor f(X(1), X(2), T_m, NoiseModel::diagonal(kSigmas));
      const JacobianCheckReport report = checkJacobiansAtRandomPoints(
          f, {Eigen::VectorXd(poseToAmbient(Ti)), Eigen::VectorXd(poseToAmbient(Tj))},
          {reg.point_sigma, reg.point_sigma}, 100, 502 + trial);
      INFO(reg.label << " trial " << trial << "\n" << report.summary());
      // Default tolerances (abs 1e-6, rel 1e-5): with |p_ij| ~ 10 m and residual angles below
      // ~2.5 rad the residual's third derivatives are O(10), so central differences (h = 1e-6)
      // are good to ~1e-9.
      REQUIRE(report.ok);
      REQUIRE(report.points == 100);
      REQUIRE(report.blocks.size() == 2);
      REQUIRE(report.blocks[0].key == X(1));
      REQUIRE(report.blocks[1].key == X(2));
    }
  }
}

TEST_CASE("between_pose residual is zero on an exact measurement and [R_m^T dp, -dtheta] off it",
          "[factors][between]") {
  std::mt19937_64 rng(503);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Isometry3d Ti = randomPose(rng, 100.0, 2.0);
    const Eigen::Isometry3d Tj = randomPose(rng, 100.0, 2.0);
    const Eigen::Isometry3d T_ij = Ti.inverse() * Tj;
    const Eigen::Matrix<double, 7, 1> xi = poseToAmbient(Ti), xj = poseToAmbient(Tj);
    const double* params[] = {xi.data(), xj.data()};
    Eigen::Matrix<double, 6, 1> r;
    factors::BetweenPoseFactor exact(X(0), X(1), T_ij, NoiseModel::diagonal(kSigmas));
    REQUIRE(exact.evaluate(params, r.data(), nullptr));
    // Positions ~100 m: round-off ~1e-13 m; rotations: ~1e-15 rad. 1e-9 allows for both.
    REQUIRE(r.norm() < 1e-9);

    // Measurement T_m = T_ij * [Exp(dtheta), dp]: R_m = R_ij Exp(dtheta), p_m = p_ij + R_ij dp, so
    //   r_theta = Log(Exp(-dtheta) R_ij^T R_ij) = -dtheta.
    const Eigen::Vector3d dtheta(0.1, -0.2, 0.05), dp(0.3, 0.1, -0.2);
    Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();
    offset.linear() = so3::exp<double>(dtheta);
    offset.translation() = dp;
    const Eigen::Isometry3d T_m = T_ij * offset;
    factors::BetweenPoseFactor off(X(0), X(1), T_m, NoiseModel::diagonal(kSigmas));
    REQUIRE(off.evaluate(params, r.data(), nullptr));
    // p_m = p_ij + R_ij dp, so r_p = R_m^T (-R_ij dp) = -Exp(-dtheta) dp.
    const Eigen::Vector3d expected_p = -so3::exp<double>(Eigen::Vector3d(-dtheta)) * dp;
    REQUIRE((r.head<3>() - expected_p).norm() < 1e-9);
    REQUIRE((r.tail<3>() + dtheta).norm() < 1e-12);
  }
}

TEST_CASE("between_pose chain with a loop closure: solve recovers the truth", "[factors][between]") {
  // Five poses, X(0) held constant (the gauge), consecutive between factors plus one loop
  // closure 0-4; start up to ~0.5 m and ~0.3 rad off.
  std::mt19937_64 rng(504);
  std::vector<Eigen::Isometry3d> truth;
  Eigen::Isometry3d cur = randomPose(rng, 5.0, 1.0);
  for (int i = 0; i < 5; ++i) {
    truth.push_back(cur);
    cur = cur * randomPose(rng, 5.0, 0.4);
  }
  FactorGraph g;
  Values v;
  const auto noise = NoiseModel::diagonal(kSigmas);
  for (int i = 0; i < 5; ++i) {
    if (i > 0)
      g.add(std::make_shared<factors::BetweenPoseFactor>(X(i - 1), X(i), truth[i - 1].inverse() * truth[i], noise));
    v.insertPose(X(i), i == 0 ? truth[0] : truth[i] * randomPose(rng, 0.3, 0.15));
  }
  g.add(std::make_shared<factors::BetweenPoseFactor>(X(0), X(4), truth[0].inverse() * truth[4], noise));
  v.setConstant(X(0), true);
  const SolveSummary s = g.solve(v, test::exactSolveOptions());
  INFO(s.report);
  REQUIRE(s.usable);
  for (int i = 0; i < 5; ++i) {
    INFO("pose " << i);
    // Exact measurements: the optimum is the truth; the converged solve reaches it to ~1e-9.
    REQUIRE((v.pose(X(i)).translation() - truth[i].translation()).norm() < 1e-6);  // m
    REQUIRE(rotationError(v.pose(X(i)), truth[i]) < 1e-6);                        // rad
  }
}

TEST_CASE("between_pose analytic and AutoDiff reference agree on residual and ambient Jacobians",
          "[factors][between]") {
  std::mt19937_64 rng(505);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Isometry3d Ti = randomPose(rng, 50.0, 2.0);
    const Eigen::Isometry3d Tj = Ti * randomPose(rng, 10.0, 1.0);
    // Measurement off the truth (residual angle up to ~1.5 rad), and exact at every 10th point
    // (zero residual: AutoDiff then goes through logQuat's small-angle branch).
    const Eigen::Isometry3d offset = i % 10 == 0 ? Eigen::Isometry3d::Identity() : randomPose(rng, 0.5, 0.5);
    const Eigen::Isometry3d T_m = Ti.inverse() * Tj * offset;
    auto f = std::make_shared<factors::BetweenPoseFactor>(X(0), X(1), T_m, NoiseModel::diagonal(kSigmas));
    const FactorCostFunction analytic(f);
    ceres::AutoDiffCostFunction<reference::BetweenPoseResidual, 6, 7, 7> autodiff(new reference::BetweenPoseResidual{
        Eigen::Quaterniond(T_m.rotation()), T_m.translation(), kSigmas.cwiseInverse()});
    const Eigen::Matrix<double, 7, 1> xi = poseToAmbient(Ti), xj = poseToAmbient(Tj);
    const double* params[] = {xi.data(), xj.data()};
    Eigen::Matrix<double, 6, 1> ra, rd;
    Eigen::Matrix<double, 6, 7, Eigen::RowMajor> Jai, Jaj, Jdi, Jdj;
    double* ja[] = {Jai.data(), Jaj.data()};
    double* jd[] = {Jdi.data(), Jdj.data()};
    REQUIRE(analytic.Evaluate(params, ra.data(), ja));
    REQUIRE(autodiff.Evaluate(params, rd.data(), jd));
    INFO("point " << i << "\nanalytic i\n" << Jai << "\nautodiff i\n" << Jdi << "\nanalytic j\n" << Jaj
                  << "\nautodiff j\n" << Jdj);
    // Same maths in a different order (matrix vs quaternion products): round-off only, on
    // whitened entries up to ~|p_ij|/sigma ~ 1e3, so 1e-10 relative to the entry size.
    REQUIRE((ra - rd).cwiseAbs().maxCoeff() < 1e-10 * (1.0 + rd.cwiseAbs().maxCoeff()));
    REQUIRE((Jai - Jdi).cwiseAbs().maxCoeff() < 1e-10 * (1.0 + Jdi.cwiseAbs().maxCoeff()));
    REQUIRE((Jaj - Jdj).cwiseAbs().maxCoeff() < 1e-10 * (1.0 + Jdj.cwiseAbs().maxCoeff()));
  }
}
