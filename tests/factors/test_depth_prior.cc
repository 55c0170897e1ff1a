// Tests of DepthPriorFactor (LiDAR-assigned depth as a prior on inverse depth).
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "autodiff_vision.h"
#include "raillomer/factors/depth_prior.h"
#include "raillomer/factors/visual_point.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "vision_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

// Catch through the wrapper that keeps glog's CHECK from replacing Catch's (tests/support).

namespace {

using raillomer::test::uniform;

using raillomer::L;
using raillomer::X;
using raillomer::factors::DepthPriorFactor;

}  // namespace

TEST_CASE("depth_prior: analytic Jacobian matches central differences at 120 random points", "[factors]") {
  std::mt19937_64 rng(31);
  int points = 0;
  for (int k = 0; k < 60; ++k) {
    // Depths from 0.5 m to 200 m (rho from 2 down to 5e-3), evaluated around a wrong rho.
    const double depth = std::exp(uniform(rng, std::log(0.5), std::log(200.0)));
    const DepthPriorFactor f(L(0), depth, DepthPriorFactor::inverseDepthNoise(depth, 0.05));
    const std::vector<Eigen::VectorXd> base{Eigen::VectorXd::Constant(1, uniform(rng, -0.5, 2.0))};
    // Default tolerances: the residual is linear, so central differences are exact to round-off.
    const auto report = raillomer::checkJacobiansAtRandomPoints(f, base, {0.1}, 2, 500 + k);
    INFO(report.summary());
    REQUIRE(report.ok);
    points += report.points;
  }
  CHECK(points >= 120);
}

TEST_CASE("depth_prior: residual is rho - 1/depth, zero at the LiDAR depth", "[factors]") {
  std::mt19937_64 rng(32);
  for (int k = 0; k < 50; ++k) {
    const double depth = uniform(rng, 0.5, 200.0);
    const DepthPriorFactor f(L(3), depth, nullptr);
    double rho = 1.0 / depth;
    const double* p[1] = {&rho};
    double r = 1.0;
    REQUIRE(f.evaluate(p, &r, nullptr));
    CHECK(std::abs(r) < 1e-15);  // the same double division on both sides
    rho = 0.25;
    REQUIRE(f.evaluate(p, &r, nullptr));
    CHECK(std::abs(r - (0.25 - 1.0 / depth)) < 1e-15);
    // The AutoDiff reference (benchmark) agrees.
    double r_auto = 0.0;
    REQUIRE(raillomer::bench::DepthPriorAutoDiff(depth)(&rho, &r_auto));
    CHECK(std::abs(r - r_auto) < 1e-10);
  }
}

TEST_CASE("depth_prior: the dedicated cost function gives what the generic adapter gives", "[factors]") {
  // newCostFunction() hands Ceres the factor's SizedCostFunction<1, 1>; it must be the same
  // whitened residual and ambient Jacobian as FactorCostFunction, for every kind of 1-D noise
  // model and without one. Tolerance 1e-12 relative: w rho - w/d against w (rho - 1/d), one
  // rounding apart.
  std::mt19937_64 rng(33);
  for (int k = 0; k < 200; ++k) {
    const double depth = std::exp(uniform(rng, std::log(0.5), std::log(200.0)));
    raillomer::NoiseModelPtr noise;
    switch (k % 4) {
      case 0: noise = nullptr; break;
      case 1: noise = DepthPriorFactor::inverseDepthNoise(depth, uniform(rng, 0.01, 1.0)); break;
      case 2: noise = raillomer::NoiseModel::diagonal(Eigen::VectorXd::Constant(1, uniform(rng, 1e-4, 0.1))); break;
      default: noise = raillomer::NoiseModel::sqrtInformation(Eigen::MatrixXd::Constant(1, 1, uniform(rng, -50.0, 5e3)));
    }
    const auto f = std::make_shared<DepthPriorFactor>(L(0), depth, noise);
    const std::unique_ptr<ceres::CostFunction> dedicated(raillomer::newCostFunction(f));
    REQUIRE(dynamic_cast<raillomer::FactorCostFunction*>(dedicated.get()) == nullptr);
    REQUIRE(dedicated->num_residuals() == 1);
    REQUIRE(dedicated->parameter_block_sizes() == std::vector<int32_t>{1});
    const raillomer::FactorCostFunction generic(f);
    const double rho = uniform(rng, -0.5, 2.0);
    const double* p[1] = {&rho};
    double r_d = 0.0, r_g = 0.0, j_d = 0.0, j_g = 0.0;
    double* jd[1] = {&j_d};
    double* jg[1] = {&j_g};
    REQUIRE(dedicated->Evaluate(p, &r_d, jd));
    REQUIRE(generic.Evaluate(p, &r_g, jg));
    CHECK(std::abs(r_d - r_g) <= 1e-12 * std::max(1.0, std::abs(r_g)) * (std::abs(j_g) + 1.0));
    CHECK(std::abs(j_d - j_g) <= 1e-12 * std::abs(j_g));
    double r_only = 0.0;
    REQUIRE(dedicated->Evaluate(p, &r_only, nullptr));  // residual only
    CHECK(r_only == r_d);
  }
}

TEST_CASE("depth_prior: inverse-depth noise maps the depth sigma to first order", "[factors]") {
  // sigma_rho = sigma_d / d^2: 0.1 m at 10 m is 1e-3 1/m.
  const auto noise = DepthPriorFactor::inverseDepthNoise(10.0, 0.1);
  REQUIRE(noise->dim() == 1);
  CHECK(noise->sqrtInformationMatrix()(0, 0) == Approx(1.0 / 1e-3).epsilon(1e-12));
  // Check the first-order claim against finite depth changes: 1/(d -+ sigma) - 1/d ~ -+ sigma/d^2
  // within (sigma/d) relative, here 1 %.
  const double d = 10.0, sd = 0.1;
  CHECK(std::abs((1.0 / (d - sd) - 1.0 / d) - sd / (d * d)) < 0.011 * sd / (d * d));
  CHECK_THROWS_AS(DepthPriorFactor::inverseDepthNoise(0.0, 0.1), std::invalid_argument);
  CHECK_THROWS_AS(DepthPriorFactor::inverseDepthNoise(5.0, -0.1), std::invalid_argument);
}

TEST_CASE("depth_prior: non-positive or non-finite depths are refused", "[factors]") {
  CHECK_THROWS_AS(DepthPriorFactor(L(0), 0.0, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(DepthPriorFactor(L(0), -3.0, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(DepthPriorFactor(L(0), INFINITY, nullptr), std::invalid_argument);
  CHECK_THROWS_AS(DepthPriorFactor(L(0), NAN, nullptr), std::invalid_argument);
  CHECK_NOTHROW(DepthPriorFactor(L(0), 12.5, nullptr));
}

TEST_CASE("depth_prior: LiDAR depths fix the monocular scale in a small solve", "[factors]") {
  // Two free keyframes and 30 points seen from keyframe 0 (held fixed). Vision alone leaves the
  // scale free; depth priors on every point fix it, and the solve recovers the true baseline.
  std::mt19937_64 rng(33);
  Eigen::Matrix3d R_b_c;
  R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // forward camera: C z = B x, C x = -B y, C y = -B z
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  T_b_c.linear() = R_b_c;
  T_b_c.translation() = Eigen::Vector3d(1.5, 0.0, 2.0);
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
    graph.add(std::make_shared<DepthPriorFactor>(L(p), z, DepthPriorFactor::inverseDepthNoise(z, 0.05)));
  }
  // Start with the baselines 30 % too short (a scale error) and a small rotation error.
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
  // Consistent noise-free data: the truth is the optimum; 1e-6 m over a 5 m baseline.
  for (int j = 1; j < 3; ++j)
    CHECK((values.pose(X(j)).translation() - T_w_b[j].translation()).norm() < 1e-6);
  for (int p = 0; p < 30; ++p) CHECK(std::abs(values.vector(L(p))[0] - rho_true[p]) < 1e-7);
}
