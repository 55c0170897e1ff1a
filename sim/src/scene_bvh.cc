// BVH of one scene tile: binned surface-area-heuristic build, flattened nodes, float traversal
// with nearest-child-first order, Moller-Trumbore in float and the final range in double.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "scene_tile.h"

namespace raillomer::sim {
namespace {
// Leaves of up to this many triangles are always accepted (cheaper to test than to split).
constexpr std::uint32_t kMinLeafTriangles = 2;
// A leaf larger than this is split even when the SAH says a leaf is cheaper, to bound worst cases.
constexpr std::uint32_t kMaxLeafTriangles = 8;
// Centroid bins per axis of the binned SAH (12-16 is the usual quality/speed compromise).
constexpr int kSahBins = 12;
// Cost of one node traversal relative to one triangle test in the SAH.
constexpr float kTraversalCost = 1.0f;
// Traversal stack depth; the build stops splitting below this depth so the stack never overflows.
constexpr int kMaxDepth = 60;
// Barycentric slack of the float triangle test: closes cracks on shared edges (relative units).
constexpr float kBaryEps = 1e-6f;

struct Box {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
  void grow(const Eigen::Vector3f& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void grow(const Box& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  float area() const {
    if (!(hi.x() >= lo.x())) return 0.0f;
    const Eigen::Vector3f e = hi - lo;
    return 2.0f * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x());
  }
};

inline void cross3(const float a[3], const float b[3], float out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
inline float dot3(const float a[3], const float b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Slab test of a float box; returns the entry range or +inf on a miss.
inline float slab(const float bmin[3], const float bmax[3], const float o[3], const float inv[3], float t_max) {
  float t0 = 0.0f, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    float ta = (bmin[a] - o[a]) * inv[a];
    float tb = (bmax[a] - o[a]) * inv[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = ta > t0 ? ta : t0;
    t1 = tb < t1 ? tb : t1;
  }
  return t0 <= t1 ? t0 : std::numeric_limits<float>::infinity();
}

// Inverse direction with zero components replaced by a tiny signed value (no 0 * inf NaNs).
template <typename T>
inline T safeInverse(T d) {
  const T tiny = static_cast<T>(1e-30);
  if (std::abs(d) < tiny) d = d < 0 ? -tiny : tiny;
  return static_cast<T>(1) / d;
}
}  // namespace

SceneTile::SceneTile(std::vector<SceneTriangle> triangles, const Eigen::Vector3d& origin_w)
    : origin_w_(origin_w), triangles_(std::move(triangles)) {
  build();
}

void SceneTile::build() {
  const std::uint32_t n = static_cast<std::uint32_t>(triangles_.size());
  nodes_.clear();
  accel_.clear();
  box_min_w_ = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  box_max_w_ = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  if (n == 0) return;

  std::vector<Box> tri_box(n);
  std::vector<Eigen::Vector3f> centroid(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    const SceneTriangle& t = triangles_[i];
    tri_box[i].grow(t.v0);
    tri_box[i].grow(t.v1);
    tri_box[i].grow(t.v2);
    centroid[i] = 0.5f * (tri_box[i].lo + tri_box[i].hi);
  }
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);

  struct Work {
    std::uint32_t node, begin, end;
    int depth;
  };
  std::vector<Work> work;
  nodes_.reserve(2 * n / kMinLeafTriangles + 1);
  nodes_.push_back(Node{});
  work.push_back({0, 0, n, 0});
  while (!work.empty()) {
    const Work w = work.back();
    work.pop_back();
    Box box, cbox;
    for (std::uint32_t i = w.begin; i < w.end; ++i) {
      box.grow(tri_box[order[i]]);
      cbox.grow(centroid[order[i]]);
    }
    Node& node = nodes_[w.node];
    for (int a = 0; a < 3; ++a) {
      node.bmin[a] = box.lo[a];
      node.bmax[a] = box.hi[a];
    }
    const std::uint32_t count = w.end - w.begin;
    auto makeLeaf = [&]() {
      nodes_[w.node].first = w.begin;
      nodes_[w.node].count = count;
    };
    if (count <= kMinLeafTriangles || w.depth >= kMaxDepth) {
      makeLeaf();
      continue;
    }
    // Binned SAH over the three axes.
    float best_cost = std::numeric_limits<float>::infinity();
    int best_axis = -1, best_split = 0;
    for (int a = 0; a < 3; ++a) {
      const float extent = cbox.hi[a] - cbox.lo[a];
      if (!(extent > 0.0f)) continue;
      std::array<Box, kSahBins> bins;
      std::array<std::uint32_t, kSahBins> bin_count{};
      const float scale = kSahBins / extent;
      for (std::uint32_t i = w.begin; i < w.end; ++i) {
        const std::uint32_t t = order[i];
        int b = static_cast<int>((centroid[t][a] - cbox.lo[a]) * scale);
        b = std::min(std::max(b, 0), kSahBins - 1);
        bins[b].grow(tri_box[t]);
        ++bin_count[b];
      }
      std::array<float, kSahBins> right_area{};
      std::array<std::uint32_t, kSahBins> right_count{};
      Box acc;
      std::uint32_t acc_n = 0;
      for (int b = kSahBins - 1; b > 0; --b) {
        acc.grow(bins[b]);
        acc_n += bin_count[b];
        right_area[b] = acc.area();
        right_count[b] = acc_n;
      }
      Box left;
      std::uint32_t left_n = 0;
      for (int b = 1; b < kSahBins; ++b) {  // split between bin b-1 and bin b
        left.grow(bins[b - 1]);
        left_n += bin_count[b - 1];
        if (left_n == 0 || right_count[b] == 0) continue;
        const float cost = left.area() * left_n + right_area[b] * right_count[b];
        if (cost < best_cost) {
          best_cost = cost;
          best_axis = a;
          best_split = b;
        }
      }
    }
    if (best_axis < 0) {  // every centroid coincides: cannot split
      makeLeaf();
      continue;
    }
    const float parent_area = box.area();
    const float split_cost = kTraversalCost + (parent_area > 0.0f ? best_cost / parent_area : 0.0f);
    if (split_cost >= static_cast<float>(count) && count <= kMaxLeafTriangles) {
      makeLeaf();
      continue;
    }
    const float extent = cbox.hi[best_axis] - cbox.lo[best_axis];
    const float scale = kSahBins / extent;
    const float lo = cbox.lo[best_axis];
    auto mid_it = std::partition(order.begin() + w.begin, order.begin() + w.end, [&](std::uint32_t t) {
      int b = static_cast<int>((centroid[t][best_axis] - lo) * scale);
      b = std::min(std::max(b, 0), kSahBins - 1);
      return b < best_split;
    });
    std::uint32_t mid = static_cast<std::uint32_t>(mid_it - order.begin());
    if (mid == w.begin || mid == w.end) {  // float binning degenerate: median split
      mid = w.begin + count / 2;
      std::nth_element(order.begin() + w.begin, order.begin() + mid, order.begin() + w.end,
                       [&](std::uint32_t x, std::uint32_t y) {
                         return centroid[x][best_axis] < centroid[y][best_axis] ||
                                (centroid[x][best_axis] == centroid[y][best_axis] && x < y);
                       });
    }
    const std::uint32_t child = static_cast<std::uint32_t>(nodes_.size());
    nodes_[w.node].first = child;
    nodes_[w.node].count = 0;
    nodes_.push_back(Node{});
    nodes_.push_back(Node{});
    work.push_back({child + 1, mid, w.end, w.depth + 1});
    work.push_back({child, w.begin, mid, w.depth + 1});
  }
  nodes_.shrink_to_fit();

  // Reorder the triangles into leaf order and precompute the Moller-Trumbore data.
  std::vector<SceneTriangle> sorted(n);
  for (std::uint32_t i = 0; i < n; ++i) sorted[i] = triangles_[order[i]];
  triangles_.swap(sorted);
  accel_.resize(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    const SceneTriangle& t = triangles_[i];
    const Eigen::Vector3f e1 = t.v1 - t.v0, e2 = t.v2 - t.v0;
    for (int a = 0; a < 3; ++a) {
      accel_[i].v0[a] = t.v0[a];
      accel_[i].e1[a] = e1[a];
      accel_[i].e2[a] = e2[a];
    }
  }
  for (int a = 0; a < 3; ++a) {
    box_min_w_[a] = origin_w_[a] + static_cast<double>(nodes_[0].bmin[a]);
    box_max_w_[a] = origin_w_[a] + static_cast<double>(nodes_[0].bmax[a]);
  }
}

bool SceneTile::boxEntry(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& inv_dir_w, double max_range_m,
                         double* entry_m) const {
  if (nodes_.empty()) return false;
  double t0 = 0.0, t1 = max_range_m;
  for (int a = 0; a < 3; ++a) {
    double ta = (box_min_w_[a] - origin_w[a]) * inv_dir_w[a];
    double tb = (box_max_w_[a] - origin_w[a]) * inv_dir_w[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return false;
  *entry_m = t0;
  return true;
}

bool SceneTile::intersect(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& dir_w, double max_range_m,
                          TileHit* hit) const {
  if (nodes_.empty()) return false;
  const Eigen::Vector3d o_rel = origin_w - origin_w_;
  float o[3], d[3], inv[3];
  for (int a = 0; a < 3; ++a) {
    o[a] = static_cast<float>(o_rel[a]);
    d[a] = static_cast<float>(dir_w[a]);
    inv[a] = safeInverse(d[a]);
  }
  // Float search bound slightly beyond max_range_m; the double range decides at the end.
  float t_best = static_cast<float>(max_range_m) * (1.0f + 1e-5f) + 1e-4f;
  std::int64_t best = -1;

  struct Entry {
    std::uint32_t node;
    float t_near;
  };
  Entry stack[kMaxDepth + 4];
  int sp = 0;
  std::uint32_t current = 0;
  if (slab(nodes_[0].bmin, nodes_[0].bmax, o, inv, t_best) == std::numeric_limits<float>::infinity()) return false;
  // Pops stacked subtrees until one may still hold a hit nearer than the best so far; false when
  // the stack runs out (the traversal is done).
  auto popNearer = [&]() {
    while (sp > 0) {
      const Entry e = stack[--sp];
      if (e.t_near <= t_best) {
        current = e.node;
        return true;
      }
    }
    return false;
  };
  for (;;) {
    const Node& node = nodes_[current];
    if (node.count > 0) {
      for (std::uint32_t i = node.first, e = node.first + node.count; i < e; ++i) {
        const Accel& tri = accel_[i];
        float p[3];
        cross3(d, tri.e2, p);
        const float det = dot3(tri.e1, p);
        if (det == 0.0f) continue;
        const float inv_det = 1.0f / det;
        const float s[3] = {o[0] - tri.v0[0], o[1] - tri.v0[1], o[2] - tri.v0[2]};
        const float u = dot3(s, p) * inv_det;
        if (u < -kBaryEps || u > 1.0f + kBaryEps) continue;
        float q[3];
        cross3(s, tri.e1, q);
        const float v = dot3(d, q) * inv_det;
        if (v < -kBaryEps || u + v > 1.0f + kBaryEps) continue;
        const float t = dot3(tri.e2, q) * inv_det;
        if (t > 0.0f && t < t_best) {
          t_best = t;
          best = i;
        }
      }
      if (!popNearer()) break;
      continue;
    }
    const std::uint32_t l = node.first, r = node.first + 1;
    const float tl = slab(nodes_[l].bmin, nodes_[l].bmax, o, inv, t_best);
    const float tr = slab(nodes_[r].bmin, nodes_[r].bmax, o, inv, t_best);
    const float kInf = std::numeric_limits<float>::infinity();
    if (tl == kInf && tr == kInf) {
      if (!popNearer()) break;
    } else if (tl == kInf) {
      current = r;
    } else if (tr == kInf) {
      current = l;
    } else if (tl <= tr) {
      stack[sp++] = {r, tr};
      current = l;
    } else {
      stack[sp++] = {l, tl};
      current = r;
    }
  }
  if (best < 0) return false;

  // Range of the winning triangle in double.
  const SceneTriangle& tri = triangles_[static_cast<std::size_t>(best)];
  const Eigen::Vector3d v0 = tri.v0.cast<double>();
  const Eigen::Vector3d e1 = tri.v1.cast<double>() - v0, e2 = tri.v2.cast<double>() - v0;
  const Eigen::Vector3d p = dir_w.cross(e2);
  const double det = e1.dot(p);
  double t = static_cast<double>(t_best);
  if (det != 0.0) {
    const Eigen::Vector3d s = o_rel - v0;
    t = e2.dot(s.cross(e1)) / det;
  }
  if (!(t > 0.0) || t > max_range_m) return false;
  hit->range_m = t;
  hit->triangle = static_cast<std::uint32_t>(best);
  return true;
}

}  // namespace raillomer::sim
