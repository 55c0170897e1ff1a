#include "raillomer/graph/factor.h"

#include <algorithm>
#include <ostream>
#include <stdexcept>

namespace raillomer {

Factor::Factor(std::vector<Key> keys, std::vector<ManifoldPtr> manifolds, int residual_dim,
               NoiseModelPtr noise, RobustKernelPtr robust)
    : keys_(std::move(keys)), manifolds_(std::move(manifolds)), residual_dim_(residual_dim),
      robust_(std::move(robust)) {
  if (keys_.size() != manifolds_.size())
    throw std::invalid_argument("Factor: " + std::to_string(keys_.size()) + " keys but " +
                                std::to_string(manifolds_.size()) + " manifolds");
  for (const auto& m : manifolds_)
    if (!m) throw std::invalid_argument("Factor: null manifold");
  if (residual_dim_ <= 0) throw std::invalid_argument("Factor: residual dimension must be positive");
  setNoise(std::move(noise));
}

void Factor::setNoise(NoiseModelPtr noise) {
  if (noise && noise->dim() != residual_dim_)
    throw std::invalid_argument("Factor: noise model of dimension " + std::to_string(noise->dim()) +
                                " for a residual of dimension " + std::to_string(residual_dim_));
  noise_ = std::move(noise);
}

bool Factor::involves(Key k) const { return std::find(keys_.begin(), keys_.end(), k) != keys_.end(); }

bool Factor::evaluateWhitened(const double* const* parameters, double* residual, double** jacobians) const {
  if (!evaluate(parameters, residual, jacobians)) return false;
  if (!noise_) return true;
  noise_->whitenResidual(residual);
  if (!jacobians) return true;
  // A general R is applied once to all requested blocks side by side (one product instead of
  // one per block, see NoiseModel::whitenJacobian) when they fit the stack buffer; otherwise,
  // and for isotropic/diagonal noise (no product), block by block.
  constexpr int kStackDoubles = 1024;  // 19 rows x 32 columns for the IMU factor: 608
  int total = 0, requested = 0;
  for (int i = 0; i < numBlocks(); ++i)
    if (jacobians[i]) total += tangentDim(i), ++requested;
  if (noise_->kind() == NoiseModel::Kind::SqrtInformation && requested > 1 && residual_dim_ * total <= kStackDoubles) {
    double W[kStackDoubles];
    const auto copy = [&](bool to_w) {
      int offset = 0;
      for (int i = 0; i < numBlocks(); ++i) {
        if (!jacobians[i]) continue;
        const int n = tangentDim(i);
        for (int r = 0; r < residual_dim_; ++r)
          for (int c = 0; c < n; ++c) {
            double& w = W[r * total + offset + c];
            double& j = jacobians[i][r * n + c];
            if (to_w)
              w = j;
            else
              j = w;
          }
        offset += n;
      }
    };
    copy(true);
    noise_->whitenJacobian(W, total);
    copy(false);
    return true;
  }
  for (int i = 0; i < numBlocks(); ++i)
    if (jacobians[i]) noise_->whitenJacobian(jacobians[i], tangentDim(i));
  return true;
}

void Factor::print(std::ostream& os) const {
  os << name() << "(";
  for (size_t i = 0; i < keys_.size(); ++i) os << (i ? ", " : "") << keyString(keys_[i]);
  os << ") dim " << residual_dim_;
  if (noise_) os << " noise " << noise_->describe();
  if (robust_) os << " robust " << robust_->describe();
}

std::ostream& operator<<(std::ostream& os, const Factor& f) {
  f.print(os);
  return os;
}

}  // namespace raillomer
