// Rail-track plane extraction (paper IV-B); the algorithm is described in rail_extractor.h.
#include "raillomer/rail/rail_extractor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace raillomer::rail {

const char* railStatusName(RailStatus s) {
  switch (s) {
    case RailStatus::kFound: return "found";
    case RailStatus::kTooFewPoints: return "too_few_points";
    case RailStatus::kNoLeftRail: return "no_left_rail";
    case RailStatus::kNoRightRail: return "no_right_rail";
    case RailStatus::kGaugeMismatch: return "gauge_mismatch";
    case RailStatus::kNotParallel: return "not_parallel";
    case RailStatus::kPlaneFit: return "plane_fit";
    case RailStatus::kPlaneTilt: return "plane_tilt";
    case RailStatus::kPlaneHeight: return "plane_height";
    case RailStatus::kPlaneRms: return "plane_rms";
  }
  return "unknown";
}

namespace {

void require(bool ok, const char* key, const std::string& expected, double got) {
  if (!ok) {
    std::ostringstream os;
    os << "rail." << key << ": expected " << expected << ", got " << got;
    throw std::invalid_argument(os.str());
  }
}

std::string fmt(const char* format, double a, double b = 0.0, double c = 0.0) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), format, a, b, c);
  return buf;
}

struct Line {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();  // a point on the line
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();  // unit, u.x > 0
  double distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d r = p - c;
    return (r - r.dot(u) * u).norm();
  }
  Eigen::Vector3d atX(double x) const { return c + u * ((x - c.x()) / u.x()); }
};

// Least-squares 3-D line (principal axis) through the points; false if degenerate.
bool fitLine(const std::vector<Eigen::Vector3d>& pts, Line* line) {
  if (pts.size() < 2) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector3d r = p - mean;
    S.noalias() += r * r.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  Eigen::Vector3d u = es.eigenvectors().col(2);
  if (!(es.eigenvalues()(2) > 0.0) || std::abs(u.x()) < 1e-6) return false;
  if (u.x() < 0) u = -u;
  line->c = mean;
  line->u = u;
  return true;
}

// Vertical residual of p to the line (z component of the perpendicular residual).
double verticalResidual(const Line& l, const Eigen::Vector3d& p) {
  const Eigen::Vector3d r = p - l.c;
  return (r - r.dot(l.u) * l.u).z();
}

// One-sided trimmed fit (points below the fit by more than k sigma are dropped, sigma from the
// points above the fit): the gauge faces of the heads only ever add returns BELOW the running
// surface, so the points above the fit are pure noise. residual(p) > 0 means above.
template <typename Model, typename Residual, typename Fit>
bool trimmedFit(const std::vector<Eigen::Vector3d>& pts, double k, int iterations, Model* model,
                std::vector<Eigen::Vector3d>* kept, Residual residual, Fit fit) {
  *kept = pts;
  if (!fit(*kept, model)) return false;
  for (int it = 0; it < iterations; ++it) {
    double ss = 0.0;
    std::size_t n_pos = 0;
    for (const auto& p : pts) {
      const double r = residual(*model, p);
      if (r > 0.0) {
        ss += r * r;
        ++n_pos;
      }
    }
    if (n_pos < 2) break;
    const double sigma = std::sqrt(ss / static_cast<double>(n_pos));
    std::vector<Eigen::Vector3d> next;
    next.reserve(pts.size());
    for (const auto& p : pts)
      if (residual(*model, p) >= -k * sigma) next.push_back(p);
    Model m = *model;
    if (next.size() < 3 || !fit(next, &m)) break;
    const bool same = next.size() == kept->size();
    *model = m;
    kept->swap(next);
    if (same) break;
  }
  return true;
}

// Plane scatter in a basis: centroid, eigenvectors (ascending eigenvalues).
struct PlaneFit {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // col 0 = normal, cols 1, 2 in-plane
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();
};

bool fitPlaneScatter(const std::vector<Eigen::Vector3d>& pts, PlaneFit* fit) {
  if (pts.size() < 3) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector3d r = p - mean;
    S.noalias() += r * r.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  // Degenerate when the second-smallest spread is (near) zero: points on a line.
  if (!(es.eigenvalues()(1) > 1e-12 * std::max(1.0, es.eigenvalues()(2)))) return false;
  fit->centroid = mean;
  fit->axes = es.eigenvectors();
  fit->eigenvalues = es.eigenvalues();
  return true;
}

// 3-D line RANSAC over candidate points; returns the inliers of the refined line.
bool ransacLine(const std::vector<Eigen::Vector3d>& pts, const RailExtractorConfig& c, std::mt19937_64& rng,
                Line* best_line, std::vector<Eigen::Vector3d>* inliers) {
  if (pts.size() < 2) return false;
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  std::size_t best_count = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  Line best;
  const double tan_yaw = std::tan(c.max_line_yaw_rad);
  for (int it = 0; it < c.ransac_iterations; ++it) {
    const Eigen::Vector3d& a = pts[pick(rng)];
    const Eigen::Vector3d& b = pts[pick(rng)];
    const Eigen::Vector3d ab = b - a;
    if (std::abs(ab.x()) < c.min_sample_separation_m) continue;
    if (std::abs(ab.y()) > tan_yaw * std::abs(ab.x()) || std::abs(ab.z()) > tan_yaw * std::abs(ab.x())) continue;
    Line l;
    l.c = a;
    l.u = ab.normalized();
    if (l.u.x() < 0) l.u = -l.u;
    std::size_t count = 0;
    double cost = 0.0;
    for (const auto& p : pts) {
      const double dist = l.distance(p);
      if (dist < c.line_inlier_m) {
        ++count;
        cost += dist;
      }
    }
    if (count > best_count || (count == best_count && cost < best_cost)) {
      best_count = count;
      best_cost = cost;
      best = l;
    }
  }
  if (best_count < 2) return false;
  // Refine: least squares on the inliers, twice (inliers re-selected with the refined line).
  for (int pass = 0; pass < 2; ++pass) {
    inliers->clear();
    for (const auto& p : pts)
      if (best.distance(p) < c.line_inlier_m) inliers->push_back(p);
    Line refined;
    if (!fitLine(*inliers, &refined)) break;
    best = refined;
  }
  inliers->clear();
  for (const auto& p : pts)
    if (best.distance(p) < c.line_inlier_m) inliers->push_back(p);
  *best_line = best;
  return inliers->size() >= 2;
}

struct Slices {
  std::vector<Eigen::Vector3d> pts;  // bed points in T, grouped by slice
  std::vector<std::size_t> begin;    // slice i: pts[begin[i], begin[i + 1])
  double x0 = 0.0, length = 1.0;
  std::size_t count() const { return begin.size() - 1; }
  double sliceStart(std::size_t i) const { return x0 + length * static_cast<double>(i); }
};

}  // namespace

void RailExtractorConfig::validate() const {
  require(rail_head_distance_m > 0.5 && rail_head_distance_m < 3.0, "rail_head_distance_m", "a distance in (0.5, 3) m",
          rail_head_distance_m);
  require(rail_height_m > 0.0, "rail_height_m", "> 0 m", rail_height_m);
  require(bed_x_min_m >= 0.0, "bed_x_min_m", ">= 0 m", bed_x_min_m);
  require(bed_x_max_m > bed_x_min_m + seed_length_m, "bed_x_max_m", "> bed_x_min_m + seed_length_m", bed_x_max_m);
  require(bed_level_half_width_m > 0.0, "bed_level_half_width_m", "> 0 m", bed_level_half_width_m);
  require(bed_half_width_m >= band_outer_m, "bed_half_width_m", ">= band_outer_m", bed_half_width_m);
  require(bed_z_min_m < -rail_height_m, "bed_z_min_m", "< -rail_height_m (below the sleeper tops)", bed_z_min_m);
  require(bed_z_max_m > max_rail_height_m - rail_height_m, "bed_z_max_m", "> max_rail_height_m - rail_height_m",
          bed_z_max_m);
  require(slice_length_m > 0.0, "slice_length_m", "> 0 m", slice_length_m);
  require(band_inner_m >= 0.0 && band_inner_m < rail_head_distance_m / 2, "band_inner_m",
          "in [0, rail_head_distance_m / 2) m", band_inner_m);
  require(band_outer_m > rail_head_distance_m / 2, "band_outer_m", "> rail_head_distance_m / 2", band_outer_m);
  require(min_rail_height_m > 0.0 && min_rail_height_m < max_rail_height_m, "min_rail_height_m",
          "in (0, max_rail_height_m) m", min_rail_height_m);
  require(head_band_m > 0.0, "head_band_m", "> 0 m", head_band_m);
  require(seed_length_m > min_sample_separation_m, "seed_length_m", "> min_sample_separation_m", seed_length_m);
  require(min_seed_span_m >= min_sample_separation_m && min_seed_span_m <= max_line_length_m, "min_seed_span_m",
          "in [min_sample_separation_m, max_line_length_m]", min_seed_span_m);
  require(min_common_length_m >= 0.0, "min_common_length_m", ">= 0 m", min_common_length_m);
  require(min_plane_rail_points >= 3, "min_plane_rail_points", ">= 3", static_cast<double>(min_plane_rail_points));
  require(trim_below_sigma > 0.0, "trim_below_sigma", "> 0", trim_below_sigma);
  require(trim_iterations >= 0, "trim_iterations", ">= 0", trim_iterations);
  require(head_top_band_m > 0.0, "head_top_band_m", "> 0 m", head_top_band_m);
  require(line_inlier_m > 0.0, "line_inlier_m", "> 0 m", line_inlier_m);
  require(max_line_yaw_rad > 0.0 && max_line_yaw_rad < 1.5, "max_line_yaw_rad", "in (0, 1.5) rad", max_line_yaw_rad);
  require(grow_distance_m > 0.0, "grow_distance_m", "> 0 m", grow_distance_m);
  require(grow_step_m > 0.0, "grow_step_m", "> 0 m", grow_step_m);
  require(max_grow_gap_m >= grow_step_m, "max_grow_gap_m", ">= grow_step_m", max_grow_gap_m);
  require(max_line_length_m >= seed_length_m, "max_line_length_m", ">= seed_length_m", max_line_length_m);
  require(ransac_iterations >= 1, "ransac_iterations", ">= 1", ransac_iterations);
  require(plane_inlier_m > 0.0, "plane_inlier_m", "> 0 m", plane_inlier_m);
  require(min_rail_inliers >= 3, "min_rail_inliers", ">= 3", static_cast<double>(min_rail_inliers));
  require(min_seed_candidates >= 2, "min_seed_candidates", ">= 2", static_cast<double>(min_seed_candidates));
  require(gauge_tolerance_m > 0.0, "gauge_tolerance_m", "> 0 m", gauge_tolerance_m);
  require(max_line_angle_rad > 0.0, "max_line_angle_rad", "> 0 rad", max_line_angle_rad);
  require(max_plane_tilt_rad > 0.0, "max_plane_tilt_rad", "> 0 rad", max_plane_tilt_rad);
  require(max_height_error_m > 0.0, "max_height_error_m", "> 0 m", max_height_error_m);
  require(max_plane_rms_m > 0.0, "max_plane_rms_m", "> 0 m", max_plane_rms_m);
  require(min_plane_inlier_fraction > 0.0 && min_plane_inlier_fraction <= 1.0, "min_plane_inlier_fraction",
          "in (0, 1]", min_plane_inlier_fraction);
  require(sigma_angle_floor_rad >= 0.0, "sigma_angle_floor_rad", ">= 0 rad", sigma_angle_floor_rad);
  require(sigma_offset_floor_m >= 0.0, "sigma_offset_floor_m", ">= 0 m", sigma_offset_floor_m);
  const Eigen::Matrix3d R = T_track_l.linear();
  require((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6, "T_track_l", "a rotation",
          (R.transpose() * R - Eigen::Matrix3d::Identity()).norm());
  require(T_track_l.translation().z() > 0.0, "T_track_l", "the LiDAR above the rail plane (z > 0 m)",
          T_track_l.translation().z());
}

void canonicalizePlane(Eigen::Vector3d* n, double* d) {
  const double norm = n->norm();
  *n /= norm;
  *d /= norm;
  if (*d < 0.0) {
    *n = -*n;
    *d = -*d;
  }
}

void transformPlane(const Eigen::Isometry3d& T_a_b, const Eigen::Vector3d& n_b, double d_b, Eigen::Vector3d* n_a,
                    double* d_a) {
  *n_a = T_a_b.linear() * n_b;
  *d_a = d_b - n_a->dot(T_a_b.translation());
}

bool fitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* n, double* d) {
  PlaneFit fit;
  if (!fitPlaneScatter(points, &fit)) return false;
  *n = fit.axes.col(0);
  *d = -n->dot(fit.centroid);
  canonicalizePlane(n, d);
  return true;
}

RailExtractor::RailExtractor(const RailExtractorConfig& config) : config_(config) { config_.validate(); }

void RailExtractor::nominalPlane(Eigen::Vector3d* n_l, double* d_l) const {
  transformPlane(config_.T_track_l.inverse(), Eigen::Vector3d::UnitZ(), 0.0, n_l, d_l);
  canonicalizePlane(n_l, d_l);
}

RailDetection RailExtractor::extract(const std::vector<io::LidarPoint>& points_l) const {
  const RailExtractorConfig& c = config_;
  RailDetection det;
  const Eigen::Isometry3d& T_t_l = c.T_track_l;
  const Eigen::Isometry3d T_l_t = T_t_l.inverse();
  const Eigen::Matrix3f R_t_l = T_t_l.linear().cast<float>();
  const Eigen::Vector3f p_t_l = T_t_l.translation().cast<float>();

  // 1. Track bed, grouped by slice (counting sort).
  Slices sl;
  sl.x0 = c.bed_x_min_m;
  sl.length = c.slice_length_m;
  const auto n_slices = static_cast<std::size_t>(std::ceil((c.bed_x_max_m - c.bed_x_min_m) / c.slice_length_m));
  std::vector<std::uint32_t> slice_of;
  std::vector<Eigen::Vector3d> bed;
  bed.reserve(points_l.size() / 2);
  slice_of.reserve(points_l.size() / 2);
  for (const io::LidarPoint& q : points_l) {
    const Eigen::Vector3f p = R_t_l * Eigen::Vector3f(q.x, q.y, q.z) + p_t_l;
    if (!(p.x() >= c.bed_x_min_m && p.x() < c.bed_x_max_m)) continue;  // also drops NaN
    if (std::abs(p.y()) > c.bed_half_width_m || p.z() < c.bed_z_min_m || p.z() > c.bed_z_max_m) continue;
    const auto s = static_cast<std::size_t>((p.x() - c.bed_x_min_m) / c.slice_length_m);
    slice_of.push_back(static_cast<std::uint32_t>(std::min(s, n_slices - 1)));
    bed.push_back(p.cast<double>());
  }
  det.bed_points = bed.size();
  if (bed.size() < c.min_bed_points) {
    det.status = RailStatus::kTooFewPoints;
    det.detail = fmt("%.0f track-bed points, expected >= %.0f", static_cast<double>(bed.size()),
                     static_cast<double>(c.min_bed_points));
    return det;
  }
  sl.begin.assign(n_slices + 1, 0);
  for (std::uint32_t s : slice_of) ++sl.begin[s + 1];
  for (std::size_t i = 0; i < n_slices; ++i) sl.begin[i + 1] += sl.begin[i];
  sl.pts.resize(bed.size());
  {
    std::vector<std::size_t> fill(sl.begin.begin(), sl.begin.end() - 1);
    for (std::size_t k = 0; k < bed.size(); ++k) sl.pts[fill[slice_of[k]]++] = bed[k];
  }

  // 2. Bed level per slice: median z over |y| <= bed_level_half_width; gaps from the neighbours.
  std::vector<double> level(n_slices, std::numeric_limits<double>::quiet_NaN());
  std::vector<double> zs;
  for (std::size_t i = 0; i < n_slices; ++i) {
    zs.clear();
    for (std::size_t k = sl.begin[i]; k < sl.begin[i + 1]; ++k)
      if (std::abs(sl.pts[k].y()) <= c.bed_level_half_width_m) zs.push_back(sl.pts[k].z());
    if (zs.size() < c.min_slice_bed_points) continue;
    auto mid = zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 2);
    std::nth_element(zs.begin(), mid, zs.end());
    level[i] = *mid;
  }
  {
    // Fill gaps: nearest valid slice (forward, then backward pass).
    double last = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> filled = level;
    std::vector<double> dist(n_slices, std::numeric_limits<double>::infinity());
    double last_i = -1e9;
    for (std::size_t i = 0; i < n_slices; ++i) {
      if (!std::isnan(level[i])) {
        last = level[i];
        last_i = static_cast<double>(i);
      } else if (!std::isnan(last)) {
        filled[i] = last;
        dist[i] = static_cast<double>(i) - last_i;
      }
    }
    last = std::numeric_limits<double>::quiet_NaN();
    last_i = 1e9;
    for (std::size_t j = n_slices; j-- > 0;) {
      if (!std::isnan(level[j])) {
        last = level[j];
        last_i = static_cast<double>(j);
      } else if (!std::isnan(last) && last_i - static_cast<double>(j) < dist[j]) {
        filled[j] = last;
      }
    }
    level.swap(filled);
  }

  // 3. Candidates: local maxima of height over the bed in the left / right regions.
  std::vector<Eigen::Vector3d> cand[2];  // 0 left, 1 right
  std::vector<std::size_t> cand_slice[2];
  for (std::size_t i = 0; i < n_slices; ++i) {
    if (std::isnan(level[i])) continue;
    for (int side = 0; side < 2; ++side) {
      const double sign = side == 0 ? 1.0 : -1.0;
      bool obstructed = false;
      double top = -std::numeric_limits<double>::infinity();
      for (std::size_t k = sl.begin[i]; k < sl.begin[i + 1]; ++k) {
        const Eigen::Vector3d& p = sl.pts[k];
        const double ys = sign * p.y();
        if (ys < c.band_inner_m || ys > c.band_outer_m) continue;
        const double h = p.z() - level[i];
        if (h > c.max_rail_height_m) obstructed = true;
        else if (h >= c.min_rail_height_m) top = std::max(top, p.z());
      }
      if (obstructed || !std::isfinite(top)) continue;
      for (std::size_t k = sl.begin[i]; k < sl.begin[i + 1]; ++k) {
        const Eigen::Vector3d& p = sl.pts[k];
        const double ys = sign * p.y();
        if (ys < c.band_inner_m || ys > c.band_outer_m) continue;
        const double h = p.z() - level[i];
        if (h >= c.min_rail_height_m && h <= c.max_rail_height_m && p.z() >= top - c.head_band_m) {
          cand[side].push_back(p);
          cand_slice[side].push_back(i);
        }
      }
    }
  }

  // 4. Seed area: seed_length_m from the first slice holding >= 2 candidates of one side.
  std::vector<std::size_t> per_slice[2] = {std::vector<std::size_t>(n_slices, 0),
                                           std::vector<std::size_t>(n_slices, 0)};
  for (int side = 0; side < 2; ++side)
    for (std::size_t s : cand_slice[side]) ++per_slice[side][s];
  std::size_t first = n_slices;
  for (std::size_t i = 0; i < n_slices; ++i)
    if (per_slice[0][i] >= 2 || per_slice[1][i] >= 2) {
      first = i;
      break;
    }
  if (first == n_slices) {
    det.status = RailStatus::kNoLeftRail;
    det.detail = "no rail-head candidates in either region";
    return det;
  }
  const double seed_x0 = sl.sliceStart(first);
  const double seed_x1 = seed_x0 + c.seed_length_m;
  det.seed_start_m = seed_x0;

  std::mt19937_64 rng(c.seed);
  Line line[2];
  std::vector<Eigen::Vector3d> rail_pts[2];
  for (int side = 0; side < 2; ++side) {
    const RailStatus missing = side == 0 ? RailStatus::kNoLeftRail : RailStatus::kNoRightRail;
    // The seed area is extended by grow steps until its candidates span min_seed_span_m along x:
    // a 0.1 s frame of a non-repetitive (rosette) pattern covers the bed in patches, and a 5 m
    // area may hold one patch shorter than a metre, which does not fix a direction.
    const double x_limit = std::min(seed_x0 + c.max_line_length_m, c.bed_x_max_m);
    double seed_end = seed_x1;
    std::vector<Eigen::Vector3d> seed;
    for (;;) {
      seed.clear();
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const auto& p : cand[side])
        if (p.x() >= seed_x0 && p.x() < seed_end) {
          seed.push_back(p);
          lo = std::min(lo, p.x());
          hi = std::max(hi, p.x());
        }
      if ((seed.size() >= c.min_seed_candidates && hi - lo >= c.min_seed_span_m) || seed_end >= x_limit) break;
      seed_end = std::min(seed_end + c.grow_step_m, x_limit);
    }
    (side == 0 ? det.left_candidates : det.right_candidates) = seed.size();
    if (seed.size() < c.min_seed_candidates) {
      det.status = missing;
      det.detail = fmt("%.0f candidates in the seed area [%.1f, %.1f] m, expected >= ", static_cast<double>(seed.size()),
                       seed_x0, seed_end) +
                   std::to_string(c.min_seed_candidates);
      return det;
    }
    std::vector<Eigen::Vector3d> inl;
    if (!ransacLine(seed, c, rng, &line[side], &inl) || inl.size() < c.min_seed_candidates) {
      det.status = missing;
      det.detail = fmt("seed line in [%.1f, %.1f] m has %.0f inliers, expected >= ", seed_x0, seed_end,
                       static_cast<double>(inl.size())) +
                   std::to_string(c.min_seed_candidates);
      return det;
    }
    // 5. Region growing along the line, step by step, refitting after each step. A point joins
    // when its lateral distance to the line is < grow_distance_m (paper: 0.07 m) and its height
    // within +-head_top_band_m of the line: this keeps the head's running surface and leaves out
    // the gauge faces of the heads (seen by a LiDAR between the rails, up to 5 cm lower).
    std::vector<Eigen::Vector3d>& acc = rail_pts[side];
    auto collect = [&](const Line& l, double x_to) {
      acc.clear();
      const auto s_end = std::min(n_slices, static_cast<std::size_t>(std::max(0.0, (x_to - sl.x0) / sl.length)) + 1);
      for (std::size_t i = first; i < s_end; ++i)
        for (std::size_t k = sl.begin[i]; k < sl.begin[i + 1]; ++k) {
          const Eigen::Vector3d& p = sl.pts[k];
          if (p.x() < seed_x0 || p.x() >= x_to) continue;
          const Eigen::Vector3d r0 = p - l.c;
          const Eigen::Vector3d r = r0 - r0.dot(l.u) * l.u;
          if (std::abs(r.z()) <= c.head_top_band_m && std::hypot(r.x(), r.y()) < c.grow_distance_m) acc.push_back(p);
        }
    };
    auto refitTrimmed = [&]() {
      Line refit;
      std::vector<Eigen::Vector3d> kept;
      if (acc.size() >= 2 &&
          trimmedFit(acc, c.trim_below_sigma, c.trim_iterations, &refit, &kept, verticalResidual,
                     [](const std::vector<Eigen::Vector3d>& q, Line* l) { return fitLine(q, l); })) {
        line[side] = refit;
        return kept;
      }
      return acc;
    };
    double front = seed_end;
    collect(line[side], front);
    std::size_t n_prev = acc.size();
    double last_hit = front;
    for (;;) {
      refitTrimmed();
      if (front >= x_limit - 1e-9) break;
      const double next = std::min(front + c.grow_step_m, x_limit);
      collect(line[side], next);
      if (acc.size() > n_prev) last_hit = next;
      else if (next - last_hit > c.max_grow_gap_m) break;
      n_prev = acc.size();
      front = next;
    }
    // Final selection with the final line over the whole grown range, refit.
    for (int pass = 0; pass < 2; ++pass) {
      collect(line[side], front);
      std::vector<Eigen::Vector3d> kept = refitTrimmed();
      if (pass == 1) acc.swap(kept);
    }
    if (acc.size() < c.min_rail_inliers) {
      det.status = missing;
      det.detail = fmt("%.0f rail points after growing, expected >= %.0f", static_cast<double>(acc.size()),
                       static_cast<double>(c.min_rail_inliers));
      return det;
    }
    RailLine& out = side == 0 ? det.left : det.right;
    double ss = 0.0, xmin = std::numeric_limits<double>::infinity(), xmax = -xmin;
    out.points_l.reserve(acc.size());
    for (const auto& p : acc) {
      const double dist = line[side].distance(p);
      ss += dist * dist;
      xmin = std::min(xmin, p.x());
      xmax = std::max(xmax, p.x());
      out.points_l.push_back((T_l_t * p).cast<float>());
    }
    out.inliers = acc.size();
    out.rms_m = std::sqrt(ss / static_cast<double>(acc.size()));
    out.x_min_m = xmin;
    out.x_max_m = xmax;
    out.point_l = T_l_t * line[side].c;
    out.direction_l = T_l_t.linear() * line[side].u;
  }

  // 7a. Gauge and parallelism of the two lines.
  // At the middle of the range where both rails have points.
  const double x_mid = 0.5 * (std::max(det.left.x_min_m, det.right.x_min_m) + std::min(det.left.x_max_m, det.right.x_max_m));
  const Eigen::Vector3d pl = line[0].atX(x_mid);
  det.gauge_m = line[1].distance(pl);
  det.line_angle_rad = std::atan2(line[0].u.cross(line[1].u).norm(), std::abs(line[0].u.dot(line[1].u)));
  const bool left_is_left = pl.y() > line[1].atX(x_mid).y();
  if (!left_is_left || std::abs(det.gauge_m - c.rail_head_distance_m) > c.gauge_tolerance_m) {
    det.status = RailStatus::kGaugeMismatch;
    det.detail = fmt("gauge %.3f m, expected %.3f +- %.3f m", det.gauge_m, c.rail_head_distance_m, c.gauge_tolerance_m);
    if (!left_is_left) det.detail += " (left line right of the right line)";
    return det;
  }
  if (det.line_angle_rad > c.max_line_angle_rad) {
    det.status = RailStatus::kNotParallel;
    det.detail = fmt("rail lines %.4f rad apart, expected <= %.4f rad", det.line_angle_rad, c.max_line_angle_rad);
    return det;
  }

  // 6. Plane through both rails by RANSAC (samples from both rails), least-squares refined.
  // Both rails must have points over a common x range: with the left rail seen only near and the
  // right only far, the along-track tilt rests on one rail and, in a cant transition (twist
  // ~1.5 mm/m), on different places of the track. (Fitting only the common range shortens the
  // base and was less accurate on the simulated frames.)
  det.x_from_m = std::max(det.left.x_min_m, det.right.x_min_m);
  det.x_to_m = std::min(det.left.x_max_m, det.right.x_max_m);
  if (det.x_to_m - det.x_from_m < c.min_common_length_m) {
    det.status = RailStatus::kPlaneFit;
    det.detail = fmt("both rails seen over %.1f m ([%.1f, ", det.x_to_m - det.x_from_m, det.x_from_m) +
                 fmt("%.1f] m), expected >= %.1f m", det.x_to_m, c.min_common_length_m);
    return det;
  }
  // Plane points: the rail points outward of their line by >= plane_outward_margin_m (0: the
  // outer half of each head, clear of the gauge faces, which lie inward of the centre line and
  // below the running surface; negative, the default: all rail points).
  std::vector<Eigen::Vector3d> plane_pts[2];
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector3d e_left = Eigen::Vector3d::UnitZ().cross(line[side].u).normalized();
    const double outward = side == 0 ? 1.0 : -1.0;
    for (const auto& p : rail_pts[side]) {
      const Eigen::Vector3d r = p - line[side].c;
      if (outward * r.dot(e_left) >= c.plane_outward_margin_m) plane_pts[side].push_back(p);
    }
    if (plane_pts[side].size() < c.min_plane_rail_points) {
      det.status = RailStatus::kPlaneFit;
      det.detail = std::to_string(plane_pts[side].size()) + " plane points on the " +
                   (side == 0 ? "left" : "right") + " rail, expected >= " + std::to_string(c.min_plane_rail_points);
      return det;
    }
  }
  const auto& L = plane_pts[0];
  const auto& R = plane_pts[1];
  std::uniform_int_distribution<std::size_t> pick_l(0, L.size() - 1), pick_r(0, R.size() - 1);
  std::size_t best_count = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  double best_d = 0.0;
  auto countInliers = [&](const Eigen::Vector3d& n, double d, double* cost) {
    std::size_t count = 0;
    double cst = 0.0;
    for (const auto* set : {&L, &R})
      for (const auto& p : *set) {
        const double e = std::abs(n.dot(p) + d);
        if (e < c.plane_inlier_m) {
          ++count;
          cst += e;
        }
      }
    *cost = cst;
    return count;
  };
  for (int it = 0; it < c.ransac_iterations; ++it) {
    const bool two_left = (it % 2) == 0;
    const Eigen::Vector3d a = two_left ? L[pick_l(rng)] : R[pick_r(rng)];
    const Eigen::Vector3d b = two_left ? L[pick_l(rng)] : R[pick_r(rng)];
    const Eigen::Vector3d q = two_left ? R[pick_r(rng)] : L[pick_l(rng)];
    if (std::abs((b - a).x()) < c.min_sample_separation_m) continue;
    Eigen::Vector3d n = (b - a).cross(q - a);
    const double nn = n.norm();
    if (nn < 1e-9) continue;
    n /= nn;
    const double d = -n.dot(a);
    double cost = 0.0;
    const std::size_t count = countInliers(n, d, &cost);
    if (count > best_count || (count == best_count && cost < best_cost)) {
      best_count = count;
      best_cost = cost;
      best_n = n;
      best_d = d;
    }
  }
  std::vector<Eigen::Vector3d> inl;
  std::size_t inl_left = 0, inl_right = 0;
  PlaneFit fit;
  bool fitted = false;
  for (int pass = 0; pass < 3; ++pass) {
    inl.clear();
    inl_left = inl_right = 0;
    for (int side = 0; side < 2; ++side)
      for (const auto& p : plane_pts[side])
        if (std::abs(best_n.dot(p) + best_d) < c.plane_inlier_m) {
          inl.push_back(p);
          ++(side == 0 ? inl_left : inl_right);
        }
    if (pass == 2) break;
    if (!fitPlaneScatter(inl, &fit)) break;
    fitted = true;
    best_n = fit.axes.col(0);
    best_d = -best_n.dot(fit.centroid);
  }
  det.plane_inliers = inl.size();
  const double total = static_cast<double>(L.size() + R.size());
  if (!fitted || inl_left < c.min_plane_rail_points || inl_right < c.min_plane_rail_points ||
      static_cast<double>(inl.size()) < c.min_plane_inlier_fraction * total) {
    det.status = RailStatus::kPlaneFit;
    det.detail = fmt("plane inliers left %.0f, right %.0f of %.0f rail points", static_cast<double>(inl_left),
                     static_cast<double>(inl_right), total) +
                 fmt(" (need >= %.0f per rail and %.2f of all)", static_cast<double>(c.min_plane_rail_points),
                     c.min_plane_inlier_fraction);
    return det;
  }
  // Final fit on the inliers, trimmed one-sided (gauge-face returns lie below the running surface).
  {
    auto planeResidual = [](const PlaneFit& f, const Eigen::Vector3d& p) {
      Eigen::Vector3d n = f.axes.col(0);
      if (n.z() < 0) n = -n;  // T's z is up: residual > 0 above the plane
      return n.dot(p - f.centroid);
    };
    std::vector<Eigen::Vector3d> kept;
    trimmedFit(inl, c.trim_below_sigma, c.trim_iterations, &fit, &kept, planeResidual,
               [](const std::vector<Eigen::Vector3d>& q, PlaneFit* f) { return fitPlaneScatter(q, f); });
    inl.swap(kept);
    det.plane_inliers = inl.size();
  }
  Eigen::Vector3d n_t = fit.axes.col(0);
  double d_t = -n_t.dot(fit.centroid);
  double ss = 0.0;
  for (const auto& p : inl) ss += std::pow(n_t.dot(p) + d_t, 2);
  det.plane_rms_m = std::sqrt(ss / static_cast<double>(inl.size()));

  Eigen::Vector3d n_l;
  double d_l = 0.0;
  transformPlane(T_l_t, n_t, d_t, &n_l, &d_l);
  canonicalizePlane(&n_l, &d_l);
  det.n_l = n_l;
  det.d_l = d_l;
  Eigen::Vector3d n_nom;
  double d_nom = 0.0;
  nominalPlane(&n_nom, &d_nom);
  det.tilt_rad = std::atan2(n_l.cross(n_nom).norm(), n_l.dot(n_nom));
  det.height_error_m = d_l - d_nom;

  // Suggested sigmas: tilt variance about each in-plane axis sigma^2 / sum(u_i^2); offset at the
  // LiDAR origin = centroid offset + tilts times the lever arm of the centroid.
  {
    const double var = det.plane_rms_m * det.plane_rms_m;
    const Eigen::Vector3d c_l = T_l_t * fit.centroid;
    const Eigen::Vector3d e1 = T_l_t.linear() * fit.axes.col(2), e2 = T_l_t.linear() * fit.axes.col(1);
    const double var_t1 = var / std::max(fit.eigenvalues(2), 1e-12);
    const double var_t2 = var / std::max(fit.eigenvalues(1), 1e-12);
    const double var_d = var / static_cast<double>(inl.size()) + var_t1 * std::pow(e1.dot(c_l), 2) +
                         var_t2 * std::pow(e2.dot(c_l), 2);
    det.sigma_angle_rad = std::sqrt(std::max(var_t1, var_t2) + std::pow(c.sigma_angle_floor_rad, 2));
    det.sigma_offset_m = std::sqrt(var_d + std::pow(c.sigma_offset_floor_m, 2));
  }

  if (det.plane_rms_m > c.max_plane_rms_m) {
    det.status = RailStatus::kPlaneRms;
    det.detail = fmt("plane rms %.4f m, expected <= %.4f m", det.plane_rms_m, c.max_plane_rms_m);
    return det;
  }
  if (det.tilt_rad > c.max_plane_tilt_rad) {
    det.status = RailStatus::kPlaneTilt;
    det.detail = fmt("plane tilt %.4f rad from the nominal, expected <= %.4f rad", det.tilt_rad, c.max_plane_tilt_rad);
    return det;
  }
  if (std::abs(det.height_error_m) > c.max_height_error_m) {
    det.status = RailStatus::kPlaneHeight;
    det.detail = fmt("LiDAR %.3f m over the plane, nominal %.3f +- %.3f m", d_l, d_nom, c.max_height_error_m);
    return det;
  }
  det.status = RailStatus::kFound;
  det.valid_plane = true;
  return det;
}

}  // namespace raillomer::rail
