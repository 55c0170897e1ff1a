#pragma once
// Settings of the OLIS pipeline (LiDAR-inertial-odometer subsystem of RailLoMer-V, paper Sec.
// III-IV; olis.h). Read from a strict YAML file (config/olis.yaml and its ablations
// olis_no_rail.yaml, olis_no_odom.yaml): every key is required, unknown keys are errors, and
// every error names the file, the line and the full key (raillomer::ConfigError). The front-end
// sections map one to one onto the front ends' config structs (their field names are the keys).
//
// The sensor models (IMU noise densities, odometer noise and mounting, LiDAR extrinsic, gravity)
// come from the data's calibration (io::Calibration of the stream); this file holds the
// estimator's own settings and the factors' extra noise terms, with their units.
#include <map>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/solver_options.h"
#include "raillomer/lidar/degeneracy.h"
#include "raillomer/lidar/deskew.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/local_map.h"
#include "raillomer/lidar/preprocess.h"
#include "raillomer/lidar/registration.h"
#include "raillomer/pipeline/straight_track.h"
#include "raillomer/pipeline/tunnel_detector.h"
#include "raillomer/pipeline/wheel_slip.h"
#include "raillomer/rail/rail_extractor.h"

namespace raillomer::pipeline {

struct OlisInitConfig {
  // s. Span of IMU + odometer data the gravity estimate integrates before the first state
  // (paper: initialization; the brief's 0.5-1 s). Longer averages the odometer noise at the ends.
  double duration_s = 1.0;
  // Odometer speeds at each end of the span are averaged over this window, s (odometer white
  // noise and quantization average down by sqrt(samples)).
  double speed_average_s = 0.1;
  // |speed| below this over the whole span counts as standing still: the gyroscope bias is then
  // the mean gyroscope reading, m/s.
  double stationary_speed_mps = 0.05;
  // Prior sigmas of the first state around the initializer's estimate (1 sigma per axis).
  double position_sigma_m = 0.01;     // W's origin is the first state: a gauge prior
  double yaw_sigma_deg = 0.1;         // yaw is free (W's x axis is set by the first state): gauge
  double tilt_sigma_deg = 0.5;        // roll/pitch from the gravity estimate
  double velocity_sigma_mps = 0.1;    // from the odometer speed (or 0 when assumed static)
  double accel_bias_sigma_mps2 = 0.02;
  double gyro_bias_sigma_radps = 0.001;
  double odom_scale_sigma = 0.05;     // wheel wear: a few percent
  // Velocity sigma when no odometer is used (static / low-dynamics start assumed), m/s.
  double velocity_sigma_no_odometer_mps = 1.0;
};

struct OlisKeyframeConfig {
  double min_translation_m = 1.0;   // a frame becomes a map keyframe after moving this far...
  double min_rotation_deg = 5.0;    // ...or turning this much since the last keyframe
  // While the vehicle stands (the frame's mean odometer speed magnitude below
  // init.stationary_speed_mps), a frame joins the map this long after the last keyframe, at that
  // keyframe's pose when the vehicle has stood since it, s (0 = off, the shipped value: RESULTS).
  // At rest the motion criteria add nothing, and the map would stay one frame of the
  // non-repetitive scan pattern: too sparse to register against when the vehicle sets off.
  double rest_interval_s = 0.0;
  // The travel after which a frame becomes a keyframe in a corridor frame
  // (lidar.along_track_corridor_ratio, judged on the registration's information) and while the
  // local map holds fewer than map.local_map.max_keyframes keyframes, m; 0 = min_translation_m.
  double dense_min_translation_m = 0.0;
  // The keyframe travel for a frame (corridor or not) with `map_keyframes` of `max_keyframes` in
  // the local map.
  double minTranslation(bool corridor, int map_keyframes, int max_keyframes) const {
    return dense_min_translation_m > 0.0 && (corridor || map_keyframes < max_keyframes) ? dense_min_translation_m
                                                                                        : min_translation_m;
  }
};

struct OlisMapConfig {
  lidar::LocalMapConfig local_map;  // features of the last keyframes, for registration
  double output_leaf_m = 0.2;       // voxel side of the output PCD map, m
  // Voxels farther than this from the newest keyframe are flushed to disk (bounded memory on a
  // 25 km run), m.
  double flush_distance_m = 300.0;
  // Every point of a keyframe or one in this many (count) into the output map (cost bound).
  int point_stride = 1;
  // Voxelise the keyframes into the output map on a worker thread (same map, tested).
  bool write_in_background = true;
};

// Scatter-matched weight of the window's edge/plane factors. The registration's information
// treats its hundreds of point residuals as independent; they are not (scan and map share the
// surface, its sampling and the deskew), so it over-claims, by a factor that depends on the
// scene: the accepted corrections from the prediction scatter 2-6x more in variance in open
// country than the information says, and about as it says in towns (benchmarks/RESULTS.md).
// The weight w is a running mean of the squared correction over its claimed variance; the
// frame's factors get sigma sqrt(w) (clamped to [1, max_weight]).
struct OlisLidarWeightConfig {
  // kOff: the configured sigmas. kScalar: one w from the Mahalanobis distance of the position
  // correction, d^2 / 3. kPerAxis: one w per axis of B (along, lateral, vertical) from that
  // axis's squared correction over its marginal variance; a factor's weight is its normal's
  // (an edge's residual plane's) mean over the axes (lidar::makeLidarFactors).
  enum class Mode { kOff, kScalar, kPerAxis };
  Mode mode = Mode::kOff;
  int window_frames = 30;    // the running mean's time constant, accepted frames (count)
  double max_weight = 10.0;  // upper clamp of w (count); the lower one is 1 (never more than claimed)
};

struct OlisLidarConfig {
  // Threads of the LiDAR front end, the pipeline's own included (one ThreadPool, started with
  // the pipeline): the deskew, the feature passes and the correspondence search run in pieces
  // on them, and the rail extraction (rail.extract_in_parallel) beside the features. The result
  // does not depend on it, bit for bit. 1 = everything on the pipeline's thread.
  int threads = 1;
  lidar::PreprocessConfig preprocess;
  lidar::MotionModelConfig deskew;
  lidar::FeatureConfig features;
  lidar::RegistrationConfig registration;  // includes the correspondence settings
  // What the frame's LiDAR puts into the window. kPoints: the edge/plane factors at the
  // registered pose (capped below), tightly coupled; in a degenerate frame the registration
  // prior instead. kRegistrationPrior: always the registration as a pose prior on X(k)
  // (whitened information of the registration, times registration_information_scale, along the
  // non-degenerate directions only): one factor per frame instead of hundreds.
  enum class WindowFactors { kPoints, kRegistrationPrior };
  WindowFactors window_factors = WindowFactors::kPoints;
  // The registration's J^T J treats hundreds of point residuals as independent; they are not
  // (scan and map share the surface and its sampling), so the prior's information is scaled down.
  double registration_information_scale = 0.1;
  // Registration gate: the correction from the IMU/odometer prediction must stay below these
  // (m, deg); over a 0.1 s frame the prediction is good to centimetres.
  double max_correction_m = 0.1;
  double max_correction_deg = 0.5;
  // Re-acquisition of a tight rotation gate: after reacquire_after_frames registrations in a row
  // rejected by the gate (failed ones do not count, and do not reset the run), the rotation gate
  // is reacquire_correction_deg until one is accepted. A tight gate alone locks the LiDAR out
  // once the prediction has drifted past it. 0 = off (the gate is always max_correction_deg).
  int reacquire_after_frames = 0;
  double reacquire_correction_deg = 0.5;
  // The rotation gate of the next frame after `rejected_in_a_row` gated frames (deg).
  double rotationGateDeg(int rejected_in_a_row) const {
    return reacquire_after_frames > 0 && rejected_in_a_row >= reacquire_after_frames ? reacquire_correction_deg
                                                                                      : max_correction_deg;
  }
  // Share of the window's LiDAR information kept about the tilt (rotations about W's horizontal
  // axes), in (0, 1]; 1 = off. With f < 1 the frame's edge/plane factors carry f of their
  // information (variances / f) and a linear prior on X(k) at the registered pose gives the other
  // 1 - f back along translation and yaw, marginalised over the tilt (lidar::marginalRowsW),
  // so the LiDAR claims less about roll and pitch and the IMU carries more of the tilt from frame
  // to frame. Why: a scan's registration turns the tilt by ~0.1 deg from frame to frame (as much
  // as its information claims: `raillomer check-registration`), 25 times what the gyro allows
  // (RESULTS, OLIS). Points mode only.
  double tilt_information_fraction = 1.0;
  // Share of the window's LiDAR information kept about the vertical directions (the height, and
  // the rotations about W's horizontal axes), in [0, 1]; 1 = off (the paper's window). In a frame
  // where it applies (vertical_information_when) the frame's edge/plane factors carry g of their
  // information and a linear prior on X(k) gives the other 1 - g back along the horizontal
  // translation and the yaw, marginalised over the height and the tilt (lidar::marginalRowsW); at
  // g = 0 the prior alone stands for the factors. A registration that enters as a pose prior
  // (degenerate, or window_factors registration_prior) is split the same way, anchored at the
  // registered pose. Any g > 0 is a pull that comes back frame after frame on a direction nothing
  // else holds: 1e-6 still left sim-hq-long a vertical RMSE of 19.0 m. The new state starts at the
  // IMU/odometer prediction's height and tilt, not the registration's: the window's few damped LM
  // steps hardly move a direction this weakly constrained, so it would keep the start. So the
  // height, roll and pitch follow the IMU and the odometer (gravity, and the speed along the
  // body's x axis), and the LiDAR keeps what only it sees: the horizontal position and the heading.
  // Shipped 0 outside tunnels (below). Not together with tilt_information_fraction < 1.
  double vertical_information_fraction = 1.0;
  // When the fraction applies: always, or only while the LiDAR recedes from what it sees (its
  // velocity along its own x axis, the view axis of a Livox-style sensor, below
  // -receding_min_speed_mps). Why: a LiDAR that looks back at the track it has passed makes the
  // estimate climb through the chain of scan-to-map registrations, and on a straight only the
  // accelerometer bias prior holds the tilt against it (sim-hq-long, first 150 s: 3.7 mrad, the x
  // accelerometer bias 2.4 mg off). Run forward, or backward with the LiDAR turned to face the
  // motion, the same twin climbs at 0.1 mrad; and applied always the fraction costs the tunnels
  // their scale (sim-ch-tunnel 0.127 -> 0.466 %), where walls and roof give the LiDAR an unbiased
  // height and tilt (RESULTS, "Experiments of the vertical-information revision").
  // outside_corridors (shipped before outside_tunnels): in every frame whose registration does
  // not find a corridor (lidar::isCorridor of its information at along_track_corridor_ratio,
  // which must be > 0). Why:
  // with the thin edges (features.thin_max_width_m) far more open-country frames pass the gate,
  // and the estimate climbed (sim-ch-long vertical RMSE 4.3 m); withheld there, it does not, while
  // a corridor keeps the walls' height and tilt that always would take from it (sim-ch-tunnel
  // 0.397 % always, 0.105 % outside corridors, with the thin edges and the along-track
  // withholding in both; RESULTS, "Corridors").
  // Along-track withholding in a corridor, a ratio in [0, 1); 0 = off. In a frame whose edge/plane
  // factors hold less than r times as much translation information along the track as across it
  // (lidar::translationInformationShare of the horizontal forward and left axes of their whitened
  // information at the registered pose; tunnel walls: ~0.01 / 0.7, open country's bed: 0.005-0.03 / 0.005-0.07, so only a
  // corridor passes), they are replaced by one linear prior on X(k) with their information
  // marginalised over the along-track position (lidar::marginalRows): the LiDAR keeps the lateral
  // position, the height and the rotation, and the IMU/odometer alone decide along the track.
  // Why: in a tunnel the map, built from viewpoints behind the scan, pulls the scan back
  // (`raillomer check-registration`, along_mu: -0.07 to -0.10 m per frame in sim-ch-tunnel's
  // tunnels), the odometer scale state takes that pull up (mean error -0.27 %), and on the preset
  // seed that is most of the tunnel twin's ATE (RESULTS, "Along-track withholding in a corridor"). Withheld on the
  // along-track share alone (< 0.10), open country lost cross-track accuracy (sim-ch-long 0.159 ->
  // 0.184 %). Alone, at r = 0.1 sim-ch-tunnel's three seeds went 0.127 / 0.071 / 0.052 ->
  // 0.059 / 0.047 / 0.074 %, but sim-ch-long 0.159 -> 0.217 % and sim-hq-short 0.052 -> 0.123 %.
  // Shipped 0.1, with the thin edges, the vertical fraction outside corridors, keyframes 2 m apart
  // (1 m in a corridor) and the straight-track constraint outside corridors (RESULTS, "Corridors").
  // The same ratio judges a corridor on the registration's information for those three
  // (lidar::isCorridor; OlisScanReport::corridor).
  // Points mode only (a degenerate frame's registration prior already drops its weakest
  // directions), and only with the odometer (use_odometer: without it nothing else holds the
  // position along the track, so the ablation olis_no_odom keeps the LiDAR's). Not in the paper.
  double along_track_corridor_ratio = 0.0;
  // outside_tunnels: as outside_corridors, but a corridor frame keeps its height and tilt only
  // inside a tunnel: when corridor frames cover at least tunnel.min_corridor_fraction of the last
  // tunnel.window_m metres (pipeline/tunnel_detector.h). Why: the corridor frames of platforms,
  // cuttings and noise walls come a few seconds at a time, and there the LiDAR's height and tilt
  // come from one wall and the ground at grazing angles. On sim-hq-long the 37 of them at the
  // start's platform pitched the estimate by 0.05 deg for the rest of the run (the accelerometer
  // bias took up the pitch, a pair no track-relative measurement separates): vertical RMSE 6.1 m
  // outside corridors, 0.8 m outside tunnels (RESULTS, "The LiDAR's height and tilt in tunnels only").
  // kOutsideCorridors and kOutsideTunnels: verticalFractionApplies says yes, and OLIS takes it back
  // after the registration when that finds a corridor (a tunnel).
  enum class VerticalWhen { kAlways, kReceding, kOutsideCorridors, kOutsideTunnels };
  VerticalWhen vertical_information_when = VerticalWhen::kAlways;
  TunnelConfig tunnel;  // for outside_tunnels (lidar.tunnel)
  double receding_min_speed_mps = 1.0;
  // Whether the fraction applies to a frame whose LiDAR moves at v_l (m/s, in L) along its axes.
  bool verticalFractionApplies(const Eigen::Vector3d& v_l) const {
    return vertical_information_fraction < 1.0 &&
           (vertical_information_when != VerticalWhen::kReceding || v_l.x() < -receding_min_speed_mps);
  }
  // Grazing fallback, deg; 0 = off, else in (0, registration.correspondence.plane_min_incidence_deg).
  // A registration that fails (too few correspondences) is tried once more with planes admitted
  // down to this incidence; the frame's window factors then use the same setting. Why: in open
  // country most plane features lie on the ground 13-26 m ahead, at 4-8 deg from a sensor 1.7-1.9 m
  // up, and the 8 deg cut that keeps the ground's viewpoint-dependent height out leaves too few
  // matches: on sim-hq-long the registration fails on 35-53 % of the frames even from the true
  // pose (`raillomer check-registration`). A failed frame gives the window nothing, not even yaw.
  double grazing_fallback_incidence_deg = 0.0;
  // Caps of LiDAR factors per frame in the window (count; taken evenly from the accepted ones).
  int max_edge_factors = 60;
  int max_plane_factors = 200;
  // Registration information eigen-directions below degeneracy.min_eigenvalue are degenerate:
  // the pose keeps the IMU/odometer prediction along them (lidar/degeneracy.h).
  lidar::DegeneracyConfig degeneracy;
  OlisLidarWeightConfig consistency_weight;
};

struct OlisRailConfig {
  rail::RailExtractorConfig extractor;  // T_track_l is set per rig (track_mountings, or the simulator)
  // Nominal LiDAR mounting over the track plane (T_track_l) per rig name (io::Calibration::rig_name).
  std::map<std::string, Eigen::Isometry3d> track_mountings;
  // The factor's sigma is the detection's suggested sigma times this (>= 1 accounts for what
  // one frame's fit does not see, count).
  double sigma_scale = 1.0;
  // Robust kernel scale on the whitened residual (Huber, dimensionless).
  double huber_scale = 3.0;
  // Extract the rails as a job on the LiDAR front end's pool (lidar.threads >= 2) while the
  // features are extracted: both read the same deskewed frame, results are identical either way.
  // The feature passes take the pieces the busy worker cannot. With lidar.threads 1, after them.
  bool extract_in_parallel = true;
  // The detected rail heads' inlier points, voxel down-sampled at rail_point_leaf_m (m), matched
  // against a map of the keyframes' rail heads (lidar::LineMapTerm): kLine as point-to-line
  // factors (sideways and height), kVertical as the height over the map's rail line only
  // (lidar::verticalPlanesOfLines), kOff not at all. Only frames whose rails were found
  // contribute. The rails are detected when this is on or use_rail_plane is; the rail-plane
  // factor needs the latter.
  enum class RailPoints { kOff, kVertical, kLine };
  static const char* railPointsName(RailPoints mode);  // the config word: off, vertical, line
  RailPoints rail_points = RailPoints::kOff;
  bool railPointsOn() const { return rail_points != RailPoints::kOff; }
  double rail_point_leaf_m = 0.5;
  // On a recognised straight (straight_track.enabled) the rails' plane is level across the track
  // (a straight is laid without cant): each state whose rails were found gets a CrossLevelFactor
  // (factors/cross_level.h) holding the plane's lateral axis horizontal in W, with the detection's
  // angular sigma times sigma_scale. That gives the LiDAR's roll in W absolutely, which the
  // consecutive-frame rail plane (eq. 15) cannot. The factor goes to the state level_delay_states
  // states back, and only when the straight has lasted since: a straight is recognised late when
  // a curve's transition begins (straight_track.h: up to ~20 m into an 80 m transition on
  // sim-hq-long, where the cant is already a fifth of the full one). Must be below window.states.
  bool level_on_straights = false;
  int level_delay_states = 0;
  // The rail-plane factor (eq. 15) pairs each frame's detection with the one plane_baseline_states
  // states back (the oldest found within that many; 1 = consecutive frames, as in the paper). A
  // longer baseline sees the LiDAR's height over the rails change by what the estimated motion
  // climbs against the track over that span, not over one frame: the same detection noise over
  // N times the signal. The track must stay one plane over the span (its twist in a cant
  // transition is the model error; a canted curve's turn is carried, plane_along_curve below).
  // Must be below window.states (the partner is still in it).
  int plane_baseline_states = 1;
  // The partner's plane carried along the curve to the frame's (factors::carryPlaneAlongCurve):
  // a canted curve is one plane over a frame pair only to dpsi * sin(cant), 2.7 mrad over 15 m
  // of a 450 m curve with 120 mm cant. False: held as one plane, as eq. (15) does.
  bool plane_along_curve = false;
};

struct OlisConfig {
  std::string name;
  std::string source_file;
  bool use_odometer = true;
  bool use_rail_plane = true;
  int window_states = 10;  // N_K of eq. 4: states (one per LiDAR frame) in the window
  SolverOptions solver;
  // IMU densities from the calibration times this (count): vibration of a rail vehicle and
  // sampling effects that the data sheet does not cover.
  double imu_noise_scale = 1.0;
  // Odometer: the forward speed density is the calibration's per-sample sigma / sqrt(rate)
  // times this; the non-holonomic slack densities are set here (m/s/sqrt(Hz)).
  double odom_speed_noise_scale = 1.0;
  double odom_lateral_noise_density = 0.01;
  double odom_vertical_noise_density = 0.01;
  double odom_scale_random_walk = 1e-4;  // 1/sqrt(s), floor for the scale random walk
  // Wheel slip / slide (wheel_slip.h): frames in which the odometer disagrees with the
  // accelerometer get this forward-speed density instead (m/s/sqrt(Hz): large = the forward
  // speed carries almost nothing; the non-holonomic rows keep theirs) and the IMU-propagated
  // velocity for their deskew.
  WheelSlipConfig wheel_slip;
  // Straight-track heading constraint (straight_track.h, factors/heading.h): off unless enabled.
  StraightTrackConfig straight_track;
  // Where the non-holonomic constraints (no lateral, no vertical velocity) apply. A wheelset
  // runs along the track tangent at ITS position, but O is fixed to the car body, which is
  // tangent to the track only at its reference point between the bogies: in a curve of radius
  // R an axle x m from that point moves sideways in the body by v x / R (sim-hq-short: 2 m
  // behind it in the 500 m curve at 17 m/s, 0.07 m/s, 3x the lateral slack), and the window
  // answers by turning less than the gyroscope: the yaw gyro bias absorbs it. true: the
  // constraints (and the forward speed, equal there to 1e-6 relative) are applied at the
  // origin of the rig's track frame (rail.track_mountings / the simulator's vehicle frame,
  // which must be that reference point); false: at the odometer's own origin.
  bool nonholonomic_at_track_origin = true;
  double slip_speed_noise_density = 1.0;
  OlisInitConfig init;
  OlisKeyframeConfig keyframes;
  OlisMapConfig map;
  OlisLidarConfig lidar;
  OlisRailConfig rail;
  // Print a progress line every this many seconds of data (0: none), s.
  double progress_interval_s = 10.0;
};

// Reads and validates an OLIS configuration file (see config/olis.yaml for every key).
OlisConfig loadOlisConfig(const std::string& path);

}  // namespace raillomer::pipeline
