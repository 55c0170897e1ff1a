// Simulator throughput: stream a preset (no disk) and report the real-time factor (simulated
// seconds per wall-clock second) and the peak resident memory of the process.
//  - IMU, odometer and GNSS of sim-hq-long (25.2 km, 1325 s). Target: >= 50x real time.
//  - issue 5: LiDAR (24,000 point slots per 0.1 s frame) + camera (10 Hz) + IMU/odometer/GNSS of
//    sim-ch-short (336 s); target >= 2x real time on 2 cores; and of the whole sim-hq-long, to
//    show it streams with bounded memory (peak RSS stays flat whatever the length).
// Run from a Release build:
//   bench_sim --benchmark_counters_tabular=true [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <chrono>
#include <variant>

#include "raillomer/sim/scenario.h"
#include "raillomer/sim/simulated_stream.h"

namespace {

raillomer::sim::Scenario preset(const char* name) {
  return raillomer::sim::loadScenario(
      raillomer::sim::resolveScenarioPath(name, raillomer::sim::defaultConfigDir()));
}

// CPU time of the whole process (all threads), s.
double processCpuS() {
  struct rusage u {};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double peakRssMiB() {
  struct rusage u {};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

void streamPreset(benchmark::State& state, const char* name, bool with_ground_truth,
                  raillomer::sim::SensorSelection sensors = {}) {
  const raillomer::sim::Scenario scenario = preset(name);
  double simulated_s = 0.0, wall_s = 0.0;
  const double cpu0 = processCpuS();
  std::size_t messages = 0, lidar_points = 0, frames = 0, images = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    raillomer::sim::SimulatedStream stream(scenario, sensors);
    double checksum = 0.0;
    if (with_ground_truth) {
      stream.setGroundTruthSink([&](const raillomer::io::GroundTruthState& g) { checksum += g.p_w_b.x(); });
    }
    while (auto m = stream.next()) {
      checksum += raillomer::io::messageTime(*m);
      ++messages;
      if (const auto* f = std::get_if<raillomer::io::LidarFrame>(&*m)) {
        lidar_points += f->points.size();
        ++frames;
      } else if (std::holds_alternative<raillomer::io::CameraImage>(*m)) {
        ++images;
      }
    }
    benchmark::DoNotOptimize(checksum);
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    simulated_s += stream.world().profile().duration();
  }
  state.counters["real_time_factor"] = simulated_s / wall_s;
  // Simulated seconds per CPU-second of all threads, divided by the 2 cores: the real-time factor
  // the run reaches on an otherwise idle 2-core machine if its threads keep both cores busy
  // (equal to real_time_factor when they do and nothing else runs; higher under load).
  const double cpu_s = processCpuS() - cpu0;
  state.counters["cpu_s_per_sim_s"] = cpu_s / simulated_s;
  state.counters["rtf_2core_cpu_bound"] = simulated_s / (cpu_s / 2.0);
  state.counters["simulated_s"] = simulated_s / static_cast<double>(state.iterations());
  state.counters["messages"] = static_cast<double>(messages) / static_cast<double>(state.iterations());
  const double n = static_cast<double>(state.iterations());
  if (sensors.lidar) {
    state.counters["lidar_frames"] = static_cast<double>(frames) / n;
    state.counters["points_per_frame"] = frames ? static_cast<double>(lidar_points) / static_cast<double>(frames) : 0.0;
  }
  if (sensors.camera) state.counters["images"] = static_cast<double>(images) / n;
  state.counters["peak_rss_MiB"] = peakRssMiB();
}

void BM_StreamHqLong(benchmark::State& state) { streamPreset(state, "sim-hq-long", false); }
void BM_StreamHqLongWithGroundTruth(benchmark::State& state) { streamPreset(state, "sim-hq-long", true); }
void BM_StreamChShortLidarCamera(benchmark::State& state) {
  streamPreset(state, "sim-ch-short", true, raillomer::sim::SensorSelection::all());
}
void BM_StreamChShortLidarOnly(benchmark::State& state) {
  streamPreset(state, "sim-ch-short", true, raillomer::sim::SensorSelection{true, false});
}
void BM_StreamChShortCameraOnly(benchmark::State& state) {
  streamPreset(state, "sim-ch-short", true, raillomer::sim::SensorSelection{false, true});
}
void BM_StreamHqLongLidarCamera(benchmark::State& state) {
  streamPreset(state, "sim-hq-long", true, raillomer::sim::SensorSelection::all());
}

}  // namespace

BENCHMARK(BM_StreamHqLong)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_StreamHqLongWithGroundTruth)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_StreamChShortLidarCamera)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_StreamChShortLidarOnly)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_StreamChShortCameraOnly)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_StreamHqLongLidarCamera)->Iterations(1)->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
