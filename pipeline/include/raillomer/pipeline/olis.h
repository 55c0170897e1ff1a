#pragma once
// OLIS: the LiDAR-inertial-odometer subsystem of RailLoMer-V (paper Sec. III-IV; issue 7), a
// streaming sliding-window estimator. Feed it the time-ordered messages of a SensorStream
// (dataset reader or simulator) with process(); call finish() at the end.
//
// States. One state per LiDAR frame at the frame's END time t1 = frame.t + duration (the time
// the deskewed points are expressed at): X(k) = T_w_b, V(k) = v_w, B(k) = [b_a, b_g] and, with
// the odometer, C(k) = the odometer scale c (paper eq. 1, 6). The window holds
// config.window_states states (eq. 4, N_K); when full, the oldest is marginalized (Schur
// complement, graph/marginalization.h) into a prior on the rest. Departure from the paper: every
// frame is a window state (the paper's window is over keyframes); keyframes here select what
// enters the LiDAR local map and the output map. With 0.1 s frames the window spans
// window_states / 10 s, and every frame's IMU/odometer interval stays short (0.1 s), which keeps
// the first-order bias correction of the preintegration exact to far below the noise.
//
// Per frame (time of each stage in OlisFrameTiming):
//  1. preprocessing: IMU (+ odometer speeds, linearly interpolated to the IMU times) are
//     preintegrated from the previous state to t1, splitting the IMU samples at t1 by linear
//     interpolation (factors::PreintegratedImuOdom, eq. 5-9). The new state is predicted from
//     the previous estimate. The frame is cleaned (lidar::preprocess) and deskewed to t1 with
//     the 6-DoF motion over the frame from the gyroscope and the odometer speed (lidar::deskew;
//     without odometer: the IMU-propagated velocity).
//  2. features: edge and plane features (lidar::extractFeatures; voxel down-sampled inside).
//  3. matching: scan-to-map registration from the prediction (lidar::registerScanToMap, pose
//     only), gated (a correction from the prediction beyond lidar.max_correction_m / _deg is
//     rejected: no LiDAR information that frame). Degeneracy: the registration information's eigen-directions with eigenvalue below
//     config.lidar.degeneracy_min_eigenvalue keep the IMU/odometer prediction (the registered
//     correction is projected out of them: the "lean on the odometer" of the paper's tunnel
//     discussion). Then the correspondences at that pose become LidarEdgeFactor /
//     LidarPlaneFactor on X(k) (map points fixed; capped in number, taken evenly).
//  4. rail: the rail-track plane of this frame (rail::RailExtractor) and of the previous frame,
//     when both are found, give a RailPlaneFactor(X(k-1), X(k)) (eq. 13-15) with the detections'
//     suggested sigmas combined and scaled (config.rail.sigma_scale), Huber-robust.
//  5. optimization: the window (Ceres, config.solver: few iterations, a time cap).
//  6. marginalization of the oldest state when the window is full; its estimate then is final.
// Keyframes: when the optimized pose moved > keyframes.min_translation_m (dense_min_translation_m
// in a corridor frame and while the local map fills: OlisKeyframeConfig::minTranslation) or turned
// > keyframes.min_rotation_deg since the last keyframe, the frame's features enter the local map
// (in W at the optimized pose; while standing, every keyframes.rest_interval_s at the last
// keyframe's pose); the local map keeps the last map.local_map.max_keyframes
// keyframes (bounded). The keyframe's deskewed points enter the output voxel map when the
// keyframe leaves the window (at its final estimate); see olis_map.h for the memory bound.
//
// Initialization (olis_initializer.h): the first state is at the end of the first LiDAR frame
// that has init.duration_s of IMU (and odometer) data before it; earlier frames are skipped
// (counted). Roll/pitch and velocity come from the odometer-aided gravity estimate; yaw and
// position are 0 (W is the first state's level frame). Priors from config.init.
//
// Streams: IMU and odometer samples must come in non-decreasing time; a LiDAR frame is buffered
// until the IMU (and odometer) data reach its end. GNSS fixes and camera images are ignored
// (OLIS uses neither), and counted.
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/calibration.h"
#include "raillomer/io/messages.h"
#include "raillomer/io/tum.h"
#include "raillomer/pipeline/olis_config.h"
#include "raillomer/pipeline/olis_initializer.h"

namespace raillomer::pipeline {

// What OLIS needs of the rig: the stream's calibration, and the nominal LiDAR pose over the
// track plane for the rail extractor (T_track_l = T_v_b T_b_l; from the scenario in simulation,
// from config.rail.track_mountings[calibration.rig_name] for a dataset).
struct OlisRig {
  io::Calibration calibration;
  std::optional<Eigen::Isometry3d> T_track_l;
};

// Picks T_track_l for a rig name from the config table; nullopt when it is not listed.
std::optional<Eigen::Isometry3d> trackMountingFor(const OlisConfig& config, const std::string& rig_name);

// Wall-clock milliseconds of one frame, per stage (see the list above).
struct OlisFrameTiming {
  double t = 0.0;  // frame end time, s
  double preprocessing_ms = 0.0;  // preintegration, prediction, preprocess, deskew
  double features_ms = 0.0;
  double matching_ms = 0.0;       // registration + correspondences/factors
  double rail_ms = 0.0;
  double optimization_ms = 0.0;
  double marginalization_ms = 0.0;
  // Wall time of the whole frame. With rail.extract_in_parallel the rail extraction runs on a
  // second thread beside the feature extraction, so the stages overlap and their sum exceeds this.
  double wall_ms = 0.0;
  double total_ms() const { return wall_ms; }
  double stage_sum_ms() const {
    return preprocessing_ms + features_ms + matching_ms + rail_ms + optimization_ms + marginalization_ms;
  }
};

// What the LiDAR gave one frame (one per state after the first): the registration's outcome,
// its correspondences, the correction it asked of the IMU/odometer prediction and the degeneracy
// eigenvalues of its information (lidar/degeneracy.h), and whether the rails were found.
struct OlisScanReport {
  enum class Registration { kNoMap, kFailed, kRejected, kOk };
  double t = 0.0;                 // frame end time, s
  Registration registration = Registration::kNoMap;
  int edge_features = 0, plane_features = 0;    // of the scan
  int matched_edges = 0, matched_planes = 0;    // correspondences in the registration's last round
  int matched_rail_points = 0;                   // rail-head points matched to the rail map (rail.rail_points)
  bool grazing_fallback = false;  // registered a second time at lidar.grazing_fallback_incidence_deg
  // Plane features of that round refused because their 5 map neighbours were not all within
  // max_neighbor_distance_m (the map does not cover them), or because the fitted plane is seen
  // at grazing incidence (plane_min_incidence_deg).
  int planes_too_far = 0, planes_grazing = 0;
  double correction_m = 0.0, correction_deg = 0.0;  // registration minus prediction (ok/rejected)
  Eigen::Vector3d correction_b = Eigen::Vector3d::Zero();  // the translation part in B (x along the car)
  // Standard deviation of the registered position in B that its information claims,
  // sqrt(diag(R^T [H^-1]_pp R)) (kOk with a positive-definite H; 0 otherwise). Set against
  // correction_b it shows how well the information describes the registration's actual scatter
  // (the window's edge/plane factors carry about this information; a degenerate frame's
  // registration prior carries H times lidar.registration_information_scale).
  Eigen::Vector3d sigma_b = Eigen::Vector3d::Zero();
  // nu_i = lambda_i / trace(H_tt) of the registration information, ascending (kOk only), and
  // how many of them fell below the degeneracy thresholds.
  Eigen::Matrix<double, 6, 1> relative_eigenvalues = Eigen::Matrix<double, 6, 1>::Zero();
  int degenerate_directions = 0;
  bool rail_found = false;
  bool on_straight = false;  // the state got the straight-track HeadingFactor
  // The frame's LiDAR said nothing about the position along the track: its factors' translation
  // information along it was below lidar.along_track_corridor_ratio times that across it.
  bool along_withheld = false;
  // The accepted registration's own information was a corridor's (along-track translation
  // information below lidar.along_track_corridor_ratio times that across; false while the ratio
  // is 0): with vertical_information_when outside_corridors the frame keeps the LiDAR's height
  // and tilt, and keyframes.dense_min_translation_m spaces its keyframes.
  bool corridor = false;
  // A corridor frame inside a tunnel (pipeline/tunnel_detector.h), judged only with
  // vertical_information_when outside_tunnels: the frame keeps the LiDAR's height and tilt.
  bool tunnel = false;
  // The window took this frame's height and tilt from the IMU and odometer
  // (lidar.vertical_information_fraction and _when).
  bool vertical_withheld = false;
  // The variance weight per axis of B in force after this frame: what its edge/plane factors
  // got, when it used them (lidar.consistency_weight; 1 when it is off or before the first
  // accepted frame). In kScalar mode the three are equal.
  Eigen::Vector3d lidar_weight_b = Eigen::Vector3d::Ones();
};
const char* registrationName(OlisScanReport::Registration r);

struct OlisStateEstimate {
  double t = 0.0;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  double odom_scale = 1.0;
  bool keyframe = false;
};

struct OlisStats {
  std::size_t imu_samples = 0, odometer_samples = 0, lidar_frames = 0, ignored_messages = 0;
  std::size_t frames_before_init = 0;  // LiDAR frames skipped while the initializer waited for data
  std::size_t states = 0, keyframes = 0;
  std::size_t registration_ok = 0, registration_failed = 0;
  std::size_t registration_rejected = 0;  // correction from the prediction beyond the gate
  // Accepted beyond max_correction_deg by the widened gate of a re-acquisition (lidar.reacquire_*).
  std::size_t registration_reacquired = 0;
  // Registrations that failed at plane_min_incidence_deg and were tried again at
  // lidar.grazing_fallback_incidence_deg (whatever the second try gave).
  std::size_t registration_grazing_fallback = 0;
  // Accepted registrations whose height and tilt the window took from the IMU and odometer
  // (lidar.vertical_information_fraction and _when).
  std::size_t vertical_withheld_frames = 0;
  // Frames whose LiDAR factors were marginalised over the along-track position
  // (lidar.along_track_corridor_ratio).
  std::size_t along_withheld_frames = 0;
  std::size_t corridor_frames = 0;  // accepted registrations found a corridor (OlisScanReport::corridor)
  std::size_t tunnel_frames = 0;    // ... inside a tunnel (OlisScanReport::tunnel; outside_tunnels only)
  std::size_t degenerate_frames = 0;   // frames with at least one degenerate direction
  std::size_t rail_found = 0, rail_factors = 0;
  std::size_t rail_edge_points = 0;    // rail-head points kept for matching (rail.rail_points)
  std::size_t rail_edge_factors = 0;   // of them, point-to-line factors added to the window
  std::size_t lidar_factors = 0;       // edge + plane factors added to the window
  std::size_t failed_solves = 0;
  std::size_t slip_frames = 0;    // frames whose odometer speed was flagged (wheel_slip.h)
  std::size_t slip_episodes = 0;  // slip / slide episodes detected
  // Straight-track heading constraint (straight_track.h): straights recognised, states given a
  // HeadingFactor, and how the straights ended (span test, short change test, bias guard).
  std::size_t straights = 0, heading_factors = 0;
  std::size_t straight_exits_span = 0, straight_exits_short = 0, straight_exits_bias = 0;
  std::size_t level_factors = 0;  // cross-level factors on straights (rail.level_on_straights)
  std::size_t input_points = 0, preprocessed_points = 0, edge_features = 0, plane_features = 0;
  // LiDAR point-slot rate the feature extraction uses: the calibration's lidar.slot_rate_hz when
  // it states one, else the configuration's lidar.features.slot_rate_hz.
  double lidar_slot_rate_hz = 0.0;
  bool slot_rate_from_calibration = false;
  std::optional<GravityInitResult> init;
  std::vector<OlisFrameTiming> timing;  // one per processed frame
  std::vector<OlisScanReport> scans;    // one per frame after the first state
};

class Olis {
 public:
  // Throws ConfigError / std::invalid_argument for an unusable configuration or rig (e.g. the
  // rail plane on without a track mounting).
  Olis(const OlisConfig& config, const OlisRig& rig);
  ~Olis();
  Olis(const Olis&) = delete;
  Olis& operator=(const Olis&) = delete;

  // One message of the stream. Throws std::runtime_error naming the time for out-of-order
  // samples or a LiDAR frame the IMU/odometer data cannot cover.
  void process(const io::SensorMessage& message);
  // Flushes: frames still waiting for data are dropped (counted), the window's states become
  // final, the remaining keyframes enter the output map.
  void finish();

  bool initialized() const;
  // Final estimate of every state (marginalization order = time order), as T_w_b.
  const std::vector<OlisStateEstimate>& states() const;
  std::vector<io::StampedPose> trajectory() const;
  // The newest state right after its own optimization (what a real-time user sees).
  std::vector<io::StampedPose> onlineTrajectory() const;
  const OlisStats& stats() const;

  // Output map: writes the voxelised keyframe points (after finish()) as a binary PCD with
  // fields x y z intensity (W). Returns the number of points written.
  std::size_t writeMap(const std::string& path);
  std::size_t mapVoxelsInMemory() const;

  // Optional: a line of text after every progress_interval_s of data (progress on long runs).
  void setProgressSink(std::function<void(const std::string&)> sink);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace raillomer::pipeline
