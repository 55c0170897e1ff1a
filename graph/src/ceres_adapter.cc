#include "raillomer/graph/ceres_adapter.h"

#include <algorithm>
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
    all_euclidean_ = all_euclidean_ && factor_->manifold(i).isEuclidean();
    const Manifold* m = &factor_->manifold(i);
    block_kind_.push_back(dynamic_cast<const PoseManifold*>(m) ? 1 : dynamic_cast<const RotationManifold*>(m) ? 2 : 0);
  }
}

namespace {

// The MinusJacobian of a quaternion [qx qy qz qw] (rotation and pose manifolds, manifold.cc):
// Mq = 2 [qw I - [qv]x , -qv] (3x4).
Eigen::Matrix<double, 3, 4> quaternionMinusJacobian(const double* q) {
  Eigen::Matrix<double, 3, 4> M;
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  M << 2 * w, 2 * z, -2 * y, -2 * x,  //
      -2 * z, 2 * w, 2 * x, -2 * y,   //
      2 * y, -2 * x, 2 * w, -2 * z;
  return M;
}

// J_ambient = J_tangent * MinusJacobian for one block. The pose manifold's MinusJacobian is
// [I 0; 0 Mq] (6x7) and the rotation's is Mq (3x4): fixed-size products that skip the identity
// and zero blocks (tests/graph/test_ceres_adapter.cc checks them against the manifolds' own
// MinusJacobian). Any other manifold takes the generic dynamic product.
bool ambientFromTangent(const Manifold& m, int kind, const double* x, const double* J_t, int nr,
                        double* minus_scratch, double* J_a) {
  if (kind == 1) {  // pose
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>> T(J_t, nr, 6);
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>> A(J_a, nr, 7);
    A.leftCols<3>() = T.leftCols<3>();
    A.rightCols<4>().noalias() = T.rightCols<3>() * quaternionMinusJacobian(x + 3);
    return true;
  }
  if (kind == 2) {  // rotation
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>>(J_a, nr, 4).noalias() =
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(J_t, nr, 3) *
        quaternionMinusJacobian(x);
    return true;
  }
  const int nt = m.TangentSize();
  const int na = m.AmbientSize();
  if (!m.MinusJacobian(x, minus_scratch)) return false;
  Eigen::Map<RowMat>(J_a, nr, na).noalias() =
      Eigen::Map<const RowMat>(J_t, nr, nt) * Eigen::Map<const RowMat>(minus_scratch, nt, na);
  return true;
}

// Stack scratch for the common case (every factor of the paper fits), thread_local heap
// scratch beyond it.
constexpr int kStackBlocks = 8;
constexpr int kStackTangent = 15 * 6 * kStackBlocks;  // residual rows x tangent, all blocks
constexpr int kStackMinus = 6 * 7;                    // the largest non-Euclidean manifold here

}  // namespace

bool FactorCostFunction::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Factor& f = *factor_;
  const int nr = f.residualDim();
  const int nb = f.numBlocks();
  if (!jacobians || all_euclidean_) return f.evaluateWhitened(parameters, residuals, jacobians);

  int total = 0;
  int max_minus = 0;
  for (int i = 0; i < nb; ++i) {
    if (!jacobians[i] || f.manifold(i).isEuclidean()) continue;
    total += nr * f.tangentDim(i);
    max_minus = std::max(max_minus, f.tangentDim(i) * f.ambientDim(i));
  }
  double stack_tangent[kStackTangent];
  double stack_minus[kStackMinus];
  double* stack_ptrs[kStackBlocks];
  double* tangent = stack_tangent;
  double* minus = stack_minus;
  double** ptrs = stack_ptrs;
  if (nb > kStackBlocks || total > kStackTangent || max_minus > kStackMinus) {
    Scratch& s = t_scratch;
    if (static_cast<int>(s.tangent.size()) < total) s.tangent.resize(total);
    if (static_cast<int>(s.minus.size()) < max_minus) s.minus.resize(max_minus);
    s.ptrs.resize(nb);
    tangent = s.tangent.data();
    minus = s.minus.data();
    ptrs = s.ptrs.data();
  }
  // Tangent Jacobians go to scratch; Euclidean blocks write straight into Ceres' buffer since
  // there ambient == tangent and MinusJacobian == I.
  int offset = 0;
  for (int i = 0; i < nb; ++i) {
    if (!jacobians[i]) {
      ptrs[i] = nullptr;
    } else if (f.manifold(i).isEuclidean()) {
      ptrs[i] = jacobians[i];
    } else {
      ptrs[i] = tangent + offset;
      offset += nr * f.tangentDim(i);
    }
  }
  if (!f.evaluateWhitened(parameters, residuals, ptrs)) return false;

  for (int i = 0; i < nb; ++i) {
    if (!jacobians[i] || f.manifold(i).isEuclidean()) continue;
    if (!ambientFromTangent(f.manifold(i), block_kind_[i], parameters[i], ptrs[i], nr, minus, jacobians[i])) return false;
  }
  return true;
}

ceres::LossFunction* lossFunctionFor(const Factor& factor) {
  if (!factor.robust()) return nullptr;
  return new KernelLoss(factor.robust());
}

}  // namespace raillomer
