#include "raillomer/graph/linearization.h"

#include <Eigen/Cholesky>
#include <stdexcept>

namespace raillomer {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void KeyOrdering::append(Key k, int dim) {
  if (contains(k)) throw std::invalid_argument("KeyOrdering: duplicate key " + keyString(k));
  index[k] = static_cast<int>(keys.size());
  keys.push_back(k);
  offsets.push_back(total);
  dims.push_back(dim);
  total += dim;
}

KeyOrdering makeOrdering(const std::vector<Key>& keys, const Values& values) {
  KeyOrdering o;
  for (Key k : keys) o.append(k, values.manifold(k)->TangentSize());
  return o;
}

LinearSystem linearize(const std::vector<FactorPtr>& factors, const Values& values, const KeyOrdering& ordering) {
  LinearSystem sys;
  sys.H.setZero(ordering.total, ordering.total);
  sys.g.setZero(ordering.total);
  std::vector<const double*> params;
  std::vector<double> jbuf;   // block i's row-major Jacobian at jbuf[nr * col[i]]
  std::vector<double*> jptr;
  std::vector<int> pos, col;
  Eigen::VectorXd r;
  Eigen::MatrixXd Jfull, JtJ;
  for (const auto& f : factors) {
    const int nb = f->numBlocks();
    const int nr = f->residualDim();
    params.resize(nb);
    jptr.resize(nb);
    pos.resize(nb);
    col.resize(nb + 1);
    col[0] = 0;
    for (int i = 0; i < nb; ++i) {
      auto it = ordering.index.find(f->key(i));
      if (it == ordering.index.end())
        throw std::invalid_argument("linearize: " + f->name() + " touches " + keyString(f->key(i)) +
                                    ", which is not in the ordering");
      pos[i] = it->second;
      params[i] = values.data(f->key(i));
      col[i + 1] = col[i] + f->tangentDim(i);
    }
    if (jbuf.size() < static_cast<size_t>(nr * col[nb])) jbuf.resize(nr * col[nb]);
    for (int i = 0; i < nb; ++i) jptr[i] = jbuf.data() + nr * col[i];
    r.resize(nr);
    if (!f->evaluateWhitened(params.data(), r.data(), jptr.data()))
      throw std::runtime_error("linearize: " + f->name() + " failed to evaluate");
    if (f->robust()) {
      const RobustKernel::Correction c = f->robust()->correction(r.data(), nr);
      for (int i = 0; i < nb; ++i) c.applyJacobian(r.data(), nr, jptr[i], f->tangentDim(i));
      c.applyResidual(r.data(), nr);
      sys.cost += 0.5 * c.rho;
    } else {
      sys.cost += 0.5 * r.squaredNorm();
    }
    // One symmetric product for the whole factor, then scattered block by block.
    Jfull.resize(nr, col[nb]);
    for (int i = 0; i < nb; ++i)
      Jfull.middleCols(col[i], col[i + 1] - col[i]) = Eigen::Map<const RowMat>(jptr[i], nr, col[i + 1] - col[i]);
    JtJ.setZero(col[nb], col[nb]);
    JtJ.selfadjointView<Eigen::Lower>().rankUpdate(Jfull.transpose());
    JtJ.triangularView<Eigen::StrictlyUpper>() = JtJ.transpose();  // complete the diagonal blocks
    const Eigen::VectorXd Jtr = Jfull.transpose() * r;
    for (int a = 0; a < nb; ++a) {
      const int oa = ordering.offsets[pos[a]];
      const int da = ordering.dims[pos[a]];
      sys.g.segment(oa, da) += Jtr.segment(col[a], da);
      for (int b = 0; b <= a; ++b) {
        const int ob = ordering.offsets[pos[b]];
        const int db = ordering.dims[pos[b]];
        sys.H.block(oa, ob, da, db) += JtJ.block(col[a], col[b], da, db);  // lower triangle of JtJ
        if (b != a) sys.H.block(ob, oa, db, da) += JtJ.block(col[a], col[b], da, db).transpose();
      }
    }
  }
  return sys;
}

Eigen::MatrixXd marginalCovariance(const std::vector<FactorPtr>& factors, const Values& values,
                                   const std::vector<Key>& all_keys, const std::vector<Key>& keys) {
  const KeyOrdering o = makeOrdering(all_keys, values);
  const LinearSystem sys = linearize(factors, values, o);
  Eigen::LDLT<Eigen::MatrixXd> ldlt(sys.H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive())
    throw std::runtime_error("marginalCovariance: information matrix is not positive definite");
  int n = 0;
  for (Key k : keys) n += o.dims[o.index.at(k)];
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(o.total, n);
  int c = 0;
  for (Key k : keys) {
    const int idx = o.index.at(k);
    for (int d = 0; d < o.dims[idx]; ++d) E(o.offsets[idx] + d, c++) = 1.0;
  }
  const Eigen::MatrixXd X = ldlt.solve(E);
  return E.transpose() * X;
}

}  // namespace raillomer
