// FactorGraph: solving a pose chain, input errors that name the key, constant blocks, solver
// options, and sparse vs dense linear solvers.
#include <cmath>
#include <memory>
#include <random>
#include <vector>

// Ceres headers bring glog, whose CHECK() macro replaces Catch's CHECK (a failure would abort
// instead of being reported): this file uses REQUIRE only.

#include "raillomer/factors/between_pose.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using namespace raillomer;

constexpr int kPoses = 8;

// A curving, climbing track: 8 poses 10 m apart with yaw, pitch and roll changes, so every
// rotation axis is exercised.
std::vector<Eigen::Isometry3d> truthChain() {
  std::vector<Eigen::Isometry3d> T(kPoses);
  Eigen::Isometry3d cur = Eigen::Isometry3d::Identity();
  for (int i = 0; i < kPoses; ++i) {
    T[i] = cur;
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    step.translation() = Eigen::Vector3d(10.0, 0.3 * std::sin(i), 0.2);
    step.linear() = so3::exp<double>(Eigen::Vector3d(0.02 * i, -0.03, 0.15));
    cur = cur * step;
  }
  return T;
}

Eigen::Isometry3d perturb(const Eigen::Isometry3d& T, std::mt19937_64& rng, double pos_sigma_m, double rot_sigma_rad) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d out = T;
  out.translation() += pos_sigma_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
  out.linear() = T.linear() * so3::exp<double>(rot_sigma_rad * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  return out;
}

// Between factors along the chain and a GNSS fix (with a lever arm) at every pose. With
// measurement_noise > 0 the measurements are corrupted (seeded), so the optimum is not the truth.
FactorGraph chainGraph(const std::vector<Eigen::Isometry3d>& T, double measurement_noise, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d lever(0.5, -0.3, 1.8);  // antenna on the roof, m
  FactorGraph g;
  const auto between_noise =
      NoiseModel::diagonal((Eigen::VectorXd(6) << 0.05, 0.05, 0.05, 0.01, 0.01, 0.01).finished());
  const auto gnss_noise = NoiseModel::diagonal(Eigen::Vector3d(0.02, 0.02, 0.05));
  for (int i = 0; i + 1 < kPoses; ++i) {
    const Eigen::Isometry3d m =
        perturb(T[i].inverse() * T[i + 1], rng, 0.05 * measurement_noise, 0.01 * measurement_noise);
    g.add(std::make_shared<factors::BetweenPoseFactor>(X(i), X(i + 1), m, between_noise));
  }
  for (int i = 0; i < kPoses; ++i) {
    const Eigen::Vector3d noise_w(0.02 * n(rng), 0.02 * n(rng), 0.05 * n(rng));
    const Eigen::Vector3d z = T[i] * lever + measurement_noise * noise_w;
    g.add(std::make_shared<factors::GnssPositionFactor>(X(i), z, lever, gnss_noise));
  }
  return g;
}

Values perturbedStart(const std::vector<Eigen::Isometry3d>& T, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Values v;
  for (int i = 0; i < kPoses; ++i) v.insertPose(X(i), perturb(T[i], rng, 1.0, 0.2));
  return v;
}

SolverOptions tightOptions(LinearSolver solver) {
  SolverOptions o;
  o.linear_solver = solver;
  o.max_iterations = 100;
  o.max_time_s = 10.0;
  // Run Levenberg-Marquardt to numerical convergence so that results from different linear
  // solvers can be compared at 1e-8 (Gauss-Newton converges quadratically here).
  o.function_tolerance = 1e-16;
  o.gradient_tolerance = 1e-16;
  o.parameter_tolerance = 1e-14;
  return o;
}

double rotationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return so3::log<double>(Eigen::Matrix3d(a.linear().transpose() * b.linear())).norm();
}

}  // namespace

TEST_CASE("Solve recovers a pose chain from between and GNSS factors and a perturbed start", "[graph][factor_graph]") {
  const auto T = truthChain();
  const FactorGraph g = chainGraph(T, 0.0, 1);
  Values v = perturbedStart(T, 2);
  const double start_cost = g.cost(v);
  const SolveSummary s = g.solve(v, tightOptions(LinearSolver::DenseSchur));
  INFO(s.report);
  REQUIRE(s.usable);
  REQUIRE(s.residual_blocks == 2 * kPoses - 1);
  REQUIRE(s.parameter_blocks == kPoses);
  // FactorGraph::cost is the same 1/2 sum |r_w|^2 Ceres reports.
  REQUIRE(s.initial_cost == Approx(start_cost).epsilon(1e-12));
  for (int i = 0; i < kPoses; ++i) {
    const Eigen::Isometry3d est = v.pose(X(i));
    INFO("pose " << i);
    // Exact measurements: the optimum is the truth, and a converged solve on this well-posed
    // problem (whitened Jacobians of order 1e2) lands on it to ~1e-9; 1e-6 m / 1e-6 rad is safe.
    REQUIRE((est.translation() - T[i].translation()).norm() < 1e-6);
    REQUIRE(rotationError(est, T[i]) < 1e-6);
  }
  REQUIRE(g.cost(v) < 1e-12);
}

TEST_CASE("A factor naming a missing key throws and names the key", "[graph][factor_graph]") {
  const auto T = truthChain();
  const FactorGraph g = chainGraph(T, 0.0, 1);
  Values v = perturbedStart(T, 2);
  v.erase(X(5));
  const SolverOptions o = tightOptions(LinearSolver::DenseQR);
  REQUIRE_THROWS_AS(g.solve(v, o), std::invalid_argument);
  REQUIRE_THROWS_WITH(g.solve(v, o), Catch::Contains("x5") && Catch::Contains("missing"));
  REQUIRE_THROWS_WITH(g.cost(v), Catch::Contains("x5"));
}

TEST_CASE("A key whose manifold differs from the factor's throws and names both", "[graph][factor_graph]") {
  const auto T = truthChain();
  const FactorGraph g = chainGraph(T, 0.0, 1);
  Values v = perturbedStart(T, 2);
  const Eigen::VectorXd x3 = v.vector(X(3));
  v.erase(X(3));
  v.insert(X(3), x3, manifolds::vector(7));  // same size, wrong manifold
  REQUIRE_THROWS_AS(g.solve(v, tightOptions(LinearSolver::DenseQR)), std::invalid_argument);
  REQUIRE_THROWS_WITH(g.solve(v, tightOptions(LinearSolver::DenseQR)),
                      Catch::Contains("x3") && Catch::Contains("pose") && Catch::Contains("vector7"));
}

TEST_CASE("Constant blocks stay bit-for-bit fixed while the others move", "[graph][factor_graph]") {
  const auto T = truthChain();
  const FactorGraph g = chainGraph(T, 0.0, 1);
  Values v = perturbedStart(T, 3);
  v.setConstant(X(0), true);
  v.setConstant(X(4), true);
  const Eigen::VectorXd x0 = v.vector(X(0)), x4 = v.vector(X(4)), x2 = v.vector(X(2));
  const SolveSummary s = g.solve(v, tightOptions(LinearSolver::DenseSchur));
  INFO(s.report);
  REQUIRE(s.usable);
  REQUIRE((v.vector(X(0)) - x0).cwiseAbs().maxCoeff() == 0.0);
  REQUIRE((v.vector(X(4)) - x4).cwiseAbs().maxCoeff() == 0.0);
  REQUIRE((v.vector(X(2)) - x2).norm() > 1e-3);  // a free pose did move (start was ~1 m off)
  REQUIRE(s.final_cost < s.initial_cost);
}

TEST_CASE("SolverOptions are respected: max_iterations = 1 stops after one iteration", "[graph][factor_graph]") {
  const auto T = truthChain();
  const FactorGraph g = chainGraph(T, 0.0, 1);
  SolverOptions one = tightOptions(LinearSolver::DenseQR);
  one.max_iterations = 1;
  Values v1 = perturbedStart(T, 4);
  const SolveSummary s1 = g.solve(v1, one);
  INFO(s1.report);
  REQUIRE(s1.iterations <= 1);
  Values v_full = perturbedStart(T, 4);
  const SolveSummary s_full = g.solve(v_full, tightOptions(LinearSolver::DenseQR));
  INFO(s_full.report);
  REQUIRE(s_full.iterations > 1);  // the full solve needed more, so the cap really bit
  REQUIRE(s_full.final_cost < s1.final_cost);
  // The parsed names map to the enum and back; unknown names are refused.
  LinearSolver parsed = LinearSolver::DenseQR;
  REQUIRE(parseLinearSolver("SPARSE_NORMAL_CHOLESKY", &parsed));
  REQUIRE(parsed == LinearSolver::SparseNormalCholesky);
  REQUIRE(linearSolverName(parsed) == "SPARSE_NORMAL_CHOLESKY");
  REQUIRE_FALSE(parseLinearSolver("sparse_cholesky", &parsed));
}

TEST_CASE("SPARSE_NORMAL_CHOLESKY (SuiteSparse) and DENSE_QR reach the same optimum", "[graph][factor_graph]") {
  const auto T = truthChain();
  // Noisy measurements: the optimum is not the truth, so agreement is not trivial.
  const FactorGraph g = chainGraph(T, 1.0, 5);
  Values v_sparse = perturbedStart(T, 6);
  Values v_dense = perturbedStart(T, 6);
  const SolveSummary ss = g.solve(v_sparse, tightOptions(LinearSolver::SparseNormalCholesky));
  const SolveSummary sd = g.solve(v_dense, tightOptions(LinearSolver::DenseQR));
  INFO(ss.report << "\n" << sd.report);
  REQUIRE(ss.usable);
  REQUIRE(sd.usable);
  REQUIRE(ss.converged);
  REQUIRE(sd.converged);
  double max_diff = 0.0;
  for (int i = 0; i < kPoses; ++i) {
    const Eigen::Isometry3d a = v_sparse.pose(X(i)), b = v_dense.pose(X(i));
    max_diff = std::max(max_diff, (a.translation() - b.translation()).norm());
    max_diff = std::max(max_diff, rotationError(a, b));
  }
  INFO("max difference " << max_diff);
  // Both converge (quadratically) to the same minimum; the normal equations square the
  // condition number (~1e4 here), leaving ~1e-12 differences: 1e-8 as the brief asks.
  REQUIRE(max_diff < 1e-8);
  REQUIRE(ss.final_cost == Approx(sd.final_cost).epsilon(1e-10));
  // And the optimum is near the truth, within the measurement noise (cm, mrad).
  for (int i = 0; i < kPoses; ++i) {
    REQUIRE((v_dense.pose(X(i)).translation() - T[i].translation()).norm() < 0.1);
    REQUIRE(rotationError(v_dense.pose(X(i)), T[i]) < 0.03);
  }
}
