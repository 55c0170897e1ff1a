// 3-D scene (sim/scene.h): tile generation time and castRay cost per ray on LiDAR-like rays.
//  - BM_SceneTileGeneration: one 50 m tile of sim-hq-short, generated from scratch (cache of 1).
//  - BM_CastRayLidar/<place>: rays of a Livox-Horizon-like field of view (81.7 x 25.1 deg, a
//    deterministic spiral over the FoV) from 3.5 m above top of rail looking along the track, in a
//    view of +-300 m of chainage (13 tiles), at a station (with platforms, siding and town
//    clutter) and in open line. Target: well under 2 us per ray (480k rays/s on 2 cores + camera).
// Run from a Release build:
//   bench_scene --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "raillomer/sim/scenario.h"
#include "raillomer/sim/scene.h"

namespace {

using raillomer::sim::RayHit;
using raillomer::sim::Scenario;
using raillomer::sim::Scene;
using raillomer::sim::SceneView;
using raillomer::sim::Track;

constexpr double kPi = 3.14159265358979323846;

Scenario preset(const char* name) {
  return raillomer::sim::loadScenario(raillomer::sim::resolveScenarioPath(name, raillomer::sim::defaultConfigDir()));
}

void BM_SceneTileGeneration(benchmark::State& state) {
  Scenario sc = preset("sim-hq-short");
  sc.scene.cache_tiles = 1;
  const Track track(sc.track, sc.seed);
  const Scene scene(track, sc.scene, sc.seed);
  const double tile = sc.scene.tile_length_m;
  const long n_tiles = static_cast<long>(track.length() / tile);
  long i = 0;
  std::size_t triangles = 0;
  for (auto _ : state) {
    const SceneView v = scene.view((i % n_tiles + 0.5) * tile, (i % n_tiles + 0.5) * tile);
    triangles += v.triangleCount();
    benchmark::DoNotOptimize(triangles);
    i += 7;  // never the cached tile
  }
  state.counters["tris/tile"] = static_cast<double>(triangles) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SceneTileGeneration)->Unit(benchmark::kMillisecond);

// Unit directions over an 81.7 x 25.1 deg FoV (sensor x forward, y left, z up): a
// golden-angle spiral squeezed into the FoV ellipse, a stand-in for the rosette pattern.
std::vector<Eigen::Vector3d> lidarDirections(std::size_t n) {
  const double half_h = 0.5 * 81.7 * kPi / 180.0, half_v = 0.5 * 25.1 * kPi / 180.0;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  std::vector<Eigen::Vector3d> dirs;
  dirs.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double r = std::sqrt((i + 0.5) / n), a = golden * i;
    const double az = half_h * r * std::cos(a), el = half_v * r * std::sin(a);
    dirs.emplace_back(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  }
  return dirs;
}

void castRays(benchmark::State& state, const char* preset_name, double s) {
  const Scenario sc = preset(preset_name);
  const Track track(sc.track, sc.seed);
  const Scene scene(track, sc.scene, sc.seed);
  const SceneView view = scene.view(s - 300.0, s + 300.0);
  const Eigen::Matrix3d r_w_l = Eigen::AngleAxisd(track.heading(s), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                Eigen::AngleAxisd(5.0 * kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d origin = track.centreline(s) + Eigen::Vector3d(0, 0, 3.5);
  std::vector<Eigen::Vector3d> dirs = lidarDirections(24000);
  for (Eigen::Vector3d& d : dirs) d = r_w_l * d;
  std::size_t rays = 0, hits = 0, k = 0;
  for (auto _ : state) {
    RayHit hit;
    hits += view.castRay(origin, dirs[k], 260.0, &hit) ? 1 : 0;
    k = k + 1 == dirs.size() ? 0 : k + 1;
    ++rays;
  }
  benchmark::DoNotOptimize(hits);
  state.SetItemsProcessed(static_cast<int64_t>(rays));
  state.counters["hit_fraction"] = static_cast<double>(hits) / static_cast<double>(rays);
  state.counters["tiles"] = static_cast<double>(view.tileCount());
  state.counters["view_tris"] = static_cast<double>(view.triangleCount());
}
void BM_CastRayLidar_Station(benchmark::State& state) { castRays(state, "sim-hq-short", 100.0 + 60.0); }
void BM_CastRayLidar_OpenLine(benchmark::State& state) { castRays(state, "sim-hq-short", 3600.0); }
void BM_CastRayLidar_Tunnel(benchmark::State& state) { castRays(state, "sim-test-tunnel", 450.0); }
BENCHMARK(BM_CastRayLidar_Station);
BENCHMARK(BM_CastRayLidar_OpenLine);
BENCHMARK(BM_CastRayLidar_Tunnel);

}  // namespace

BENCHMARK_MAIN();
