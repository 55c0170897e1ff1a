// Vision factors: analytic evaluate-with-Jacobians through FactorCostFunction (tangent
// Jacobians times MinusJacobian, whitened) versus the same residual as a templated functor in
// ceres::AutoDiffCostFunction, on the same ambient parameter blocks, both producing ambient
// Jacobians. The functors (autodiff_vision.h) are checked equal to the factors' residuals in
// tests/factors/test_<name>.cc. Run from a Release build:
//   bench_vision_factors --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

#include "autodiff_vision.h"
#include "raillomer/factors/depth_prior.h"
#include "raillomer/factors/lidar_depth.h"
#include "raillomer/factors/vanishing_point.h"
#include "raillomer/factors/visual_line.h"
#include "raillomer/factors/visual_point.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/manifold.h"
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
  double lidar_depth_j;  // the point's LiDAR z-depth in camera j, m (0.1 m off the truth)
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
    lidar_depth_j = p_cj.z() + 0.1;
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

// The LidarDepthFactor residual as a templated functor on the same ambient blocks (pose 7,
// pose 7, rho 1), fixed extrinsic: r = rho / z_j - 1 / d_j with the same cheirality clamp
// z_j = max(h_z, c |h|). BM_LidarDepth_AutoDiff checks it equal to the factor before timing.
struct LidarDepthAutoDiff {
  LidarDepthAutoDiff(const Eigen::Vector2d& uv_anchor, double depth_m, const Eigen::Isometry3d& T_b_c,
                     double min_cos_off_axis)
      : u_a(uv_anchor.x(), uv_anchor.y(), 1.0),
        inv_depth(1.0 / depth_m),
        R_b_c(T_b_c.rotation()),
        t_b_c(T_b_c.translation()),
        c(min_cos_off_axis) {}

  template <typename T>
  bool operator()(const T* x_a, const T* x_j, const T* rho_p, T* r) const {
    using std::sqrt;
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const T rho = rho_p[0];
    const Eigen::Map<const Vec3> p_w_a(x_a);
    const Eigen::Map<const Vec3> p_w_j(x_j);
    const Vec3 t = t_b_c.cast<T>();
    const Vec3 g_ba = R_b_c.cast<T>() * u_a.cast<T>() + rho * t;
    const Vec3 g_w = raillomer::bench::rotationOf(x_a + 3) * g_ba + rho * (p_w_a - p_w_j);
    const Vec3 h = R_b_c.transpose().cast<T>() * (raillomer::bench::rotationOf(x_j + 3).transpose() * g_w - rho * t);
    const T z_min = T(c) * sqrt(h.squaredNorm());
    const T z = h.z() >= z_min ? h.z() : z_min;
    r[0] = rho / z - T(inv_depth);
    return true;
  }

  Eigen::Vector3d u_a;
  double inv_depth;
  Eigen::Matrix3d R_b_c;
  Eigen::Vector3d t_b_c;
  double c;
};

// Empty when both cost functions give the same residual and the same Jacobians in the tangent
// space Ceres works in (ambient Jacobian times the block's PlusJacobian: the AutoDiff ambient
// Jacobian, taken through the raw quaternion coordinates, differs from ours along the
// quaternion's norm, which Ceres never moves), relative 1e-10 (the same arithmetic in a
// different order, ~1e-15); else what differs.
std::string compareCosts(const ceres::CostFunction& a, const ceres::CostFunction& b,
                         const std::vector<const double*>& params, const std::vector<raillomer::ManifoldPtr>& manifolds) {
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const int nr = a.num_residuals();
  const int nb = static_cast<int>(manifolds.size());
  std::vector<RowMat> ja(nb), jb(nb);
  std::vector<double*> pa, pb;
  for (int i = 0; i < nb; ++i) {
    ja[i].setZero(nr, manifolds[i]->AmbientSize());
    jb[i].setZero(nr, manifolds[i]->AmbientSize());
    pa.push_back(ja[i].data());
    pb.push_back(jb[i].data());
  }
  std::vector<double> ra(nr), rb(nr);
  if (!a.Evaluate(params.data(), ra.data(), pa.data()) || !b.Evaluate(params.data(), rb.data(), pb.data()))
    return "evaluation failed";
  auto close = [](double x, double y) { return std::abs(x - y) <= 1e-10 * (1.0 + std::max(std::abs(x), std::abs(y))); };
  for (int k = 0; k < nr; ++k)
    if (!close(ra[k], rb[k])) return "residual " + std::to_string(k) + " differs";
  for (int i = 0; i < nb; ++i) {
    RowMat P(manifolds[i]->AmbientSize(), manifolds[i]->TangentSize());
    if (!manifolds[i]->PlusJacobian(params[i], P.data())) return "PlusJacobian failed";
    const RowMat ta = ja[i] * P, tb = jb[i] * P;
    for (int r = 0; r < ta.rows(); ++r)
      for (int c = 0; c < ta.cols(); ++c)
        if (!close(ta(r, c), tb(r, c))) return "tangent Jacobian of block " + std::to_string(i) + " differs";
  }
  return "";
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

// What the engine adds to Ceres for a depth prior (newCostFunction: the factor's dedicated
// SizedCostFunction<1, 1>), called through the base pointer it returns, as Ceres calls it.
void BM_DepthPrior_Analytic(benchmark::State& state) {
  const Fixture& fx = fixture();
  const std::unique_ptr<ceres::CostFunction> cost(raillomer::newCostFunction(
      std::make_shared<raillomer::factors::DepthPriorFactor>(
          L(0), 19.5, raillomer::factors::DepthPriorFactor::inverseDepthNoise(19.5, 0.05))));
  runCost(state, *cost, {&fx.rho});
}

// The same factor through the generic adapter (what it cost before it had a dedicated one).
void BM_DepthPrior_GenericAdapter(benchmark::State& state) {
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

// The same DepthPrior comparison with both cost functions called through a pointer the
// compiler cannot see through, as Ceres calls them (a virtual call from its evaluator): in
// BM_DepthPrior_AutoDiff the compiler knows the concrete type and inlines the whole AutoDiff
// evaluation into the loop, which no solver ever does.
void runCostOpaque(benchmark::State& state, const ceres::CostFunction& cost_ref,
                   const std::vector<const double*>& params) {
  const ceres::CostFunction* cost = &cost_ref;
  benchmark::DoNotOptimize(cost);  // the dynamic type is unknown from here on
  std::vector<std::vector<double>> jac;
  for (const int n : cost->parameter_block_sizes()) jac.emplace_back(static_cast<size_t>(n * cost->num_residuals()));
  std::vector<double*> jac_ptrs;
  for (auto& j : jac) jac_ptrs.push_back(j.data());
  std::vector<double> residual(static_cast<size_t>(cost->num_residuals()));
  for (auto _ : state) {
    const bool ok = cost->Evaluate(params.data(), residual.data(), jac_ptrs.data());
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(residual.data());
    benchmark::DoNotOptimize(jac_ptrs.data());
    benchmark::ClobberMemory();
  }
}

void BM_DepthPrior_AnalyticVirtual(benchmark::State& state) {
  const Fixture& fx = fixture();
  const std::unique_ptr<ceres::CostFunction> cost(raillomer::newCostFunction(
      std::make_shared<raillomer::factors::DepthPriorFactor>(
          L(0), 19.5, raillomer::factors::DepthPriorFactor::inverseDepthNoise(19.5, 0.05))));
  runCostOpaque(state, *cost, {&fx.rho});
}

void BM_DepthPrior_AutoDiffVirtual(benchmark::State& state) {
  const Fixture& fx = fixture();
  const ceres::AutoDiffCostFunction<raillomer::bench::DepthPriorAutoDiff, 1, 1> cost(
      new raillomer::bench::DepthPriorAutoDiff(19.5));
  runCostOpaque(state, cost, {&fx.rho});
}

// Ceres' evaluator calls the cost functions of a problem one after another, each through a
// base pointer, each on its own parameter block. For a residual whose evaluation is a couple of
// flops, one call per benchmark iteration measures the harness (DoNotOptimize, ClobberMemory:
// ~2 ns here, see BM_DepthPrior_FactorOnly) rather than the cost function; these evaluate 1024
// depth priors per iteration, as a window with 1024 of them would, and report time per prior.
void runDepthPriorBatch(benchmark::State& state, const std::vector<std::unique_ptr<ceres::CostFunction>>& costs) {
  const size_t n = costs.size();
  std::vector<double> rho(n), residual(n), jac(n);
  for (size_t i = 0; i < n; ++i) rho[i] = 1.0 / (5.0 + 0.05 * static_cast<double>(i));
  std::vector<const ceres::CostFunction*> ptrs;
  for (const auto& c : costs) ptrs.push_back(c.get());
  benchmark::DoNotOptimize(ptrs.data());
  for (auto _ : state) {
    for (size_t i = 0; i < n; ++i) {
      const double* params[1] = {&rho[i]};
      double* jacs[1] = {&jac[i]};
      ptrs[i]->Evaluate(params, &residual[i], jacs);
    }
    benchmark::DoNotOptimize(residual.data());
    benchmark::DoNotOptimize(jac.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(n));
}

constexpr int kDepthPriorBatch = 1024;

double batchDepth(int i) { return 5.0 + 0.07 * i; }

void BM_DepthPriorBatch_Analytic(benchmark::State& state) {
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  for (int i = 0; i < kDepthPriorBatch; ++i)
    costs.emplace_back(raillomer::newCostFunction(std::make_shared<raillomer::factors::DepthPriorFactor>(
        L(i), batchDepth(i), raillomer::factors::DepthPriorFactor::inverseDepthNoise(batchDepth(i), 0.05))));
  runDepthPriorBatch(state, costs);
}

void BM_DepthPriorBatch_AutoDiff(benchmark::State& state) {
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  for (int i = 0; i < kDepthPriorBatch; ++i)
    costs.emplace_back(new ceres::AutoDiffCostFunction<raillomer::bench::DepthPriorAutoDiff, 1, 1>(
        new raillomer::bench::DepthPriorAutoDiff(batchDepth(i))));
  runDepthPriorBatch(state, costs);
}

// The floor: a cost function that copies its parameter to the residual and writes a unit
// Jacobian, the least any evaluation of a 1-D residual on a 1-D block can do.
class CopyCost final : public ceres::SizedCostFunction<1, 1> {
 public:
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    residuals[0] = parameters[0][0];
    if (jacobians && jacobians[0]) jacobians[0][0] = 1.0;
    return true;
  }
};

void BM_DepthPriorBatch_CallFloor(benchmark::State& state) {
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  for (int i = 0; i < kDepthPriorBatch; ++i) costs.emplace_back(new CopyCost());
  runDepthPriorBatch(state, costs);
}

void BM_DepthPriorBatch_GenericAdapter(benchmark::State& state) {
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  for (int i = 0; i < kDepthPriorBatch; ++i)
    costs.emplace_back(new raillomer::FactorCostFunction(std::make_shared<raillomer::factors::DepthPriorFactor>(
        L(i), batchDepth(i), raillomer::factors::DepthPriorFactor::inverseDepthNoise(batchDepth(i), 0.05))));
  runDepthPriorBatch(state, costs);
}

void BM_LidarDepth_Analytic(benchmark::State& state) {
  const Fixture& fx = fixture();
  const raillomer::FactorCostFunction cost(std::make_shared<raillomer::factors::LidarDepthFactor>(
      X(0), X(1), L(0), fx.uv_a, fx.lidar_depth_j, fx.T_b_c,
      raillomer::factors::DepthPriorFactor::inverseDepthNoise(fx.lidar_depth_j, 0.05)));
  runCost(state, cost, {fx.x_a.data(), fx.x_j.data(), &fx.rho});
}

void BM_LidarDepth_AutoDiff(benchmark::State& state) {
  const Fixture& fx = fixture();
  const ceres::AutoDiffCostFunction<LidarDepthAutoDiff, 1, 7, 7, 1> cost(new LidarDepthAutoDiff(
      fx.uv_a, fx.lidar_depth_j, fx.T_b_c, raillomer::factors::LidarDepthOptions{}.min_cos_off_axis));
  // Same residual and Jacobians as the factor (unwhitened: no noise model on either).
  const raillomer::FactorCostFunction analytic(std::make_shared<raillomer::factors::LidarDepthFactor>(
      X(0), X(1), L(0), fx.uv_a, fx.lidar_depth_j, fx.T_b_c, nullptr));
  const std::string diff = compareCosts(analytic, cost, {fx.x_a.data(), fx.x_j.data(), &fx.rho},
                                        {raillomer::manifolds::pose(), raillomer::manifolds::pose(),
                                         raillomer::manifolds::vector(1)});
  if (!diff.empty()) {
    state.SkipWithError(("AutoDiff functor disagrees with LidarDepthFactor: " + diff).c_str());
    return;
  }
  runCost(state, cost, {fx.x_a.data(), fx.x_j.data(), &fx.rho});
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
BENCHMARK(BM_DepthPrior_GenericAdapter);
BENCHMARK(BM_DepthPriorBatch_Analytic);
BENCHMARK(BM_DepthPriorBatch_AutoDiff);
BENCHMARK(BM_DepthPriorBatch_GenericAdapter);
BENCHMARK(BM_DepthPriorBatch_CallFloor);
BENCHMARK(BM_DepthPrior_FactorOnly);
BENCHMARK(BM_DepthPrior_AnalyticVirtual);
BENCHMARK(BM_DepthPrior_AutoDiffVirtual);
BENCHMARK(BM_LidarDepth_Analytic);
BENCHMARK(BM_LidarDepth_AutoDiff);
BENCHMARK(BM_VisualLine_Analytic);
BENCHMARK(BM_VisualLine_AutoDiff);
BENCHMARK(BM_VanishingPoint_Analytic);
BENCHMARK(BM_VanishingPoint_AutoDiff);

BENCHMARK_MAIN();
