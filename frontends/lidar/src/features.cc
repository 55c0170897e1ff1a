#include "raillomer/lidar/features.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>

#include "raillomer/graph/errors.h"
#include "raillomer/lidar/voxel.h"

namespace raillomer::lidar {

namespace {

constexpr double kPi = 3.14159265358979323846;

void requirePositive(double v, const std::string& source, const std::string& key) {
  if (!(std::isfinite(v) && v > 0.0)) throw ConfigError(source, 0, key, "a finite value > 0", std::to_string(v));
}
void requireAtLeast(int v, int lo, const std::string& source, const std::string& key) {
  if (v < lo) throw ConfigError(source, 0, key, "an integer >= " + std::to_string(lo), std::to_string(v));
}

Eigen::Vector3f pointOf(const io::LidarPoint& p) { return Eigen::Vector3f(p.x, p.y, p.z); }

double beamAngle(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  // atan2(|a x b|, a.b): accurate for the tiny angles between consecutive beams.
  return std::atan2(double(a.cross(b).norm()), double(a.dot(b)));
}

// Picks edges and planes per FoV cell. `suppress(i, taken)` marks the neighbours of a chosen
// edge so that the next edge is elsewhere.
template <class Suppress>
void selectPerRegion(const std::vector<Eigen::Vector3f>& pts, const std::vector<float>& score,
                     const std::vector<char>& edge_ok, double edge_min, double plane_max, const FeatureConfig& config, Suppress suppress,
                     FeatureSet* out, std::vector<Eigen::Vector3f>* edges, std::vector<Eigen::Vector3f>* planes) {
  const std::size_t n = pts.size();
  if (n == 0) return;
  std::vector<float> az(n), el(n);
  float az_lo = 1e9f, az_hi = -1e9f, el_lo = 1e9f, el_hi = -1e9f;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = pts[i];
    az[i] = std::atan2(p.y(), p.x());
    el[i] = std::atan2(p.z(), std::hypot(p.x(), p.y()));
    az_lo = std::min(az_lo, az[i]);
    az_hi = std::max(az_hi, az[i]);
    el_lo = std::min(el_lo, el[i]);
    el_hi = std::max(el_hi, el[i]);
  }
  const int na = config.region_azimuth_bins, ne = config.region_elevation_bins;
  const float daz = std::max(az_hi - az_lo, 1e-6f) / float(na);
  const float del = std::max(el_hi - el_lo, 1e-6f) / float(ne);
  std::vector<std::vector<std::uint32_t>> cell(std::size_t(na) * std::size_t(ne));
  for (std::size_t i = 0; i < n; ++i) {
    if (score[i] < 0.f) continue;
    const int ia = std::min(na - 1, int((az[i] - az_lo) / daz));
    const int ie = std::min(ne - 1, int((el[i] - el_lo) / del));
    cell[std::size_t(ie) * std::size_t(na) + std::size_t(ia)].push_back(std::uint32_t(i));
    if (score[i] > edge_min && edge_ok[i]) ++out->stats.edge_candidates;
    if (score[i] < plane_max) ++out->stats.plane_candidates;
  }
  std::vector<char> taken(n, 0);
  for (std::vector<std::uint32_t>& c : cell) {
    // Stable sorts on (score, index): deterministic whatever the standard library.
    std::stable_sort(c.begin(), c.end(), [&](std::uint32_t a, std::uint32_t b) { return score[a] > score[b]; });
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
}

namespace {

// Roughness and edge peaks of the sequence method; window[i] = (left, right) sizes used.
struct SequenceScores {
  std::vector<float> roughness;
  std::vector<char> edge_ok;  // local maximum of roughness over its own window, or a depth edge
};

SequenceScores sequenceScores(const PreprocessedFrame& frame, const FeatureConfig& config, FeatureStats* stats_out) {
  FeatureStats stats;
  const std::size_t n = frame.points.size();
  stats.input = n;
  SequenceScores out;
  out.roughness.assign(n, -1.f);
  out.edge_ok.assign(n, 0);
  std::vector<float>& rough = out.roughness;
  if (n == 0) {
    if (stats_out) *stats_out = stats;
    return out;
  }
  const bool have_slots = frame.slot.size() == n;
  std::vector<Eigen::Vector3f> p(n);
  std::vector<Eigen::Vector3d> dir(n);
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n; ++i) {
    p[i] = pointOf(frame.points[i]);
    r[i] = double(p[i].norm());
    dir[i] = r[i] > 0 ? Eigen::Vector3d(p[i].cast<double>() / r[i]) : Eigen::Vector3d::UnitX();
  }
  const double max_angle = config.max_neighbour_angle_deg * kPi / 180.0;
  std::vector<char> linked(n, 0);  // linked[i]: i and i+1 in one segment
  std::vector<char> occluded(n, 0), depth_edge(n, 0);
  std::vector<double> steps;
  steps.reserve(n);
  const std::size_t kmin = std::size_t(config.min_half_window);
  const std::size_t kmax = std::size_t(config.max_half_window);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const bool slot_ok = !have_slots || (frame.slot[i + 1] > frame.slot[i] &&
                                         frame.slot[i + 1] - frame.slot[i] <= std::uint32_t(config.max_slot_gap));
    const double step = beamAngle(p[i], p[i + 1]);
    const bool angle_ok = step <= max_angle;
    const double rmin = std::min(r[i], r[i + 1]);
    const bool jump = std::fabs(r[i] - r[i + 1]) > config.range_jump_ratio * rmin;
    linked[i] = slot_ok && angle_ok && !jump;
    if (linked[i]) steps.push_back(step);
    if (slot_ok && angle_ok && jump) {
      // Depth edge between adjacent beams: the far side is in the near object's shadow.
      if (r[i + 1] > r[i]) {
        for (std::size_t j = i + 1; j < std::min(n, i + 1 + kmin); ++j) occluded[j] = 1;
        depth_edge[i] = 1;
      } else {
        for (std::size_t j = (i + 1 > kmin ? i + 1 - kmin : 0); j <= i; ++j) occluded[j] = 1;
        depth_edge[i + 1] = 1;
      }
    }
  }
  // Typical beam step (median), the reference for the grazing test: a per-pair angle would be
  // dominated by the angular noise when the step is small.
  double step_ref = max_angle;
  if (!steps.empty()) {
    auto mid = steps.begin() + std::ptrdiff_t(steps.size() / 2);
    std::nth_element(steps.begin(), mid, steps.end());
    step_ref = *mid;
  }
  std::vector<std::size_t> seg_begin(n), seg_end(n);  // [begin, end] inclusive
  {
    std::size_t b = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (i + 1 == n || !linked[i]) {
        for (std::size_t j = b; j <= i; ++j) {
          seg_begin[j] = b;
          seg_end[j] = i;
        }
        ++stats.segments;
        b = i + 1;
      }
    }
  }
  std::vector<std::uint8_t> kl(n, 0), kr(n, 0);
  const double span2 = config.min_half_span_m * config.min_half_span_m;
  for (std::size_t i = 0; i < n; ++i) {
    if (occluded[i] && !depth_edge[i]) {
      ++stats.occluded;
      continue;
    }
    const double spacing_ref = config.grazing_spacing_ratio * r[i] * step_ref;
    const bool has_prev = i > seg_begin[i], has_next = i < seg_end[i];
    if (has_prev && has_next && double((p[i] - p[i - 1]).norm()) > spacing_ref &&
        double((p[i + 1] - p[i]).norm()) > spacing_ref) {
      ++stats.grazing;
      continue;
    }
    if (depth_edge[i]) {
      if (config.depth_edges_are_edges) {
        rough[i] = std::numeric_limits<float>::max();
        out.edge_ok[i] = 1;
      } else {
        ++stats.occluded;
      }
      continue;
    }
    // Grow each side to the metric span.
    std::size_t a = kmin, b = kmin;
    const std::size_t left_room = i - seg_begin[i], right_room = seg_end[i] - i;
    if (left_room < kmin || right_room < kmin) {
      ++stats.no_neighbourhood;
      continue;
    }
    while (a < kmax && a < left_room && double((p[i] - p[i - a]).squaredNorm()) < span2) ++a;
    while (b < kmax && b < right_room && double((p[i + b] - p[i]).squaredNorm()) < span2) ++b;
    if (double((p[i] - p[i - a]).squaredNorm()) < span2 || double((p[i + b] - p[i]).squaredNorm()) < span2) {
      ++stats.no_neighbourhood;
      continue;
    }
    kl[i] = std::uint8_t(a);
    kr[i] = std::uint8_t(b);
    // One plane 1/r = a.d, weighted so that residuals are ranges: w = (r_j / r_i)^4.
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (std::size_t j = i - a; j <= i + b; ++j) {
      const double q = r[j] / r[i];
      const double w = q * q * q * q;
      A.noalias() += w * dir[j] * dir[j].transpose();
      rhs += (w / r[j]) * dir[j];
    }
    // A straight beam path leaves A rank 2 (directions on one great circle); a tiny ridge keeps
    // the solve defined without changing the residual.
    A.diagonal().array() += 1e-12 * A.trace();
    const Eigen::Vector3d plane = A.ldlt().solve(rhs);
    double sse = 0.0;
    for (std::size_t j = i - a; j <= i + b; ++j) {
      const double e = r[j] - r[j] * r[j] * plane.dot(dir[j]);
      sse += e * e;
    }
    rough[i] = float(std::sqrt(sse / double(a + b + 1)));
  }
  // Edge candidates: local maxima of roughness over their own window (a crease lifts the
  // roughness of every window that contains it; the peak is the window centred on it).
  for (std::size_t i = 0; i < n; ++i) {
    if (rough[i] < 0.f || out.edge_ok[i]) continue;
    bool peak = true;
    for (std::size_t j = i - kl[i]; j <= i + kr[i] && peak; ++j) peak = !(rough[j] > rough[i]) || depth_edge[j];
    out.edge_ok[i] = peak;
  }
  if (stats_out) *stats_out = stats;
  return out;
}

}  // namespace

namespace {

// The frame's points regrouped per laser, each laser's points in slot order; slot[] of the result
// counts slots of that laser (consecutive firings of one laser differ by 1), with a gap of
// max_slot_gap + 1 between lasers so that no segment spans two of them. order[j] = index in the
// input of point j of the result.
PreprocessedFrame perLineSequence(const PreprocessedFrame& frame, const FeatureConfig& config,
                                  std::vector<std::size_t>* order) {
  const std::size_t n = frame.points.size();
  const std::uint64_t lines = std::uint64_t(config.interleaved_lines);
  std::vector<std::uint64_t> slot(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (config.slot_rate_hz > 0.0) {
      slot[i] = std::uint64_t(std::llround((frame.t + double(frame.points[i].time_offset_s)) * config.slot_rate_hz));
    } else {
      slot[i] = i < frame.slot.size() ? frame.slot[i] : i;
    }
  }
  order->resize(n);
  std::iota(order->begin(), order->end(), std::size_t(0));
  std::stable_sort(order->begin(), order->end(), [&](std::size_t a, std::size_t b) {
    const std::uint64_t la = slot[a] % lines, lb = slot[b] % lines;
    return la != lb ? la < lb : slot[a] < slot[b];
  });
  PreprocessedFrame out;
  out.t = frame.t;
  out.duration_s = frame.duration_s;
  out.points.resize(n);
  out.slot.resize(n);
  std::uint64_t prev_line = lines, prev_slot = 0;
  std::uint32_t prev_out = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = (*order)[j];
    out.points[j] = frame.points[i];
    const std::uint64_t line = slot[i] % lines;
    std::uint32_t s;
    if (line != prev_line) {
      s = j == 0 ? 0u : prev_out + std::uint32_t(config.max_slot_gap) + 1u;  // new laser: break
    } else {
      s = prev_out + std::uint32_t(std::min<std::uint64_t>((slot[i] - prev_slot) / lines, 1u << 20));
    }
    out.slot[j] = s;
    prev_out = s;
    prev_line = line;
    prev_slot = slot[i];
  }
  return out;
}

}  // namespace

std::vector<float> sequenceRoughness(const PreprocessedFrame& frame, const FeatureConfig& config,
                                     FeatureStats* stats) {
  std::vector<std::size_t> order;
  const PreprocessedFrame seq = perLineSequence(frame, config, &order);
  const std::vector<float> r = sequenceScores(seq, config, stats).roughness;
  std::vector<float> out(r.size());
  for (std::size_t j = 0; j < r.size(); ++j) out[order[j]] = r[j];
  return out;
}

FeatureSet extractFeatures(const PreprocessedFrame& frame, const FeatureConfig& config) {
  FeatureSet out;
  const std::size_t n = frame.points.size();
  std::vector<Eigen::Vector3f> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = pointOf(frame.points[i]);
  std::vector<Eigen::Vector3f> edges, planes;

  if (config.method == FeatureMethod::kSequence) {
    std::vector<std::size_t> order;
    const PreprocessedFrame seq = perLineSequence(frame, config, &order);
    for (std::size_t j = 0; j < n; ++j) pts[j] = pointOf(seq.points[j]);
    const SequenceScores sc = sequenceScores(seq, config, &out.stats);
    const std::size_t k = std::size_t(config.min_half_window);
    selectPerRegion(pts, sc.roughness, sc.edge_ok, config.edge_min_residual_m, config.plane_max_residual_m, config,
                    [&](std::uint32_t i, std::vector<char>* taken) {
                      // LOAM-style: no second edge within min_half_window steps along the scan.
                      const std::size_t lo = i > k ? i - k : 0, hi = std::min(n - 1, std::size_t(i) + k);
                      for (std::size_t j = lo; j <= hi; ++j) (*taken)[j] = 1;
                    },
                    &out, &edges, &planes);
  } else {
    out.stats.input = n;
    std::vector<float> rough(n, -1.f);
    const std::size_t kk = std::min<std::size_t>(std::size_t(config.spatial_neighbours), n);
    std::vector<std::uint32_t> nn(n * kk, 0);
    if (n >= 5) {
      CloudAdaptor adaptor{pts};
      KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
      std::vector<float> d2(kk);
      const float r2max = float(config.spatial_max_radius_m * config.spatial_max_radius_m);
      for (std::size_t i = 0; i < n; ++i) {
        std::uint32_t* idx = &nn[i * kk];
        const std::size_t found = tree.knnSearch(pts[i].data(), kk, idx, d2.data());
        if (found < kk || d2[found - 1] > r2max) {
          ++out.stats.no_neighbourhood;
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
    } else {
      out.stats.no_neighbourhood = n;
    }
    // Edge peaks: roughest among its own neighbours.
    std::vector<char> edge_ok(n, 0);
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
                    &out, &edges, &planes);
  }
  out.edges_l = voxelDownsample(edges, config.edge_leaf_m);
  out.planes_l = voxelDownsample(planes, config.plane_leaf_m);
  return out;
}

}  // namespace raillomer::lidar
