// Simulator throughput: stream the IMU, odometer and GNSS of the sim-hq-long preset (25.2 km,
// 1325 s; no disk) and report the real-time factor (simulated seconds per wall-clock second).
// Target: >= 50x real time. Run from a Release build:
//   bench_sim --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <chrono>

#include "raillomer/sim/scenario.h"
#include "raillomer/sim/simulated_stream.h"

namespace {

raillomer::sim::Scenario preset(const char* name) {
  return raillomer::sim::loadScenario(
      raillomer::sim::resolveScenarioPath(name, raillomer::sim::defaultConfigDir()));
}

void streamPreset(benchmark::State& state, const char* name, bool with_ground_truth) {
  const raillomer::sim::Scenario scenario = preset(name);
  double simulated_s = 0.0, wall_s = 0.0;
  std::size_t messages = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    raillomer::sim::SimulatedStream stream(scenario);
    double checksum = 0.0;
    if (with_ground_truth) {
      stream.setGroundTruthSink([&](const raillomer::io::GroundTruthState& g) { checksum += g.p_w_b.x(); });
    }
    while (auto m = stream.next()) {
      checksum += raillomer::io::messageTime(*m);
      ++messages;
    }
    benchmark::DoNotOptimize(checksum);
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    simulated_s += stream.world().profile().duration();
  }
  state.counters["real_time_factor"] = simulated_s / wall_s;
  state.counters["simulated_s"] = simulated_s / static_cast<double>(state.iterations());
  state.counters["messages"] = static_cast<double>(messages) / static_cast<double>(state.iterations());
}

void BM_StreamHqLong(benchmark::State& state) { streamPreset(state, "sim-hq-long", false); }
void BM_StreamHqLongWithGroundTruth(benchmark::State& state) { streamPreset(state, "sim-hq-long", true); }

}  // namespace

BENCHMARK(BM_StreamHqLong)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_StreamHqLongWithGroundTruth)->Iterations(1)->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
