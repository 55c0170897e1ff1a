#pragma once
// AutoDiff reference residuals for the LiDAR / rail-plane / preintegrated-GNSS factors
// (benchmarks/bench_lidar_factors.cc times them against the analytic factors; the factor tests
// prove that both compute the same whitened residual and the same tangent Jacobian).
//
// Each functor takes the SAME ambient parameter blocks as the factor (pose [p, q_xyzw] 7,
// velocity 3, bias 6), recomputes the residual with templated code, and whitens it with the
// factor's square-root information matrix, so that ceres::AutoDiffCostFunction returns the same
// thing as raillomer::FactorCostFunction: whitened residual and ambient Jacobians.
// make*AutoDiff(factor) builds the cost function from the factor's own measurement accessors.
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/autodiff_cost_function.h>

#include "raillomer/factors/gnss_preintegrated.h"
#include "raillomer/factors/lidar_edge.h"
#include "raillomer/factors/lidar_plane.h"
#include "raillomer/factors/rail_plane.h"
#include "raillomer/graph/so3.h"

namespace raillomer::bench {

namespace detail {
template <typename T>
void poseFromBlock(const T* x, Eigen::Matrix<T, 3, 3>* R, Eigen::Matrix<T, 3, 1>* p) {
  const Eigen::Quaternion<T> q(x[6], x[3], x[4], x[5]);  // Eigen ctor order (w, x, y, z)
  *R = q.toRotationMatrix();
  *p = Eigen::Matrix<T, 3, 1>(x[0], x[1], x[2]);
}

template <int N>
Eigen::Matrix<double, N, N> sqrtInfo(const Factor& f) {
  if (!f.noise()) return Eigen::Matrix<double, N, N>::Identity();
  return f.noise()->sqrtInformationMatrix();
}
}  // namespace detail

// ---------------------------------------------------------------- lidar_edge
struct LidarEdgeResidual {
  Eigen::Vector3d p_l, e1_w;
  Eigen::Matrix<double, 2, 3> Bt;
  Eigen::Matrix3d R_b_l;
  Eigen::Vector3d t_b_l;
  Eigen::Matrix2d sqrt_info;

  explicit LidarEdgeResidual(const factors::LidarEdgeFactor& f)
      : p_l(f.pointL()),
        e1_w(f.lineOriginW()),
        Bt(f.orthogonalBasisT()),
        R_b_l(f.fixedExtrinsic().rotation()),
        t_b_l(f.fixedExtrinsic().translation()),
        sqrt_info(detail::sqrtInfo<2>(f)) {}

  template <typename T>
  void compute(const T* x, const Eigen::Matrix<T, 3, 3>& R_bl, const Eigen::Matrix<T, 3, 1>& t_bl, T* r) const {
    Eigen::Matrix<T, 3, 3> R_wb;
    Eigen::Matrix<T, 3, 1> p_wb;
    detail::poseFromBlock(x, &R_wb, &p_wb);
    const Eigen::Matrix<T, 3, 1> p_w = R_wb * (R_bl * p_l.cast<T>() + t_bl) + p_wb;
    Eigen::Map<Eigen::Matrix<T, 2, 1>>{r} = sqrt_info.cast<T>() * (Bt.cast<T>() * (p_w - e1_w.cast<T>()));
  }
  template <typename T>
  bool operator()(const T* x, T* r) const {
    compute<T>(x, R_b_l.cast<T>(), t_b_l.cast<T>(), r);
    return true;
  }
};
struct LidarEdgeExtrinsicResidual : LidarEdgeResidual {
  using LidarEdgeResidual::LidarEdgeResidual;
  template <typename T>
  bool operator()(const T* x, const T* ext, T* r) const {
    Eigen::Matrix<T, 3, 3> R_bl;
    Eigen::Matrix<T, 3, 1> t_bl;
    detail::poseFromBlock(ext, &R_bl, &t_bl);
    compute<T>(x, R_bl, t_bl, r);
    return true;
  }
};

// ---------------------------------------------------------------- lidar_plane
struct LidarPlaneResidual {
  Eigen::Vector3d p_l, n_w;
  double d_w;
  Eigen::Matrix3d R_b_l;
  Eigen::Vector3d t_b_l;
  double sqrt_info;

  explicit LidarPlaneResidual(const factors::LidarPlaneFactor& f)
      : p_l(f.pointL()),
        n_w(f.normalW()),
        d_w(f.offsetW()),
        R_b_l(f.fixedExtrinsic().rotation()),
        t_b_l(f.fixedExtrinsic().translation()),
        sqrt_info(detail::sqrtInfo<1>(f)(0, 0)) {}

  template <typename T>
  void compute(const T* x, const Eigen::Matrix<T, 3, 3>& R_bl, const Eigen::Matrix<T, 3, 1>& t_bl, T* r) const {
    Eigen::Matrix<T, 3, 3> R_wb;
    Eigen::Matrix<T, 3, 1> p_wb;
    detail::poseFromBlock(x, &R_wb, &p_wb);
    const Eigen::Matrix<T, 3, 1> p_w = R_wb * (R_bl * p_l.cast<T>() + t_bl) + p_wb;
    r[0] = T(sqrt_info) * (n_w.cast<T>().dot(p_w) + T(d_w));
  }
  template <typename T>
  bool operator()(const T* x, T* r) const {
    compute<T>(x, R_b_l.cast<T>(), t_b_l.cast<T>(), r);
    return true;
  }
};
struct LidarPlaneExtrinsicResidual : LidarPlaneResidual {
  using LidarPlaneResidual::LidarPlaneResidual;
  template <typename T>
  bool operator()(const T* x, const T* ext, T* r) const {
    Eigen::Matrix<T, 3, 3> R_bl;
    Eigen::Matrix<T, 3, 1> t_bl;
    detail::poseFromBlock(ext, &R_bl, &t_bl);
    compute<T>(x, R_bl, t_bl, r);
    return true;
  }
};

// ---------------------------------------------------------------- rail_plane
struct RailPlaneResidual {
  Eigen::Vector3d n_k, n_m;
  double d_k, d_m;
  Eigen::Matrix<double, 2, 3> Bt;
  Eigen::Matrix3d R_b_l;
  Eigen::Vector3d t_b_l;
  Eigen::Matrix3d sqrt_info;

  explicit RailPlaneResidual(const factors::RailPlaneFactor& f)
      : n_k(f.normalK()),
        n_m(f.normalK1()),
        d_k(f.offsetK()),
        d_m(f.offsetK1()),
        Bt(UnitVectorManifold::tangentBasis(f.normalK1()).transpose()),
        R_b_l(f.fixedExtrinsic().rotation()),
        t_b_l(f.fixedExtrinsic().translation()),
        sqrt_info(detail::sqrtInfo<3>(f)) {}

  // The plane of L_k carried through the composed transform T_{L_{k+1} L_k}, written as a
  // transform chain (independently of the factor's closed-form expressions).
  template <typename T>
  void compute(const T* x0, const T* x1, const Eigen::Matrix<T, 3, 3>& R_bl, const Eigen::Matrix<T, 3, 1>& t_bl,
               T* r) const {
    using std::atan2;
    using std::sqrt;
    Eigen::Matrix<T, 3, 3> R0, R1;
    Eigen::Matrix<T, 3, 1> p0, p1;
    detail::poseFromBlock(x0, &R0, &p0);
    detail::poseFromBlock(x1, &R1, &p1);
    // T_w_l_i = T_w_b_i T_b_l;  T_{L1 L0} = T_w_l_1^-1 T_w_l_0.
    const Eigen::Matrix<T, 3, 3> R_wl0 = R0 * R_bl, R_wl1 = R1 * R_bl;
    const Eigen::Matrix<T, 3, 1> t_wl0 = R0 * t_bl + p0, t_wl1 = R1 * t_bl + p1;
    const Eigen::Matrix<T, 3, 3> R_10 = R_wl1.transpose() * R_wl0;
    const Eigen::Matrix<T, 3, 1> t_10 = R_wl1.transpose() * (t_wl0 - t_wl1);
    const Eigen::Matrix<T, 3, 1> y = R_10 * n_k.cast<T>();
    const T d_pred = T(d_k) - y.dot(t_10);
    const Eigen::Matrix<T, 2, 1> a = Bt.cast<T>() * y;
    const T c = n_m.cast<T>().dot(y);
    const T s = sqrt(a.squaredNorm());
    const T k = s > T(1e-8) ? atan2(s, c) / s : T(1) / c;
    Eigen::Matrix<T, 3, 1> res;
    res << k * a(0), k * a(1), d_pred - T(d_m);
    Eigen::Map<Eigen::Matrix<T, 3, 1>>{r} = sqrt_info.cast<T>() * res;
  }
  template <typename T>
  bool operator()(const T* x0, const T* x1, T* r) const {
    compute<T>(x0, x1, R_b_l.cast<T>(), t_b_l.cast<T>(), r);
    return true;
  }
};
struct RailPlaneExtrinsicResidual : RailPlaneResidual {
  using RailPlaneResidual::RailPlaneResidual;
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* ext, T* r) const {
    Eigen::Matrix<T, 3, 3> R_bl;
    Eigen::Matrix<T, 3, 1> t_bl;
    detail::poseFromBlock(ext, &R_bl, &t_bl);
    compute<T>(x0, x1, R_bl, t_bl, r);
    return true;
  }
};

// ---------------------------------------------------------------- gnss_preintegrated
struct GnssPreintegratedResidual {
  factors::PartialPreintegration pre;
  Eigen::Vector3d z_w, p_b_ant;
  double g;
  Eigen::Matrix3d sqrt_info;

  explicit GnssPreintegratedResidual(const factors::GnssPreintegratedFactor& f)
      : pre(f.preintegration()),
        z_w(f.measurement()),
        p_b_ant(f.leverArm()),
        g(f.gravity()),
        sqrt_info(detail::sqrtInfo<3>(f)) {}

  template <typename T>
  void compute(const T* x, const T* v, const Eigen::Matrix<T, 3, 1>& alpha, const Eigen::Matrix<T, 3, 3>& Gamma,
               T* r) const {
    Eigen::Matrix<T, 3, 3> R;
    Eigen::Matrix<T, 3, 1> p;
    detail::poseFromBlock(x, &R, &p);
    const Eigen::Matrix<T, 3, 1> vel(v[0], v[1], v[2]);
    const T dt(pre.dt);
    const Eigen::Matrix<T, 3, 1> g_w(T(0), T(0), T(g));
    const Eigen::Matrix<T, 3, 1> p_ant =
        p + vel * dt - T(0.5) * g_w * dt * dt + R * alpha + R * (Gamma * p_b_ant.cast<T>());
    Eigen::Map<Eigen::Matrix<T, 3, 1>>{r} = sqrt_info.cast<T>() * (p_ant - z_w.cast<T>());
  }
  template <typename T>
  bool operator()(const T* x, const T* v, T* r) const {
    compute<T>(x, v, pre.alpha.cast<T>(), pre.gamma.toRotationMatrix().cast<T>(), r);
    return true;
  }
};
struct GnssPreintegratedBiasResidual : GnssPreintegratedResidual {
  using GnssPreintegratedResidual::GnssPreintegratedResidual;
  template <typename T>
  bool operator()(const T* x, const T* v, const T* b, T* r) const {
    const Eigen::Matrix<T, 3, 1> dba = Eigen::Matrix<T, 3, 1>(b[0], b[1], b[2]) - pre.ba0.cast<T>();
    const Eigen::Matrix<T, 3, 1> dbg = Eigen::Matrix<T, 3, 1>(b[3], b[4], b[5]) - pre.bg0.cast<T>();
    const Eigen::Matrix<T, 3, 1> alpha =
        pre.alpha.cast<T>() + pre.dalpha_dba.cast<T>() * dba + pre.dalpha_dbg.cast<T>() * dbg;
    const Eigen::Matrix<T, 3, 3> Gamma =
        pre.gamma.toRotationMatrix().cast<T>() * so3::exp<T>(Eigen::Matrix<T, 3, 1>(pre.dgamma_dbg.cast<T>() * dbg));
    compute<T>(x, v, alpha, Gamma, r);
    return true;
  }
};

// ---------------------------------------------------------------- factories
// A new AutoDiff cost function equal to FactorCostFunction(factor) (caller owns it).
inline ceres::CostFunction* makeAutoDiff(const factors::LidarEdgeFactor& f) {
  if (f.estimatesExtrinsic())
    return new ceres::AutoDiffCostFunction<LidarEdgeExtrinsicResidual, 2, 7, 7>(new LidarEdgeExtrinsicResidual(f));
  return new ceres::AutoDiffCostFunction<LidarEdgeResidual, 2, 7>(new LidarEdgeResidual(f));
}
inline ceres::CostFunction* makeAutoDiff(const factors::LidarPlaneFactor& f) {
  if (f.estimatesExtrinsic())
    return new ceres::AutoDiffCostFunction<LidarPlaneExtrinsicResidual, 1, 7, 7>(new LidarPlaneExtrinsicResidual(f));
  return new ceres::AutoDiffCostFunction<LidarPlaneResidual, 1, 7>(new LidarPlaneResidual(f));
}
inline ceres::CostFunction* makeAutoDiff(const factors::RailPlaneFactor& f) {
  if (f.estimatesExtrinsic())
    return new ceres::AutoDiffCostFunction<RailPlaneExtrinsicResidual, 3, 7, 7, 7>(new RailPlaneExtrinsicResidual(f));
  return new ceres::AutoDiffCostFunction<RailPlaneResidual, 3, 7, 7>(new RailPlaneResidual(f));
}
inline ceres::CostFunction* makeAutoDiff(const factors::GnssPreintegratedFactor& f) {
  if (f.usesBias())
    return new ceres::AutoDiffCostFunction<GnssPreintegratedBiasResidual, 3, 7, 3, 6>(
        new GnssPreintegratedBiasResidual(f));
  return new ceres::AutoDiffCostFunction<GnssPreintegratedResidual, 3, 7, 3>(new GnssPreintegratedResidual(f));
}

}  // namespace raillomer::bench
