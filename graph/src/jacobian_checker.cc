#include "raillomer/graph/jacobian_checker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

namespace raillomer {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void merge(BlockJacobianError& into, const BlockJacobianError& e) {
  if (e.max_abs_error > into.max_abs_error) {
    into.max_abs_error = e.max_abs_error;
    into.worst_row = e.worst_row;
    into.worst_col = e.worst_col;
    into.analytic = e.analytic;
    into.numeric = e.numeric;
  }
  into.max_rel_error = std::max(into.max_rel_error, e.max_rel_error);
  into.ok = into.ok && e.ok;
}

}  // namespace

JacobianCheckReport checkJacobians(const Factor& factor, const std::vector<const double*>& parameters,
                                   const JacobianCheckOptions& options) {
  JacobianCheckReport report;
  report.factor_name = factor.name();
  report.points = 1;
  const int nr = factor.residualDim();
  const int nb = factor.numBlocks();
  if (static_cast<int>(parameters.size()) != nb) {
    report.ok = report.evaluated = false;
    return report;
  }

  std::vector<RowMat> analytic(nb);
  std::vector<double*> jac_ptrs(nb);
  for (int i = 0; i < nb; ++i) {
    analytic[i].setZero(nr, factor.tangentDim(i));
    jac_ptrs[i] = analytic[i].data();
  }
  Eigen::VectorXd r0(nr);
  if (!factor.evaluate(parameters.data(), r0.data(), jac_ptrs.data())) {
    report.ok = report.evaluated = false;
    return report;
  }

  std::vector<const double*> perturbed = parameters;
  Eigen::VectorXd rp(nr), rm(nr);
  for (int i = 0; i < nb; ++i) {
    const Manifold& m = factor.manifold(i);
    const int nt = m.TangentSize();
    std::vector<double> xp(m.AmbientSize()), xm(m.AmbientSize()), d(nt, 0.0);
    RowMat numeric(nr, nt);
    for (int k = 0; k < nt; ++k) {
      d[k] = options.step;
      m.Plus(parameters[i], d.data(), xp.data());
      d[k] = -options.step;
      m.Plus(parameters[i], d.data(), xm.data());
      d[k] = 0.0;
      perturbed[i] = xp.data();
      const bool okp = factor.evaluate(perturbed.data(), rp.data(), nullptr);
      perturbed[i] = xm.data();
      const bool okm = factor.evaluate(perturbed.data(), rm.data(), nullptr);
      perturbed[i] = parameters[i];
      if (!okp || !okm) {
        report.ok = report.evaluated = false;
        return report;
      }
      numeric.col(k) = (rp - rm) / (2.0 * options.step);
    }
    BlockJacobianError e;
    e.block = i;
    e.key = factor.key(i);
    for (int r = 0; r < nr; ++r) {
      for (int c = 0; c < nt; ++c) {
        const double a = analytic[i](r, c);
        const double n = numeric(r, c);
        // A NaN/Inf on either side is an error of infinite size: NaN compares false with any
        // tolerance, so without this a non-finite numeric column would pass as "OK".
        const bool finite = std::isfinite(a) && std::isfinite(n);
        const double abs_err = finite ? std::abs(a - n) : std::numeric_limits<double>::infinity();
        const double mag = finite ? std::max(std::abs(a), std::abs(n)) : 0.0;
        const double rel_err = !finite ? std::numeric_limits<double>::infinity() : mag > 0.0 ? abs_err / mag : 0.0;
        if (!finite || abs_err > options.abs_tol + options.rel_tol * mag) e.ok = false;
        if (abs_err > e.max_abs_error || e.worst_row < 0) {
          e.max_abs_error = abs_err;
          e.worst_row = r;
          e.worst_col = c;
          e.analytic = a;
          e.numeric = n;
        }
        e.max_rel_error = std::max(e.max_rel_error, rel_err);
      }
    }
    report.ok = report.ok && e.ok;
    report.blocks.push_back(e);
  }
  return report;
}

JacobianCheckReport checkJacobians(const Factor& factor, const Values& values, const JacobianCheckOptions& options) {
  std::vector<const double*> params;
  for (Key k : factor.keys()) params.push_back(values.data(k));
  return checkJacobians(factor, params, options);
}

JacobianCheckReport checkJacobiansAtRandomPoints(const Factor& factor, const std::vector<Eigen::VectorXd>& base,
                                                 const std::vector<double>& tangent_sigma, int count,
                                                 std::uint64_t seed, const JacobianCheckOptions& options) {
  JacobianCheckReport total;
  total.factor_name = factor.name();
  const int nb = factor.numBlocks();
  if (static_cast<int>(base.size()) != nb || static_cast<int>(tangent_sigma.size()) != nb) {
    total.ok = total.evaluated = false;
    return total;
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::VectorXd> point(nb);
  std::vector<const double*> params(nb);
  for (int p = 0; p < count; ++p) {
    for (int i = 0; i < nb; ++i) {
      const Manifold& m = factor.manifold(i);
      Eigen::VectorXd d(m.TangentSize());
      for (int k = 0; k < d.size(); ++k) d[k] = tangent_sigma[i] * normal(rng);
      point[i].resize(m.AmbientSize());
      m.Plus(base[i].data(), d.data(), point[i].data());
      params[i] = point[i].data();
    }
    const JacobianCheckReport r = checkJacobians(factor, params, options);
    total.points++;
    if (!r.evaluated) {
      total.ok = total.evaluated = false;
      continue;
    }
    if (total.blocks.empty()) {
      total.blocks = r.blocks;
    } else {
      for (int i = 0; i < nb; ++i) merge(total.blocks[i], r.blocks[i]);
    }
    total.ok = total.ok && r.ok;
  }
  return total;
}

std::string JacobianCheckReport::summary() const {
  std::ostringstream os;
  os << "Jacobian check of " << factor_name << " at " << points << " point(s): " << (ok ? "OK" : "FAILED");
  if (!evaluated) os << " (factor refused to evaluate)";
  for (const auto& b : blocks) {
    os << "\n  block " << b.block << " (" << keyString(b.key) << "): max abs " << b.max_abs_error << ", max rel "
       << b.max_rel_error << ", worst entry (" << b.worst_row << "," << b.worst_col << ") analytic " << b.analytic
       << " numeric " << b.numeric << (b.ok ? "" : "  <-- WRONG");
  }
  return os.str();
}

}  // namespace raillomer
