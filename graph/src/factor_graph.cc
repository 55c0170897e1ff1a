#include "raillomer/graph/factor_graph.h"

#include <ceres/problem.h>
#include <ceres/solver.h>

#include <stdexcept>
#include <vector>

#include "raillomer/graph/ceres_adapter.h"

namespace raillomer {

namespace {
ceres::LinearSolverType toCeres(LinearSolver s) {
  switch (s) {
    case LinearSolver::DenseQR: return ceres::DENSE_QR;
    case LinearSolver::DenseNormalCholesky: return ceres::DENSE_NORMAL_CHOLESKY;
    case LinearSolver::DenseSchur: return ceres::DENSE_SCHUR;
    case LinearSolver::SparseNormalCholesky: return ceres::SPARSE_NORMAL_CHOLESKY;
    case LinearSolver::SparseSchur: return ceres::SPARSE_SCHUR;
    case LinearSolver::IterativeSchur: return ceres::ITERATIVE_SCHUR;
  }
  return ceres::DENSE_QR;
}

struct Entry {
  const char* name;
  LinearSolver value;
};
constexpr Entry kSolvers[] = {{"DENSE_QR", LinearSolver::DenseQR},
                              {"DENSE_NORMAL_CHOLESKY", LinearSolver::DenseNormalCholesky},
                              {"DENSE_SCHUR", LinearSolver::DenseSchur},
                              {"SPARSE_NORMAL_CHOLESKY", LinearSolver::SparseNormalCholesky},
                              {"SPARSE_SCHUR", LinearSolver::SparseSchur},
                              {"ITERATIVE_SCHUR", LinearSolver::IterativeSchur}};
}  // namespace

bool parseLinearSolver(const std::string& name, LinearSolver* out) {
  for (const auto& e : kSolvers) {
    if (name == e.name) {
      *out = e.value;
      return true;
    }
  }
  return false;
}

std::string linearSolverName(LinearSolver s) {
  for (const auto& e : kSolvers)
    if (e.value == s) return e.name;
  return "?";
}

void FactorGraph::add(FactorPtr factor) {
  if (!factor) throw std::invalid_argument("FactorGraph::add: null factor");
  factors_.push_back(std::move(factor));
}

double FactorGraph::cost(const Values& values) const {
  double total = 0.0;
  std::vector<const double*> params;
  std::vector<double> r;
  for (const auto& f : factors_) {
    params.clear();
    for (Key k : f->keys()) params.push_back(values.data(k));
    r.resize(f->residualDim());
    if (!f->evaluateWhitened(params.data(), r.data(), nullptr))
      throw std::runtime_error("FactorGraph::cost: factor failed to evaluate");
    double s = 0.0;
    for (double v : r) s += v * v;
    if (f->robust()) {
      double rho[3];
      f->robust()->evaluate(s, rho);
      s = rho[0];
    }
    total += 0.5 * s;
  }
  return total;
}

SolveSummary FactorGraph::solve(Values& values, const SolverOptions& options) const {
  ceres::Problem::Options popts;
  popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // Values keeps them alive
  popts.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  popts.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(popts);

  std::vector<double*> params;
  for (const auto& f : factors_) {
    params.clear();
    for (int i = 0; i < f->numBlocks(); ++i) {
      const Key k = f->key(i);
      if (!values.exists(k))
        throw std::invalid_argument("FactorGraph::solve: " + f->name() + " names missing key " + keyString(k));
      const Manifold& m = *values.manifold(k);
      if (m.AmbientSize() != f->ambientDim(i) || m.TangentSize() != f->tangentDim(i) || m.name() != f->manifold(i).name())
        throw std::invalid_argument("FactorGraph::solve: " + f->name() + " expects a " + f->manifold(i).name() +
                                    " block for " + keyString(k) + ", values hold a " + m.name());
      double* x = values.data(k);
      if (!problem.HasParameterBlock(x)) {
        problem.AddParameterBlock(x, m.AmbientSize(), const_cast<Manifold*>(&m));
        if (values.isConstant(k)) problem.SetParameterBlockConstant(x);
      }
      params.push_back(x);
    }
    problem.AddResidualBlock(newCostFunction(f), lossFunctionFor(*f), params);
  }

  ceres::Solver::Options so;
  so.linear_solver_type = toCeres(options.linear_solver);
  so.max_num_iterations = options.max_iterations;
  so.max_solver_time_in_seconds = options.max_time_s;
  so.num_threads = options.threads;
  so.function_tolerance = options.function_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.minimizer_progress_to_stdout = options.verbose;
  so.logging_type = options.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  if (so.linear_solver_type == ceres::SPARSE_NORMAL_CHOLESKY || so.linear_solver_type == ceres::SPARSE_SCHUR)
    so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;

  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);

  SolveSummary s;
  s.initial_cost = cs.initial_cost;
  s.final_cost = cs.final_cost;
  s.iterations = static_cast<int>(cs.iterations.size()) - 1;
  s.usable = cs.IsSolutionUsable();
  s.converged = cs.termination_type == ceres::CONVERGENCE;
  s.time_s = cs.total_time_in_seconds;
  s.residual_blocks = cs.num_residual_blocks;
  s.parameter_blocks = cs.num_parameter_blocks;
  s.termination = cs.message;
  s.report = cs.BriefReport();
  return s;
}

}  // namespace raillomer
