// Sliding window and Schur-complement marginalization: exactness on linear-Gaussian problems,
// consistency on a nonlinear pose chain, rank reports, landmark bookkeeping, FEJ.

#include <map>
#include <random>

#include "raillomer/factors/between_pose.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/linear_factor.h"
#include "raillomer/graph/linearization.h"
#include "raillomer/graph/marginalization.h"
#include "raillomer/graph/sliding_window.h"
#include "raillomer/graph/so3.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

using namespace raillomer;

namespace {

SolverOptions tightSolver() {
  SolverOptions o;
  o.linear_solver = LinearSolver::DenseQR;
  o.max_iterations = 200;
  o.max_time_s = 60.0;
  o.function_tolerance = 1e-16;
  o.gradient_tolerance = 1e-16;
  o.parameter_tolerance = 1e-16;
  return o;
}

// A random linear factor r = J [x_k]_k + r0 on vector blocks (linearization points at zero).
FactorPtr randomLinear(std::mt19937_64& rng, const std::vector<Key>& keys, const std::vector<int>& dims, int rows) {
  std::normal_distribution<double> n(0.0, 1.0);
  int cols = 0;
  for (int d : dims) cols += d;
  Eigen::MatrixXd J(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) J(r, c) = n(rng);
  Eigen::VectorXd r0(rows);
  for (int r = 0; r < rows; ++r) r0[r] = 3.0 * n(rng);
  std::vector<ManifoldPtr> mans;
  std::vector<Eigen::VectorXd> x0;
  for (int d : dims) {
    mans.push_back(manifolds::vector(d));
    x0.push_back(Eigen::VectorXd::Zero(d));
  }
  return std::make_shared<LinearFactor>("random_linear", keys, mans, x0, J, r0, false);
}

}  // namespace

TEST_CASE("sliding window with Schur marginalization equals the batch solution on a linear-Gaussian chain",
          "[graph][marginalization]") {
  // 50 states of dimension 3; factors: a prior on x0, x(i-1)-x(i) (3 rows), x(i-2)-x(i) (2 rows),
  // and one-dimensional landmarks l(i) seen from x(i), x(i+1), x(i+2) through factors that all
  // touch x(i) (anchored, like inverse depths), so they leave the window with x(i).
  // For linear-Gaussian factors Schur marginalization is exact, so the window's estimates and
  // marginal covariances must equal the batch ones up to solver round-off: 1e-8 is ~1e4 x the
  // double-precision residual of the dense solves at this conditioning.
  std::mt19937_64 rng(20261213);
  std::normal_distribution<double> n(0.0, 1.0);
  const int kStates = 50;
  SlidingWindowOptions wo;
  wo.max_keyframes = 5;
  wo.solver = tightSolver();
  SlidingWindow window(wo);
  FactorGraph batch;
  Values batch_values;
  int checks = 0;
  int landmarks_marginalized = 0;

  for (int i = 0; i < kStates; ++i) {
    const Eigen::Vector3d guess(n(rng), n(rng), n(rng));
    window.addVariable(X(i), guess, manifolds::vector(3));
    window.addState(i, {X(i)});
    batch_values.insertVector(X(i), guess);
    window.addVariable(L(i), Eigen::VectorXd::Constant(1, 0.5), manifolds::vector(1));
    batch_values.insertVector(L(i), Eigen::VectorXd::Constant(1, 0.5));

    std::vector<FactorPtr> added;
    if (i == 0) added.push_back(randomLinear(rng, {X(0)}, {3}, 3));
    if (i >= 1) added.push_back(randomLinear(rng, {X(i - 1), X(i)}, {3, 3}, 3));
    if (i >= 2) added.push_back(randomLinear(rng, {X(i - 2), X(i)}, {3, 3}, 2));
    added.push_back(randomLinear(rng, {X(i), L(i)}, {3, 1}, 1));
    if (i >= 1) added.push_back(randomLinear(rng, {X(i - 1), X(i), L(i - 1)}, {3, 3, 1}, 1));
    if (i >= 2) added.push_back(randomLinear(rng, {X(i - 2), X(i), L(i - 2)}, {3, 3, 1}, 1));
    for (const auto& f : added) {
      window.addFactor(f);
      batch.add(f);
    }

    const SolveSummary ws = window.optimize();
    REQUIRE(ws.usable);
    if (window.needsMarginalization()) {
      const std::uint64_t oldest = window.stateIds().front();
      const MarginalizationReport rep = window.marginalizeOldest();
      INFO(rep.summary());
      // The landmark anchored at the oldest state goes with it; the window keeps 5 states.
      REQUIRE(std::count(rep.marginalized_keys.begin(), rep.marginalized_keys.end(), L(oldest)) == 1);
      REQUIRE(rep.marginalized_dim == 4);
      REQUIRE(rep.marginalized_rank == 4);
      landmarks_marginalized++;
      REQUIRE(window.numStates() == 5);
    }

    if (i == 9 || i == 24 || i == kStates - 1) {
      Values bv = batch_values;
      const SolveSummary bs = batch.solve(bv, tightSolver());
      REQUIRE(bs.usable);
      std::vector<Key> keys;
      for (auto id : window.stateIds()) keys.push_back(X(id));
      for (Key k : keys) {
        INFO("state " << keyString(k) << " at step " << i);
        REQUIRE((window.values().vector(k) - bv.vector(k)).cwiseAbs().maxCoeff() < 1e-8);
      }
      const Eigen::MatrixXd Pw = window.marginalCovariance(keys);
      const Eigen::MatrixXd Pb = marginalCovariance(batch.factors(), bv, bv.keys(), keys);
      INFO("max covariance difference " << (Pw - Pb).cwiseAbs().maxCoeff());
      REQUIRE((Pw - Pb).cwiseAbs().maxCoeff() < 1e-8);
      ++checks;
    }
  }
  REQUIRE(checks == 3);
  REQUIRE(landmarks_marginalized == kStates - 5);
}

TEST_CASE("marginalizing the second-newest state keeps the window equal to the batch solution",
          "[graph][marginalization]") {
  // A linear chain x0..x5 (3-dim) with a prior, consecutive and skip-one factors, and a landmark
  // anchored at x4. Marginalizing x4 (the second-newest, as for a frame that is not a keyframe)
  // with its landmark must leave x0..x3 and x5 with the batch estimates and marginal covariances
  // (exact for linear-Gaussian factors; 1e-8 as in the chain test above).
  std::mt19937_64 rng(99);
  SlidingWindowOptions wo;
  wo.max_keyframes = 10;
  wo.solver = tightSolver();
  SlidingWindow window(wo);
  FactorGraph batch;
  Values batch_values;
  for (int i = 0; i < 6; ++i) {
    window.addVariable(X(i), Eigen::Vector3d::Zero(), manifolds::vector(3));
    window.addState(i, {X(i)});
    batch_values.insertVector(X(i), Eigen::Vector3d::Zero());
  }
  window.addVariable(L(4), Eigen::VectorXd::Zero(1), manifolds::vector(1));
  batch_values.insertVector(L(4), Eigen::VectorXd::Zero(1));
  std::vector<FactorPtr> fs = {randomLinear(rng, {X(0)}, {3}, 3)};
  for (int i = 1; i < 6; ++i) fs.push_back(randomLinear(rng, {X(i - 1), X(i)}, {3, 3}, 3));
  for (int i = 2; i < 6; ++i) fs.push_back(randomLinear(rng, {X(i - 2), X(i)}, {3, 3}, 2));
  fs.push_back(randomLinear(rng, {X(4), L(4)}, {3, 1}, 1));
  fs.push_back(randomLinear(rng, {X(4), X(5), L(4)}, {3, 3, 1}, 1));
  for (const auto& f : fs) {
    window.addFactor(f);
    batch.add(f);
  }
  REQUIRE(window.landmarksOnlyHeldBy(4) == std::vector<Key>{L(4)});
  const MarginalizationReport rep = window.marginalizeState(4);
  INFO(rep.summary());
  REQUIRE(rep.marginalized_dim == 4);
  REQUIRE(rep.kept_keys == std::vector<Key>{X(2), X(3), X(5)});
  REQUIRE(window.stateIds() == std::vector<SlidingWindow::StateId>{0, 1, 2, 3, 5});
  REQUIRE(!window.values().exists(L(4)));
  REQUIRE(window.optimize().usable);
  REQUIRE(batch.solve(batch_values, tightSolver()).usable);
  const std::vector<Key> keys = {X(0), X(1), X(2), X(3), X(5)};
  for (Key k : keys) {
    INFO("state " << keyString(k));
    REQUIRE((window.values().vector(k) - batch_values.vector(k)).cwiseAbs().maxCoeff() < 1e-8);
  }
  const Eigen::MatrixXd Pw = window.marginalCovariance(keys);
  const Eigen::MatrixXd Pb = marginalCovariance(batch.factors(), batch_values, batch_values.keys(), keys);
  REQUIRE((Pw - Pb).cwiseAbs().maxCoeff() < 1e-8);
}

TEST_CASE("marginalizing a pose reports the rank of what it marginalizes and of the prior it leaves",
          "[graph][marginalization]") {
  // x0 -- between -- x1, GNSS with lever arm on x0 only. H_00 from the between factor alone is
  // full rank (6); the prior left on x1 carries only the GNSS position information (rank 3).
  // With a full-rank pose prior on x0 as well, the prior on x1 becomes full rank (6).
  Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T1 = Eigen::Isometry3d::Identity();
  T1.translation() = Eigen::Vector3d(1.0, 0.2, 0.0);
  T1.linear() = so3::exp<double>(Eigen::Vector3d(0.0, 0.0, 0.3));
  const Eigen::Vector3d lever(0.0, 0.0, 1.5);
  for (bool with_pose_prior : {false, true}) {
    Values v;
    v.insertPose(X(0), T0);
    v.insertPose(X(1), T1);
    std::vector<FactorPtr> fs;
    fs.push_back(std::make_shared<factors::BetweenPoseFactor>(X(0), X(1), T0.inverse() * T1,
                                                              NoiseModel::isotropic(6, 0.1)));
    fs.push_back(std::make_shared<factors::GnssPositionFactor>(X(0), T0 * lever, lever, NoiseModel::isotropic(3, 1.0)));
    if (with_pose_prior) {
      fs.push_back(std::make_shared<LinearFactor>("pose_prior", std::vector<Key>{X(0)},
                                                  std::vector<ManifoldPtr>{manifolds::pose()},
                                                  std::vector<Eigen::VectorXd>{v.vector(X(0))},
                                                  Eigen::MatrixXd::Identity(6, 6), Eigen::VectorXd::Zero(6), false));
    }
    const MarginalizationResult res = marginalize(fs, v, {X(0)});
    INFO(res.report.summary());
    REQUIRE(res.report.factors_absorbed == static_cast<int>(fs.size()));
    REQUIRE(res.report.marginalized_dim == 6);
    REQUIRE(res.report.marginalized_rank == 6);
    REQUIRE(res.report.kept_keys == std::vector<Key>{X(1)});
    REQUIRE(res.report.prior_dim == 6);
    REQUIRE(res.report.prior_rank == (with_pose_prior ? 6 : 3));
    REQUIRE(res.prior);
    REQUIRE(res.prior->residualDim() == res.report.prior_rank);
  }
}

TEST_CASE("a windowed nonlinear pose chain stays within the batch solution's 3 sigma", "[graph][marginalization]") {
  // 40 poses along a curved path, between factors (5 cm / 0.5 deg) from noisy truth, GNSS with a
  // lever arm on every third pose (1 m). After every step the window (5 keyframes, Schur prior)
  // is compared with the batch solution of all factors so far: each window state must lie within
  // 3 sigma (per tangent component, batch marginal covariance) of the batch estimate. For a
  // linear problem the two agree exactly; here they differ only through the prior's fixed
  // linearization point, which must stay well inside the batch uncertainty.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const int kPoses = 40;
  const Eigen::Vector3d lever(0.3, 0.0, 1.8);
  std::vector<Eigen::Isometry3d> truth;
  for (int i = 0; i < kPoses; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    const double yaw = 0.05 * i;
    T.linear() = so3::exp<double>(Eigen::Vector3d(0.01 * std::sin(0.3 * i), 0.0, yaw));
    T.translation() = Eigen::Vector3d(20.0 * std::sin(yaw), 20.0 * (1.0 - std::cos(yaw)), 0.1 * i);
    truth.push_back(T);
  }
  auto between_noise = NoiseModel::diagonal((Eigen::VectorXd(6) << 0.05, 0.05, 0.05, 0.0087, 0.0087, 0.0087).finished());
  auto gnss_noise = NoiseModel::isotropic(3, 1.0);
  std::map<int, std::vector<FactorPtr>> by_step;
  for (int i = 0; i < kPoses; ++i) {
    if (i % 3 == 0) {
      const Eigen::Vector3d z = truth[i] * lever + Eigen::Vector3d(n(rng), n(rng), n(rng));
      by_step[i].push_back(std::make_shared<factors::GnssPositionFactor>(X(i), z, lever, gnss_noise));
    }
    if (i >= 1) {
      Eigen::Isometry3d meas = truth[i - 1].inverse() * truth[i];
      Eigen::Isometry3d noise = Eigen::Isometry3d::Identity();
      noise.translation() = 0.05 * Eigen::Vector3d(n(rng), n(rng), n(rng));
      noise.linear() = so3::exp<double>(Eigen::Vector3d(0.0087 * n(rng), 0.0087 * n(rng), 0.0087 * n(rng)));
      by_step[i].push_back(std::make_shared<factors::BetweenPoseFactor>(X(i - 1), X(i), meas * noise, between_noise));
    }
  }
  // A pose prior on x0 (1 m, 0.1 rad) keeps the first windows observable, as a pipeline's
  // initialization would; it is part of both the window and the batch.
  const Eigen::VectorXd sig0 = (Eigen::VectorXd(6) << 1.0, 1.0, 1.0, 0.1, 0.1, 0.1).finished();
  by_step[0].push_back(std::make_shared<LinearFactor>(
      "pose_prior", std::vector<Key>{X(0)}, std::vector<ManifoldPtr>{manifolds::pose()},
      std::vector<Eigen::VectorXd>{poseToAmbient(truth[0])}, Eigen::MatrixXd(sig0.cwiseInverse().asDiagonal()),
      Eigen::VectorXd::Zero(6), false));

  SlidingWindowOptions wo;
  wo.max_keyframes = 5;
  wo.solver = tightSolver();
  SlidingWindow window(wo);
  std::vector<int> prior_ranks;
  Values batch_values;
  FactorGraph batch;
  double worst_ratio = 0.0;
  std::string worst_where;
  for (int i = 0; i < kPoses; ++i) {
    Eigen::Isometry3d guess = truth[i];
    guess.translation() += Eigen::Vector3d(0.3 * n(rng), 0.3 * n(rng), 0.3 * n(rng));
    window.addVariable(X(i), poseToAmbient(guess), manifolds::pose());
    window.addState(i, {X(i)});
    batch_values.insertPose(X(i), guess);
    for (const auto& f : by_step[i]) {
      window.addFactor(f);
      batch.add(f);
    }
    REQUIRE(window.optimize().usable);
    REQUIRE(batch.solve(batch_values, tightSolver()).usable);
    const std::vector<Key> keys = batch_values.keys();
    const Eigen::MatrixXd P = marginalCovariance(batch.factors(), batch_values, keys, keys);
    for (auto id : window.stateIds()) {
      const size_t k = std::find(keys.begin(), keys.end(), X(id)) - keys.begin();
      Eigen::VectorXd d(6);
      manifolds::pose()->Minus(window.values().data(X(id)), batch_values.data(X(id)), d.data());
      for (int c = 0; c < 6; ++c) {
        const double ratio = std::abs(d[c]) / std::sqrt(P(6 * k + c, 6 * k + c));
        if (ratio > worst_ratio) {
          worst_ratio = ratio;
          worst_where = "step " + std::to_string(i) + " pose " + std::to_string(id) + " component " + std::to_string(c);
        }
      }
    }
    if (window.needsMarginalization()) {
      const MarginalizationReport rep = window.marginalizeOldest();
      INFO(rep.summary());
      REQUIRE(rep.prior_rank == 6);  // x0's pose prior makes every marginal full rank
      prior_ranks.push_back(rep.prior_rank);
    }
  }
  REQUIRE(prior_ranks.size() == static_cast<size_t>(kPoses - 5));
  INFO("worst |window - batch| / sigma_batch = " << worst_ratio << " at " << worst_where);
  REQUIRE(worst_ratio < 3.0);
}

TEST_CASE("the marginalization prior passes the Jacobian checker and honours first-estimate Jacobians",
          "[graph][marginalization]") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd J(9, 9);
  for (int r = 0; r < 9; ++r)
    for (int c = 0; c < 9; ++c) J(r, c) = n(rng);
  Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
  T0.linear() = so3::exp<double>(Eigen::Vector3d(0.4, -0.2, 1.0));
  T0.translation() = Eigen::Vector3d(1, 2, 3);
  const std::vector<Eigen::VectorXd> x0 = {poseToAmbient(T0), Eigen::Vector3d(0.5, -1.0, 2.0)};
  const Eigen::VectorXd r0 = Eigen::VectorXd::Constant(9, 0.1);
  MarginalizationPrior prior({X(0), V(0)}, {manifolds::pose(), manifolds::vector(3)}, x0, J, r0, false);

  // Checker at 100 random points up to ~0.6 rad from the linearization point (tolerances: the
  // checker's defaults, see jacobian_checker.h).
  const JacobianCheckReport rep = checkJacobiansAtRandomPoints(prior, x0, {0.3, 1.0}, 100, 11);
  INFO(rep.summary());
  REQUIRE(rep.ok);

  // At the linearization point the residual is r0 and the Jacobian is J (Jr^-1(0) = I).
  Eigen::VectorXd r(9);
  Eigen::Matrix<double, 9, 6, Eigen::RowMajor> Jx;
  Eigen::Matrix<double, 9, 3, Eigen::RowMajor> Jv;
  double* jac[2] = {Jx.data(), Jv.data()};
  const double* p[2] = {x0[0].data(), x0[1].data()};
  prior.evaluate(p, r.data(), jac);
  REQUIRE((r - r0).norm() < 1e-14);
  REQUIRE((Eigen::MatrixXd(Jx) - J.leftCols(6)).norm() < 1e-12);

  // Away from it, FEJ keeps J while the exact Jacobian moves with Jr^-1 of the rotation offset.
  Eigen::VectorXd moved(7);
  const Eigen::Matrix<double, 6, 1> d = (Eigen::Matrix<double, 6, 1>() << 0.1, 0.0, 0.0, 0.0, 0.3, 0.0).finished();
  manifolds::pose()->Plus(x0[0].data(), d.data(), moved.data());
  const double* pm[2] = {moved.data(), x0[1].data()};
  MarginalizationPrior fej({X(0), V(0)}, {manifolds::pose(), manifolds::vector(3)}, x0, J, r0, true);
  Eigen::Matrix<double, 9, 6, Eigen::RowMajor> Jfej;
  double* jf[2] = {Jfej.data(), nullptr};
  fej.evaluate(pm, r.data(), jf);
  REQUIRE((Eigen::MatrixXd(Jfej) - J.leftCols(6)).norm() < 1e-12);
  prior.evaluate(pm, r.data(), jac);
  REQUIRE((Eigen::MatrixXd(Jx) - J.leftCols(6)).norm() > 1e-3);
}
