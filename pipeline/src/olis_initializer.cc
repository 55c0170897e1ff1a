// Gravity / attitude / velocity initialization while moving (olis_initializer.h).
#include "raillomer/pipeline/olis_initializer.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "raillomer/graph/so3.h"

namespace raillomer::pipeline {
namespace {

// IMU sample linearly interpolated at t (t inside [imu.front().t, imu.back().t]).
io::ImuSample imuAt(const std::vector<io::ImuSample>& imu, double t) {
  size_t i = 1;
  while (i + 1 < imu.size() && imu[i].t < t) ++i;
  const auto& a = imu[i - 1];
  const auto& b = imu[i];
  const double u = b.t > a.t ? std::min(1.0, std::max(0.0, (t - a.t) / (b.t - a.t))) : 0.0;
  io::ImuSample s;
  s.t = t;
  s.gyro_b = a.gyro_b + u * (b.gyro_b - a.gyro_b);
  s.accel_b = a.accel_b + u * (b.accel_b - a.accel_b);
  return s;
}

struct EndMean {
  double speed = 0.0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
};

EndMean meanAround(const std::vector<io::ImuSample>& imu, const std::vector<io::OdometerSample>& odo, double t,
                   double half, bool use_odo) {
  EndMean m;
  int n = 0;
  for (const auto& s : imu)
    if (s.t >= t - half && s.t <= t + half) {
      m.gyro += s.gyro_b;
      ++n;
    }
  if (n == 0) throw std::invalid_argument("initializeGravity: no IMU sample within " + std::to_string(half) +
                                          " s of t = " + std::to_string(t) + " s");
  m.gyro /= n;
  if (!use_odo) return m;
  int k = 0;
  for (const auto& s : odo)
    if (s.t >= t - half && s.t <= t + half) {
      m.speed += s.speed;
      ++k;
    }
  if (k == 0)
    throw std::invalid_argument("initializeGravity: no odometer sample within " + std::to_string(half) +
                                " s of t = " + std::to_string(t) + " s (the initializer needs the speed at both ends)");
  m.speed /= k;
  return m;
}

}  // namespace

std::string GravityInitResult::summary() const {
  std::ostringstream os;
  const Eigen::Vector3d up_b = g_b.normalized();
  os << "init at t=" << t << " s: " << (stationary ? "standing" : "moving") << ", "
     << (used_odometer ? "odometer-aided" : "static assumption (no odometer)") << ", speed " << speed_mps
     << " m/s, up in B [" << up_b.transpose() << "], |g| error " << gravity_norm_error_mps2 << " m/s^2";
  return os.str();
}

GravityInitResult initializeGravity(const std::vector<io::ImuSample>& imu, const std::vector<io::OdometerSample>& odo,
                                    double t_b, const GravityInitOptions& o) {
  if (!(o.duration_s > 0.0) || !(o.speed_average_s > 0.0) || 2.0 * o.speed_average_s > o.duration_s)
    throw std::invalid_argument("initializeGravity: need duration_s > 0 and 0 < speed_average_s <= duration_s / 2");
  const double half = 0.5 * o.speed_average_s;
  const double t_a = t_b - o.duration_s;
  if (imu.size() < 2 || imu.front().t > t_a - half + 1e-9 || imu.back().t < t_b + half - 1e-9)
    throw std::invalid_argument("initializeGravity: IMU samples must cover [" + std::to_string(t_a - half) + ", " +
                                std::to_string(t_b + half) + "] s, have [" +
                                (imu.empty() ? std::string("none") :
                                 std::to_string(imu.front().t) + ", " + std::to_string(imu.back().t)) + "]");
  if (o.use_odometer && (odo.empty() || odo.front().t > t_a - half + 1e-9 || odo.back().t < t_b + half - 1e-9))
    throw std::invalid_argument("initializeGravity: odometer samples must cover [" + std::to_string(t_a - half) +
                                ", " + std::to_string(t_b + half) + "] s");

  GravityInitResult r;
  r.t = t_b;
  r.used_odometer = o.use_odometer;
  const EndMean ea = meanAround(imu, odo, t_a, half, o.use_odometer);
  const EndMean eb = meanAround(imu, odo, t_b, half, o.use_odometer);
  r.speed_mps = eb.speed;

  // Standing still all along the span?
  if (o.use_odometer) {
    // RMS speed over the span: single samples carry white noise and quantization (a few cm/s),
    // the RMS of a standing vehicle's readings is that noise level, a creeping one's is its speed.
    double sum_sq = 0.0;
    int n = 0;
    for (const auto& s : odo)
      if (s.t >= t_a - half && s.t <= t_b + half) {
        sum_sq += s.speed * s.speed;
        ++n;
      }
    r.stationary = n > 0 && std::sqrt(sum_sq / n) < o.stationary_speed_mps;
  }
  if (r.stationary) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (const auto& s : imu)
      if (s.t >= t_a && s.t <= t_b) {
        sum += s.gyro_b;
        ++n;
      }
    r.gyro_bias = sum / std::max(n, 1);
  }

  // Zero-bias (stationary: gyro-bias-corrected) preintegration over [t_a, t_b], midpoint rule.
  Eigen::Matrix3d gamma = Eigen::Matrix3d::Identity();  // R_{B_a B(t)}
  Eigen::Vector3d beta = Eigen::Vector3d::Zero();
  io::ImuSample prev = imuAt(imu, t_a);
  auto step = [&](const io::ImuSample& cur) {
    const double dt = cur.t - prev.t;
    if (dt <= 0.0) return;
    const Eigen::Vector3d w = 0.5 * (prev.gyro_b + cur.gyro_b) - r.gyro_bias;
    const Eigen::Matrix3d gamma_next = gamma * so3::exp<double>(Eigen::Vector3d(w * dt));
    beta += 0.5 * (gamma * prev.accel_b + gamma_next * cur.accel_b) * dt;
    gamma = gamma_next;
    prev = cur;
  };
  for (const auto& s : imu)
    if (s.t > t_a && s.t < t_b) step(s);
  step(imuAt(imu, t_b));

  auto bodyVelocity = [&](const EndMean& e) -> Eigen::Vector3d {
    if (!o.use_odometer || r.stationary) return Eigen::Vector3d::Zero();
    const Eigen::Vector3d omega = e.gyro - r.gyro_bias;
    return o.R_b_o * Eigen::Vector3d(e.speed, 0.0, 0.0) - omega.cross(o.p_b_o);
  };
  const Eigen::Vector3d v_a = bodyVelocity(ea);
  const Eigen::Vector3d v_b = bodyVelocity(eb);
  const Eigen::Vector3d g_a = (beta - gamma * v_b + v_a) / o.duration_s;  // static case: v = 0
  r.g_b = gamma.transpose() * g_a;
  r.gravity_norm_error_mps2 = r.g_b.norm() - o.gravity_mps2;

  // R_w_b with R_w_b^T z = up_b; yaw removed (W's heading is the first state's).
  const Eigen::Vector3d up_b = r.g_b.normalized();
  Eigen::Matrix3d R = Eigen::Quaterniond::FromTwoVectors(up_b, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  R = so3::exp<double>(Eigen::Vector3d(0.0, 0.0, -yaw)) * R;
  r.q_w_b = Eigen::Quaterniond(R).normalized();
  r.v_w = R * v_b;
  return r;
}

double tiltError(const Eigen::Quaterniond& q_w_b_est, const Eigen::Quaterniond& q_w_b_true) {
  const Eigen::Vector3d up_est = q_w_b_est.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_true = q_w_b_true.conjugate() * Eigen::Vector3d::UnitZ();
  return std::atan2(up_est.cross(up_true).norm(), up_est.dot(up_true));
}

}  // namespace raillomer::pipeline
