#pragma once
// State manifolds (issue: graph core, item 1). Every manifold is a ceres::Manifold (Ceres 2.1),
// so Ceres' own tools (GradientChecker, Problem::AddParameterBlock) use it unchanged, plus two
// project extensions: a name for printing, and the derivative of Minus with respect to a right
// perturbation of its first argument (used by marginalization priors).
//
// Perturbation conventions (docs/CONVENTIONS.md):
//  pose     [px py pz qx qy qz qw], tangent [dp dtheta]: p + dp, q * Exp(dtheta)   (right, 7/6)
//  rotation [qx qy qz qw], tangent dtheta: q * Exp(dtheta)                         (4/3)
//  vector   R^n, x + d                                                             (n/n)
//  unit     S^2, x (+) d = Exp_x(B(x) d), B(x) a fixed orthonormal tangent basis   (3/2)
//  line     orthonormal representation (U in SO(3), W in SO(2)) stored [qU(xyzw), phi] (5/4)
//  plane    [nx ny nz d], unit normal on S^2 and offset d: n.x + d = 0 for points x (4/3)
//
// PlusJacobian and MinusJacobian are the true derivatives at delta = 0 and y = x, with
// MinusJacobian * PlusJacobian = I (Ceres' requirement).
#include <memory>
#include <string>

#include <Eigen/Core>
#include <ceres/manifold.h>

namespace raillomer {

class Manifold : public ceres::Manifold {
 public:
  ~Manifold() override = default;
  virtual std::string name() const = 0;
  // True when Plus is plain addition (MinusJacobian = I); lets the Ceres adapter skip a product.
  virtual bool isEuclidean() const { return false; }
  // J (tangent x tangent, row-major) = d Minus(Plus(x, d), x0) / d d at d = 0.
  // The default takes central differences through Plus and Minus; manifolds override it in
  // closed form where one is known (vector, rotation, pose).
  virtual void minusJacobianWrtFirst(const double* x, const double* x0, double* J) const;
};

using ManifoldPtr = std::shared_ptr<const Manifold>;

class VectorManifold final : public Manifold {
 public:
  explicit VectorManifold(int dim) : dim_(dim) {}
  int AmbientSize() const override { return dim_; }
  int TangentSize() const override { return dim_; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
  std::string name() const override { return "vector" + std::to_string(dim_); }
  bool isEuclidean() const override { return true; }
  void minusJacobianWrtFirst(const double* x, const double* x0, double* J) const override;

 private:
  int dim_;
};

class RotationManifold final : public Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
  std::string name() const override { return "rotation"; }
  void minusJacobianWrtFirst(const double* x, const double* x0, double* J) const override;
};

class PoseManifold final : public Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
  std::string name() const override { return "pose"; }
  void minusJacobianWrtFirst(const double* x, const double* x0, double* J) const override;
};

class UnitVectorManifold final : public Manifold {
 public:
  int AmbientSize() const override { return 3; }
  int TangentSize() const override { return 2; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
  std::string name() const override { return "unit3"; }
  // Orthonormal basis (3x2) of the tangent plane at unit x: a fixed, smooth-almost-everywhere
  // Householder construction, the same in Plus, Minus and both Jacobians.
  static Eigen::Matrix<double, 3, 2> tangentBasis(const Eigen::Vector3d& x);
};

class LineManifold final : public Manifold {
 public:
  int AmbientSize() const override { return 5; }
  int TangentSize() const override { return 4; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
  std::string name() const override { return "line"; }
};

class PlaneManifold final : public Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
  std::string name() const override { return "plane"; }
};

// Shared immutable instances (manifolds are stateless, so one object serves every block).
namespace manifolds {
const ManifoldPtr& pose();
const ManifoldPtr& rotation();
const ManifoldPtr& unitVector();
const ManifoldPtr& line();
const ManifoldPtr& plane();
ManifoldPtr vector(int dim);  // cached for dim <= 16
}  // namespace manifolds

// Plücker line (moment m = p x d, direction d) <-> orthonormal representation [qU, phi].
// U = [m/|m|, d/|d|, m x d/|m x d|], (cos phi, sin phi) = (|m|, |d|)/sqrt(|m|^2 + |d|^2).
// A line through the origin (m = 0) picks any U consistent with d.
void lineFromPlucker(const Eigen::Vector3d& m, const Eigen::Vector3d& d, double* line5);
void lineToPlucker(const double* line5, Eigen::Vector3d* m, Eigen::Vector3d* d);

}  // namespace raillomer
