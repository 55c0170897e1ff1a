// Deskewing: a sensor moving with a known constant twist (30 m/s along the track, yawing and
// pitching) scans a static room; every point measured in L(t_i) is taken to L(t_end) with the
// IMU/odometer motion model and compared with the exact answer from the true trajectory.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "raillomer/graph/so3.h"
#include "raillomer/graph/thread_pool.h"
#include "raillomer/lidar/deskew.h"
#include "raillomer/lidar/preprocess.h"
#include "synthetic_scans.h"
#include "raillomer_catch.h"

using namespace raillomer;
using namespace raillomer::lidar;
using raillomer::lidar::test::ScanConfig;

namespace {

// Exact pose of B for a constant body twist: T_w_b(t) = T_w_b0 Exp([v_b, w_b] (t - t0)).
struct ConstantTwist {
  Eigen::Isometry3d T_w_b0 = Eigen::Isometry3d::Identity();
  double t0 = 0.0;
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();  // rad/s
  Eigen::Vector3d v_b = Eigen::Vector3d::Zero();      // m/s

  Eigen::Isometry3d T_w_b(double t) const {
    const double dt = t - t0;
    const Eigen::Vector3d phi = omega_b * dt;
    const double th = phi.norm();
    const Eigen::Matrix3d W = so3::hat<double>(phi);
    Eigen::Matrix3d V = Eigen::Matrix3d::Identity();
    if (th > 1e-9) V += (1 - std::cos(th)) / (th * th) * W + (th - std::sin(th)) / (th * th * th) * W * W;
    Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
    d.linear() = so3::exp<double>(phi);
    d.translation() = V * v_b * dt;
    return T_w_b0 * d;
  }
};

Eigen::Isometry3d makePose(const Eigen::Vector3d& rpy, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

struct Setup {
  ConstantTwist truth;
  Eigen::Isometry3d T_b_l, T_b_o;
  Eigen::Vector3d gyro_bias_b{0.003, -0.002, 0.001};  // rad/s
  double odom_scale = 1.02;                           // true speed = c * measured
  double speed_mps = 30.0;                            // true speed of O along its x axis
  io::LidarFrame frame;                               // points in L(t_i), static room

  Setup() {
    T_b_l = makePose({0.0, -0.08, 0.03}, {1.2, 0.1, 0.8});
    T_b_o = makePose({0.0, 0.0, 0.0}, {-3.0, 0.0, -1.0});
    truth.T_w_b0 = makePose({0.01, 0.02, 0.3}, {-5.0, 0.0, -0.8});
    truth.t0 = 100.0;
    truth.omega_b = Eigen::Vector3d(0.02, -0.03, 0.25);
    // O's origin moves along O's x axis at speed_mps: v_b = R_b_o [s, 0, 0] - w x t_b_o.
    truth.v_b = T_b_o.linear() * Eigen::Vector3d(speed_mps, 0, 0) - truth.omega_b.cross(T_b_o.translation());
    ScanConfig c;
    const auto T_w_l = [this](double t) { return truth.T_w_b(t) * T_b_l; };
    frame = test::scan(test::boxRoom(), T_w_l, truth.t0 + 0.01, c);
  }
  double tBegin() const { return frame.t; }
  double tEnd() const { return frame.t + frame.duration_s; }
  Eigen::Isometry3d T_w_l(double t) const { return truth.T_w_b(t) * T_b_l; }

  std::vector<io::ImuSample> imu(double rate_hz) const {
    std::vector<io::ImuSample> out;
    for (double t = truth.t0; t <= tEnd() + 0.01; t += 1.0 / rate_hz) {
      io::ImuSample s;
      s.t = t;
      s.gyro_b = truth.omega_b + gyro_bias_b;
      const Eigen::Matrix3d R_w_b = truth.T_w_b(t).linear();
      // Constant body twist: a_w = R_w_b (w x v_b); f_b = R_b_w (a_w + g_w), g_w = [0, 0, 9.81].
      s.accel_b = truth.omega_b.cross(truth.v_b) + R_w_b.transpose() * Eigen::Vector3d(0, 0, 9.81);
      out.push_back(s);
    }
    return out;
  }
  std::vector<io::OdometerSample> odometer(double rate_hz) const {
    std::vector<io::OdometerSample> out;
    for (double t = truth.t0; t <= tEnd() + 0.01; t += 1.0 / rate_hz) out.push_back({t, speed_mps / odom_scale});
    return out;
  }
};

// Largest and RMS distance between deskewed points and their true position in L(t_ref).
struct Errors {
  double max_m = 0.0, rms_m = 0.0;
};
Errors compare(const Setup& s, const std::vector<io::LidarPoint>& measured, const std::vector<io::LidarPoint>& deskewed,
               double frame_t, double t_ref) {
  const Eigen::Isometry3d T_lref_w = s.T_w_l(t_ref).inverse();
  Errors e;
  double sum = 0.0;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const io::LidarPoint& m = measured[i];
    const Eigen::Vector3d truth =
        T_lref_w * (s.T_w_l(frame_t + m.time_offset_s) * Eigen::Vector3d(m.x, m.y, m.z));
    const double d = (truth - Eigen::Vector3d(deskewed[i].x, deskewed[i].y, deskewed[i].z)).norm();
    e.max_m = std::max(e.max_m, d);
    sum += d * d;
  }
  e.rms_m = std::sqrt(sum / double(measured.size()));
  return e;
}

}  // namespace

TEST_CASE("deskew with IMU and odometer recovers the static scene; rotation-only does not at 30 m/s",
          "[lidar][deskew]") {
  Setup s;
  const PreprocessedFrame pre = preprocess(s.frame, PreprocessConfig{});
  REQUIRE(pre.points.size() > 20000u);  // the room closes every ray
  MotionModelConfig mc;
  const auto body = bodySamplesFromImuOdometer(s.imu(400.0), s.odometer(100.0), s.gyro_bias_b, s.odom_scale, s.T_b_o,
                                               mc.max_extrapolation_s);
  const MotionModel model(body, s.tBegin(), s.tEnd(), s.T_b_l, mc);
  const PreprocessedFrame full = deskew(pre, model);
  const Errors e_full = compare(s, pre.points, full.points, pre.t, s.tEnd());

  mc.rotation_only = true;
  const MotionModel rot_model(body, s.tBegin(), s.tEnd(), s.T_b_l, mc);
  const Errors e_rot = compare(s, pre.points, deskew(pre, rot_model).points, pre.t, s.tEnd());
  const Errors e_raw = compare(s, pre.points, pre.points, pre.t, s.tEnd());

  char line[256];
  std::snprintf(line, sizeof line,
                "deskew error vs truth (24k pts, 30 m/s, 0.25 rad/s): full 6-DoF max %.2e m rms %.2e m; "
                "rotation-only max %.3f m rms %.3f m; none max %.3f m rms %.3f m",
                e_full.max_m, e_full.rms_m, e_rot.max_m, e_rot.rms_m, e_raw.max_m, e_raw.rms_m);
  WARN(line);
  // Full deskew: the only errors are the midpoint integration of a constant twist (O(w^2 dt^3 v),
  // ~1e-9 m at 400 Hz), the lerp chord between knots (v w dt^2 / 8 ~ 6e-6 m) and float storage
  // of the points (~2e-6 m at 30 m): 0.1 mm is 10x above all of them.
  CHECK(e_full.max_m < 1e-4);
  // Rotation-only misses the 3 m the train travels in 0.1 s: the first points are off by
  // almost v * 0.1 s, the RMS by about a third of it (uniform in time: 3 m / sqrt(3) = 1.7 m).
  const double travel_m = s.speed_mps * s.frame.duration_s;
  CHECK(e_rot.max_m > 0.9 * travel_m);
  CHECK(e_rot.rms_m > 0.4 * travel_m);
  CHECK(e_raw.max_m > 0.9 * travel_m);
}

TEST_CASE("deskew to the frame start matches the truth and the model is identity there", "[lidar][deskew]") {
  Setup s;
  const PreprocessedFrame pre = preprocess(s.frame, PreprocessConfig{});
  MotionModelConfig mc;
  MotionModel model(bodySamplesFromImuOdometer(s.imu(200.0), s.odometer(50.0), s.gyro_bias_b, s.odom_scale, s.T_b_o,
                                               mc.max_extrapolation_s),
                    s.tBegin(), s.tEnd(), s.T_b_l, mc);
  model.setReferenceTime(s.tBegin());
  const Eigen::Isometry3d I = model.T_lref_l(s.tBegin());
  CHECK((I.matrix() - Eigen::Matrix4d::Identity()).norm() < 1e-12);
  const Errors e = compare(s, pre.points, deskew(pre, model).points, pre.t, s.tBegin());
  CHECK(e.max_m < 1e-4);  // as above (200 Hz: lerp chord ~2.4e-5 m, still 4x below)
  CHECK_THROWS_AS(model.setReferenceTime(s.tEnd() + 1.0), std::out_of_range);
}

TEST_CASE("deskew with an IMU-predicted velocity matches the odometer-based model", "[lidar][deskew]") {
  Setup s;
  const PreprocessedFrame pre = preprocess(s.frame, PreprocessConfig{});
  const std::vector<io::ImuSample> imu = s.imu(400.0);
  const Eigen::Isometry3d T_w_b0 = s.truth.T_w_b(imu.front().t);
  const Eigen::Vector3d accel_bias_b(0.05, -0.02, 0.03);
  std::vector<io::ImuSample> biased = imu;
  for (auto& m : biased) m.accel_b += accel_bias_b;
  const auto body = bodySamplesFromImuVelocity(biased, s.gyro_bias_b, accel_bias_b,
                                               Eigen::Quaterniond(T_w_b0.linear()), T_w_b0.linear() * s.truth.v_b, 9.81);
  REQUIRE(body.size() == imu.size());
  double max_dv = 0.0;
  for (const auto& m : body) max_dv = std::max(max_dv, (m.v_b - s.truth.v_b).norm());
  // Midpoint integration of a velocity rotating at 0.25 rad/s over 0.12 s: error O(w^2 v dt^2)
  // per step, ~1e-6 m/s in total; 1e-4 m/s leaves room for rounding.
  CHECK(max_dv < 1e-4);
  const MotionModel model(body, s.tBegin(), s.tEnd(), s.T_b_l, MotionModelConfig{});
  const Errors e = compare(s, pre.points, deskew(pre, model).points, pre.t, s.tEnd());
  CHECK(e.max_m < 1e-4);
}

TEST_CASE("motion model refuses samples that do not cover the frame", "[lidar][deskew]") {
  Setup s;
  MotionModelConfig mc;
  std::vector<BodyMotionSample> body =
      bodySamplesFromImuOdometer(s.imu(200.0), s.odometer(50.0), s.gyro_bias_b, s.odom_scale, s.T_b_o, 0.02);
  // Drop everything after the middle of the frame: a 50 ms gap, above max_extrapolation_s.
  const double t_mid = 0.5 * (s.tBegin() + s.tEnd());
  while (body.back().t > t_mid) body.pop_back();
  CHECK_THROWS_AS(MotionModel(body, s.tBegin(), s.tEnd(), s.T_b_l, mc), std::invalid_argument);
  CHECK_THROWS_AS(MotionModel({}, s.tBegin(), s.tEnd(), s.T_b_l, mc), std::invalid_argument);
  std::vector<BodyMotionSample> unsorted(2);
  unsorted[0].t = 1.0;
  unsorted[1].t = 0.5;
  CHECK_THROWS_AS(MotionModel(unsorted, 0.5, 1.0, s.T_b_l, mc), std::invalid_argument);
  // An odometer that stops long before the IMU samples is an error too, not a held speed.
  std::vector<io::OdometerSample> odo = {{s.truth.t0, 30.0}};
  CHECK_THROWS_AS(bodySamplesFromImuOdometer(s.imu(200.0), odo, s.gyro_bias_b, 1.0, s.T_b_o, 0.02),
                  std::invalid_argument);
}

TEST_CASE("deskewing a frame equals T_lref_l applied point by point, for both references and rotation-only",
          "[lidar][deskew]") {
  Setup s;
  const PreprocessedFrame pre = preprocess(s.frame, PreprocessConfig{});
  REQUIRE(pre.points.size() > 1000);
  for (bool rotation_only : {false, true}) {
    MotionModelConfig mc;
    mc.rotation_only = rotation_only;
    MotionModel model(bodySamplesFromImuOdometer(s.imu(400.0), s.odometer(100.0), s.gyro_bias_b, s.odom_scale,
                                                 s.T_b_o, mc.max_extrapolation_s),
                      s.tBegin(), s.tEnd(), s.T_b_l, mc);
    for (double t_ref : {s.tEnd(), s.tBegin(), 0.5 * (s.tBegin() + s.tEnd())}) {
      model.setReferenceTime(t_ref);
      const PreprocessedFrame out = deskew(pre, model);
      REQUIRE(out.points.size() == pre.points.size());
      double max_m = 0.0;
      for (std::size_t i = 0; i < pre.points.size(); ++i) {
        const io::LidarPoint& p = pre.points[i];
        const Eigen::Vector3d q = model.T_lref_l(pre.t + double(p.time_offset_s)) * Eigen::Vector3d(p.x, p.y, p.z);
        max_m = std::max(max_m, (q - Eigen::Vector3d(out.points[i].x, out.points[i].y, out.points[i].z)).norm());
        REQUIRE(out.points[i].time_offset_s == p.time_offset_s);
        REQUIRE(out.points[i].intensity == p.intensity);
      }
      // Both round the same double transform to float (one ulp at <= 40 m: 3.8e-6 m); the
      // per-frame factoring changes only the double rounding (~1e-14 m).
      INFO("rotation only " << rotation_only << ", t_ref " << t_ref);
      CHECK(max_m < 1e-5);
    }
  }
}

TEST_CASE("deskewing does not depend on the order of the points in time", "[lidar][deskew]") {
  // The per-point knot interval is carried over from the previous point when it still holds:
  // points in any order (a Livox-type frame is only nearly in time order, merged frames are not)
  // must get exactly the transform of the points in time order.
  Setup s;
  const PreprocessedFrame pre = preprocess(s.frame, PreprocessConfig{});
  REQUIRE(pre.points.size() > 1000);
  MotionModelConfig mc;
  const MotionModel model(bodySamplesFromImuOdometer(s.imu(400.0), s.odometer(100.0), s.gyro_bias_b, s.odom_scale,
                                                     s.T_b_o, mc.max_extrapolation_s),
                          s.tBegin(), s.tEnd(), s.T_b_l, mc);
  PreprocessedFrame sorted = pre, shuffled = pre;
  std::stable_sort(sorted.points.begin(), sorted.points.end(),
                   [](const io::LidarPoint& a, const io::LidarPoint& b) { return a.time_offset_s < b.time_offset_s; });
  shuffled.points = sorted.points;
  std::vector<std::size_t> perm(shuffled.points.size());
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = i;
  std::mt19937 rng(7);
  std::shuffle(perm.begin(), perm.end(), rng);
  for (std::size_t i = 0; i < perm.size(); ++i) shuffled.points[i] = sorted.points[perm[i]];
  // Points beyond both ends of the model span (clamped to its first and last interval).
  shuffled.points[0].time_offset_s = -1.0f;
  shuffled.points[1].time_offset_s = 10.0f;
  sorted.points[perm[0]].time_offset_s = -1.0f;
  sorted.points[perm[1]].time_offset_s = 10.0f;
  const PreprocessedFrame a = deskew(sorted, model), b = deskew(shuffled, model);
  REQUIRE(a.points.size() == b.points.size());
  int differing = 0;
  for (std::size_t i = 0; i < perm.size(); ++i) {
    const io::LidarPoint& p = a.points[perm[i]];
    const io::LidarPoint& q = b.points[i];
    differing += !(p.x == q.x && p.y == q.y && p.z == q.z);
  }
  CHECK(differing == 0);
  // On a thread pool, in pieces that each start their own knot interval: the same bits, in time
  // order and shuffled (several pieces: >= 2000 points each, and this frame has more).
  REQUIRE(pre.points.size() >= 4000);
  for (int threads : {2, 3}) {
    ThreadPool pool(threads);
    for (const PreprocessedFrame* in : {&sorted, &shuffled}) {
      const PreprocessedFrame serial = deskew(*in, model), pooled = deskew(*in, model, &pool);
      REQUIRE(pooled.points.size() == serial.points.size());
      int differ = 0;
      for (std::size_t i = 0; i < serial.points.size(); ++i) {
        const io::LidarPoint& p = serial.points[i];
        const io::LidarPoint& q = pooled.points[i];
        differ += !(p.x == q.x && p.y == q.y && p.z == q.z && p.time_offset_s == q.time_offset_s &&
                    p.intensity == q.intensity);
      }
      CHECK(differ == 0);
    }
  }
}
