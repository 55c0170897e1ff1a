#pragma once
// The LiDAR front end checked against ground truth, apart from the estimator (simulated
// scenarios only).
//
// Every LiDAR frame of the scenario is deskewed with the true motion, its features are extracted
// with the OLIS settings, and it is registered from its true pose against a local map whose
// keyframes were inserted at their true poses (the OLIS keyframe spacing and map size). The
// prediction, the deskew and the map are then exact, so what is left is the registration's own
// error: the scan pattern's sampling of the surfaces, the point noise and the matching's tests.
// The check reports, per time band, how often the registration succeeds, how far it moves from
// the truth, its signed mean (a bias would tilt or lift a map built from such registrations),
// and whether the information it reports (RegistrationResult::information, which the degeneracy
// test and the window's LiDAR factors rely on) predicts that scatter.
//
// Not covered: the rail-head line term (rail.rail_points), the window (IMU, odometer, rail plane),
// OLIS's second try of a failed registration (lidar.grazing_fallback_incidence_deg: the check
// reports the registration at the configured plane_min_incidence_deg; a copy of the
// configuration with that lowered shows the fallback's) and keyframes while standing
// (keyframes.rest_interval_s): use `raillomer run` for those.
#include <functional>
#include <string>
#include <vector>

#include "raillomer/pipeline/olis_config.h"
#include "raillomer/sim/scenario.h"

namespace raillomer::pipeline {

struct RegistrationCheckOptions {
  double duration_s = 0.0;  // only frames that end within this many seconds; 0 = the whole scenario
  double band_s = 30.0;     // length of a report band, s (> 0)
  // Frames are registered once the map holds this many keyframes (a map of one or two frames has
  // too few neighbours for the plane fits: every frame would fail for want of a map).
  int min_map_keyframes = 5;
};

// Statistics of the frames registered in [t_begin_s, t_end_s) (frame end times). Medians and
// means are NaN where no frame qualifies.
struct RegistrationCheckBand {
  double t_begin_s = 0.0, t_end_s = 0.0;
  int frames = 0;      // frames registered (the map had min_map_keyframes)
  int succeeded = 0;   // RegistrationResult::ok: enough correspondences in every round
  // Per frame at the true pose (all registered frames): plane features, accepted plane and edge
  // correspondences, plane queries rejected because a neighbour was too far or at grazing incidence.
  double median_plane_features = 0.0, median_matched_planes = 0.0, median_matched_edges = 0.0;
  double median_planes_too_far = 0.0, median_planes_grazing = 0.0;
  // Of the succeeded registrations: the error of the estimate against the true pose.
  double median_translation_error_m = 0.0;
  double median_tilt_error_deg = 0.0;  // rotation error about W's horizontal axes
  double median_yaw_error_deg = 0.0;   // |rotation error about W's z|
  // sqrt(C_xx + C_yy) of the rotation block of information^-1 in W: the RMS tilt error the
  // registration's information claims (with the configured edge/plane sigmas; the median of a
  // 2-D Gaussian error's size is 0.83 of its RMS).
  double median_predicted_tilt_sigma_deg = 0.0;
  // Signed means: the rotation error about B's x (roll) and y (pitch) axes, and the W z error.
  double mean_roll_error_deg = 0.0, mean_pitch_error_deg = 0.0, mean_vertical_error_m = 0.0;
  // Signed means: the rotation error about W's z (yaw, counter-clockwise +) and the horizontal
  // position error across the track (the vehicle's left +). Together they show a registration
  // that pivots about a point ahead (yaw and lateral error of one sign).
  double mean_yaw_error_deg = 0.0, mean_lateral_error_m = 0.0;
  // Signed mean of the horizontal position error along the track's forward axis (O's x, + ahead of
  // the truth). A map built from viewpoints behind the scan that pulls the scan back shows here;
  // in the window it is what the odometer scale state takes up.
  double mean_along_error_m = 0.0;
};

struct RegistrationCheckReport {
  std::string scenario;
  int lidar_frames = 0;  // frames read (including those before the map was ready)
  int keyframes = 0;     // inserted into the map
  std::vector<RegistrationCheckBand> bands;
  RegistrationCheckBand total;  // all bands together
};

// Throws std::invalid_argument on bad options, or when config.rail.rail_points is on (its line
// term is not part of this check); ConfigError/std::runtime_error from the simulator as usual.
// `progress`, when set, is called with each frame's end time.
RegistrationCheckReport checkRegistrationAtTruth(const sim::Scenario& scenario, const OlisConfig& config,
                                                 const RegistrationCheckOptions& options = {},
                                                 const std::function<void(double t_s)>& progress = {});

// The report as a table (one row per band and a total row), for the command line.
std::string formatRegistrationCheck(const RegistrationCheckReport& report);

}  // namespace raillomer::pipeline
