// LiDAR model cost (sim/lidar_model.h): one 0.1 s frame of 24,000 point slots.
//  - BM_LidarPattern: patternDirection per slot (the scan pattern alone).
//  - BM_LidarFrameBox/threads: a frame inside a closed 12-triangle box (every slot returns), i.e.
//    the model's own cost per slot (pattern, noise, pose interpolation, one trivial ray cast).
//  - BM_LidarFramePreset/preset/threads: a frame of a preset's scene at a cruising time
//    (view = scene.view(s - 300, s + 300), T_w_l = imuPose(t) * T_b_l), the tiles built before
//    the timed loop. Target: <= 25 ms per frame on 2 threads in a typical scene (issue 5).
// Run from a Release build:
//   bench_lidar_model --benchmark_counters_tabular=true [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"

namespace {

using raillomer::sim::LidarModel;
using raillomer::sim::LidarModelConfig;
using raillomer::sim::SceneTriangle;
using raillomer::sim::SceneView;
using raillomer::sim::Surface;

SceneView closedBox(double h) {
  std::vector<SceneTriangle> tris;
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {-1.0, 1.0}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Eigen::Vector3f c[4];
      const double uu[4] = {-h, h, h, -h}, vv[4] = {-h, -h, h, h};
      for (int i = 0; i < 4; ++i) {
        c[i][axis] = static_cast<float>(sign * h);
        c[i][u] = static_cast<float>(uu[i]);
        c[i][v] = static_cast<float>(vv[i]);
      }
      tris.push_back({c[0], c[1], c[2], Surface::kBuilding});
      tris.push_back({c[0], c[2], c[3], Surface::kBuilding});
    }
  }
  return SceneView::fromTriangles(std::move(tris));
}

void BM_LidarPattern(benchmark::State& state) {
  const LidarModel lidar(LidarModelConfig{}, 1);
  std::uint64_t k = 0;
  double sum = 0.0;
  for (auto _ : state) {
    sum += lidar.patternDirection(k++).x();
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LidarPattern);

void BM_LidarFrameBox(benchmark::State& state) {
  LidarModelConfig cfg;
  cfg.threads = static_cast<int>(state.range(0));
  const LidarModel lidar(cfg, 1);
  const SceneView box = closedBox(20.0);
  const auto T_w_l = [](double t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(10.0 * t - 5.0, 0.0, 0.0);
    return T;
  };
  double t = 0.0;
  std::size_t points = 0;
  for (auto _ : state) {
    const raillomer::io::LidarFrame f = lidar.frame(std::fmod(t, 1.0), box, T_w_l);
    points += f.points.size();
    t += 0.1;
  }
  state.counters["points_per_frame"] = static_cast<double>(points) / static_cast<double>(state.iterations());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(lidar.slotsPerFrame()));
}
BENCHMARK(BM_LidarFrameBox)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

// A preset's world and scene, built once per benchmark run.
struct PresetScene {
  explicit PresetScene(const std::string& name)
      : scenario(raillomer::sim::loadScenario(
            raillomer::sim::resolveScenarioPath(name, raillomer::sim::defaultConfigDir()))),
        world(scenario),
        scene(world.track(), scenario.scene, scenario.seed) {}
  raillomer::sim::Scenario scenario;
  raillomer::sim::World world;
  raillomer::sim::Scene scene;
};

void BM_LidarFramePreset(benchmark::State& state, const char* preset, double t_frame) {
  PresetScene ps(preset);
  LidarModelConfig cfg = ps.scenario.rig.lidar;
  cfg.threads = static_cast<int>(state.range(0));
  const LidarModel lidar(cfg, ps.scenario.seed);
  const Eigen::Isometry3d T_b_l = ps.scenario.rig.T_b_l;
  const auto T_w_l = [&](double t) { return ps.world.trajectory().imuPose(t) * T_b_l; };
  const double s = ps.world.trajectory().state(t_frame).chainage_m;
  const SceneView view = ps.scene.view(s - 300.0, s + 300.0);
  std::size_t points = 0;
  for (auto _ : state) {
    const raillomer::io::LidarFrame f = lidar.frame(t_frame, view, T_w_l);
    points += f.points.size();
  }
  state.counters["points_per_frame"] = static_cast<double>(points) / static_cast<double>(state.iterations());
  state.counters["triangles"] = static_cast<double>(view.triangleCount());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(lidar.slotsPerFrame()));
}
BENCHMARK_CAPTURE(BM_LidarFramePreset, sim_test_straight_12s, "sim-test-straight", 12.0)
    ->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
// sim-ch-short at 60 s: open country on a high-speed line.
BENCHMARK_CAPTURE(BM_LidarFramePreset, sim_ch_short_60s, "sim-ch-short", 60.0)
    ->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
// sim-test-tunnel at 15.8 s: chainage ~450 m, mid-tunnel (300-600 m) at 100 km/h.
BENCHMARK_CAPTURE(BM_LidarFramePreset, sim_test_tunnel_15_8s, "sim-test-tunnel", 15.8)
    ->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
