#pragma once
// The factor interface (graph core, item 2). A factor names its parameter blocks (keys and
// manifolds) and its residual dimension, and evaluates the UNWHITENED residual and the
// Jacobians with respect to each block's TANGENT space (row-major, residualDim x tangentDim).
// Its noise model whitens residual and Jacobians; its robust kernel is applied by the engine.
// Factors are pure: evaluate() is const and never changes the factor's state, so one factor can
// be evaluated from several threads at once.
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "raillomer/graph/key.h"
#include "raillomer/graph/manifold.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/robust_kernel.h"

namespace ceres {
class CostFunction;
}

namespace raillomer {

class Factor {
 public:
  Factor(std::vector<Key> keys, std::vector<ManifoldPtr> manifolds, int residual_dim,
         NoiseModelPtr noise = nullptr, RobustKernelPtr robust = nullptr);
  virtual ~Factor() = default;

  // Family name, as registered (e.g. "gnss_position", "between_pose").
  virtual std::string name() const = 0;

  // parameters[i]: ambient values of block i. residual: residualDim() values (unwhitened).
  // jacobians may be null (no Jacobians wanted) and jacobians[i] may be null (block i not
  // wanted); otherwise jacobians[i] is residualDim() x tangentDim(i), row-major, with respect
  // to the tangent perturbation x_i (+) d_i at d_i = 0. Returns false if it cannot evaluate.
  virtual bool evaluate(const double* const* parameters, double* residual, double** jacobians) const = 0;

  int residualDim() const { return residual_dim_; }
  int numBlocks() const { return static_cast<int>(keys_.size()); }
  const std::vector<Key>& keys() const { return keys_; }
  Key key(int i) const { return keys_[i]; }
  const Manifold& manifold(int i) const { return *manifolds_[i]; }
  const ManifoldPtr& manifoldPtr(int i) const { return manifolds_[i]; }
  int tangentDim(int i) const { return manifolds_[i]->TangentSize(); }
  int ambientDim(int i) const { return manifolds_[i]->AmbientSize(); }
  bool involves(Key k) const;

  const NoiseModelPtr& noise() const { return noise_; }
  const RobustKernelPtr& robust() const { return robust_; }
  void setNoise(NoiseModelPtr noise);
  void setRobust(RobustKernelPtr robust) { robust_ = std::move(robust); }

  // Whitened residual and whitened tangent Jacobians (no robust kernel): evaluate() then the
  // noise model. Same argument conventions as evaluate().
  bool evaluateWhitened(const double* const* parameters, double* residual, double** jacobians) const;

  // A Ceres cost function specialised for this factor, or nullptr (the default) to present it
  // through the generic FactorCostFunction. When non-null it must give exactly what
  // FactorCostFunction gives (whitened residual, AMBIENT Jacobians, no robust kernel), refer to
  // nothing of *this after it returns, and be owned by the caller. Worth it only where the
  // whole evaluation is a few flops and the adapter's fixed per-call cost (two indirect calls,
  // scaling) would dominate; newCostFunction() in ceres_adapter.h is the one caller, and each
  // override is tested equal to the adapter at random points.
  virtual ceres::CostFunction* newDedicatedCostFunction() const { return nullptr; }

  // "gnss_position(x3) dim 3 noise diagonal(...) robust huber(1)".
  virtual void print(std::ostream& os) const;

 private:
  std::vector<Key> keys_;
  std::vector<ManifoldPtr> manifolds_;
  int residual_dim_;
  NoiseModelPtr noise_;
  RobustKernelPtr robust_;
};

using FactorPtr = std::shared_ptr<Factor>;

std::ostream& operator<<(std::ostream& os, const Factor& f);

}  // namespace raillomer
