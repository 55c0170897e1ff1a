// LiDAR front end cost per 0.1 s frame of 24,000 Livox-like slots (frontends/lidar):
//  - BM_Preprocess: range / non-finite / intensity filtering.
//  - BM_Deskew/T: motion model from 400 Hz IMU + odometer samples, then the per-point 6-DoF pose
//    (T = 1: on the caller; 2: on a ThreadPool of 2, in pieces).
//  - BM_FeaturesSequence / BM_FeaturesSpatial: edge and plane extraction (incl. voxel grid).
//  - BM_VoxelDownsample: the hash grid alone on all points of the frame.
//  - BM_FeaturesSequenceWorkspace/T: the same with the caller's FeatureWorkspace (the pipeline's
//    way: no per-frame allocation), T = 1: on the caller; 2: its passes on a ThreadPool of 2.
//  - BM_Degeneracy: 6x6 information of ~2000 plane rows and its eigen-analysis.
//  - BM_ScanToMap_DenseLm / _Ceres: scan-to-map registration of the box room's features
//    against a 3-keyframe map from a guess 5 cm / 0.3 deg off, with the two pose solvers (the
//    same result; RegistrationConfig::solver).
//  - BM_Correspondences_Fresh/T / _Cached/T: one findCorrespondences pass after a 2 mm move,
//    without and with the neighbour cache of the previous pass (the same correspondences); T as
//    for BM_Deskew.
// Scene: the synthetic box room of tests/frontends/lidar/synthetic_scans.h (every slot returns),
// 2 cm range noise, the sensor moving at 30 m/s. Run from a Release build:
//   bench_lidar_frontend --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "../tests/frontends/lidar/synthetic_scans.h"
#include "raillomer/graph/thread_pool.h"
#include "raillomer/lidar/degeneracy.h"
#include "raillomer/lidar/deskew.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/preprocess.h"
#include "raillomer/lidar/registration.h"
#include "raillomer/lidar/voxel.h"

namespace {

namespace lt = raillomer::lidar::test;
using namespace raillomer::lidar;
using raillomer::ThreadPool;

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

// Threads: state.range(0) (1 = no pool, the caller alone; 2 = a ThreadPool of 2, the caller
// and one worker). Wall time: the pool's worker is not the benchmark's thread.
std::unique_ptr<ThreadPool> poolOf(const benchmark::State& state) {
  return state.range(0) > 1 ? std::make_unique<ThreadPool>(int(state.range(0))) : nullptr;
}

void BM_Deskew(benchmark::State& state) {
  const PreprocessedFrame pre = preprocess(frame(), PreprocessConfig{});
  const std::vector<BodyMotionSample> body = bodySamples();
  const std::unique_ptr<ThreadPool> pool = poolOf(state);
  for (auto _ : state) {
    const MotionModel model(body, pre.t, pre.t + pre.duration_s, Eigen::Isometry3d::Identity(), MotionModelConfig{});
    benchmark::DoNotOptimize(deskew(pre, model, pool.get()));
  }
}
BENCHMARK(BM_Deskew)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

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
PreprocessedFrame deskewedFrame() {
  const PreprocessedFrame pre0 = preprocess(frame(), PreprocessConfig{});
  const MotionModel model(bodySamples(), pre0.t, pre0.t + pre0.duration_s, Eigen::Isometry3d::Identity(),
                          MotionModelConfig{});
  return deskew(pre0, model);
}

void BM_FeaturesSequenceWorkspace(benchmark::State& state) {
  const PreprocessedFrame pre = deskewedFrame();
  const FeatureConfig c = lt::featureConfig();
  const std::unique_ptr<ThreadPool> pool = poolOf(state);
  FeatureWorkspace ws;
  FeatureSet f;
  for (auto _ : state) {
    f = extractFeatures(pre, c, &ws, pool.get());
    benchmark::DoNotOptimize(f);
  }
  state.counters["edges"] = double(f.edges_l.size());
  state.counters["planes"] = double(f.planes_l.size());
}
BENCHMARK(BM_FeaturesSequenceWorkspace)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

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

// Features of the box room seen from x = 0, 0.5, 1.0 m (the map, in W = the first L) and from
// x = 1.5 m (the scan, in its L).
struct RegistrationCase {
  LocalMap map;
  std::vector<Eigen::Vector3d> edges_l, planes_l;
  Eigen::Isometry3d T_w_l = Eigen::Isometry3d::Identity();
};
const RegistrationCase& registrationCase() {
  static const RegistrationCase rc = [] {
    RegistrationCase r;
    FeatureConfig fc = lt::featureConfig();
    auto featuresAt = [&](double x, std::vector<Eigen::Vector3d>* e, std::vector<Eigen::Vector3d>* p) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation().x() = x;
      lt::ScanConfig c;
      c.range_noise_m = 0.02;
      c.seed = std::uint64_t(1 + 10 * x);
      const FeatureSet f = extractFeatures(preprocess(lt::scan(lt::boxRoom(), lt::staticPose(T), 0.0, c),
                                                      PreprocessConfig{}), fc);
      for (const auto& q : f.edges_l) e->push_back(q.cast<double>());
      for (const auto& q : f.planes_l) p->push_back(q.cast<double>());
      return T;
    };
    for (int k = 0; k < 3; ++k) {
      std::vector<Eigen::Vector3d> e, p;
      const Eigen::Isometry3d T = featuresAt(0.5 * k, &e, &p);
      for (auto& q : e) q = T * q;
      for (auto& q : p) q = T * q;
      r.map.insertKeyframe(std::uint64_t(k), e, p);
    }
    r.T_w_l = featuresAt(1.5, &r.edges_l, &r.planes_l);
    return r;
  }();
  return rc;
}

Eigen::Isometry3d offGuess(const Eigen::Isometry3d& T) {
  Eigen::Isometry3d g = T;
  g.translation() += Eigen::Vector3d(0.05, -0.02, 0.01);
  g.linear() = T.linear() * Eigen::AngleAxisd(0.3 * 3.14159265358979 / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return g;
}

void scanToMap(benchmark::State& state, const char* solver) {
  const RegistrationCase& rc = registrationCase();
  RegistrationConfig cfg;
  cfg.solver = solver;
  RegistrationResult r;
  for (auto _ : state) {
    r = registerScanToMap(rc.map, rc.edges_l, rc.planes_l, offGuess(rc.T_w_l), Eigen::Isometry3d::Identity(), cfg);
    benchmark::DoNotOptimize(r);
  }
  state.counters["outer"] = double(r.outer_iterations);
  state.counters["correspondences"] = double(r.num_edges + r.num_planes);
  state.counters["error_mm"] = 1e3 * (r.T_w_b.translation() - rc.T_w_l.translation()).norm();
}
void BM_ScanToMap_DenseLm(benchmark::State& state) { scanToMap(state, "dense_lm"); }
void BM_ScanToMap_Ceres(benchmark::State& state) { scanToMap(state, "ceres"); }
BENCHMARK(BM_ScanToMap_DenseLm)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ScanToMap_Ceres)->Unit(benchmark::kMillisecond);

void correspondences(benchmark::State& state, bool cached) {
  const RegistrationCase& rc = registrationCase();
  const CorrespondenceConfig cfg;
  Eigen::Isometry3d moved = rc.T_w_l;
  moved.translation() += Eigen::Vector3d(0.002, 0.0, 0.0);
  CorrespondenceSearch search;
  Correspondences c;
  const std::unique_ptr<ThreadPool> pool = poolOf(state);
  for (auto _ : state) {
    state.PauseTiming();
    search = CorrespondenceSearch();
    benchmark::DoNotOptimize(findCorrespondences(rc.map, rc.edges_l, rc.planes_l, rc.T_w_l,
                                                 Eigen::Isometry3d::Identity(), cfg, &search));
    state.ResumeTiming();
    c = findCorrespondences(rc.map, rc.edges_l, rc.planes_l, moved, Eigen::Isometry3d::Identity(), cfg,
                            cached ? &search : nullptr, pool.get());
    benchmark::DoNotOptimize(c);
  }
  state.counters["queries"] = double(rc.edges_l.size() + rc.planes_l.size());
  state.counters["reused"] = double(search.stats().reused);
}
void BM_Correspondences_Fresh(benchmark::State& state) { correspondences(state, false); }
void BM_Correspondences_Cached(benchmark::State& state) { correspondences(state, true); }
BENCHMARK(BM_Correspondences_Fresh)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_Correspondences_Cached)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
