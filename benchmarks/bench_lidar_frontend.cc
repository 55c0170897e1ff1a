// LiDAR front end cost per 0.1 s frame of 24,000 Livox-like slots (frontends/lidar):
//  - BM_Preprocess: range / non-finite / intensity filtering.
//  - BM_Deskew: motion model from 400 Hz IMU + odometer samples, then the per-point 6-DoF pose.
//  - BM_FeaturesSequence / BM_FeaturesSpatial: edge and plane extraction (incl. voxel grid).
//  - BM_VoxelDownsample: the hash grid alone on all points of the frame.
//  - BM_Degeneracy: 6x6 information of ~2000 plane rows and its eigen-analysis.
// Scene: the synthetic box room of tests/frontends/lidar/synthetic_scans.h (every slot returns),
// 2 cm range noise, the sensor moving at 30 m/s. Run from a Release build:
//   bench_lidar_frontend --benchmark_counters_tabular=true
//
// The benchmark needs raillomer::lidar: benchmarks/CMakeLists.txt links the libraries listed in
// its foreach; until "lidar" is in that list this file compiles to an empty benchmark program
// rather than breaking the build.
#include <benchmark/benchmark.h>

#if __has_include("raillomer/lidar/features.h")
#include <vector>

#include "../tests/frontends/lidar/synthetic_scans.h"
#include "raillomer/lidar/degeneracy.h"
#include "raillomer/lidar/deskew.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/preprocess.h"
#include "raillomer/lidar/voxel.h"

namespace {

namespace lt = raillomer::lidar::test;
using namespace raillomer::lidar;

Eigen::Isometry3d poseAt(double t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(30.0 * t - 3.0, 0.0, 0.0);  // 30 m/s along x
  return T;
}

const raillomer::io::LidarFrame& frame() {
  static const raillomer::io::LidarFrame f = [] {
    lt::ScanConfig c;
    c.range_noise_m = 0.02;
    return lt::scan(lt::boxRoom(), poseAt, 0.0, c);
  }();
  return f;
}

std::vector<BodyMotionSample> bodySamples() {
  std::vector<raillomer::io::ImuSample> imu;
  std::vector<raillomer::io::OdometerSample> odo;
  for (int i = -4; i <= 44; ++i) {
    raillomer::io::ImuSample s;
    s.t = i / 400.0;
    s.accel_b = Eigen::Vector3d(0, 0, 9.81);
    imu.push_back(s);
  }
  for (int i = -1; i <= 11; ++i) odo.push_back({i / 100.0, 30.0});
  return bodySamplesFromImuOdometer(imu, odo, Eigen::Vector3d::Zero(), 1.0, Eigen::Isometry3d::Identity(), 0.02);
}

void BM_Preprocess(benchmark::State& state) {
  const PreprocessConfig c;
  for (auto _ : state) benchmark::DoNotOptimize(preprocess(frame(), c));
  state.counters["points"] = double(frame().points.size());
}
BENCHMARK(BM_Preprocess)->Unit(benchmark::kMillisecond);

void BM_Deskew(benchmark::State& state) {
  const PreprocessedFrame pre = preprocess(frame(), PreprocessConfig{});
  const std::vector<BodyMotionSample> body = bodySamples();
  for (auto _ : state) {
    const MotionModel model(body, pre.t, pre.t + pre.duration_s, Eigen::Isometry3d::Identity(), MotionModelConfig{});
    benchmark::DoNotOptimize(deskew(pre, model));
  }
}
BENCHMARK(BM_Deskew)->Unit(benchmark::kMillisecond);

void features(benchmark::State& state, FeatureMethod method) {
  const std::vector<BodyMotionSample> body = bodySamples();
  const PreprocessedFrame pre0 = preprocess(frame(), PreprocessConfig{});
  const MotionModel model(body, pre0.t, pre0.t + pre0.duration_s, Eigen::Isometry3d::Identity(), MotionModelConfig{});
  const PreprocessedFrame pre = deskew(pre0, model);
  FeatureConfig c = lt::featureConfig();
  c.method = method;
  FeatureSet f;
  for (auto _ : state) {
    f = extractFeatures(pre, c);
    benchmark::DoNotOptimize(f);
  }
  state.counters["edges"] = double(f.edges_l.size());
  state.counters["planes"] = double(f.planes_l.size());
}
void BM_FeaturesSequence(benchmark::State& state) { features(state, FeatureMethod::kSequence); }
void BM_FeaturesSpatial(benchmark::State& state) { features(state, FeatureMethod::kSpatial); }
BENCHMARK(BM_FeaturesSequence)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FeaturesSpatial)->Unit(benchmark::kMillisecond);

void BM_VoxelDownsample(benchmark::State& state) {
  std::vector<Eigen::Vector3f> pts;
  for (const auto& p : frame().points) pts.emplace_back(p.x, p.y, p.z);
  std::size_t n = 0;
  for (auto _ : state) {
    const auto out = voxelDownsample(pts, 0.4);
    n = out.size();
    benchmark::DoNotOptimize(out);
  }
  state.counters["voxels"] = double(n);
}
BENCHMARK(BM_VoxelDownsample)->Unit(benchmark::kMillisecond);

void BM_Degeneracy(benchmark::State& state) {
  const int rows = 2000;
  std::vector<Eigen::Vector3d> n(rows), p(rows);
  for (int i = 0; i < rows; ++i) {
    n[i] = Eigen::Vector3d(std::cos(i * 0.37), std::sin(i * 0.37), 0.2 * std::sin(i * 1.3)).normalized();
    p[i] = 10.0 * n[i] + Eigen::Vector3d(0.1 * i, 0.0, 0.0);
  }
  for (auto _ : state) {
    PoseInformation info;
    for (int i = 0; i < rows; ++i) info.addPlanePoint(n[i], Eigen::Matrix3d::Identity(), p[i]);
    benchmark::DoNotOptimize(analyzeDegeneracy(info.matrix(), DegeneracyConfig{}));
  }
}
BENCHMARK(BM_Degeneracy)->Unit(benchmark::kMicrosecond);

}  // namespace
#endif

BENCHMARK_MAIN();
