// LocalMap k-NN organisations (local_map.h) against PCL's KdTreeFLANN rebuilt on every change
// (the LOAM / A-LOAM way), at a realistic size: a window of 10 keyframes x 3000 features
// (500 edges + 2500 planes per keyframe) of a street-like scene, keyframes 1 m apart.
//   BM_Slide_*     one window slide: insert a keyframe and evict the oldest (the index
//                  maintenance paid once per keyframe)
//   BM_Query5NN_*  one 5-NN query of a plane feature near the map (paid per feature and per
//                  outer registration iteration: ~2-3 k features x 5-15 iterations per scan)
//   BM_Keyframe_*  one slide + 10000 queries (a keyframe's total)
// Links raillomer::lidar and PCL's kdtree (benchmarks/CMakeLists.txt).
#include <deque>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "raillomer/lidar/local_map.h"

namespace {

using raillomer::lidar::FeatureKind;
using raillomer::lidar::LocalMap;
using raillomer::lidar::LocalMapConfig;
using raillomer::lidar::LocalMapIndex;
using raillomer::lidar::MapNeighbor;

constexpr int kWindow = 10;
constexpr int kEdgesPerKeyframe = 500;
constexpr int kPlanesPerKeyframe = 2500;
constexpr double kKeyframeSpacingM = 1.0;
constexpr int kQueriesPerKeyframe = 10000;

struct KeyframeFeatures {
  std::vector<Eigen::Vector3d> edges, planes;
};

// Features of keyframe i at x = i m: planes on the ground and two facades, edges on poles,
// within 40 m ahead of / behind the sensor, 2 cm noise.
KeyframeFeatures makeKeyframe(int i, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.02);
  const double x0 = kKeyframeSpacingM * i;
  KeyframeFeatures f;
  for (int k = 0; k < kPlanesPerKeyframe; ++k) {
    const double x = x0 - 40.0 + 80.0 * u(rng);
    const int surface = k % 3;
    Eigen::Vector3d p;
    if (surface == 0) p = Eigen::Vector3d(x, -8.0 + 17.0 * u(rng), -1.8);
    if (surface == 1) p = Eigen::Vector3d(x, -8.0, -1.8 + 8.0 * u(rng));
    if (surface == 2) p = Eigen::Vector3d(x, 9.0, -1.8 + 7.0 * u(rng));
    f.planes.push_back(p + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  for (int k = 0; k < kEdgesPerKeyframe; ++k) {
    const double pole_x = 5.0 * std::floor((x0 - 40.0 + 80.0 * u(rng)) / 5.0);
    f.edges.push_back(Eigen::Vector3d(pole_x, 6.5, -1.8 + 6.0 * u(rng)) + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  return f;
}

std::vector<KeyframeFeatures> makeKeyframes(int count) {
  std::mt19937 rng(1);
  std::vector<KeyframeFeatures> kfs;
  for (int i = 0; i < count; ++i) kfs.push_back(makeKeyframe(i, rng));
  return kfs;
}

// Query points: plane features of the next keyframe (what a new scan would look up).
std::vector<Eigen::Vector3d> makeQueries(int next_keyframe) {
  std::mt19937 rng(2);
  return makeKeyframe(next_keyframe, rng).planes;
}

const std::vector<KeyframeFeatures>& keyframes() {
  static const std::vector<KeyframeFeatures> kfs = makeKeyframes(kWindow + 64);
  return kfs;
}

// ---- raillomer LocalMap ----
LocalMap filledMap(LocalMapIndex index) {
  LocalMapConfig cfg;
  cfg.max_keyframes = kWindow;
  cfg.index = index;
  LocalMap map(cfg);
  for (int i = 0; i < kWindow; ++i) map.insertKeyframe(i, keyframes()[i].edges, keyframes()[i].planes);
  return map;
}

void slideLocalMap(benchmark::State& state, LocalMapIndex index) {
  LocalMap map = filledMap(index);
  std::uint64_t next = kWindow;
  const auto& kfs = keyframes();
  for (auto _ : state) {
    const auto& kf = kfs[next % kfs.size()];
    // The map takes its vectors by value: the copy is part of what a caller pays.
    map.insertKeyframe(next, kf.edges, kf.planes);
    ++next;
  }
  state.counters["map_points"] = static_cast<double>(map.numPoints(FeatureKind::Plane) + map.numPoints(FeatureKind::Edge));
}

void queryLocalMap(benchmark::State& state, LocalMapIndex index) {
  const LocalMap map = filledMap(index);
  const std::vector<Eigen::Vector3d> queries = makeQueries(kWindow);
  MapNeighbor nb[5];
  std::size_t q = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(map.kNearest(FeatureKind::Plane, queries[q], 5, nb));
    benchmark::DoNotOptimize(nb[0].sq_dist_m2);
    q = (q + 1) % queries.size();
  }
}

void keyframeLocalMap(benchmark::State& state, LocalMapIndex index) {
  LocalMap map = filledMap(index);
  const std::vector<Eigen::Vector3d> queries = makeQueries(kWindow);
  std::uint64_t next = kWindow;
  const auto& kfs = keyframes();
  MapNeighbor nb[5];
  for (auto _ : state) {
    const auto& kf = kfs[next % kfs.size()];
    map.insertKeyframe(next, kf.edges, kf.planes);
    ++next;
    for (int i = 0; i < kQueriesPerKeyframe; ++i) {
      benchmark::DoNotOptimize(map.kNearest(FeatureKind::Plane, queries[static_cast<std::size_t>(i) % queries.size()], 5, nb));
    }
  }
}

// ---- PCL KdTreeFLANN, rebuilt over the concatenated window on each slide ----
struct PclMap {
  std::deque<pcl::PointCloud<pcl::PointXYZ>> edges, planes;
  pcl::KdTreeFLANN<pcl::PointXYZ> edge_tree, plane_tree;
  pcl::PointCloud<pcl::PointXYZ>::Ptr edge_all{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::PointCloud<pcl::PointXYZ>::Ptr plane_all{new pcl::PointCloud<pcl::PointXYZ>};

  static pcl::PointCloud<pcl::PointXYZ> toPcl(const std::vector<Eigen::Vector3d>& pts) {
    pcl::PointCloud<pcl::PointXYZ> c;
    c.reserve(pts.size());
    for (const auto& p : pts)
      c.push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
    return c;
  }
  void slide(const KeyframeFeatures& kf) {
    if (static_cast<int>(edges.size()) >= kWindow) {
      edges.pop_front();
      planes.pop_front();
    }
    edges.push_back(toPcl(kf.edges));
    planes.push_back(toPcl(kf.planes));
    // Rebuild the way LOAM does: concatenate the window and build a new tree.
    edge_all.reset(new pcl::PointCloud<pcl::PointXYZ>);
    plane_all.reset(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& c : edges) *edge_all += c;
    for (const auto& c : planes) *plane_all += c;
    edge_tree.setInputCloud(edge_all);
    plane_tree.setInputCloud(plane_all);
  }
};

void BM_Slide_PclKdTreeFLANN(benchmark::State& state) {
  PclMap map;
  const auto& kfs = keyframes();
  for (int i = 0; i < kWindow; ++i) map.slide(kfs[static_cast<std::size_t>(i)]);
  std::size_t next = kWindow;
  for (auto _ : state) map.slide(kfs[next++ % kfs.size()]);
}

void BM_Query5NN_PclKdTreeFLANN(benchmark::State& state) {
  PclMap map;
  for (int i = 0; i < kWindow; ++i) map.slide(keyframes()[static_cast<std::size_t>(i)]);
  const std::vector<Eigen::Vector3d> queries = makeQueries(kWindow);
  std::vector<int> idx(5);
  std::vector<float> d2(5);
  std::size_t q = 0;
  for (auto _ : state) {
    const pcl::PointXYZ p(static_cast<float>(queries[q].x()), static_cast<float>(queries[q].y()),
                          static_cast<float>(queries[q].z()));
    benchmark::DoNotOptimize(map.plane_tree.nearestKSearch(p, 5, idx, d2));
    q = (q + 1) % queries.size();
  }
}

void BM_Keyframe_PclKdTreeFLANN(benchmark::State& state) {
  PclMap map;
  const auto& kfs = keyframes();
  for (int i = 0; i < kWindow; ++i) map.slide(kfs[static_cast<std::size_t>(i)]);
  const std::vector<Eigen::Vector3d> queries = makeQueries(kWindow);
  std::vector<int> idx(5);
  std::vector<float> d2(5);
  std::size_t next = kWindow;
  for (auto _ : state) {
    map.slide(kfs[next++ % kfs.size()]);
    for (int i = 0; i < kQueriesPerKeyframe; ++i) {
      const auto& qp = queries[static_cast<std::size_t>(i) % queries.size()];
      const pcl::PointXYZ p(static_cast<float>(qp.x()), static_cast<float>(qp.y()), static_cast<float>(qp.z()));
      benchmark::DoNotOptimize(map.plane_tree.nearestKSearch(p, 5, idx, d2));
    }
  }
}

void BM_Slide_RebuiltTree(benchmark::State& s) { slideLocalMap(s, LocalMapIndex::RebuiltTree); }
void BM_Slide_PerKeyframeTrees(benchmark::State& s) { slideLocalMap(s, LocalMapIndex::PerKeyframeTrees); }
void BM_Slide_DynamicTree(benchmark::State& s) { slideLocalMap(s, LocalMapIndex::DynamicTree); }
void BM_Query5NN_RebuiltTree(benchmark::State& s) { queryLocalMap(s, LocalMapIndex::RebuiltTree); }
void BM_Query5NN_PerKeyframeTrees(benchmark::State& s) { queryLocalMap(s, LocalMapIndex::PerKeyframeTrees); }
void BM_Query5NN_DynamicTree(benchmark::State& s) { queryLocalMap(s, LocalMapIndex::DynamicTree); }
void BM_Keyframe_RebuiltTree(benchmark::State& s) { keyframeLocalMap(s, LocalMapIndex::RebuiltTree); }
void BM_Keyframe_PerKeyframeTrees(benchmark::State& s) { keyframeLocalMap(s, LocalMapIndex::PerKeyframeTrees); }
void BM_Keyframe_DynamicTree(benchmark::State& s) { keyframeLocalMap(s, LocalMapIndex::DynamicTree); }

}  // namespace

BENCHMARK(BM_Slide_PclKdTreeFLANN)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Slide_RebuiltTree)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Slide_PerKeyframeTrees)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Slide_DynamicTree)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Query5NN_PclKdTreeFLANN);
BENCHMARK(BM_Query5NN_RebuiltTree);
BENCHMARK(BM_Query5NN_PerKeyframeTrees);
BENCHMARK(BM_Query5NN_DynamicTree);
BENCHMARK(BM_Keyframe_PclKdTreeFLANN)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Keyframe_RebuiltTree)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Keyframe_PerKeyframeTrees)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Keyframe_DynamicTree)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
