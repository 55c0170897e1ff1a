#include "yaml_reader.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace raillomer::sim::detail {
namespace {
std::string where(const std::string& file, int line) { return file + ":" + std::to_string(line); }
}  // namespace

std::string YamlValue::describe() const {
  if (!node_.IsDefined() || node_.IsNull()) return "nothing";
  if (node_.IsScalar()) return "'" + node_.Scalar() + "'";
  if (node_.IsSequence()) return "a list";
  return "a map";
}

void YamlValue::fail(const std::string& expected) const {
  throw ConfigError(where(file_, line()) + ": key '" + path_ + "': expected " + expected + ", got " +
                    describe());
}

void YamlValue::failMessage(const std::string& message) const {
  throw ConfigError(where(file_, line()) + ": key '" + path_ + "': " + message);
}

double YamlValue::asDouble(double min, double max, const std::string& what) const {
  std::ostringstream range;
  range << what << " in [" << min << ", " << max << "]";
  if (!node_.IsScalar()) fail("a number (" + range.str() + ")");
  double value = 0.0;
  try {
    value = node_.as<double>();
  } catch (const YAML::Exception&) {
    fail("a number (" + range.str() + ")");
  }
  if (!std::isfinite(value) || value < min || value > max) fail(range.str());
  return value;
}

int YamlValue::asInt(int min, int max, const std::string& what) const {
  std::ostringstream range;
  range << what << ", an integer in [" << min << ", " << max << "]";
  if (!node_.IsScalar()) fail(range.str());
  long long value = 0;
  try {
    value = node_.as<long long>();
  } catch (const YAML::Exception&) {
    fail(range.str());
  }
  if (value < min || value > max) fail(range.str());
  return static_cast<int>(value);
}

bool YamlValue::asBool() const {
  if (!node_.IsScalar()) fail("true or false");
  try {
    return node_.as<bool>();
  } catch (const YAML::Exception&) {
    fail("true or false");
  }
}

std::string YamlValue::asString() const {
  if (!node_.IsScalar()) fail("a string");
  return node_.Scalar();
}

std::string YamlValue::asEnum(std::initializer_list<const char*> options) const {
  std::string list;
  for (const char* o : options) list += (list.empty() ? "" : " | ") + std::string(o);
  if (!node_.IsScalar()) fail("one of " + list);
  const std::string value = node_.Scalar();
  for (const char* o : options) {
    if (value == o) return value;
  }
  fail("one of " + list);
}

Eigen::Vector3d YamlValue::asVector3(const std::string& what) const {
  if (!node_.IsSequence() || node_.size() != 3) fail("a list of 3 numbers (" + what + ")");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    YamlValue element(node_[i], file_, path_ + "[" + std::to_string(i) + "]");
    v[i] = element.asDouble(-1e9, 1e9, what);
  }
  return v;
}

YamlMap YamlValue::asMap() const {
  if (!node_.IsMap()) fail("a map of keys");
  return YamlMap(node_, file_, path_);
}

std::vector<YamlValue> YamlValue::asSequence() const {
  if (!node_.IsSequence()) fail("a list");
  std::vector<YamlValue> out;
  for (std::size_t i = 0; i < node_.size(); ++i)
    out.emplace_back(node_[i], file_, path_ + "[" + std::to_string(i) + "]");
  return out;
}

YamlMap::YamlMap(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {
  if (!node_.IsMap()) {
    YamlValue(node_, file_, path_.empty() ? "<top level>" : path_).fail("a map of keys");
  }
}

std::string YamlMap::childPath(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

bool YamlMap::has(const std::string& key) const {
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) return true;
  }
  return false;
}

std::optional<YamlValue> YamlMap::find(const std::string& key) const {
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) {
      used_.push_back(key);
      return YamlValue(it->second, file_, childPath(key));
    }
  }
  return std::nullopt;
}

YamlValue YamlMap::get(const std::string& key) const {
  std::optional<YamlValue> v = find(key);
  if (!v) {
    throw ConfigError(where(file_, line()) + ": key '" + childPath(key) +
                      "': missing (required; see the preset files in config/scenarios for an example)");
  }
  return *v;
}

std::string YamlMap::soleKey() const {
  if (node_.size() != 1) {
    fail("expected a map with exactly one key (the element type), got " +
         std::to_string(node_.size()) + " keys");
  }
  const std::string key = node_.begin()->first.Scalar();
  return key;
}

void YamlMap::finish() const {
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : std::string("?");
    if (std::find(used_.begin(), used_.end(), key) == used_.end()) {
      throw ConfigError(where(file_, it->first.Mark().line + 1) + ": key '" + childPath(key) +
                        "': unknown key (misspelt, or not valid here)");
    }
  }
}

void YamlMap::fail(const std::string& message) const {
  throw ConfigError(where(file_, line()) + ": key '" + (path_.empty() ? "<top level>" : path_) +
                    "': " + message);
}

YamlMap loadYamlFile(const std::string& file) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(file);
  } catch (const YAML::BadFile&) {
    throw ConfigError(file + ": cannot open the file (expected a readable YAML file)");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(file + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  if (!root.IsMap()) throw ConfigError(file + ":1: expected a YAML map at the top level");
  return YamlMap(root, file, "");
}

}  // namespace raillomer::sim::detail
