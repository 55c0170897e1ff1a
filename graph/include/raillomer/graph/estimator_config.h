#pragma once
// Estimator configuration from YAML (graph core, item 6): the enabled factor families with their
// noise models, robust kernels and parameters, the sliding-window size and the solver options.
// The file is validated against a FactorRegistry and nothing falls back to a default: an
// unknown family or key, a missing key, a wrong type or an out-of-range value throws ConfigError
// naming the file, the line, the full key path and what was expected. Annotated example:
// config/graph_example.yaml. Schema (every key required unless marked optional):
//
//   window:
//     size: 10                      # keyframes in the sliding window, integer >= 2
//     first_estimate_jacobians: false
//   solver:
//     linear_solver: DENSE_SCHUR    # DENSE_QR | DENSE_NORMAL_CHOLESKY | DENSE_SCHUR |
//                                   # SPARSE_NORMAL_CHOLESKY | SPARSE_SCHUR | ITERATIVE_SCHUR
//     max_iterations: 10            # integer >= 1
//     max_time_s: 0.05              # wall-clock cap per solve, s, > 0
//     threads: 2                    # integer >= 1
//   factors:                        # family name (registered) -> settings; families not listed
//     gnss_position:                # are disabled (enabled() is false, family() throws)
//       enabled: true
//       noise: {type: diagonal, sigmas: [1.5, 1.5, 3.0]}  # residual units (m, rad, px, ...)
//          # or {type: isotropic, sigma: s} or {type: covariance, matrix: [row-major n*n, SPD]}
//          # n = the family's residual_dim; sigmas finite and > 0
//       robust: {type: huber, scale: 2.0}  # none | huber | cauchy | tukey; scale > 0 in whitened
//                                          # units (sigmas); no scale for none
//       params: {lever_arm_m: [0.0, 0.0, 1.2]}  # the family's ParamSpecs; optional when the
//                                               # family has no required parameter
//
// Scalars are strict: numbers must be unquoted, integers must not have a fraction, booleans
// are true/false (YAML 1.1's yes/no/on/off are rejected), duplicate keys are errors.
// The solver tolerances and verbosity are not part of the schema: they keep SolverOptions'
// documented values (solver_options.h).
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/graph/errors.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/registry.h"
#include "raillomer/graph/robust_kernel.h"
#include "raillomer/graph/solver_options.h"

namespace raillomer {

// Settings of one factor family.
struct FamilyConfig {
  std::string name;
  bool enabled = false;
  NoiseModelPtr noise;    // dimension = the family's residual_dim; null for families whose noise
                          // comes from their measurement (FactorFamily::noise_from_measurement)
  RobustKernelPtr robust; // nullptr for {type: none}
  std::map<std::string, Eigen::VectorXd> params;  // the parameters given (size = ParamSpec::size)
  std::string source;     // file (or source name) and 1-based line of the family's entry,
  int line = 0;           // for the errors below

  bool hasParam(const std::string& param_name) const { return params.count(param_name) > 0; }
  // A scalar parameter. Throws ConfigError if it was not given or is a vector.
  double param(const std::string& param_name) const;
  // A parameter of any size. Throws ConfigError if it was not given.
  Eigen::VectorXd paramVector(const std::string& param_name) const;
};

struct EstimatorConfig {
  std::string source;  // path or source name the config was read from
  int window_size = 0; // keyframes
  bool first_estimate_jacobians = false;
  SolverOptions solver;
  std::map<std::string, FamilyConfig> families;  // the families listed under `factors:`
  std::vector<std::string> registered_families;  // names in the registry it was checked against

  // True when `family_name` is listed and enabled. Throws std::invalid_argument when the name
  // is not a registered family (a typo in code must not read as "disabled").
  bool enabled(const std::string& family_name) const;
  // The settings of a listed family (enabled or not). Throws ConfigError naming the family and
  // the source when it is not listed under `factors:`.
  const FamilyConfig& family(const std::string& family_name) const;
  // Names of the enabled families, sorted.
  std::vector<std::string> enabledFamilies() const;
  // Multi-line human-readable summary (window, solver, every family with noise and kernel).
  std::string summary() const;

  // Parses YAML text; `source_name` stands for the file name in errors.
  static EstimatorConfig fromString(const std::string& yaml_text, const std::string& source_name,
                                    const FactorRegistry& registry);
};

// Reads and validates the YAML file at `path`. Throws ConfigError on a missing or unreadable
// file, a YAML syntax error and every schema violation.
EstimatorConfig loadEstimatorConfig(const std::string& path, const FactorRegistry& registry);

}  // namespace raillomer
