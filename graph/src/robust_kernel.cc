#include "raillomer/graph/robust_kernel.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace raillomer {
namespace {
void checkScale(const char* name, double scale) {
  if (!(scale > 0.0) || !std::isfinite(scale))
    throw std::invalid_argument(std::string(name) + " kernel: scale must be positive and finite, got " +
                                std::to_string(scale));
}
}  // namespace

std::shared_ptr<const RobustKernel> RobustKernel::huber(double scale) {
  checkScale("huber", scale);
  return std::shared_ptr<const RobustKernel>(new RobustKernel(Kind::Huber, scale));
}
std::shared_ptr<const RobustKernel> RobustKernel::cauchy(double scale) {
  checkScale("cauchy", scale);
  return std::shared_ptr<const RobustKernel>(new RobustKernel(Kind::Cauchy, scale));
}
std::shared_ptr<const RobustKernel> RobustKernel::tukey(double scale) {
  checkScale("tukey", scale);
  return std::shared_ptr<const RobustKernel>(new RobustKernel(Kind::Tukey, scale));
}

void RobustKernel::evaluate(double s, double rho[3]) const {
  const double c2 = scale_ * scale_;
  switch (kind_) {
    case Kind::Huber:
      if (s <= c2) {
        rho[0] = s;
        rho[1] = 1.0;
        rho[2] = 0.0;
      } else {
        const double r = std::sqrt(s);
        rho[0] = 2.0 * scale_ * r - c2;
        rho[1] = scale_ / r;
        rho[2] = -0.5 * rho[1] / s;
      }
      break;
    case Kind::Cauchy: {
      const double inv = 1.0 / (1.0 + s / c2);
      rho[0] = c2 * std::log1p(s / c2);
      rho[1] = inv;
      rho[2] = -inv * inv / c2;
      break;
    }
    case Kind::Tukey:
      if (s <= c2) {
        const double u = 1.0 - s / c2;
        rho[0] = c2 / 3.0 * (1.0 - u * u * u);
        rho[1] = u * u;
        rho[2] = -2.0 * u / c2;
      } else {
        rho[0] = c2 / 3.0;
        rho[1] = 0.0;
        rho[2] = 0.0;
      }
      break;
  }
}

std::string RobustKernel::describe() const {
  std::ostringstream os;
  os << (kind_ == Kind::Huber ? "huber" : kind_ == Kind::Cauchy ? "cauchy" : "tukey") << "(" << scale_ << ")";
  return os.str();
}

RobustKernel::Correction RobustKernel::correction(const double* r, int dim) const {
  double s = 0.0;
  for (int i = 0; i < dim; ++i) s += r[i] * r[i];
  double rho[3];
  evaluate(s, rho);
  Correction c;
  c.rho = rho[0];
  c.sqrt_rho1 = std::sqrt(std::max(rho[1], 0.0));
  if (s == 0.0 || rho[2] <= 0.0 || rho[1] <= 0.0) {
    // No curvature correction (also Ceres' choice when rho'' <= 0 would make alpha complex).
    c.residual_scale = c.sqrt_rho1;
    c.alpha_sq_norm = 0.0;
    return c;
  }
  // alpha solves 1/2 alpha^2 - alpha - rho'' s / rho' = 0, clamped below 1.
  const double D = 1.0 + 2.0 * s * rho[2] / rho[1];
  const double alpha = std::min(1.0 - std::sqrt(D), 1.0 - 1e-6);
  c.residual_scale = c.sqrt_rho1 / (1.0 - alpha);
  c.alpha_sq_norm = alpha / s;
  return c;
}

void RobustKernel::Correction::applyJacobian(const double* r, int dim, double* J, int cols) const {
  for (int col = 0; col < cols; ++col) {
    double rj = 0.0;
    for (int i = 0; i < dim; ++i) rj += r[i] * J[i * cols + col];
    for (int i = 0; i < dim; ++i) J[i * cols + col] = sqrt_rho1 * (J[i * cols + col] - alpha_sq_norm * r[i] * rj);
  }
}

void RobustKernel::Correction::applyResidual(double* r, int dim) const {
  for (int i = 0; i < dim; ++i) r[i] *= residual_scale;
}

}  // namespace raillomer
