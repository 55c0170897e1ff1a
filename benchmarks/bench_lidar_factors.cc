// Evaluate-with-Jacobians cost of the LiDAR edge/plane, rail-plane and preintegrated-GNSS
// factors: the analytic factor through raillomer::FactorCostFunction versus the same residual
// as a templated functor in ceres::AutoDiffCostFunction (benchmarks/autodiff_lidar.h), both
// over the same ambient parameter blocks and both returning whitened residuals and ambient
// Jacobians. tests/factors/test_*.cc prove both sides compute the same values.
//
// Run (Release):  bench_lidar_factors --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "autodiff_lidar.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"

namespace {

using raillomer::NoiseModel;
using raillomer::keys::B;
using raillomer::keys::V;
using raillomer::keys::X;
namespace f = raillomer::factors;

const raillomer::Key kExtrinsic = raillomer::symbol('e', 0);

Eigen::Isometry3d makePose(const Eigen::Vector3d& rotvec, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = raillomer::so3::exp<double>(rotvec);
  T.translation() = t;
  return T;
}

// Ambient parameter blocks and Jacobian buffers for one cost function.
struct Problem {
  std::vector<Eigen::VectorXd> blocks;
  std::vector<const double*> params;
  std::vector<Eigen::VectorXd> jac;
  std::vector<double*> jptr;
  Eigen::VectorXd residual;

  Problem(const ceres::CostFunction& cf, std::vector<Eigen::VectorXd> b) : blocks(std::move(b)) {
    for (const auto& x : blocks) params.push_back(x.data());
    for (size_t i = 0; i < blocks.size(); ++i) jac.emplace_back(cf.num_residuals() * blocks[i].size());
    for (auto& j : jac) jptr.push_back(j.data());
    residual.resize(cf.num_residuals());
  }
};

void run(benchmark::State& state, const ceres::CostFunction& cf, Problem& p) {
  for (auto _ : state) {
    cf.Evaluate(p.params.data(), p.residual.data(), p.jptr.data());
    benchmark::DoNotOptimize(p.residual.data());
    benchmark::DoNotOptimize(p.jac.front().data());
    benchmark::ClobberMemory();
  }
}

// Runs the analytic (state.range(0) == 0) or AutoDiff (1) form of a factor.
template <typename FactorT>
void runFactor(benchmark::State& state, const std::shared_ptr<FactorT>& factor, std::vector<Eigen::VectorXd> blocks) {
  std::unique_ptr<ceres::CostFunction> cf;
  if (state.range(0) == 0) {
    cf = std::make_unique<raillomer::FactorCostFunction>(factor);
  } else {
    cf.reset(raillomer::bench::makeAutoDiff(*factor));
  }
  Problem p(*cf, std::move(blocks));
  run(state, *cf, p);
  state.SetLabel(state.range(0) == 0 ? "analytic" : "autodiff");
}

const Eigen::Isometry3d kTwb = makePose(Eigen::Vector3d(0.1, -0.2, 0.8), Eigen::Vector3d(120.0, -35.0, 4.0));
const Eigen::Isometry3d kTwb1 = makePose(Eigen::Vector3d(0.11, -0.19, 0.82), Eigen::Vector3d(121.9, -34.2, 4.05));
const Eigen::Isometry3d kTbl = makePose(Eigen::Vector3d(0.02, -0.05, 0.1), Eigen::Vector3d(1.5, 0.0, 0.8));

Eigen::VectorXd pose(const Eigen::Isometry3d& T) { return raillomer::poseToAmbient(T); }

void BM_LidarEdge(benchmark::State& state) {
  const Eigen::Vector3d p_l(12.0, 3.0, 1.0), e1(131.0, -30.0, 5.0), e2(131.2, -30.1, 7.0);
  const bool ext = state.range(1) != 0;
  auto fac = ext ? std::make_shared<f::LidarEdgeFactor>(X(0), kExtrinsic, p_l, e1, e2, NoiseModel::isotropic(2, 0.05))
                 : std::make_shared<f::LidarEdgeFactor>(X(0), p_l, e1, e2, kTbl, NoiseModel::isotropic(2, 0.05));
  std::vector<Eigen::VectorXd> blocks{pose(kTwb)};
  if (ext) blocks.push_back(pose(kTbl));
  runFactor(state, fac, blocks);
}

void BM_LidarPlane(benchmark::State& state) {
  const Eigen::Vector3d p_l(12.0, 3.0, 1.0), n(0.1, 0.9, 0.2);
  const bool ext = state.range(1) != 0;
  auto fac = ext ? std::make_shared<f::LidarPlaneFactor>(X(0), kExtrinsic, p_l, n, 20.0, NoiseModel::isotropic(1, 0.05))
                 : std::make_shared<f::LidarPlaneFactor>(X(0), p_l, n, 20.0, kTbl, NoiseModel::isotropic(1, 0.05));
  std::vector<Eigen::VectorXd> blocks{pose(kTwb)};
  if (ext) blocks.push_back(pose(kTbl));
  runFactor(state, fac, blocks);
}

void BM_RailPlane(benchmark::State& state) {
  const Eigen::Vector3d n0(0.02, -0.04, 1.0), n1(0.025, -0.035, 1.0);
  const bool ext = state.range(1) != 0;
  const auto noise = NoiseModel::diagonal(Eigen::Vector3d(0.005, 0.005, 0.02));
  auto fac = ext ? std::make_shared<f::RailPlaneFactor>(X(0), X(1), kExtrinsic, n0, 1.8, n1, 1.82, noise)
                 : std::make_shared<f::RailPlaneFactor>(X(0), X(1), n0, 1.8, n1, 1.82, kTbl, noise);
  std::vector<Eigen::VectorXd> blocks{pose(kTwb), pose(kTwb1)};
  if (ext) blocks.push_back(pose(kTbl));
  runFactor(state, fac, blocks);
}

void BM_GnssPreintegrated(benchmark::State& state) {
  f::PartialPreintegration pre;
  pre.dt = 0.3;
  pre.alpha = Eigen::Vector3d(6.0, 0.1, 0.44);
  pre.gamma = Eigen::Quaterniond(raillomer::so3::exp<double>(Eigen::Vector3d(0.001, 0.002, 0.03)));
  pre.dalpha_dba = -0.045 * Eigen::Matrix3d::Identity();
  pre.dalpha_dbg = raillomer::so3::hat<double>(Eigen::Vector3d(0.01, -0.02, 0.1));
  pre.dgamma_dbg = -0.3 * Eigen::Matrix3d::Identity();
  const bool bias = state.range(1) != 0;
  const Eigen::Vector3d z(126.0, -33.0, 5.5), lever(0.4, -0.3, 1.6);
  const auto noise = NoiseModel::covariance(Eigen::Vector3d(0.25, 0.25, 1.0).asDiagonal().toDenseMatrix());
  auto fac = bias ? std::make_shared<f::GnssPreintegratedFactor>(X(0), V(0), B(0), pre, z, lever, 9.80665, noise)
                  : std::make_shared<f::GnssPreintegratedFactor>(X(0), V(0), pre, z, lever, 9.80665, noise);
  Eigen::Matrix<double, 6, 1> b;
  b << 0.01, -0.02, 0.03, 0.001, -0.002, 0.003;
  std::vector<Eigen::VectorXd> blocks{pose(kTwb), Eigen::Vector3d(20.0, 0.5, 0.1)};
  if (bias) blocks.push_back(b);
  runFactor(state, fac, blocks);
}

// Args: {0 analytic | 1 autodiff, 0 fixed extrinsic / no bias | 1 estimated extrinsic / bias}.
#define RAILLOMER_BENCH_VARIANTS(fn) \
  BENCHMARK(fn)->ArgNames({"autodiff", "variant"})->Args({0, 0})->Args({1, 0})->Args({0, 1})->Args({1, 1})

RAILLOMER_BENCH_VARIANTS(BM_LidarEdge);
RAILLOMER_BENCH_VARIANTS(BM_LidarPlane);
RAILLOMER_BENCH_VARIANTS(BM_RailPlane);
RAILLOMER_BENCH_VARIANTS(BM_GnssPreintegrated);

}  // namespace

BENCHMARK_MAIN();
