// Camera model: z-buffer rasterizer of the internal pinhole image and the per-pixel surface lookup
// (camera_render.h).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "camera_render.h"

namespace raillomer::sim::camera_detail {
namespace {

// Rows per raster band: triangles are bucketed into bands, bands are rasterized in parallel.
constexpr int kBandRows = 16;
// Span end points are widened by this (pixels) so a pixel centre exactly on an edge shared by two
// triangles is drawn by at least one of them despite rounding (the z-test picks one).
constexpr double kEdgeEpsilonPx = 1e-7;
// Triangles whose normal has a smaller norm (m^2, twice the area) are degenerate and skipped.
constexpr double kDegenerateArea = 1e-12;

struct ScreenTriangle {
  double x[3], y[3];  // internal pixel coordinates
  double a = 0.0, b = 0.0, c = 0.0;  // 1/z = a x + b y + c
  int row_min = 0, row_max = -1;
  std::int32_t id = 0;
};

// Clips polygon `in` (n vertices in C) against z >= near; returns the vertex count (<= 4 for a
// triangle).
int clipNear(const Eigen::Vector3d* in, int n, double near, Eigen::Vector3d* out) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = in[i];
    const Eigen::Vector3d& q = in[(i + 1) % n];
    const bool p_in = p.z() >= near, q_in = q.z() >= near;
    if (p_in) out[m++] = p;
    if (p_in != q_in) {
      const double s = (near - p.z()) / (q.z() - p.z());
      out[m++] = p + s * (q - p);
    }
  }
  return m;
}

void setupScreenTriangle(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                         const CameraModel::InternalCamera& ic, std::int32_t id, std::vector<ScreenTriangle>* out) {
  ScreenTriangle s;
  const Eigen::Vector3d* p[3] = {&p0, &p1, &p2};
  double iz[3];
  for (int i = 0; i < 3; ++i) {
    iz[i] = 1.0 / p[i]->z();
    s.x[i] = ic.f * p[i]->x() * iz[i] + ic.cx;
    s.y[i] = ic.f * p[i]->y() * iz[i] + ic.cy;
  }
  double area2 = (s.x[1] - s.x[0]) * (s.y[2] - s.y[0]) - (s.x[2] - s.x[0]) * (s.y[1] - s.y[0]);
  if (!(std::abs(area2) > 1e-12)) return;  // zero screen area (edge-on) or NaN
  if (area2 < 0.0) {  // counter-clockwise in (x right, y down) for the span test
    std::swap(s.x[1], s.x[2]);
    std::swap(s.y[1], s.y[2]);
    std::swap(iz[1], iz[2]);
    area2 = -area2;
  }
  // Plane 1/z = a x + b y + c through the three projected vertices.
  const double dx1 = s.x[1] - s.x[0], dy1 = s.y[1] - s.y[0], dz1 = iz[1] - iz[0];
  const double dx2 = s.x[2] - s.x[0], dy2 = s.y[2] - s.y[0], dz2 = iz[2] - iz[0];
  s.a = (dz1 * dy2 - dz2 * dy1) / area2;
  s.b = (dx1 * dz2 - dx2 * dz1) / area2;
  s.c = iz[0] - s.a * s.x[0] - s.b * s.y[0];
  const double y_lo = std::min({s.y[0], s.y[1], s.y[2]}), y_hi = std::max({s.y[0], s.y[1], s.y[2]});
  if (y_hi < 0.0 || y_lo > ic.height - 1) return;
  s.row_min = static_cast<int>(std::max(0.0, std::ceil(y_lo - kEdgeEpsilonPx)));
  s.row_max = static_cast<int>(std::min<double>(ic.height - 1, std::floor(y_hi + kEdgeEpsilonPx)));
  if (s.row_max < s.row_min) return;
  s.id = id;
  out->push_back(s);
}

void rasterizeRows(const ScreenTriangle& s, int row_begin, int row_end, int width, double min_inv_depth,
                   float* inv_depth, std::int32_t* tri) {
  const int r0 = std::max(row_begin, s.row_min), r1 = std::min(row_end - 1, s.row_max);
  // Edge from vertex i to j: E(x) = (xj - xi)(y - yi) - (yj - yi)(x - xi) >= 0 inside. A
  // non-horizontal edge crosses row y at x = xi + (y - yi) dx/dy and bounds the span from the
  // left (yj < yi) or the right (yj > yi); the divisions are per triangle, not per row.
  double dxdy[3];
  for (int e = 0; e < 3; ++e) {
    const int i = (e + 1) % 3, j = (e + 2) % 3;
    dxdy[e] = s.y[j] != s.y[i] ? (s.x[j] - s.x[i]) / (s.y[j] - s.y[i]) : 0.0;
  }
  for (int r = r0; r <= r1; ++r) {
    const double y = r;
    double x_lo = 0.0, x_hi = width - 1;
    bool empty = false;
    for (int e = 0; e < 3 && !empty; ++e) {
      const int i = (e + 1) % 3, j = (e + 2) % 3;
      const double dy = s.y[j] - s.y[i];
      if (dy < 0.0) {
        x_lo = std::max(x_lo, s.x[i] + (y - s.y[i]) * dxdy[e] - kEdgeEpsilonPx);
      } else if (dy > 0.0) {
        x_hi = std::min(x_hi, s.x[i] + (y - s.y[i]) * dxdy[e] + kEdgeEpsilonPx);
      } else if ((s.x[j] - s.x[i]) * (y - s.y[i]) < 0.0) {
        empty = true;
      }
    }
    if (empty || x_hi < x_lo) continue;
    const int c0 = static_cast<int>(std::ceil(x_lo)), c1 = static_cast<int>(std::floor(x_hi));
    float* zrow = inv_depth + static_cast<std::size_t>(r) * width;
    std::int32_t* trow = tri + static_cast<std::size_t>(r) * width;
    const double base = s.b * y + s.c;
    for (int c = c0; c <= c1; ++c) {
      const double iz = s.a * c + base;
      if (iz > zrow[c] && iz >= min_inv_depth) {
        zrow[c] = static_cast<float>(iz);
        trow[c] = s.id;
      }
    }
  }
}

}  // namespace

void rasterize(const SceneView& view, const Eigen::Isometry3d& T_w_c, const CameraModel::Precomputed& pre,
               const CameraModelConfig& config, bool collect_lamps, GeometryFrame* frame) {
  const CameraModel::InternalCamera& ic = pre.internal;
  frame->T_w_c = T_w_c;
  frame->view = &view;
  frame->near_m = config.near_clip_m;
  frame->far_m = config.max_render_range_m;
  frame->exact_fallback_range_m = config.exact_fallback_range_m;
  frame->triangles.clear();
  frame->lamps_c.clear();
  const std::size_t n_internal = static_cast<std::size_t>(ic.width) * static_cast<std::size_t>(ic.height);
  frame->inv_depth.assign(n_internal, 0.0f);
  frame->triangle.assign(n_internal, -1);

  const Eigen::Matrix3d R_c_w = T_w_c.linear().transpose();
  const Eigen::Vector3d p_w_c = T_w_c.translation();
  const double near = config.near_clip_m, far = config.max_render_range_m;
  const double lamp_reach = far + config.lighting.lamp_range_m;
  std::vector<ScreenTriangle> screen;
  std::vector<Eigen::Vector3d> lamp_points;
  // Most of a view is in front of the camera: reserve for all of it (no reallocation copies).
  const std::size_t view_triangles = view.triangleCount();
  frame->triangles.reserve(view_triangles);
  screen.reserve(view_triangles + view_triangles / 4);

  Eigen::Vector3d last_origin_w = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d offset_c = Eigen::Vector3d::Zero();  // R_c_w (origin_w - p_w_c)
  view.forEachTriangle([&](const SceneTriangle& t, const Eigen::Vector3d& origin_w) {
    if (!(origin_w == last_origin_w)) {
      last_origin_w = origin_w;
      offset_c = R_c_w * (origin_w - p_w_c);
    }
    const Eigen::Vector3d v[3] = {R_c_w * t.v0.cast<double>() + offset_c, R_c_w * t.v1.cast<double>() + offset_c,
                                  R_c_w * t.v2.cast<double>() + offset_c};
    if (collect_lamps && t.surface == Surface::kTunnelLamp) {
      const Eigen::Vector3d centre = (v[0] + v[1] + v[2]) / 3.0;
      if (centre.norm() < lamp_reach) lamp_points.push_back(centre);
    }
    // Cull: entirely in front of the near plane, beyond the range, or outside one frustum side.
    if (v[0].z() < near && v[1].z() < near && v[2].z() < near) return;
    if (v[0].z() > far && v[1].z() > far && v[2].z() > far) return;
    auto allAbove = [&](auto plane) { return plane(v[0]) > 0.0 && plane(v[1]) > 0.0 && plane(v[2]) > 0.0; };
    if (allAbove([&](const Eigen::Vector3d& p) { return p.x() - pre.x_max * p.z(); }) ||
        allAbove([&](const Eigen::Vector3d& p) { return pre.x_min * p.z() - p.x(); }) ||
        allAbove([&](const Eigen::Vector3d& p) { return p.y() - pre.y_max * p.z(); }) ||
        allAbove([&](const Eigen::Vector3d& p) { return pre.y_min * p.z() - p.y(); }))
      return;
    Eigen::Vector3d poly[4];
    const int m = clipNear(v, 3, near, poly);
    if (m < 3) return;
    const auto id = static_cast<std::int32_t>(frame->triangles.size());
    const std::size_t screen_before = screen.size();
    for (int i = 1; i + 1 < m; ++i) setupScreenTriangle(poly[0], poly[i], poly[i + 1], ic, id, &screen);
    // A triangle between pixel rows can never be sampled by the z-buffer: not kept (saves the
    // normal and the writes of the many distant sub-pixel triangles; castRay still sees them).
    if (screen.size() == screen_before) return;
    Eigen::Vector3d n = (v[1] - v[0]).cross(v[2] - v[0]);
    const double nn = n.norm();
    if (!(nn > kDegenerateArea)) {
      screen.resize(screen_before);
      return;
    }
    n /= nn;
    FrameTriangle& ft = frame->triangles.emplace_back();
    ft.v_c[0] = v[0], ft.v_c[1] = v[1], ft.v_c[2] = v[2];
    ft.n_c = n;
    ft.plane_d = n.dot(v[0]);
    ft.surface = t.surface;
  });

  // Lamps: greedy clustering of the lamp triangle centres (a lamp is a small closed mesh).
  const double r2 = config.lighting.lamp_cluster_radius_m * config.lighting.lamp_cluster_radius_m;
  std::vector<int> lamp_count;
  for (const Eigen::Vector3d& p : lamp_points) {
    bool merged = false;
    for (std::size_t k = 0; k < frame->lamps_c.size() && !merged; ++k) {
      if ((frame->lamps_c[k] - p).squaredNorm() < r2) {
        const int c = ++lamp_count[k];
        frame->lamps_c[k] += (p - frame->lamps_c[k]) / c;  // running mean
        merged = true;
      }
    }
    if (!merged) {
      frame->lamps_c.push_back(p);
      lamp_count.push_back(1);
    }
  }

  std::sort(frame->lamps_c.begin(), frame->lamps_c.end(),
            [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a.z() < b.z(); });

  // Bucket by band, then rasterize the bands in parallel (each band is written by one thread).
  const int bands = (ic.height + kBandRows - 1) / kBandRows;
  std::vector<std::vector<std::int32_t>> bucket(static_cast<std::size_t>(bands));
  for (std::size_t i = 0; i < screen.size(); ++i) {
    for (int b = screen[i].row_min / kBandRows; b <= screen[i].row_max / kBandRows; ++b)
      bucket[static_cast<std::size_t>(b)].push_back(static_cast<std::int32_t>(i));
  }
  const double min_inv_depth = 1.0 / far;
  std::atomic<int> next_band{0};
  parallelFor(config.threads, static_cast<std::size_t>(config.threads), [&](std::size_t, std::size_t) {
    for (int b = next_band++; b < bands; b = next_band++) {
      const int row_begin = b * kBandRows, row_end = std::min(ic.height, row_begin + kBandRows);
      for (const std::int32_t i : bucket[static_cast<std::size_t>(b)])
        rasterizeRows(screen[static_cast<std::size_t>(i)], row_begin, row_end, ic.width, min_inv_depth,
                      frame->inv_depth.data(), frame->triangle.data());
    }
  });
}

namespace {
// Depth (along z) at which `ray` (z = 1) meets the triangle's plane, or a negative value when it
// is parallel to it or meets it behind the camera.
inline double planeDepth(const FrameTriangle& ft, const Eigen::Vector3d& ray) {
  const double nr = ft.n_c.dot(ray);
  if (std::abs(nr) < 1e-12) return -1.0;
  const double t = ft.plane_d / nr;
  return t > 0.0 ? t : -1.0;
}

// Depth (along z) at which `ray` (z = 1) meets the triangle, or a negative value when it misses.
// Inside test of a ray from the camera centre: the triple products ray . (v_i x v_j) of the three
// edges all have the sign of det(v0, v1, v2) = |(v1 - v0) x (v2 - v0)| plane_d. The slack
// 1e-9 (|v_i|^2 + |v_j|^2) |ray|^2 (>= 1e-9 |v_i| |v_j| |ray|, i.e. ~1e-9 rad) lets a ray exactly
// on an edge shared by two triangles hit at least one of them despite rounding.
inline double intersect(const FrameTriangle& ft, const Eigen::Vector3d& ray) {
  const double t = planeDepth(ft, ray);
  if (!(t > 0.0)) return -1.0;
  const double orient = ft.plane_d >= 0.0 ? 1.0 : -1.0;
  const double slack = -1e-9 * ray.squaredNorm();
  // Plain scalars (Eigen's temporaries here went through the stack with store-forwarding stalls).
  const double rx = ray.x(), ry = ray.y(), rz = ray.z();
  double x[3], y[3], z[3], sq[3];
  for (int i = 0; i < 3; ++i) {
    x[i] = ft.v_c[i].x(), y[i] = ft.v_c[i].y(), z[i] = ft.v_c[i].z();
    sq[i] = x[i] * x[i] + y[i] * y[i] + z[i] * z[i];
  }
  for (int e = 0; e < 3; ++e) {
    const int f = e == 2 ? 0 : e + 1;
    // ray . (v_e x v_f)
    const double triple = rx * (y[e] * z[f] - z[e] * y[f]) + ry * (z[e] * x[f] - x[e] * z[f]) +
                          rz * (x[e] * y[f] - y[e] * x[f]);
    if (orient * triple < slack * (sq[e] + sq[f])) return -1.0;
  }
  return t;
}
}  // namespace

namespace {
// Exact ray cast of one pixel's ray into the view (ambiguous pixels).
PixelSample castPixel(const GeometryFrame& frame, const Eigen::Vector3d& ray_c) {
  PixelSample ps;
  const double len = ray_c.norm();
  const Eigen::Vector3d dir_w = frame.T_w_c.linear() * (ray_c / len);
  RayHit hit;
  // Range along the unit ray = depth * len (ray_c has z = 1).
  if (!frame.view->castRay(frame.T_w_c.translation(), dir_w, frame.far_m * len, &hit)) return ps;
  const double depth = hit.range_m / len;
  if (depth < frame.near_m) return ps;
  ps.hit = true;
  ps.depth_m = depth;
  ps.p_c = depth * ray_c;
  ps.n_c = frame.T_w_c.linear().transpose() * hit.normal_w;  // facing the camera (castRay)
  ps.surface = hit.surface;
  return ps;
}

// Ambiguous rays (camera_render.h): either no sampled triangle contains the ray although the
// z-buffer is covered all around it (sub-pixel geometry: distant ballast stones, sleeper faces,
// rail heads, a face seen edge-on), or the only triangle found lies behind all four samples (the
// visible one was not sampled). Near the camera (sampled depth below exact_fallback_range_m) the
// ray is cast exactly into the view. Beyond, rather than a BVH ray cast per such ray (~2 % of a
// railway frame, which cost more than the whole rest of the lookup), take what the z-buffer saw
// around the ray, as any rasterizer would: the bilinear interpolation of the four sampled 1/z
// (exact on a plane, bounded by the samples elsewhere) and the surface of the nearest sample.
PixelSample fallbackPixel(const GeometryFrame& frame, const CameraModel::Precomputed& pre, std::size_t block,
                          const std::int32_t ids[4], const Eigen::Vector3d& ray) {
  const std::size_t w = static_cast<std::size_t>(pre.internal.width);
  const std::size_t cells[4] = {block, block + 1, block + w, block + w + 1};
  for (int i = 0; i < 4; ++i)
    if (ids[i] < 0) return castPixel(frame, ray);
  const double bu = static_cast<double>(block % w), bv = static_cast<double>(block / w);
  const double ax = std::clamp(pre.internal.f * ray.x() + pre.internal.cx - bu, 0.0, 1.0);
  const double ay = std::clamp(pre.internal.f * ray.y() + pre.internal.cy - bv, 0.0, 1.0);
  const double z0 = frame.inv_depth[cells[0]], z1 = frame.inv_depth[cells[1]];
  const double z2 = frame.inv_depth[cells[2]], z3 = frame.inv_depth[cells[3]];
  const double iz_top = z0 + ax * (z1 - z0), iz_bot = z2 + ax * (z3 - z2);
  const double iz = iz_top + ay * (iz_bot - iz_top);
  // Near: cast exactly (creases and silhouettes of nearby objects keep their exact depth).
  if (!(iz * frame.exact_fallback_range_m < 1.0)) return castPixel(frame, ray);
  const std::int32_t nearest = ids[(ay >= 0.5 ? 2 : 0) + (ax >= 0.5 ? 1 : 0)];
  const FrameTriangle& ft = frame.triangles[static_cast<std::size_t>(nearest)];
  PixelSample ps;
  ps.hit = true;
  ps.depth_m = 1.0 / iz;
  ps.p_c = ps.depth_m * ray;
  ps.n_c = ft.n_c.dot(ray) > 0.0 ? Eigen::Vector3d(-ft.n_c) : ft.n_c;
  ps.surface = ft.surface;
  return ps;
}
}  // namespace

PixelSample resolvePixel(const GeometryFrame& frame, const CameraModel::Precomputed& pre, std::size_t pixel) {
  PixelSample ps;
  const std::size_t block = static_cast<std::size_t>(pre.internal_block[pixel]);
  const std::size_t w = static_cast<std::size_t>(pre.internal.width);
  const std::int32_t ids[4] = {frame.triangle[block], frame.triangle[block + 1], frame.triangle[block + w],
                               frame.triangle[block + w + 1]};
  const Eigen::Vector3d ray(pre.ray_xy[pixel].x(), pre.ray_xy[pixel].y(), 1.0);  // z = 1: t is the depth
  if (ids[0] >= 0 && ids[0] == ids[1] && ids[0] == ids[2] && ids[0] == ids[3]) {
    // Fast path (most pixels): one triangle covers all four samples around the ray, so (being
    // convex) it contains the ray, and its depth lies between the sampled ones (not hidden): the
    // exact plane intersection is the answer the general path below would give.
    const FrameTriangle& ft = frame.triangles[static_cast<std::size_t>(ids[0])];
    const double t = planeDepth(ft, ray);
    if (t >= frame.near_m && t <= frame.far_m) {
      ps.hit = true;
      ps.depth_m = t;
      ps.p_c = t * ray;
      ps.n_c = ft.n_c.dot(ray) > 0.0 ? Eigen::Vector3d(-ft.n_c) : ft.n_c;
      ps.surface = ft.surface;
      return ps;
    }
  }
  std::int32_t best = -1;
  double best_depth = std::numeric_limits<double>::infinity();
  bool all_covered = true;
  float min_inv_depth = std::numeric_limits<float>::infinity();  // of the sampled pixels
  const std::size_t cells[4] = {block, block + 1, block + w, block + w + 1};
  for (int i = 0; i < 4; ++i) {
    if (ids[i] < 0) {
      all_covered = false;
      continue;
    }
    min_inv_depth = std::min(min_inv_depth, frame.inv_depth[cells[i]]);
    bool seen = false;
    for (int j = 0; j < i; ++j) seen = seen || ids[j] == ids[i];
    if (seen) continue;
    const double t = intersect(frame.triangles[static_cast<std::size_t>(ids[i])], ray);
    if (t >= frame.near_m && t <= frame.far_m && t < best_depth) best_depth = t, best = ids[i];
  }
  if (best < 0 && all_covered) {
    // A sub-pixel triangle between the four samples: try the ring of 12 pixels around them
    // before casting the ray (much cheaper than a BVH traversal).
    const int bu = static_cast<int>(block % w), bv = static_cast<int>(block / w);
    const int wi = pre.internal.width, hi = pre.internal.height;
    for (int dv = -1; dv <= 2; ++dv) {
      for (int du = -1; du <= 2; ++du) {
        if (du >= 0 && du <= 1 && dv >= 0 && dv <= 1) continue;  // the block itself
        const int u = bu + du, v = bv + dv;
        if (u < 0 || v < 0 || u >= wi || v >= hi) continue;
        const std::int32_t id = frame.triangle[static_cast<std::size_t>(v) * w + static_cast<std::size_t>(u)];
        if (id < 0) continue;
        const double t = intersect(frame.triangles[static_cast<std::size_t>(id)], ray);
        if (t >= frame.near_m && t <= frame.far_m && t < best_depth) best_depth = t, best = id;
      }
    }
    if (best < 0) return fallbackPixel(frame, pre, block, ids, ray);
  }
  const bool behind = best >= 0 && best_depth * min_inv_depth > 1.0 + kBehindSamplesSlack;
  if (behind) return fallbackPixel(frame, pre, block, ids, ray);
  if (best < 0) return ps;
  const FrameTriangle& ft = frame.triangles[static_cast<std::size_t>(best)];
  ps.hit = true;
  ps.depth_m = best_depth;
  ps.p_c = best_depth * ray;
  ps.n_c = ft.n_c.dot(ray) > 0.0 ? Eigen::Vector3d(-ft.n_c) : ft.n_c;
  ps.surface = ft.surface;
  return ps;
}

}  // namespace raillomer::sim::camera_detail
