#pragma once
// AutoDiff reference for the IMU/odometer preintegration factor (factors/imu_odom_factor.h):
// the factor's own templated residual (ImuOdomFactor::residualTemplated, same ambient blocks:
// pose [p, q_xyzw] 7, v 3, bias 6, scale 1), whitened by the factor's square-root information,
// so that ceres::AutoDiffCostFunction returns what raillomer::FactorCostFunction returns
// (whitened residual, ambient Jacobians). benchmarks/bench_preintegration.cc times both; the
// test (tests/factors/test_imu_odom_preintegration.cc) proves they compute the same thing.
#include <memory>

#include <Eigen/Core>
#include <ceres/autodiff_cost_function.h>

#include "raillomer/factors/imu_odom_factor.h"

namespace raillomer::bench {

template <int kRows>
struct ImuOdomWhitenedResidual {
  explicit ImuOdomWhitenedResidual(std::shared_ptr<const factors::ImuOdomFactor> f)
      : factor(std::move(f)), sqrt_info(factor->noise()->sqrtInformationMatrix()) {}

  template <typename T>
  bool whiten(const T* const* blocks, T* residual) const {
    Eigen::Matrix<T, kRows, 1> r;
    if (!factor->residualTemplated(blocks, r.data())) return false;
    Eigen::Map<Eigen::Matrix<T, kRows, 1>> out(residual);
    out = sqrt_info.template cast<T>() * r;
    return true;
  }

  std::shared_ptr<const factors::ImuOdomFactor> factor;
  Eigen::Matrix<double, kRows, kRows> sqrt_info;
};

// IMU+ODO form: 8 blocks x_i v_i b_i c_i x_j v_j b_j c_j, residual 19.
struct ImuOdomAutoDiff : ImuOdomWhitenedResidual<19> {
  using ImuOdomWhitenedResidual<19>::ImuOdomWhitenedResidual;
  template <typename T>
  bool operator()(const T* xi, const T* vi, const T* bi, const T* ci, const T* xj, const T* vj, const T* bj,
                  const T* cj, T* residual) const {
    const T* blocks[8] = {xi, vi, bi, ci, xj, vj, bj, cj};
    return whiten(blocks, residual);
  }
};

// IMU-only twin: 6 blocks x_i v_i b_i x_j v_j b_j, residual 15.
struct ImuOnlyAutoDiff : ImuOdomWhitenedResidual<15> {
  using ImuOdomWhitenedResidual<15>::ImuOdomWhitenedResidual;
  template <typename T>
  bool operator()(const T* xi, const T* vi, const T* bi, const T* xj, const T* vj, const T* bj, T* residual) const {
    const T* blocks[6] = {xi, vi, bi, xj, vj, bj};
    return whiten(blocks, residual);
  }
};

inline ceres::CostFunction* makeImuOdomAutoDiff(std::shared_ptr<const factors::ImuOdomFactor> f) {
  return new ceres::AutoDiffCostFunction<ImuOdomAutoDiff, 19, 7, 3, 6, 1, 7, 3, 6, 1>(
      new ImuOdomAutoDiff(std::move(f)));
}

inline ceres::CostFunction* makeImuOnlyAutoDiff(std::shared_ptr<const factors::ImuOdomFactor> f) {
  return new ceres::AutoDiffCostFunction<ImuOnlyAutoDiff, 15, 7, 3, 6, 7, 3, 6>(new ImuOnlyAutoDiff(std::move(f)));
}

}  // namespace raillomer::bench
