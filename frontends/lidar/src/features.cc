#include "raillomer/lidar/features.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>

#include "raillomer/graph/errors.h"
#include "raillomer/graph/thread_pool.h"
#include "raillomer/lidar/voxel.h"

namespace raillomer::lidar {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Fewest points per piece of a parallel pass (~0.1 us of work per point; a pass costs a worker's
// wake-up, a few to tens of us, whatever its piece count).
constexpr std::size_t kMinPointsPerPiece = 1000;

void requirePositive(double v, const std::string& source, const std::string& key) {
  if (!(std::isfinite(v) && v > 0.0)) throw ConfigError(source, 0, key, "a finite value > 0", std::to_string(v));
}
void requireAtLeast(int v, int lo, const std::string& source, const std::string& key) {
  if (v < lo) throw ConfigError(source, 0, key, "an integer >= " + std::to_string(lo), std::to_string(v));
}

Eigen::Vector3f pointOf(const io::LidarPoint& p) { return Eigen::Vector3f(p.x, p.y, p.z); }

// Chord |u - v| between unit beam directions: 2 sin(angle / 2), monotonic in the angle, so a
// threshold or a median on chords equals one on angles (converted once). Accurate for the tiny
// angles between consecutive beams (the difference of unit vectors in double), with no atan2
// per point pair.
double chordToAngle(double chord) { return 2.0 * std::asin(std::min(1.0, 0.5 * chord)); }
double angleToChord(double angle) { return 2.0 * std::sin(0.5 * std::min(angle, kPi)); }

// A per-point pass f(begin, end, piece) over [0, n), on the pool's threads when there is one, in
// pieces(pool, n) pieces (the size of per-piece accumulators).
std::size_t pieces(const ThreadPool* pool, std::size_t n) { return piecesFor(pool, n, kMinPointsPerPiece); }
template <class F>
void forPieces(ThreadPool* pool, std::size_t n, F&& f) {
  parallelFor(pool, n, pieces(pool, n), f);
}

}  // namespace

// Scratch arrays of one extraction, kept between frames so that a frame costs no allocation
// (and no page faults) once the buffers have grown to the frame size.
struct FeatureWorkspace::Buffers {
  // perLineSequence
  std::vector<std::uint64_t> slot64;
  std::vector<std::uint32_t> line_count;
  std::vector<std::uint32_t> order;  // order[j] = input index of sequence point j
  std::vector<Eigen::Vector3f> p;    // points in sequence order (kSpatial: input order)
  std::vector<std::uint32_t> slot;   // per-laser slot counter of sequence point j
  // sequenceScores
  std::vector<double> r;
  std::vector<Eigen::Vector3d> dir;
  std::vector<std::array<double, 12>> moment;  // window-fit moments per point (sequenceScores)
  std::vector<double> step;          // beam chord from point i to i + 1 (where the slots are adjacent)
  std::vector<std::uint8_t> pair;    // kPair* bits of (i, i + 1)
  std::vector<std::uint8_t> flag;    // kLinked / kOccluded / kDepthEdge of point i
  std::vector<double> steps;
  std::vector<std::uint32_t> seg_begin, seg_end;
  std::vector<std::uint8_t> kl, kr;
  std::vector<float> rough;
  std::vector<char> edge_ok;
  std::vector<std::pair<std::uint32_t, Eigen::Vector3f>> thin_axis;  // thin structure: point index, on its axis
  // selectPerRegion
  std::vector<float> az, el;            // per point: tan(azimuth) (or azimuth), tan(elevation)
  std::vector<float> az_edges, el_edges;  // FoV slice edges in the same coordinates
  std::vector<char> taken;
  std::vector<std::vector<std::uint32_t>> cell;
  std::vector<Eigen::Vector3f> edges, planes;
};

FeatureWorkspace::FeatureWorkspace() : buffers_(std::make_unique<Buffers>()) {}
FeatureWorkspace::~FeatureWorkspace() = default;
FeatureWorkspace::FeatureWorkspace(FeatureWorkspace&&) noexcept = default;
FeatureWorkspace& FeatureWorkspace::operator=(FeatureWorkspace&&) noexcept = default;

namespace {

using Buffers = FeatureWorkspace::Buffers;

// Picks edges and planes per FoV cell. `suppress(i, taken)` marks the neighbours of a chosen
// edge so that the next edge is elsewhere.
template <class Suppress>
void selectPerRegion(const std::vector<Eigen::Vector3f>& pts, const std::vector<float>& score,
                     const std::vector<char>& edge_ok, double edge_min, double plane_max, const FeatureConfig& config,
                     Suppress suppress, Buffers* buf, FeatureSet* out, std::vector<Eigen::Vector3f>* edges,
                     std::vector<Eigen::Vector3f>* planes, ThreadPool* pool) {
  const std::size_t n = pts.size();
  if (n == 0) return;
  // Cells are equal slices of azimuth atan2(y, x) and elevation atan2(z, |xy|) between their
  // extremes over the frame. Both angles are monotonic in the ratios y / x (for x > 0) and
  // z / |xy|, so the cell of a point is found by comparing its ratios with the tangents of the
  // slice edges: two transcendental calls per slice edge instead of two per point. A frame with
  // points at x <= 0 (beyond +-90 deg of azimuth, not a forward Livox-type field of view) takes
  // the angles themselves.
  std::vector<float>& az = buf->az;  // tan(azimuth) or azimuth
  std::vector<float>& el = buf->el;  // tan(elevation)
  az.resize(n);
  el.resize(n);
  struct Bounds {
    float az_lo = std::numeric_limits<float>::infinity(), az_hi = -std::numeric_limits<float>::infinity();
    float el_lo = std::numeric_limits<float>::infinity(), el_hi = -std::numeric_limits<float>::infinity();
    bool behind = false;
  };
  std::vector<Bounds> chunk_bounds(pieces(pool, n));
  forPieces(pool, n, [&](std::size_t lo, std::size_t hi, std::size_t c) {
    Bounds bd;
    for (std::size_t i = lo; i < hi; ++i) {
      const Eigen::Vector3f& p = pts[i];
      bd.behind |= !(p.x() > 0.f);
      az[i] = p.y() / p.x();
      el[i] = p.z() / std::sqrt(p.x() * p.x() + p.y() * p.y());
      bd.az_lo = std::min(bd.az_lo, az[i]);
      bd.az_hi = std::max(bd.az_hi, az[i]);
      bd.el_lo = std::min(bd.el_lo, el[i]);
      bd.el_hi = std::max(bd.el_hi, el[i]);
    }
    chunk_bounds[c] = bd;
  });
  // min / max are exact: the bounds do not depend on the chunking.
  Bounds all;
  for (std::size_t c = 0; c < chunk_bounds.size(); ++c) {
    all.behind |= chunk_bounds[c].behind;
    all.az_lo = std::min(all.az_lo, chunk_bounds[c].az_lo);
    all.az_hi = std::max(all.az_hi, chunk_bounds[c].az_hi);
    all.el_lo = std::min(all.el_lo, chunk_bounds[c].el_lo);
    all.el_hi = std::max(all.el_hi, chunk_bounds[c].el_hi);
  }
  if (all.behind) {  // the azimuth itself (a point at x <= 0 has no finite tangent)
    all.az_lo = std::numeric_limits<float>::infinity();
    all.az_hi = -std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      az[i] = std::atan2(pts[i].y(), pts[i].x());
      all.az_lo = std::min(all.az_lo, az[i]);
      all.az_hi = std::max(all.az_hi, az[i]);
    }
  }
  const int na = config.region_azimuth_bins, ne = config.region_elevation_bins;
  // Upper edges of slices 0 .. count - 2 in the stored coordinate (tangent, or angle).
  auto sliceEdges = [](double lo_angle, double hi_angle, int count, bool tangent, std::vector<float>* edges) {
    const double width = std::max(hi_angle - lo_angle, 1e-6) / double(count);
    edges->clear();
    for (int k = 1; k < count; ++k) {
      const double a = lo_angle + width * double(k);
      edges->push_back(float(tangent ? std::tan(a) : a));
    }
  };
  std::vector<float>& az_edges = buf->az_edges;
  std::vector<float>& el_edges = buf->el_edges;
  const double az_lo = all.behind ? double(all.az_lo) : std::atan(double(all.az_lo));
  const double az_hi = all.behind ? double(all.az_hi) : std::atan(double(all.az_hi));
  sliceEdges(az_lo, az_hi, na, !all.behind, &az_edges);
  sliceEdges(std::atan(double(all.el_lo)), std::atan(double(all.el_hi)), ne, true, &el_edges);
  auto sliceOf = [](float v, const std::vector<float>& edges) {
    int k = 0;
    while (k < int(edges.size()) && v >= edges[std::size_t(k)]) ++k;
    return k;
  };
  std::vector<std::vector<std::uint32_t>>& cell = buf->cell;
  cell.resize(std::size_t(na) * std::size_t(ne));
  for (std::vector<std::uint32_t>& c : cell) c.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (score[i] < 0.f) continue;
    const int ia = sliceOf(az[i], az_edges);
    const int ie = sliceOf(el[i], el_edges);
    cell[std::size_t(ie) * std::size_t(na) + std::size_t(ia)].push_back(std::uint32_t(i));
    if (score[i] > edge_min && edge_ok[i]) ++out->stats.edge_candidates;
    if (score[i] < plane_max) ++out->stats.plane_candidates;
  }
  std::vector<char>& taken = buf->taken;
  taken.assign(n, 0);
  // Stable sorts on (score, index): deterministic whatever the standard library. Each cell on
  // its own (in parallel); the picks below, which suppress across cells, in cell order.
  const auto by_score = [&](std::uint32_t a, std::uint32_t b) { return score[a] > score[b]; };
  parallelFor(pool, cell.size(), piecesFor(pool, cell.size(), 1), [&](std::size_t lo, std::size_t hi, std::size_t) {
    for (std::size_t k = lo; k < hi; ++k) std::stable_sort(cell[k].begin(), cell[k].end(), by_score);
  });
  for (std::vector<std::uint32_t>& c : cell) {
    int n_edges = 0;
    for (std::uint32_t i : c) {
      if (n_edges >= config.max_edges_per_region || score[i] <= edge_min) break;
      if (taken[i] || !edge_ok[i]) continue;
      edges->push_back(pts[i]);
      ++n_edges;
      taken[i] = 1;
      suppress(i, &taken);
    }
    int n_planes = 0;
    for (auto it = c.rbegin(); it != c.rend(); ++it) {
      const std::uint32_t i = *it;
      if (n_planes >= config.max_planes_per_region || score[i] >= plane_max) break;
      planes->push_back(pts[i]);
      ++n_planes;
    }
  }
  out->stats.edges_selected = edges->size();
  out->stats.planes_selected = planes->size();
}

// --- kSpatial ----------------------------------------------------------------------------

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>& pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return pts[i][int(d)]; }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const {
    return false;
  }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3,
                                                   std::uint32_t>;

}  // namespace

void FeatureConfig::validate(const std::string& source, const std::string& p) const {
  requirePositive(min_half_span_m, source, p + ".min_half_span_m");
  requireAtLeast(min_half_window, 2, source, p + ".min_half_window");
  requireAtLeast(max_half_window, min_half_window, source, p + ".max_half_window");
  requireAtLeast(max_slot_gap, 1, source, p + ".max_slot_gap");
  requireAtLeast(interleaved_lines, 1, source, p + ".interleaved_lines");
  if (!(std::isfinite(slot_rate_hz) && slot_rate_hz >= 0.0))
    throw ConfigError(source, 0, p + ".slot_rate_hz", "a finite rate >= 0 Hz (0 = frame slot order)",
                      std::to_string(slot_rate_hz));
  requirePositive(max_neighbour_angle_deg, source, p + ".max_neighbour_angle_deg");
  requirePositive(range_jump_ratio, source, p + ".range_jump_ratio");
  if (!(grazing_spacing_ratio > 1.0))
    throw ConfigError(source, 0, p + ".grazing_spacing_ratio", "a ratio > 1 (1 = perpendicular incidence)",
                      std::to_string(grazing_spacing_ratio));
  if (!(plane_max_residual_m > 0.0 && plane_max_residual_m < edge_min_residual_m && std::isfinite(edge_min_residual_m)))
    throw ConfigError(source, 0, p + ".edge_min_residual_m", "0 < plane_max_residual_m < edge_min_residual_m (m)",
                      std::to_string(plane_max_residual_m) + " / " + std::to_string(edge_min_residual_m));
  requireAtLeast(spatial_neighbours, 5, source, p + ".spatial_neighbours");
  requirePositive(spatial_max_radius_m, source, p + ".spatial_max_radius_m");
  requireAtLeast(region_azimuth_bins, 1, source, p + ".region_azimuth_bins");
  requireAtLeast(region_elevation_bins, 1, source, p + ".region_elevation_bins");
  requireAtLeast(max_edges_per_region, 0, source, p + ".max_edges_per_region");
  requireAtLeast(max_planes_per_region, 0, source, p + ".max_planes_per_region");
  requirePositive(edge_leaf_m, source, p + ".edge_leaf_m");
  requirePositive(plane_leaf_m, source, p + ".plane_leaf_m");
  if (!(std::isfinite(thin_max_width_m) && thin_max_width_m >= 0.0))
    throw ConfigError(source, 0, p + ".thin_max_width_m", "a finite width >= 0 m (0 = off)",
                      std::to_string(thin_max_width_m));
}

namespace {

// Pair bits of (i, i + 1) and point flags of the sequence method.
constexpr std::uint8_t kPairSlotOk = 1, kPairAngleOk = 2, kPairJump = 4;
constexpr std::uint8_t kLinked = 1, kOccluded = 2, kDepthEdge = 4;

// Roughness and edge peaks of the sequence method over the points p (scan order of one or more
// lasers; slot[i] = slot counter, or null: every pair adjacent), into buf->rough and
// buf->edge_ok (local maximum of roughness over its own window, or a depth edge).
void sequenceScores(const std::vector<Eigen::Vector3f>& p, const std::uint32_t* slot, const FeatureConfig& config,
                    Buffers* buf, FeatureStats* stats_out, ThreadPool* pool) {
  FeatureStats stats;
  const std::size_t n = p.size();
  stats.input = n;
  std::vector<float>& rough = buf->rough;
  std::vector<char>& edge_ok = buf->edge_ok;
  rough.assign(n, -1.f);
  edge_ok.assign(n, 0);
  if (n == 0) {
    if (stats_out) *stats_out = stats;
    return;
  }
  std::vector<double>& r = buf->r;
  std::vector<Eigen::Vector3d>& dir = buf->dir;
  std::vector<double>& step = buf->step;
  std::vector<std::uint8_t>& pair = buf->pair;
  r.resize(n);
  dir.resize(n);
  step.resize(n);
  pair.resize(n);
  const double max_angle = config.max_neighbour_angle_deg * kPi / 180.0;
  const double max_chord = angleToChord(max_angle);
  // Per point and per pair (i, i + 1), independent: in parallel.
  // Per point: range, direction and the moments of the window fit, with d = dir, w = r^4:
  // [w dx dx, w dy dx, w dz dx, w dy dy, w dz dy, w dz dz, r^3 d, r^2 d].
  std::vector<std::array<double, 12>>& moment = buf->moment;
  moment.resize(n);
  forPieces(pool, n, [&](std::size_t lo, std::size_t hi, std::size_t) {
    for (std::size_t i = lo; i < hi; ++i) {
      r[i] = double(p[i].norm());
      dir[i] = r[i] > 0 ? Eigen::Vector3d(p[i].cast<double>() / r[i]) : Eigen::Vector3d::UnitX();
      const Eigen::Vector3d& d = dir[i];
      const double r2 = r[i] * r[i], r3 = r2 * r[i], w = r2 * r2;
      const double w0 = w * d.x(), w1 = w * d.y(), w2 = w * d.z();
      moment[i] = {w0 * d.x(), w1 * d.x(), w2 * d.x(), w1 * d.y(), w2 * d.y(), w2 * d.z(),
                   r3 * d.x(), r3 * d.y(), r3 * d.z(), r2 * d.x(), r2 * d.y(), r2 * d.z()};
    }
  });
  forPieces(pool, n - 1, [&](std::size_t lo, std::size_t hi, std::size_t) {
    for (std::size_t i = lo; i < hi; ++i) {
      const bool slot_ok = !slot || (slot[i + 1] > slot[i] && slot[i + 1] - slot[i] <= std::uint32_t(config.max_slot_gap));
      std::uint8_t bits = 0;
      if (slot_ok) {
        bits |= kPairSlotOk;
        step[i] = (dir[i] - dir[i + 1]).norm();  // only needed between adjacent slots
        if (step[i] <= max_chord) bits |= kPairAngleOk;
      }
      if (std::fabs(r[i] - r[i + 1]) > config.range_jump_ratio * std::min(r[i], r[i + 1])) bits |= kPairJump;
      pair[i] = bits;
    }
  });
  std::vector<std::uint8_t>& flag = buf->flag;
  flag.assign(n, 0);
  std::vector<double>& steps = buf->steps;
  steps.clear();
  const std::size_t kmin = std::size_t(config.min_half_window);
  const std::size_t kmax = std::size_t(config.max_half_window);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const std::uint8_t bits = pair[i];
    const bool near = (bits & kPairSlotOk) && (bits & kPairAngleOk);
    const bool jump = bits & kPairJump;
    if (near && !jump) {
      flag[i] |= kLinked;
      steps.push_back(step[i]);
    }
    if (near && jump) {
      // Depth edge between adjacent beams: the far side is in the near object's shadow.
      if (r[i + 1] > r[i]) {
        for (std::size_t j = i + 1; j < std::min(n, i + 1 + kmin); ++j) flag[j] |= kOccluded;
        flag[i] |= kDepthEdge;
      } else {
        for (std::size_t j = (i + 1 > kmin ? i + 1 - kmin : 0); j <= i; ++j) flag[j] |= kOccluded;
        flag[i + 1] |= kDepthEdge;
      }
    }
  }
  // Typical beam step (median), the reference for the grazing test: a per-pair angle would be
  // dominated by the angular noise when the step is small.
  double step_ref = max_angle;
  if (!steps.empty()) {
    auto mid = steps.begin() + std::ptrdiff_t(steps.size() / 2);
    std::nth_element(steps.begin(), mid, steps.end());
    step_ref = chordToAngle(*mid);
  }
  std::vector<std::uint32_t>& seg_begin = buf->seg_begin;  // [begin, end] inclusive
  std::vector<std::uint32_t>& seg_end = buf->seg_end;
  seg_begin.resize(n);
  seg_end.resize(n);
  {
    std::size_t b = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (i + 1 == n || !(flag[i] & kLinked)) {
        for (std::size_t j = b; j <= i; ++j) {
          seg_begin[j] = std::uint32_t(b);
          seg_end[j] = std::uint32_t(i);
        }
        ++stats.segments;
        b = i + 1;
      }
    }
  }
  std::vector<std::uint8_t>& kl = buf->kl;
  std::vector<std::uint8_t>& kr = buf->kr;
  kl.assign(n, 0);
  kr.assign(n, 0);
  const double span2 = config.min_half_span_m * config.min_half_span_m;
  struct Counts {
    std::size_t occluded = 0, grazing = 0, no_neighbourhood = 0;
  };
  std::vector<Counts> counts(pieces(pool, n));
  // The window fit of every point: independent per point, in parallel.
  forPieces(pool, n, [&](std::size_t lo, std::size_t hi, std::size_t c) {
    Counts cnt;  // on this thread's stack: no cache line shared with another piece's counts
    for (std::size_t i = lo; i < hi; ++i) {
      const bool occluded = flag[i] & kOccluded, depth_edge = flag[i] & kDepthEdge;
      if (occluded && !depth_edge) {
        ++cnt.occluded;
        continue;
      }
      const double spacing_ref = config.grazing_spacing_ratio * r[i] * step_ref;
      const bool has_prev = i > seg_begin[i], has_next = i < seg_end[i];
      if (has_prev && has_next && double((p[i] - p[i - 1]).norm()) > spacing_ref &&
          double((p[i + 1] - p[i]).norm()) > spacing_ref) {
        ++cnt.grazing;
        continue;
      }
      if (depth_edge) {
        if (config.depth_edges_are_edges) {
          rough[i] = std::numeric_limits<float>::max();
          edge_ok[i] = 1;
        } else {
          ++cnt.occluded;
        }
        continue;
      }
      // Grow each side to the metric span.
      std::size_t a = kmin, b = kmin;
      const std::size_t left_room = i - seg_begin[i], right_room = seg_end[i] - i;
      if (left_room < kmin || right_room < kmin) {
        ++cnt.no_neighbourhood;
        continue;
      }
      while (a < kmax && a < left_room && double((p[i] - p[i - a]).squaredNorm()) < span2) ++a;
      while (b < kmax && b < right_room && double((p[i + b] - p[i]).squaredNorm()) < span2) ++b;
      if (double((p[i] - p[i - a]).squaredNorm()) < span2 || double((p[i + b] - p[i]).squaredNorm()) < span2) {
        ++cnt.no_neighbourhood;
        continue;
      }
      kl[i] = std::uint8_t(a);
      kr[i] = std::uint8_t(b);
      // One plane 1/r = a.d, weighted so that residuals are ranges: w_j = r_j^4 (the fit is the
      // same for any common scale of the weights). The window sums the per-point moments
      // (pointMoments): 9 additions per neighbour. Only the lower triangle of A is formed:
      // LDLT reads no other.
      double acc[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      for (std::size_t j = i - a; j <= i + b; ++j) {
        const double* m = moment[j].data();
        for (int c = 0; c < 9; ++c) acc[c] += m[c];
      }
      Eigen::Matrix3d A;
      A << acc[0], acc[1], acc[2], acc[1], acc[3], acc[4], acc[2], acc[4], acc[5];
      const Eigen::Vector3d rhs(acc[6], acc[7], acc[8]);
      // A straight beam path leaves A rank 2 (directions on one great circle); a tiny ridge keeps
      // the solve defined without changing the residual.
      A.diagonal().array() += 1e-12 * A.trace();
      const Eigen::Vector3d plane = A.ldlt().solve(rhs);
      double sse = 0.0;
      for (std::size_t j = i - a; j <= i + b; ++j) {
        const double* m = moment[j].data();  // r_j - r_j^2 plane.d_j
        const double e = r[j] - (plane.x() * m[9] + plane.y() * m[10] + plane.z() * m[11]);
        sse += e * e;
      }
      rough[i] = float(std::sqrt(sse / double(a + b + 1)));
    }
    counts[c] = cnt;
  });
  for (std::size_t c = 0; c < counts.size(); ++c) {
    stats.occluded += counts[c].occluded;
    stats.grazing += counts[c].grazing;
    stats.no_neighbourhood += counts[c].no_neighbourhood;
  }
  // Thin structures: a whole segment no wider than thin_max_width_m standing free at both ends
  // (a missed return or a farther surface beyond each end) is a mast, pole or wire crossed by
  // the beam. Its middle point, moved onto the structure's axis, is the same point of the
  // structure from any viewpoint: unlike a wide object's silhouette it is an edge
  // (lidar/features.h). The moved points are applied to the sequence by extractFeatures.
  buf->thin_axis.clear();
  if (config.thin_max_width_m > 0.0) {
    const double w2 = config.thin_max_width_m * config.thin_max_width_m;
    // End i of a segment is free on the side of the pair (i, j): no return in the slots between
    // (slot gap), or a range jump to a farther point. A nearer point there would hide part of
    // the structure (its far side of a depth edge): not free. That is the whole occlusion test:
    // the kOccluded marks reach min_half_window points past a jump, across segment ends.
    const auto freeEnd = [&](std::size_t pair_index, std::size_t i, std::size_t j) {
      const std::uint8_t bits = pair[pair_index];
      if (!(bits & kPairSlotOk)) return true;
      return (bits & kPairAngleOk) && (bits & kPairJump) && r[j] > r[i];
    };
    for (std::size_t b = 0; b < n; b = std::size_t(seg_end[b]) + 1) {
      const std::size_t e = seg_end[b];
      // The sequence's first and last points have an unseen side. (The first point of a later laser
      // follows the slot gap perLineSequence leaves between lasers, so it counts as free.)
      if (b == 0 || e + 1 >= n) continue;
      const float extent2 = (p[e] - p[b]).squaredNorm();
      if (double(extent2) > w2) continue;
      if (!freeEnd(b - 1, b, b - 1) || !freeEnd(e, e, e + 1)) continue;
      const std::size_t m = (b + e) / 2;
      rough[m] = std::numeric_limits<float>::max();
      edge_ok[m] = 1;
      ++stats.thin;
      // The point the beam hit is on the near surface; the axis is half the structure's depth
      // farther along the beam. The depth is taken as the crossing's width: exact for a round
      // pole, and for a square mast face-on or across its diagonal (0.15 and 0.21 m for 0.3 m).
      // The width is the n points' extent over n - 1 beam steps, scaled to n steps (each return
      // stands for a beam step of the silhouette). A single return (a wire) is not resolved:
      // width 0, no push.
      const std::size_t count = e - b + 1;
      const double width = count >= 2 ? double(std::sqrt(extent2)) * double(count) / double(count - 1) : 0.0;
      buf->thin_axis.emplace_back(std::uint32_t(m), p[m] + (0.5 * width * dir[m]).cast<float>());
    }
  }
  // Edge candidates: local maxima of roughness over their own window (a crease lifts the
  // roughness of every window that contains it; the peak is the window centred on it).
  forPieces(pool, n, [&](std::size_t lo, std::size_t hi, std::size_t) {
    for (std::size_t i = lo; i < hi; ++i) {
      if (rough[i] < 0.f || edge_ok[i]) continue;
      bool peak = true;
      for (std::size_t j = i - kl[i]; j <= i + kr[i] && peak; ++j) peak = !(rough[j] > rough[i]) || (flag[j] & kDepthEdge);
      edge_ok[i] = peak;
    }
  });
  if (stats_out) *stats_out = stats;
}

// The frame's points regrouped per laser, each laser's points in slot order, into buf->p;
// buf->slot counts slots of that laser (consecutive firings of one laser differ by 1), with a
// gap of max_slot_gap + 1 between lasers so that no segment spans two of them. buf->order[j] =
// index in the input of point j of the result. The order is that of a stable sort on (laser,
// slot): a stable counting sort on the laser, then a stable sort on the slot within a laser
// where its points are not already in slot order (they are when the frame is in time order).
void perLineSequence(const PreprocessedFrame& frame, const FeatureConfig& config, Buffers* buf) {
  const std::size_t n = frame.points.size();
  const std::uint64_t lines = std::uint64_t(config.interleaved_lines);
  std::vector<std::uint64_t>& slot = buf->slot64;
  slot.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (config.slot_rate_hz > 0.0) {
      slot[i] = std::uint64_t(std::llround((frame.t + double(frame.points[i].time_offset_s)) * config.slot_rate_hz));
    } else {
      slot[i] = i < frame.slot.size() ? frame.slot[i] : i;
    }
  }
  std::vector<std::uint32_t>& start = buf->line_count;  // first result index of each laser
  start.assign(std::size_t(lines) + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++start[std::size_t(slot[i] % lines) + 1];
  for (std::size_t l = 0; l < lines; ++l) start[l + 1] += start[l];
  std::vector<std::uint32_t>& order = buf->order;
  order.resize(n);
  {
    std::vector<std::uint32_t>& next = buf->seg_begin;  // scratch: fill position per laser
    next.assign(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) order[next[std::size_t(slot[i] % lines)]++] = std::uint32_t(i);
  }
  const auto bySlot = [&](std::uint32_t a, std::uint32_t b) { return slot[a] < slot[b]; };
  for (std::size_t l = 0; l < lines; ++l) {
    const auto b = order.begin() + std::ptrdiff_t(start[l]), e = order.begin() + std::ptrdiff_t(start[l + 1]);
    if (!std::is_sorted(b, e, bySlot)) std::stable_sort(b, e, bySlot);
  }
  buf->p.resize(n);
  buf->slot.resize(n);
  std::uint64_t prev_line = lines, prev_slot = 0;
  std::uint32_t prev_out = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = order[j];
    buf->p[j] = pointOf(frame.points[i]);
    const std::uint64_t line = slot[i] % lines;
    std::uint32_t s;
    if (line != prev_line) {
      s = j == 0 ? 0u : prev_out + std::uint32_t(config.max_slot_gap) + 1u;  // new laser: break
    } else {
      s = prev_out + std::uint32_t(std::min<std::uint64_t>((slot[i] - prev_slot) / lines, 1u << 20));
    }
    buf->slot[j] = s;
    prev_out = s;
    prev_line = line;
    prev_slot = slot[i];
  }
}

}  // namespace

std::vector<float> sequenceRoughness(const PreprocessedFrame& frame, const FeatureConfig& config,
                                     FeatureStats* stats) {
  Buffers buf;
  perLineSequence(frame, config, &buf);
  sequenceScores(buf.p, buf.slot.data(), config, &buf, stats, nullptr);
  std::vector<float> out(buf.rough.size());
  for (std::size_t j = 0; j < buf.rough.size(); ++j) out[buf.order[j]] = buf.rough[j];
  return out;
}

FeatureSet extractFeatures(const PreprocessedFrame& frame, const FeatureConfig& config) {
  FeatureWorkspace workspace;
  return extractFeatures(frame, config, &workspace);
}

FeatureSet extractFeatures(const PreprocessedFrame& frame, const FeatureConfig& config, FeatureWorkspace* workspace,
                           ThreadPool* pool) {
  if (!workspace) throw std::invalid_argument("extractFeatures: workspace must not be null");
  Buffers& buf = workspace->buffers();
  FeatureSet out;
  const std::size_t n = frame.points.size();
  std::vector<Eigen::Vector3f>& pts = buf.p;
  std::vector<Eigen::Vector3f>& edges = buf.edges;
  std::vector<Eigen::Vector3f>& planes = buf.planes;
  edges.clear();
  planes.clear();

  if (config.method == FeatureMethod::kSequence) {
    perLineSequence(frame, config, &buf);  // pts: the points in sequence order
    sequenceScores(pts, buf.slot.data(), config, &buf, &out.stats, pool);
    for (const auto& t : buf.thin_axis) pts[t.first] = t.second;
    const std::size_t k = std::size_t(config.min_half_window);
    selectPerRegion(pts, buf.rough, buf.edge_ok, config.edge_min_residual_m, config.plane_max_residual_m, config,
                    [&](std::uint32_t i, std::vector<char>* taken) {
                      // LOAM-style: no second edge within min_half_window steps along the scan.
                      const std::size_t lo = i > k ? i - k : 0, hi = std::min(n - 1, std::size_t(i) + k);
                      for (std::size_t j = lo; j <= hi; ++j) (*taken)[j] = 1;
                    },
                    &buf, &out, &edges, &planes, pool);
  } else {
    pts.resize(n);
    for (std::size_t i = 0; i < n; ++i) pts[i] = pointOf(frame.points[i]);
    out.stats.input = n;
    std::vector<float>& rough = buf.rough;
    rough.assign(n, -1.f);
    const std::size_t kk = std::min<std::size_t>(std::size_t(config.spatial_neighbours), n);
    std::vector<std::uint32_t> nn(n * kk, 0);
    if (n >= 5) {
      CloudAdaptor adaptor{pts};
      KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
      const float r2max = float(config.spatial_max_radius_m * config.spatial_max_radius_m);
      // Every point's neighbourhood on its own: in parallel (the tree's queries are const).
      std::vector<std::size_t> no_neighbourhood(pieces(pool, n), 0);
      forPieces(pool, n, [&](std::size_t lo, std::size_t hi, std::size_t c) {
        std::vector<float> d2(kk);
        std::size_t lonely = 0;
        for (std::size_t i = lo; i < hi; ++i) {
          std::uint32_t* idx = &nn[i * kk];
          const std::size_t found = tree.knnSearch(pts[i].data(), kk, idx, d2.data());
          if (found < kk || d2[found - 1] > r2max) {
            ++lonely;
            continue;
          }
          Eigen::Vector3d mean = Eigen::Vector3d::Zero();
          for (std::size_t j = 0; j < found; ++j) mean += pts[idx[j]].cast<double>();
          mean /= double(found);
          Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
          for (std::size_t j = 0; j < found; ++j) {
            const Eigen::Vector3d d = pts[idx[j]].cast<double>() - mean;
            cov.noalias() += d * d.transpose();
          }
          cov /= double(found);
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
          es.computeDirect(cov, Eigen::EigenvaluesOnly);
          rough[i] = float(std::sqrt(std::max(0.0, es.eigenvalues()[0])));  // RMS distance to the best plane
        }
        no_neighbourhood[c] = lonely;
      });
      for (std::size_t c : no_neighbourhood) out.stats.no_neighbourhood += c;
    } else {
      out.stats.no_neighbourhood = n;
    }
    // Edge peaks: roughest among its own neighbours.
    std::vector<char>& edge_ok = buf.edge_ok;
    edge_ok.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (rough[i] < 0.f) continue;
      bool peak = true;
      for (std::size_t j = 0; j < kk && peak; ++j) peak = !(rough[nn[i * kk + j]] > rough[i]);
      edge_ok[i] = peak;
    }
    selectPerRegion(pts, rough, edge_ok, config.edge_min_residual_m, config.plane_max_residual_m, config,
                    [&](std::uint32_t i, std::vector<char>* taken) {
                      for (std::size_t j = 0; j < kk; ++j) (*taken)[nn[std::size_t(i) * kk + j]] = 1;
                    },
                    &buf, &out, &edges, &planes, pool);
  }
  out.edges_l = voxelDownsample(edges, config.edge_leaf_m);
  out.planes_l = voxelDownsample(planes, config.plane_leaf_m);
  return out;
}

}  // namespace raillomer::lidar
