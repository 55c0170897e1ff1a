// IMU/odometer preintegration benchmarks (factors/preintegrated_imu_odom.h, imu_odom_factor.h).
//  - The factor's evaluate with Jacobians through FactorCostFunction (analytic tangent Jacobians
//    times MinusJacobian, whitened) against ceres::AutoDiffCostFunction over the same templated
//    residual and blocks (autodiff_imu_odom.h), for the IMU+ODO (19) and IMU-only (15) forms.
//    Target: AutoDiff / analytic >= 4.
//  - Preintegration throughput per sample, with covariance and bias-Jacobian propagation.
//    Target: < 1 us per sample.
// Run (Release):
//   bench_preintegration --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <cmath>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "autodiff_imu_odom.h"
#include "raillomer/factors/imu_odom_factor.h"
#include "raillomer/factors/preintegrated_imu_odom.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"

namespace {

using Eigen::Vector3d;
using raillomer::factors::ImuOdomFactor;
using raillomer::factors::ImuOdomParams;
using raillomer::factors::PreintegratedImuOdom;
using Vector6d = PreintegratedImuOdom::Vector6d;

constexpr double kRateHz = 400.0;
constexpr int kSamples = 400;  // 1 s keyframe interval

struct Reading {
  Vector3d acc, gyro;
  double speed;
};

// Smoothly varying readings of a vehicle at ~8 m/s (values only need to be realistic in size).
std::vector<Reading> readings(int n) {
  std::vector<Reading> r(n + 1);
  for (int k = 0; k <= n; ++k) {
    const double t = k / kRateHz;
    r[k].acc = Vector3d(0.3 * std::sin(0.9 * t), 0.5 * std::cos(0.7 * t), 9.81 + 0.1 * std::sin(2.0 * t));
    r[k].gyro = Vector3d(0.02 * std::sin(1.3 * t), -0.01 * std::cos(0.4 * t), 0.15 * std::sin(0.7 * t));
    r[k].speed = 8.0 + std::cos(0.5 * t);
  }
  return r;
}

ImuOdomParams params(bool odometer) {
  ImuOdomParams p;
  p.use_odometer = odometer;
  p.R_b_o = raillomer::so3::exp<double>(Vector3d(0.02, -0.03, 1.6));
  p.p_b_o = Vector3d(1.2, -0.5, -0.9);
  return p;
}

std::shared_ptr<PreintegratedImuOdom> measurement(bool odometer) {
  const std::vector<Reading> r = readings(kSamples);
  auto m = std::make_shared<PreintegratedImuOdom>(params(odometer), Vector6d::Zero(), 1.0, r[0].acc, r[0].gyro,
                                                  r[0].speed);
  for (int k = 1; k <= kSamples; ++k) m->integrate(1.0 / kRateHz, r[k].acc, r[k].gyro, r[k].speed);
  return m;
}

// Parameter blocks near (not at) the measurement's prediction, with a bias off b_lin.
struct Blocks {
  std::vector<std::vector<double>> x;
  std::vector<const double*> ptrs;
  std::vector<std::vector<double>> jac;
  std::vector<double*> jptrs;
  std::vector<double> residual;
};

Blocks blocksFor(const ImuOdomFactor& f) {
  const bool odo = f.measurement().usesOdometer();
  Eigen::Isometry3d Ti = Eigen::Isometry3d::Identity(), Tj = Eigen::Isometry3d::Identity();
  Ti.linear() = raillomer::so3::exp<double>(Vector3d(0.05, -0.02, 0.8));
  Ti.translation() = Vector3d(10.0, -3.0, 1.0);
  Tj.linear() = Ti.linear() * f.measurement().gamma().toRotationMatrix();
  Tj.translation() = Ti.translation() + Ti.linear() * Vector3d(8.1, 0.2, -0.1);
  const auto ai = raillomer::poseToAmbient(Ti), aj = raillomer::poseToAmbient(Tj);
  Blocks b;
  auto add = [&](std::vector<double> v) { b.x.push_back(std::move(v)); };
  add({ai.data(), ai.data() + 7});
  add({5.0, 6.0, 0.1});
  add({0.01, -0.02, 0.03, 0.001, -0.002, 0.001});
  if (odo) add({1.01});
  add({aj.data(), aj.data() + 7});
  add({5.2, 6.1, 0.0});
  add({0.011, -0.02, 0.03, 0.001, -0.002, 0.0012});
  if (odo) add({1.012});
  for (const auto& x : b.x) b.ptrs.push_back(x.data());
  b.residual.resize(f.residualDim());
  for (int i = 0; i < f.numBlocks(); ++i) b.jac.emplace_back(f.residualDim() * f.ambientDim(i));
  for (auto& j : b.jac) b.jptrs.push_back(j.data());
  return b;
}

void BM_FactorAnalytic(benchmark::State& state) {
  const bool odo = state.range(0) != 0;
  auto f = std::make_shared<ImuOdomFactor>(0, 1, measurement(odo));
  raillomer::FactorCostFunction cost(f);
  Blocks b = blocksFor(*f);
  for (auto _ : state) {
    cost.Evaluate(b.ptrs.data(), b.residual.data(), b.jptrs.data());
    benchmark::DoNotOptimize(b.residual.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel(odo ? "IMU+ODO 19" : "IMU-only 15");
}

// The factor alone (unwhitened residual and tangent Jacobians, no adapter): shows how much of
// the adapter figure is the dense 19x19 whitening and the MinusJacobian products.
void BM_FactorEvaluateTangent(benchmark::State& state) {
  const bool odo = state.range(0) != 0;
  auto f = std::make_shared<ImuOdomFactor>(0, 1, measurement(odo));
  Blocks b = blocksFor(*f);
  for (auto _ : state) {
    f->evaluate(b.ptrs.data(), b.residual.data(), b.jptrs.data());  // ambient-sized buffers suffice
    benchmark::DoNotOptimize(b.residual.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel(odo ? "IMU+ODO 19" : "IMU-only 15");
}

void BM_FactorAutoDiff(benchmark::State& state) {
  const bool odo = state.range(0) != 0;
  auto f = std::make_shared<ImuOdomFactor>(0, 1, measurement(odo));
  std::unique_ptr<ceres::CostFunction> cost(odo ? raillomer::bench::makeImuOdomAutoDiff(f)
                                                : raillomer::bench::makeImuOnlyAutoDiff(f));
  Blocks b = blocksFor(*f);
  for (auto _ : state) {
    cost->Evaluate(b.ptrs.data(), b.residual.data(), b.jptrs.data());
    benchmark::DoNotOptimize(b.residual.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel(odo ? "IMU+ODO 19" : "IMU-only 15");
}

// One keyframe interval (400 samples, 1 s) per iteration, including the measurement's
// construction; the per-sample figure is the "s_per_sample" counter.
void BM_PreintegratePerSample(benchmark::State& state) {
  const bool odo = state.range(0) != 0;
  const std::vector<Reading> r = readings(kSamples);
  const ImuOdomParams p = params(odo);
  for (auto _ : state) {
    PreintegratedImuOdom m(p, Vector6d::Zero(), 1.0, r[0].acc, r[0].gyro, r[0].speed);
    for (int k = 1; k <= kSamples; ++k) m.integrate(1.0 / kRateHz, r[k].acc, r[k].gyro, r[k].speed);
    benchmark::DoNotOptimize(m.alpha().data());
    benchmark::DoNotOptimize(m.J_phi_bg().data());
  }
  state.SetItemsProcessed(state.iterations() * kSamples);
  state.counters["s_per_sample"] =
      benchmark::Counter(kSamples, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(odo ? "IMU+ODO" : "IMU-only");
}

}  // namespace

BENCHMARK(BM_FactorAnalytic)->Arg(1)->Arg(0);
BENCHMARK(BM_FactorEvaluateTangent)->Arg(1)->Arg(0);
BENCHMARK(BM_FactorAutoDiff)->Arg(1)->Arg(0);
BENCHMARK(BM_PreintegratePerSample)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
