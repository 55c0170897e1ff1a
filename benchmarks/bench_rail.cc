// Rail-track plane extraction time per LiDAR frame (frontends/rail, paper IV-B). Target: a few ms
// per 24,000-point frame (the LiDAR runs at 10 Hz and shares 2 cores with the rest).
//  - Simulated frames (sim::Scene + sim::LidarModel, Livox-Horizon-like, 24,000 slots per 0.1 s;
//    ~9-15k returns, the rest miss the sky or are out of range) on sim-test-straight and
//    sim-test-curve, deskewed to the frame start; generated once, outside the timing.
//  - Synthetic frame with every one of the 24,000 rays hitting the track model (a denser worst
//    case for the bed region; tests/frontends/rail/synthetic_track.h).
// Run from a Release build:
//   bench_rail --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <vector>

#include "../tests/frontends/rail/synthetic_track.h"
#include "raillomer/rail/rail_extractor.h"
#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"

namespace {

namespace rr = raillomer::rail;
namespace rs = raillomer::sim;

struct SimFrames {
  rr::RailExtractorConfig config;
  std::vector<raillomer::io::LidarFrame> frames;
};

SimFrames simulatedFrames(const char* preset, int count) {
  const rs::Scenario sc = rs::loadScenario(rs::resolveScenarioPath(preset, rs::defaultConfigDir()));
  const rs::World world(sc);
  const rs::Scene scene(world.track(), sc.scene, sc.seed);
  const rs::LidarModel lidar(sc.rig.lidar, sc.seed);
  SimFrames out;
  out.config.T_track_l = sc.rig.T_v_b * sc.rig.T_b_l;
  auto T_w_l = [&](double t) { return world.trajectory().imuPose(t) * sc.rig.T_b_l; };
  for (int i = 0; i < count; ++i) {
    const double t = 2.0 + 1.3 * i;
    const double s = world.trajectory().state(t).chainage_m;
    raillomer::io::LidarFrame f = lidar.frame(t, scene.view(s - 20.0, s + 120.0), T_w_l);
    const Eigen::Isometry3d T_l0_w = T_w_l(t).inverse();
    for (auto& p : f.points) {
      const Eigen::Vector3d q = T_l0_w * (T_w_l(t + p.time_offset_s) * Eigen::Vector3d(p.x, p.y, p.z));
      p.x = static_cast<float>(q.x());
      p.y = static_cast<float>(q.y());
      p.z = static_cast<float>(q.z());
    }
    out.frames.push_back(std::move(f));
  }
  return out;
}

void runFrames(benchmark::State& state, const SimFrames& data) {
  const rr::RailExtractor ex(data.config);
  std::size_t i = 0, found = 0, runs = 0, points = 0;
  for (auto _ : state) {
    const auto& f = data.frames[i++ % data.frames.size()];
    const rr::RailDetection det = ex.extract(f);
    benchmark::DoNotOptimize(det.d_l);
    found += det.found() ? 1 : 0;
    points += f.points.size();
    ++runs;
  }
  state.counters["points"] = static_cast<double>(points) / static_cast<double>(runs);
  state.counters["found_%"] = 100.0 * static_cast<double>(found) / static_cast<double>(runs);
}

void BM_RailExtract_SimStraight(benchmark::State& state) {
  static const SimFrames data = simulatedFrames("sim-test-straight", 12);
  runFrames(state, data);
}
BENCHMARK(BM_RailExtract_SimStraight)->Unit(benchmark::kMillisecond);

void BM_RailExtract_SimCurve(benchmark::State& state) {
  static const SimFrames data = simulatedFrames("sim-test-curve", 12);
  runFrames(state, data);
}
BENCHMARK(BM_RailExtract_SimCurve)->Unit(benchmark::kMillisecond);

void BM_RailExtract_Synthetic24k(benchmark::State& state) {
  rr::test::SyntheticTrackConfig sc;
  sc.fov_v_deg = 10.0;  // lower FoV only, pitched down: every ray hits the ground
  sc.lidar_pitch_down_rad = 12.0 * M_PI / 180.0;
  SimFrames data;
  data.config.T_track_l = rr::test::lidarPose(sc);
  for (int i = 0; i < 4; ++i) {
    sc.seed = 900 + static_cast<std::uint64_t>(i);
    raillomer::io::LidarFrame f;
    f.points = rr::test::syntheticFrame(sc);
    data.frames.push_back(std::move(f));
  }
  runFrames(state, data);
}
BENCHMARK(BM_RailExtract_Synthetic24k)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
