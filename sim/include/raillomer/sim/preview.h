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

// Sensor previews (issue 5): one LiDAR frame (at the first time the run reaches half its top
// speed) rendered top-down and side-on in the vehicle frame, coloured by height (gnuplot PNGs),
// and camera frames at the same time by day and by night, plus one inside the first tunnel the
// run passes through (camera_tunnel.png; left out, and said in `notes`, when the run has none).
// Returns the PNG paths; throws like writePreview.
std::vector<std::string> writeSensorPreview(const Scenario& scenario, const std::string& dir,
                                            std::vector<std::string>* notes = nullptr);

// Checks that gnuplot is installed (else throws std::runtime_error saying how to install it),
// creates dir, and returns gnuplot's full path.
std::string preparePreview(const std::string& dir);

// Full path of an executable found in PATH, or "" when absent.
std::string findInPath(const std::string& program);

}  // namespace raillomer::sim
