// Strict reader of the OLIS configuration (olis_config.h). Every key is required; unknown keys
// are errors; the front-end sections are validated by the front ends' own validate() where they
// have one, and those errors are re-thrown with this file's name and the section's line.
#include <stdexcept>
#include <string>

#include "raillomer/pipeline/olis_config.h"
#include "yaml_access.h"

namespace raillomer::pipeline {
namespace {

using yaml::YamlSection;

void readPreprocess(YamlSection s, lidar::PreprocessConfig* c) {
  c->min_range_m = s.positive("min_range_m", "m");
  c->max_range_m = s.positive("max_range_m", "m");
  c->intensity_filter = s.boolean("intensity_filter");
  c->min_intensity = static_cast<float>(s.number("min_intensity", "a number in [0, 255]", 0.0, false, 255.0));
  c->max_intensity = static_cast<float>(s.number("max_intensity", "a number in [0, 255]", 0.0, false, 255.0));
  s.finish();
  c->validate(s.file(), s.path());
}

void readDeskew(YamlSection s, lidar::MotionModelConfig* c) {
  c->max_extrapolation_s = s.nonNegative("max_extrapolation_s", "s");
  c->rotation_only = s.boolean("rotation_only");
  s.finish();
  c->validate(s.file(), s.path());
}

void readFeatures(YamlSection s, lidar::FeatureConfig* c) {
  const std::string m = s.string("method", {"sequence", "spatial"});
  c->method = m == "sequence" ? lidar::FeatureMethod::kSequence : lidar::FeatureMethod::kSpatial;
  c->min_half_span_m = s.positive("min_half_span_m", "m");
  c->min_half_window = s.integer("min_half_window", "an integer >= 1", 1);
  c->max_half_window = s.integer("max_half_window", "an integer >= 1", 1);
  c->interleaved_lines = s.integer("interleaved_lines", "an integer >= 1", 1);
  c->slot_rate_hz = s.nonNegative("slot_rate_hz", "Hz; 0 = use the raw frame slot");
  c->max_slot_gap = s.integer("max_slot_gap", "an integer >= 1", 1);
  c->max_neighbour_angle_deg = s.positive("max_neighbour_angle_deg", "deg");
  c->range_jump_ratio = s.positive("range_jump_ratio", "ratio");
  c->grazing_spacing_ratio = s.positive("grazing_spacing_ratio", "ratio");
  c->depth_edges_are_edges = s.boolean("depth_edges_are_edges");
  c->thin_max_width_m = s.nonNegative("thin_max_width_m", "m; 0 = off");
  c->edge_min_residual_m = s.positive("edge_min_residual_m", "m");
  c->plane_max_residual_m = s.positive("plane_max_residual_m", "m");
  c->spatial_neighbours = s.integer("spatial_neighbours", "an integer >= 5", 5);
  c->spatial_max_radius_m = s.positive("spatial_max_radius_m", "m");
  c->region_azimuth_bins = s.integer("region_azimuth_bins", "an integer >= 1", 1);
  c->region_elevation_bins = s.integer("region_elevation_bins", "an integer >= 1", 1);
  c->max_edges_per_region = s.integer("max_edges_per_region", "an integer >= 0", 0);
  c->max_planes_per_region = s.integer("max_planes_per_region", "an integer >= 0", 0);
  c->edge_leaf_m = s.positive("edge_leaf_m", "m");
  c->plane_leaf_m = s.positive("plane_leaf_m", "m");
  s.finish();
  c->validate(s.file(), s.path());
}

void readCorrespondence(YamlSection s, lidar::CorrespondenceConfig* c) {
  c->num_neighbors = s.integer("num_neighbors", "an integer in [3, 64]", 3, lidar::LocalMap::kMaxNeighbors);
  c->max_neighbor_distance_m = s.positive("max_neighbor_distance_m", "m");
  c->edge_min_eigen_ratio = s.number("edge_min_eigen_ratio", "a number >= 1", 1.0);
  c->edge_max_point_line_distance_m = s.positive("edge_max_point_line_distance_m", "m");
  c->edge_max_rms_distance_m = s.positive("edge_max_rms_distance_m", "m");
  c->edge_point_spacing_m = s.positive("edge_point_spacing_m", "m");
  c->plane_max_point_distance_m = s.positive("plane_max_point_distance_m", "m");
  c->plane_min_eigen_ratio = s.number("plane_min_eigen_ratio", "a number >= 1", 1.0);
  c->plane_max_rms_distance_m = s.positive("plane_max_rms_distance_m", "m");
  c->plane_min_width_m = s.nonNegative("plane_min_width_m", "m");
  c->plane_min_incidence_deg = s.nonNegative("plane_min_incidence_deg", "deg; 0 = off");
  c->edge_sigma_m = s.positive("edge_sigma_m", "m");
  c->plane_sigma_m = s.positive("plane_sigma_m", "m");
  c->robust_kernel = s.string("robust_kernel", {"huber", "cauchy", "none"});
  c->robust_scale_m = s.positive("robust_scale_m", "m");
  s.finish();
}

void readRegistration(YamlSection s, lidar::RegistrationConfig* c) {
  readCorrespondence(s.section("correspondence"), &c->correspondence);
  c->max_outer_iterations = s.integer("max_outer_iterations", "an integer >= 1", 1);
  c->solver_iterations = s.integer("solver_iterations", "an integer >= 1", 1);
  c->converged_translation_m = s.positive("converged_translation_m", "m");
  c->converged_rotation_rad = s.positive("converged_rotation_rad", "rad");
  c->min_correspondences = s.integer("min_correspondences", "an integer >= 6", 6);
  c->threads = s.integer("threads", "an integer >= 1", 1);
  c->solver = s.string("solver", {"dense_lm", "ceres"});
  s.finish();
}

void readLocalMap(YamlSection s, lidar::LocalMapConfig* c) {
  c->max_keyframes = s.integer("max_keyframes", "an integer >= 1", 1);
  const YAML::Node n = s.child("index");
  if (!n.IsScalar() || !lidar::parseLocalMapIndex(n.as<std::string>(), &c->index))
    throw ConfigError(s.file(), yaml::lineOf(n), s.keyPath("index"),
                      "one of rebuilt_tree, per_keyframe_trees, dynamic_tree", yaml::describe(n));
  c->leaf_max_size = s.integer("leaf_max_size", "an integer >= 1", 1);
  s.finish();
}

void readRailExtractor(YamlSection s, rail::RailExtractorConfig* c) {
  c->rail_head_distance_m = s.positive("rail_head_distance_m", "m");
  c->rail_height_m = s.positive("rail_height_m", "m");
  c->bed_x_min_m = s.nonNegative("bed_x_min_m", "m");
  c->bed_x_max_m = s.positive("bed_x_max_m", "m");
  c->bed_half_width_m = s.positive("bed_half_width_m", "m");
  c->bed_level_half_width_m = s.positive("bed_level_half_width_m", "m");
  c->bed_z_min_m = s.number("bed_z_min_m", "a finite number (m)");
  c->bed_z_max_m = s.number("bed_z_max_m", "a finite number (m)");
  c->min_bed_points = static_cast<std::size_t>(s.integer("min_bed_points", "an integer >= 1", 1));
  c->slice_length_m = s.positive("slice_length_m", "m");
  c->min_slice_bed_points = static_cast<std::size_t>(s.integer("min_slice_bed_points", "an integer >= 1", 1));
  c->band_inner_m = s.nonNegative("band_inner_m", "m");
  c->band_outer_m = s.positive("band_outer_m", "m");
  c->min_rail_height_m = s.nonNegative("min_rail_height_m", "m");
  c->max_rail_height_m = s.positive("max_rail_height_m", "m");
  c->head_band_m = s.positive("head_band_m", "m");
  c->seed_length_m = s.positive("seed_length_m", "m");
  c->min_seed_candidates = static_cast<std::size_t>(s.integer("min_seed_candidates", "an integer >= 2", 2));
  c->min_seed_span_m = s.positive("min_seed_span_m", "m");
  c->line_inlier_m = s.positive("line_inlier_m", "m");
  c->min_sample_separation_m = s.positive("min_sample_separation_m", "m");
  c->max_line_yaw_rad = s.positive("max_line_yaw_rad", "rad");
  c->grow_distance_m = s.positive("grow_distance_m", "m");
  c->head_top_band_m = s.positive("head_top_band_m", "m");
  c->grow_step_m = s.positive("grow_step_m", "m");
  c->max_grow_gap_m = s.positive("max_grow_gap_m", "m");
  c->max_line_length_m = s.positive("max_line_length_m", "m");
  c->trim_below_sigma = s.positive("trim_below_sigma", "sigma");
  c->trim_iterations = s.integer("trim_iterations", "an integer >= 0", 0);
  c->ransac_iterations = s.integer("ransac_iterations", "an integer >= 1", 1);
  c->plane_outward_margin_m = s.number("plane_outward_margin_m", "a finite number (m)");
  c->min_common_length_m = s.nonNegative("min_common_length_m", "m");
  c->min_plane_rail_points = static_cast<std::size_t>(s.integer("min_plane_rail_points", "an integer >= 1", 1));
  c->plane_inlier_m = s.positive("plane_inlier_m", "m");
  c->min_rail_inliers = static_cast<std::size_t>(s.integer("min_rail_inliers", "an integer >= 3", 3));
  c->gauge_tolerance_m = s.positive("gauge_tolerance_m", "m");
  c->max_line_angle_rad = s.positive("max_line_angle_rad", "rad");
  c->max_plane_tilt_rad = s.positive("max_plane_tilt_rad", "rad");
  c->max_height_error_m = s.positive("max_height_error_m", "m");
  c->max_plane_rms_m = s.positive("max_plane_rms_m", "m");
  c->min_plane_inlier_fraction = s.number("min_plane_inlier_fraction", "a number in (0, 1]", 0.0, true, 1.0);
  c->sigma_angle_floor_rad = s.positive("sigma_angle_floor_rad", "rad");
  c->sigma_offset_floor_m = s.positive("sigma_offset_floor_m", "m");
  c->seed = static_cast<std::uint64_t>(s.integer("seed", "an integer >= 0", 0));
  s.finish();
  try {
    // T_track_l is the rig's (set when OLIS starts, and validated again there): check the
    // rest with a nominal mounting 1.5 m over the rails.
    rail::RailExtractorConfig probe = *c;
    probe.T_track_l = Eigen::Isometry3d::Identity();
    probe.T_track_l.translation().z() = 1.5;
    probe.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(s.file(), s.line(), s.path(), "a consistent rail extractor configuration", e.what());
  }
}

void readSolver(YamlSection s, SolverOptions* o) {
  const YAML::Node ls = s.child("linear_solver");
  if (!ls.IsScalar() || !parseLinearSolver(ls.as<std::string>(), &o->linear_solver))
    throw ConfigError(s.file(), yaml::lineOf(ls), s.keyPath("linear_solver"),
                      "one of DENSE_QR, DENSE_NORMAL_CHOLESKY, DENSE_SCHUR, SPARSE_NORMAL_CHOLESKY, SPARSE_SCHUR, "
                      "ITERATIVE_SCHUR",
                      yaml::describe(ls));
  o->max_iterations = s.integer("max_iterations", "an integer >= 1", 1);
  o->max_time_s = s.positive("max_solve_time_s", "s");
  o->threads = s.integer("threads", "an integer >= 1", 1);
  s.finish();
}

}  // namespace

const char* OlisRailConfig::railPointsName(RailPoints mode) {
  switch (mode) {
    case RailPoints::kVertical: return "vertical";
    case RailPoints::kLine: return "line";
    case RailPoints::kOff: break;
  }
  return "off";
}

OlisConfig loadOlisConfig(const std::string& path) {
  YamlSection root = yaml::loadYamlRoot(path, "OLIS configuration");
  OlisConfig c;
  c.source_file = path;
  c.name = root.string("name");
  c.use_odometer = root.boolean("use_odometer");
  c.use_rail_plane = root.boolean("use_rail_plane");
  c.progress_interval_s = root.nonNegative("progress_interval_s", "s of data; 0 = no progress line");

  {
    YamlSection w = root.section("window");
    c.window_states = w.integer("states", "an integer >= 2", 2);
    readSolver(w.section("solver"), &c.solver);
    w.finish();
  }
  {
    YamlSection s = root.section("imu_odometer");
    c.imu_noise_scale = s.positive("imu_noise_scale", "multiplier of the calibration densities");
    c.odom_speed_noise_scale = s.positive("odom_speed_noise_scale", "multiplier of the calibration speed noise");
    c.odom_lateral_noise_density = s.positive("odom_lateral_noise_density_mps_rthz", "m/s/sqrt(Hz)");
    c.odom_vertical_noise_density = s.positive("odom_vertical_noise_density_mps_rthz", "m/s/sqrt(Hz)");
    c.odom_scale_random_walk = s.positive("odom_scale_random_walk_floor_rts", "1/sqrt(s)");
    c.nonholonomic_at_track_origin = s.boolean("nonholonomic_at_track_origin");
    YamlSection w = s.section("wheel_slip");
    c.wheel_slip.enabled = w.boolean("enabled");
    c.wheel_slip.horizon_s = w.positive("horizon_s", "s");
    c.wheel_slip.speed_average_s = w.nonNegative("speed_average_s", "s");
    c.wheel_slip.threshold_mps = w.positive("threshold_mps", "m/s");
    c.wheel_slip.release_mps = w.positive("release_mps", "m/s");
    c.wheel_slip.accel_error_mps2 = w.nonNegative("accel_error_mps2", "m/s^2");
    c.wheel_slip.release_hold_s = w.nonNegative("release_hold_s", "s");
    c.wheel_slip.max_hold_s = w.positive("max_hold_s", "s");
    c.slip_speed_noise_density = w.positive("speed_noise_density_mps_rthz", "m/s/sqrt(Hz)");
    if (c.wheel_slip.release_mps > c.wheel_slip.threshold_mps)
      throw ConfigError(path, w.line(), "imu_odometer.wheel_slip.release_mps", "at most threshold_mps",
                        std::to_string(c.wheel_slip.release_mps));
    if (c.wheel_slip.max_hold_s <= c.wheel_slip.horizon_s)
      throw ConfigError(path, w.line(), "imu_odometer.wheel_slip.max_hold_s", "greater than horizon_s",
                        std::to_string(c.wheel_slip.max_hold_s));
    w.finish();
    s.finish();
  }
  {
    YamlSection s = root.section("init");
    c.init.duration_s = s.positive("duration_s", "s");
    c.init.speed_average_s = s.positive("speed_average_s", "s");
    c.init.stationary_speed_mps = s.positive("stationary_speed_mps", "m/s");
    YamlSection p = s.section("prior_sigma");
    c.init.position_sigma_m = p.positive("position_m", "m");
    c.init.yaw_sigma_deg = p.positive("yaw_deg", "deg");
    c.init.tilt_sigma_deg = p.positive("tilt_deg", "deg");
    c.init.velocity_sigma_mps = p.positive("velocity_mps", "m/s");
    c.init.velocity_sigma_no_odometer_mps = p.positive("velocity_no_odometer_mps", "m/s");
    c.init.accel_bias_sigma_mps2 = p.positive("accel_bias_mps2", "m/s^2");
    c.init.gyro_bias_sigma_radps = p.positive("gyro_bias_radps", "rad/s");
    c.init.odom_scale_sigma = p.positive("odom_scale", "dimensionless");
    p.finish();
    s.finish();
    if (c.init.speed_average_s * 2.0 > c.init.duration_s)
      throw ConfigError(path, s.line(), "init.speed_average_s",
                        "at most half of init.duration_s (the two end averages must not overlap)",
                        std::to_string(c.init.speed_average_s));
  }
  {
    YamlSection s = root.section("keyframes");
    c.keyframes.min_translation_m = s.positive("min_translation_m", "m");
    c.keyframes.min_rotation_deg = s.positive("min_rotation_deg", "deg");
    c.keyframes.rest_interval_s = s.nonNegative("rest_interval_s", "s; 0 = off");
    c.keyframes.dense_min_translation_m = s.nonNegative("dense_min_translation_m", "m; 0 = min_translation_m");
    s.finish();
  }
  {
    YamlSection s = root.section("map");
    readLocalMap(s.section("local_map"), &c.map.local_map);
    c.map.output_leaf_m = s.positive("output_leaf_m", "m");
    c.map.flush_distance_m = s.positive("flush_distance_m", "m");
    c.map.point_stride = s.integer("point_stride", "an integer >= 1", 1);
    c.map.write_in_background = s.boolean("write_in_background");
    s.finish();
  }
  {
    YamlSection s = root.section("lidar");
    c.lidar.threads = s.integer("threads", "an integer in [1, 16]", 1, 16);
    readPreprocess(s.section("preprocess"), &c.lidar.preprocess);
    readDeskew(s.section("deskew"), &c.lidar.deskew);
    readFeatures(s.section("features"), &c.lidar.features);
    readRegistration(s.section("registration"), &c.lidar.registration);
    const std::string wf = s.string("window_factors", {"points", "registration_prior"});
    c.lidar.window_factors = wf == "points" ? OlisLidarConfig::WindowFactors::kPoints
                                            : OlisLidarConfig::WindowFactors::kRegistrationPrior;
    c.lidar.registration_information_scale =
        s.number("registration_information_scale", "a number in (0, 1]", 0.0, true, 1.0);
    c.lidar.max_correction_m = s.positive("max_correction_m", "m");
    c.lidar.max_correction_deg = s.positive("max_correction_deg", "deg");
    c.lidar.reacquire_after_frames = s.integer("reacquire_after_frames", "an integer >= 0 (0 = off)", 0);
    c.lidar.reacquire_correction_deg = s.positive("reacquire_correction_deg", "deg");
    if (c.lidar.reacquire_after_frames > 0 && c.lidar.reacquire_correction_deg < c.lidar.max_correction_deg)
      throw ConfigError(path, yaml::lineOf(s.child("reacquire_correction_deg")), "lidar.reacquire_correction_deg",
                        "at least max_correction_deg",
                        std::to_string(c.lidar.reacquire_correction_deg));
    c.lidar.tilt_information_fraction =
        s.number("tilt_information_fraction", "a number in (0, 1] (1 = off)", 0.0, true, 1.0);
    c.lidar.vertical_information_fraction =
        s.number("vertical_information_fraction", "a number in [0, 1] (1 = off, 0 = none kept)", 0.0, false, 1.0);
    if (c.lidar.vertical_information_fraction < 1.0 && c.lidar.tilt_information_fraction < 1.0)
      throw ConfigError(path, yaml::lineOf(s.child("vertical_information_fraction")),
                        "lidar.vertical_information_fraction",
                        "1 (off) while lidar.tilt_information_fraction is below 1 (one of the two at a time)",
                        std::to_string(c.lidar.vertical_information_fraction));
    const std::string vw =
        s.string("vertical_information_when", {"always", "receding", "outside_corridors", "outside_tunnels"});
    c.lidar.vertical_information_when = vw == "always"              ? OlisLidarConfig::VerticalWhen::kAlways
                                        : vw == "receding"          ? OlisLidarConfig::VerticalWhen::kReceding
                                        : vw == "outside_corridors" ? OlisLidarConfig::VerticalWhen::kOutsideCorridors
                                                                    : OlisLidarConfig::VerticalWhen::kOutsideTunnels;
    {
      YamlSection t = s.section("tunnel");
      c.lidar.tunnel.window_m = t.positive("window_m", "m");
      c.lidar.tunnel.min_corridor_fraction =
          t.number("min_corridor_fraction", "a fraction in (0, 1]", 0.0, true, 1.0);
      t.finish();
    }
    c.lidar.receding_min_speed_mps = s.positive("receding_min_speed_mps", "m/s");
    c.lidar.grazing_fallback_incidence_deg = s.number(
        "grazing_fallback_incidence_deg", "an angle in [0, 90) deg (0 = off)", 0.0, false, 90.0);
    if (c.lidar.grazing_fallback_incidence_deg >= 90.0 ||
        (c.lidar.grazing_fallback_incidence_deg > 0.0 &&
         c.lidar.grazing_fallback_incidence_deg >= c.lidar.registration.correspondence.plane_min_incidence_deg))
      throw ConfigError(path, yaml::lineOf(s.child("grazing_fallback_incidence_deg")),
                        "lidar.grazing_fallback_incidence_deg",
                        "0 (off) or an angle below lidar.registration.correspondence.plane_min_incidence_deg (" +
                            std::to_string(c.lidar.registration.correspondence.plane_min_incidence_deg) + " deg)",
                        std::to_string(c.lidar.grazing_fallback_incidence_deg));
    c.lidar.along_track_corridor_ratio = s.number(
        "along_track_corridor_ratio", "a ratio in [0, 1) (0 = off)", 0.0, false, 1.0);
    if (c.lidar.along_track_corridor_ratio >= 1.0)
      throw ConfigError(path, yaml::lineOf(s.child("along_track_corridor_ratio")),
                        "lidar.along_track_corridor_ratio", "a ratio in [0, 1) (0 = off)",
                        std::to_string(c.lidar.along_track_corridor_ratio));
    if ((c.lidar.vertical_information_when == OlisLidarConfig::VerticalWhen::kOutsideCorridors ||
         c.lidar.vertical_information_when == OlisLidarConfig::VerticalWhen::kOutsideTunnels) &&
        c.lidar.along_track_corridor_ratio <= 0.0)
      throw ConfigError(path, yaml::lineOf(s.child("vertical_information_when")), "lidar.vertical_information_when",
                        "always or receding while lidar.along_track_corridor_ratio is 0 (" + vw +
                            " judges a corridor by that ratio)",
                        vw);
    c.lidar.max_edge_factors = s.integer("max_edge_factors", "an integer >= 0", 0);
    c.lidar.max_plane_factors = s.integer("max_plane_factors", "an integer >= 0", 0);
    {
      YamlSection d = s.section("degeneracy");
      c.lidar.degeneracy.min_relative_eigenvalue =
          d.number("min_relative_eigenvalue", "a number in [0, 1]", 0.0, false, 1.0);
      c.lidar.degeneracy.min_eigenvalue = d.nonNegative("min_eigenvalue", "whitened information, m^-2; 0 = off");
      c.lidar.degeneracy.rotation_length_scale_m = d.positive("rotation_length_scale_m", "m");
      d.finish();
      c.lidar.degeneracy.validate(path, "lidar.degeneracy");
    }
    {
      YamlSection w = s.section("consistency_weight");
      const std::string mode = w.string("mode", {"off", "scalar", "per_axis"});
      c.lidar.consistency_weight.mode = mode == "off"      ? OlisLidarWeightConfig::Mode::kOff
                                        : mode == "scalar" ? OlisLidarWeightConfig::Mode::kScalar
                                                           : OlisLidarWeightConfig::Mode::kPerAxis;
      c.lidar.consistency_weight.window_frames = w.integer("window_frames", "an integer >= 1", 1);
      c.lidar.consistency_weight.max_weight = w.number("max_weight", "a number >= 1", 1.0);
      w.finish();
    }
    s.finish();
    try {
      lidar::validate(c.lidar.registration);
    } catch (const ConfigError& e) {
      throw ConfigError(path, s.line(), "lidar.registration", "a valid registration configuration", e.what());
    }
  }
  {
    YamlSection s = root.section("straight_track");
    StraightTrackConfig& st = c.straight_track;
    st.enabled = s.boolean("enabled");
    st.window_m = s.positive("window_m", "m");
    st.max_span_rad = s.positive("max_span_rad", "rad");
    st.short_window_m = s.positive("short_window_m", "m");
    st.max_short_change_rad = s.positive("max_short_change_rad", "rad");
    st.min_speed_mps = s.nonNegative("min_speed_mps", "m/s");
    st.max_bias_change_radps = s.positive("max_bias_change_radps", "rad/s");
    st.sigma_rad = s.positive("sigma_rad", "rad");
    st.huber_scale = s.positive("huber_scale", "whitened residual");
    st.in_corridors = s.boolean("in_corridors");
    if (st.short_window_m > st.window_m)
      throw ConfigError(path, yaml::lineOf(s.child("short_window_m")), "straight_track.short_window_m", "at most window_m",
                        std::to_string(st.short_window_m));
    s.finish();
  }
  {
    YamlSection s = root.section("rail");
    readRailExtractor(s.section("extractor"), &c.rail.extractor);
    c.rail.sigma_scale = s.number("sigma_scale", "a number >= 1", 1.0);
    c.rail.huber_scale = s.positive("huber_scale", "whitened residual");
    c.rail.extract_in_parallel = s.boolean("extract_in_parallel");
    const std::string rp = s.string("rail_points", {"off", "vertical", "line"});
    for (const auto mode : {OlisRailConfig::RailPoints::kOff, OlisRailConfig::RailPoints::kVertical,
                            OlisRailConfig::RailPoints::kLine})
      if (rp == OlisRailConfig::railPointsName(mode)) c.rail.rail_points = mode;
    c.rail.rail_point_leaf_m = s.positive("rail_point_leaf_m", "m");
    c.rail.level_on_straights = s.boolean("level_on_straights");
    if (c.rail.level_on_straights && !c.straight_track.enabled)
      throw ConfigError(path, yaml::lineOf(s.child("level_on_straights")), "rail.level_on_straights",
                        "false while straight_track.enabled is false (the straights are what it needs)", "true");
    c.rail.level_delay_states =
        s.integer("level_delay_states", "an integer from 0 to window.states - 1", 0, c.window_states - 1);
    c.rail.plane_baseline_states =
        s.integer("plane_baseline_states", "an integer from 1 to window.states - 1", 1, c.window_states - 1);
    c.rail.plane_along_curve = s.boolean("plane_along_curve");
    YamlSection m = s.section("track_mountings");
    for (const std::string& rig : m.keys()) c.rail.track_mountings[rig] = m.transform(rig);
    m.finish();
    s.finish();
  }
  root.finish();
  return c;
}

}  // namespace raillomer::pipeline
