#pragma once
// Solver settings (from the YAML config) and the summary of a solve. Kept free of Ceres
// headers; graph.cc maps them onto ceres::Solver::Options.
#include <string>

namespace raillomer {

enum class LinearSolver { DenseQR, DenseNormalCholesky, DenseSchur, SparseNormalCholesky, SparseSchur, IterativeSchur };

// "DENSE_SCHUR" -> LinearSolver::DenseSchur; false for an unknown name.
bool parseLinearSolver(const std::string& name, LinearSolver* out);
std::string linearSolverName(LinearSolver s);

struct SolverOptions {
  LinearSolver linear_solver = LinearSolver::DenseSchur;
  int max_iterations = 10;           // Levenberg-Marquardt iterations
  double max_time_s = 1.0;           // wall-clock cap per solve, s
  int threads = 1;
  double function_tolerance = 1e-6;  // relative cost decrease to stop
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  bool verbose = false;
};

struct SolveSummary {
  double initial_cost = 0.0;  // 1/2 sum rho(|r_w|^2)
  double final_cost = 0.0;
  int iterations = 0;
  bool usable = false;        // Ceres: a solution was found (converged or hit a cap)
  bool converged = false;
  double time_s = 0.0;
  int residual_blocks = 0;
  int parameter_blocks = 0;
  std::string termination;    // Ceres' message
  std::string report;         // one-line brief report
};

}  // namespace raillomer
