// Rig file reader of the inertial/GNSS estimator (config/rigs/*.yaml). Every key is required.
#include <cmath>
#include <fstream>
#include <string>

#include <yaml-cpp/yaml.h>

#include "raillomer/graph/errors.h"
#include "raillomer/graph/so3.h"
#include "raillomer/pipeline/inertial_gnss.h"

namespace raillomer::pipeline {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

class RigReader {
 public:
  explicit RigReader(std::string file) : file_(std::move(file)) {}

  YAML::Node child(const YAML::Node& parent, const std::string& parent_path, const std::string& key) const {
    const std::string path = parent_path.empty() ? key : parent_path + "." + key;
    if (!parent.IsMap())
      throw ConfigError(file_, line(parent), parent_path, "a map holding key '" + key + "'", "a non-map node");
    YAML::Node n = parent[key];
    if (!n) throw ConfigError(file_, line(parent), path, "this required key (no default is assumed)", "nothing");
    return n;
  }
  double number(const YAML::Node& parent, const std::string& parent_path, const std::string& key,
                const std::string& expected, bool positive, bool allow_zero = false) const {
    const YAML::Node n = child(parent, parent_path, key);
    const std::string path = parent_path.empty() ? key : parent_path + "." + key;
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      throw ConfigError(file_, line(n), path, expected, describe(n));
    if (positive && !(v > 0.0 || (allow_zero && v == 0.0)))
      throw ConfigError(file_, line(n), path, expected, n.as<std::string>());
    return v;
  }
  int integer(const YAML::Node& parent, const std::string& parent_path, const std::string& key,
              const std::string& expected, int min_value) const {
    const YAML::Node n = child(parent, parent_path, key);
    const std::string path = parent_path + "." + key;
    int v = 0;
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v) || v < min_value)
      throw ConfigError(file_, line(n), path, expected, describe(n));
    return v;
  }
  std::string string(const YAML::Node& parent, const std::string& parent_path, const std::string& key) const {
    const YAML::Node n = child(parent, parent_path, key);
    const std::string path = parent_path.empty() ? key : parent_path + "." + key;
    if (!n.IsScalar() || n.as<std::string>().empty())
      throw ConfigError(file_, line(n), path, "a non-empty string", describe(n));
    return n.as<std::string>();
  }
  Eigen::Vector3d vector3(const YAML::Node& parent, const std::string& parent_path, const std::string& key,
                          const std::string& expected) const {
    const YAML::Node n = child(parent, parent_path, key);
    const std::string path = parent_path + "." + key;
    if (!n.IsSequence() || n.size() != 3)
      throw ConfigError(file_, line(n), path, expected,
                        n.IsSequence() ? "a list of " + std::to_string(n.size()) + " elements" : describe(n));
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v[i]) || !std::isfinite(v[i]))
        throw ConfigError(file_, line(n[i]), path + "[" + std::to_string(i) + "]", expected, describe(n[i]));
    }
    return v;
  }
  static int line(const YAML::Node& n) {
    const YAML::Mark m = n.Mark();
    return m.line >= 0 ? m.line + 1 : 0;
  }
  static std::string describe(const YAML::Node& n) {
    if (n.IsScalar()) return "'" + n.as<std::string>() + "'";
    if (n.IsSequence()) return "a list";
    if (n.IsMap()) return "a map";
    return "null";
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

}  // namespace

InertialGnssRig loadInertialGnssRig(const std::string& path) {
  {
    std::ifstream probe(path);
    if (!probe) throw ConfigError(path, 0, "", "a readable rig YAML file", "a file that cannot be opened");
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, "", "valid YAML", e.msg);
  }
  const RigReader r(path);
  InertialGnssRig rig;
  rig.source_file = path;
  rig.name = r.string(root, "", "name");
  const std::string pos = "a finite number > 0";
  rig.imu.gravity_mps2 = r.number(root, "", "gravity_mps2", "a finite number > 0 (m/s^2)", true);

  const YAML::Node imu = r.child(root, "", "imu");
  rig.imu.accel_noise_density = r.number(imu, "imu", "accel_noise_density_mps2_rthz", pos, true);
  rig.imu.gyro_noise_density = r.number(imu, "imu", "gyro_noise_density_radps_rthz", pos, true);
  rig.imu.accel_bias_random_walk = r.number(imu, "imu", "accel_bias_random_walk_mps3_rthz", pos, true);
  rig.imu.gyro_bias_random_walk = r.number(imu, "imu", "gyro_bias_random_walk_radps2_rthz", pos, true);

  const YAML::Node odo = r.child(root, "", "odometer");
  const Eigen::Vector3d rpy =
      r.vector3(odo, "odometer", "rpy_b_o_deg", "a list of 3 finite numbers (roll, pitch, yaw of O in B, deg)") *
      kDegToRad;
  rig.imu.R_b_o = so3::exp<double>(Eigen::Vector3d(0, 0, rpy.z())) * so3::exp<double>(Eigen::Vector3d(0, rpy.y(), 0)) *
                  so3::exp<double>(Eigen::Vector3d(rpy.x(), 0, 0));
  rig.imu.p_b_o = r.vector3(odo, "odometer", "p_b_o_m", "a list of 3 finite numbers (O's origin in B, m)");
  rig.imu.odom_speed_noise_density = r.number(odo, "odometer", "speed_noise_density_mps_rthz", pos, true);
  rig.imu.odom_lateral_noise_density = r.number(odo, "odometer", "lateral_noise_density_mps_rthz", pos, true);
  rig.imu.odom_vertical_noise_density = r.number(odo, "odometer", "vertical_noise_density_mps_rthz", pos, true);
  rig.imu.odom_scale_random_walk = r.number(odo, "odometer", "scale_random_walk_rts", pos, true);

  const YAML::Node gnss = r.child(root, "", "gnss");
  rig.gnss_latency_s = r.number(gnss, "gnss", "latency_s", "a finite number (s; fix stamp - validity time)", false);
  rig.p_b_ant_m = r.vector3(gnss, "gnss", "p_b_ant_m", "a list of 3 finite numbers (antenna in B, m)");
  rig.gnss_horizontal_sigma_m = r.number(gnss, "gnss", "horizontal_sigma_m", pos, true);
  rig.gnss_vertical_sigma_m = r.number(gnss, "gnss", "vertical_sigma_m", pos, true);

  const YAML::Node est = r.child(root, "", "estimator");
  rig.keyframe_interval_s = r.number(est, "estimator", "keyframe_interval_s", pos, true);
  rig.window_keyframes = r.integer(est, "estimator", "window_keyframes", "an integer >= 2", 2);
  rig.solver.max_iterations = r.integer(est, "estimator", "max_iterations", "an integer >= 1", 1);
  rig.solver.max_time_s = r.number(est, "estimator", "max_solve_time_s", pos, true);
  {
    const YAML::Node ls = r.child(est, "estimator", "linear_solver");
    const std::string name = ls.IsScalar() ? ls.as<std::string>() : "";
    if (!parseLinearSolver(name, &rig.solver.linear_solver))
      throw ConfigError(path, RigReader::line(ls), "estimator.linear_solver",
                        "one of DENSE_QR, DENSE_NORMAL_CHOLESKY, DENSE_SCHUR, SPARSE_NORMAL_CHOLESKY, SPARSE_SCHUR, "
                        "ITERATIVE_SCHUR",
                        RigReader::describe(ls));
  }
  const YAML::Node init = r.child(est, "estimator", "initial_sigma");
  const std::string ip = "estimator.initial_sigma";
  rig.init_position_sigma_m = r.number(init, ip, "position_m", pos, true);
  rig.init_rotation_sigma_rad = r.number(init, ip, "rotation_deg", pos, true) * kDegToRad;
  rig.init_velocity_sigma_mps = r.number(init, ip, "velocity_mps", pos, true);
  rig.init_accel_bias_sigma_mps2 = r.number(init, ip, "accel_bias_mps2", pos, true);
  rig.init_gyro_bias_sigma_radps = r.number(init, ip, "gyro_bias_radps", pos, true);
  rig.init_odom_scale_sigma = r.number(init, ip, "odom_scale", pos, true);
  return rig;
}

}  // namespace raillomer::pipeline
