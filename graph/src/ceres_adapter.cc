#include "raillomer/graph/ceres_adapter.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

namespace raillomer {
namespace {

class KernelLoss final : public ceres::LossFunction {
 public:
  explicit KernelLoss(RobustKernelPtr kernel) : kernel_(std::move(kernel)) {}
  void Evaluate(double s, double rho[3]) const override { kernel_->evaluate(s, rho); }

 private:
  RobustKernelPtr kernel_;
};

// Rows of a row-major rows x cols matrix scaled by s[i] (diagonal whitening, inline).
inline void scaleRows(double* M, int rows, int cols, const double* s) {
  for (int i = 0; i < rows; ++i) {
    double* row = M + static_cast<size_t>(i) * cols;
    const double si = s[i];
    for (int c = 0; c < cols; ++c) row[c] *= si;
  }
}

// rows x W block copy between strided row-major matrices; W fixed so that the row loop unrolls.
template <int W>
inline void copyRowsFixed(const double* src, int src_stride, double* dst, int dst_stride, int rows) {
  for (int r = 0; r < rows; ++r) {
    const double* from = src + static_cast<size_t>(r) * src_stride;
    double* to = dst + static_cast<size_t>(r) * dst_stride;
    for (int c = 0; c < W; ++c) to[c] = from[c];
  }
}

// rows x cols block copy; the block widths of the paper's factors (1, 3, 6) take the fixed-size
// loop (short rows: a memmove call per row would cost more than the copy).
inline void copyRows(const double* src, int src_stride, double* dst, int dst_stride, int rows, int cols) {
  switch (cols) {
    case 1: copyRowsFixed<1>(src, src_stride, dst, dst_stride, rows); return;
    case 2: copyRowsFixed<2>(src, src_stride, dst, dst_stride, rows); return;
    case 3: copyRowsFixed<3>(src, src_stride, dst, dst_stride, rows); return;
    case 6: copyRowsFixed<6>(src, src_stride, dst, dst_stride, rows); return;
    default:
      for (int r = 0; r < rows; ++r) {
        const double* from = src + static_cast<size_t>(r) * src_stride;
        double* to = dst + static_cast<size_t>(r) * dst_stride;
        for (int c = 0; c < cols; ++c) to[c] = from[c];
      }
  }
}

// The MinusJacobian of a quaternion [qx qy qz qw] (rotation and pose manifolds, manifold.cc):
// Mq = 2 [qw I - [qv]x , -qv] (3x4), row-major.
inline void quaternionMinusJacobian(const double* q, double M[12]) {
  const double x = 2 * q[0], y = 2 * q[1], z = 2 * q[2], w = 2 * q[3];
  M[0] = w, M[1] = z, M[2] = -y, M[3] = -x;
  M[4] = -z, M[5] = w, M[6] = x, M[7] = -y;
  M[8] = y, M[9] = -x, M[10] = w, M[11] = -z;
}

// dst[r, dst_col + c] = sum_k src[r, src_col + k] M[k, c] for an nr x 3 source and 3x4 M.
inline void timesQuaternionMinus(const double* src, int src_stride, const double M[12], double* dst, int dst_stride,
                                 int nr) {
  for (int r = 0; r < nr; ++r) {
    const double* t = src + static_cast<size_t>(r) * src_stride;
    double* a = dst + static_cast<size_t>(r) * dst_stride;
    for (int c = 0; c < 4; ++c) a[c] = t[0] * M[c] + t[1] * M[4 + c] + t[2] * M[8 + c];
  }
}

// J_ambient = J_tangent * MinusJacobian for one block, J_tangent read with row stride
// src_stride (its columns may sit inside a wider matrix). The pose manifold's MinusJacobian is
// [I 0; 0 Mq] (6x7) and the rotation's is Mq (3x4): fixed-size kernels that skip the identity
// and zero blocks (tests/graph/test_ceres_adapter.cc checks them against the manifolds' own
// MinusJacobian). Any other manifold takes the generic product with its MinusJacobian.
bool ambientFromTangent(const Manifold& m, FactorCostFunction::BlockKind kind, const double* x, const double* J_t,
                        int src_stride, int nr, double* minus_scratch, double* J_a) {
  using Kind = FactorCostFunction::BlockKind;
  double M[12];
  switch (kind) {
    case Kind::Pose:
      quaternionMinusJacobian(x + 3, M);
      copyRowsFixed<3>(J_t, src_stride, J_a, 7, nr);
      timesQuaternionMinus(J_t + 3, src_stride, M, J_a + 3, 7, nr);
      return true;
    case Kind::Rotation:
      quaternionMinusJacobian(x, M);
      timesQuaternionMinus(J_t, src_stride, M, J_a, 4, nr);
      return true;
    case Kind::Euclidean: {
      const int n = m.TangentSize();
      copyRows(J_t, src_stride, J_a, n, nr, n);
      return true;
    }
    case Kind::OtherManifold: {
      const int nt = m.TangentSize();
      const int na = m.AmbientSize();
      if (!m.MinusJacobian(x, minus_scratch)) return false;
      for (int r = 0; r < nr; ++r) {
        const double* t = J_t + static_cast<size_t>(r) * src_stride;
        double* a = J_a + static_cast<size_t>(r) * na;
        std::fill_n(a, na, 0.0);
        for (int k = 0; k < nt; ++k) {
          const double tk = t[k];
          const double* mk = minus_scratch + static_cast<size_t>(k) * na;
          for (int c = 0; c < na; ++c) a[c] += tk * mk[c];
        }
      }
      return true;
    }
  }
  return false;
}

// Stack scratch for the common case (every factor of the paper fits: the 19-row IMU factor
// needs 2 x 19 x 32 doubles), per-thread heap scratch that grows once beyond it.
constexpr int kStackBlocks = 16;
constexpr int kStackDoubles = 2048;  // tangent blocks + the side-by-side matrix
constexpr int kStackMinus = 64;      // tangent x ambient of a generic manifold
struct HeapScratch {
  std::vector<double> doubles;
  std::vector<double> minus;
  std::vector<double*> ptrs;
  std::vector<int> offsets;
};
thread_local HeapScratch t_scratch;

}  // namespace

FactorCostFunction::FactorCostFunction(std::shared_ptr<const Factor> factor) : factor_(std::move(factor)) {
  set_num_residuals(factor_->residualDim());
  for (int i = 0; i < factor_->numBlocks(); ++i) {
    mutable_parameter_block_sizes()->push_back(factor_->ambientDim(i));
    const Manifold* m = &factor_->manifold(i);
    BlockKind kind = BlockKind::OtherManifold;
    if (m->isEuclidean())
      kind = BlockKind::Euclidean;
    else if (dynamic_cast<const PoseManifold*>(m))
      kind = BlockKind::Pose;
    else if (dynamic_cast<const RotationManifold*>(m))
      kind = BlockKind::Rotation;
    all_euclidean_ = all_euclidean_ && kind == BlockKind::Euclidean;
    blocks_.push_back({kind, factor_->tangentDim(i), factor_->ambientDim(i)});
  }
}

bool FactorCostFunction::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Factor& f = *factor_;
  const NoiseModel* noise = f.noise().get();
  const double* diag = noise ? noise->diagonalSqrtInformation() : nullptr;
  if (!jacobians) {
    if (!f.evaluate(parameters, residuals, nullptr)) return false;
    if (diag)
      scaleRows(residuals, num_residuals(), 1, diag);
    else if (noise)
      noise->whitenResidual(residuals);
    return true;
  }
  if (!all_euclidean_ || (noise && !diag)) return evaluateGeneral(parameters, residuals, jacobians);
  // Fast path: ambient == tangent, the factor writes into Ceres' buffers, rows are scaled.
  if (!f.evaluate(parameters, residuals, jacobians)) return false;
  if (diag) {
    const int nr = num_residuals();
    if (nr == 1) {  // scalar residuals (depth priors, point-to-plane): one scale for everything
      const double s = diag[0];
      residuals[0] *= s;
      const int nb = static_cast<int>(blocks_.size());
      for (int i = 0; i < nb; ++i) {
        if (!jacobians[i]) continue;
        double* J = jacobians[i];
        for (int c = 0, n = blocks_[i].tangent; c < n; ++c) J[c] *= s;
      }
      return true;
    }
    scaleRows(residuals, nr, 1, diag);
    const int nb = static_cast<int>(blocks_.size());
    for (int i = 0; i < nb; ++i)
      if (jacobians[i]) scaleRows(jacobians[i], nr, blocks_[i].tangent, diag);
  }
  return true;
}

bool FactorCostFunction::evaluateGeneral(double const* const* parameters, double* residuals, double** jacobians) const {
  const Factor& f = *factor_;
  const NoiseModel* noise = f.noise().get();
  const double* diag = noise ? noise->diagonalSqrtInformation() : nullptr;
  const bool dense = noise && !diag;  // whitened in one product over all blocks side by side
  const int nr = num_residuals();
  const int nb = static_cast<int>(blocks_.size());

  // Column offset of each requested block in the side-by-side matrix (dense noise) or in the
  // tangent scratch (blocks that are not written straight into Ceres' buffers).
  int total = 0;
  for (int i = 0; i < nb; ++i)
    if (jacobians[i] && (dense || blocks_[i].kind != BlockKind::Euclidean)) total += blocks_[i].tangent;
  const size_t need = static_cast<size_t>(nr) * total * (dense ? 2 : 1);

  double stack_doubles[kStackDoubles];
  double stack_minus[kStackMinus];
  double* stack_ptrs[kStackBlocks];
  int stack_offsets[kStackBlocks];
  double* tangent = stack_doubles;
  double* minus = stack_minus;
  double** ptrs = stack_ptrs;
  int* offsets = stack_offsets;
  int max_minus = 0;
  for (int i = 0; i < nb; ++i)
    if (blocks_[i].kind == BlockKind::OtherManifold) max_minus = std::max(max_minus, blocks_[i].tangent * blocks_[i].ambient);
  if (nb > kStackBlocks || need > static_cast<size_t>(kStackDoubles) || max_minus > kStackMinus) {
    HeapScratch& s = t_scratch;
    if (s.doubles.size() < need) s.doubles.resize(need);
    if (s.minus.size() < static_cast<size_t>(max_minus)) s.minus.resize(max_minus);
    if (s.ptrs.size() < static_cast<size_t>(nb)) s.ptrs.resize(nb);
    if (s.offsets.size() < static_cast<size_t>(nb)) s.offsets.resize(nb);
    tangent = s.doubles.data();
    minus = s.minus.data();
    ptrs = s.ptrs.data();
    offsets = s.offsets.data();
  }

  int col = 0;
  for (int i = 0; i < nb; ++i) {
    offsets[i] = col;
    if (!jacobians[i]) {
      ptrs[i] = nullptr;
    } else if (!dense && blocks_[i].kind == BlockKind::Euclidean) {
      ptrs[i] = jacobians[i];  // ambient == tangent: straight into Ceres' buffer
    } else {
      ptrs[i] = tangent + static_cast<size_t>(nr) * col;
      col += blocks_[i].tangent;
    }
  }
  if (!f.evaluate(parameters, residuals, ptrs)) return false;

  const double* src = tangent;  // tangent Jacobians, block i at column offsets[i]
  int src_stride = 0;           // 0: block-contiguous (each block its own nr x tangent matrix)
  if (dense) {
    noise->whitenResidual(residuals);
    // Side by side: W = [J_0 J_1 ...] (nr x total, row-major), whitened in one product.
    double* W = tangent + static_cast<size_t>(nr) * total;
    for (int i = 0; i < nb; ++i) {
      if (!ptrs[i]) continue;
      const int n = blocks_[i].tangent;
      copyRows(ptrs[i], n, W + offsets[i], total, nr, n);
    }
    noise->whitenJacobian(W, total);
    src = W;
    src_stride = total;
  } else if (diag) {
    scaleRows(residuals, nr, 1, diag);
    for (int i = 0; i < nb; ++i)
      if (ptrs[i]) scaleRows(ptrs[i], nr, blocks_[i].tangent, diag);
  }

  for (int i = 0; i < nb; ++i) {
    if (!ptrs[i]) continue;
    const Block& b = blocks_[i];
    if (!dense && b.kind == BlockKind::Euclidean) continue;  // already in Ceres' buffer
    const double* J_t = src_stride ? src + offsets[i] : ptrs[i];
    const int stride = src_stride ? src_stride : b.tangent;
    if (!ambientFromTangent(f.manifold(i), b.kind, parameters[i], J_t, stride, nr, minus, jacobians[i])) return false;
  }
  return true;
}

ceres::CostFunction* newCostFunction(const std::shared_ptr<const Factor>& factor) {
  if (!factor) throw std::invalid_argument("newCostFunction: null factor");
  if (ceres::CostFunction* dedicated = factor->newDedicatedCostFunction()) return dedicated;
  return new FactorCostFunction(factor);
}

ceres::LossFunction* lossFunctionFor(const Factor& factor) {
  if (!factor.robust()) return nullptr;
  return new KernelLoss(factor.robust());
}

}  // namespace raillomer
