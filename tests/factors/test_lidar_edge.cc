// Tests of the LiDAR point-to-line factor (factors/lidar_edge.h, paper eq. 10).
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "autodiff_lidar.h"


#include "raillomer/factors/lidar_edge.h"
#include "raillomer/factors/lidar_point.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "lidar_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::test::pointInL;
using raillomer::test::randomPose;
using raillomer::test::randomVec;
using raillomer::test::rigExtrinsic;

using raillomer::FactorCostFunction;
using raillomer::NoiseModel;
using raillomer::Values;
using raillomer::factors::LidarEdgeFactor;
using raillomer::keys::X;

const raillomer::Key kExtrinsic = raillomer::E(0);

}  // namespace

TEST_CASE("lidar_edge residual is zero for a point on the line and its norm is eq. (10) off it", "[factors]") {
  std::mt19937_64 rng(11);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d T_w_b = randomPose(rng, 1.0, 20.0);
    const Eigen::Vector3d e1 = randomVec(rng, 10.0);
    const Eigen::Vector3d e2 = e1 + randomVec(rng, 1.0);
    const double s = std::uniform_real_distribution<double>(-2.0, 3.0)(rng);
    const Eigen::Vector3d on_line = e1 + s * (e2 - e1);
    const LidarEdgeFactor f(X(0), pointInL(T_w_b, T_b_l, on_line), e1, e2, T_b_l, NoiseModel::isotropic(2, 0.05));
    const auto x = raillomer::poseToAmbient(T_w_b);
    const double* params[] = {x.data()};
    Eigen::Vector2d r;
    REQUIRE(f.evaluate(params, r.data(), nullptr));
    // Rounding of ~1e2 m coordinates through two transforms: a few 1e-14 m; 1e-10 m is ample.
    CHECK(r.norm() < 1e-10);

    // Off the line: |r| equals the paper's d_eps = |(p-e1) x (p-e2)| / |e1-e2|.
    const Eigen::Vector3d off = on_line + randomVec(rng, 0.5);
    const LidarEdgeFactor g(X(0), pointInL(T_w_b, T_b_l, off), e1, e2, T_b_l, NoiseModel::isotropic(2, 0.05));
    REQUIRE(g.evaluate(params, r.data(), nullptr));
    const double d_eps = (off - e1).cross(off - e2).norm() / (e1 - e2).norm();
    CHECK(r.norm() == Approx(d_eps).margin(1e-10));
  }
}

TEST_CASE("lidar_edge analytic Jacobians match central differences at random points", "[factors]") {
  std::mt19937_64 rng(12);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  // Configurations: generic lines, lines along +z and -z (both branches of the Householder
  // tangent basis), a point exactly on its line (zero residual), and a far point (80 m range).
  struct Case {
    Eigen::Vector3d e1, e2, p_l;
  };
  std::vector<Case> cases;
  for (int i = 0; i < 3; ++i) cases.push_back({randomVec(rng, 10.0), randomVec(rng, 10.0), randomVec(rng, 5.0)});
  cases.push_back({Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(1, 2, 5), Eigen::Vector3d(0.3, -2.0, 1.0)});
  cases.push_back({Eigen::Vector3d(1, 2, 5), Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0.3, -2.0, 1.0)});
  cases.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 0)});
  cases.push_back({Eigen::Vector3d(80, 5, 1), Eigen::Vector3d(80, 6, 1.2), Eigen::Vector3d(80, -3, 0.5)});
  int points = 0;
  for (const Case& c : cases) {
    const Eigen::Isometry3d T_w_b = randomPose(rng, 1.0, 5.0);
    const LidarEdgeFactor fixed(X(0), c.p_l, c.e1, c.e2, T_b_l, NoiseModel::isotropic(2, 0.05));
    const LidarEdgeFactor est(X(0), kExtrinsic, c.p_l, c.e1, c.e2, NoiseModel::isotropic(2, 0.05));
    const Eigen::VectorXd x = raillomer::poseToAmbient(T_w_b);
    const Eigen::VectorXd e = raillomer::poseToAmbient(T_b_l);
    // Tangent sigma 0.05 (small rotations, ~3 deg) and 1.5 (large: rotations up to ~pi).
    for (double sigma : {0.05, 1.5}) {
      const auto r1 = raillomer::checkJacobiansAtRandomPoints(fixed, {x}, {sigma}, 10, 100 + points);
      INFO(r1.summary());
      REQUIRE(r1.ok);
      const auto r2 = raillomer::checkJacobiansAtRandomPoints(est, {x, e}, {sigma, sigma}, 10, 200 + points);
      INFO(r2.summary());
      REQUIRE(r2.ok);
      points += r1.points;
    }
  }
  CHECK(points >= 140);  // 7 configurations x 2 sigmas x 10 points per variant
}

TEST_CASE("lidar_edge rejects a line given by two coincident points", "[factors]") {
  const Eigen::Vector3d e(1.0, 2.0, 3.0);
  CHECK_THROWS_AS(LidarEdgeFactor(X(0), Eigen::Vector3d::Zero(), e, e, Eigen::Isometry3d::Identity(),
                                  NoiseModel::isotropic(2, 0.05)),
                  std::invalid_argument);
}

TEST_CASE("lidar_edge solve recovers a perturbed pose from point-to-line matches", "[factors]") {
  std::mt19937_64 rng(13);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  const Eigen::Isometry3d T_w_b = randomPose(rng, 0.7, 10.0);
  raillomer::FactorGraph graph;
  // 40 lines of random direction around the vehicle (poles, rails, wires), one point each.
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d e1 = T_w_b.translation() + randomVec(rng, 8.0);
    const Eigen::Vector3d e2 = e1 + randomVec(rng, 1.0);
    const Eigen::Vector3d p_w = e1 + std::uniform_real_distribution<double>(-1.0, 2.0)(rng) * (e2 - e1);
    graph.add(std::make_shared<LidarEdgeFactor>(X(0), pointInL(T_w_b, T_b_l, p_w), e1, e2, T_b_l,
                                                NoiseModel::isotropic(2, 0.05)));
  }
  Values values;
  Eigen::Isometry3d start = T_w_b;
  start.translation() += Eigen::Vector3d(0.3, -0.2, 0.15);
  start.linear() = start.linear() * raillomer::so3::exp<double>(Eigen::Vector3d(0.05, -0.04, 0.08));
  values.insertPose(X(0), start);
  raillomer::SolverOptions options;
  options.linear_solver = raillomer::LinearSolver::DenseQR;
  options.max_iterations = 50;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  const auto summary = graph.solve(values, options);
  INFO(summary.report);
  REQUIRE(summary.usable);
  const Eigen::Isometry3d est = values.pose(X(0));
  // Noise-free matches: the optimum is the truth; Gauss-Newton converges to ~1e-12, and 1e-8
  // (m, rad) leaves margin for the solver's stopping tolerances.
  CHECK((est.translation() - T_w_b.translation()).norm() < 1e-8);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_w_b.linear().transpose() * est.linear())).norm() < 1e-8);
}

TEST_CASE("lidar_edge solve recovers the extrinsic from known poses", "[factors]") {
  std::mt19937_64 rng(14);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  raillomer::FactorGraph graph;
  Values values;
  // Three known poses (held constant) seeing 20 lines each: only T_b_l is free.
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d T_w_b = randomPose(rng, 0.5, 10.0);
    values.insertPose(X(k), T_w_b);
    values.setConstant(X(k), true);
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d e1 = T_w_b.translation() + randomVec(rng, 8.0);
      const Eigen::Vector3d e2 = e1 + randomVec(rng, 1.0);
      const Eigen::Vector3d p_w = e1 + 0.5 * (e2 - e1);
      graph.add(std::make_shared<LidarEdgeFactor>(X(k), kExtrinsic, pointInL(T_w_b, T_b_l, p_w), e1, e2,
                                                  NoiseModel::isotropic(2, 0.05)));
    }
  }
  Eigen::Isometry3d start = T_b_l;
  start.translation() += Eigen::Vector3d(-0.1, 0.1, 0.05);
  start.linear() = start.linear() * raillomer::so3::exp<double>(Eigen::Vector3d(-0.03, 0.02, 0.05));
  values.insertPose(kExtrinsic, start);
  raillomer::SolverOptions options;
  options.linear_solver = raillomer::LinearSolver::DenseQR;
  options.max_iterations = 50;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  const auto summary = graph.solve(values, options);
  INFO(summary.report);
  REQUIRE(summary.usable);
  const Eigen::Isometry3d est = values.pose(kExtrinsic);
  // Noise-free: as above.
  CHECK((est.translation() - T_b_l.translation()).norm() < 1e-8);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_b_l.linear().transpose() * est.linear())).norm() < 1e-8);
}

// The benchmark compares FactorCostFunction(factor) with makeAutoDiff(factor); this proves both
// return the same whitened residual and, through each manifold's PlusJacobian, the same tangent
// Jacobian, so the timing compares equals.
TEST_CASE("lidar_edge AutoDiff reference equals the analytic factor", "[factors]") {
  std::mt19937_64 rng(15);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector3d e1 = randomVec(rng, 10.0);
    const Eigen::Vector3d e2 = e1 + randomVec(rng, 1.0);
    const Eigen::Vector3d p_l = randomVec(rng, 5.0);
    const Eigen::Isometry3d T_b_l = randomPose(rng, 0.3, 1.0);
    for (bool extrinsic : {false, true}) {
      std::shared_ptr<LidarEdgeFactor> f =
          extrinsic ? std::make_shared<LidarEdgeFactor>(X(0), kExtrinsic, p_l, e1, e2, NoiseModel::isotropic(2, 0.05))
                    : std::make_shared<LidarEdgeFactor>(X(0), p_l, e1, e2, T_b_l, NoiseModel::isotropic(2, 0.05));
      const FactorCostFunction analytic(f);
      std::unique_ptr<ceres::CostFunction> autodiff(raillomer::bench::makeAutoDiff(*f));
      const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(randomPose(rng, 1.5, 10.0));
      const Eigen::Matrix<double, 7, 1> e = raillomer::poseToAmbient(T_b_l);
      const double* params[] = {x.data(), e.data()};
      Eigen::Matrix<double, 2, 7, Eigen::RowMajor> Ja[2], Jd[2];
      double* ja[] = {Ja[0].data(), Ja[1].data()};
      double* jd[] = {Jd[0].data(), Jd[1].data()};
      Eigen::Vector2d ra, rd;
      REQUIRE(analytic.Evaluate(params, ra.data(), ja));
      REQUIRE(autodiff->Evaluate(params, rd.data(), jd));
      // Same arithmetic in a different order: agreement to ~1e-13 of |r| (<= 1e3 whitened).
      CHECK((ra - rd).norm() < 1e-10);
      for (int b = 0; b < f->numBlocks(); ++b) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
        f->manifold(b).PlusJacobian(params[b], P.data());
        // Tangent Jacobians of whitened residuals (entries up to ~1e3): 1e-8 absolute.
        CHECK((Ja[b] * P - Jd[b] * P).cwiseAbs().maxCoeff() < 1e-8);
      }
    }
  }
}

TEST_CASE("lidarPointInWorld Jacobians match central differences through the pose manifold", "[factors][lidar]") {
  // The geometry helper shared by the edge and plane factors (lidar_point.h). Step 1e-6 with
  // points at ~30 m: truncation and round-off stay below 1e-7, tolerance 1e-6 absolute.
  std::mt19937_64 rng(5);
  const auto& pose_manifold = *raillomer::manifolds::pose();
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(randomPose(rng, 1.0, 50.0));
    const Eigen::Matrix<double, 7, 1> e = raillomer::poseToAmbient(randomPose(rng, 0.2, 1.0));
    const Eigen::Vector3d p_l = randomVec(rng, 20.0);
    const auto pt = raillomer::factors::lidarPointInWorld(x.data(), e.data(), Eigen::Matrix3d::Identity(),
                                                          Eigen::Vector3d::Zero(), p_l, true, true);
    for (int block = 0; block < 2; ++block) {
      const Eigen::Matrix<double, 7, 1>& base = block == 0 ? x : e;
      Eigen::Matrix<double, 3, 6> numeric;
      for (int k = 0; k < 6; ++k) {
        Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
        Eigen::Matrix<double, 7, 1> xp, xm;
        d[k] = 1e-6;
        pose_manifold.Plus(base.data(), d.data(), xp.data());
        d[k] = -1e-6;
        pose_manifold.Plus(base.data(), d.data(), xm.data());
        const double* pose_p = block == 0 ? xp.data() : x.data();
        const double* pose_m = block == 0 ? xm.data() : x.data();
        const double* ext_p = block == 1 ? xp.data() : e.data();
        const double* ext_m = block == 1 ? xm.data() : e.data();
        const Eigen::Vector3d wp = raillomer::factors::lidarPointInWorld(pose_p, ext_p, Eigen::Matrix3d::Identity(),
                                                                         Eigen::Vector3d::Zero(), p_l, false, false).p_w;
        const Eigen::Vector3d wm = raillomer::factors::lidarPointInWorld(pose_m, ext_m, Eigen::Matrix3d::Identity(),
                                                                         Eigen::Vector3d::Zero(), p_l, false, false).p_w;
        numeric.col(k) = (wp - wm) / 2e-6;
      }
      const Eigen::Matrix<double, 3, 6>& analytic = block == 0 ? pt.J_pose : pt.J_extrinsic;
      INFO("trial " << trial << " block " << block);
      REQUIRE((analytic - numeric).cwiseAbs().maxCoeff() < 1e-6);
    }
  }
}
