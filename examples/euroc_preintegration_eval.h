#pragma once
// EuRoC V1_02 (issue 6, Run 1): preintegrate the real IMU over fixed windows with the ground-truth
// biases and compare the deltas with the ground truth. Header-only; shared by the program
// examples/euroc_preintegration.cc and the data test tests/io/test_euroc_preintegration.cc.
//
// Frames (io/euroc.h, SOURCE.md of both folders): the state ground truth is for the IMU body S
// itself (p_RS_R, q_RS; the biases b_w_RS_S, b_a_RS_S are in S), and the raw IMU is in the same S,
// so no body-to-IMU transform is applied: B = S, W = R (z up).
//
// Per window [t_i, t_j] (both IMU sample times, j - i = the IMU samples nearest the window length):
//   - GT state at t_i and t_j interpolated between the two bracketing GT rows (both streams are
//     200 Hz, but Kimera's rounding put the IMU stamps ~3.1 us before the GT rows, so they never
//     coincide exactly): slerp for q_w_b, linear for p, v and biases.
//   - linearization bias = GT [b_a, b_w] at t_i; preintegration with factors::PreintegratedImuOdom
//     (use_odometer = false), dt from the exact int64 ns stamps.
//   - GT deltas (factors/preintegrated_imu_odom.h): gamma_gt = R_i^T R_j,
//     alpha_gt = R_i^T (p_j - p_i - v_i dT + 1/2 g^W dT^2), beta_gt = R_i^T (v_j - v_i + g^W dT),
//     g^W = [0, 0, g] with g = params.gravity_mps2 (9.81 m/s^2, as used in the data's SOURCE.md).
//   - errors: rotation |Log(gamma^T gamma_gt)| (deg), position |alpha - alpha_gt| (m),
//     velocity |beta - beta_gt| (m/s).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/factors/preintegrated_imu_odom.h"
#include "raillomer/graph/so3.h"
#include "raillomer/io/euroc.h"

namespace raillomer::examples {

struct EurocWindowOptions {
  double window_s = 1.0;  // window length, s (issue 6: 1 s)
  int max_windows = 0;    // 0 = every full window the IMU and GT overlap allows
  bool use_gt_bias = true;  // false: zero linearization bias (shows how much the bias matters)
  // A window whose GT interpolation spans two rows further apart than this, or whose IMU has a
  // step longer than this, is skipped and counted (never silently): both streams are 200 Hz
  // (5 ms), so 2.5 periods means at least one missing row, where linear/slerp interpolation and
  // the midpoint integration would no longer be at the data's own resolution.
  double max_gap_s = 0.0125;
  factors::ImuOdomParams params = [] {
    factors::ImuOdomParams p;
    p.use_odometer = false;  // EuRoC has no odometer
    p.gravity_mps2 = 9.81;   // SOURCE.md (euroc_v102_imu0_first40s): gravity 9.81 m/s^2
    return p;
  }();
};

struct EurocWindowError {
  double t_start_s = 0.0;   // UNIX epoch s
  double dt_s = 0.0;        // window length actually integrated, s
  int num_samples = 0;      // IMU samples in the window, both ends included
  double rot_err_deg = 0.0;
  double pos_err_m = 0.0;
  double vel_err_mps = 0.0;
};

struct EurocWindowResult {
  std::vector<EurocWindowError> windows;
  int skipped_windows = 0;  // windows with a gap > max_gap_s (see EurocWindowOptions)
  double mean_rot_err_deg = 0.0, max_rot_err_deg = 0.0;
  double mean_pos_err_m = 0.0, max_pos_err_m = 0.0;
  double mean_vel_err_mps = 0.0, max_vel_err_mps = 0.0;
};

namespace detail {

struct InterpolatedState {
  Eigen::Quaterniond q_w_b;
  Eigen::Vector3d p_w_b, v_w, accel_bias, gyro_bias;
};

// GT state at t_ns, or false when t_ns is outside the GT or the bracketing rows are too far apart.
inline bool interpolateGroundTruth(const io::EurocGroundTruthLog& gt, std::int64_t t_ns, std::int64_t max_gap_ns,
                                   InterpolatedState* out) {
  const auto& ts = gt.t_ns;
  if (ts.empty() || t_ns < ts.front() || t_ns > ts.back()) return false;
  auto it = std::upper_bound(ts.begin(), ts.end(), t_ns);  // first row after t_ns
  std::size_t k1 = static_cast<std::size_t>(it - ts.begin());
  if (k1 == ts.size()) k1 = ts.size() - 1;  // t_ns == last row
  const std::size_t k0 = k1 > 0 ? k1 - 1 : 0;
  const std::int64_t span_ns = ts[k1] - ts[k0];
  if (span_ns > max_gap_ns) return false;
  const double u = span_ns > 0 ? static_cast<double>(t_ns - ts[k0]) / static_cast<double>(span_ns) : 0.0;
  const io::GroundTruthState& a = gt.states[k0];
  const io::GroundTruthState& b = gt.states[k1];
  out->q_w_b = a.q_w_b.slerp(u, b.q_w_b).normalized();
  out->p_w_b = (1.0 - u) * a.p_w_b + u * b.p_w_b;
  out->v_w = (1.0 - u) * a.v_w + u * b.v_w;
  out->accel_bias = (1.0 - u) * a.accel_bias + u * b.accel_bias;
  out->gyro_bias = (1.0 - u) * a.gyro_bias + u * b.gyro_bias;
  return true;
}

}  // namespace detail

// Consecutive windows (each starts where the previous one ended) from the first IMU sample inside
// the GT. Throws std::invalid_argument on window_s <= 0 or max_gap_s <= 0.
inline EurocWindowResult evaluateEurocWindows(const io::EurocImuLog& imu, const io::EurocGroundTruthLog& gt,
                                              const EurocWindowOptions& options) {
  if (!(options.window_s > 0.0)) throw std::invalid_argument("evaluateEurocWindows: window_s must be > 0 s");
  if (!(options.max_gap_s > 0.0)) throw std::invalid_argument("evaluateEurocWindows: max_gap_s must be > 0 s");
  const std::int64_t window_ns = std::llround(options.window_s * 1e9);
  const std::int64_t max_gap_ns = std::llround(options.max_gap_s * 1e9);
  const Eigen::Vector3d g_w(0.0, 0.0, options.params.gravity_mps2);
  const double kDegPerRad = 180.0 / std::acos(-1.0);
  const std::size_t n = imu.t_ns.size();

  EurocWindowResult result;
  std::size_t i = 0;
  while (i < n && (gt.t_ns.empty() || imu.t_ns[i] < gt.t_ns.front())) ++i;
  while (i + 1 < n) {
    if (options.max_windows > 0 && static_cast<int>(result.windows.size()) >= options.max_windows) break;
    // End sample: the one nearest t_i + window.
    const std::int64_t target_ns = imu.t_ns[i] + window_ns;
    auto it = std::lower_bound(imu.t_ns.begin() + static_cast<long>(i), imu.t_ns.end(), target_ns);
    if (it == imu.t_ns.end()) break;  // the last window would be short: stop
    std::size_t j = static_cast<std::size_t>(it - imu.t_ns.begin());
    if (j > i + 1 && (imu.t_ns[j] - target_ns) > (target_ns - imu.t_ns[j - 1])) --j;
    if (j <= i) break;

    detail::InterpolatedState si, sj;
    const bool gt_ok = detail::interpolateGroundTruth(gt, imu.t_ns[i], max_gap_ns, &si) &&
                       detail::interpolateGroundTruth(gt, imu.t_ns[j], max_gap_ns, &sj);
    if (!gt_ok && imu.t_ns[j] > gt.t_ns.back()) break;  // past the end of the GT
    bool imu_ok = true;
    for (std::size_t k = i + 1; k <= j; ++k)
      if (imu.t_ns[k] - imu.t_ns[k - 1] > max_gap_ns) imu_ok = false;
    if (!gt_ok || !imu_ok) {
      ++result.skipped_windows;
      i = j;
      continue;
    }

    factors::PreintegratedImuOdom::Vector6d bias_lin;
    bias_lin << si.accel_bias, si.gyro_bias;
    if (!options.use_gt_bias) bias_lin.setZero();
    factors::PreintegratedImuOdom pim(options.params, bias_lin, 1.0, imu.samples[i].accel_b, imu.samples[i].gyro_b,
                                      0.0);
    for (std::size_t k = i + 1; k <= j; ++k) {
      const double dt_s = static_cast<double>(imu.t_ns[k] - imu.t_ns[k - 1]) * 1e-9;
      if (!pim.integrate(dt_s, imu.samples[k].accel_b, imu.samples[k].gyro_b, 0.0))
        throw std::invalid_argument("evaluateEurocWindows: IMU sample " + std::to_string(k) +
                                    " (0-based data row) is not finite or not after the previous one");
    }

    const double dT = pim.deltaT();
    const Eigen::Matrix3d R_i = si.q_w_b.toRotationMatrix();
    const Eigen::Quaterniond gamma_gt = si.q_w_b.conjugate() * sj.q_w_b;
    const Eigen::Vector3d alpha_gt = R_i.transpose() * (sj.p_w_b - si.p_w_b - si.v_w * dT + 0.5 * g_w * dT * dT);
    const Eigen::Vector3d beta_gt = R_i.transpose() * (sj.v_w - si.v_w + g_w * dT);

    EurocWindowError e;
    e.t_start_s = imu.samples[i].t;
    e.dt_s = dT;
    e.num_samples = pim.numSamples();
    e.rot_err_deg = so3::logQuat(Eigen::Quaterniond(pim.gamma().conjugate() * gamma_gt)).norm() * kDegPerRad;
    e.pos_err_m = (pim.alpha() - alpha_gt).norm();
    e.vel_err_mps = (pim.beta() - beta_gt).norm();
    result.windows.push_back(e);
    i = j;
  }

  for (const auto& w : result.windows) {
    result.mean_rot_err_deg += w.rot_err_deg;
    result.mean_pos_err_m += w.pos_err_m;
    result.mean_vel_err_mps += w.vel_err_mps;
    result.max_rot_err_deg = std::max(result.max_rot_err_deg, w.rot_err_deg);
    result.max_pos_err_m = std::max(result.max_pos_err_m, w.pos_err_m);
    result.max_vel_err_mps = std::max(result.max_vel_err_mps, w.vel_err_mps);
  }
  if (!result.windows.empty()) {
    const double count = static_cast<double>(result.windows.size());
    result.mean_rot_err_deg /= count;
    result.mean_pos_err_m /= count;
    result.mean_vel_err_mps /= count;
  }
  return result;
}

}  // namespace raillomer::examples
