// Throughput of the dataset folder reader and writer (messages per second), of the exact
// number formatting they rely on, and of the LiDAR frame (binary PCD) and image (PNG) files:
// MB/s of payload and the time ratio to a plain fopen/fwrite/fclose (fopen/fread) of the same
// bytes, measured in the same iterations. Run from a Release build.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <time.h>
#include <unistd.h>

#include "raillomer/io/dataset_reader.h"
#include "raillomer/io/dataset_writer.h"
#include "raillomer/io/image_file.h"
#include "raillomer/io/pcd.h"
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

// ---------------------------------------------------------------- LiDAR frames and images

constexpr std::size_t kFramePoints = 24000;  // one 0.1 s frame at 240,000 points/s
constexpr int kImageWidth = 640, kImageHeight = 512;

raillomer::io::LidarFrame benchFrame(double t) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  raillomer::io::LidarFrame f;
  f.t = t;
  f.duration_s = 0.1;
  f.points.resize(kFramePoints);
  for (std::size_t i = 0; i < kFramePoints; ++i) {
    auto& p = f.points[i];
    p.x = 2.f + 150.f * u(rng);
    p.y = p.x * (u(rng) - 0.5f) * 1.5f;
    p.z = p.x * (u(rng) - 0.5f) * 0.45f;
    p.intensity = std::floor(255.f * u(rng));
    p.time_offset_s = static_cast<float>(0.1 * static_cast<double>(i) / kFramePoints);
  }
  return f;
}

// A camera-like image: a smooth bright upper part with sensor noise, a textured lower part
// (ballast-like), so that PNG compresses it about as much as a rendered or real image.
raillomer::io::CameraImage benchImage(double t) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  raillomer::io::CameraImage im;
  im.t = t;
  im.width = kImageWidth;
  im.height = kImageHeight;
  im.pixels.resize(static_cast<std::size_t>(kImageWidth) * kImageHeight);
  for (int r = 0; r < kImageHeight; ++r)
    for (int c = 0; c < kImageWidth; ++c) {
      const double v = r < kImageHeight * 2 / 5
                           ? 180.0 - 0.1 * r + 2.0 * g(rng)
                           : 60.0 + 40.0 * ((r * 7 + c * 3) % 17) / 17.0 + 25.0 * std::sin(c * 0.37 + r * 0.21) +
                                 6.0 * g(rng);
      im.pixels[static_cast<std::size_t>(r) * kImageWidth + c] =
          static_cast<std::uint8_t>(std::min(255.0, std::max(0.0, std::round(v))));
    }
  return im;
}

double secondsOf(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

void fwriteFile(const std::string& path, const void* data, std::size_t bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(data, 1, bytes, f) != bytes || std::fclose(f) != 0) throw std::runtime_error("fwrite " + path);
}

void freadFile(const std::string& path, std::vector<char>& buf) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f || std::fread(buf.data(), 1, buf.size(), f) != buf.size() || std::fclose(f) != 0)
    throw std::runtime_error("fread " + path);
}

double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Times `op` and the plain-stdio reference `ref` in each iteration (manual time = op only) and
// reports payload MB/s of both and op time / reference time, in wall-clock time and in this
// thread's CPU time (the CPU figures are the meaningful ones on a loaded machine; wall time
// includes waiting for the disk and for other processes).
template <typename Op, typename Ref>
void timeAgainstStdio(benchmark::State& state, std::size_t payload_bytes, Op op, Ref ref) {
  double op_s = 0, ref_s = 0, op_cpu_s = 0, ref_cpu_s = 0;
  for (auto _ : state) {
    const double c0 = threadCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    op();
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = threadCpuSeconds();
    ref();
    const auto t2 = std::chrono::steady_clock::now();
    const double c2 = threadCpuSeconds();
    state.SetIterationTime(secondsOf(t0, t1));
    op_s += secondsOf(t0, t1);
    ref_s += secondsOf(t1, t2);
    op_cpu_s += c1 - c0;
    ref_cpu_s += c2 - c1;
  }
  const double mb = static_cast<double>(payload_bytes) * static_cast<double>(state.iterations()) / 1e6;
  state.counters["MB_per_s"] = mb / op_s;
  state.counters["stdio_MB_per_s"] = mb / ref_s;
  state.counters["x_stdio"] = op_s / ref_s;
  state.counters["cpu_MB_per_s"] = mb / op_cpu_s;
  state.counters["cpu_x_stdio"] = op_cpu_s / ref_cpu_s;
}

void BM_PcdWrite(benchmark::State& state) {
  const std::string dir = benchDir() + "_pcdw";
  std::filesystem::create_directories(dir);
  const auto frame = benchFrame(1.0);
  const std::size_t bytes = frame.points.size() * sizeof(raillomer::io::LidarPoint);
  timeAgainstStdio(
      state, bytes, [&] { raillomer::io::writePcd(dir + "/f.pcd", frame); },
      [&] { fwriteFile(dir + "/f.raw", frame.points.data(), bytes); });
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_PcdWrite)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_PcdRead(benchmark::State& state) {
  const std::string dir = benchDir() + "_pcdr";
  std::filesystem::create_directories(dir);
  const auto frame = benchFrame(1.0);
  const std::size_t bytes = frame.points.size() * sizeof(raillomer::io::LidarPoint);
  raillomer::io::writePcd(dir + "/f.pcd", frame);
  fwriteFile(dir + "/f.raw", frame.points.data(), bytes);
  std::vector<char> buf(bytes);
  timeAgainstStdio(
      state, bytes, [&] { benchmark::DoNotOptimize(raillomer::io::readPcd(dir + "/f.pcd", 1.0, 0.1)); },
      [&] {
        freadFile(dir + "/f.raw", buf);
        benchmark::DoNotOptimize(buf.data());
      });
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_PcdRead)->UseManualTime()->Unit(benchmark::kMicrosecond);

// Argument: zlib level (the dataset writer uses raillomer::io::kDefaultPngCompressionLevel).
void BM_PngWrite(benchmark::State& state) {
  const std::string dir = benchDir() + "_pngw";
  std::filesystem::create_directories(dir);
  const auto image = benchImage(1.0);
  const int level = static_cast<int>(state.range(0));
  timeAgainstStdio(
      state, image.pixels.size(), [&] { raillomer::io::writePng(dir + "/i.png", image, level); },
      [&] { fwriteFile(dir + "/i.raw", image.pixels.data(), image.pixels.size()); });
  state.counters["compression_ratio"] =
      static_cast<double>(image.pixels.size()) / static_cast<double>(std::filesystem::file_size(dir + "/i.png"));
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_PngWrite)->Arg(0)->Arg(1)->Arg(3)->Arg(6)->Arg(9)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_PngRead(benchmark::State& state) {
  const std::string dir = benchDir() + "_pngr";
  std::filesystem::create_directories(dir);
  const auto image = benchImage(1.0);
  raillomer::io::writePng(dir + "/i.png", image);
  fwriteFile(dir + "/i.raw", image.pixels.data(), image.pixels.size());
  std::vector<char> buf(image.pixels.size());
  timeAgainstStdio(
      state, image.pixels.size(), [&] { benchmark::DoNotOptimize(raillomer::io::readPng(dir + "/i.png", 1.0)); },
      [&] {
        freadFile(dir + "/i.raw", buf);
        benchmark::DoNotOptimize(buf.data());
      });
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_PngRead)->UseManualTime()->Unit(benchmark::kMicrosecond);

// One second of a Livox-like LiDAR (10 frames of 24,000 points) and a 20 Hz 640x512 camera
// through DatasetWriter and back through DatasetReader; real_time_factor = 1 s / time taken
// (wall clock; cpu_: this thread's CPU time).
void BM_DatasetLidarCameraSecond(benchmark::State& state) {
  const std::string dir = benchDir() + "_lc";
  const auto frame = benchFrame(0.0);
  const auto image = benchImage(0.0);
  double total_s = 0, total_cpu_s = 0;
  for (auto _ : state) {
    const double c0 = threadCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    {
      raillomer::io::DatasetWriter w(dir, raillomer::io::Calibration{});
      auto f = frame;
      auto im = image;
      for (int k = 0; k < 20; ++k) {
        if (k % 2 == 0) {
          f.t = 0.05 * k;
          w.write(f);
        }
        im.t = 0.05 * k + 0.025;
        w.write(im);
      }
      w.close();
    }
    int n = 0;
    raillomer::io::DatasetReader reader(dir);
    while (auto m = reader.next()) ++n;
    if (n != 30) state.SkipWithError("wrong message count");
    total_s += secondsOf(t0, std::chrono::steady_clock::now());
    total_cpu_s += threadCpuSeconds() - c0;
  }
  state.counters["real_time_factor"] = static_cast<double>(state.iterations()) / total_s;
  state.counters["cpu_real_time_factor"] = static_cast<double>(state.iterations()) / total_cpu_s;
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_DatasetLidarCameraSecond)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
