// LocalMap: exact k-NN against brute force for every index organisation, insertion, eviction,
// removal of any keyframe, and input errors.
#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "raillomer/lidar/local_map.h"
#include "raillomer_catch.h"

using raillomer::lidar::FeatureKind;
using raillomer::lidar::LocalMap;
using raillomer::lidar::LocalMapConfig;
using raillomer::lidar::LocalMapIndex;
using raillomer::lidar::MapNeighbor;

namespace {

const LocalMapIndex kAllIndexes[] = {LocalMapIndex::RebuiltTree, LocalMapIndex::PerKeyframeTrees,
                                     LocalMapIndex::DynamicTree};

std::vector<Eigen::Vector3d> randomCloud(std::mt19937& rng, int n, const Eigen::Vector3d& centre, double half_size_m) {
  std::uniform_real_distribution<double> u(-half_size_m, half_size_m);
  std::vector<Eigen::Vector3d> pts(static_cast<std::size_t>(n));
  for (auto& p : pts) p = centre + Eigen::Vector3d(u(rng), u(rng), u(rng));
  return pts;
}

// Brute-force squared distances to the k nearest points of the union of the live clouds.
std::vector<double> bruteForce(const std::vector<std::vector<Eigen::Vector3d>>& clouds, const Eigen::Vector3d& q,
                               int k) {
  std::vector<double> d;
  for (const auto& c : clouds)
    for (const auto& p : c) d.push_back((p - q).squaredNorm());
  std::sort(d.begin(), d.end());
  d.resize(std::min<std::size_t>(d.size(), static_cast<std::size_t>(k)));
  return d;
}

// Squared distances agree to rounding: nanoflann and the brute force add the same three
// squared differences, possibly in another order (1e-12 m^2 is far below any real spacing).
constexpr double kSqDistTolM2 = 1e-12;

void requireSameAsBruteForce(const LocalMap& map, FeatureKind kind,
                             const std::vector<std::vector<Eigen::Vector3d>>& live, std::mt19937& rng, int queries,
                             int k) {
  std::uniform_real_distribution<double> u(-25.0, 25.0);
  MapNeighbor nb[LocalMap::kMaxNeighbors];
  for (int q = 0; q < queries; ++q) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng) * 0.2);
    const std::vector<double> expected = bruteForce(live, p, k);
    const int n = map.kNearest(kind, p, k, nb);
    REQUIRE(n == static_cast<int>(expected.size()));
    for (int i = 0; i < n; ++i) {
      INFO("query " << q << " neighbour " << i);
      REQUIRE(std::abs(nb[i].sq_dist_m2 - expected[i]) <= kSqDistTolM2);
      // The returned point is at the returned distance (the handle maps to the right point).
      REQUIRE(std::abs((nb[i].p_w - p).squaredNorm() - nb[i].sq_dist_m2) <= kSqDistTolM2);
    }
  }
}

}  // namespace

TEST_CASE("LocalMap k-NN equals brute force on random clouds through inserts, evictions and removals", "[lidar]") {
  for (LocalMapIndex index : kAllIndexes) {
    INFO("index " << raillomer::lidar::localMapIndexName(index));
    std::mt19937 rng(7);
    LocalMapConfig cfg;
    cfg.max_keyframes = 4;
    cfg.index = index;
    LocalMap map(cfg);
    // Live clouds in window order, to build the brute-force reference.
    std::vector<std::pair<std::uint64_t, std::vector<Eigen::Vector3d>>> edges, planes;
    auto liveOf = [](const std::vector<std::pair<std::uint64_t, std::vector<Eigen::Vector3d>>>& v) {
      std::vector<std::vector<Eigen::Vector3d>> out;
      for (const auto& e : v) out.push_back(e.second);
      return out;
    };
    for (std::uint64_t id = 0; id < 9; ++id) {
      // Overlapping clouds shifted along x (like keyframes along a track), varied sizes.
      const Eigen::Vector3d centre(3.0 * static_cast<double>(id) - 12.0, 0.0, 0.0);
      auto e = randomCloud(rng, 200 + 37 * static_cast<int>(id), centre, 10.0);
      auto p = randomCloud(rng, 600 + 11 * static_cast<int>(id), centre, 10.0);
      const auto evicted = map.insertKeyframe(id, e, p);
      if (edges.size() == 4) {
        REQUIRE(evicted.has_value());
        REQUIRE(*evicted == edges.front().first);
        edges.erase(edges.begin());
        planes.erase(planes.begin());
      } else {
        REQUIRE_FALSE(evicted.has_value());
      }
      edges.emplace_back(id, e);
      planes.emplace_back(id, p);
      if (id == 6) {  // remove a keyframe from the middle of the window
        REQUIRE(map.removeKeyframe(edges[1].first));
        edges.erase(edges.begin() + 1);
        planes.erase(planes.begin() + 1);
      }
      REQUIRE(map.numKeyframes() == static_cast<int>(edges.size()));
      std::size_t ne = 0, np = 0;
      for (const auto& x : edges) ne += x.second.size();
      for (const auto& x : planes) np += x.second.size();
      REQUIRE(map.numPoints(FeatureKind::Edge) == ne);
      REQUIRE(map.numPoints(FeatureKind::Plane) == np);
      requireSameAsBruteForce(map, FeatureKind::Edge, liveOf(edges), rng, 50, 5);
      requireSameAsBruteForce(map, FeatureKind::Plane, liveOf(planes), rng, 50, 5);
    }
    // Larger k (used by feature extraction), and k above the number of points.
    requireSameAsBruteForce(map, FeatureKind::Plane, liveOf(planes), rng, 30, 20);
    LocalMap small(cfg);
    small.insertKeyframe(1, randomCloud(rng, 3, Eigen::Vector3d::Zero(), 1.0), {});
    MapNeighbor nb[LocalMap::kMaxNeighbors];
    REQUIRE(small.kNearest(FeatureKind::Edge, Eigen::Vector3d::Zero(), 5, nb) == 3);
    REQUIRE(small.kNearest(FeatureKind::Plane, Eigen::Vector3d::Zero(), 5, nb) == 0);
  }
}

TEST_CASE("LocalMap removal drops exactly that keyframe's points and the window bounds memory", "[lidar]") {
  for (LocalMapIndex index : kAllIndexes) {
    INFO("index " << raillomer::lidar::localMapIndexName(index));
    std::mt19937 rng(11);
    LocalMapConfig cfg;
    cfg.max_keyframes = 3;
    cfg.index = index;
    LocalMap map(cfg);
    // Keyframe i: a tight cluster at x = 100 i, so the nearest points to a cluster centre
    // belong to that keyframe when it is present, and to another one when it is not.
    auto cluster = [&](std::uint64_t id) { return randomCloud(rng, 50, Eigen::Vector3d(100.0 * id, 0, 0), 0.5); };
    for (std::uint64_t id = 0; id < 3; ++id) map.insertKeyframe(id, cluster(id), cluster(id));
    REQUIRE(map.keyframeIds() == std::vector<std::uint64_t>{0, 1, 2});
    MapNeighbor nb[5];
    REQUIRE(map.kNearest(FeatureKind::Edge, Eigen::Vector3d(100, 0, 0), 5, nb) == 5);
    REQUIRE(nb[4].sq_dist_m2 < 1.0);
    REQUIRE(map.removeKeyframe(1));
    REQUIRE_FALSE(map.removeKeyframe(1));
    REQUIRE_FALSE(map.contains(1));
    REQUIRE(map.keyframeIds() == std::vector<std::uint64_t>{0, 2});
    for (FeatureKind kind : {FeatureKind::Edge, FeatureKind::Plane}) {
      REQUIRE(map.kNearest(kind, Eigen::Vector3d(100, 0, 0), 5, nb) == 5);
      // The nearest remaining points are ~100 m away (clusters 0 and 2).
      REQUIRE(nb[0].sq_dist_m2 > 98.0 * 98.0);
    }
    // Many slides of the window: the point count stays that of the last 3 keyframes.
    for (std::uint64_t id = 3; id < 40; ++id) {
      map.insertKeyframe(id, cluster(id), cluster(id));
      REQUIRE(map.numKeyframes() <= 3);
      REQUIRE(map.numPoints(FeatureKind::Edge) <= 150);
    }
    REQUIRE(map.keyframeIds() == std::vector<std::uint64_t>{37, 38, 39});
    REQUIRE(map.kNearest(FeatureKind::Plane, Eigen::Vector3d(3800, 0, 0), 1, nb) == 1);
    REQUIRE(nb[0].sq_dist_m2 < 1.0);
    REQUIRE(map.removeOldest() == std::optional<std::uint64_t>(37));
    map.clear();
    REQUIRE(map.numKeyframes() == 0);
    REQUIRE(map.kNearest(FeatureKind::Plane, Eigen::Vector3d::Zero(), 5, nb) == 0);
    REQUIRE_FALSE(map.removeOldest().has_value());
  }
}

TEST_CASE("LocalMap rejects duplicate ids, non-finite points, bad k and bad config", "[lidar]") {
  LocalMap map;
  map.insertKeyframe(5, {Eigen::Vector3d(1, 2, 3)}, {});
  REQUIRE_THROWS_WITH(map.insertKeyframe(5, {}, {}), Catch::Contains("keyframe 5 is already in the map"));
  REQUIRE_THROWS_WITH(map.insertKeyframe(6, {}, {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, NAN, 0)}),
                      Catch::Contains("keyframe 6 plane point 1 is not finite"));
  REQUIRE_FALSE(map.contains(6));  // nothing inserted on error
  MapNeighbor nb[LocalMap::kMaxNeighbors];
  REQUIRE_THROWS_AS(map.kNearest(FeatureKind::Edge, Eigen::Vector3d::Zero(), 0, nb), std::invalid_argument);
  REQUIRE_THROWS_AS(map.kNearest(FeatureKind::Edge, Eigen::Vector3d::Zero(), LocalMap::kMaxNeighbors + 1, nb),
                    std::invalid_argument);
  LocalMapConfig bad;
  bad.max_keyframes = 0;
  REQUIRE_THROWS_WITH(LocalMap(bad), Catch::Contains("max_keyframes"));
  LocalMapIndex parsed = LocalMapIndex::RebuiltTree;
  REQUIRE(raillomer::lidar::parseLocalMapIndex("dynamic_tree", &parsed));
  REQUIRE(parsed == LocalMapIndex::DynamicTree);
  REQUIRE_FALSE(raillomer::lidar::parseLocalMapIndex("octree", &parsed));
}
