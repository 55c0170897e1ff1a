#include "raillomer/graph/noise_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace raillomer {

NoiseModel::NoiseModel(Kind kind, Eigen::MatrixXd R) : kind_(kind), dim_(static_cast<int>(R.rows())), R_(std::move(R)) {
  if (kind_ != Kind::SqrtInformation) {
    inv_sigmas_ = R_.diagonal();
    return;
  }
  structure_ = R_.isLowerTriangular(0.0) ? Structure::Lower
               : R_.isUpperTriangular(0.0) ? Structure::Upper
                                            : Structure::Dense;
  R_row_major_.resize(static_cast<size_t>(dim_) * dim_);
  for (int i = 0; i < dim_; ++i)
    for (int k = 0; k < dim_; ++k) R_row_major_[static_cast<size_t>(i) * dim_ + k] = R_(i, k);
}

namespace {

// The product R J (R dim x dim, J dim x cols, both row-major) is most of the cost of the big
// factors (the IMU factor: 19x19 R times 32 Jacobian columns per evaluation). Row i of R J is
// sum_k R_ik J_k: accumulated four rows of J per pass, so that the output row is loaded and
// stored once per four rows of J, with the inner loop over contiguous columns (vectorized).
//
// In place for a triangular R: lower triangular, output rows from the last one up (row i reads
// rows k <= i, none overwritten yet; row i itself is scaled by R_ii first, then the rows k < i
// are added); upper triangular, from the first row down. A general R writes to `out`
// (dim x cols), copied back at the end.
//
// On x86-64 (GCC/Clang) the kernel is compiled twice, for the baseline target and for AVX2+FMA
// with contraction to FMA allowed, and the second runs when the CPU has both (checked once);
// elsewhere the baseline build runs. Both compute R J to round-off.
struct Product {
  const double* R;  // row-major dim x dim
  int dim;
  int order;  // +1 lower triangular, -1 upper triangular, 0 general
};

#if defined(__GNUC__)
#define RAILLOMER_ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#define RAILLOMER_ALWAYS_INLINE inline
#endif
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC push_options
#pragma GCC optimize("fp-contract=fast")
#endif

// out[c] += sum_{k in [k_begin, k_end)} r[k] J[k, c] for c < cols. out is never one of the rows
// read (in place, row i is excluded from its own range; the general path writes to scratch),
// which is what __restrict promises. Always inlined, so that it is compiled for the target of
// each clone of multiply().
RAILLOMER_ALWAYS_INLINE void accumulateRow(double* __restrict out, const double* r, int k_begin, int k_end,
                                           const double* J, int cols) {
  const size_t stride = static_cast<size_t>(cols);
  int k = k_begin;
  for (; k + 4 <= k_end; k += 4) {
    const double* __restrict a = J + static_cast<size_t>(k) * stride;
    const double* __restrict b = a + stride;
    const double* __restrict c = b + stride;
    const double* __restrict d = c + stride;
    const double va = r[k], vb = r[k + 1], vc = r[k + 2], vd = r[k + 3];
    for (int col = 0; col < cols; ++col) out[col] += (va * a[col] + vb * b[col]) + (vc * c[col] + vd * d[col]);
  }
  for (; k + 2 <= k_end; k += 2) {
    const double* __restrict a = J + static_cast<size_t>(k) * stride;
    const double* __restrict b = a + stride;
    const double va = r[k], vb = r[k + 1];
    for (int col = 0; col < cols; ++col) out[col] += va * a[col] + vb * b[col];
  }
  for (; k < k_end; ++k) {
    const double* __restrict a = J + static_cast<size_t>(k) * stride;
    const double va = r[k];
    for (int col = 0; col < cols; ++col) out[col] += va * a[col];
  }
}

RAILLOMER_ALWAYS_INLINE void multiplyImpl(const Product& p, double* J, int cols, double* out) {
  const int n = p.dim;
  const size_t stride = static_cast<size_t>(cols);
  if (p.order == 0) {
    std::fill(out, out + static_cast<size_t>(n) * stride, 0.0);
    for (int i = 0; i < n; ++i) accumulateRow(out + i * stride, p.R + static_cast<size_t>(i) * n, 0, n, J, cols);
    std::copy(out, out + static_cast<size_t>(n) * stride, J);
    return;
  }
  for (int step = 0; step < n; ++step) {
    const int i = p.order > 0 ? n - 1 - step : step;
    const double* r = p.R + static_cast<size_t>(i) * n;
    double* row = J + i * stride;
    const double d = r[i];
    for (int c = 0; c < cols; ++c) row[c] *= d;
    if (p.order > 0)
      accumulateRow(row, r, 0, i, J, cols);
    else
      accumulateRow(row, r, i + 1, n, J, cols);
  }
}

void multiplyBaseline(const Product& p, double* J, int cols, double* out) { multiplyImpl(p, J, cols, out); }

#if defined(__x86_64__) && defined(__GNUC__)
#define RAILLOMER_WHITEN_AVX2 1
__attribute__((target("avx2,fma"))) void multiplyAvx2Fma(const Product& p, double* J, int cols, double* out) {
  multiplyImpl(p, J, cols, out);
}
#endif

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif
#undef RAILLOMER_ALWAYS_INLINE

void multiply(const Product& p, double* J, int cols, double* out) {
#ifdef RAILLOMER_WHITEN_AVX2
  static const bool avx2_fma = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2_fma) return multiplyAvx2Fma(p, J, cols, out);
#endif
  multiplyBaseline(p, J, cols, out);
}
#undef RAILLOMER_WHITEN_AVX2

// A general (non-triangular) R cannot be applied in place: its product goes through a
// per-thread scratch that grows once to the largest product and is then reused.
thread_local std::vector<double> t_whiten_scratch;
double* scratch(size_t n) {
  if (t_whiten_scratch.size() < n) t_whiten_scratch.resize(n);
  return t_whiten_scratch.data();
}

}  // namespace

std::shared_ptr<const NoiseModel> NoiseModel::isotropic(int dim, double sigma) {
  if (dim <= 0) throw std::invalid_argument("isotropic noise: dimension must be positive");
  if (!(sigma > 0.0) || !std::isfinite(sigma))
    throw std::invalid_argument("isotropic noise: sigma must be positive and finite, got " + std::to_string(sigma));
  Eigen::MatrixXd R = Eigen::MatrixXd::Identity(dim, dim) / sigma;
  return std::shared_ptr<const NoiseModel>(new NoiseModel(Kind::Isotropic, std::move(R)));
}

std::shared_ptr<const NoiseModel> NoiseModel::diagonal(const Eigen::VectorXd& sigmas) {
  if (sigmas.size() == 0) throw std::invalid_argument("diagonal noise: no sigmas");
  for (int i = 0; i < sigmas.size(); ++i) {
    if (!(sigmas[i] > 0.0) || !std::isfinite(sigmas[i]))
      throw std::invalid_argument("diagonal noise: sigma " + std::to_string(i) +
                                  " must be positive and finite, got " + std::to_string(sigmas[i]));
  }
  Eigen::MatrixXd R = sigmas.cwiseInverse().asDiagonal();
  return std::shared_ptr<const NoiseModel>(new NoiseModel(Kind::Diagonal, std::move(R)));
}

std::shared_ptr<const NoiseModel> NoiseModel::sqrtInformation(const Eigen::MatrixXd& R) {
  if (R.rows() == 0 || R.rows() != R.cols())
    throw std::invalid_argument("sqrt-information noise: matrix must be square and non-empty");
  if (!R.allFinite()) throw std::invalid_argument("sqrt-information noise: matrix has NaN/Inf");
  return std::shared_ptr<const NoiseModel>(new NoiseModel(Kind::SqrtInformation, R));
}

std::shared_ptr<const NoiseModel> NoiseModel::covariance(const Eigen::MatrixXd& Sigma) {
  if (Sigma.rows() == 0 || Sigma.rows() != Sigma.cols())
    throw std::invalid_argument("covariance noise: matrix must be square and non-empty");
  // LLT reads only the lower triangle, so an asymmetric matrix would be silently taken as its
  // lower half mirrored. Covariances computed in floating point (A A^T, inverses) are symmetric
  // to ~1e-15 relative; 1e-9 of the largest entry accepts those and rejects typing mistakes.
  constexpr double kSymmetryRelTol = 1e-9;
  if ((Sigma - Sigma.transpose()).cwiseAbs().maxCoeff() > kSymmetryRelTol * Sigma.cwiseAbs().maxCoeff())
    throw std::invalid_argument("covariance noise: matrix is not symmetric");
  Eigen::LLT<Eigen::MatrixXd> llt(Sigma);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("covariance noise: matrix is not symmetric positive definite");
  const Eigen::MatrixXd L = llt.matrixL();
  const Eigen::MatrixXd R = L.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(Sigma.rows(), Sigma.cols()));
  return sqrtInformation(R);
}

Eigen::MatrixXd NoiseModel::covarianceMatrix() const {
  const Eigen::MatrixXd info = R_.transpose() * R_;
  return info.inverse();
}

void NoiseModel::whitenResidual(double* r) const { whitenJacobian(r, 1); }

void NoiseModel::whitenJacobian(double* J, int cols) const {
  if (cols <= 0) return;
  const size_t n = static_cast<size_t>(cols);
  if (kind_ == Kind::Isotropic) {
    const double s = inv_sigmas_[0];
    const size_t total = static_cast<size_t>(dim_) * n;
    for (size_t k = 0; k < total; ++k) J[k] *= s;
    return;
  }
  if (kind_ == Kind::Diagonal) {
    for (int i = 0; i < dim_; ++i) {
      const double s = inv_sigmas_[i];
      double* row = J + static_cast<size_t>(i) * n;
      for (size_t c = 0; c < n; ++c) row[c] *= s;
    }
    return;
  }
  const Product p{R_row_major_.data(), dim_, structure_ == Structure::Lower ? 1 : structure_ == Structure::Upper ? -1 : 0};
  multiply(p, J, cols, structure_ == Structure::Dense ? scratch(static_cast<size_t>(dim_) * n) : nullptr);
}

std::string NoiseModel::describe() const {
  std::ostringstream os;
  switch (kind_) {
    case Kind::Isotropic: os << "isotropic(dim " << dim_ << ", sigma " << 1.0 / inv_sigmas_[0] << ")"; break;
    case Kind::Diagonal: {
      os << "diagonal(sigmas";
      for (int i = 0; i < dim_; ++i) os << " " << 1.0 / inv_sigmas_[i];
      os << ")";
      break;
    }
    case Kind::SqrtInformation: os << "sqrt_information(dim " << dim_ << ")"; break;
  }
  return os.str();
}

}  // namespace raillomer
