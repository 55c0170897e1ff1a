#pragma once
// Error plots with gnuplot: trajectory top view coloured by translation error, and error versus
// distance travelled. Writes data files and a .gp script into a folder, then runs gnuplot.
#include <string>

#include "raillomer/eval/metrics.h"

namespace raillomer::eval {

struct PlotFiles {
  std::string trajectory_png;  // DIR/trajectory_top_view.png
  std::string error_png;       // DIR/error_vs_distance.png
  std::string script;          // DIR/plots.gp
};

// Creates dir if needed. Uses the pngcairo terminal when gnuplot has it, else png. Throws
// EvaluationError when gnuplot is not on PATH (install gnuplot-nox) or fails (its exit code
// and the script path are in the message).
PlotFiles writeErrorPlots(const std::string& dir, const AteResult& ate, const std::string& title);

}  // namespace raillomer::eval
