#pragma once
// Preview plots of a scenario, drawn with gnuplot (a generated .gp script and data files in the
// output folder): track plan (tunnels, stations), track profile (curvature, cant, grade,
// elevation, tunnels marked), speed profile, and the sensor error time series (IMU biases,
// odometer scale and slip, GNSS error with outliers and tunnel outages).
#include <string>
#include <vector>

#include "raillomer/sim/scenario.h"

namespace raillomer::sim {

// Writes the PNGs (and their .dat/.gp sources) into dir and returns the PNG paths. Throws
// std::runtime_error when gnuplot is not installed (the message says how to install it) or
// when it fails.
std::vector<std::string> writePreview(const Scenario& scenario, const std::string& dir);

// Full path of an executable found in PATH, or "" when absent.
std::string findInPath(const std::string& program);

}  // namespace raillomer::sim
