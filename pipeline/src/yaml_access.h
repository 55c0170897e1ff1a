#pragma once
// Strict YAML access for the pipeline's configuration files (private to pipeline/src).
// Every key is required (nothing is defaulted silently), every value is type- and range-checked,
// and a key that no reader asked for is an error too (it is most likely a typo of a required
// one). Errors are raillomer::ConfigError naming the file, the 1-based line and the full key path.
//
// Usage: YamlFile f(path); YamlSection root = f.root(); double x = root.number("a", ...);
//        YamlSection s = root.section("b"); ...; s.finish(); root.finish();
// finish() throws for keys of that map that were never read.
#include <cmath>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "raillomer/graph/errors.h"
#include "raillomer/graph/so3.h"

namespace raillomer::pipeline::yaml {

constexpr double kDegToRad = M_PI / 180.0;

inline int lineOf(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return m.line >= 0 ? m.line + 1 : 0;
}

inline std::string describe(const YAML::Node& n) {
  if (!n || n.IsNull()) return "null";
  if (n.IsScalar()) return "'" + n.as<std::string>() + "'";
  if (n.IsSequence()) return "a list of " + std::to_string(n.size()) + " elements";
  if (n.IsMap()) return "a map";
  return "an undefined node";
}

class YamlSection {
 public:
  YamlSection(std::string file, YAML::Node node, std::string path)
      : file_(std::move(file)), node_(std::move(node)), path_(std::move(path)) {
    if (!node_.IsMap())
      throw ConfigError(file_, lineOf(node_), path_, "a map of keys", describe(node_));
  }

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  int line() const { return lineOf(node_); }
  std::string keyPath(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  YAML::Node child(const std::string& key) {
    const YAML::Node n = node_[key];
    if (!n) throw ConfigError(file_, lineOf(node_), keyPath(key), "this required key (no default is assumed)", "nothing");
    used_.insert(key);
    return n;
  }
  bool has(const std::string& key) const { return static_cast<bool>(node_[key]); }

  YamlSection section(const std::string& key) { return YamlSection(file_, child(key), keyPath(key)); }

  // A finite number; `expected` says unit and range, e.g. "a number > 0 (m)".
  double number(const std::string& key, const std::string& expected, double min_value = -HUGE_VAL,
                bool min_exclusive = false, double max_value = HUGE_VAL) {
    const YAML::Node n = child(key);
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v) || v < min_value ||
        (min_exclusive && v == min_value) || v > max_value)
      throw ConfigError(file_, lineOf(n), keyPath(key), expected, describe(n));
    return v;
  }
  double positive(const std::string& key, const std::string& unit) {
    return number(key, "a finite number > 0 (" + unit + ")", 0.0, true);
  }
  double nonNegative(const std::string& key, const std::string& unit) {
    return number(key, "a finite number >= 0 (" + unit + ")", 0.0, false);
  }
  int integer(const std::string& key, const std::string& expected, int min_value, int max_value = 1 << 30) {
    const YAML::Node n = child(key);
    long long v = 0;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v) || v < min_value || v > max_value)
      throw ConfigError(file_, lineOf(n), keyPath(key), expected, describe(n));
    return static_cast<int>(v);
  }
  bool boolean(const std::string& key) {
    const YAML::Node n = child(key);
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v))
      throw ConfigError(file_, lineOf(n), keyPath(key), "true or false", describe(n));
    return v;
  }
  std::string string(const std::string& key, const std::vector<std::string>& choices = {}) {
    const YAML::Node n = child(key);
    if (!n.IsScalar() || n.as<std::string>().empty())
      throw ConfigError(file_, lineOf(n), keyPath(key), "a non-empty string", describe(n));
    const std::string s = n.as<std::string>();
    if (!choices.empty()) {
      bool ok = false;
      std::string list;
      for (const auto& c : choices) {
        ok = ok || c == s;
        list += (list.empty() ? "" : ", ") + c;
      }
      if (!ok) throw ConfigError(file_, lineOf(n), keyPath(key), "one of " + list, describe(n));
    }
    return s;
  }
  Eigen::Vector3d vector3(const std::string& key, const std::string& expected) {
    const YAML::Node n = child(key);
    if (!n.IsSequence() || n.size() != 3) throw ConfigError(file_, lineOf(n), keyPath(key), expected, describe(n));
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i)
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v[i]) || !std::isfinite(v[i]))
        throw ConfigError(file_, lineOf(n[i]), keyPath(key) + "[" + std::to_string(i) + "]", expected, describe(n[i]));
    return v;
  }
  // {translation_m: [x, y, z], rpy_deg: [roll, pitch, yaw]} with R = Rz(yaw) Ry(pitch) Rx(roll).
  Eigen::Isometry3d transform(const std::string& key) {
    YamlSection s = section(key);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = s.vector3("translation_m", "a list of 3 finite numbers (m)");
    const Eigen::Vector3d rpy = s.vector3("rpy_deg", "a list of 3 finite numbers (roll, pitch, yaw, deg)") * kDegToRad;
    T.linear() = so3::exp<double>(Eigen::Vector3d(0, 0, rpy.z())) * so3::exp<double>(Eigen::Vector3d(0, rpy.y(), 0)) *
                 so3::exp<double>(Eigen::Vector3d(rpy.x(), 0, 0));
    s.finish();
    return T;
  }
  // Keys of this map (in file order).
  std::vector<std::string> keys() const {
    std::vector<std::string> out;
    for (const auto& kv : node_) out.push_back(kv.first.as<std::string>());
    return out;
  }

  // Every key of the map must have been read: an unread key is a typo or a stale setting.
  void finish() const {
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!used_.count(k))
        throw ConfigError(file_, lineOf(kv.first), keyPath(k), "no such key here (misspelt or obsolete)",
                          "an unknown key");
    }
  }

 private:
  std::string file_;
  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

// Opens and parses a YAML file; errors name the file (and the line of a syntax error).
inline YamlSection loadYamlRoot(const std::string& path, const std::string& what) {
  {
    std::ifstream probe(path);
    if (!probe) throw ConfigError(path, 0, "", "a readable " + what + " YAML file", "a file that cannot be opened");
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, "", "valid YAML", e.msg);
  }
  return YamlSection(path, root, "");
}

}  // namespace raillomer::pipeline::yaml
