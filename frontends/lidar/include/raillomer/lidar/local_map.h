#pragma once
// The LiDAR local map (paper IV-B): the edge and planar feature points of the most recent
// keyframes, in W, with k-nearest-neighbour search (the paper matches each scan feature to its
// 5 nearest map features of the same kind, eq. 10-11).
//
// A keyframe's features are inserted as one unit and removed as one unit (the sliding window
// drops its oldest keyframe, or any keyframe the estimator marginalizes). When the window is
// full, inserting a keyframe evicts the oldest one first, so memory is bounded by
// max_keyframes x (features per keyframe).
//
// Three k-d tree organisations are implemented (nanoflann stays private to the .cc); they give
// identical answers (exact k-NN, ties aside) and differ only in cost, measured by
// benchmarks/bench_local_map.cc (one run, 2026-12-13, 2 cores under load ~8, CPU time; window of
// 10 keyframes x 3000 features = 30 k points; "keyframe" = one slide + 10 000 5-NN queries):
//                         slide (insert+evict)   5-NN query   keyframe
//   PCL KdTreeFLANN rebuilt      4.7 ms            4.5 us      50.5 ms
//   RebuiltTree                  7.3 ms            0.96 us     16.2 ms   <- default
//   PerKeyframeTrees             0.31 ms           4.0 us      38.6 ms
//   DynamicTree                  1.5 ms            2.6 us      41.3 ms
// Since then a full window's insertion evicts and inserts as one change, so the rebuilt tree
// is built once per keyframe instead of twice: slide 8.98 -> 4.65 ms, keyframe 15.4 -> 11.3 ms
// (medians of 3 alternating runs of both builds, 2026-12-14; the other organisations unchanged).
// Queries dominate (2-3 k features x 5-15 outer iterations per scan), so the single rebuilt
// tree wins overall by 2.4-3x; the incremental organisations pay their cheap updates back in
// queries over several trees. The organisations:
//   RebuiltTree      one static tree over every point of the window, rebuilt once per insert
//                    or removal (the LOAM/PCL way, with nanoflann instead of FLANN);
//   PerKeyframeTrees one static tree per keyframe: insertion builds only the new keyframe's
//                    tree, removal frees a tree; a query searches every tree and merges;
//   DynamicTree      nanoflann's KDTreeSingleIndexDynamicAdaptor (logarithmic method): points
//                    are added incrementally and removed by marking; the point pool is
//                    compacted when the removed points outnumber the live ones.
// The queries are const and do not mutate anything, so several threads may query at once
// (inserting or removing while querying is not allowed).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace raillomer::lidar {

enum class FeatureKind { Edge, Plane };

enum class LocalMapIndex { RebuiltTree, PerKeyframeTrees, DynamicTree };
// "rebuilt_tree" | "per_keyframe_trees" | "dynamic_tree"; false for an unknown name.
bool parseLocalMapIndex(const std::string& name, LocalMapIndex* out);
std::string localMapIndexName(LocalMapIndex index);

struct LocalMapConfig {
  // Keyframes kept (count). The window of recent keyframes whose features form the map; 10
  // keyframes at the usual 0.5-1 m keyframe spacing cover 5-10 m of track behind the sensor,
  // enough for every feature of the new scan that the previous scans also saw, and it is the
  // size the benchmark was run at.
  int max_keyframes = 10;
  // Organisation of the search structure. RebuiltTree: fastest queries (0.96 us vs 2.6-4.5 us)
  // and one rebuild per keyframe costing ~7 ms, i.e. ~2-3 k queries' worth of savings (see the
  // header comment); scan-to-map registration makes 10-40 k queries per keyframe.
  LocalMapIndex index = LocalMapIndex::RebuiltTree;
  // Points per k-d tree leaf (count). nanoflann's default; 10-20 is the usual optimum for 3-D
  // data with k = 5.
  int leaf_max_size = 10;
};

// One neighbour found by a k-NN query.
struct MapNeighbor {
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();  // m, in W
  double sq_dist_m2 = 0.0;                        // squared distance to the query point, m^2
};

class LocalMap {
 public:
  // Throws std::invalid_argument if max_keyframes < 1 or leaf_max_size < 1.
  explicit LocalMap(const LocalMapConfig& config = LocalMapConfig());
  ~LocalMap();
  LocalMap(LocalMap&&) noexcept;
  LocalMap& operator=(LocalMap&&) noexcept;
  LocalMap(const LocalMap&) = delete;
  LocalMap& operator=(const LocalMap&) = delete;

  // Adds a keyframe's feature points (in W). If the window already holds max_keyframes
  // keyframes, the oldest is removed first and its id returned. Throws std::invalid_argument
  // if the id is already in the map or a point is not finite (naming the id, kind and index).
  std::optional<std::uint64_t> insertKeyframe(std::uint64_t id, std::vector<Eigen::Vector3d> edges_w,
                                              std::vector<Eigen::Vector3d> planes_w);
  // Removes one keyframe; false if it is not in the map.
  bool removeKeyframe(std::uint64_t id);
  // Removes the oldest keyframe; its id, or nothing if the map is empty.
  std::optional<std::uint64_t> removeOldest();
  void clear();

  // Largest k a query accepts (the result buffer lives on the stack).
  static constexpr int kMaxNeighbors = 64;
  // The k nearest points of one kind to p_w, nearest first, written to out[0..n); returns n =
  // min(k, points of that kind). out must have room for k entries. No heap allocation. Throws
  // std::invalid_argument unless 1 <= k <= kMaxNeighbors.
  int kNearest(FeatureKind kind, const Eigen::Vector3d& p_w, int k, MapNeighbor* out) const;

  // Keyframe ids, oldest first.
  std::vector<std::uint64_t> keyframeIds() const;
  int numKeyframes() const;
  bool contains(std::uint64_t id) const;
  // Live points of one kind in the window.
  std::size_t numPoints(FeatureKind kind) const;
  const LocalMapConfig& config() const;
  // Incremented by every insertion or removal: a k-NN answer cached at one revision is stale at
  // another (CorrespondenceSearch).
  std::uint64_t revision() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace raillomer::lidar
