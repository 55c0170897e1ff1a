// Sliding-window IMU + odometer + GNSS estimator (see inertial_gnss.h).
#include "raillomer/pipeline/inertial_gnss.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "nav_state_blocks.h"
#include "raillomer/eval/alignment.h"
#include "raillomer/eval/metrics.h"
#include "raillomer/factors/gnss_preintegrated.h"
#include "raillomer/factors/imu_odom_factor.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/linear_factor.h"
#include "raillomer/graph/manifold.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/sliding_window.h"
#include "raillomer/graph/values.h"

namespace raillomer::pipeline {
namespace {

using Vector6d = factors::PreintegratedImuOdom::Vector6d;

// Two times closer than this are the same instant (1 ns: the resolution of the file formats).
constexpr double kSameTimeS = 1e-9;

struct Sample {
  double t = 0.0;
  Eigen::Vector3d acc_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_b = Eigen::Vector3d::Zero();
  double speed = 0.0;
};

Sample lerp(const Sample& a, const Sample& b, double t) {
  const double u = (t - a.t) / (b.t - a.t);
  Sample s;
  s.t = t;
  s.acc_b = a.acc_b + u * (b.acc_b - a.acc_b);
  s.gyro_b = a.gyro_b + u * (b.gyro_b - a.gyro_b);
  s.speed = a.speed + u * (b.speed - a.speed);
  return s;
}

class OdometerInterpolator {
 public:
  explicit OdometerInterpolator(const std::vector<io::OdometerSample>& odo) : odo_(odo) {}
  double at(double t) {
    if (odo_.empty() || t < odo_.front().t - kSameTimeS || t > odo_.back().t + kSameTimeS)
      throw std::runtime_error("inertial_gnss: no odometer speed at t = " + std::to_string(t) +
                               " s (odometer covers [" + (odo_.empty() ? std::string("none") :
                               std::to_string(odo_.front().t) + ", " + std::to_string(odo_.back().t)) + "] s)");
    while (idx_ + 1 < odo_.size() && odo_[idx_ + 1].t < t) ++idx_;
    if (idx_ + 1 >= odo_.size()) return odo_.back().speed;
    const auto& a = odo_[idx_];
    const auto& b = odo_[idx_ + 1];
    if (t <= a.t) return a.speed;
    return a.speed + (t - a.t) / (b.t - a.t) * (b.speed - a.speed);
  }

 private:
  const std::vector<io::OdometerSample>& odo_;
  size_t idx_ = 0;
};

KeyframeEstimate readState(const Values& values, std::uint64_t i, double t, bool odometer) {
  const detail::NavState n = detail::readNavState(values, i, odometer);
  KeyframeEstimate e;
  e.t = t;
  e.p_w_b = n.T_w_b.translation();
  e.q_w_b = Eigen::Quaterniond(n.T_w_b.rotation()).normalized();
  e.v_w = n.v_w;
  e.accel_bias = n.accel_bias;
  e.gyro_bias = n.gyro_bias;
  e.odom_scale = n.odom_scale;
  return e;
}

factors::PartialPreintegration partialFrom(const factors::PreintegratedImuOdom& pre) {
  factors::PartialPreintegration p;
  p.dt = pre.deltaT();
  p.alpha = pre.alpha();
  p.gamma = pre.gamma();
  p.dalpha_dba = pre.J_alpha_ba();
  p.dalpha_dbg = pre.J_alpha_bg();
  p.dgamma_dbg = pre.J_gamma_bg();
  p.ba0 = pre.biasLin().head<3>();
  p.bg0 = pre.biasLin().tail<3>();
  p.cov_alpha = pre.residualCovariance().block<3, 3>(factors::PreintegratedImuOdom::kAlpha,
                                                     factors::PreintegratedImuOdom::kAlpha);
  return p;
}

}  // namespace

InertialGnssResult runInertialGnss(const InertialGnssRig& rig, const InitialState& initial,
                                   const std::vector<io::ImuSample>& imu, const std::vector<io::OdometerSample>& odometer,
                                   const std::vector<GnssFixEnu>& fixes, const RunOptions& options) {
  for (size_t k = 1; k < imu.size(); ++k)
    if (!(imu[k].t > imu[k - 1].t))
      throw std::invalid_argument("inertial_gnss: IMU times not strictly increasing at sample " + std::to_string(k));
  for (size_t k = 1; k < fixes.size(); ++k)
    if (!(fixes[k].t > fixes[k - 1].t))
      throw std::invalid_argument("inertial_gnss: GNSS fix times not strictly increasing at fix " + std::to_string(k));
  size_t s0 = 0;
  while (s0 < imu.size() && imu[s0].t < initial.t - kSameTimeS) ++s0;
  if (s0 + 1 >= imu.size()) throw std::invalid_argument("inertial_gnss: fewer than 2 IMU samples after t0");

  const bool odo = options.use_odometer;
  factors::ImuOdomParams params = rig.imu;
  params.use_odometer = odo;
  params.reserve_samples = std::max(params.reserve_samples, 64);
  OdometerInterpolator odo_at(odometer);
  auto sampleAt = [&](size_t k) {
    Sample s;
    s.t = imu[k].t;
    s.acc_b = imu[k].accel_b;
    s.gyro_b = imu[k].gyro_b;
    s.speed = odo ? odo_at.at(s.t) : 0.0;
    return s;
  };

  SlidingWindowOptions wopts;
  wopts.max_keyframes = rig.window_keyframes;
  wopts.solver = rig.solver;
  SlidingWindow window(wopts);
  InertialGnssResult result;
  std::vector<double> kf_time;  // by keyframe id

  auto addStateBlocks = [&](std::uint64_t i, const Eigen::Isometry3d& T, const Eigen::Vector3d& v, const Vector6d& b,
                            double c) { detail::addNavState(window, i, T, v, b, c, odo); };

  // Keyframe 0 and its prior.
  Sample last = sampleAt(s0);
  Vector6d bias0;
  bias0 << initial.accel_bias, initial.gyro_bias;
  addStateBlocks(0, initial.T_w_b, initial.v_w, bias0, initial.odom_scale);
  kf_time.push_back(last.t);
  {
    std::vector<Key> keys{X(0), V(0), B(0)};
    std::vector<ManifoldPtr> mans{manifolds::pose(), manifolds::vector(3), manifolds::vector(6)};
    std::vector<Eigen::VectorXd> x0{poseToAmbient(initial.T_w_b), initial.v_w, bias0};
    Eigen::VectorXd sig(odo ? 16 : 15);
    sig << Eigen::Vector3d::Constant(rig.init_position_sigma_m), Eigen::Vector3d::Constant(rig.init_rotation_sigma_rad),
        Eigen::Vector3d::Constant(rig.init_velocity_sigma_mps), Eigen::Vector3d::Constant(rig.init_accel_bias_sigma_mps2),
        Eigen::Vector3d::Constant(rig.init_gyro_bias_sigma_radps), Eigen::VectorXd::Constant(odo ? 1 : 0, rig.init_odom_scale_sigma);
    if (odo) {
      keys.push_back(C(0));
      mans.push_back(manifolds::vector(1));
      x0.push_back(Eigen::VectorXd::Constant(1, initial.odom_scale));
    }
    window.addFactor(std::make_shared<LinearFactor>("initial_state_prior", keys, mans, x0,
                                                    Eigen::MatrixXd(sig.cwiseInverse().asDiagonal()),
                                                    Eigen::VectorXd::Zero(sig.size()), false));
  }
  result.online.push_back(readState(window.values(), 0, last.t, odo));

  std::uint64_t kf = 0;
  auto pre = std::make_shared<factors::PreintegratedImuOdom>(params, bias0, initial.odom_scale, last.acc_b, last.gyro_b,
                                                             last.speed);
  size_t fi = 0;
  while (fi < fixes.size() && fixes[fi].t - rig.gnss_latency_s < last.t - kSameTimeS) ++fi;  // before the start

  auto addFix = [&](const GnssFixEnu& fix) {
    if (!options.use_gnss) return;
    const factors::PartialPreintegration part = partialFrom(*pre);
    const Eigen::Matrix3d R_w_bk = window.values().pose(X(kf)).rotation();
    const Eigen::Matrix3d cov = factors::GnssPreintegratedFactor::combinedCovariance(fix.cov_w, R_w_bk, part);
    window.addFactor(std::make_shared<factors::GnssPreintegratedFactor>(
        X(kf), V(kf), B(kf), part, fix.p_w, rig.p_b_ant_m, params.gravity_mps2, NoiseModel::covariance(cov)));
    ++result.gnss_factors;
  };
  auto integrateTo = [&](const Sample& s) {
    const double dt = s.t - last.t;
    if (dt <= kSameTimeS) return;
    if (!pre->integrate(dt, s.acc_b, s.gyro_b, s.speed))
      throw std::runtime_error("inertial_gnss: non-finite IMU/odometer sample at t = " + std::to_string(s.t) + " s");
    last = s;
  };

  const Eigen::Vector3d g_w(0.0, 0.0, params.gravity_mps2);
  for (size_t k = s0 + 1; k < imu.size(); ++k) {
    if (options.t_end > initial.t && imu[k].t > options.t_end) break;
    const Sample prev = last;
    const Sample cur = sampleAt(k);
    // Fixes valid in (prev.t, cur.t]: split the preintegration at their validity time.
    while (fi < fixes.size() && fixes[fi].t - rig.gnss_latency_s <= cur.t + kSameTimeS) {
      const double t_g = fixes[fi].t - rig.gnss_latency_s;
      if (t_g > last.t + kSameTimeS) integrateTo(t_g >= cur.t - kSameTimeS ? cur : lerp(prev, cur, t_g));
      addFix(fixes[fi]);
      ++fi;
    }
    integrateTo(cur);

    if (last.t - kf_time[kf] < rig.keyframe_interval_s - kSameTimeS) continue;
    // New keyframe j at `last`, predicted from keyframe kf through the preintegration.
    const std::uint64_t j = kf + 1;
    const KeyframeEstimate ei = readState(window.values(), kf, kf_time[kf], odo);
    Vector6d b_i;
    b_i << ei.accel_bias, ei.gyro_bias;
    const auto corr = pre->corrected(b_i);
    const double dT = pre->deltaT();
    const Eigen::Matrix3d R_i = ei.q_w_b.toRotationMatrix();
    Eigen::Isometry3d T_j = Eigen::Isometry3d::Identity();
    T_j.translation() = ei.p_w_b + ei.v_w * dT - 0.5 * g_w * dT * dT + R_i * corr.alpha;
    T_j.linear() = (ei.q_w_b * corr.gamma).normalized().toRotationMatrix();
    const Eigen::Vector3d v_j = ei.v_w - g_w * dT + R_i * corr.beta;
    addStateBlocks(j, T_j, v_j, b_i, ei.odom_scale);
    kf_time.push_back(last.t);
    window.addFactor(std::make_shared<factors::ImuOdomFactor>(kf, j, pre));
    kf = j;

    const auto t0 = std::chrono::steady_clock::now();
    const SolveSummary s = window.optimize();
    if (!s.usable) ++result.failed_solves;
    const KeyframeEstimate ej = readState(window.values(), j, last.t, odo);
    result.online.push_back(ej);
    if (window.needsMarginalization()) {
      const std::uint64_t oldest = window.stateIds().front();
      result.smoothed.push_back(readState(window.values(), oldest, kf_time[oldest], odo));
      window.marginalizeOldest();
    }
    result.update_time_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());

    Vector6d b_j;
    b_j << ej.accel_bias, ej.gyro_bias;
    pre = std::make_shared<factors::PreintegratedImuOdom>(params, b_j, ej.odom_scale, last.acc_b, last.gyro_b,
                                                          last.speed);
  }
  for (const auto id : window.stateIds()) result.smoothed.push_back(readState(window.values(), id, kf_time[id], odo));
  return result;
}

bool ReferenceTrack::interpolate(double time, Eigen::Vector3d* p) const {
  if (t.empty() || time < t.front() || time > t.back()) return false;
  const auto it = std::lower_bound(t.begin(), t.end(), time);
  const size_t i = static_cast<size_t>(it - t.begin());
  if (i == 0) {
    *p = p_w.front();
    return true;
  }
  const double u = (time - t[i - 1]) / (t[i] - t[i - 1]);
  *p = p_w[i - 1] + u * (p_w[i] - p_w[i - 1]);
  return true;
}

double ReferenceTrack::pathLength(double t0, double t1) const {
  Eigen::Vector3d prev;
  if (!interpolate(t0, &prev)) throw std::invalid_argument("ReferenceTrack::pathLength: t0 outside the reference");
  double len = 0.0;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] <= t0) continue;
    if (t[i] >= t1) break;
    len += (p_w[i] - prev).norm();
    prev = p_w[i];
  }
  Eigen::Vector3d end;
  if (!interpolate(t1, &end)) throw std::invalid_argument("ReferenceTrack::pathLength: t1 outside the reference");
  return len + (end - prev).norm();
}

PositionErrorStats positionError(const std::vector<double>& t, const std::vector<Eigen::Vector3d>& p,
                                 const ReferenceTrack& reference, bool aligned) {
  std::vector<Eigen::Vector3d> est, ref;
  for (size_t i = 0; i < t.size(); ++i) {
    Eigen::Vector3d r;
    if (!reference.interpolate(t[i], &r)) continue;
    est.push_back(p[i]);
    ref.push_back(r);
  }
  if (est.size() < 3) throw std::invalid_argument("positionError: fewer than 3 points inside the reference span");
  Eigen::Matrix3Xd src(3, est.size()), dst(3, est.size());
  for (size_t i = 0; i < est.size(); ++i) {
    src.col(static_cast<Eigen::Index>(i)) = est[i];
    dst.col(static_cast<Eigen::Index>(i)) = ref[i];
  }
  const eval::Alignment a = eval::umeyama(src, dst, aligned ? eval::AlignMode::kSE3 : eval::AlignMode::kNone);
  std::vector<double> errors;
  for (size_t i = 0; i < est.size(); ++i) errors.push_back((ref[i] - a.apply(est[i])).norm());
  const eval::ErrorStats s = eval::computeStats(errors);
  PositionErrorStats out;
  out.count = static_cast<int>(errors.size());
  out.rmse_m = s.rmse;
  out.max_m = s.max;
  return out;
}

}  // namespace raillomer::pipeline
