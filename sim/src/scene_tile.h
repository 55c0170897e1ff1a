#pragma once
// Private to sim/src: one scene tile = its triangles (float, relative to a double origin) and a
// bounding-volume hierarchy over them (binned SAH, flattened nodes with float boxes). Traversal
// and the Moller-Trumbore test run in float on tile-relative coordinates; the winning triangle's
// range is recomputed in double so the hit point keeps the float-vertex accuracy (~1e-5 m).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "raillomer/sim/scene.h"

namespace raillomer::sim {

struct TileHit {
  double range_m = 0.0;
  std::uint32_t triangle = 0;  // index into SceneTile::triangles()
};

class SceneTile {
 public:
  // Builds the BVH; the triangles are reordered (deterministically) into BVH leaf order.
  SceneTile(std::vector<SceneTriangle> triangles, const Eigen::Vector3d& origin_w);

  const Eigen::Vector3d& origin() const { return origin_w_; }
  const std::vector<SceneTriangle>& triangles() const { return triangles_; }
  // Bounding box of every vertex, in W (empty tile: min > max).
  const Eigen::Vector3d& boxMin() const { return box_min_w_; }
  const Eigen::Vector3d& boxMax() const { return box_max_w_; }
  std::size_t nodeCount() const { return nodes_.size(); }

  // Entry range of the ray into the tile's box, clipped to [0, max_range_m]; false on a miss.
  bool boxEntry(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& inv_dir_w, double max_range_m,
                double* entry_m) const;
  // Nearest hit with 0 < range <= max_range_m.
  bool intersect(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& dir_w, double max_range_m,
                 TileHit* hit) const;

 private:
  struct Node {  // 32 bytes; leaf: count > 0, first = first triangle; inner: children first, first+1
    float bmin[3];
    std::uint32_t first;
    float bmax[3];
    std::uint32_t count;
  };
  struct Accel {  // Moller-Trumbore data: v0 and the two edges
    float v0[3], e1[3], e2[3];
  };
  void build();

  Eigen::Vector3d origin_w_;
  std::vector<SceneTriangle> triangles_;
  std::vector<Accel> accel_;
  std::vector<Node> nodes_;
  Eigen::Vector3d box_min_w_, box_max_w_;
};

}  // namespace raillomer::sim
