// Tests of the GNSS-between-keyframes factor (factors/gnss_preintegrated.h, the paper's GNSS
// equation) and of the GNSS gating helpers (factors/gnss_gating.h).
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include "autodiff_lidar.h"

#include "raillomer/factors/gnss_gating.h"
#include "raillomer/factors/gnss_preintegrated.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::FactorCostFunction;
using raillomer::NoiseModel;
using raillomer::Values;
using raillomer::factors::GnssPreintegratedFactor;
using raillomer::factors::PartialPreintegration;
using raillomer::keys::B;
using raillomer::keys::V;
using raillomer::keys::X;

constexpr double kGravity = 9.80665;  // m/s^2, standard gravity (the simulated world's g)

Eigen::Vector3d randomVec(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  return Eigen::Vector3d(n(rng), n(rng), n(rng));
}

// A smooth ground-truth motion from t_k = 0: constant body rate omega_b, world acceleration
// a_w(t) = a0 + a1 t (jerk a1), so p(t) = p0 + v0 t + a0 t^2/2 + a1 t^3/6, R(t) = R0 Exp(omega_b t).
struct Motion {
  Eigen::Vector3d p0, v0, a0, a1, omega_b;
  Eigen::Matrix3d R0;
  Eigen::Vector3d position(double t) const { return p0 + v0 * t + 0.5 * a0 * t * t + a1 * t * t * t / 6.0; }
  Eigen::Matrix3d rotation(double t) const {
    return R0 * raillomer::so3::exp<double>(Eigen::Vector3d(omega_b * t));
  }
  // What a bias-free IMU reads: specific force f_b = R^T (a_w + g^W), rate omega_b.
  Eigen::Vector3d specificForce(double t) const {
    return rotation(t).transpose() * (a0 + a1 * t + Eigen::Vector3d(0.0, 0.0, kGravity));
  }
};

Motion randomMotion(std::mt19937_64& rng) {
  Motion m;
  m.p0 = randomVec(rng, 100.0);
  m.v0 = Eigen::Vector3d(20.0, 0.0, 0.0) + randomVec(rng, 2.0);
  m.a0 = randomVec(rng, 0.5);
  m.a1 = randomVec(rng, 0.3);
  m.omega_b = randomVec(rng, 0.2);
  m.R0 = raillomer::so3::exp<double>(randomVec(rng, 1.0));
  return m;
}

// Preintegrates IMU readings (with additive biases b_a, b_g on the readings) from 0 to dt with
// linearization biases ba0, bg0, trapezoidal rule in n steps. The bias Jacobians come from
// central differences of this integrator (an independent route from any analytic propagation).
PartialPreintegration integrateRaw(const Motion& m, double dt, int n, const Eigen::Vector3d& ba_true,
                                   const Eigen::Vector3d& bg_true, const Eigen::Vector3d& ba0,
                                   const Eigen::Vector3d& bg0) {
  PartialPreintegration pre;
  pre.dt = dt;
  pre.ba0 = ba0;
  pre.bg0 = bg0;
  const double h = dt / n;
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero(), beta = Eigen::Vector3d::Zero();
  Eigen::Matrix3d Gamma = Eigen::Matrix3d::Identity();
  for (int i = 0; i < n; ++i) {
    const double t0 = i * h, t1 = (i + 1) * h;
    const Eigen::Vector3d w = m.omega_b + bg_true - bg0;
    const Eigen::Matrix3d Gamma1 = Gamma * raillomer::so3::exp<double>(Eigen::Vector3d(w * h));
    const Eigen::Vector3d acc = 0.5 * (Gamma * (m.specificForce(t0) + ba_true - ba0) +
                                       Gamma1 * (m.specificForce(t1) + ba_true - ba0));
    alpha += beta * h + 0.5 * acc * h * h;
    beta += acc * h;
    Gamma = Gamma1;
  }
  pre.alpha = alpha;
  pre.gamma = Eigen::Quaterniond(Gamma);
  return pre;
}

PartialPreintegration integrate(const Motion& m, double dt, int n, const Eigen::Vector3d& ba_true,
                                const Eigen::Vector3d& bg_true, const Eigen::Vector3d& ba0,
                                const Eigen::Vector3d& bg0) {
  PartialPreintegration pre = integrateRaw(m, dt, n, ba_true, bg_true, ba0, bg0);
  const double eps = 1e-5;  // rad/s, m/s^2: central-difference step on the biases
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d e = eps * Eigen::Vector3d::Unit(k);
    const auto pa = integrateRaw(m, dt, n, ba_true, bg_true, ba0 + e, bg0);
    const auto ma = integrateRaw(m, dt, n, ba_true, bg_true, ba0 - e, bg0);
    const auto pg = integrateRaw(m, dt, n, ba_true, bg_true, ba0, bg0 + e);
    const auto mg = integrateRaw(m, dt, n, ba_true, bg_true, ba0, bg0 - e);
    pre.dalpha_dba.col(k) = (pa.alpha - ma.alpha) / (2 * eps);
    pre.dalpha_dbg.col(k) = (pg.alpha - mg.alpha) / (2 * eps);
    pre.dgamma_dbg.col(k) = (raillomer::so3::logQuat<double>(pre.gamma.conjugate() * pg.gamma) -
                             raillomer::so3::logQuat<double>(pre.gamma.conjugate() * mg.gamma)) /
                            (2 * eps);
  }
  pre.cov_alpha = 1e-4 * Eigen::Matrix3d::Identity();
  return pre;
}

Eigen::Matrix<double, 6, 1> stack(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Eigen::Matrix<double, 6, 1> s;
  s << a, b;
  return s;
}

const Eigen::Vector3d kLeverArm(0.4, -0.3, 1.6);  // antenna on the roof, m in B

}  // namespace

TEST_CASE("gnss_preintegrated residual is zero for a fix on a simulated trajectory", "[factors]") {
  std::mt19937_64 rng(41);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  for (int trial = 0; trial < 10; ++trial) {
    const Motion m = randomMotion(rng);
    const double dt = 0.05 + 0.1 * trial;
    const PartialPreintegration pre = integrate(m, dt, 5000, zero, zero, zero, zero);
    const Eigen::Vector3d z_w = m.position(dt) + m.rotation(dt) * kLeverArm;
    const GnssPreintegratedFactor f(X(0), V(0), pre, z_w, kLeverArm, kGravity, NoiseModel::isotropic(3, 0.5));
    Eigen::Matrix<double, 7, 1> x;
    x << m.p0, Eigen::Quaterniond(m.R0).coeffs();
    const double* params[] = {x.data(), m.v0.data()};
    Eigen::Vector3d r;
    REQUIRE(f.evaluate(params, r.data(), nullptr));
    // Trapezoidal integration error <~ h^2 dt^2 |omega|^2 |f| / 12 with h = dt/5000: below
    // 3e-9 m for dt <= 0.95 s, |omega| ~ 0.35 rad/s, |f| ~ 10 m/s^2; rounding of ~1e2 m
    // coordinates ~1e-13 m. 1e-8 m is far below any effect of a wrong term (mm to m).
    CHECK(r.norm() < 1e-8);
  }
}

TEST_CASE("gnss_preintegrated first-order bias correction removes the bias error", "[factors]") {
  std::mt19937_64 rng(42);
  for (int trial = 0; trial < 5; ++trial) {
    const Motion m = randomMotion(rng);
    const double dt = 0.8;
    const Eigen::Vector3d ba_true = randomVec(rng, 0.05), bg_true = randomVec(rng, 0.005);
    const Eigen::Vector3d ba0 = ba_true + randomVec(rng, 0.02), bg0 = bg_true + randomVec(rng, 0.002);
    const PartialPreintegration pre = integrate(m, dt, 400, ba_true, bg_true, ba0, bg0);
    const Eigen::Vector3d z_w = m.position(dt) + m.rotation(dt) * kLeverArm;
    const GnssPreintegratedFactor plain(X(0), V(0), pre, z_w, kLeverArm, kGravity, NoiseModel::isotropic(3, 0.5));
    const GnssPreintegratedFactor corrected(X(0), V(0), B(0), pre, z_w, kLeverArm, kGravity,
                                            NoiseModel::isotropic(3, 0.5));
    Eigen::Matrix<double, 7, 1> x;
    x << m.p0, Eigen::Quaterniond(m.R0).coeffs();
    const Eigen::Matrix<double, 6, 1> b = stack(ba_true, bg_true);
    const double* params[] = {x.data(), m.v0.data(), b.data()};
    Eigen::Vector3d r_plain, r_corr;
    REQUIRE(plain.evaluate(params, r_plain.data(), nullptr));
    REQUIRE(corrected.evaluate(params, r_corr.data(), nullptr));
    // Bias errors of 0.02 m/s^2 over 0.8 s give ~6 mm; the first-order correction leaves the
    // second-order rest (|db|^2 terms, ~1e-6 m). Require a 100x reduction.
    INFO("uncorrected " << r_plain.norm() << " m, corrected " << r_corr.norm() << " m");
    CHECK(r_plain.norm() > 1e-3);
    CHECK(r_corr.norm() < 1e-2 * r_plain.norm());
  }
}

TEST_CASE("gnss_preintegrated analytic Jacobians match central differences at random points", "[factors]") {
  std::mt19937_64 rng(43);
  int points = 0;
  // dt = 0 (fix at the keyframe), short and long intervals, random deltas and bias Jacobians.
  for (double dt : {0.0, 0.05, 0.5, 2.0}) {
    PartialPreintegration pre;
    pre.dt = dt;
    pre.alpha = randomVec(rng, 5.0 * dt);
    pre.gamma = Eigen::Quaterniond(raillomer::so3::exp<double>(randomVec(rng, 0.5)));
    pre.dalpha_dba = -0.5 * dt * dt * Eigen::Matrix3d::Identity() + dt * dt * raillomer::so3::hat<double>(randomVec(rng, 0.1));
    pre.dalpha_dbg = dt * dt * dt * raillomer::so3::hat<double>(randomVec(rng, 3.0));
    pre.dgamma_dbg = -dt * Eigen::Matrix3d::Identity() + dt * raillomer::so3::hat<double>(randomVec(rng, 0.1));
    pre.ba0 = randomVec(rng, 0.05);
    pre.bg0 = randomVec(rng, 0.01);
    const Eigen::Vector3d z_w = randomVec(rng, 50.0);
    const GnssPreintegratedFactor plain(X(0), V(0), pre, z_w, kLeverArm, kGravity, NoiseModel::isotropic(3, 0.5));
    const GnssPreintegratedFactor biased(X(0), V(0), B(0), pre, z_w, kLeverArm, kGravity,
                                         NoiseModel::isotropic(3, 0.5));
    Eigen::VectorXd x(7);
    x << randomVec(rng, 50.0), Eigen::Quaterniond(raillomer::so3::exp<double>(randomVec(rng, 1.0))).coeffs();
    const Eigen::VectorXd v = randomVec(rng, 20.0);
    // Bias base offset from (ba0, bg0) so that phi != 0 and Jr(phi) matters.
    const Eigen::VectorXd b = stack(pre.ba0 + randomVec(rng, 0.05), pre.bg0 + randomVec(rng, 0.2));
    // Pose/velocity sigmas: 0.05 and 1.5 (large rotations); bias sigma 0.1.
    for (double sigma : {0.05, 1.5}) {
      const auto r1 = raillomer::checkJacobiansAtRandomPoints(plain, {x, v}, {sigma, sigma}, 15, 700 + points);
      INFO(r1.summary());
      REQUIRE(r1.ok);
      const auto r2 =
          raillomer::checkJacobiansAtRandomPoints(biased, {x, v, b}, {sigma, sigma, 0.1}, 15, 800 + points);
      INFO(r2.summary());
      REQUIRE(r2.ok);
      points += r1.points;
    }
  }
  CHECK(points >= 120);  // 4 intervals x 2 sigmas x 15 points per variant
}

TEST_CASE("gnss_preintegrated rejects a negative interval and a non-positive gravity", "[factors]") {
  PartialPreintegration pre;
  pre.dt = -0.1;
  const auto noise = NoiseModel::isotropic(3, 0.5);
  CHECK_THROWS_AS(GnssPreintegratedFactor(X(0), V(0), pre, Eigen::Vector3d::Zero(), kLeverArm, kGravity, noise),
                  std::invalid_argument);
  pre.dt = 0.1;
  CHECK_THROWS_AS(GnssPreintegratedFactor(X(0), V(0), pre, Eigen::Vector3d::Zero(), kLeverArm, 0.0, noise),
                  std::invalid_argument);
}

TEST_CASE("gnss_preintegrated combined covariance adds the rotated alpha covariance", "[factors]") {
  PartialPreintegration pre;
  pre.cov_alpha = Eigen::Vector3d(0.04, 0.01, 0.0025).asDiagonal();  // m^2 in B_k
  const Eigen::Matrix3d cov_fix = Eigen::Vector3d(0.25, 0.25, 1.0).asDiagonal();
  // B_k yawed by +90 deg: B's x axis is W's y axis.
  const Eigen::Matrix3d R = raillomer::so3::exp<double>(Eigen::Vector3d(0, 0, M_PI / 2));
  const Eigen::Matrix3d S = GnssPreintegratedFactor::combinedCovariance(cov_fix, R, pre);
  CHECK(S(0, 0) == Approx(0.25 + 0.01).margin(1e-12));
  CHECK(S(1, 1) == Approx(0.25 + 0.04).margin(1e-12));
  CHECK(S(2, 2) == Approx(1.0 + 0.0025).margin(1e-12));
  CHECK(std::abs(S(0, 1)) < 1e-12);
}

// Several fixes at different times after one keyframe (a 10 Hz receiver between 1 Hz keyframes)
// pin the keyframe position, velocity and, through the curved path and the rotating lever arm,
// the attitude.
TEST_CASE("gnss_preintegrated solve recovers the keyframe state from fixes between keyframes", "[factors]") {
  std::mt19937_64 rng(44);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  Motion m = randomMotion(rng);
  m.omega_b = Eigen::Vector3d(0.05, -0.1, 0.4);
  m.a0 = Eigen::Vector3d(0.5, 1.5, 0.2);
  m.a1 = Eigen::Vector3d(-0.4, 0.8, 0.3);
  raillomer::FactorGraph graph;
  const Eigen::Matrix<double, 6, 1> b = stack(zero, zero);
  for (int j = 0; j <= 10; ++j) {
    const double dt = 0.1 * j;
    const PartialPreintegration pre = integrate(m, dt, 2000, zero, zero, zero, zero);
    const Eigen::Vector3d z_w = m.position(dt) + m.rotation(dt) * kLeverArm;
    const Eigen::Matrix3d cov_fix = 0.0004 * Eigen::Matrix3d::Identity();
    const auto noise = NoiseModel::covariance(GnssPreintegratedFactor::combinedCovariance(cov_fix, m.R0, pre));
    graph.add(std::make_shared<GnssPreintegratedFactor>(X(0), V(0), B(0), pre, z_w, kLeverArm, kGravity, noise));
  }
  Values values;
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  start.linear() = m.R0 * raillomer::so3::exp<double>(Eigen::Vector3d(0.03, -0.02, 0.06));
  start.translation() = m.p0 + Eigen::Vector3d(1.0, -0.5, 0.3);
  values.insertPose(X(0), start);
  values.insertVector(V(0), m.v0 + Eigen::Vector3d(0.5, 0.3, -0.2));
  values.insertVector(B(0), b);
  values.setConstant(B(0), true);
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
  // Noise-free fixes; the only error is the trapezoidal preintegration (<~ h^2 dt^2 |omega|^2
  // |f| / 12 ~ 4e-8 m with h = 1 s / 2000), which reaches the state through the conditioning
  // of the fit (~10 for velocity and attitude): 1e-6 (m, m/s, rad) leaves a margin of 2.
  CHECK((est.translation() - m.p0).norm() < 1e-6);
  CHECK((values.vector(V(0)) - m.v0).norm() < 1e-6);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(m.R0.transpose() * est.linear())).norm() < 1e-6);
}

TEST_CASE("gnss_preintegrated AutoDiff reference equals the analytic factor", "[factors]") {
  std::mt19937_64 rng(45);
  for (int trial = 0; trial < 10; ++trial) {
    const Motion m = randomMotion(rng);
    const PartialPreintegration pre =
        integrate(m, 0.3, 50, randomVec(rng, 0.05), randomVec(rng, 0.005), Eigen::Vector3d::Zero(),
                  Eigen::Vector3d::Zero());
    const Eigen::Vector3d z_w = m.position(0.3) + randomVec(rng, 1.0);
    const auto noise = NoiseModel::covariance(Eigen::Vector3d(0.25, 0.25, 1.0).asDiagonal().toDenseMatrix());
    for (bool bias : {false, true}) {
      std::shared_ptr<GnssPreintegratedFactor> f =
          bias ? std::make_shared<GnssPreintegratedFactor>(X(0), V(0), B(0), pre, z_w, kLeverArm, kGravity, noise)
               : std::make_shared<GnssPreintegratedFactor>(X(0), V(0), pre, z_w, kLeverArm, kGravity, noise);
      const FactorCostFunction analytic(f);
      std::unique_ptr<ceres::CostFunction> autodiff(raillomer::bench::makeAutoDiff(*f));
      Eigen::Matrix<double, 7, 1> x;
      x << m.p0, Eigen::Quaterniond(raillomer::so3::exp<double>(randomVec(rng, 1.5))).coeffs();
      const Eigen::Vector3d v = m.v0;
      const Eigen::Matrix<double, 6, 1> b = stack(randomVec(rng, 0.05), randomVec(rng, 0.05));
      const double* params[] = {x.data(), v.data(), b.data()};
      Eigen::Matrix<double, 3, 7, Eigen::RowMajor> Jxa, Jxd;
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> Jva, Jvd;
      Eigen::Matrix<double, 3, 6, Eigen::RowMajor> Jba, Jbd;
      double* ja[] = {Jxa.data(), Jva.data(), Jba.data()};
      double* jd[] = {Jxd.data(), Jvd.data(), Jbd.data()};
      Eigen::Vector3d ra, rd;
      REQUIRE(analytic.Evaluate(params, ra.data(), ja));
      REQUIRE(autodiff->Evaluate(params, rd.data(), jd));
      // Whitened residuals up to ~1e2: reordered arithmetic agrees to ~1e-13.
      CHECK((ra - rd).norm() < 1e-10);
      Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
      f->manifold(0).PlusJacobian(x.data(), P.data());
      CHECK((Jxa * P - Jxd * P).cwiseAbs().maxCoeff() < 1e-8);  // entries up to ~1e2
      CHECK((Jva - Jvd).cwiseAbs().maxCoeff() < 1e-10);
      if (bias) CHECK((Jba - Jbd).cwiseAbs().maxCoeff() < 1e-10);
    }
  }
}

// ------------------------------------------------------------------------ gating

TEST_CASE("gnss gating chi-square CDF matches the closed forms for 1 to 4 DoF", "[factors]") {
  for (double x = 0.01; x < 40.0; x *= 1.3) {
    const double s = std::sqrt(0.5 * x);
    // Closed forms: k=1 erf(sqrt(x/2)); k=2 1-e^{-x/2}; k=3 erf(sqrt(x/2)) - sqrt(2x/pi) e^{-x/2};
    // k=4 1 - e^{-x/2}(1 + x/2). Series / continued fraction converge to ~1e-15.
    CHECK(raillomer::factors::chiSquareCdf(x, 1) == Approx(std::erf(s)).margin(1e-12));
    CHECK(raillomer::factors::chiSquareCdf(x, 2) == Approx(1.0 - std::exp(-0.5 * x)).margin(1e-12));
    CHECK(raillomer::factors::chiSquareCdf(x, 3) ==
          Approx(std::erf(s) - std::sqrt(2.0 * x / M_PI) * std::exp(-0.5 * x)).margin(1e-12));
    CHECK(raillomer::factors::chiSquareCdf(x, 4) == Approx(1.0 - std::exp(-0.5 * x) * (1.0 + 0.5 * x)).margin(1e-12));
  }
}

TEST_CASE("gnss gating chi-square quantile reproduces table values and inverts the CDF", "[factors]") {
  using raillomer::factors::chiSquareCdf;
  using raillomer::factors::chiSquareQuantile;
  // Published 3-DoF table values are rounded to 3 decimals: +-5e-4.
  CHECK(chiSquareQuantile(0.95, 3) == Approx(7.815).margin(5e-4));
  CHECK(chiSquareQuantile(0.99, 3) == Approx(11.345).margin(5e-4));
  CHECK(chiSquareQuantile(0.95, 1) == Approx(3.841).margin(5e-4));
  for (double p : {0.1, 0.5, 0.9, 0.99, 0.999, 0.999999}) {
    // 2 DoF has the closed form -2 ln(1-p); bisection to double precision: 1e-9 relative.
    CHECK(chiSquareQuantile(p, 2) == Approx(-2.0 * std::log(1.0 - p)).epsilon(1e-9));
    for (int dof : {1, 3, 6}) CHECK(chiSquareCdf(chiSquareQuantile(p, dof), dof) == Approx(p).margin(1e-12));
  }
  CHECK_THROWS_AS(chiSquareQuantile(1.0, 3), std::invalid_argument);
  CHECK_THROWS_AS(chiSquareQuantile(0.0, 3), std::invalid_argument);
  CHECK_THROWS_AS(chiSquareQuantile(0.95, 0), std::invalid_argument);
  CHECK_THROWS_AS(raillomer::factors::GnssChiSquareGate(1.5), std::invalid_argument);
}

TEST_CASE("gnss gating accepts consistent fixes at the configured rate and rejects outliers", "[factors]") {
  const raillomer::factors::GnssChiSquareGate gate(0.99);
  CHECK(gate.threshold() == Approx(raillomer::factors::chiSquareQuantile(0.99, 3)));
  // A correlated innovation covariance (m^2).
  Eigen::Matrix3d A;
  A << 0.5, 0.1, 0.0, 0.2, 0.4, 0.1, -0.1, 0.0, 1.2;
  const Eigen::Matrix3d S = A * A.transpose();
  const Eigen::Matrix3d L = S.llt().matrixL();
  // Just inside and just outside the gate along a random direction.
  const Eigen::Vector3d u = L * Eigen::Vector3d(0.3, -0.8, 0.5).normalized();
  double d2 = 0.0;
  CHECK(gate.accept(std::sqrt(gate.threshold() * (1.0 - 1e-6)) * u, S, &d2));
  CHECK(d2 == Approx(gate.threshold() * (1.0 - 1e-6)).epsilon(1e-9));
  CHECK_FALSE(gate.accept(std::sqrt(gate.threshold() * (1.0 + 1e-6)) * u, S));
  // Monte Carlo: innovations drawn from N(0, S) pass with probability 0.99. With N = 20000 the
  // standard error is sqrt(0.99 * 0.01 / N) = 7e-4; allow 4 sigma (deterministic seed).
  std::mt19937_64 rng(46);
  std::normal_distribution<double> n(0.0, 1.0);
  const int N = 20000;
  int accepted = 0;
  for (int i = 0; i < N; ++i) accepted += gate.accept(L * Eigen::Vector3d(n(rng), n(rng), n(rng)), S) ? 1 : 0;
  CHECK(static_cast<double>(accepted) / N == Approx(0.99).margin(4 * 7e-4));
  // A 5-sigma blunder along the largest axis is rejected.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  CHECK_FALSE(gate.accept(5.0 * std::sqrt(es.eigenvalues()(2)) * es.eigenvectors().col(2), S));
  // A non-SPD covariance is an error, not a silent accept.
  CHECK_THROWS_AS(gate.accept(u, -S), std::invalid_argument);
}

TEST_CASE("gnss gating covariance rule: estimate exceeds fix by trace, any or all directions", "[factors]") {
  using raillomer::factors::CovarianceComparison;
  using raillomer::factors::estimateCovarianceExceedsFix;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (auto how : {CovarianceComparison::Trace, CovarianceComparison::AnyDirection,
                   CovarianceComparison::AllDirections}) {
    CHECK(estimateCovarianceExceedsFix(4.0 * I, I, how));
    CHECK_FALSE(estimateCovarianceExceedsFix(0.25 * I, I, how));
  }
  // Uncertain along one axis only (e.g. along-track drift in a tunnel).
  const Eigen::Matrix3d along = Eigen::Vector3d(4.0, 0.1, 0.1).asDiagonal();
  CHECK(estimateCovarianceExceedsFix(along, I, CovarianceComparison::Trace));  // 4.2 > 3
  CHECK(estimateCovarianceExceedsFix(along, I, CovarianceComparison::AnyDirection));
  CHECK_FALSE(estimateCovarianceExceedsFix(along, I, CovarianceComparison::AllDirections));
  // Slightly worse along one axis, better on the others: total variance says no, the
  // direction-wise rule says yes.
  const Eigen::Matrix3d mild = Eigen::Vector3d(1.5, 0.5, 0.5).asDiagonal();
  CHECK_FALSE(estimateCovarianceExceedsFix(mild, I, CovarianceComparison::Trace));  // 2.5 < 3
  CHECK(estimateCovarianceExceedsFix(mild, I, CovarianceComparison::AnyDirection));
  // The generalized ratios do not depend on a common rotation of both covariances.
  const Eigen::Matrix3d R = raillomer::so3::exp<double>(Eigen::Vector3d(0.3, -1.1, 0.7));
  const Eigen::Matrix3d fix = Eigen::Vector3d(0.25, 0.25, 1.0).asDiagonal();
  const Eigen::Matrix3d est = Eigen::Vector3d(0.5, 0.1, 0.5).asDiagonal();
  const Eigen::Vector3d r0 = raillomer::factors::generalizedCovarianceRatios(est, fix);
  const Eigen::Vector3d r1 =
      raillomer::factors::generalizedCovarianceRatios(R * est * R.transpose(), R * fix * R.transpose());
  CHECK((r0 - r1).norm() < 1e-12);
  CHECK(r0(0) == Approx(0.4).margin(1e-12));  // 0.1/0.25, 0.5/1.0, 0.5/0.25 sorted
  CHECK(r0(1) == Approx(0.5).margin(1e-12));
  CHECK(r0(2) == Approx(2.0).margin(1e-12));
  CHECK_THROWS_AS(estimateCovarianceExceedsFix(I, -I, CovarianceComparison::AnyDirection), std::invalid_argument);
}
