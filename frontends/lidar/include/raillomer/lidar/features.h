#pragma once
// Edge and planar feature extraction for non-repetitive (Livox-style) scans (paper IV-B, after
// LOAM [21]: "edge features are selected with high curvature and planar features with low
// curvature"; issue 7).
//
// LOAM computes curvature along each ring of a spinning LiDAR. A Livox Horizon has no rings,
// but its points come in scan order along the rosette: consecutive slots are neighbours on the
// sky, so the scan SEQUENCE plays the ring's role. A Horizon fires several lasers in turn
// (slot k belongs to laser k mod interleaved_lines), so the sequence is taken per laser: the
// slot of a point is recovered from its time (slot = round((t + time_offset_s) * slot_rate_hz))
// when slot_rate_hz > 0, else it is the point's slot in the raw frame (PreprocessedFrame::slot).
// Method kSequence (the default):
//  1. Segments: the sequence is cut wherever two consecutive kept points are not neighbours:
//     a dropped return in between (slot gap), an angular gap between their beams larger than
//     max_neighbour_angle_deg, or a range jump larger than range_jump_ratio (depth edge).
//  2. Occlusion: on a range jump the FAR side's points (min_half_window of them) are shadowed
//     by the near object; their "edge" moves with the viewpoint, so they are never features.
//  3. Grazing beams: a point whose spacing to both neighbours exceeds grazing_spacing_ratio x
//     (range x median beam step), i.e. a surface hit beyond ~acos(1/ratio) incidence, is
//     unreliable (LOAM's "parallel beam" check) and never a feature.
//  4. Roughness (our replacement for LOAM's curvature, and why): the window grows along the
//     sequence until each side spans min_half_span_m (between min_ and max_half_window points);
//     on it we fit ONE plane in the form that is linear for any beam path,
//         1 / r_j = a . d_j          (d_j unit beam direction, a = n / rho for a plane n.x = rho),
//     and take the RMS range residual e_j = r_j - r_j^2 (a . d_j) in metres. LOAM's
//     |sum_j (p_j - p_i)| assumes a straight scan line: on a rosette the beam path itself bends
//     (tightly near the petal tips), which that sum reads as curvature on a flat wall; a plane
//     fit is blind to the path's shape. And with the Horizon's 2 cm range noise on a point
//     spacing of ~3 cm at 10 m, a 5-point curvature is mostly noise; a metric window and a
//     residual in metres compare directly with the noise: planes below plane_max_residual_m,
//     edges (creases: two planes in one window) above edge_min_residual_m.
//     Near-side points at a depth edge (a mast's silhouette) are edges if depth_edges_are_edges.
//     A thin structure (mast, pole, wire: a whole segment at most thin_max_width_m wide, free
//     at both ends) gives its middle point, moved onto the structure's axis, as an edge when
//     thin_max_width_m > 0. Its segment is too short for the window, so without this a mast
//     seen beyond a few metres gives no feature at all.
//  5. Selection with spread: the field of view is cut into region_azimuth_bins x
//     region_elevation_bins cells; in each cell the roughest candidates above
//     edge_min_residual_m become edges (at most max_edges_per_region, none within
//     min_half_window sequence steps of an edge already taken) and the smoothest below
//     plane_max_residual_m become planes (at most max_planes_per_region).
//     Edge candidates must also be the roughness peak of their own window (a crease lifts every
//     window containing it; the peak is the one centred on it).
// Method kSpatial, for streams whose sequence neighbours are not reliable (unknown laser
// interleaving or slot rate, reordered or merged clouds): the k nearest neighbours in space (nanoflann k-d
// tree, within spatial_max_radius_m), PCA of the neighbourhood, roughness = sqrt(lambda_min)
// (RMS distance to the best plane, metres), same thresholds and region caps. It costs a k-d
// tree per frame (2-3x the sequence method's time), cannot tell occluded silhouettes, and
// localizes creases to its patch radius (up to spatial_max_radius_m on sparse far surfaces)
// instead of the sequence window's ~min_half_span_m; sequence neighbours are exact and free on a
// Livox stream (checked on the simulator's frames: 0.08 deg median step per laser), which is why
// kSequence is the default.
// Both outputs are then voxel down-sampled (edge_leaf_m, plane_leaf_m).
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/lidar/preprocess.h"

namespace raillomer {
class ThreadPool;  // raillomer/graph/thread_pool.h
}

namespace raillomer::lidar {

enum class FeatureMethod { kSequence, kSpatial };

struct FeatureConfig {
  FeatureMethod method = FeatureMethod::kSequence;

  // --- kSequence ---
  // Window: each side grows until it spans min_half_span_m, within [min_half_window,
  // max_half_window] points; a point whose window cannot reach the span is not classified.
  // 0.3 m: a 90 deg crease then lifts the residual to ~3x the 2 cm range noise.
  double min_half_span_m = 0.3;
  int min_half_window = 3;
  int max_half_window = 15;
  // Scan sequence: lasers fired in turn (Livox Horizon and the simulator: 6), and the slot rate
  // used to recover a point's slot from its time (0 = use PreprocessedFrame::slot; drivers and
  // the simulator drop missed slots, so the time is the reliable slot index). 240000 /s: Horizon.
  int interleaved_lines = 6;
  double slot_rate_hz = 240000.0;
  // Largest slot gap (in slots of one laser) between consecutive kept points that still counts
  // as neighbours (1 = adjacent slots only: a dropped return breaks the segment).
  int max_slot_gap = 1;
  // deg. Largest angle between consecutive beams that still counts as neighbours; the Horizon's
  // step between consecutive slots is a fraction of a degree, a jump across the rosette is
  // degrees.
  double max_neighbour_angle_deg = 1.0;
  // Relative range change between consecutive points that cuts a segment (depth edge):
  // |r_a - r_b| > ratio * min(r_a, r_b). 0.1: a 1 m step at 10 m; smooth surfaces change range by
  // far less per step.
  double range_jump_ratio = 0.1;
  // Spacing / (range x median beam step) above which the beam grazes the surface (incidence
  // beyond acos(1/5) = 78 deg): too elongated a footprint, range too uncertain.
  double grazing_spacing_ratio = 5.0;
  // Near side of a depth edge (silhouette of a mast, pole, platform edge) counts as an edge.
  bool depth_edges_are_edges = true;
  // m. Thin structures (masts, poles, wires): a whole segment whose end points are at most this
  // far apart, free at both ends (a missed return or a farther surface beyond each), gives its
  // middle point as an edge, whatever depth_edges_are_edges says, moved along its beam by half
  // the crossing's width onto the structure's axis. The axis is the same line from every
  // viewpoint, where the surface point the beam hits turns with the viewpoint (a 0.3 m mast's
  // front face from far, its side face from near: a bias of up to 0.15 m that pulled the
  // registration; benchmarks/RESULTS.md) and a wide object's silhouette slides over it.
  // 0 = off; kSequence only. 0.5 m: a 0.3 m catenary mast seen across its diagonal (0.42 m), not a
  // sign or a wall.
  double thin_max_width_m = 0.0;

  // --- both methods: roughness thresholds (m, RMS residual of one plane) ---
  // Edges above 0.06 m = 3 sigma of the Horizon's 2 cm range noise (the RMS of pure noise over
  // >= 7 points stays below that with probability > 0.999); planes below 0.03 m = 1.5 sigma
  // (keeps most of a noisy wall, rejects bends).
  double edge_min_residual_m = 0.06;
  double plane_max_residual_m = 0.03;

  // --- kSpatial ---
  int spatial_neighbours = 20;        // k of the k-NN (>= 5 for a stable 3x3 covariance)
  double spatial_max_radius_m = 1.0;  // m, neighbourhoods wider than this are too sparse

  // --- selection and down-sampling ---
  int region_azimuth_bins = 8;   // cells across the horizontal FoV (81.7 deg: ~10 deg each)
  int region_elevation_bins = 3; // cells across the vertical FoV (25.1 deg: ~8 deg each)
  int max_edges_per_region = 40;
  int max_planes_per_region = 400;
  double edge_leaf_m = 0.2;   // m, edges are sparse and thin: a fine grid keeps their lines
  double plane_leaf_m = 0.4;  // m, planes are many: a coarser grid caps the cost of matching

  void validate(const std::string& source = "<lidar features config>",
                const std::string& key_prefix = "lidar.features") const;
};

struct FeatureStats {
  std::size_t input = 0;
  std::size_t segments = 0;        // kSequence: continuous runs of the scan sequence
  std::size_t occluded = 0;        // far side of a depth edge
  std::size_t grazing = 0;         // beam nearly parallel to the surface
  std::size_t no_neighbourhood = 0;  // too close to a segment end / too sparse for k-NN
  std::size_t thin = 0;            // kSequence: thin-structure segments (thin_max_width_m)
  std::size_t edge_candidates = 0;  // above the edge threshold and a local roughness peak
  std::size_t plane_candidates = 0;
  std::size_t edges_selected = 0;  // before voxel down-sampling
  std::size_t planes_selected = 0;
};

// Feature points of one (deskewed) frame, in L, float.
struct FeatureSet {
  std::vector<Eigen::Vector3f> edges_l;
  std::vector<Eigen::Vector3f> planes_l;
  FeatureStats stats;
};

// Roughness per point (kSequence definition, m; < 0 where it is undefined: occluded, grazing,
// or too near a segment end; FLT_MAX on the near side of a depth edge when those are edges). Exposed for tests and diagnostics.
std::vector<float> sequenceRoughness(const PreprocessedFrame& frame, const FeatureConfig& config,
                                     FeatureStats* stats = nullptr);

FeatureSet extractFeatures(const PreprocessedFrame& frame, const FeatureConfig& config);

// Scratch buffers of extractFeatures, kept by the caller between frames: a frame then costs no
// allocation beyond its output (the buffers of one 24 k-slot frame are ~1-2 MB, whose fresh
// pages cost ~0.5 ms per sim-test-straight frame: 2.9 -> 2.4 ms CPU). Not shared: one
// workspace per calling thread.
class FeatureWorkspace {
 public:
  FeatureWorkspace();
  ~FeatureWorkspace();
  FeatureWorkspace(FeatureWorkspace&&) noexcept;
  FeatureWorkspace& operator=(FeatureWorkspace&&) noexcept;
  FeatureWorkspace(const FeatureWorkspace&) = delete;
  FeatureWorkspace& operator=(const FeatureWorkspace&) = delete;

  struct Buffers;  // defined in features.cc
  Buffers& buffers() { return *buffers_; }

 private:
  std::unique_ptr<Buffers> buffers_;
};

// The same result as extractFeatures(frame, config), bit for bit, with the scratch buffers of
// `workspace` (not null), and the per-point passes (scores, window fits, edge peaks, FoV cells,
// the per-cell sorts) on the threads of `pool` when it is given: every point's score is computed
// on its own, so the result does not depend on the pool.
FeatureSet extractFeatures(const PreprocessedFrame& frame, const FeatureConfig& config, FeatureWorkspace* workspace,
                           ThreadPool* pool = nullptr);

}  // namespace raillomer::lidar
