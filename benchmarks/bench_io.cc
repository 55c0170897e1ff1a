// Throughput of the dataset folder reader and writer (messages per second), and of the exact
// number formatting they rely on. Run from a Release build.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>
#include <string>

#include <unistd.h>

#include "raillomer/io/dataset_reader.h"
#include "raillomer/io/dataset_writer.h"
#include "raillomer/io/text_format.h"

namespace {

std::string benchDir() {
  return (std::filesystem::temp_directory_path() / ("raillomer_bench_io_" + std::to_string(::getpid()))).string();
}

// 400 Hz IMU, 100 Hz odometer, 1 Hz GNSS for `seconds`.
void writeDataset(const std::string& dir, int seconds) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  raillomer::io::DatasetWriter w(dir, raillomer::io::Calibration{});
  for (int i = 0; i < seconds * 400; ++i) {
    raillomer::io::ImuSample s;
    s.t = i / 400.0;
    s.gyro_b = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.01;
    s.accel_b = Eigen::Vector3d(g(rng), g(rng), 9.81 + g(rng));
    w.write(s);
    if (i % 4 == 0) {
      raillomer::io::OdometerSample o;
      o.t = s.t;
      o.speed = 20.0 + g(rng);
      w.write(o);
    }
    if (i % 400 == 0) {
      raillomer::io::GnssFix f;
      f.t = s.t;
      f.lat_deg = 47.0 + 1e-5 * g(rng);
      f.lon_deg = 8.0 + 1e-5 * g(rng);
      w.write(f);
    }
  }
  w.close();
}

void BM_DatasetWrite(benchmark::State& state) {
  const std::string dir = benchDir() + "_w";
  for (auto _ : state) writeDataset(dir, static_cast<int>(state.range(0)));
  state.SetItemsProcessed(state.iterations() * state.range(0) * 501);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_DatasetWrite)->Arg(60)->Unit(benchmark::kMillisecond);

void BM_DatasetRead(benchmark::State& state) {
  const std::string dir = benchDir() + "_r";
  writeDataset(dir, static_cast<int>(state.range(0)));
  std::int64_t n = 0;
  for (auto _ : state) {
    raillomer::io::DatasetReader reader(dir);
    while (auto m = reader.next()) {
      benchmark::DoNotOptimize(m);
      ++n;
    }
  }
  state.SetItemsProcessed(n);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_DatasetRead)->Arg(60)->Unit(benchmark::kMillisecond);

void BM_FormatParseDouble(benchmark::State& state) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> xs(1024);
  for (auto& x : xs) x = g(rng);
  for (auto _ : state)
    for (double x : xs) benchmark::DoNotOptimize(raillomer::io::parseDouble(raillomer::io::formatDouble(x)));
  state.SetItemsProcessed(state.iterations() * 1024);
}
BENCHMARK(BM_FormatParseDouble);

}  // namespace

BENCHMARK_MAIN();
