#pragma once
// Strict YAML access for scenario and rig files (private to sim/). Every accessor records the
// key it consumed; finish() rejects keys nobody asked for. Errors name file, line, key path and
// what was expected (ConfigError).
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>

#include "raillomer/sim/config_error.h"

namespace raillomer::sim::detail {

class YamlMap;

// Any node, with its file and key path, for error messages.
class YamlValue {
 public:
  YamlValue(YAML::Node node, std::string file, std::string path)
      : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

  const YAML::Node& node() const { return node_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }
  int line() const { return node_.Mark().line + 1; }

  [[noreturn]] void fail(const std::string& expected) const;
  // Like fail() but the message is complete (no "expected ..., got ...").
  [[noreturn]] void failMessage(const std::string& message) const;

  double asDouble(double min, double max, const std::string& what) const;
  int asInt(int min, int max, const std::string& what) const;
  bool asBool() const;
  std::string asString() const;
  std::string asEnum(std::initializer_list<const char*> options) const;
  Eigen::Vector3d asVector3(const std::string& what) const;
  bool isMap() const { return node_.IsMap(); }
  bool isSequence() const { return node_.IsSequence(); }
  bool isScalar() const { return node_.IsScalar(); }
  YamlMap asMap() const;
  std::vector<YamlValue> asSequence() const;

 private:
  std::string describe() const;
  YAML::Node node_;
  std::string file_;
  std::string path_;
};

class YamlMap {
 public:
  YamlMap(YAML::Node node, std::string file, std::string path);

  bool has(const std::string& key) const;
  YamlValue get(const std::string& key) const;  // required
  std::optional<YamlValue> find(const std::string& key) const;

  double getDouble(const std::string& key, double min, double max, const std::string& what) const {
    return get(key).asDouble(min, max, what);
  }
  int getInt(const std::string& key, int min, int max, const std::string& what) const {
    return get(key).asInt(min, max, what);
  }
  std::string getString(const std::string& key) const { return get(key).asString(); }
  std::string getEnum(const std::string& key, std::initializer_list<const char*> options) const {
    return get(key).asEnum(options);
  }
  bool getBool(const std::string& key) const { return get(key).asBool(); }
  YamlMap getMap(const std::string& key) const { return get(key).asMap(); }

  // The only key of a one-key map (`- {straight: {...}}` style); consumes it.
  std::string soleKey() const;

  // Throws for every key that was not read (unknown or misspelt keys).
  void finish() const;

  int line() const { return node_.Mark().line + 1; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const std::string& message) const;

 private:
  std::string childPath(const std::string& key) const;
  YAML::Node node_;
  std::string file_;
  std::string path_;
  mutable std::vector<std::string> used_;
};

// Loads a whole file; parse errors become ConfigError with file and line.
YamlMap loadYamlFile(const std::string& file);

}  // namespace raillomer::sim::detail
