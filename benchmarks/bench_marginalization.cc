// Marginalization of a window of 10 keyframes with 16-dim states (pose 6, velocity 3, biases 6,
// odometer scale 1) and 300 one-dimensional landmarks (inverse depths, each seen from its anchor
// frame and three others), plus a dense prior over the whole window from an earlier step.
//   Marginalize/AllLandmarksInOldest: all 300 anchored in the oldest frame (worst case: 316 dims out)
//   Marginalize/SpreadLandmarks: anchors spread evenly (30 go out with the oldest frame)
// Run: build/benchmarks/bench_marginalization --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <random>

#include "raillomer/graph/linear_factor.h"
#include "raillomer/graph/marginalization.h"

using namespace raillomer;

namespace {

struct Window {
  Values values;
  std::vector<FactorPtr> factors;
  std::vector<Key> marg;
};

FactorPtr randomFactor(std::mt19937_64& rng, const Values& v, const std::vector<Key>& keys, int rows) {
  std::normal_distribution<double> n(0.0, 1.0);
  int cols = 0;
  std::vector<ManifoldPtr> mans;
  std::vector<Eigen::VectorXd> x0;
  for (Key k : keys) {
    mans.push_back(v.manifold(k));
    x0.push_back(v.vector(k));
    cols += v.manifold(k)->TangentSize();
  }
  Eigen::MatrixXd J(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) J(r, c) = n(rng);
  Eigen::VectorXd r0(rows);
  for (int r = 0; r < rows; ++r) r0[r] = 0.1 * n(rng);
  return std::make_shared<LinearFactor>("synthetic", keys, mans, x0, J, r0, false);
}

Window makeWindow(bool all_in_oldest) {
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<int> other(1, 9);
  Window w;
  const int kFrames = 10;
  const int kLandmarks = 300;
  for (int i = 0; i < kFrames; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(10.0 * i, 0.0, 0.0);
    w.values.insertPose(X(i), T);
    w.values.insertVector(V(i), Eigen::Vector3d(10.0, 0.0, 0.0));
    w.values.insertVector(B(i), Eigen::VectorXd::Zero(6));
    w.values.insertVector(C(i), Eigen::VectorXd::Ones(1));
  }
  for (int i = 0; i + 1 < kFrames; ++i)  // preintegration-like: 19 rows over both states
    w.factors.push_back(randomFactor(rng, w.values, {X(i), V(i), B(i), C(i), X(i + 1), V(i + 1), B(i + 1), C(i + 1)}, 19));
  std::vector<Key> all;
  for (int i = 0; i < kFrames; ++i) all.insert(all.end(), {X(i), V(i), B(i), C(i)});
  w.factors.push_back(randomFactor(rng, w.values, all, 160));  // earlier prior, dense
  for (int l = 0; l < kLandmarks; ++l) {
    w.values.insertVector(L(l), Eigen::VectorXd::Constant(1, 0.1));
    const int anchor = all_in_oldest ? 0 : l % kFrames;
    for (int k = 0; k < 3; ++k) {
      int obs = (anchor + 1 + (other(rng) + k) % 9) % kFrames;
      if (obs == anchor) obs = (obs + 1) % kFrames;
      w.factors.push_back(randomFactor(rng, w.values, {X(anchor), X(obs), L(l)}, 2));
    }
    if (anchor == 0) w.marg.push_back(L(l));
  }
  w.marg.insert(w.marg.end(), {X(0), V(0), B(0), C(0)});
  return w;
}

void run(benchmark::State& state, bool all_in_oldest) {
  const Window w = makeWindow(all_in_oldest);
  MarginalizationReport rep;
  for (auto _ : state) {
    MarginalizationResult r = marginalize(w.factors, w.values, w.marg);
    benchmark::DoNotOptimize(r.prior);
    rep = r.report;
  }
  state.counters["marg_dim"] = rep.marginalized_dim;
  state.counters["prior_dim"] = rep.prior_dim;
  state.counters["factors"] = rep.factors_absorbed;
}

void BM_Marginalize_AllLandmarksInOldest(benchmark::State& s) { run(s, true); }
void BM_Marginalize_SpreadLandmarks(benchmark::State& s) { run(s, false); }

}  // namespace

BENCHMARK(BM_Marginalize_AllLandmarksInOldest)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Marginalize_SpreadLandmarks)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
