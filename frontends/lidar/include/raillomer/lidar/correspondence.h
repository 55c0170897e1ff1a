#pragma once
// Edge and plane correspondences of a scan against the local map (paper IV-B, eq. 10-12), and
// the LiDAR factors built from them.
//
// For a scan feature p_l (LiDAR frame L) and the current guess of the pose T_w_b (with the
// extrinsic T_b_l), p_w = T_w_b T_b_l p_l is looked up in the map among features of its kind:
//   edge:  the k = 5 nearest map edge points; principal component analysis of their scatter;
//          accepted when the points are close (the farthest within max_neighbor_distance_m),
//          line-like (largest eigenvalue > edge_min_eigen_ratio x the second), thin (RMS
//          distance to the line within edge_max_rms_distance_m) and every point lies within
//          edge_max_point_line_distance_m of the fitted line. The two points
//          e1, e2 = centroid -/+ edge_point_spacing_m/2 * direction go into a LidarEdgeFactor.
//   plane: the k = 5 nearest map planar points; a least-squares plane (total least squares:
//          the normal is the eigenvector of the smallest eigenvalue of the scatter, which
//          minimizes the sum of squared orthogonal distances); accepted when the points are
//          close, spread in two directions (middle eigenvalue > plane_min_eigen_ratio x the
//          smallest and RMS width >= plane_min_width_m, so that the normal is defined), thin (RMS distance to the plane within
//          plane_max_rms_distance_m) and every point lies within plane_max_point_distance_m of
//          the plane. -> LidarPlaneFactor (n_w, d_w).
// Every threshold is in CorrespondenceConfig, with its unit and the reason for its value.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/key.h"
#include "raillomer/lidar/local_map.h"

namespace raillomer {
class ThreadPool;  // raillomer/graph/thread_pool.h
class Factor;  // raillomer/graph/factor.h (not included here: it pulls in Ceres' manifold header)
}

namespace raillomer::lidar {

struct CorrespondenceConfig {
  // Map neighbours per feature (count). Paper IV-B: "the 5 nearest points"; 5 is the fewest
  // that over-determine a plane (3 points) and a line (2) and still give a scatter whose
  // eigenvalues separate noise from structure.
  int num_neighbors = 5;
  // Farthest neighbour from the query point, m. Neighbours farther than this are not on the
  // surface patch the point sees (LOAM / A-LOAM use 1 m, i.e. a squared distance of 1 m^2,
  // at map voxel sizes of 0.2-0.4 m); it also bounds the lever of a wrong match.
  double max_neighbor_distance_m = 1.0;
  // Edge: the largest eigenvalue of the neighbours' scatter must exceed this times the second
  // (LOAM's value, 3). Points along a line have one dominant spread; a ratio of 3 means a
  // standard deviation along the line sqrt(3) = 1.7 times the largest across it, which 5 points
  // of a real edge (spread 0.2-1 m along, a few cm across) pass easily and a planar patch or a
  // blob (ratios near 1) do not.
  double edge_min_eigen_ratio = 3.0;
  // Edge: every neighbour within this distance of the fitted line, m (the same 0.2 m as the
  // plane test; 10 sigma of the 2 cm range noise, so only structure, not noise, rejects).
  double edge_max_point_line_distance_m = 0.2;
  // Edge: RMS distance of the neighbours from the fitted line (sqrt of the sum of the two
  // smaller eigenvalues), m. The ratio test alone accepts ~45 % of 5-point blobs of 0.1 m and
  // ~43 % of 5-point samples of a 0.8 m planar patch (5 random points are often elongated);
  // with this test ~8 % and ~4 %, while every line with 2 cm noise (RMS ~2.5 cm) passes
  // (figures from 4000 draws; test_correspondence.cc counts them). 0.05 m = 2.5 x the noise.
  double edge_max_rms_distance_m = 0.05;
  // Edge: spacing of the two points handed to LidarEdgeFactor, m. Only the line matters (the
  // factor's residual depends on its direction and one point, not the spacing); 1 m keeps the
  // direction far above the factor's minimum line length.
  double edge_point_spacing_m = 1.0;
  // Plane: every neighbour within this distance of the fitted plane, m (A-LOAM uses 0.2 m:
  // 10 sigma of the 2 cm range noise, small against the 1 m neighbourhood).
  double plane_max_point_distance_m = 0.2;
  // Plane: the middle eigenvalue must exceed this times the smallest. Collinear neighbours
  // (all on one scan line) leave the normal undefined: their two smaller eigenvalues are both
  // noise-sized. 3 mirrors the edge test.
  double plane_min_eigen_ratio = 3.0;
  // Plane: RMS distance of the neighbours from the fitted plane (sqrt of the smallest scatter
  // eigenvalue), m. Five points of a real surface sit at noise level (2 cm range noise: RMS
  // ~1.3 cm; rough ballast or grass a few cm); 5 points of a scattered blob (vegetation) often
  // pass the two tests above by chance (A-LOAM's tests alone accept ~10 % of 0.5 m blobs and
  // ~60 % of 0.3 m ones), and this test cuts that to ~2 % and ~18 % (measured in
  // test_correspondence.cc). 0.05 m = 2.5 x the range noise.
  double plane_max_rms_distance_m = 0.05;
  // Plane: RMS spread of the neighbours across their main direction (sqrt of the middle
  // eigenvalue), m. Neighbours along one scan line (collinear within the 2 cm noise) leave
  // the normal free to turn about the line, and the eigenvalue ratio above passes them about
  // half the time (two noise-sized eigenvalues); a real patch of 5 map points 0.2-0.4 m apart
  // spreads >= 0.1 m. 0.05 m = 2.5 x the noise. It also refuses neighbourhoods of an over-dense
  // map (5 points within a few cm: the normal's tilt error ~ noise / width is then tens of
  // degrees), which is why maps are voxel-downsampled (>= 0.1 m) before matching.
  double plane_min_width_m = 0.05;
  // Plane: smallest angle between the scan ray and the fitted plane, deg (0 = off). On a rough
  // surface seen at grazing incidence (ballast and grass from a level sensor at 1-2 m: every
  // ground return beyond ~20 m is under 5 deg) the visible part of the roughness depends on the
  // viewing distance: the tops are seen from afar, the valleys only from near. The apparent
  // surface then moves with the viewpoint and pulls the registration (height and pitch) towards
  // the poses the map was built from.
  double plane_min_incidence_deg = 0.0;
  // Residual noise of an accepted correspondence, m (1 sigma): 2 cm range noise plus the
  // surface's departure from a line/plane over the 1 m neighbourhood. Sets the factors' weight
  // (their information matrix is that of sigma).
  double edge_sigma_m = 0.05;
  double plane_sigma_m = 0.05;
  // Robust kernel on each correspondence: "huber", "cauchy" or "none"; the scale is in metres
  // (a residual beyond it is down-weighted). 0.1 m = 2 sigma: correct matches stay quadratic,
  // wrong ones (a point matched to the wrong surface) lose influence.
  std::string robust_kernel = "huber";
  double robust_scale_m = 0.1;
};

// Throws raillomer::ConfigError (file "CorrespondenceConfig") naming the field and its range.
void validate(const CorrespondenceConfig& config);

// Why a neighbour set was accepted or rejected.
// NotLinear / NotPlanar: the eigenvalue shape test failed (for planes also the minimum width:
// the normal is undefined); TooThick: the RMS distance to the fitted line/plane is too large;
// PointOffModel: one neighbour is too far from the fitted line/plane.
enum class FitStatus { Ok, TooFewPoints, TooFar, NotLinear, NotPlanar, TooThick, PointOffModel };
constexpr int kNumFitStatus = 7;
std::string fitStatusName(FitStatus status);

struct LineFit {
  FitStatus status = FitStatus::TooFewPoints;
  Eigen::Vector3d centroid_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_w = Eigen::Vector3d::UnitX();  // unit
  Eigen::Vector3d eigenvalues_m2 = Eigen::Vector3d::Zero();  // scatter eigenvalues, descending
  double max_point_distance_m = 0.0;                          // of the neighbours to the line
};
struct PlaneFit {
  FitStatus status = FitStatus::TooFewPoints;
  Eigen::Vector3d normal_w = Eigen::Vector3d::UnitZ();  // unit
  double offset_w = 0.0;                                // n . x + d = 0, m
  Eigen::Vector3d eigenvalues_m2 = Eigen::Vector3d::Zero();  // descending
  double max_point_distance_m = 0.0;
};

// Fits of the map neighbours of one query (for the distance test: neighbours' sq_dist_m2).
LineFit fitLine(const MapNeighbor* neighbors, int count, const CorrespondenceConfig& config);
PlaneFit fitPlane(const MapNeighbor* neighbors, int count, const CorrespondenceConfig& config);

struct EdgeCorrespondence {
  Eigen::Vector3d p_l = Eigen::Vector3d::Zero();  // scan point, L
  Eigen::Vector3d e1_w = Eigen::Vector3d::Zero();  // two points of the map line, W
  Eigen::Vector3d e2_w = Eigen::Vector3d::Zero();
};
struct PlaneCorrespondence {
  Eigen::Vector3d p_l = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_w = Eigen::Vector3d::UnitZ();  // unit
  double d_w = 0.0;                                // m
};

struct CorrespondenceStats {
  int edge_queries = 0, edge_accepted = 0;
  int plane_queries = 0, plane_accepted = 0;
  int plane_grazing = 0;  // planes fitted but refused by plane_min_incidence_deg
  // Rejections by reason (index = FitStatus), edges and planes.
  int edge_rejected[kNumFitStatus] = {};
  int plane_rejected[kNumFitStatus] = {};
  std::string summary() const;
};

struct Correspondences {
  std::vector<EdgeCorrespondence> edges;
  std::vector<PlaneCorrespondence> planes;
  CorrespondenceStats stats;
};

// Neighbour sets of earlier searches, reused when a query point has moved so little that they
// provably still hold its k nearest: a search returns the m = 2k nearest at q0 (the farthest at
// d_m); at a query q with |q - q0| = delta every other map point is beyond d_m - delta, so when
// the k-th nearest CANDIDATE of q is closer than that, the candidates' k nearest are q's k
// nearest. Only the candidates' distances to q are computed (the same arithmetic as the k-d
// tree's, sorted; an exact distance tie falls back to a search). The correspondences are the
// same as without the cache, and registration's outer iterations, which move the pose by
// millimetres to centimetres, cost a fraction of the searches. The cache belongs to one map
// state: it is cleared when given another map, or the map changed (LocalMap::revision). Keep
// one per registration or frame (a map destroyed and another built at the same address with
// the same revision count would not be noticed), and one per thread.
class CorrespondenceSearch {
 public:
  // Candidates kept per query, as a multiple of k (2: a gap of d_2k - d_k, typically a map
  // spacing, survives moves of centimetres; the search for 2k costs ~1.3x that for k).
  static constexpr int kCandidateFactor = 2;
  struct Stats {
    int searches = 0;  // k-d tree queries
    int reused = 0;    // queries answered from the cache
    int scatters_reused = 0;  // neighbour scatters taken from the cache (same points as before)
  };
  const Stats& stats() const { return stats_; }

  // Implementation state (used by findCorrespondences): per query, where its candidates were
  // searched; the candidates themselves (nearest first) in one flat array per kind.
  struct Entry {
    Eigen::Vector3d q_w = Eigen::Vector3d::Zero();
    double far_m = 0.0;  // every map point not among the candidates is at least this far from q_w
    int count = 0;       // candidates (0: nothing cached)
  };
  // The k nearest of kind `kind` to q_w into out (nearest first); query `index` of that kind.
  // Counts go to *tally when given (a piece of a parallel pass, added with addStats after it),
  // else to stats(). Distinct queries may be answered on distinct threads at once.
  int kNearest(const LocalMap& map, FeatureKind kind, std::size_t index, const Eigen::Vector3d& q_w, int k,
               MapNeighbor* out, Stats* tally = nullptr);
  void addStats(const Stats& tally);
  // Forgets every entry unless the map and its revision are those of the last call.
  void bind(const LocalMap& map, std::size_t num_edges, std::size_t num_planes, int k);

  // Centroid and covariance eigen-decomposition (eigenvalues ascending, clamped at 0;
  // eigenvectors in columns) of a neighbour set: what a line or plane fit takes from its points
  // alone, before the config's tests.
  struct Scatter {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();
    Eigen::Matrix3d eigenvectors = Eigen::Matrix3d::Identity();
  };
  // The scatter of nb[0..count) (count <= the bound k), the neighbours of query `index` of that
  // kind: the one kept from its last call when they are the same points in the same order (the
  // registration's later outer iterations mostly find the same neighbours), else computed
  // and kept. The same numbers either way. Counts as kNearest.
  const Scatter& scatter(FeatureKind kind, std::size_t index, const MapNeighbor* nb, int count,
                         Stats* tally = nullptr);

 private:
  const LocalMap* map_ = nullptr;
  std::uint64_t revision_ = 0;
  int k_ = 0;
  int m_ = 0;                                // candidates per query
  std::vector<Entry> entries_[2];            // [Edge, Plane]
  std::vector<MapNeighbor> candidates_[2];   // entry i's at [i * m_, (i + 1) * m_)
  std::vector<Eigen::Vector3d> scatter_points_[2];  // query i's last scatter points at [i * k_, (i + 1) * k_)
  std::vector<int> scatter_count_[2];               // how many (0: none)
  std::vector<Scatter> scatters_[2];
  Stats stats_;
};

// Matches the scan features (in L) to the map at the pose guess T_w_l = T_w_b * T_b_l. With a
// search cache (not null), earlier neighbour sets are reused where they are provably unchanged
// (the result is the same). With a pool, pieces of the queries are matched on its threads and
// gathered in query order: the same correspondences and counts, bit for bit.
Correspondences findCorrespondences(const LocalMap& map, const std::vector<Eigen::Vector3d>& edges_l,
                                    const std::vector<Eigen::Vector3d>& planes_l, const Eigen::Isometry3d& T_w_b,
                                    const Eigen::Isometry3d& T_b_l, const CorrespondenceConfig& config,
                                    CorrespondenceSearch* search = nullptr, ThreadPool* pool = nullptr);

// The height part of line correspondences: for each map line (direction u), the plane through
// it whose normal is the unit vector of up_w orthogonal to u (n = (up - (up.u) u) / |...|). Its
// point-to-plane residual is the point's offset from the line in the vertical plane through
// it, without the sideways offset. Lines within 1e-3 rad of up_w have no such plane and are
// dropped (their count is returned in *dropped when given).
std::vector<PlaneCorrespondence> verticalPlanesOfLines(const std::vector<EdgeCorrespondence>& lines,
                                                       const Eigen::Vector3d& up_w, int* dropped = nullptr);

// LidarEdgeFactor / LidarPlaneFactor on pose block `pose_key` with the extrinsic T_b_l fixed,
// noise and robust kernel from the config. Edges first, then planes.
std::vector<std::shared_ptr<Factor>> makeLidarFactors(const Correspondences& correspondences, Key pose_key,
                                        const Eigen::Isometry3d& T_b_l, const CorrespondenceConfig& config);

// The same, with each factor's variance multiplied by a weight read from a symmetric tensor
// W_w (in W, eigenvalues >= 1 expected, not required): w = n^T W n for a plane with normal n,
// w = (tr W - u^T W u) / 2 for an edge with direction u (the mean over the two directions its
// residual measures). Sigma becomes sigma sqrt(w); the robust kernel keeps its scale in metres.
// W = identity gives the factors of the overload above. Throws std::invalid_argument when W is
// not finite or gives a weight <= 0.
std::vector<std::shared_ptr<Factor>> makeLidarFactors(const Correspondences& correspondences, Key pose_key,
                                        const Eigen::Isometry3d& T_b_l, const CorrespondenceConfig& config,
                                        const Eigen::Matrix3d& variance_weight_w);

}  // namespace raillomer::lidar
