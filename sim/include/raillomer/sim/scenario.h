#pragma once
// A simulation scenario: the line (track), the run (speed profile, direction), the conditions
// (day/night, summer/winter), the sensor rig and each stream's timing, with a seed. Loaded from a
// scenario YAML file that names a rig YAML file (config/scenarios/*.yaml, config/rigs/*.yaml; the
// keys, units and ranges are documented in those files). Loading is strict: unknown keys,
// missing keys, wrong types and out-of-range values throw ConfigError naming file, line and key.
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/calibration.h"
#include "raillomer/io/geodesy.h"
#include "raillomer/sim/camera_model.h"
#include "raillomer/sim/config_error.h"
#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/speed_profile.h"
#include "raillomer/sim/track.h"
#include "raillomer/sim/trajectory.h"

namespace raillomer::sim {

struct ImuModelConfig {
  double rate_hz = 400.0;
  double gyro_noise_density = 0.0;         // rad/s/sqrt(Hz)
  double accel_noise_density = 0.0;        // m/s^2/sqrt(Hz)
  double gyro_bias_random_walk = 0.0;      // rad/s^2/sqrt(Hz)
  double accel_bias_random_walk = 0.0;     // m/s^3/sqrt(Hz)
  double gyro_bias_initial_sigma = 0.0;    // rad/s, per axis
  double accel_bias_initial_sigma = 0.0;   // m/s^2, per axis
};

struct WheelSlipConfig {
  double traction_bursts_per_min = 0.0;  // while accelerating
  double braking_bursts_per_min = 0.0;   // while braking
  double min_accel_mps2 = 0.05;          // |acceleration| above which traction/braking counts
  double duration_min_s = 0.5, duration_max_s = 2.0;
  double slip_min = 0.05, slip_max = 0.2;    // relative excess speed of a spinning wheel
  double slide_min = 0.1, slide_max = 0.5;   // relative speed deficit of a sliding wheel
};

struct OdometerModelConfig {
  double rate_hz = 100.0;
  double speed_noise_mps = 0.0;     // white, 1-sigma per sample
  double quantization_mps = 0.0;    // output resolution (0: none)
  double scale_mean = 1.0;          // mean of c (paper eq. 6: c * measured = true)
  double scale_sigma = 0.0;         // stationary sigma of the Gauss-Markov part of c
  double scale_correlation_time_s = 600.0;
  WheelSlipConfig slip_summer, slip_winter;
};

struct GnssModelConfig {
  double rate_hz = 1.0;
  double horizontal_sigma_m = 2.0;      // per horizontal axis, time-correlated
  double vertical_sigma_m = 4.0;
  double correlation_time_s = 60.0;     // first-order Gauss-Markov
  double reported_sigma_scale = 1.0;    // reported sigma / true sigma in normal operation
  double optimistic_episodes_per_min = 0.0;
  double optimistic_duration_s = 30.0;
  double optimistic_factor = 0.3;       // reported sigma multiplied by this in an episode
  double outlier_probability = 0.0;     // per fix (multipath)
  double outlier_min_m = 10.0, outlier_max_m = 50.0;
  double portal_zone_m = 0.0;           // degraded within this distance of a tunnel portal
  double portal_sigma_factor = 1.0;
  double portal_outlier_probability = 0.0;
};

// Clock offset (message stamp minus true time) and dropouts of one stream.
struct StreamTiming {
  double clock_offset_s = 0.0;
  std::vector<std::pair<double, double>> dropout_intervals_s;  // [begin, end] in true time
  double dropout_rate_per_s = 0.0;    // random gaps (Poisson starts)
  double dropout_mean_length_s = 0.0; // exponential lengths
};

struct RigConfig {
  std::string name;
  std::string file;
  double gravity_mps2 = 9.80665;
  Eigen::Isometry3d T_v_b = Eigen::Isometry3d::Identity();  // IMU in the vehicle frame
  Eigen::Isometry3d T_b_o = Eigen::Isometry3d::Identity();
  Eigen::Vector3d p_b_ant = Eigen::Vector3d::Zero();
  Eigen::Isometry3d T_b_l = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  ImuModelConfig imu;
  OdometerModelConfig odometer;
  GnssModelConfig gnss;
  LidarModelConfig lidar;    // rig YAML `lidar:` (issue 5)
  CameraModelConfig camera;  // rig YAML `camera:` (issue 5)
};

struct Scenario {
  std::string name;
  std::string file;
  unsigned long long seed = 0;
  io::Geodetic origin;
  bool night = false;
  bool winter = false;
  TrackConfig track;
  RunConfig run;
  SuspensionConfig suspension;
  RigConfig rig;
  SceneConfig scene;  // scenario YAML `scene:` (issue 5)
  StreamTiming imu_timing, odometer_timing, gnss_timing, lidar_timing, camera_timing;

  const WheelSlipConfig& slip() const { return winter ? rig.odometer.slip_winter : rig.odometer.slip_summer; }
  // The dataset's calibration.yaml content for this scenario.
  io::Calibration calibration() const;
};

// Loads a scenario file (and the rig file it names, relative to the scenario file).
Scenario loadScenario(const std::string& file);
RigConfig loadRig(const std::string& file);

// The config folder of the source tree (compile definition RAILLOMER_CONFIG_DIR).
std::string defaultConfigDir();
// A preset name (e.g. "sim-hq-long") maps to <config_dir>/scenarios/<name>.yaml; anything that
// names an existing file (or ends in .yaml) is taken as a path.
std::string resolveScenarioPath(const std::string& name_or_path, const std::string& config_dir);

}  // namespace raillomer::sim
