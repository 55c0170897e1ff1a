#include "raillomer/graph/ceres_adapter.h"

#include <vector>

#include <Eigen/Core>

namespace raillomer {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

class KernelLoss final : public ceres::LossFunction {
 public:
  explicit KernelLoss(RobustKernelPtr kernel) : kernel_(std::move(kernel)) {}
  void Evaluate(double s, double rho[3]) const override { kernel_->evaluate(s, rho); }

 private:
  RobustKernelPtr kernel_;
};

// Per-thread scratch for tangent Jacobians and MinusJacobians: sized on first use, then reused,
// so Evaluate does not allocate in steady state and stays safe under Ceres' threads.
struct Scratch {
  std::vector<double> tangent;  // residualDim x tangent, for one block at a time
  std::vector<double> minus;    // tangent x ambient
  std::vector<double*> ptrs;
};
thread_local Scratch t_scratch;

}  // namespace

FactorCostFunction::FactorCostFunction(std::shared_ptr<const Factor> factor) : factor_(std::move(factor)) {
  set_num_residuals(factor_->residualDim());
  for (int i = 0; i < factor_->numBlocks(); ++i) {
    mutable_parameter_block_sizes()->push_back(factor_->ambientDim(i));
    max_tangent_ = std::max(max_tangent_, factor_->tangentDim(i));
  }
}

bool FactorCostFunction::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Factor& f = *factor_;
  const int nr = f.residualDim();
  const int nb = f.numBlocks();
  if (!jacobians) return f.evaluateWhitened(parameters, residuals, nullptr);

  // Tangent Jacobians go to scratch (one contiguous slab per block); Euclidean blocks write
  // straight into Ceres' buffer since there ambient == tangent and MinusJacobian == I.
  Scratch& s = t_scratch;
  int total = 0;
  for (int i = 0; i < nb; ++i)
    if (jacobians[i] && !f.manifold(i).isEuclidean()) total += nr * f.tangentDim(i);
  if (static_cast<int>(s.tangent.size()) < total) s.tangent.resize(total);
  s.ptrs.assign(nb, nullptr);
  int offset = 0;
  for (int i = 0; i < nb; ++i) {
    if (!jacobians[i]) continue;
    if (f.manifold(i).isEuclidean()) {
      s.ptrs[i] = jacobians[i];
    } else {
      s.ptrs[i] = s.tangent.data() + offset;
      offset += nr * f.tangentDim(i);
    }
  }
  if (!f.evaluateWhitened(parameters, residuals, s.ptrs.data())) return false;

  for (int i = 0; i < nb; ++i) {
    if (!jacobians[i] || f.manifold(i).isEuclidean()) continue;
    const int nt = f.tangentDim(i);
    const int na = f.ambientDim(i);
    if (static_cast<int>(s.minus.size()) < nt * na) s.minus.resize(nt * na);
    if (!f.manifold(i).MinusJacobian(parameters[i], s.minus.data())) return false;
    Eigen::Map<RowMat>(jacobians[i], nr, na).noalias() =
        Eigen::Map<const RowMat>(s.ptrs[i], nr, nt) * Eigen::Map<const RowMat>(s.minus.data(), nt, na);
  }
  return true;
}

ceres::LossFunction* lossFunctionFor(const Factor& factor) {
  if (!factor.robust()) return nullptr;
  return new KernelLoss(factor.robust());
}

}  // namespace raillomer
