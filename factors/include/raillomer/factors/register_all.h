#pragma once
// Registers every factor family the factors module provides in a FactorRegistry, so that an
// estimator YAML (graph/estimator_config.h, config/graph_example.yaml) can enable, weight and
// parameterize them by name:
//   FactorRegistry registry;
//   factors::registerAll(registry);
//   const EstimatorConfig cfg = loadEstimatorConfig("config/graph_example.yaml", registry);
// Families today: gnss_position (3), between_pose (6). Each new factor adds its entry in
// register_all.cc with the paper equation it implements and its parameters.
#include "raillomer/graph/registry.h"

namespace raillomer::factors {

// Adds the families below to `registry`. Throws std::invalid_argument if one of them is already
// registered there (call it once per registry).
void registerAll(FactorRegistry& registry);

}  // namespace raillomer::factors
