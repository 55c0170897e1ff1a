#pragma once
// Error thrown when a scenario or rig YAML file is malformed: the message names the file, the
// line (1-based), the key path and what was expected, e.g.
//   config/scenarios/x.yaml:12: key 'line.horizontal[2].radius_m': expected a number >= 150 m, got 90
#include <stdexcept>
#include <string>

namespace raillomer::sim {

class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace raillomer::sim
