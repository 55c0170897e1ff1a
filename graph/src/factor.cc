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
  if (jacobians) {
    for (int i = 0; i < numBlocks(); ++i)
      if (jacobians[i]) noise_->whitenJacobian(jacobians[i], tangentDim(i));
  }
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
