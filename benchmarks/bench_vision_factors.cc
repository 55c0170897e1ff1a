// Vision factors: analytic evaluate-with-Jacobians through FactorCostFunction (tangent
// Jacobians times MinusJacobian, whitened) versus the same residual as a templated functor in
// ceres::AutoDiffCostFunction, on the same ambient parameter blocks, both producing ambient
// Jacobians. The functors (autodiff_vision.h) are checked equal to the factors' residuals in
// tests/factors/test_<name>.cc. Run from a Release build:
//   bench_vision_factors --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>
#include <ceres/autodiff_cost_function.h>

#include "autodiff_vision.h"
#include "raillomer/factors/depth_prior.h"
#include "raillomer/factors/vanishing_point.h"
#include "raillomer/factors/visual_line.h"
#include "raillomer/factors/visual_point.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"

namespace {

using raillomer::L;
using raillomer::X;

Eigen::Isometry3d makePose(const Eigen::Vector3d& rotvec, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = raillomer::so3::exp<double>(rotvec);
  T.translation() = t;
  return T;
}

// A representative rig and scene: forward camera, two keyframes 2 m apart, a point 20 m ahead,
// a cable-like line, the track direction as vanishing direction.
struct Fixture {
  Eigen::Isometry3d T_b_c, T_w_a, T_w_j;
  Eigen::Matrix<double, 7, 1> x_a, x_j;
  Eigen::Vector3d p_w;
  double rho;
  Eigen::Vector2d uv_a, uv_j;
  Eigen::Matrix<double, 5, 1> line;
  Eigen::Vector2d s_uv, e_uv;
  Eigen::Vector3d n_w, n_c;

  Fixture() {
    Eigen::Matrix3d R_b_c;
    R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    T_b_c = Eigen::Isometry3d::Identity();
    T_b_c.linear() = R_b_c;
    T_b_c.translation() = Eigen::Vector3d(1.5, 0.1, 2.0);
    T_w_a = makePose(Eigen::Vector3d(0.01, -0.02, 0.3), Eigen::Vector3d(100.0, 50.0, 3.0));
    T_w_j = makePose(Eigen::Vector3d(0.012, -0.018, 0.31), Eigen::Vector3d(101.9, 50.6, 3.01));
    x_a = raillomer::poseToAmbient(T_w_a);
    x_j = raillomer::poseToAmbient(T_w_j);
    const Eigen::Vector3d p_ca(2.0, -1.0, 20.0);
    rho = 1.0 / p_ca.z();
    uv_a = p_ca.head<2>() / p_ca.z();
    p_w = T_w_a * T_b_c * p_ca;
    const Eigen::Vector3d p_cj = (T_w_j * T_b_c).inverse() * p_w;
    uv_j = p_cj.head<2>() / p_cj.z() + Eigen::Vector2d(1e-3, -2e-3);
    const Eigen::Isometry3d T_c_w = (T_w_j * T_b_c).inverse();
    const Eigen::Vector3d a_w = T_w_j * Eigen::Vector3d(10.0, 3.0, 5.0);
    const Eigen::Vector3d b_w = T_w_j * Eigen::Vector3d(40.0, 3.2, 5.3);
    raillomer::lineFromPlucker(a_w.cross(b_w - a_w), b_w - a_w, line.data());
    const Eigen::Vector3d a_c = T_c_w * a_w, b_c = T_c_w * b_w;
    s_uv = a_c.head<2>() / a_c.z() + Eigen::Vector2d(1e-3, 0.0);
    e_uv = b_c.head<2>() / b_c.z();
    n_w = Eigen::Vector3d(0.95, 0.3, 0.01).normalized();
    n_c = (T_c_w.linear() * n_w + Eigen::Vector3d(0.002, -0.001, 0.0)).normalized();
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

// Evaluates `cost` with all Jacobians in a loop. jac_sizes: residual_dim * ambient size per block.
void runCost(benchmark::State& state, const ceres::CostFunction& cost, const std::vector<const double*>& params) {
  std::vector<std::vector<double>> jac;
  for (const int n : cost.parameter_block_sizes()) jac.emplace_back(static_cast<size_t>(n * cost.num_residuals()));
  std::vector<double*> jac_ptrs;
  for (auto& j : jac) jac_ptrs.push_back(j.data());
  std::vector<double> residual(static_cast<size_t>(cost.num_residuals()));
  for (auto _ : state) {
    const bool ok = cost.Evaluate(params.data(), residual.data(), jac_ptrs.data());
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(residual.data());
    benchmark::DoNotOptimize(jac_ptrs.data());
    benchmark::ClobberMemory();
  }
}

void BM_VisualPoint_Analytic(benchmark::State& state) {
  const Fixture& fx = fixture();
  const raillomer::FactorCostFunction cost(std::make_shared<raillomer::factors::VisualPointFactor>(
      X(0), X(1), L(0), fx.uv_a, fx.uv_j, fx.T_b_c, raillomer::NoiseModel::isotropic(2, 1e-3)));
  runCost(state, cost, {fx.x_a.data(), fx.x_j.data(), &fx.rho});
}

void BM_VisualPoint_AutoDiff(benchmark::State& state) {
  const Fixture& fx = fixture();
  const ceres::AutoDiffCostFunction<raillomer::bench::VisualPointAutoDiff, 2, 7, 7, 1> cost(
      new raillomer::bench::VisualPointAutoDiff(fx.uv_a, fx.uv_j, fx.T_b_c,
                                                raillomer::factors::VisualPointOptions{}.min_cos_off_axis));
  runCost(state, cost, {fx.x_a.data(), fx.x_j.data(), &fx.rho});
}

void BM_DepthPrior_Analytic(benchmark::State& state) {
  const Fixture& fx = fixture();
  const raillomer::FactorCostFunction cost(std::make_shared<raillomer::factors::DepthPriorFactor>(
      L(0), 19.5, raillomer::factors::DepthPriorFactor::inverseDepthNoise(19.5, 0.05)));
  runCost(state, cost, {&fx.rho});
}

void BM_DepthPrior_AutoDiff(benchmark::State& state) {
  const Fixture& fx = fixture();
  const ceres::AutoDiffCostFunction<raillomer::bench::DepthPriorAutoDiff, 1, 1> cost(
      new raillomer::bench::DepthPriorAutoDiff(19.5));
  runCost(state, cost, {&fx.rho});
}

// The depth prior's evaluate alone (tangent Jacobian, no adapter): shows how much of
// BM_DepthPrior_Analytic is FactorCostFunction's fixed per-call cost rather than the factor.
void BM_DepthPrior_FactorOnly(benchmark::State& state) {
  const Fixture& fx = fixture();
  const raillomer::factors::DepthPriorFactor f(L(0), 19.5, nullptr);
  const double* params[1] = {&fx.rho};
  double residual = 0.0, jac = 0.0;
  double* jacs[1] = {&jac};
  for (auto _ : state) {
    const bool ok = f.evaluate(params, &residual, jacs);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(residual);
    benchmark::DoNotOptimize(jac);
    benchmark::ClobberMemory();
  }
}

void BM_VisualLine_Analytic(benchmark::State& state) {
  const Fixture& fx = fixture();
  const raillomer::FactorCostFunction cost(std::make_shared<raillomer::factors::VisualLineFactor>(
      X(1), L(1), fx.s_uv, fx.e_uv, fx.T_b_c, raillomer::NoiseModel::isotropic(2, 1e-3)));
  runCost(state, cost, {fx.x_j.data(), fx.line.data()});
}

void BM_VisualLine_AutoDiff(benchmark::State& state) {
  const Fixture& fx = fixture();
  const ceres::AutoDiffCostFunction<raillomer::bench::VisualLineAutoDiff, 2, 7, 5> cost(
      new raillomer::bench::VisualLineAutoDiff(fx.s_uv, fx.e_uv, fx.T_b_c));
  runCost(state, cost, {fx.x_j.data(), fx.line.data()});
}

void BM_VanishingPoint_Analytic(benchmark::State& state) {
  const Fixture& fx = fixture();
  const raillomer::FactorCostFunction cost(std::make_shared<raillomer::factors::VanishingPointFactor>(
      X(1), L(2), fx.n_c, fx.T_b_c, raillomer::NoiseModel::isotropic(2, 0.01)));
  runCost(state, cost, {fx.x_j.data(), fx.n_w.data()});
}

void BM_VanishingPoint_AutoDiff(benchmark::State& state) {
  const Fixture& fx = fixture();
  const ceres::AutoDiffCostFunction<raillomer::bench::VanishingPointAutoDiff, 2, 7, 3> cost(
      new raillomer::bench::VanishingPointAutoDiff(fx.n_c, fx.T_b_c));
  runCost(state, cost, {fx.x_j.data(), fx.n_w.data()});
}

}  // namespace

BENCHMARK(BM_VisualPoint_Analytic);
BENCHMARK(BM_VisualPoint_AutoDiff);
BENCHMARK(BM_DepthPrior_Analytic);
BENCHMARK(BM_DepthPrior_AutoDiff);
BENCHMARK(BM_DepthPrior_FactorOnly);
BENCHMARK(BM_VisualLine_Analytic);
BENCHMARK(BM_VisualLine_AutoDiff);
BENCHMARK(BM_VanishingPoint_Analytic);
BENCHMARK(BM_VanishingPoint_AutoDiff);

BENCHMARK_MAIN();
