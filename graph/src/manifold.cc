#include "raillomer/graph/manifold.h"

#include <array>
#include <cmath>
#include <vector>

#include "raillomer/graph/so3.h"

namespace raillomer {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// d(q * [d/2, 1]) / d d (4x3 rows x,y,z,w) = 1/2 [qw I + [qv]x ; -qv^T].
void quatPlusJacobian(const double* q_xyzw, Eigen::Ref<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> J) {
  const Eigen::Map<const Eigen::Quaterniond> q(q_xyzw);
  J.topRows<3>() = 0.5 * (q.w() * Eigen::Matrix3d::Identity() + so3::hat<double>(q.vec()));
  J.row(3) = -0.5 * q.vec().transpose();
}

// d Log(q^-1 y) / d y at y = q (3x4) = 2 [qw I - [qv]x , -qv]. Times quatPlusJacobian gives I.
void quatMinusJacobian(const double* q_xyzw, Eigen::Ref<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> J) {
  const Eigen::Map<const Eigen::Quaterniond> q(q_xyzw);
  J.leftCols<3>() = 2.0 * (q.w() * Eigen::Matrix3d::Identity() - so3::hat<double>(q.vec()));
  J.col(3) = -2.0 * q.vec();
}

void quatPlus(const double* q_xyzw, const double* d, double* out) {
  const Eigen::Map<const Eigen::Quaterniond> q(q_xyzw);
  Eigen::Quaterniond r = q * so3::expQuat<double>(Eigen::Vector3d(d[0], d[1], d[2]));
  r.normalize();
  Eigen::Map<Eigen::Quaterniond>{out} = r;
}

void quatMinus(const double* y_xyzw, const double* x_xyzw, double* out) {
  const Eigen::Map<const Eigen::Quaterniond> y(y_xyzw);
  const Eigen::Map<const Eigen::Quaterniond> x(x_xyzw);
  Eigen::Map<Eigen::Vector3d>{out} = so3::logQuat<double>(x.conjugate() * y);
}

Eigen::Matrix3d quatRightJacobianOfMinus(const double* x_xyzw, const double* x0_xyzw) {
  const Eigen::Map<const Eigen::Quaterniond> x(x_xyzw);
  const Eigen::Map<const Eigen::Quaterniond> x0(x0_xyzw);
  return so3::rightJacobianInverse(so3::logQuat<double>(x0.conjugate() * x));
}

double wrapAngle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0) a += 2.0 * M_PI;
  return a - M_PI;
}

void s2Plus(const double* x, const double* d, double* out) {
  const Eigen::Map<const Eigen::Vector3d> xv(x);
  const Eigen::Vector3d v = UnitVectorManifold::tangentBasis(xv) * Eigen::Vector2d(d[0], d[1]);
  const double theta = v.norm();
  Eigen::Vector3d y;
  if (theta < 1e-12) {
    y = xv + v;
  } else {
    y = std::cos(theta) * xv + (std::sin(theta) / theta) * v;
  }
  Eigen::Map<Eigen::Vector3d>{out} = y.normalized();
}

void s2Minus(const double* y, const double* x, double* out) {
  const Eigen::Map<const Eigen::Vector3d> yv(y);
  const Eigen::Map<const Eigen::Vector3d> xv(x);
  const Eigen::Vector3d proj = yv - xv.dot(yv) * xv;
  const double s = proj.norm();
  const double theta = std::atan2(xv.cross(yv).norm(), xv.dot(yv));
  const Eigen::Vector3d log = s < 1e-15 ? proj : Eigen::Vector3d((theta / s) * proj);
  Eigen::Map<Eigen::Vector2d>{out} = UnitVectorManifold::tangentBasis(xv).transpose() * log;
}

}  // namespace

void Manifold::minusJacobianWrtFirst(const double* x, const double* x0, double* J) const {
  const int a = AmbientSize();
  const int t = TangentSize();
  std::vector<double> xp(a), xm(a), d(t, 0.0), rp(t), rm(t);
  const double h = 1e-6;
  for (int k = 0; k < t; ++k) {
    d[k] = h;
    Plus(x, d.data(), xp.data());
    d[k] = -h;
    Plus(x, d.data(), xm.data());
    d[k] = 0.0;
    Minus(xp.data(), x0, rp.data());
    Minus(xm.data(), x0, rm.data());
    for (int r = 0; r < t; ++r) J[r * t + k] = (rp[r] - rm[r]) / (2.0 * h);
  }
}

// ---------------------------------------------------------------- vector
bool VectorManifold::Plus(const double* x, const double* delta, double* out) const {
  for (int i = 0; i < dim_; ++i) out[i] = x[i] + delta[i];
  return true;
}
bool VectorManifold::PlusJacobian(const double*, double* J) const {
  Eigen::Map<RowMat>(J, dim_, dim_).setIdentity();
  return true;
}
bool VectorManifold::Minus(const double* y, const double* x, double* out) const {
  for (int i = 0; i < dim_; ++i) out[i] = y[i] - x[i];
  return true;
}
bool VectorManifold::MinusJacobian(const double*, double* J) const {
  Eigen::Map<RowMat>(J, dim_, dim_).setIdentity();
  return true;
}
void VectorManifold::minusJacobianWrtFirst(const double*, const double*, double* J) const {
  Eigen::Map<RowMat>(J, dim_, dim_).setIdentity();
}

// ---------------------------------------------------------------- rotation
bool RotationManifold::Plus(const double* x, const double* delta, double* out) const {
  quatPlus(x, delta, out);
  return true;
}
bool RotationManifold::PlusJacobian(const double* x, double* J) const {
  quatPlusJacobian(x, Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>>(J));
  return true;
}
bool RotationManifold::Minus(const double* y, const double* x, double* out) const {
  quatMinus(y, x, out);
  return true;
}
bool RotationManifold::MinusJacobian(const double* x, double* J) const {
  quatMinusJacobian(x, Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(J));
  return true;
}
void RotationManifold::minusJacobianWrtFirst(const double* x, const double* x0, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{J} = quatRightJacobianOfMinus(x, x0);
}

// ---------------------------------------------------------------- pose
bool PoseManifold::Plus(const double* x, const double* delta, double* out) const {
  for (int i = 0; i < 3; ++i) out[i] = x[i] + delta[i];
  quatPlus(x + 3, delta + 3, out + 3);
  return true;
}
bool PoseManifold::PlusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> Jm(J);
  Jm.setZero();
  Jm.topLeftCorner<3, 3>().setIdentity();
  quatPlusJacobian(x + 3, Jm.bottomRightCorner<4, 3>());
  return true;
}
bool PoseManifold::Minus(const double* y, const double* x, double* out) const {
  for (int i = 0; i < 3; ++i) out[i] = y[i] - x[i];
  quatMinus(y + 3, x + 3, out + 3);
  return true;
}
bool PoseManifold::MinusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> Jm(J);
  Jm.setZero();
  Jm.topLeftCorner<3, 3>().setIdentity();
  quatMinusJacobian(x + 3, Jm.bottomRightCorner<3, 4>());
  return true;
}
void PoseManifold::minusJacobianWrtFirst(const double* x, const double* x0, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> Jm(J);
  Jm.setZero();
  Jm.topLeftCorner<3, 3>().setIdentity();
  Jm.bottomRightCorner<3, 3>() = quatRightJacobianOfMinus(x + 3, x0 + 3);
}

// ---------------------------------------------------------------- S^2
Eigen::Matrix<double, 3, 2> UnitVectorManifold::tangentBasis(const Eigen::Vector3d& x) {
  // Householder reflection H = I - 2 h h^T / h^T h with h = x + s e3 maps x to -s e3, so its
  // first two columns are orthonormal and orthogonal to x.
  const double s = x.z() >= 0.0 ? 1.0 : -1.0;
  Eigen::Vector3d h = x;
  h.z() += s;
  const Eigen::Matrix3d H = Eigen::Matrix3d::Identity() - (2.0 / h.squaredNorm()) * h * h.transpose();
  return H.leftCols<2>();
}
bool UnitVectorManifold::Plus(const double* x, const double* delta, double* out) const {
  s2Plus(x, delta, out);
  return true;
}
bool UnitVectorManifold::PlusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 3, 2, Eigen::RowMajor>>{J} =
      tangentBasis(Eigen::Map<const Eigen::Vector3d>(x));
  return true;
}
bool UnitVectorManifold::Minus(const double* y, const double* x, double* out) const {
  s2Minus(y, x, out);
  return true;
}
bool UnitVectorManifold::MinusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>{J} =
      tangentBasis(Eigen::Map<const Eigen::Vector3d>(x)).transpose();
  return true;
}

// ---------------------------------------------------------------- line
bool LineManifold::Plus(const double* x, const double* delta, double* out) const {
  quatPlus(x, delta, out);
  out[4] = wrapAngle(x[4] + delta[3]);
  return true;
}
bool LineManifold::PlusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 5, 4, Eigen::RowMajor>> Jm(J);
  Jm.setZero();
  quatPlusJacobian(x, Jm.topLeftCorner<4, 3>());
  Jm(4, 3) = 1.0;
  return true;
}
bool LineManifold::Minus(const double* y, const double* x, double* out) const {
  quatMinus(y, x, out);
  out[3] = wrapAngle(y[4] - x[4]);
  return true;
}
bool LineManifold::MinusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 4, 5, Eigen::RowMajor>> Jm(J);
  Jm.setZero();
  quatMinusJacobian(x, Jm.topLeftCorner<3, 4>());
  Jm(3, 4) = 1.0;
  return true;
}

// ---------------------------------------------------------------- plane
bool PlaneManifold::Plus(const double* x, const double* delta, double* out) const {
  s2Plus(x, delta, out);
  out[3] = x[3] + delta[2];
  return true;
}
bool PlaneManifold::PlusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> Jm(J);
  Jm.setZero();
  Jm.topLeftCorner<3, 2>() = UnitVectorManifold::tangentBasis(Eigen::Map<const Eigen::Vector3d>(x));
  Jm(3, 2) = 1.0;
  return true;
}
bool PlaneManifold::Minus(const double* y, const double* x, double* out) const {
  s2Minus(y, x, out);
  out[2] = y[3] - x[3];
  return true;
}
bool PlaneManifold::MinusJacobian(const double* x, double* J) const {
  Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> Jm(J);
  Jm.setZero();
  Jm.topLeftCorner<2, 3>() =
      UnitVectorManifold::tangentBasis(Eigen::Map<const Eigen::Vector3d>(x)).transpose();
  Jm(2, 3) = 1.0;
  return true;
}

// ---------------------------------------------------------------- Plücker
void lineFromPlucker(const Eigen::Vector3d& m, const Eigen::Vector3d& d, double* line5) {
  const Eigen::Vector3d u2 = d.normalized();
  Eigen::Vector3d u1;
  if (m.norm() > 1e-12 * d.norm()) {
    u1 = m.normalized();
  } else {
    // Line through the origin: any unit vector orthogonal to d.
    u1 = UnitVectorManifold::tangentBasis(u2).col(0);
  }
  const Eigen::Vector3d u3 = u1.cross(u2);
  Eigen::Matrix3d U;
  U << u1, u2, u3;
  Eigen::Map<Eigen::Quaterniond>{line5} = Eigen::Quaterniond(U).normalized();
  line5[4] = std::atan2(d.norm(), m.norm());
}

void lineToPlucker(const double* line5, Eigen::Vector3d* m, Eigen::Vector3d* d) {
  const Eigen::Matrix3d U = Eigen::Map<const Eigen::Quaterniond>(line5).toRotationMatrix();
  *m = std::cos(line5[4]) * U.col(0);
  *d = std::sin(line5[4]) * U.col(1);
}

// ---------------------------------------------------------------- instances
namespace manifolds {
const ManifoldPtr& pose() {
  static const ManifoldPtr m = std::make_shared<PoseManifold>();
  return m;
}
const ManifoldPtr& rotation() {
  static const ManifoldPtr m = std::make_shared<RotationManifold>();
  return m;
}
const ManifoldPtr& unitVector() {
  static const ManifoldPtr m = std::make_shared<UnitVectorManifold>();
  return m;
}
const ManifoldPtr& line() {
  static const ManifoldPtr m = std::make_shared<LineManifold>();
  return m;
}
const ManifoldPtr& plane() {
  static const ManifoldPtr m = std::make_shared<PlaneManifold>();
  return m;
}
ManifoldPtr vector(int dim) {
  static const std::array<ManifoldPtr, 17> cache = [] {
    std::array<ManifoldPtr, 17> c;
    for (int i = 1; i <= 16; ++i) c[i] = std::make_shared<VectorManifold>(i);
    return c;
  }();
  if (dim >= 1 && dim <= 16) return cache[dim];
  return std::make_shared<VectorManifold>(dim);
}
}  // namespace manifolds

}  // namespace raillomer
