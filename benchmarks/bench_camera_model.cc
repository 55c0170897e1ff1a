// Camera model speed (issue 5): one rendered image of the sim-test-straight railway scene (day,
// night, motion blur, full size) and one depth map, on config threads (2 by default). Target:
// 640 x 512 in a typical scene <= ~25 ms per image on this 2-core machine.
//   ./bench_camera_model --benchmark_min_time=2
// Time is wall clock; the CPU column is the process CPU time (all render threads summed).
#include <memory>

#include <benchmark/benchmark.h>

#include "raillomer/sim/camera_model.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"

namespace {
using namespace raillomer::sim;

// The railway frame shared by the benchmarks: sim-test-straight at t = 12 s (cruising at 30 km/h
// past the station platform), the view the camera needs (50 m behind to 350 m ahead).
struct Fixture {
  Scenario scenario = loadScenario(resolveScenarioPath("sim-test-straight", defaultConfigDir()));
  World world{scenario};
  Scene scene{world.track(), scenario.scene, scenario.seed};
  double t = 12.0;
  SceneView view;
  Fixture() {
    const double s = world.trajectory().state(t).chainage_m;
    view = scene.view(s - 50.0, s + 350.0);
  }
  Eigen::Isometry3d T_w_c(double time) const { return world.trajectory().imuPose(time) * scenario.rig.T_b_c; }
};

const Fixture& fixture() {
  static const Fixture f;  // built once (scene tiles), outside the timed loops
  return f;
}

CameraModelConfig config(int scale, bool blur) {
  CameraModelConfig c = fixture().scenario.rig.camera;
  CameraIntrinsics& k = c.intrinsics;
  k.width *= scale, k.height *= scale;
  k.fx *= scale, k.fy *= scale;
  k.cx = (k.cx + 0.5) * scale - 0.5, k.cy = (k.cy + 0.5) * scale - 0.5;
  c.motion_blur = blur;
  return c;
}

void runRender(benchmark::State& state, int scale, bool night, bool blur) {
  const Fixture& f = fixture();
  const CameraModel cam(config(scale, blur), f.scenario.seed);
  RenderConditions cond;
  cond.night = night;
  auto pose = [&f](double t) { return f.T_w_c(t); };
  for (auto _ : state) {
    raillomer::io::CameraImage img = cam.render(f.t, cond, f.view, pose);
    benchmark::DoNotOptimize(img.pixels.data());
  }
  state.counters["triangles"] = static_cast<double>(f.view.triangleCount());
}

void BM_CameraRenderDay640(benchmark::State& state) { runRender(state, 1, false, false); }
void BM_CameraRenderNight640(benchmark::State& state) { runRender(state, 1, true, false); }
void BM_CameraRenderBlur640(benchmark::State& state) { runRender(state, 1, false, true); }
void BM_CameraRenderDay1280(benchmark::State& state) { runRender(state, 2, false, false); }

void BM_CameraDepthMap640(benchmark::State& state) {
  const Fixture& f = fixture();
  const CameraModel cam(config(1, false), f.scenario.seed);
  auto pose = [&f](double t) { return f.T_w_c(t); };
  for (auto _ : state) {
    std::vector<float> d = cam.depthMap(f.t, f.view, pose);
    benchmark::DoNotOptimize(d.data());
  }
}
}  // namespace

BENCHMARK(BM_CameraRenderDay640)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_CameraRenderNight640)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_CameraRenderBlur640)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_CameraRenderDay1280)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_CameraDepthMap640)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK_MAIN();
