#pragma once
// Factor registry (graph core, item 6): factor families register by name, with their residual
// dimension, the paper equation they implement and the parameters a configuration may give
// them. The YAML estimator configuration (estimator_config.h) is validated against it: a family
// name that is not registered, a noise model of the wrong size or a parameter out of range is
// an error naming the file, line and key.
//
// FactorRegistry is an ordinary object that the application builds and passes around (e.g.
// `FactorRegistry reg; factors::registerAll(reg);`), never a global: tests and research code can
// build their own registries with extra or fewer families.
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace raillomer {

// One parameter a factor family accepts in its `params:` mapping.
struct ParamSpec {
  std::string name;  // YAML key, with its unit in the name where it has one ("lever_arm_m")
  int size = 1;      // 1 = scalar, n = list of n numbers
  double min = -std::numeric_limits<double>::infinity();  // inclusive bounds on every element
  double max = std::numeric_limits<double>::infinity();
  bool required = true;  // a required parameter must be present in the config
  std::string unit;      // for messages and docs, e.g. "m"
  std::string description;  // what it is and why the bounds are what they are
};

// A factor family: every factor of one kind (e.g. all GNSS position factors).
struct FactorFamily {
  std::string name;       // "gnss_position"; lower case letters, digits and '_'
  int residual_dim = 0;   // rows of the residual, = size of its noise model
  // True when the factor's noise model comes from its measurement (e.g. the preintegration's
  // propagated covariance): the config then must NOT give a `noise` entry for it.
  bool noise_from_measurement = false;
  std::string description;  // the residual and the paper equation it implements
  std::vector<ParamSpec> params;

  // The spec of parameter `param`, or nullptr.
  const ParamSpec* findParam(const std::string& param) const;
};

class FactorRegistry {
 public:
  // Registers a family. Throws std::invalid_argument when the name is already registered, the
  // name is empty or not [a-z0-9_]+, residual_dim < 1, or a ParamSpec is invalid (empty or
  // duplicate name, size < 1, min > max or NaN bounds).
  void add(FactorFamily family);

  // The family called `name`, or nullptr.
  const FactorFamily* find(const std::string& name) const;
  // The family called `name`; throws std::out_of_range naming the registered families.
  const FactorFamily& get(const std::string& name) const;
  bool contains(const std::string& name) const { return find(name) != nullptr; }

  // Registered names in lexicographic order.
  std::vector<std::string> names() const;
  // "between_pose, gnss_position" (for messages).
  std::string namesJoined(const std::string& separator = ", ") const;
  int size() const { return static_cast<int>(families_.size()); }

 private:
  std::map<std::string, FactorFamily> families_;
};

}  // namespace raillomer
