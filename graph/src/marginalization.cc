#include "raillomer/graph/marginalization.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include "raillomer/graph/linearization.h"

namespace raillomer {

std::string MarginalizationReport::summary() const {
  std::ostringstream os;
  os << "marginalized " << marginalized_keys.size() << " blocks (dim " << marginalized_dim << ", rank "
     << marginalized_rank << ", condition " << marginalized_condition << ") from " << factors_absorbed
     << " factors; prior over " << kept_keys.size() << " blocks (dim " << prior_dim << ", rank " << prior_rank << ")";
  return os.str();
}

namespace {

// Pseudo-inverse of a symmetric PSD matrix; accumulates rank and the extreme kept eigenvalues.
Eigen::MatrixXd pseudoInverse(const Eigen::MatrixXd& A, double rel_threshold, int* rank, double* eig_min,
                              double* eig_max) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (A + A.transpose()));
  const Eigen::VectorXd& ev = es.eigenvalues();
  const double scale = std::max(ev.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min());
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(ev.size());
  for (int i = 0; i < ev.size(); ++i) {
    if (ev[i] > rel_threshold * scale) {
      inv[i] = 1.0 / ev[i];
      ++*rank;
      *eig_min = std::min(*eig_min, ev[i]);
      *eig_max = std::max(*eig_max, ev[i]);
    }
  }
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

MarginalizationResult marginalize(const std::vector<FactorPtr>& factors, const Values& values,
                                  const std::vector<Key>& marg_keys, const MarginalizationOptions& options) {
  MarginalizationResult result;
  MarginalizationReport& rep = result.report;
  const std::set<Key> marg(marg_keys.begin(), marg_keys.end());

  // 1. Factors touching the marginalized keys, and the kept keys they reach.
  std::vector<FactorPtr> touched;
  std::set<Key> kept_set;
  std::map<Key, std::set<Key>> neighbours;  // marginalized key -> every other key it shares a factor with
  for (const auto& f : factors) {
    bool hit = false;
    for (Key k : f->keys()) hit = hit || marg.count(k);
    if (!hit) continue;
    touched.push_back(f);
    for (Key k : f->keys()) {
      if (!marg.count(k)) kept_set.insert(k);
      if (marg.count(k))
        for (Key o : f->keys())
          if (o != k) neighbours[k].insert(o);
    }
  }
  rep.factors_absorbed = static_cast<int>(touched.size());
  rep.marginalized_keys = marg_keys;
  rep.kept_keys.assign(kept_set.begin(), kept_set.end());

  // 2. Split marginalized keys: D = mutually unconnected (block-diagonal in Hmm; small blocks
  //    first so landmarks land there), A = the rest.
  std::vector<Key> by_size(marg_keys.begin(), marg_keys.end());
  std::stable_sort(by_size.begin(), by_size.end(), [&](Key a, Key b) {
    return values.manifold(a)->TangentSize() < values.manifold(b)->TangentSize();
  });
  std::vector<Key> D, A;
  std::set<Key> in_d;
  for (Key k : by_size) {
    bool connected = false;
    for (Key o : neighbours[k]) connected = connected || in_d.count(o);
    if (connected) {
      A.push_back(k);
    } else {
      D.push_back(k);
      in_d.insert(k);
    }
  }

  KeyOrdering ord;
  for (Key k : D) ord.append(k, values.manifold(k)->TangentSize());
  for (Key k : A) ord.append(k, values.manifold(k)->TangentSize());
  const int n_m = ord.total;
  for (Key k : rep.kept_keys) ord.append(k, values.manifold(k)->TangentSize());
  const int n_k = ord.total - n_m;
  rep.marginalized_dim = n_m;
  rep.prior_dim = n_k;

  LinearSystem sys = linearize(touched, values, ord);
  Eigen::MatrixXd& H = sys.H;
  Eigen::VectorXd& g = sys.g;

  int rank = 0;
  double eig_min = std::numeric_limits<double>::infinity();
  double eig_max = 0.0;

  // 3. Eliminate each D block, touching only the keys it is connected to. One-dimensional blocks
  //    (inverse depths) take a scalar path without temporaries.
  Eigen::MatrixXd HpdDinv;
  for (Key d : D) {
    const int id = ord.index.at(d);
    const int od = ord.offsets[id];
    const int nd = ord.dims[id];
    std::vector<int> nb;
    for (Key o : neighbours[d]) nb.push_back(ord.index.at(o));
    if (nd == 1) {
      const double hdd = H(od, od);
      if (!(hdd > 0.0) || !std::isfinite(hdd)) continue;  // unconstrained (or broken): contributes nothing
      ++rank;
      eig_min = std::min(eig_min, hdd);
      eig_max = std::max(eig_max, hdd);
      const double inv = 1.0 / hdd;
      const double gd = g[od];
      // Column-major H: walk columns outside, rows inside (contiguous).
      for (int q : nb) {
        const int oq = ord.offsets[q];
        const int nq = ord.dims[q];
        for (int b = 0; b < nq; ++b) {
          const double coeff = inv * H(od, oq + b);
          if (coeff == 0.0) continue;
          for (int p : nb) {
            const int op = ord.offsets[p];
            const int np = ord.dims[p];
            H.col(oq + b).segment(op, np) -= coeff * H.col(od).segment(op, np);
          }
        }
      }
      for (int p : nb) {
        const int op = ord.offsets[p];
        const int np = ord.dims[p];
        g.segment(op, np) -= (inv * gd) * H.col(od).segment(op, np);
      }
      continue;
    }
    const Eigen::MatrixXd Dinv = pseudoInverse(H.block(od, od, nd, nd), options.rank_threshold, &rank, &eig_min, &eig_max);
    for (int p : nb) {
      const int op = ord.offsets[p];
      const int np = ord.dims[p];
      HpdDinv.noalias() = H.block(op, od, np, nd) * Dinv;
      g.segment(op, np).noalias() -= HpdDinv * g.segment(od, nd);
      for (int q : nb) {
        const int oq = ord.offsets[q];
        const int nq = ord.dims[q];
        H.block(op, oq, np, nq).noalias() -= HpdDinv * H.block(od, oq, nd, nq);
      }
    }
  }

  // 4. Eliminate the dense remainder A (the states of the marginalized frame).
  int n_d = 0;
  for (Key d : D) n_d += values.manifold(d)->TangentSize();
  const int n_a = n_m - n_d;  // ordering is [D, A, K]
  const int o_k = n_m;
  Eigen::MatrixXd Hs = H.block(o_k, o_k, n_k, n_k);
  Eigen::VectorXd gs = g.segment(o_k, n_k);
  if (n_a > 0) {
    const int oa = n_d;
    const Eigen::MatrixXd Ainv = pseudoInverse(H.block(oa, oa, n_a, n_a), options.rank_threshold, &rank, &eig_min, &eig_max);
    const Eigen::MatrixXd HkaAinv = H.block(o_k, oa, n_k, n_a) * Ainv;
    Hs.noalias() -= HkaAinv * H.block(oa, o_k, n_a, n_k);
    gs.noalias() -= HkaAinv * g.segment(oa, n_a);
  }
  rep.marginalized_rank = rank;
  rep.marginalized_condition = rank > 0 ? eig_max / eig_min : std::numeric_limits<double>::infinity();

  if (n_k == 0) return result;

  // 5. H* = J^T J by pivoted LDL^T: H* = P^T L Dg L^T P, J = sqrt(Dg) L^T P, r0 = sqrt(Dg)^-1 L^-1 P g*.
  Hs = 0.5 * (Hs + Hs.transpose()).eval();
  Eigen::LDLT<Eigen::MatrixXd> ldlt(Hs);
  const Eigen::VectorXd dg = ldlt.vectorD();
  const double dmax = std::max(dg.maxCoeff(), std::numeric_limits<double>::min());
  const Eigen::MatrixXd L = ldlt.matrixL();
  const Eigen::MatrixXd PtL = ldlt.transpositionsP().transpose() * L;  // P^T L
  Eigen::VectorXd Pg = ldlt.transpositionsP() * gs;
  const Eigen::VectorXd y = L.triangularView<Eigen::UnitLower>().solve(Pg);
  std::vector<int> rows;
  for (int i = 0; i < n_k; ++i)
    if (dg[i] > options.rank_threshold * dmax) rows.push_back(i);
  rep.prior_rank = static_cast<int>(rows.size());
  Eigen::MatrixXd J(rows.size(), n_k);
  Eigen::VectorXd r0(rows.size());
  for (size_t j = 0; j < rows.size(); ++j) {
    const double s = std::sqrt(dg[rows[j]]);
    J.row(j) = s * PtL.col(rows[j]).transpose();
    r0[j] = y[rows[j]] / s;
  }

  std::vector<ManifoldPtr> mans;
  std::vector<Eigen::VectorXd> x0;
  for (Key k : rep.kept_keys) {
    mans.push_back(values.manifold(k));
    x0.push_back(values.vector(k));
  }
  if (!rows.empty())
    result.prior = std::make_shared<MarginalizationPrior>(rep.kept_keys, std::move(mans), std::move(x0), std::move(J),
                                                          std::move(r0), options.first_estimate_jacobians);
  return result;
}

}  // namespace raillomer
