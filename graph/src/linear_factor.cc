#include "raillomer/graph/linear_factor.h"

#include <stdexcept>

namespace raillomer {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

LinearFactor::LinearFactor(std::string name, std::vector<Key> keys, std::vector<ManifoldPtr> manifolds,
                           std::vector<Eigen::VectorXd> x0, Eigen::MatrixXd J, Eigen::VectorXd r0, bool fej,
                           NoiseModelPtr noise)
    : Factor(std::move(keys), std::move(manifolds), static_cast<int>(J.rows()), std::move(noise)),
      name_(std::move(name)), x0_(std::move(x0)), J_(std::move(J)), r0_(std::move(r0)), fej_(fej) {
  if (static_cast<int>(x0_.size()) != numBlocks())
    throw std::invalid_argument(name_ + ": one linearization point per block expected");
  int off = 0;
  for (int i = 0; i < numBlocks(); ++i) {
    if (x0_[i].size() != ambientDim(i)) throw std::invalid_argument(name_ + ": linearization point of wrong size");
    offsets_.push_back(off);
    off += tangentDim(i);
  }
  if (J_.cols() != off) throw std::invalid_argument(name_ + ": J has " + std::to_string(J_.cols()) +
                                                    " columns for a tangent dimension of " + std::to_string(off));
  if (r0_.size() != J_.rows()) throw std::invalid_argument(name_ + ": r0 and J disagree in rows");
}

bool LinearFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  // Fixed-capacity scratch on the stack for one block's Minus and its Jacobian (tangent <= 16
  // for every manifold here; larger blocks fall back to the heap).
  constexpr int kMax = 16;
  double dx_buf[kMax];
  double dj_buf[kMax * kMax];
  Eigen::Map<Eigen::VectorXd> r(residual, J_.rows());
  r = r0_;
  for (int i = 0; i < numBlocks(); ++i) {
    const int nt = tangentDim(i);
    Eigen::VectorXd heap_dx;
    double* dx = dx_buf;
    if (nt > kMax) {
      heap_dx.resize(nt);
      dx = heap_dx.data();
    }
    manifold(i).Minus(parameters[i], x0_[i].data(), dx);
    r.noalias() += J_.middleCols(offsets_[i], nt) * Eigen::Map<const Eigen::VectorXd>(dx, nt);
    if (jacobians && jacobians[i]) {
      Eigen::Map<RowMat> Ji(jacobians[i], J_.rows(), nt);
      if (fej_ || manifold(i).isEuclidean()) {
        Ji = J_.middleCols(offsets_[i], nt);
      } else {
        RowMat heap_dj;
        double* dj = dj_buf;
        if (nt > kMax) {
          heap_dj.resize(nt, nt);
          dj = heap_dj.data();
        }
        manifold(i).minusJacobianWrtFirst(parameters[i], x0_[i].data(), dj);
        Ji.noalias() = J_.middleCols(offsets_[i], nt) * Eigen::Map<const RowMat>(dj, nt, nt);
      }
    }
  }
  return true;
}

}  // namespace raillomer
