#include "raillomer/lidar/deskew.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "raillomer/graph/errors.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/thread_pool.h"

namespace raillomer::lidar {

namespace {

// Twist at time t, linear between samples, held constant outside them.
void twistAt(const std::vector<BodyMotionSample>& s, double t, Eigen::Vector3d* omega_b, Eigen::Vector3d* v_b) {
  if (t <= s.front().t) {
    *omega_b = s.front().omega_b;
    *v_b = s.front().v_b;
    return;
  }
  if (t >= s.back().t) {
    *omega_b = s.back().omega_b;
    *v_b = s.back().v_b;
    return;
  }
  const auto it = std::upper_bound(s.begin(), s.end(), t, [](double x, const BodyMotionSample& m) { return x < m.t; });
  const BodyMotionSample& b = *it;
  const BodyMotionSample& a = *(it - 1);
  const double alpha = (t - a.t) / (b.t - a.t);
  *omega_b = (1.0 - alpha) * a.omega_b + alpha * b.omega_b;
  *v_b = (1.0 - alpha) * a.v_b + alpha * b.v_b;
}

std::string span(double a, double b) {
  std::ostringstream os;
  os.precision(9);
  os << std::fixed << "[" << a << ", " << b << "] s";
  return os.str();
}

}  // namespace

void MotionModelConfig::validate(const std::string& source, const std::string& key_prefix) const {
  if (!(std::isfinite(max_extrapolation_s) && max_extrapolation_s >= 0.0))
    throw ConfigError(source, 0, key_prefix + ".max_extrapolation_s", "a finite time >= 0 s",
                      std::to_string(max_extrapolation_s));
}

MotionModel::MotionModel(const std::vector<BodyMotionSample>& samples, double t_begin, double t_end,
                         const Eigen::Isometry3d& T_b_l, const MotionModelConfig& config)
    : t_begin_(t_begin), t_end_(t_end), t_ref_(t_end), rotation_only_(config.rotation_only), T_b_l_(T_b_l) {
  if (!(std::isfinite(t_begin) && std::isfinite(t_end) && t_begin <= t_end))
    throw std::invalid_argument("MotionModel: span " + span(t_begin, t_end) + " is not a finite, ordered interval");
  if (samples.empty()) throw std::invalid_argument("MotionModel: no motion samples for the span " + span(t_begin, t_end));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const BodyMotionSample& m = samples[i];
    if (!(std::isfinite(m.t) && m.omega_b.allFinite() && m.v_b.allFinite()))
      throw std::invalid_argument("MotionModel: motion sample " + std::to_string(i) + " is not finite");
    if (i > 0 && !(m.t > samples[i - 1].t))
      throw std::invalid_argument("MotionModel: motion sample times must increase strictly; sample " +
                                  std::to_string(i) + " is not after sample " + std::to_string(i - 1));
  }
  if (samples.front().t > t_begin + config.max_extrapolation_s ||
      samples.back().t < t_end - config.max_extrapolation_s)
    throw std::invalid_argument("MotionModel: motion samples cover " + span(samples.front().t, samples.back().t) +
                                " but the frame needs " + span(t_begin, t_end) +
                                " (lidar.deskew.max_extrapolation_s = " + std::to_string(config.max_extrapolation_s) +
                                " s); are IMU samples missing?");
  T_l_b_ = T_b_l.inverse();

  knot_t_.push_back(t_begin);
  for (const BodyMotionSample& m : samples)
    if (m.t > t_begin && m.t < t_end) knot_t_.push_back(m.t);
  if (t_end > t_begin) knot_t_.push_back(t_end);
  knot_q_.assign(1, Eigen::Quaterniond::Identity());
  knot_p_.assign(1, Eigen::Vector3d::Zero());
  for (std::size_t k = 1; k < knot_t_.size(); ++k) {
    const double dt = knot_t_[k] - knot_t_[k - 1];
    Eigen::Vector3d w, v;
    twistAt(samples, 0.5 * (knot_t_[k] + knot_t_[k - 1]), &w, &v);  // interval mean of a linear twist
    const Eigen::Quaterniond& q = knot_q_.back();
    const Eigen::Vector3d p = knot_p_.back() + q * (so3::expQuat<double>(0.5 * dt * w) * (v * dt));
    knot_p_.push_back(p);
    knot_q_.push_back((q * so3::expQuat<double>(dt * w)).normalized());
  }
  knot_dot_.assign(knot_q_.size(), 1.0);
  knot_theta_.assign(knot_q_.size(), 0.0);
  knot_sin_theta_.assign(knot_q_.size(), 0.0);
  const double one = 1.0 - Eigen::NumTraits<double>::epsilon();  // Eigen's slerp threshold
  for (std::size_t k = 1; k < knot_q_.size(); ++k) {
    knot_dot_[k] = knot_q_[k - 1].dot(knot_q_[k]);
    const double abs_d = std::abs(knot_dot_[k]);
    if (abs_d < one) {
      knot_theta_[k] = std::acos(abs_d);
      knot_sin_theta_[k] = std::sin(knot_theta_[k]);
    }
  }
  setReferenceTime(t_end);
}

Eigen::Quaterniond MotionModel::slerpKnots(std::size_t k, double alpha) const {
  // The steps of Eigen::QuaternionBase::slerp (Eigen 3.4), with theta and sin(theta) precomputed.
  const double one = 1.0 - Eigen::NumTraits<double>::epsilon();
  const double d = knot_dot_[k];
  double scale0, scale1;
  if (std::abs(d) >= one) {
    scale0 = 1.0 - alpha;
    scale1 = alpha;
  } else if (knot_theta_[k] < kNlerpMaxTheta) {
    const double sign = d < 0.0 ? -1.0 : 1.0;
    return Eigen::Quaterniond(((1.0 - alpha) * knot_q_[k - 1].coeffs() + (sign * alpha) * knot_q_[k].coeffs()).normalized());
  } else {
    const double theta = knot_theta_[k], sin_theta = knot_sin_theta_[k];
    scale0 = std::sin((1.0 - alpha) * theta) / sin_theta;
    scale1 = std::sin(alpha * theta) / sin_theta;
  }
  if (d < 0.0) scale1 = -scale1;
  return Eigen::Quaterniond(scale0 * knot_q_[k - 1].coeffs() + scale1 * knot_q_[k].coeffs());
}

void MotionModel::setReferenceTime(double t_ref) {
  if (!(t_ref >= t_begin_ && t_ref <= t_end_))
    throw std::out_of_range("MotionModel: reference time " + std::to_string(t_ref) + " s outside the model span " +
                            span(t_begin_, t_end_));
  t_ref_ = t_ref;
  T_bref_b0_ = T_b0_b(t_ref).inverse();
}

Eigen::Isometry3d MotionModel::T_b0_b(double t) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (knot_t_.size() == 1) return T;
  t = std::clamp(t, t_begin_, t_end_);
  std::size_t k = static_cast<std::size_t>(std::upper_bound(knot_t_.begin(), knot_t_.end(), t) - knot_t_.begin());
  k = std::clamp<std::size_t>(k, 1, knot_t_.size() - 1);
  const double alpha = (t - knot_t_[k - 1]) / (knot_t_[k] - knot_t_[k - 1]);
  T.linear() = slerpKnots(k, alpha).toRotationMatrix();
  if (!rotation_only_) T.translation() = (1.0 - alpha) * knot_p_[k - 1] + alpha * knot_p_[k];
  return T;
}

void MotionModel::deskewInPlace(double frame_t, std::vector<io::LidarPoint>* points, ThreadPool* pool) const {
  // T_lref_l(t) = T_l_b T_bref_b0 T_b0_b(t) T_b_l: the outer factors once, T_b0_b per point.
  const Eigen::Isometry3d T_lref_b0 = T_l_b_ * T_bref_b0_;
  const Eigen::Matrix3d R_a = T_lref_b0.linear(), R_c = T_b_l_.linear();
  const Eigen::Vector3d t_a = T_lref_b0.translation(), t_c = T_b_l_.translation();
  const bool moving = knot_t_.size() > 1;
  const std::size_t last = knot_t_.size() - 1;
  io::LidarPoint* const pts = points->data();
  // Pieces of >= 2000 points: ~25 ns per point against a few us per piece.
  const std::size_t n = points->size();
  parallelFor(pool, n, piecesFor(pool, n, 2000), [&](std::size_t lo, std::size_t hi, std::size_t) {
    std::size_t k = 1;  // knot interval of the previous point: frames come (nearly) in time order
    for (std::size_t i = lo; i < hi; ++i) {
      io::LidarPoint& p = pts[i];
      Eigen::Vector3d q_b = R_c * Eigen::Vector3d(p.x, p.y, p.z) + t_c;
      if (moving) {
        const double t = std::clamp(frame_t + double(p.time_offset_s), t_begin_, t_end_);
        // The interval upper_bound picks (first knot after t, clamped to [1, last]); the previous
        // point's when it still holds, which saves the search for most points.
        if (!((k == 1 || knot_t_[k - 1] <= t) && (k == last || t < knot_t_[k]))) {
          k = static_cast<std::size_t>(std::upper_bound(knot_t_.begin(), knot_t_.end(), t) - knot_t_.begin());
          k = std::clamp<std::size_t>(k, 1, last);
        }
        const double alpha = (t - knot_t_[k - 1]) / (knot_t_[k] - knot_t_[k - 1]);
        q_b = slerpKnots(k, alpha).toRotationMatrix() * q_b;
        if (!rotation_only_) q_b += (1.0 - alpha) * knot_p_[k - 1] + alpha * knot_p_[k];
      }
      const Eigen::Vector3d q = R_a * q_b + t_a;
      p.x = static_cast<float>(q.x());
      p.y = static_cast<float>(q.y());
      p.z = static_cast<float>(q.z());
    }
  });
}

Eigen::Isometry3d MotionModel::T_bref_b(double t) const { return T_bref_b0_ * T_b0_b(t); }

Eigen::Isometry3d MotionModel::T_lref_l(double t) const { return T_l_b_ * T_bref_b(t) * T_b_l_; }

std::vector<BodyMotionSample> bodySamplesFromImuOdometer(const std::vector<io::ImuSample>& imu,
                                                         const std::vector<io::OdometerSample>& odometer,
                                                         const Eigen::Vector3d& gyro_bias_b, double odom_scale,
                                                         const Eigen::Isometry3d& T_b_o,
                                                         double max_extrapolation_s) {
  if (odometer.empty()) throw std::invalid_argument("bodySamplesFromImuOdometer: no odometer samples");
  for (std::size_t i = 1; i < odometer.size(); ++i)
    if (!(odometer[i].t > odometer[i - 1].t))
      throw std::invalid_argument("bodySamplesFromImuOdometer: odometer times must increase strictly; sample " +
                                  std::to_string(i) + " is not after sample " + std::to_string(i - 1));
  const Eigen::Matrix3d R_b_o = T_b_o.linear();
  const Eigen::Vector3d t_b_o = T_b_o.translation();
  std::vector<BodyMotionSample> out;
  out.reserve(imu.size());
  for (const io::ImuSample& s : imu) {
    if (s.t < odometer.front().t - max_extrapolation_s || s.t > odometer.back().t + max_extrapolation_s)
      throw std::invalid_argument("bodySamplesFromImuOdometer: IMU time " + std::to_string(s.t) +
                                  " s outside the odometer samples " + span(odometer.front().t, odometer.back().t) +
                                  " by more than " + std::to_string(max_extrapolation_s) + " s");
    double speed;
    if (s.t <= odometer.front().t) {
      speed = odometer.front().speed;
    } else if (s.t >= odometer.back().t) {
      speed = odometer.back().speed;
    } else {
      const auto it = std::upper_bound(odometer.begin(), odometer.end(), s.t,
                                       [](double x, const io::OdometerSample& o) { return x < o.t; });
      const double alpha = (s.t - (it - 1)->t) / (it->t - (it - 1)->t);
      speed = (1.0 - alpha) * (it - 1)->speed + alpha * it->speed;
    }
    BodyMotionSample m;
    m.t = s.t;
    m.omega_b = s.gyro_b - gyro_bias_b;
    m.v_b = R_b_o * Eigen::Vector3d(odom_scale * speed, 0.0, 0.0) - m.omega_b.cross(t_b_o);
    out.push_back(m);
  }
  return out;
}

std::vector<BodyMotionSample> bodySamplesFromImuVelocity(const std::vector<io::ImuSample>& imu,
                                                         const Eigen::Vector3d& gyro_bias_b,
                                                         const Eigen::Vector3d& accel_bias_b,
                                                         const Eigen::Quaterniond& q_w_b0,
                                                         const Eigen::Vector3d& v_w0, double gravity_mps2) {
  std::vector<BodyMotionSample> out;
  out.reserve(imu.size());
  const Eigen::Vector3d g_w(0.0, 0.0, gravity_mps2);
  Eigen::Quaterniond q_w_b = q_w_b0.normalized();
  Eigen::Vector3d v_w = v_w0;
  for (std::size_t i = 0; i < imu.size(); ++i) {
    if (i > 0) {
      const double dt = imu[i].t - imu[i - 1].t;
      if (!(dt > 0.0))
        throw std::invalid_argument("bodySamplesFromImuVelocity: IMU times must increase strictly; sample " +
                                    std::to_string(i) + " is not after sample " + std::to_string(i - 1));
      // Midpoint in rate and specific force over the interval.
      const Eigen::Vector3d w = 0.5 * (imu[i].gyro_b + imu[i - 1].gyro_b) - gyro_bias_b;
      const Eigen::Vector3d f = 0.5 * (imu[i].accel_b + imu[i - 1].accel_b) - accel_bias_b;
      const Eigen::Quaterniond q_mid = q_w_b * so3::expQuat<double>(0.5 * dt * w);
      v_w += (q_mid * f - g_w) * dt;
      q_w_b = (q_w_b * so3::expQuat<double>(dt * w)).normalized();
    }
    BodyMotionSample m;
    m.t = imu[i].t;
    m.omega_b = imu[i].gyro_b - gyro_bias_b;
    m.v_b = q_w_b.conjugate() * v_w;
    out.push_back(m);
  }
  return out;
}

std::vector<io::LidarPoint> deskewPoints(const std::vector<io::LidarPoint>& points, double frame_t,
                                         const MotionModel& model, ThreadPool* pool) {
  std::vector<io::LidarPoint> out(points);
  // The per-point pose keeps the exact per-point time; the slerp's angle is cached per knot
  // interval and the constant factors are multiplied once (~25 ns per point).
  model.deskewInPlace(frame_t, &out, pool);
  return out;
}

io::LidarFrame deskew(const io::LidarFrame& frame, const MotionModel& model, ThreadPool* pool) {
  io::LidarFrame out;
  out.t = frame.t;
  out.duration_s = frame.duration_s;
  out.points = deskewPoints(frame.points, frame.t, model, pool);
  return out;
}

PreprocessedFrame deskew(const PreprocessedFrame& frame, const MotionModel& model, ThreadPool* pool) {
  PreprocessedFrame out;
  out.t = frame.t;
  out.duration_s = frame.duration_s;
  out.slot = frame.slot;
  out.stats = frame.stats;
  out.points = deskewPoints(frame.points, frame.t, model, pool);
  return out;
}

}  // namespace raillomer::lidar
