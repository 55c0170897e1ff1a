#include "raillomer/lidar/correspondence.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "raillomer/factors/lidar_edge.h"
#include "raillomer/factors/lidar_plane.h"
#include "raillomer/graph/errors.h"
#include "raillomer/graph/factor.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/robust_kernel.h"
#include "raillomer/graph/thread_pool.h"

namespace raillomer::lidar {

namespace {

void requirePositive(double v, const char* key, const char* what) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw ConfigError("CorrespondenceConfig", 0, key, what, std::to_string(v));
  }
}

using Scatter = CorrespondenceSearch::Scatter;

// Centroid and scatter (covariance) of the neighbours; eigen-decomposition, ascending order.
Scatter scatterOf(const MapNeighbor* nb, int count) {
  Scatter s;
  s.centroid.setZero();
  for (int i = 0; i < count; ++i) s.centroid += nb[i].p_w;
  s.centroid /= count;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d d = nb[i].p_w - s.centroid;
    C += d * d.transpose();
  }
  C /= count;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(C);
  s.eigenvalues = es.eigenvalues().cwiseMax(0.0);
  s.eigenvectors = es.eigenvectors();
  return s;
}

bool tooFar(const MapNeighbor* nb, int count, const CorrespondenceConfig& config) {
  const double max_sq = config.max_neighbor_distance_m * config.max_neighbor_distance_m;
  for (int i = 0; i < count; ++i) {
    if (nb[i].sq_dist_m2 > max_sq) return true;
  }
  return false;
}

int statusIndex(FitStatus s) { return static_cast<int>(s); }

}  // namespace

void validate(const CorrespondenceConfig& c) {
  if (c.num_neighbors < 3 || c.num_neighbors > LocalMap::kMaxNeighbors) {
    throw ConfigError("CorrespondenceConfig", 0, "num_neighbors",
                      "an integer in [3, " + std::to_string(LocalMap::kMaxNeighbors) + "] (a plane needs 3 points)",
                      std::to_string(c.num_neighbors));
  }
  requirePositive(c.max_neighbor_distance_m, "max_neighbor_distance_m", "a distance > 0 m");
  if (!(c.edge_min_eigen_ratio > 1.0)) {
    throw ConfigError("CorrespondenceConfig", 0, "edge_min_eigen_ratio", "a ratio > 1",
                      std::to_string(c.edge_min_eigen_ratio));
  }
  if (!(c.plane_min_eigen_ratio > 1.0)) {
    throw ConfigError("CorrespondenceConfig", 0, "plane_min_eigen_ratio", "a ratio > 1",
                      std::to_string(c.plane_min_eigen_ratio));
  }
  requirePositive(c.edge_max_point_line_distance_m, "edge_max_point_line_distance_m", "a distance > 0 m");
  requirePositive(c.edge_point_spacing_m, "edge_point_spacing_m", "a distance > 0 m");
  requirePositive(c.plane_max_point_distance_m, "plane_max_point_distance_m", "a distance > 0 m");
  requirePositive(c.plane_max_rms_distance_m, "plane_max_rms_distance_m", "a distance > 0 m");
  requirePositive(c.plane_min_width_m, "plane_min_width_m", "a distance > 0 m");
  if (!(c.plane_min_incidence_deg >= 0.0 && c.plane_min_incidence_deg < 90.0)) {
    throw ConfigError("CorrespondenceConfig", 0, "plane_min_incidence_deg", "an angle in [0, 90) deg (0 = off)",
                      std::to_string(c.plane_min_incidence_deg));
  }
  requirePositive(c.edge_max_rms_distance_m, "edge_max_rms_distance_m", "a distance > 0 m");
  requirePositive(c.edge_sigma_m, "edge_sigma_m", "a standard deviation > 0 m");
  requirePositive(c.plane_sigma_m, "plane_sigma_m", "a standard deviation > 0 m");
  if (c.robust_kernel != "huber" && c.robust_kernel != "cauchy" && c.robust_kernel != "none") {
    throw ConfigError("CorrespondenceConfig", 0, "robust_kernel", "one of huber, cauchy, none", c.robust_kernel);
  }
  if (c.robust_kernel != "none") requirePositive(c.robust_scale_m, "robust_scale_m", "a residual scale > 0 m");
}

std::string fitStatusName(FitStatus status) {
  switch (status) {
    case FitStatus::Ok:
      return "ok";
    case FitStatus::TooFewPoints:
      return "too_few_points";
    case FitStatus::TooFar:
      return "too_far";
    case FitStatus::NotLinear:
      return "not_linear";
    case FitStatus::NotPlanar:
      return "not_planar";
    case FitStatus::TooThick:
      return "too_thick";
    case FitStatus::PointOffModel:
      return "point_off_model";
  }
  return "unknown";
}

namespace {

// The fits' tests before the scatter: enough neighbours, none too far.
FitStatus neighbourStatus(const MapNeighbor* nb, int count, int min_count, const CorrespondenceConfig& config) {
  if (count < config.num_neighbors || count < min_count) return FitStatus::TooFewPoints;
  if (tooFar(nb, count, config)) return FitStatus::TooFar;
  return FitStatus::Ok;
}

// The rest of fitLine / fitPlane, from the neighbours' scatter.
LineFit lineFromScatter(const MapNeighbor* nb, int count, const Scatter& s, const CorrespondenceConfig& config) {
  LineFit fit;
  fit.centroid_w = s.centroid;
  fit.direction_w = s.eigenvectors.col(2).normalized();
  fit.eigenvalues_m2 = Eigen::Vector3d(s.eigenvalues(2), s.eigenvalues(1), s.eigenvalues(0));
  if (!(s.eigenvalues(2) > config.edge_min_eigen_ratio * s.eigenvalues(1))) {
    fit.status = FitStatus::NotLinear;
    return fit;
  }
  if (std::sqrt(s.eigenvalues(0) + s.eigenvalues(1)) > config.edge_max_rms_distance_m) {
    fit.status = FitStatus::TooThick;
    return fit;
  }
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d d = nb[i].p_w - s.centroid;
    fit.max_point_distance_m = std::max(fit.max_point_distance_m, (d - d.dot(fit.direction_w) * fit.direction_w).norm());
  }
  fit.status = fit.max_point_distance_m <= config.edge_max_point_line_distance_m ? FitStatus::Ok
                                                                                  : FitStatus::PointOffModel;
  return fit;
}

PlaneFit planeFromScatter(const MapNeighbor* nb, int count, const Scatter& s, const CorrespondenceConfig& config) {
  PlaneFit fit;
  fit.normal_w = s.eigenvectors.col(0).normalized();
  fit.offset_w = -fit.normal_w.dot(s.centroid);
  fit.eigenvalues_m2 = Eigen::Vector3d(s.eigenvalues(2), s.eigenvalues(1), s.eigenvalues(0));
  if (!(s.eigenvalues(1) > config.plane_min_eigen_ratio * s.eigenvalues(0)) ||
      std::sqrt(s.eigenvalues(1)) < config.plane_min_width_m) {
    fit.status = FitStatus::NotPlanar;
    return fit;
  }
  if (std::sqrt(s.eigenvalues(0)) > config.plane_max_rms_distance_m) {
    fit.status = FitStatus::TooThick;
    return fit;
  }
  for (int i = 0; i < count; ++i) {
    fit.max_point_distance_m =
        std::max(fit.max_point_distance_m, std::abs(fit.normal_w.dot(nb[i].p_w) + fit.offset_w));
  }
  fit.status =
      fit.max_point_distance_m <= config.plane_max_point_distance_m ? FitStatus::Ok : FitStatus::PointOffModel;
  return fit;
}

}  // namespace

LineFit fitLine(const MapNeighbor* nb, int count, const CorrespondenceConfig& config) {
  LineFit fit;
  fit.status = neighbourStatus(nb, count, 2, config);
  if (fit.status != FitStatus::Ok) return fit;
  return lineFromScatter(nb, count, scatterOf(nb, count), config);
}

PlaneFit fitPlane(const MapNeighbor* nb, int count, const CorrespondenceConfig& config) {
  PlaneFit fit;
  fit.status = neighbourStatus(nb, count, 3, config);
  if (fit.status != FitStatus::Ok) return fit;
  return planeFromScatter(nb, count, scatterOf(nb, count), config);
}

std::string CorrespondenceStats::summary() const {
  std::ostringstream os;
  os << "edges " << edge_accepted << "/" << edge_queries << " planes " << plane_accepted << "/" << plane_queries
     << " (rejected edges:";
  for (int i = 1; i < kNumFitStatus; ++i) os << " " << fitStatusName(static_cast<FitStatus>(i)) << "=" << edge_rejected[i];
  os << "; planes:";
  for (int i = 1; i < kNumFitStatus; ++i) os << " " << fitStatusName(static_cast<FitStatus>(i)) << "=" << plane_rejected[i];
  os << ")";
  return os.str();
}

void CorrespondenceSearch::bind(const LocalMap& map, std::size_t num_edges, std::size_t num_planes, int k) {
  if (map_ != &map || revision_ != map.revision() || k_ != k) {
    map_ = &map;
    revision_ = map.revision();
    k_ = k;
    m_ = std::min(LocalMap::kMaxNeighbors, kCandidateFactor * k);
    for (int kind = 0; kind < 2; ++kind) {
      entries_[kind].clear();
      scatter_count_[kind].clear();
    }
  }
  // Entries beyond the old sizes start empty; a different feature set at the same indices is
  // harmless: the certificate depends only on where the search was made.
  entries_[0].resize(num_edges);
  entries_[1].resize(num_planes);
  candidates_[0].resize(num_edges * std::size_t(m_));
  candidates_[1].resize(num_planes * std::size_t(m_));
  const std::size_t n[2] = {num_edges, num_planes};
  for (int kind = 0; kind < 2; ++kind) {
    scatter_points_[kind].resize(n[kind] * std::size_t(k_));
    scatter_count_[kind].resize(n[kind], 0);
    scatters_[kind].resize(n[kind]);
  }
}

void CorrespondenceSearch::addStats(const Stats& tally) {
  stats_.searches += tally.searches;
  stats_.reused += tally.reused;
  stats_.scatters_reused += tally.scatters_reused;
}

const CorrespondenceSearch::Scatter& CorrespondenceSearch::scatter(FeatureKind kind, std::size_t index,
                                                                   const MapNeighbor* nb, int count, Stats* tally) {
  Stats& counts = tally ? *tally : stats_;
  const int kind_index = kind == FeatureKind::Edge ? 0 : 1;
  if (index >= scatters_[kind_index].size() || count > k_)
    throw std::invalid_argument("CorrespondenceSearch::scatter: query " + std::to_string(index) + " with " +
                                std::to_string(count) + " neighbours is outside the bound sizes");
  Eigen::Vector3d* kept = scatter_points_[kind_index].data() + index * std::size_t(k_);
  int& kept_count = scatter_count_[kind_index][index];
  bool same = kept_count == count;
  for (int i = 0; same && i < count; ++i) same = kept[i] == nb[i].p_w;
  if (same) {
    ++counts.scatters_reused;
  } else {
    for (int i = 0; i < count; ++i) kept[i] = nb[i].p_w;
    kept_count = count;
    scatters_[kind_index][index] = scatterOf(nb, count);
  }
  return scatters_[kind_index][index];
}

int CorrespondenceSearch::kNearest(const LocalMap& map, FeatureKind kind, std::size_t index,
                                   const Eigen::Vector3d& q_w, int k, MapNeighbor* out, Stats* tally) {
  Stats& counts = tally ? *tally : stats_;
  const int kind_index = kind == FeatureKind::Edge ? 0 : 1;
  Entry& e = entries_[kind_index][index];
  MapNeighbor* candidates = candidates_[kind_index].data() + index * std::size_t(m_);
  if (e.count >= k) {
    const double delta = (q_w - e.q_w).norm();
    // The same distance as the k-d tree computes (sum over x, y, z of (q - p)^2, in order) for
    // every candidate, insertion-sorted; an exact tie at or before the k-th leaves the tree's
    // order open: search instead.
    MapNeighbor sorted[LocalMap::kMaxNeighbors];
    for (int i = 0; i < e.count; ++i) {
      MapNeighbor m = candidates[i];
      double sq = 0.0;
      for (int d = 0; d < 3; ++d) {
        const double diff = q_w[d] - m.p_w[d];
        sq += diff * diff;
      }
      m.sq_dist_m2 = sq;
      int j = i;
      while (j > 0 && sorted[j - 1].sq_dist_m2 > sq) {
        sorted[j] = sorted[j - 1];
        --j;
      }
      sorted[j] = m;
    }
    bool tie = false;
    for (int i = 0; i < k && i + 1 < e.count; ++i) tie = tie || sorted[i].sq_dist_m2 == sorted[i + 1].sq_dist_m2;
    // 1e-9 m: far above the rounding of distances of metres, far below any real gap.
    constexpr double kMarginM = 1e-9;
    if (!tie && std::sqrt(sorted[k - 1].sq_dist_m2) + delta + kMarginM < e.far_m) {
      for (int i = 0; i < k; ++i) out[i] = sorted[i];
      ++counts.reused;
      return k;
    }
  }
  ++counts.searches;
  const int m = m_;
  const int n = map.kNearest(kind, q_w, m, candidates);
  for (int i = 0; i < std::min(n, k); ++i) out[i] = candidates[i];
  e.q_w = q_w;
  e.count = n;
  // Every other map point is at least as far as the farthest candidate; with fewer points than
  // asked for, the candidates are the whole map.
  e.far_m = n == m ? std::sqrt(candidates[n - 1].sq_dist_m2) : std::numeric_limits<double>::infinity();
  return std::min(n, k);
}

Correspondences findCorrespondences(const LocalMap& map, const std::vector<Eigen::Vector3d>& edges_l,
                                    const std::vector<Eigen::Vector3d>& planes_l, const Eigen::Isometry3d& T_w_b,
                                    const Eigen::Isometry3d& T_b_l, const CorrespondenceConfig& config,
                                    CorrespondenceSearch* search, ThreadPool* pool) {
  validate(config);
  const Eigen::Isometry3d T_w_l = T_w_b * T_b_l;
  const int k = config.num_neighbors;
  if (search) search->bind(map, edges_l.size(), planes_l.size(), k);
  const double min_sin_incidence = std::sin(config.plane_min_incidence_deg * 3.14159265358979323846 / 180.0);
  const std::size_t n_edges = edges_l.size(), n_queries = n_edges + planes_l.size();
  // Per query (edges, then planes) the outcome of its fit; the correspondence itself in its slot
  // of edge_c / plane_c. Each query is matched on its own, so pieces of them run on the pool's
  // threads; the gather below keeps query order.
  enum Outcome : std::uint8_t { kAccepted = kNumFitStatus, kGrazing };
  std::vector<std::uint8_t> outcome(n_queries);
  std::vector<EdgeCorrespondence> edge_c(n_edges);
  std::vector<PlaneCorrespondence> plane_c(planes_l.size());
  // Pieces of >= 128 queries: a query costs ~0.1 us (answered from the cache) to ~1 us (searched).
  const std::size_t pieces = piecesFor(pool, n_queries, 128);
  std::vector<CorrespondenceSearch::Stats> tally(pieces);
  parallelFor(pool, n_queries, pieces, [&](std::size_t lo, std::size_t hi, std::size_t piece) {
    CorrespondenceSearch::Stats local;  // on this thread's stack: no cache line shared with another piece
    MapNeighbor nb[LocalMap::kMaxNeighbors];
    for (std::size_t q = lo; q < hi; ++q) {
      const bool edge = q < n_edges;
      const std::size_t qi = edge ? q : q - n_edges;
      const FeatureKind kind = edge ? FeatureKind::Edge : FeatureKind::Plane;
      const Eigen::Vector3d& p_l = edge ? edges_l[qi] : planes_l[qi];
      const Eigen::Vector3d q_w = T_w_l * p_l;
      const int n = search ? search->kNearest(map, kind, qi, q_w, k, nb, &local) : map.kNearest(kind, q_w, k, nb);
      FitStatus status = neighbourStatus(nb, n, edge ? 2 : 3, config);
      if (status == FitStatus::Ok) {
        const Scatter sc = search ? search->scatter(kind, qi, nb, n, &local) : scatterOf(nb, n);
        if (edge) {
          const LineFit fit = lineFromScatter(nb, n, sc, config);
          status = fit.status;
          const double half = 0.5 * config.edge_point_spacing_m;
          if (status == FitStatus::Ok)
            edge_c[qi] = {p_l, fit.centroid_w - half * fit.direction_w, fit.centroid_w + half * fit.direction_w};
        } else {
          const PlaneFit fit = planeFromScatter(nb, n, sc, config);
          status = fit.status;
          if (status == FitStatus::Ok) {
            const double r = p_l.norm();
            if (min_sin_incidence > 0.0 && r > 0.0 &&
                std::abs(fit.normal_w.dot(T_w_l.linear() * p_l)) < min_sin_incidence * r) {
              outcome[q] = kGrazing;
              continue;
            }
            plane_c[qi] = {p_l, fit.normal_w, fit.offset_w};
          }
        }
      }
      outcome[q] = status == FitStatus::Ok ? std::uint8_t(kAccepted) : std::uint8_t(statusIndex(status));
    }
    tally[piece] = local;
  });
  if (search)
    for (const CorrespondenceSearch::Stats& t : tally) search->addStats(t);
  Correspondences out;
  out.edges.reserve(n_edges);
  out.planes.reserve(planes_l.size());
  out.stats.edge_queries = int(n_edges);
  out.stats.plane_queries = int(planes_l.size());
  for (std::size_t q = 0; q < n_queries; ++q) {
    const bool edge = q < n_edges;
    const std::size_t qi = edge ? q : q - n_edges;
    if (outcome[q] == kAccepted) {
      if (edge) {
        out.edges.push_back(edge_c[qi]);
        ++out.stats.edge_accepted;
      } else {
        out.planes.push_back(plane_c[qi]);
        ++out.stats.plane_accepted;
      }
    } else if (outcome[q] == kGrazing) {
      ++out.stats.plane_grazing;
    } else {
      ++(edge ? out.stats.edge_rejected : out.stats.plane_rejected)[outcome[q]];
    }
  }
  return out;
}

std::vector<PlaneCorrespondence> verticalPlanesOfLines(const std::vector<EdgeCorrespondence>& lines,
                                                       const Eigen::Vector3d& up_w, int* dropped) {
  std::vector<PlaneCorrespondence> out;
  out.reserve(lines.size());
  const Eigen::Vector3d up = up_w.normalized();
  int n_dropped = 0;
  for (const EdgeCorrespondence& e : lines) {
    const Eigen::Vector3d u = (e.e2_w - e.e1_w).normalized();
    const Eigen::Vector3d v = up - up.dot(u) * u;
    if (!(v.norm() > 1e-3)) {  // |v| = sin(angle between the line and up)
      ++n_dropped;
      continue;
    }
    const Eigen::Vector3d n = v.normalized();
    out.push_back({e.p_l, n, -n.dot(e.e1_w)});
  }
  if (dropped) *dropped = n_dropped;
  return out;
}

namespace {
// The kernel acts on the whitened residual, so its scale is robust_scale_m in sigma units.
RobustKernelPtr robustKernelFor(const CorrespondenceConfig& config, double sigma_m) {
  if (config.robust_kernel == "huber") return RobustKernel::huber(config.robust_scale_m / sigma_m);
  if (config.robust_kernel == "cauchy") return RobustKernel::cauchy(config.robust_scale_m / sigma_m);
  return nullptr;
}
}  // namespace

std::vector<FactorPtr> makeLidarFactors(const Correspondences& c, Key pose_key, const Eigen::Isometry3d& T_b_l,
                                        const CorrespondenceConfig& config) {
  validate(config);
  const NoiseModelPtr edge_noise = NoiseModel::isotropic(2, config.edge_sigma_m);
  const NoiseModelPtr plane_noise = NoiseModel::isotropic(1, config.plane_sigma_m);
  const RobustKernelPtr edge_robust = robustKernelFor(config, config.edge_sigma_m);
  const RobustKernelPtr plane_robust = robustKernelFor(config, config.plane_sigma_m);
  std::vector<FactorPtr> out;
  out.reserve(c.edges.size() + c.planes.size());
  for (const EdgeCorrespondence& e : c.edges) {
    out.push_back(
        std::make_shared<factors::LidarEdgeFactor>(pose_key, e.p_l, e.e1_w, e.e2_w, T_b_l, edge_noise, edge_robust));
  }
  for (const PlaneCorrespondence& p : c.planes) {
    out.push_back(
        std::make_shared<factors::LidarPlaneFactor>(pose_key, p.p_l, p.n_w, p.d_w, T_b_l, plane_noise, plane_robust));
  }
  return out;
}

std::vector<FactorPtr> makeLidarFactors(const Correspondences& c, Key pose_key, const Eigen::Isometry3d& T_b_l,
                                        const CorrespondenceConfig& config, const Eigen::Matrix3d& W) {
  validate(config);
  if (!W.allFinite()) throw std::invalid_argument("makeLidarFactors: the variance weight tensor is not finite");
  const Eigen::Matrix3d Ws = 0.5 * (W + W.transpose());
  auto check = [](double w) {
    if (!(w > 0.0)) throw std::invalid_argument("makeLidarFactors: the variance weight tensor gives a weight <= 0");
    return w;
  };
  std::vector<FactorPtr> out;
  out.reserve(c.edges.size() + c.planes.size());
  for (const EdgeCorrespondence& e : c.edges) {
    const Eigen::Vector3d u = (e.e2_w - e.e1_w).normalized();
    const double w = check(0.5 * (Ws.trace() - u.dot(Ws * u)));
    const double sigma = config.edge_sigma_m * std::sqrt(w);
    out.push_back(std::make_shared<factors::LidarEdgeFactor>(pose_key, e.p_l, e.e1_w, e.e2_w, T_b_l,
                                                             NoiseModel::isotropic(2, sigma),
                                                             robustKernelFor(config, sigma)));
  }
  for (const PlaneCorrespondence& p : c.planes) {
    const double w = check(p.n_w.dot(Ws * p.n_w));
    const double sigma = config.plane_sigma_m * std::sqrt(w);
    out.push_back(std::make_shared<factors::LidarPlaneFactor>(pose_key, p.p_l, p.n_w, p.d_w, T_b_l,
                                                              NoiseModel::isotropic(1, sigma),
                                                              robustKernelFor(config, sigma)));
  }
  return out;
}

}  // namespace raillomer::lidar
