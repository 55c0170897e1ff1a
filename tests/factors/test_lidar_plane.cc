// Tests of the LiDAR point-to-plane factor (factors/lidar_plane.h, paper eq. 11).
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "autodiff_lidar.h"


#include "raillomer/factors/lidar_plane.h"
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
using raillomer::factors::LidarPlaneFactor;
using raillomer::keys::X;

const raillomer::Key kExtrinsic = raillomer::E(0);

// A random plane (unit normal n, offset d) and a point on it.
void randomPlane(std::mt19937_64& rng, Eigen::Vector3d* n, double* d, Eigen::Vector3d* on_plane) {
  *n = randomVec(rng, 1.0).normalized();
  const Eigen::Vector3d x0 = randomVec(rng, 8.0);
  *d = -n->dot(x0);
  const Eigen::Vector3d t = randomVec(rng, 3.0);
  *on_plane = x0 + t - n->dot(t) * *n;
}

raillomer::SolverOptions tightOptions() {
  raillomer::SolverOptions options;
  options.linear_solver = raillomer::LinearSolver::DenseQR;
  options.max_iterations = 50;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  return options;
}

}  // namespace

TEST_CASE("lidar_plane residual is zero on the plane and equals eq. (11) off it", "[factors]") {
  std::mt19937_64 rng(21);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d T_w_b = randomPose(rng, 1.0, 20.0);
    // Three map points define the plane as in eq. (11).
    const Eigen::Vector3d rho1 = randomVec(rng, 10.0), rho2 = rho1 + randomVec(rng, 1.0),
                          rho3 = rho1 + randomVec(rng, 1.0);
    const Eigen::Vector3d cross = (rho1 - rho2).cross(rho1 - rho3);
    // Not unit on purpose (the factor normalizes): scale by 3.
    const Eigen::Vector3d n = 3.0 * cross.normalized();
    const double d = -n.dot(rho1);
    const Eigen::Vector3d on_plane = rho1 + 0.3 * (rho2 - rho1) + 0.6 * (rho3 - rho1);
    const auto x = raillomer::poseToAmbient(T_w_b);
    const double* params[] = {x.data()};
    double r = 0.0;
    const LidarPlaneFactor f(X(0), pointInL(T_w_b, T_b_l, on_plane), n, d, T_b_l, NoiseModel::isotropic(1, 0.05));
    REQUIRE(f.evaluate(params, &r, nullptr));
    // Rounding of ~1e2 m coordinates: ~1e-14 m; 1e-10 m is ample.
    CHECK(std::abs(r) < 1e-10);
    const Eigen::Vector3d off = on_plane + randomVec(rng, 0.5);
    const LidarPlaneFactor g(X(0), pointInL(T_w_b, T_b_l, off), n, d, T_b_l, NoiseModel::isotropic(1, 0.05));
    REQUIRE(g.evaluate(params, &r, nullptr));
    const double d_rho = (off - rho1).dot(cross) / cross.norm();  // eq. (11), signed
    CHECK(r == Approx(d_rho).margin(1e-10));
  }
}

TEST_CASE("lidar_plane analytic Jacobians match central differences at random points", "[factors]") {
  std::mt19937_64 rng(22);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  struct Case {
    Eigen::Vector3d n;
    double d;
    Eigen::Vector3d p_l;
  };
  std::vector<Case> cases;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d n, on;
    double d = 0.0;
    randomPlane(rng, &n, &d, &on);
    cases.push_back({n, d, randomVec(rng, 5.0)});
  }
  cases.push_back({Eigen::Vector3d(0, 0, 1), 1.8, Eigen::Vector3d(5.0, 0.2, -1.8)});   // track bed below
  cases.push_back({Eigen::Vector3d(0, 0, -1), -1.8, Eigen::Vector3d(5.0, 0.2, -1.8)}); // same, flipped
  cases.push_back({Eigen::Vector3d(1, 0, 0), -80.0, Eigen::Vector3d(80.0, -3.0, 0.5)}); // far wall
  int points = 0;
  for (const Case& c : cases) {
    const Eigen::Isometry3d T_w_b = randomPose(rng, 1.0, 5.0);
    const LidarPlaneFactor fixed(X(0), c.p_l, c.n, c.d, T_b_l, NoiseModel::isotropic(1, 0.05));
    const LidarPlaneFactor est(X(0), kExtrinsic, c.p_l, c.n, c.d, NoiseModel::isotropic(1, 0.05));
    const Eigen::VectorXd x = raillomer::poseToAmbient(T_w_b);
    const Eigen::VectorXd e = raillomer::poseToAmbient(T_b_l);
    // Tangent sigma 0.05 (small rotations) and 1.5 (large, up to ~pi).
    for (double sigma : {0.05, 1.5}) {
      const auto r1 = raillomer::checkJacobiansAtRandomPoints(fixed, {x}, {sigma}, 10, 300 + points);
      INFO(r1.summary());
      REQUIRE(r1.ok);
      const auto r2 = raillomer::checkJacobiansAtRandomPoints(est, {x, e}, {sigma, sigma}, 10, 400 + points);
      INFO(r2.summary());
      REQUIRE(r2.ok);
      points += r1.points;
    }
  }
  CHECK(points >= 120);  // 6 configurations x 2 sigmas x 10 points per variant
}

TEST_CASE("lidar_plane rejects a zero normal", "[factors]") {
  CHECK_THROWS_AS(LidarPlaneFactor(X(0), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 1.0,
                                   Eigen::Isometry3d::Identity(), NoiseModel::isotropic(1, 0.05)),
                  std::invalid_argument);
}

TEST_CASE("lidar_plane solve recovers a perturbed pose from point-to-plane matches", "[factors]") {
  std::mt19937_64 rng(23);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  const Eigen::Isometry3d T_w_b = randomPose(rng, 0.7, 10.0);
  raillomer::FactorGraph graph;
  // 12 planes of random orientation, 5 points each (60 scalar constraints on 6 DoF).
  for (int i = 0; i < 12; ++i) {
    Eigen::Vector3d n, on;
    double d = 0.0;
    randomPlane(rng, &n, &d, &on);
    d -= n.dot(T_w_b.translation());  // move the plane near the vehicle
    for (int j = 0; j < 5; ++j) {
      Eigen::Vector3d t = randomVec(rng, 3.0);
      const Eigen::Vector3d p_w = on + T_w_b.translation() + t - n.dot(t) * n;
      graph.add(std::make_shared<LidarPlaneFactor>(X(0), pointInL(T_w_b, T_b_l, p_w), n, d, T_b_l,
                                                   NoiseModel::isotropic(1, 0.05)));
    }
  }
  Values values;
  Eigen::Isometry3d start = T_w_b;
  start.translation() += Eigen::Vector3d(0.3, -0.2, 0.15);
  start.linear() = start.linear() * raillomer::so3::exp<double>(Eigen::Vector3d(0.05, -0.04, 0.08));
  values.insertPose(X(0), start);
  const auto summary = graph.solve(values, tightOptions());
  INFO(summary.report);
  REQUIRE(summary.usable);
  const Eigen::Isometry3d est = values.pose(X(0));
  // Noise-free matches: the optimum is the truth; 1e-8 (m, rad) leaves margin for the
  // solver's stopping tolerances.
  CHECK((est.translation() - T_w_b.translation()).norm() < 1e-8);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_w_b.linear().transpose() * est.linear())).norm() < 1e-8);
}

TEST_CASE("lidar_plane solve recovers the extrinsic from known poses", "[factors]") {
  std::mt19937_64 rng(24);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  raillomer::FactorGraph graph;
  Values values;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d T_w_b = randomPose(rng, 0.5, 10.0);
    values.insertPose(X(k), T_w_b);
    values.setConstant(X(k), true);
    for (int i = 0; i < 8; ++i) {
      Eigen::Vector3d n, on;
      double d = 0.0;
      randomPlane(rng, &n, &d, &on);
      d -= n.dot(T_w_b.translation());
      for (int j = 0; j < 3; ++j) {
        Eigen::Vector3d t = randomVec(rng, 3.0);
        const Eigen::Vector3d p_w = on + T_w_b.translation() + t - n.dot(t) * n;
        graph.add(std::make_shared<LidarPlaneFactor>(X(k), kExtrinsic, pointInL(T_w_b, T_b_l, p_w), n, d,
                                                     NoiseModel::isotropic(1, 0.05)));
      }
    }
  }
  Eigen::Isometry3d start = T_b_l;
  start.translation() += Eigen::Vector3d(-0.1, 0.1, 0.05);
  start.linear() = start.linear() * raillomer::so3::exp<double>(Eigen::Vector3d(-0.03, 0.02, 0.05));
  values.insertPose(kExtrinsic, start);
  const auto summary = graph.solve(values, tightOptions());
  INFO(summary.report);
  REQUIRE(summary.usable);
  const Eigen::Isometry3d est = values.pose(kExtrinsic);
  CHECK((est.translation() - T_b_l.translation()).norm() < 1e-8);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_b_l.linear().transpose() * est.linear())).norm() < 1e-8);
}

// The benchmark compares FactorCostFunction(factor) with makeAutoDiff(factor): same whitened
// residual and, through PlusJacobian, the same tangent Jacobian.
TEST_CASE("lidar_plane AutoDiff reference equals the analytic factor", "[factors]") {
  std::mt19937_64 rng(25);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::Vector3d n, on;
    double d = 0.0;
    randomPlane(rng, &n, &d, &on);
    const Eigen::Vector3d p_l = randomVec(rng, 5.0);
    const Eigen::Isometry3d T_b_l = randomPose(rng, 0.3, 1.0);
    for (bool extrinsic : {false, true}) {
      std::shared_ptr<LidarPlaneFactor> f =
          extrinsic ? std::make_shared<LidarPlaneFactor>(X(0), kExtrinsic, p_l, n, d, NoiseModel::isotropic(1, 0.05))
                    : std::make_shared<LidarPlaneFactor>(X(0), p_l, n, d, T_b_l, NoiseModel::isotropic(1, 0.05));
      const FactorCostFunction analytic(f);
      std::unique_ptr<ceres::CostFunction> autodiff(raillomer::bench::makeAutoDiff(*f));
      const Eigen::Matrix<double, 7, 1> x = raillomer::poseToAmbient(randomPose(rng, 1.5, 10.0));
      const Eigen::Matrix<double, 7, 1> e = raillomer::poseToAmbient(T_b_l);
      const double* params[] = {x.data(), e.data()};
      Eigen::Matrix<double, 1, 7> Ja[2], Jd[2];
      double* ja[] = {Ja[0].data(), Ja[1].data()};
      double* jd[] = {Jd[0].data(), Jd[1].data()};
      double ra = 0.0, rd = 0.0;
      REQUIRE(analytic.Evaluate(params, &ra, ja));
      REQUIRE(autodiff->Evaluate(params, &rd, jd));
      // Whitened residuals up to ~1e3: same arithmetic reordered agrees to ~1e-13.
      CHECK(std::abs(ra - rd) < 1e-10);
      for (int b = 0; b < f->numBlocks(); ++b) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
        f->manifold(b).PlusJacobian(params[b], P.data());
        CHECK((Ja[b] * P - Jd[b] * P).cwiseAbs().maxCoeff() < 1e-8);  // entries up to ~1e3
      }
    }
  }
}
