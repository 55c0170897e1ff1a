#include "raillomer/io/calibration_yaml.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {

// Accepted format version of calibration.yaml (bumped on an incompatible layout change).
constexpr int kCalibrationFormatVersion = 1;
// A rotation quaternion in the file must have unit norm to this tolerance: the writer emits
// 17-digit components (norm error ~1e-16); 1e-6 admits hand-typed 7-digit values.
constexpr double kQuaternionNormTolerance = 1e-6;
// Plausible gravity magnitude on Earth, m/s^2 (9.78 at the equator to 9.83 at the poles, with
// margin for altitude and for rounded values such as 9.8).
constexpr double kMinGravity = 9.7;
constexpr double kMaxGravity = 9.9;

void requireFinite(double x, const char* what) {
  if (!std::isfinite(x)) throw std::invalid_argument(std::string("calibration: ") + what + " is not finite");
}

std::string vec(const Eigen::Vector3d& v) {
  return "[" + formatDouble(v.x()) + ", " + formatDouble(v.y()) + ", " + formatDouble(v.z()) + "]";
}

std::string pose(const Eigen::Isometry3d& T, const std::string& indent) {
  Eigen::Quaterniond q(T.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // canonical sign: w >= 0
  std::string s;
  s += indent + "translation_m: " + vec(T.translation()) + "\n";
  s += indent + "quaternion_xyzw: [" + formatDouble(q.x()) + ", " + formatDouble(q.y()) + ", " +
       formatDouble(q.z()) + ", " + formatDouble(q.w()) + "]\n";
  return s;
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Strict access to a YAML map with line numbers in every error.
class MapReader {
 public:
  MapReader(const std::string& file, const YAML::Node& node, std::string prefix)
      : file_(file), node_(node), prefix_(std::move(prefix)) {
    if (!node_.IsMap())
      throw DataError(file_, line(node_), "key '" + (prefix_.empty() ? "<root>" : prefix_) +
                                              "' must be a map of keys");
  }

  static long line(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

  YAML::Node get(const std::string& key) {
    seen_.insert(key);
    const YAML::Node n = node_[key];
    if (!n) throw DataError(file_, line(node_), "missing key '" + full(key) + "'");
    return n;
  }

  double number(const std::string& key, double min, double max, const std::string& range_text) {
    const YAML::Node n = get(key);
    const double x = scalarNumber(n, key);
    if (!(x >= min && x <= max))
      throw DataError(file_, line(n), "key '" + full(key) + "' = " + formatDouble(x) +
                                          " is out of range; expected " + range_text);
    return x;
  }

  double scalarNumber(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar())
      throw DataError(file_, line(n), "key '" + full(key) + "' must be a number");
    const auto x = parseDouble(n.Scalar());
    if (!x) throw DataError(file_, line(n), "key '" + full(key) + "' = '" + n.Scalar() +
                                                "' is not a number; expected a decimal number");
    if (!std::isfinite(*x))
      throw DataError(file_, line(n), "key '" + full(key) + "' must be finite, got " + n.Scalar());
    return *x;
  }

  std::vector<double> numbers(const std::string& key, std::size_t count) {
    const YAML::Node n = get(key);
    if (!n.IsSequence() || n.size() != count)
      throw DataError(file_, line(n), "key '" + full(key) + "' must be a list of " +
                                          std::to_string(count) + " numbers");
    std::vector<double> out;
    for (std::size_t i = 0; i < count; ++i) out.push_back(scalarNumber(n[i], key));
    return out;
  }

  std::string string(const std::string& key) {
    const YAML::Node n = get(key);
    if (!n.IsScalar()) throw DataError(file_, line(n), "key '" + full(key) + "' must be a string");
    return n.Scalar();
  }

  MapReader sub(const std::string& key) { return MapReader(file_, get(key), full(key)); }

  // For the few optional keys (docs/DATASET.md says which).
  bool has(const std::string& key) const { return bool(node_[key]); }

  Eigen::Isometry3d pose(const std::string& key) {
    MapReader m = sub(key);
    const auto t = m.numbers("translation_m", 3);
    const YAML::Node qn = m.node_["quaternion_xyzw"];
    const auto q = m.numbers("quaternion_xyzw", 4);
    const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
    if (std::fabs(quat.norm() - 1.0) > kQuaternionNormTolerance)
      throw DataError(file_, line(qn), "key '" + m.full("quaternion_xyzw") + "' has norm " +
                                           formatDouble(quat.norm()) + "; expected a unit quaternion [x, y, z, w]");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = quat.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    m.finish();
    return T;
  }

  // Every key present must have been read: anything else is unknown (a typo must not pass).
  void finish() const {
    std::set<std::string> present;
    for (const auto& kv : node_) {
      const std::string key = kv.first.Scalar();
      // yaml-cpp keeps one of two equal keys silently; a repeated key is a mistake to report.
      if (!present.insert(key).second)
        throw DataError(file_, line(kv.first), "duplicate key '" + full(key) + "'; expected each key once");
      if (!seen_.count(key))
        throw DataError(file_, line(kv.first), "unknown key '" + full(key) + "'");
    }
  }

  std::string full(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }

 private:
  std::string file_;
  YAML::Node node_;
  std::string prefix_;
  std::set<std::string> seen_;
};

}  // namespace

void writeCalibrationYaml(const std::string& path, const Calibration& c) {
  for (double x : {c.gravity, c.imu_rate_hz, c.imu.gyro_noise_density, c.imu.accel_noise_density,
                   c.imu.gyro_bias_random_walk, c.imu.accel_bias_random_walk, c.odom_rate_hz,
                   c.odom_speed_noise, c.odom_scale_random_walk, c.gnss_rate_hz, c.gnss_latency_s,
                   c.origin_lat_deg, c.origin_lon_deg, c.origin_height_m})
    requireFinite(x, "a scalar field");
  requireFinite(c.p_b_ant.sum(), "p_b_ant");
  requireFinite(c.T_b_o.matrix().sum(), "T_b_o");
  requireFinite(c.T_b_l.matrix().sum(), "T_b_l");
  if (!(std::isfinite(c.lidar_slot_rate_hz) && c.lidar_slot_rate_hz >= 0.0))
    throw DataError(path, 0, "lidar_slot_rate_hz must be finite and >= 0 (0 = not stated), got " +
                                 formatDouble(c.lidar_slot_rate_hz));
  requireFinite(c.T_b_c.matrix().sum(), "T_b_c");
  std::ostringstream s;
  s << "# RailLoMer sensor rig (docs/DATASET.md). Units are in the key names.\n"
    << "# T_b_x: pose of sensor frame x in the IMU body frame B (p_b = R * p_x + t).\n"
    << "format_version: " << kCalibrationFormatVersion << "\n"
    << "rig_name: " << quoted(c.rig_name) << "\n"
    << "gravity_m_s2: " << formatDouble(c.gravity) << "\n"
    << "imu:\n"
    << "  rate_hz: " << formatDouble(c.imu_rate_hz) << "\n"
    << "  gyro_noise_density_rad_s_sqrt_hz: " << formatDouble(c.imu.gyro_noise_density) << "\n"
    << "  accel_noise_density_m_s2_sqrt_hz: " << formatDouble(c.imu.accel_noise_density) << "\n"
    << "  gyro_bias_random_walk_rad_s2_sqrt_hz: " << formatDouble(c.imu.gyro_bias_random_walk) << "\n"
    << "  accel_bias_random_walk_m_s3_sqrt_hz: " << formatDouble(c.imu.accel_bias_random_walk) << "\n"
    << "odometer:\n"
    << "  rate_hz: " << formatDouble(c.odom_rate_hz) << "\n"
    << "  speed_noise_m_s: " << formatDouble(c.odom_speed_noise) << "\n"
    << "  scale_random_walk_1_sqrt_s: " << formatDouble(c.odom_scale_random_walk) << "\n"
    << "  T_b_o:\n" << pose(c.T_b_o, "    ")
    << "gnss:\n"
    << "  rate_hz: " << formatDouble(c.gnss_rate_hz) << "\n"
    << "  latency_s: " << formatDouble(c.gnss_latency_s) << "\n"
    << "  p_b_ant_m: " << vec(c.p_b_ant) << "\n"
    << "lidar:\n"
    << "  T_b_l:\n" << pose(c.T_b_l, "    ");
  if (c.lidar_slot_rate_hz > 0.0) s << "  slot_rate_hz: " << formatDouble(c.lidar_slot_rate_hz) << "\n";
  s
    << "camera:\n"
    << "  T_b_c:\n" << pose(c.T_b_c, "    ")
    << "origin:  # WGS84 origin of the local ENU frame W\n"
    << "  lat_deg: " << formatDouble(c.origin_lat_deg) << "\n"
    << "  lon_deg: " << formatDouble(c.origin_lon_deg) << "\n"
    << "  height_m: " << formatDouble(c.origin_height_m) << "\n";
  std::ofstream out(path);
  if (!out) throw DataError(path, 0, "cannot create file");
  out << s.str();
  out.close();
  if (!out) throw DataError(path, 0, "write failed");
}

Calibration readCalibrationYaml(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError(path, 0, "cannot open calibration file (missing or unreadable)");
  YAML::Node root;
  try {
    root = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    throw DataError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, "YAML syntax error: " + e.msg);
  }
  if (!root || root.IsNull()) throw DataError(path, 0, "empty calibration file; expected the keys of docs/DATASET.md");
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::string nonneg = "a value >= 0";
  const std::string positive = "a value > 0";
  constexpr double kTiny = std::numeric_limits<double>::min();
  Calibration c;
  MapReader r(path, root, "");
  const double version = r.number("format_version", 0, kInf, "1");
  if (version != kCalibrationFormatVersion)
    throw DataError(path, MapReader::line(root["format_version"]),
                    "key 'format_version' = " + formatDouble(version) + " is not supported; expected " +
                        std::to_string(kCalibrationFormatVersion));
  c.rig_name = r.string("rig_name");
  c.gravity = r.number("gravity_m_s2", kMinGravity, kMaxGravity, "a value in [9.7, 9.9] m/s^2");
  {
    MapReader m = r.sub("imu");
    c.imu_rate_hz = m.number("rate_hz", kTiny, kInf, positive);
    c.imu.gyro_noise_density = m.number("gyro_noise_density_rad_s_sqrt_hz", 0, kInf, nonneg);
    c.imu.accel_noise_density = m.number("accel_noise_density_m_s2_sqrt_hz", 0, kInf, nonneg);
    c.imu.gyro_bias_random_walk = m.number("gyro_bias_random_walk_rad_s2_sqrt_hz", 0, kInf, nonneg);
    c.imu.accel_bias_random_walk = m.number("accel_bias_random_walk_m_s3_sqrt_hz", 0, kInf, nonneg);
    m.finish();
  }
  {
    MapReader m = r.sub("odometer");
    c.odom_rate_hz = m.number("rate_hz", kTiny, kInf, positive);
    c.odom_speed_noise = m.number("speed_noise_m_s", 0, kInf, nonneg);
    c.odom_scale_random_walk = m.number("scale_random_walk_1_sqrt_s", 0, kInf, nonneg);
    c.T_b_o = m.pose("T_b_o");
    m.finish();
  }
  {
    MapReader m = r.sub("gnss");
    c.gnss_rate_hz = m.number("rate_hz", kTiny, kInf, positive);
    c.gnss_latency_s = m.number("latency_s", -kInf, kInf, "a finite number of seconds");
    const auto p = m.numbers("p_b_ant_m", 3);
    c.p_b_ant = Eigen::Vector3d(p[0], p[1], p[2]);
    m.finish();
  }
  {
    MapReader m = r.sub("lidar");
    c.T_b_l = m.pose("T_b_l");
    if (m.has("slot_rate_hz")) c.lidar_slot_rate_hz = m.number("slot_rate_hz", kTiny, kInf, positive);
    m.finish();
  }
  {
    MapReader m = r.sub("camera");
    c.T_b_c = m.pose("T_b_c");
    m.finish();
  }
  {
    MapReader m = r.sub("origin");
    c.origin_lat_deg = m.number("lat_deg", -90, 90, "a latitude in [-90, 90] deg");
    c.origin_lon_deg = m.number("lon_deg", -180, 180, "a longitude in [-180, 180] deg");
    c.origin_height_m = m.number("height_m", -1000, 10000, "an ellipsoidal height in [-1000, 10000] m");
    m.finish();
  }
  r.finish();
  return c;
}

}  // namespace raillomer::io
