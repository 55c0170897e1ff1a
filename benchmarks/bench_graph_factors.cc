// Analytic factors through the Ceres adapter versus the same residual as a ceres::AutoDiff
// functor (benchmarks/autodiff_references.h), both returning whitened residuals and AMBIENT
// Jacobians (pose 7 ambient), i.e. exactly what Ceres asks a CostFunction for.
// tests/factors checks that the two agree to 1e-10, so these time equal work.
//
// Run (Release build):
//   bench_graph_factors --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
// and compare the medians: target analytic >= 2x faster than AutoDiff.
#include <memory>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <ceres/autodiff_cost_function.h>

#include "autodiff_references.h"
#include "raillomer/factors/between_pose.h"
#include "raillomer/factors/cross_level.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/factors/heading.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"

namespace {

using namespace raillomer;

// Evaluations cycle over a few linearization points so no single input is special.
constexpr int kPoints = 16;

Eigen::Isometry3d randomPose(std::mt19937_64& rng, double pos_sigma_m, double rot_sigma_rad) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = pos_sigma_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
  T.linear() = so3::exp<double>(rot_sigma_rad * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  return T;
}

const Eigen::Vector3d kGnssSigmas(0.02, 0.02, 0.05);
const Eigen::Matrix<double, 6, 1> kBetweenSigmas =
    (Eigen::Matrix<double, 6, 1>() << 0.05, 0.05, 0.1, 0.01, 0.01, 0.02).finished();

// Factors on one pose block (GNSS position, heading): the points and both cost functions.
struct PoseCase {
  std::vector<Eigen::Matrix<double, 7, 1>> x;
  std::vector<std::unique_ptr<ceres::CostFunction>> analytic, autodiff;
};

PoseCase makeGnss() {
  std::mt19937_64 rng(1);
  PoseCase c;
  const Eigen::Vector3d lever(0.5, -0.3, 1.8);
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Isometry3d T = randomPose(rng, 100.0, 1.0);
    const Eigen::Vector3d z = T * lever + randomPose(rng, 0.1, 0.0).translation();
    c.x.push_back(poseToAmbient(T));
    c.analytic.emplace_back(new FactorCostFunction(
        std::make_shared<factors::GnssPositionFactor>(X(i), z, lever, NoiseModel::diagonal(kGnssSigmas))));
    c.autodiff.emplace_back(new ceres::AutoDiffCostFunction<reference::GnssPositionResidual, 3, 7>(
        new reference::GnssPositionResidual{z, lever, kGnssSigmas.cwiseInverse()}));
  }
  return c;
}

struct BetweenCase {
  std::vector<Eigen::Matrix<double, 7, 1>> xi, xj;
  std::vector<std::unique_ptr<ceres::CostFunction>> analytic, autodiff;
};

BetweenCase makeBetween() {
  std::mt19937_64 rng(2);
  BetweenCase c;
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Isometry3d Ti = randomPose(rng, 100.0, 1.0);
    const Eigen::Isometry3d Tj = Ti * randomPose(rng, 5.0, 0.3);
    const Eigen::Isometry3d T_m = Ti.inverse() * Tj * randomPose(rng, 0.05, 0.01);
    c.xi.push_back(poseToAmbient(Ti));
    c.xj.push_back(poseToAmbient(Tj));
    c.analytic.emplace_back(new FactorCostFunction(std::make_shared<factors::BetweenPoseFactor>(
        X(i), X(i + 1), T_m, NoiseModel::diagonal(kBetweenSigmas))));
    c.autodiff.emplace_back(new ceres::AutoDiffCostFunction<reference::BetweenPoseResidual, 6, 7, 7>(
        new reference::BetweenPoseResidual{Eigen::Quaterniond(T_m.rotation()), T_m.translation(),
                                           kBetweenSigmas.cwiseInverse()}));
  }
  return c;
}

PoseCase makeHeading() {
  std::mt19937_64 rng(3);
  PoseCase c;
  const Eigen::Vector3d axis(0.0, -1.0, 0.0);  // the lateral rig's forward axis (-y of B)
  constexpr double kSigma = 0.002;
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Isometry3d T = randomPose(rng, 100.0, 0.3);
    const double ref = factors::headingOf(T.linear(), axis) + 0.01;
    c.x.push_back(poseToAmbient(T));
    c.analytic.emplace_back(new FactorCostFunction(
        std::make_shared<factors::HeadingFactor>(X(i), axis, ref, NoiseModel::isotropic(1, kSigma))));
    c.autodiff.emplace_back(new ceres::AutoDiffCostFunction<reference::HeadingResidual, 1, 7>(
        new reference::HeadingResidual{axis, ref, 1.0 / kSigma}));
  }
  return c;
}

PoseCase makeCrossLevel() {
  std::mt19937_64 rng(4);
  PoseCase c;
  const Eigen::Vector3d lateral(1.0, 0.0, 0.0);  // the lateral rig's left axis (+x of B)
  constexpr double kSigma = 0.004;               // rad: twice the rail detection's 2 mrad floor
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Isometry3d T = randomPose(rng, 100.0, 0.3);
    const double ref = factors::crossLevelOf(T.linear(), lateral) + 0.005;
    c.x.push_back(poseToAmbient(T));
    c.analytic.emplace_back(new FactorCostFunction(
        std::make_shared<factors::CrossLevelFactor>(X(i), lateral, ref, NoiseModel::isotropic(1, kSigma))));
    c.autodiff.emplace_back(new ceres::AutoDiffCostFunction<reference::CrossLevelResidual, 1, 7>(
        new reference::CrossLevelResidual{lateral, ref, 1.0 / kSigma}));
  }
  return c;
}

// Times one factor on a pose block with `Rows` residual rows.
template <int Rows>
void runPose(benchmark::State& state, const PoseCase& c, bool use_autodiff) {
  double r[Rows];
  double J[Rows * 7];
  double* jac[] = {J};
  int k = 0;
  for (auto _ : state) {
    const double* params[] = {c.x[k].data()};
    const ceres::CostFunction& f = use_autodiff ? *c.autodiff[k] : *c.analytic[k];
    benchmark::DoNotOptimize(f.Evaluate(params, r, jac));
    benchmark::ClobberMemory();
    k = (k + 1) % kPoints;
  }
  state.SetItemsProcessed(state.iterations());
}

void runBetween(benchmark::State& state, bool use_autodiff) {
  const BetweenCase c = makeBetween();
  double r[6];
  double Ji[6 * 7], Jj[6 * 7];
  double* jac[] = {Ji, Jj};
  int k = 0;
  for (auto _ : state) {
    const double* params[] = {c.xi[k].data(), c.xj[k].data()};
    const ceres::CostFunction& f = use_autodiff ? *c.autodiff[k] : *c.analytic[k];
    benchmark::DoNotOptimize(f.Evaluate(params, r, jac));
    benchmark::ClobberMemory();
    k = (k + 1) % kPoints;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_GnssPosition_Analytic(benchmark::State& state) { runPose<3>(state, makeGnss(), false); }
void BM_GnssPosition_AutoDiff(benchmark::State& state) { runPose<3>(state, makeGnss(), true); }
void BM_BetweenPose_Analytic(benchmark::State& state) { runBetween(state, false); }
void BM_BetweenPose_AutoDiff(benchmark::State& state) { runBetween(state, true); }
void BM_Heading_Analytic(benchmark::State& state) { runPose<1>(state, makeHeading(), false); }
void BM_Heading_AutoDiff(benchmark::State& state) { runPose<1>(state, makeHeading(), true); }
void BM_CrossLevel_Analytic(benchmark::State& state) { runPose<1>(state, makeCrossLevel(), false); }
void BM_CrossLevel_AutoDiff(benchmark::State& state) { runPose<1>(state, makeCrossLevel(), true); }

BENCHMARK(BM_GnssPosition_Analytic);
BENCHMARK(BM_GnssPosition_AutoDiff);
BENCHMARK(BM_BetweenPose_Analytic);
BENCHMARK(BM_BetweenPose_AutoDiff);
BENCHMARK(BM_Heading_Analytic);
BENCHMARK(BM_Heading_AutoDiff);
BENCHMARK(BM_CrossLevel_Analytic);
BENCHMARK(BM_CrossLevel_AutoDiff);

}  // namespace

BENCHMARK_MAIN();
