#pragma once
// Rail-track plane extraction from one LiDAR frame, paper section IV-B (the measurement of the
// rail-plane factor, eq. 13-15; factors/include/raillomer/factors/rail_plane.h).
//
// Pipeline (all in the NOMINAL track frame T = config.T_track_l * L: x along the track, y left,
// z up, origin on the top-of-rail centreline below the vehicle origin):
//   1. Track bed: points with x in [bed_x_min, bed_x_max], |y| <= bed_half_width and z in
//      [bed_z_min, bed_z_max] (the mounting height and angle put the bed there).
//   2. Bed level per slice of slice_length_m along x: the median z of the bed points (the
//      rail heads are a few percent of the bed points, so the median is the ballast/sleeper top).
//   3. Left / right candidate regions: y in [band_inner, band_outer] and [-band_outer, -band_inner]
//      (the paper assumes the LiDAR centred between the rails). In each slice and region, the
//      points of local maximum height: height above the bed level in [min_rail_height,
//      max_rail_height] and within head_band_m of the region's highest such point. A region of a
//      slice with any point higher than max_rail_height above the bed (a platform face, a wall, a
//      person) is obstructed and gives no candidates.
//   4. Seed area: the first seed_length_m (5 m, paper) of the bed from the nearest slice with
//      candidates (the paper's "5 m ahead of the sensor", counted from where the bed becomes
//      visible: a level-mounted LiDAR sees the bed only from h / tan(vfov / 2) ahead), extended
//      per side until its candidates span min_seed_span_m (a 0.1 s rosette frame covers the bed in
//      patches). One 3-D line per side by RANSAC over the seed candidates, least-squares refined.
//   5. Region growing (paper, 0.07 m = the rail-head width): bed points within grow_distance_m
//      laterally and head_top_band_m vertically of the current line are added step by step of
//      grow_step_m ahead, the line refitted after each step, up to max_line_length_m of rail from
//      the seed start. The vertical band keeps the running surface and drops most returns from
//      the heads' gauge faces (a LiDAR between the rails sees them, 0-5 cm lower; those left pull
//      the fitted lines ~7 mm inward: gauge 1.487 m on average on simulated frames). That length
//      is where a
//      straight line still fits a curved rail to the growing tolerance: the sagitta of a chord c
//      on radius R is c^2 / (8 R) <= 0.07 m for R >= 300 m gives c <= sqrt(8 * 300 * 0.07) = 12.96 m.
//   6. A plane through both rail point sets by RANSAC (each sample takes points from both rails),
//      refined by least squares on the inliers; optionally only the outer half of each head
//      (plane_outward_margin_m). The rails must overlap over min_common_length_m along x.
//   7. Validity: gauge (distance between the lines vs rail_head_distance_m), parallelism, plane
//      tilt and LiDAR height vs the nominal mounting, inliers per rail, fit rms. Any failure gives
//      a status other than kFound and `valid_plane = false`; the plane is then not to be used.
//
// Input points: in L, deskewed or raw. A raw frame's plane is that of the sensor during the frame
// (for a train the rail plane in L barely changes within 0.1 s; the tests quantify it).
//
// Suggested factor noise: the least-squares plane's statistical sigmas (tilt sigma^2 / sum of the
// squared in-plane spreads; offset at the LiDAR = centroid term + tilt times the lever arm of the
// centroid, ~10-15 m ahead, which dominates) combined with model floors. On simulated Horizon
// frames rms(error / sigma) is 0.7-1.0 (tests/frontends/rail/test_rail_sim.cc).
//
// Departures from the paper, and why: (a) validity tests (the paper gives none; without them a
// turnout, a platform or clutter in the candidate regions yields a wrong plane); (b) the seed area
// is extended until it spans min_seed_span_m (a 0.1 s non-repetitive frame leaves gaps of metres
// on the bed); (c) region growing also bounds the height to the line (gauge faces); (d) the lines
// are limited to the chord length above so that straight lines hold in curves. Plane and lines
// are reported in L; the plane is canonical (n.x + d = 0, d >= 0, the normal points from the
// plane to the LiDAR), as the factor wants.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/messages.h"

namespace raillomer::rail {

struct RailExtractorConfig {
  // Nominal LiDAR pose over the track plane, T_track_l (maps L into T): from the rig, T_v_b * T_b_l
  // (V has its origin on the rail-level centreline, x forward, z up). Only its height and angles
  // matter; an error of a few cm / a degree or two is absorbed by the per-slice bed level.
  Eigen::Isometry3d T_track_l = Eigen::Isometry3d::Identity();

  // Track geometry.
  double rail_head_distance_m = 1.5;  // between rail-head centre lines (1435 mm gauge + 65-73 mm head)
  double rail_height_m = 0.176;       // 60 kg/m rail: head top above the foot / sleeper top

  // 1. Track-bed region in T.
  // x is measured in T from T's origin (the vehicle origin for T_v_b * T_b_l, not the LiDAR).
  double bed_x_min_m = 1.0;        // x >= this: close returns have large axial error (paper IV-B)
  double bed_x_max_m = 45.0;       // x <= this: beyond ~35 m ahead a rail head gets < 1 point per metre
  double bed_half_width_m = 1.8;   // |y| <= this: half the ballast top width (3.6 m); rails may
                                   //   shift sideways ahead in a curve, region growing follows them
  double bed_level_half_width_m = 1.3;  // bed level from |y| <= this: the sleepers (2.6 m long),
                                        //   clear of platform faces (>= 1.65 m from the centreline)
  double bed_z_min_m = -0.6;       // rail top - 0.6 m: below the ballast top even at 2 deg pitch error at 15 m
  double bed_z_max_m = 0.6;        // rail top + 0.6 m: the same margin above (obstacles must be seen)
  std::size_t min_bed_points = 200;  // fewer: nothing like a track bed in view

  // 2.-3. Slices, candidate regions, local maxima.
  double slice_length_m = 0.5;     // along x; holds >= 2 rail-head points to ~12 m on a Horizon frame
  std::size_t min_slice_bed_points = 6;  // a slice's median needs a few points; fewer: use neighbours
  double band_inner_m = 0.25;      // candidate regions |y| in [0.25, 1.25]: the rail at 0.75 m may
  double band_outer_m = 1.25;      //   shift +-0.5 m (curve R = 300 m at ~17 m ahead) and stay inside
  double min_rail_height_m = 0.10; // head above the bed level: 0.176 m nominal minus ballast bumps and noise
  double max_rail_height_m = 0.26; // 0.176 m + 0.08 m (noise + ballast 3 cm below sleeper tops)
  double head_band_m = 0.04;       // local maximum: within this of the slice's top (2 x the 2 cm noise)

  // 4.-5. Seed lines and region growing.
  double seed_length_m = 5.0;      // paper: seed area within 5 m
  std::size_t min_seed_candidates = 8;  // per rail in the seed area, for a meaningful RANSAC
  double min_seed_span_m = 3.0;    // seed candidates must span this along x (else the seed area is
                                   //   extended by grow steps): fixes the direction to ~0.01 / 3 rad
  double line_inlier_m = 0.05;     // RANSAC line inlier: head half width 36.5 mm + 1-sigma noise
  double min_sample_separation_m = 1.0;  // two RANSAC points at least this far apart along x
  double max_line_yaw_rad = 0.26;  // 15 deg: a rail runs along the track (turnouts diverge ~5 deg)
  double grow_distance_m = 0.07;   // paper: the rail-head width (lateral distance to the line)
  double head_top_band_m = 0.025;  // height within +-this of the line: the running surface (noise
                                   //   ~1 cm) but not the heads' gauge faces (0-5 cm lower)
  double grow_step_m = 1.0;        // region-growing step along x
  double max_grow_gap_m = 6.0;     // stop growing after this much rail without a point (the 0.1 s
                                   //   rosette leaves gaps of up to ~5 m on the bed; occlusion)
  double max_line_length_m = 12.9; // sqrt(8 R tol), R = 300 m, tol = 0.07 m (see step 5)
  // One-sided trimming of the line and plane fits: points lower than trim_below_sigma sigma below
  // the fit are dropped, sigma from the points above it (the running surface's noise; the gauge
  // faces only add returns below). Bias on pure noise: +0.14 sigma (~1.4 mm) at 1.5.
  // Off by default: on the simulated frames (sim-test-straight / -curve, 54 frames each) it gave
  // no clear gain over the plain fit.
  double trim_below_sigma = 1.5;
  int trim_iterations = 0;
  int ransac_iterations = 120;     // per RANSAC; with >= 50 % inliers P(miss) < 1e-15

  // 6. Plane.
  // Plane points: only those outward of each rail's fitted centre line by >= this (the outer half
  // of the head). A LiDAR between the rails also sees the heads' gauge faces, 0-5 cm below the
  // running surface and inward of the centre line; left in, they bias the plane by up to ~3 cm
  // at the LiDAR in the simulated frames. A large negative value uses all rail points. Off by
  // default: halving the points cost as much accuracy as the faces' bias on the simulated frames.
  // What the faces do to the cross level (the plane's tilt about the track axis) is a constant
  // bias, which the consecutive-frame rail-plane factor does not see but a level reference does
  // (factors/cross_level.h): ~0.1 mrad for the centred LiDAR of sim-hq-*, 2.8 mrad for the LiDAR
  // 1.2 m beside the track of sim-ch-* (carried by the heads' inner halves), 0.3 mrad there with
  // the outer halves (margin 0; test_rail_sim.cc).
  double plane_outward_margin_m = -1.0;
  double min_common_length_m = 3.0;  // both rails must have points over this much common x range:
                                     //   a shorter base leaves the along-track tilt to one rail
  std::size_t min_plane_rail_points = 8;  // per rail among those outer-half points and plane inliers
  double plane_inlier_m = 0.025;   // point-plane: head top noise ~1 cm (z) + rail irregularity

  // 7. Validity tests.
  std::size_t min_rail_inliers = 15;    // per rail, after growing and in the plane fit
  double gauge_tolerance_m = 0.03;      // |line distance - rail_head_distance|: fit noise ~5 mm; the
                                        //   heads' gauge faces pull the lines inward (simulated frames:
                                        //   gauge 1.487 m on average, and 1.460-1.473 m in the frames
                                        //   whose plane was off by 2-3 cm at the LiDAR)
  double max_line_angle_rad = 0.02;     // 1.15 deg between the rail lines (turnout rails diverge >= 3 deg)
  double max_plane_tilt_rad = 0.05;     // 2.9 deg between the plane normal and the nominal one
                                        //   (suspension roll + carbody on cant + grade change)
  double max_height_error_m = 0.10;     // |LiDAR height over the plane - nominal| (bounce, wear)
  double max_plane_rms_m = 0.015;       // point-plane rms of the inliers
  double min_plane_inlier_fraction = 0.8;  // of the two rails' points

  // Suggested noise for the rail-plane factor: statistical fit sigma combined (root sum square)
  // with a model floor for what the fit does not see (rail irregularities ~1-2 mm rms, cross
  // level, twist in transitions, non-deskewed motion).
  double sigma_angle_floor_rad = 0.002;  // 2 mrad: 3 mm cross level over 1.5 m
  double sigma_offset_floor_m = 0.01;    // 1 cm: bounce, wear, vertical irregularity

  std::uint64_t seed = 1;  // RANSAC sampling (reseeded on every call: deterministic)

  // Throws std::invalid_argument "rail.<key>: expected ..., got ..." for an inconsistent value.
  void validate() const;
};

enum class RailStatus {
  kFound = 0,
  kTooFewPoints,   // fewer than min_bed_points in the track-bed region
  kNoLeftRail,     // no line in the left candidate region (missing, occluded, obstructed)
  kNoRightRail,
  kGaugeMismatch,  // the two lines are not rail_head_distance apart (turnout, platform, clutter)
  kNotParallel,
  kPlaneFit,       // too few plane inliers per rail or in total
  kPlaneTilt,      // the plane normal is too far from the nominal mounting
  kPlaneHeight,    // the LiDAR height over the plane is too far from the nominal
  kPlaneRms,       // the rail points are not planar enough
};
const char* railStatusName(RailStatus s);

struct RailLine {
  Eigen::Vector3d point_l = Eigen::Vector3d::Zero();      // centroid of the inliers, in L
  Eigen::Vector3d direction_l = Eigen::Vector3d::UnitX(); // unit, pointing forward (T x > 0)
  std::size_t inliers = 0;
  double rms_m = 0.0;                                     // point-line distance rms
  double x_min_m = 0.0, x_max_m = 0.0;                    // extent of the inliers along T's x
  std::vector<Eigen::Vector3f> points_l;                  // the inlier points, in L
};

struct RailDetection {
  RailStatus status = RailStatus::kTooFewPoints;
  std::string detail;     // the failing figure and its limit, e.g. "gauge 1.012 m, expected 1.5 +- 0.05"
  bool valid_plane = false;  // status == kFound
  // Plane in L: n_l . x + d_l = 0, |n_l| = 1, d_l >= 0 (LiDAR height over the rail plane).
  Eigen::Vector3d n_l = Eigen::Vector3d::UnitZ();
  double d_l = 0.0;
  RailLine left, right;
  std::size_t bed_points = 0;
  std::size_t left_candidates = 0, right_candidates = 0;  // local-maximum points in the seed area
  std::size_t plane_inliers = 0;
  double plane_rms_m = 0.0;
  double gauge_m = 0.0;          // distance between the lines at the seed centre
  double line_angle_rad = 0.0;   // between the two lines
  double tilt_rad = 0.0;         // between n_l and the nominal normal
  double height_error_m = 0.0;   // d_l minus the nominal LiDAR height
  double seed_start_m = 0.0;     // T x where the seed area starts
  double x_from_m = 0.0, x_to_m = 0.0;  // T x range where both rails have points
  // Suggested rail-plane factor noise (1-sigma).
  double sigma_angle_rad = 0.0;
  double sigma_offset_m = 0.0;

  bool found() const { return status == RailStatus::kFound; }
};

class RailExtractor {
 public:
  explicit RailExtractor(const RailExtractorConfig& config);  // validates (std::invalid_argument)

  RailDetection extract(const std::vector<io::LidarPoint>& points_l) const;
  RailDetection extract(const io::LidarFrame& frame) const { return extract(frame.points); }

  const RailExtractorConfig& config() const { return config_; }
  // The nominal plane in L (T's z = 0 plane), canonical.
  void nominalPlane(Eigen::Vector3d* n_l, double* d_l) const;

 private:
  RailExtractorConfig config_;
};

// Plane helpers shared with the tests.
// Canonical form of a plane: unit normal, d >= 0 (flips (n, d) when d < 0).
void canonicalizePlane(Eigen::Vector3d* n, double* d);
// Plane (n_b, d_b) in frame b expressed in frame a (T_a_b maps b into a): n_a = R n_b, d_a = d_b - n_a . t.
void transformPlane(const Eigen::Isometry3d& T_a_b, const Eigen::Vector3d& n_b, double d_b, Eigen::Vector3d* n_a,
                    double* d_a);
// Least-squares plane through points (smallest eigenvector of the scatter), canonical. Needs >= 3
// points not on one line; returns false otherwise.
bool fitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* n, double* d);

}  // namespace raillomer::rail
