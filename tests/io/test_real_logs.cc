// Readers of the real logs of issue 6 (EuRoC IMU + state ground truth, comma2k19, KITTI raw
// OXTS), against the properties their SOURCE.md files state, plus malformed-input tests on small
// corrupted copies written to a scratch folder (never into the repo or the data folder).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>

#include "data_path.h"
#include "io_test_util.h"
#include "raillomer/io/comma2k19.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/euroc.h"
#include "raillomer/io/gap_bridge.h"
#include "raillomer/io/geodesy.h"
#include "raillomer/io/kitti_oxts.h"
#include "raillomer/io/tum.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

const std::string kEurocImu = "euroc_v102_imu0_first40s/imu0_data.csv";
const std::string kEurocGt = "euroc_tum_groundtruth_trajectories/V102_groundtruth.csv";
const std::string kComma = "comma2k19_rav4_highway_imu_can_gnss_60s/";
const std::string kKittiOxts = "kitti_raw_2011_10_03_drive_0027_oxts_sync/oxts";

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Runs f, requires a DataError, and checks it names `file` and `line`, and that what() contains
// `needle` (part of the expectation text) and the file path.
template <typename F>
void requireDataError(F f, const std::string& file, long line, const std::string& needle) {
  try {
    f();
  } catch (const io::DataError& e) {
    CHECK(e.file() == file);
    CHECK(e.line() == line);
    CHECK_THAT(e.what(), Catch::Contains(needle));
    CHECK_THAT(e.what(), Catch::Contains(file));
    return;
  }
  FAIL("expected a DataError naming " << file << ":" << line);
}

// The first n + 1 lines (header and n rows) of a data file, for corrupted copies.
std::vector<std::string> headLines(const std::string& path, std::size_t n) {
  auto lines = test::readLines(path);
  lines.resize(std::min(lines.size(), n + 1));
  return lines;
}

// Linear interpolation of ENU positions at time t (states sorted by t; t inside their span).
Eigen::Vector3d interpolatePosition(const std::vector<io::GroundTruthState>& s, double t) {
  const auto it = std::lower_bound(s.begin(), s.end(), t, [](const io::GroundTruthState& a, double x) { return a.t < x; });
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double u = (t - a.t) / (b.t - a.t);
  return (1.0 - u) * a.p_w_b + u * b.p_w_b;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// EuRoC V1_02

TEST_CASE("EuRoC IMU: 7999 samples at exactly 5 ms over 39.99 s, static start reads gravity and the GT gyro bias",
          "[io][data]") {
  const auto log = io::readEurocImu(test::dataPath(kEurocImu));
  REQUIRE(log.samples.size() == 7999);  // SOURCE.md: 7999 rows
  // SOURCE.md: span 1403715523.912140 -> 1403715563.902140 s, stamps rounded to 10 us (exact ints).
  CHECK(log.t_ns.front() == 1403715523912140000LL);
  CHECK(log.t_ns.back() == 1403715563902140000LL);
  // 200 Hz with no gaps: every integer step is 5 000 000 ns (exact, the stamps are integers).
  for (std::size_t i = 1; i < log.t_ns.size(); ++i) REQUIRE(log.t_ns[i] - log.t_ns[i - 1] == 5000000LL);
  // The double seconds are the nearest doubles of the ns stamps (spacing 2.4e-7 s at 1.4e9 s).
  CHECK(std::fabs(log.samples.front().t - 1403715523.912140) < 2.5e-7);

  // SOURCE.md check 1: first 100 samples |a| = 9.797 m/s^2 (quoted to 1 mm/s^2; allow 2 mm/s^2)
  // and mean gyro (-0.00175, 0.01983, 0.07756) rad/s (quoted to 1e-5; allow 2e-5).
  Eigen::Vector3d gyro_mean = Eigen::Vector3d::Zero();
  double accel_norm_mean = 0.0;
  for (std::size_t i = 0; i < 100; ++i) {
    gyro_mean += log.samples[i].gyro_b / 100.0;
    accel_norm_mean += log.samples[i].accel_b.norm() / 100.0;
  }
  CHECK(accel_norm_mean == Approx(9.797).margin(2e-3));
  CHECK(gyro_mean.x() == Approx(-0.00175).margin(2e-5));
  CHECK(gyro_mean.y() == Approx(0.01983).margin(2e-5));
  CHECK(gyro_mean.z() == Approx(0.07756).margin(2e-5));
  // SOURCE.md: |omega| up to 2.47 rad/s (agile MAV); quoted to 0.01.
  double max_rate = 0.0;
  for (const auto& s : log.samples) max_rate = std::max(max_rate, s.gyro_b.norm());
  CHECK(max_rate == Approx(2.47).margin(0.01));
}

TEST_CASE("EuRoC state ground truth: 16702 states at 200 Hz with biases, velocity = d(position)/dt", "[io][data]") {
  const auto gt = io::readEurocGroundTruthStates(test::dataPath(kEurocGt));
  REQUIRE(gt.states.size() == 16702);  // SOURCE.md: 16702 rows
  CHECK(gt.t_ns.front() == 1403715524907143168LL);
  // SOURCE.md: about 83.5 s at 200 Hz.
  CHECK(gt.states.back().t - gt.states.front().t == Approx(83.5).margin(0.1));
  std::vector<double> dt;
  for (std::size_t i = 1; i < gt.t_ns.size(); ++i) dt.push_back(1e-9 * static_cast<double>(gt.t_ns[i] - gt.t_ns[i - 1]));
  CHECK(median(dt) == Approx(0.005).margin(1e-6));  // 200 Hz; the stamps carry ~1 us jitter
  // SOURCE.md (IMU folder): GT gyro bias b_w = (-0.00215, 0.02074, 0.07581) rad/s, to 1e-5.
  CHECK(gt.states.front().gyro_bias.x() == Approx(-0.00215).margin(1e-5));
  CHECK(gt.states.front().gyro_bias.y() == Approx(0.02074).margin(1e-5));
  CHECK(gt.states.front().gyro_bias.z() == Approx(0.07581).margin(1e-5));
  // Accel biases of EuRoC V1_02 are ~0.1 m/s^2 (an ADIS16448); a column mix-up (position, in m)
  // would be metres.
  for (const auto& s : gt.states) REQUIRE(s.accel_bias.norm() < 0.5);

  // Same positions and orientations as the existing pose-only reader (tum.h).
  const auto poses = io::readEurocPoses(test::dataPath(kEurocGt));
  REQUIRE(poses.size() == gt.states.size());
  for (std::size_t i = 0; i < poses.size(); i += 997) {
    CHECK((poses[i].p - gt.states[i].p_w_b).norm() == 0.0);
    CHECK(poses[i].q.angularDistance(gt.states[i].q_w_b) < 1e-12);
  }

  // The velocity column is d(p)/dt: central differences over +-10 samples (0.1 s) against v.
  // The MAV's acceleration makes the central difference err by ~a_dot*h^2/6 (< 1 cm/s for
  // jerk < 6 m/s^3); allow an rms of 0.05 m/s (a column swap or a wrong frame gives ~1 m/s).
  double sq = 0.0;
  int n = 0;
  for (std::size_t i = 10; i + 10 < gt.states.size(); i += 10) {
    const auto& a = gt.states[i - 10];
    const auto& b = gt.states[i + 10];
    const Eigen::Vector3d v_fd = (b.p_w_b - a.p_w_b) / (b.t - a.t);
    sq += (v_fd - gt.states[i].v_w).squaredNorm();
    ++n;
  }
  CHECK(std::sqrt(sq / n) < 0.05);
}

TEST_CASE("EuRoC IMU and GT together: the static specific force, rotated by q_w_b, points up in R", "[io][data]") {
  const auto imu = io::readEurocImu(test::dataPath(kEurocImu));
  const auto gt = io::readEurocGroundTruthStates(test::dataPath(kEurocGt));
  // The MAV is still at the GT start (SOURCE.md: stationary before take-off; the IMU starts
  // 0.99 s earlier). Average the IMU over the first 0.1 s of GT (20 samples) and rotate into R.
  const double t0 = gt.states.front().t;
  Eigen::Vector3d f_b = Eigen::Vector3d::Zero();
  int n = 0;
  for (const auto& s : imu.samples)
    if (s.t >= t0 && s.t < t0 + 0.1) {
      f_b += s.accel_b - gt.states.front().accel_bias;
      ++n;
    }
  REQUIRE(n == 20);
  f_b /= n;
  const Eigen::Vector3d f_w = gt.states.front().q_w_b * f_b;
  // Static: specific force = +g along R's up axis. A w/x/y/z order mix-up or the inverse rotation
  // tilts it by tens of degrees; allow 2 deg for the Vicon/IMU calibration and residual motion.
  const double tilt_deg = std::acos(f_w.normalized().z()) * 180.0 / M_PI;
  CHECK(tilt_deg < 2.0);
  CHECK(f_w.norm() == Approx(9.81).margin(0.05));
}

TEST_CASE("EuRoC gyro minus the GT gyro bias integrates to the GT relative rotation over 1 s windows",
          "[io][data]") {
  const auto imu = io::readEurocImu(test::dataPath(kEurocImu));
  const auto gt = io::readEurocGroundTruthStates(test::dataPath(kEurocGt));
  // SOURCE.md check 2: over 37 windows of 1 s, integrating omega - b_w(GT) matches
  // R_GT(t0)^T R_GT(t1) with mean 0.002 deg, max 0.076 deg; without the bias it grows to 4.4 deg.
  // Here: midpoint rule, exp((mean(omega_j, omega_j+1) - b_w) dt) per step clipped to the window,
  // windows on GT rows 200 apart; the IMU stamps are 3.1 us early (negligible). This does not
  // reproduce the author's 0.076 deg (scheme not stated): even the static first windows drift
  // 0.05 deg/s, as the static gyro mean and the GT b_w differ by (0.0004, -0.0009, 0.0017) rad/s
  // (SOURCE.md check 1 figures, 0.11 deg/s). Measured: mean 0.08 deg, max 0.26 deg. Allow a mean
  // of 0.15 deg and a max of 0.4 deg; a w/x/y/z mix-up, a frame inversion or a missing bias
  // (4.4 deg) gives degrees.
  double max_err_deg = 0.0, max_err_nobias_deg = 0.0, sum_err_deg = 0.0;
  int windows = 0;
  std::size_t k = 0;
  for (std::size_t g = 0; g + 200 < gt.states.size(); g += 200) {
    const auto& a = gt.states[g];
    const auto& b = gt.states[g + 200];
    if (b.t > imu.samples.back().t) break;
    while (imu.samples[k + 1].t <= a.t) ++k;  // last sample at or before t0
    Eigen::Quaterniond dq = Eigen::Quaterniond::Identity(), dq_nobias = dq;
    for (std::size_t j = k; imu.samples[j].t < b.t; ++j) {
      // the mean rate of samples j and j+1 holds over [t_j, t_j+1], clipped to the window [t0, t1]
      const double dt = std::min(imu.samples[j + 1].t, b.t) - std::max(imu.samples[j].t, a.t);
      const Eigen::Vector3d w0 = 0.5 * (imu.samples[j].gyro_b + imu.samples[j + 1].gyro_b);
      const Eigen::Vector3d w = w0 - a.gyro_bias;
      dq = dq * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * dt, w.normalized()));
      dq_nobias = dq_nobias * Eigen::Quaterniond(Eigen::AngleAxisd(w0.norm() * dt, w0.normalized()));
    }
    const Eigen::Quaterniond dq_gt = a.q_w_b.conjugate() * b.q_w_b;
    max_err_deg = std::max(max_err_deg, dq.angularDistance(dq_gt) * 180.0 / M_PI);
    sum_err_deg += dq.angularDistance(dq_gt) * 180.0 / M_PI;
    max_err_nobias_deg = std::max(max_err_nobias_deg, dq_nobias.angularDistance(dq_gt) * 180.0 / M_PI);
    ++windows;
  }
  INFO("windows " << windows << ", mean error " << sum_err_deg / windows << " deg, max error " << max_err_deg << " deg, without bias " << max_err_nobias_deg << " deg");
  CHECK(windows == 38);  // GT 24.9..63.9 s of the IMU's 0..39.99 s: 38 full windows of 1 s
  CHECK(sum_err_deg / windows < 0.15);
  CHECK(max_err_deg < 0.4);
  CHECK(max_err_nobias_deg > 3.0);  // SOURCE.md: 4.4 deg
}

TEST_CASE("EuRoC readers name the file and line of a corrupted copy", "[io][data]") {
  test::ScratchDir dir("real_logs_euroc");
  const auto imu = headLines(test::dataPath(kEurocImu), 6);
  const auto gt = headLines(test::dataPath(kEurocGt), 6);
  const std::string p = dir.file("imu.csv");

  auto bad = imu;
  bad[4].replace(bad[4].find(','), 1, ",x");  // line 5: gyro x becomes "x-0.00..."
  test::writeLines(p, bad);
  requireDataError([&] { io::readEurocImu(p); }, p, 5, "not a number");

  bad = imu;
  bad[3] = imu[2];  // line 4 repeats the stamp of line 3
  test::writeLines(p, bad);
  requireDataError([&] { io::readEurocImu(p); }, p, 4, "strictly increasing");

  bad = imu;
  bad[2] = bad[2].substr(0, bad[2].rfind(','));  // line 3: 6 columns
  test::writeLines(p, bad);
  requireDataError([&] { io::readEurocImu(p); }, p, 3, "expected 7");

  bad = imu;
  bad[2] = "1403715523917140000.5" + bad[2].substr(bad[2].find(','));  // fractional ns
  test::writeLines(p, bad);
  requireDataError([&] { io::readEurocImu(p); }, p, 3, "not an integer");

  bad = imu;
  bad[0] = gt[0];  // a ground-truth header on an IMU file
  test::writeLines(p, bad);
  requireDataError([&] { io::readEurocImu(p); }, p, 1, "header");

  test::writeLines(p, imu, /*final_newline=*/false);  // cut short
  requireDataError([&] { io::readEurocImu(p); }, p, 7, "truncated");

  const std::string g = dir.file("gt.csv");
  bad = gt;
  {
    // line 4: q_RS_w (column 5) doubled -> norm far from 1.
    std::string& l = bad[3];
    std::size_t pos = 0;
    for (int k = 0; k < 4; ++k) pos = l.find(',', pos) + 1;
    const std::size_t end = l.find(',', pos);
    l = l.substr(0, pos) + std::to_string(2.0 * std::stod(l.substr(pos, end - pos))) + l.substr(end);
  }
  test::writeLines(g, bad);
  requireDataError([&] { io::readEurocGroundTruthStates(g); }, g, 4, "unit quaternion");

  bad = gt;
  bad[5] += ",0.0";  // line 6: 18 columns
  test::writeLines(g, bad);
  requireDataError([&] { io::readEurocGroundTruthStates(g); }, g, 6, "expected 17");

  requireDataError([&] { io::readEurocImu(dir.file("absent.csv")); }, dir.file("absent.csv"), 0, "cannot open");
}

// ------------------------------------------------------------------------------------------------
// comma2k19

TEST_CASE("comma2k19 IMU: 6256 FRD samples at 104.35 Hz, gravity on -z, gyro = gyro_uncal - constant bias",
          "[io][data]") {
  const std::string path = test::dataPath(kComma + "csv/imu.csv");
  const auto imu = io::readComma2k19Imu(path, io::Comma2k19Gyro::kBiasCorrected);
  const auto raw = io::readComma2k19Imu(path, io::Comma2k19Gyro::kUncalibrated);
  REQUIRE(imu.size() == 6256);  // SOURCE.md: 6256 rows
  REQUIRE(raw.size() == imu.size());
  // SOURCE.md: 59.99 s, dt 9.583 ms mean (104.35 Hz), max 9.644 ms, no gaps.
  CHECK(imu.back().t - imu.front().t == Approx(59.99).margin(0.01));
  std::vector<double> dt;
  for (std::size_t i = 1; i < imu.size(); ++i) dt.push_back(imu[i].t - imu[i - 1].t);
  CHECK(median(dt) == Approx(9.583e-3).margin(1e-6));  // the quoted 9.583 ms is the median step
  CHECK(*std::max_element(dt.begin(), dt.end()) == Approx(9.644e-3).margin(1e-6));

  // SOURCE.md check 3: |a| of the accelerometer smoothed to 50 ms averages 9.707 m/s^2; here a
  // 5-sample (48 ms) moving average, so allow 0.005. The first 2 s give |a| = 9.77: the smoothing
  // there is not stated (raw samples and a 48 ms average differ by 0.03), allow 0.02 on the raw.
  double first2 = 0.0, smoothed = 0.0, down = 0.0;
  int n2 = 0, ns = 0;
  for (std::size_t i = 0; i < imu.size(); ++i) {
    down += imu[i].accel_b.z();
    if (imu[i].t < imu.front().t + 2.0) {
      first2 += imu[i].accel_b.norm();
      ++n2;
    }
    if (i >= 2 && i + 2 < imu.size()) {
      Eigen::Vector3d avg = Eigen::Vector3d::Zero();
      for (std::size_t k = i - 2; k <= i + 2; ++k) avg += imu[k].accel_b / 5.0;
      smoothed += avg.norm();
      ++ns;
    }
  }
  CHECK(first2 / n2 == Approx(9.77).margin(0.02));
  CHECK(smoothed / ns == Approx(9.707).margin(0.005));
  CHECK(down / static_cast<double>(imu.size()) < -9.0);
  // Gravity in a z-up FLU frame is +z (the project's convention) after R_flu_frd.
  CHECK((io::R_flu_frd() * imu.front().accel_b).z() > 9.0);

  // SOURCE.md: gyro = gyro_uncal - gyro_bias holds exactly with bias (-0.00978, -0.03511, 0.06836).
  for (std::size_t i = 0; i < imu.size(); i += 101) {
    const Eigen::Vector3d bias = raw[i].gyro_b - imu[i].gyro_b;
    CHECK(bias.x() == Approx(-0.00978).margin(1e-5));
    CHECK(bias.y() == Approx(-0.03511).margin(1e-5));
    CHECK(bias.z() == Approx(0.06836).margin(1e-5));
    CHECK(raw[i].accel_b == imu[i].accel_b);
  }
  // SOURCE.md: yaw rate |gyro z| <= 0.042 rad/s on this straight highway.
  double max_yaw = 0.0;
  for (const auto& s : imu) max_yaw = std::max(max_yaw, std::fabs(s.gyro_b.z()));
  CHECK(max_yaw == Approx(0.042).margin(0.001));
}

TEST_CASE("comma2k19 reference poses in ENU: 1200 at 20 Hz, 1011.8 m, velocity and attitude consistent",
          "[io][data]") {
  const auto poses = io::readComma2k19GroundTruth(test::dataPath(kComma + "csv/groundtruth_pose_ecef.csv"));
  REQUIRE(poses.size() == 1200);  // SOURCE.md: 1200 rows
  // SOURCE.md: 59.95 s at 50.0 ms; GPS week 2012, TOW from 404106.4 s; TOW = t_boot + 357697.849502.
  CHECK(poses.back().t - poses.front().t == Approx(59.95).margin(0.01));
  CHECK(poses.front().gps_week == 2012);
  for (const auto& p : poses) REQUIRE(p.gps_tow_s - p.t == Approx(357697.849502).margin(1e-5));

  const auto enu = io::comma2k19GroundTruthToEnu(poses);
  // SOURCE.md: start 37.72100 N, -122.47230 E, 31.6 m ellipsoidal (quoted to 1e-5 deg, 0.1 m).
  CHECK(enu.origin.lat_deg == Approx(37.72100).margin(1e-5));
  CHECK(enu.origin.lon_deg == Approx(-122.47230).margin(1e-5));
  CHECK(enu.origin.height_m == Approx(31.6).margin(0.1));
  const auto& s = enu.states;
  CHECK(s.front().p_w_b.norm() < 1e-6);  // origin at the first pose
  double path_m = 0.0;
  for (std::size_t i = 1; i < s.size(); ++i) path_m += (s[i].p_w_b - s[i - 1].p_w_b).norm();
  CHECK(path_m == Approx(1011.8).margin(0.1));  // SOURCE.md: GT path 1011.8 m
  // SOURCE.md: net displacement (E 43.1, N 1010.3, U 8.0) m, to 0.1 m.
  CHECK(s.back().p_w_b.x() == Approx(43.1).margin(0.1));
  CHECK(s.back().p_w_b.y() == Approx(1010.3).margin(0.1));
  CHECK(s.back().p_w_b.z() == Approx(8.0).margin(0.1));

  // SOURCE.md check 2, in W: differentiated positions match the velocities within 0.02 m/s
  // (a wrong ECEF->ENU rotation would leave m/s errors at 17 m/s); camera x along the velocity
  // (mean cos 0.998), camera z (down) against W up (mean -0.998). Allow 0.003 on the cosines.
  double max_dv = 0.0, cos_fwd = 0.0, cos_down = 0.0;
  for (std::size_t i = 1; i + 1 < s.size(); ++i) {
    const Eigen::Vector3d v_fd = (s[i + 1].p_w_b - s[i - 1].p_w_b) / (s[i + 1].t - s[i - 1].t);
    max_dv = std::max(max_dv, (v_fd - s[i].v_w).norm());
    const Eigen::Matrix3d R = s[i].q_w_b.toRotationMatrix();
    cos_fwd += R.col(0).dot(s[i].v_w.normalized());
    cos_down += R.col(2).z();
  }
  const double m = static_cast<double>(s.size() - 2);
  CHECK(max_dv < 0.05);  // 0.02 m/s quoted for 1-step differences; central ones over 0.1 s at most 0.05
  CHECK(cos_fwd / m == Approx(0.998).margin(0.003));
  CHECK(cos_down / m == Approx(-0.998).margin(0.003));
}

TEST_CASE("comma2k19 CAN odometer: 4974 rows, 8 to 20 m/s, 1003.8 m, 0.8 % short of the reference path",
          "[io][data]") {
  const auto can = io::readComma2k19CanSpeed(test::dataPath(kComma + "csv/can_speed.csv"));
  REQUIRE(can.size() == 4974);  // SOURCE.md: 4974 rows
  CHECK(can.back().t - can.front().t == Approx(59.99).margin(0.01));
  // SOURCE.md: car_speed is exactly the mean of the 4 wheels (to double rounding, 1e-12 m/s).
  for (const auto& c : can)
    REQUIRE(c.car_speed_m_s == Approx((c.wheel_m_s[0] + c.wheel_m_s[1] + c.wheel_m_s[2] + c.wheel_m_s[3]) / 4).margin(1e-12));
  const auto odo = io::comma2k19Odometer(can);
  REQUIRE(odo.size() == can.size());
  double lo = 1e9, hi = -1e9, dist = 0.0;
  for (std::size_t i = 0; i < odo.size(); ++i) {
    lo = std::min(lo, odo[i].speed);
    hi = std::max(hi, odo[i].speed);
    if (i > 0) dist += 0.5 * (odo[i].speed + odo[i - 1].speed) * (odo[i].t - odo[i - 1].t);
  }
  // SOURCE.md: 8.0 -> 20.0 m/s (quoted to 0.1 m/s of the GT speed, CAN reads ~0.14 m/s less:
  // allow 0.3), CAN distance 1003.8 m (trapezoid vs. the author's integration: allow 0.5 m).
  CHECK(lo == Approx(8.0).margin(0.3));
  CHECK(hi == Approx(20.0).margin(0.3));
  CHECK(dist == Approx(1003.8).margin(0.5));
  // Against the reference path (read here, not hard-coded): ~0.8 % short (GT/CAN ratio 1.0085
  // with std 0.003-0.005 per sample; the distance ratio is 1011.8 / 1003.8 = 1.0080).
  const auto gt = io::comma2k19GroundTruthToEnu(
      io::readComma2k19GroundTruth(test::dataPath(kComma + "csv/groundtruth_pose_ecef.csv")));
  double path_m = 0.0;
  for (std::size_t i = 1; i < gt.states.size(); ++i) path_m += (gt.states[i].p_w_b - gt.states[i - 1].p_w_b).norm();
  const double short_pct = 100.0 * (path_m - dist) / path_m;
  CHECK(short_pct == Approx(0.8).margin(0.1));
}

TEST_CASE("comma2k19 u-blox fixes: 579 at 10 Hz, ENU offsets from the reference as SOURCE.md, round trip < 1 mm",
          "[io][data]") {
  const auto fixes = io::readComma2k19GnssFixes(test::dataPath(kComma + "csv/gnss_ublox_fix.csv"));
  REQUIRE(fixes.size() == 579);  // SOURCE.md: 579 rows
  std::vector<double> dt;
  for (std::size_t i = 1; i < fixes.size(); ++i) dt.push_back(fixes[i].t - fixes[i - 1].t);
  CHECK(median(dt) == Approx(0.1).margin(0.005));  // 10 Hz (boot-clock arrival jitter of a few ms)
  // UTC - t_boot ~ 1533180081.3 s with 9 ms jitter (SOURCE.md); allow 0.1 s.
  for (const auto& f : fixes) REQUIRE(f.utc_ms / 1000.0 - f.t == Approx(1533180081.3).margin(0.1));
  const auto qcom = io::readComma2k19GnssFixes(test::dataPath(kComma + "csv/gnss_qcom_fix.csv"));
  CHECK(qcom.size() == 30);  // SOURCE.md: 30 rows at 0.5 Hz

  const auto gt = io::comma2k19GroundTruthToEnu(
      io::readComma2k19GroundTruth(test::dataPath(kComma + "csv/groundtruth_pose_ecef.csv")));
  const io::LocalEnu enu(gt.origin);
  // SOURCE.md check 5: fix - GT (GT interpolated at the raw fix time) mean (E -0.45, N -1.38,
  // U +1.06) m. Quoted to 0.01 m; allow 0.03 m for the interpolation scheme.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  double max_roundtrip_m = 0.0;
  for (const auto& f : fixes) {
    const io::GnssFix g = io::toGnssFix(f, 1.0, 2.0);
    REQUIRE(g.cov_enu(0, 0) == 1.0);
    REQUIRE(g.cov_enu(2, 2) == 4.0);
    const Eigen::Vector3d p = enu.toEnu(io::Geodetic{g.lat_deg, g.lon_deg, g.height_m});
    const io::Geodetic back = enu.toGeodetic(p);
    max_roundtrip_m = std::max(max_roundtrip_m, (enu.toEnu(back) - p).norm());
    // and through ECEF, the other path of geodesy.h
    max_roundtrip_m = std::max(max_roundtrip_m,
                               (enu.toEnu(io::ecefToGeodetic(io::geodeticToEcef(back))) - p).norm());
    if (f.t <= gt.states.front().t || f.t >= gt.states.back().t) continue;
    mean += p - interpolatePosition(gt.states, f.t);
    ++n;
  }
  CHECK(n > 570);
  mean /= n;
  CHECK(mean.x() == Approx(-0.45).margin(0.03));
  CHECK(mean.y() == Approx(-1.38).margin(0.03));
  CHECK(mean.z() == Approx(1.06).margin(0.03));
  CHECK(max_roundtrip_m < 1e-3);
  CHECK_THROWS_AS(io::toGnssFix(fixes.front(), 0.0, 1.0), std::invalid_argument);
}

TEST_CASE("comma2k19 .npy originals equal the csv copies, including the Fortran-ordered IMU arrays", "[io][data]") {
  const std::string npy = test::dataPath(kComma + "npy/processed_log/");
  const auto acc = io::readNpyFloat64(npy + "IMU/accelerometer/value");
  const auto acc_t = io::readNpyFloat64(npy + "IMU/accelerometer/t");
  const auto gyro = io::readNpyFloat64(npy + "IMU/gyro/value");
  const auto wheels = io::readNpyFloat64(npy + "CAN/wheel_speed/value");
  CHECK(acc.file_was_fortran_order);   // SOURCE.md: the IMU value arrays are Fortran-ordered
  CHECK(gyro.file_was_fortran_order);
  CHECK_FALSE(wheels.file_was_fortran_order);
  REQUIRE(acc.shape == std::vector<std::size_t>{6256, 3});
  REQUIRE(acc_t.shape == std::vector<std::size_t>{6256});
  REQUIRE(wheels.shape == std::vector<std::size_t>{4974, 4});
  // The csv copies are lossless (%.17g): compare bit for bit.
  const auto imu = io::readComma2k19Imu(test::dataPath(kComma + "csv/imu.csv"), io::Comma2k19Gyro::kBiasCorrected);
  REQUIRE(imu.size() == 6256);
  for (std::size_t i = 0; i < imu.size(); ++i) {
    REQUIRE(acc_t.data[i] == imu[i].t);
    for (std::size_t j = 0; j < 3; ++j) {
      REQUIRE(acc.at(i, j) == imu[i].accel_b[static_cast<long>(j)]);
      REQUIRE(gyro.at(i, j) == imu[i].gyro_b[static_cast<long>(j)]);
    }
  }
  const auto can = io::readComma2k19CanSpeed(test::dataPath(kComma + "csv/can_speed.csv"));
  for (std::size_t i = 0; i < can.size(); ++i)
    for (std::size_t j = 0; j < 4; ++j) REQUIRE(wheels.at(i, j) == can[i].wheel_m_s[j]);
}

TEST_CASE("comma2k19 segment .npy readers return exactly the csv readers' records", "[io][data]") {
  const std::string seg = test::dataPath(kComma + "npy");
  const std::string csv = test::dataPath(kComma + "csv/");
  for (const auto g : {io::Comma2k19Gyro::kBiasCorrected, io::Comma2k19Gyro::kUncalibrated}) {
    const auto a = io::readComma2k19ImuNpy(seg, g);
    const auto b = io::readComma2k19Imu(csv + "imu.csv", g);
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      REQUIRE(a[i].t == b[i].t);
      REQUIRE(a[i].accel_b == b[i].accel_b);  // lossless copies: bit-exact
      REQUIRE(a[i].gyro_b == b[i].gyro_b);
    }
  }
  const auto can_n = io::readComma2k19CanSpeedNpy(seg);
  const auto can_c = io::readComma2k19CanSpeed(csv + "can_speed.csv");
  REQUIRE(can_n.size() == can_c.size());
  for (std::size_t i = 0; i < can_n.size(); ++i) {
    REQUIRE(can_n[i].t == can_c[i].t);
    REQUIRE(can_n[i].car_speed_m_s == can_c[i].car_speed_m_s);
    REQUIRE(can_n[i].wheel_m_s == can_c[i].wheel_m_s);
  }
  for (const auto& [rx, file] : {std::pair{io::Comma2k19Receiver::kUblox, "gnss_ublox_fix.csv"},
                                 std::pair{io::Comma2k19Receiver::kQcom, "gnss_qcom_fix.csv"}}) {
    const auto fn = io::readComma2k19GnssFixesNpy(seg, rx);
    const auto fc = io::readComma2k19GnssFixes(csv + file);
    REQUIRE(fn.size() == fc.size());
    for (std::size_t i = 0; i < fn.size(); ++i) {
      REQUIRE(fn[i].t == fc[i].t);
      REQUIRE(fn[i].lat_deg == fc[i].lat_deg);
      REQUIRE(fn[i].lon_deg == fc[i].lon_deg);
      REQUIRE(fn[i].height_m == fc[i].height_m);
      REQUIRE(fn[i].utc_ms == fc[i].utc_ms);
      REQUIRE(fn[i].speed_m_s == fc[i].speed_m_s);
      REQUIRE(fn[i].bearing_deg == fc[i].bearing_deg);
    }
  }
  const auto pn = io::readComma2k19GroundTruthNpy(seg);
  const auto pc = io::readComma2k19GroundTruth(csv + "groundtruth_pose_ecef.csv");
  REQUIRE(pn.size() == pc.size());
  for (std::size_t i = 0; i < pn.size(); ++i) {
    REQUIRE(pn[i].t == pc[i].t);
    REQUIRE(pn[i].gps_week == pc[i].gps_week);
    REQUIRE(pn[i].gps_tow_s == pc[i].gps_tow_s);
    REQUIRE(pn[i].p_ecef_c == pc[i].p_ecef_c);
    REQUIRE(pn[i].v_ecef == pc[i].v_ecef);
    REQUIRE(pn[i].q_ecef_c.coeffs() == pc[i].q_ecef_c.coeffs());
  }
}

namespace {
// A v1.0 .npy file of float64 values `data` (already in the file's memory order).
void writeNpy(const std::string& path, const std::string& dict, const std::vector<double>& data, std::size_t cut = 0) {
  std::string header = dict;
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string bytes = "\x93NUMPY";
  bytes += '\x01';
  bytes += '\x00';
  bytes += static_cast<char>(header.size() & 0xff);
  bytes += static_cast<char>(header.size() >> 8);
  bytes += header;
  std::string payload(data.size() * 8, '\0');
  std::memcpy(payload.data(), data.data(), payload.size());  // little-endian host (x86/ARM)
  bytes += payload.substr(0, payload.size() - cut);
  std::ofstream(path, std::ios::binary) << bytes;
}
}  // namespace

TEST_CASE("npy reader: Fortran and C order give the same C-order array; bad headers and sizes are errors",
          "[io][data]") {
  test::ScratchDir dir("real_logs_npy");
  // A 2 x 3 array [[1, 2, 3], [4, 5, 6]]: C order 1 2 3 4 5 6, Fortran order 1 4 2 5 3 6.
  const std::string c = dir.file("c.npy"), f = dir.file("f.npy");
  writeNpy(c, "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", {1, 2, 3, 4, 5, 6});
  writeNpy(f, "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }", {1, 4, 2, 5, 3, 6});
  const auto a = io::readNpyFloat64(c);
  const auto b = io::readNpyFloat64(f);
  REQUIRE(a.shape == std::vector<std::size_t>{2, 3});
  REQUIRE(b.shape == a.shape);
  CHECK(a.data == std::vector<double>{1, 2, 3, 4, 5, 6});
  CHECK(b.data == a.data);
  CHECK(b.at(1, 0) == 4.0);
  // 3-D Fortran: element (i, j, k) of shape (2, 2, 2) is stored at i + 2 j + 4 k.
  std::vector<double> f3(8);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) f3[static_cast<std::size_t>(i + 2 * j + 4 * k)] = 100 * i + 10 * j + k;
  writeNpy(f, "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 2, 2), }", f3);
  CHECK(io::readNpyFloat64(f).data == std::vector<double>{0, 1, 10, 11, 100, 101, 110, 111});

  writeNpy(c, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }", {1, 2, 3, 4, 5, 6});
  requireDataError([&] { io::readNpyFloat64(c); }, c, 0, "expected '<f8'");
  writeNpy(c, "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", {1, 2, 3, 4, 5, 6}, 8);
  requireDataError([&] { io::readNpyFloat64(c); }, c, 0, "expected 48");
  writeNpy(c, "{'descr': '<f8', 'shape': (2, 3), }", {1, 2, 3, 4, 5, 6});
  requireDataError([&] { io::readNpyFloat64(c); }, c, 0, "'fortran_order'");
  std::ofstream(c, std::ios::binary) << "PK\x03\x04 not numpy";
  requireDataError([&] { io::readNpyFloat64(c); }, c, 0, "magic");
}

TEST_CASE("comma2k19 segment .npy readers name the file and row of a corrupted copy", "[io][data]") {
  test::ScratchDir dir("real_logs_npyseg");
  const std::string seg = dir.str();
  const std::string gnss = seg + "/processed_log/GNSS/live_gnss_ublox/";
  std::filesystem::create_directories(gnss);
  const auto fixes = io::readComma2k19GnssFixes(test::dataPath(kComma + "csv/gnss_ublox_fix.csv"));
  std::vector<double> t, v;  // the first 4 fixes, value in C order (lat, lon, speed, utc, alt, bearing)
  for (std::size_t i = 0; i < 4; ++i) {
    t.push_back(fixes[i].t);
    for (double x : {fixes[i].lat_deg, fixes[i].lon_deg, fixes[i].speed_m_s, fixes[i].utc_ms, fixes[i].height_m,
                     fixes[i].bearing_deg})
      v.push_back(x);
  }
  const std::string dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (4, 6), }";
  const std::string tdict = "{'descr': '<f8', 'fortran_order': False, 'shape': (4,), }";
  writeNpy(gnss + "t", tdict, t);
  writeNpy(gnss + "value", dict, v);
  REQUIRE(io::readComma2k19GnssFixesNpy(seg, io::Comma2k19Receiver::kUblox).size() == 4);
  auto bad = v;
  bad[2 * 6 + 0] = 137.7;  // row 3: latitude out of range
  writeNpy(gnss + "value", dict, bad);
  requireDataError([&] { io::readComma2k19GnssFixesNpy(seg, io::Comma2k19Receiver::kUblox); }, gnss + "value", 0,
                   "row 3: lat_deg");
  bad = v;
  bad[1 * 6 + 4] = std::nan("");  // row 2, column 5: altitude NaN
  writeNpy(gnss + "value", dict, bad);
  requireDataError([&] { io::readComma2k19GnssFixesNpy(seg, io::Comma2k19Receiver::kUblox); }, gnss + "value", 0,
                   "row 2, column 5");
  writeNpy(gnss + "value", "{'descr': '<f8', 'fortran_order': False, 'shape': (4, 5), }",
           std::vector<double>(v.begin(), v.begin() + 20));
  requireDataError([&] { io::readComma2k19GnssFixesNpy(seg, io::Comma2k19Receiver::kUblox); }, gnss + "value", 0,
                   "expected (4, 6)");
  writeNpy(gnss + "value", dict, v);
  auto bad_t = t;
  bad_t[3] = bad_t[1];  // row 4 goes back in time
  writeNpy(gnss + "t", tdict, bad_t);
  requireDataError([&] { io::readComma2k19GnssFixesNpy(seg, io::Comma2k19Receiver::kUblox); }, gnss + "t", 0,
                   "row 4");
}

TEST_CASE("comma2k19 readers name the file and line of a corrupted copy", "[io][data]") {
  test::ScratchDir dir("real_logs_comma");
  const auto imu = headLines(test::dataPath(kComma + "csv/imu.csv"), 5);
  const auto can = headLines(test::dataPath(kComma + "csv/can_speed.csv"), 5);
  const auto fix = headLines(test::dataPath(kComma + "csv/gnss_ublox_fix.csv"), 5);
  const auto pose = headLines(test::dataPath(kComma + "csv/groundtruth_pose_ecef.csv"), 5);
  const std::string p = dir.file("x.csv");

  auto bad = imu;
  bad[3] = bad[3].substr(0, bad[3].rfind(','));  // line 4: 9 columns
  test::writeLines(p, bad);
  requireDataError([&] { io::readComma2k19Imu(p, io::Comma2k19Gyro::kBiasCorrected); }, p, 4, "expected 10");
  bad = imu;
  bad[5] = "nan" + bad[5].substr(bad[5].find(','));  // line 6: time NaN
  test::writeLines(p, bad);
  requireDataError([&] { io::readComma2k19Imu(p, io::Comma2k19Gyro::kUncalibrated); }, p, 6, "not finite");
  bad = imu;
  std::swap(bad[2], bad[3]);  // lines 3 and 4 out of order
  test::writeLines(p, bad);
  requireDataError([&] { io::readComma2k19Imu(p, io::Comma2k19Gyro::kBiasCorrected); }, p, 4, "strictly increasing");

  bad = can;
  bad[2].replace(bad[2].find(',') + 1, 0, "-");  // line 3: negative car speed
  test::writeLines(p, bad);
  requireDataError([&] { io::readComma2k19CanSpeed(p); }, p, 3, "negative");
  test::writeLines(p, imu);  // an IMU file handed to the CAN reader
  requireDataError([&] { io::readComma2k19CanSpeed(p); }, p, 1, "expected 't_boot_s,car_speed_mps");

  bad = fix;
  bad[4].replace(bad[4].find(',') + 1, 2, "97");  // line 5: latitude 97.72 deg
  test::writeLines(p, bad);
  requireDataError([&] { io::readComma2k19GnssFixes(p); }, p, 5, "out of range");

  bad = pose;
  bad[2].replace(bad[2].rfind(',') + 1, 1, "5");  // line 3: qz's leading '-' -> '5': norm off
  test::writeLines(p, bad);
  requireDataError([&] { io::readComma2k19GroundTruth(p); }, p, 3, "unit quaternion");
  bad = pose;
  bad[1].replace(bad[1].find(',') + 1, 4, "2012.5");  // line 2: week 2012.5
  test::writeLines(p, bad);
  requireDataError([&] { io::readComma2k19GroundTruth(p); }, p, 2, "GPS week");
}

// ------------------------------------------------------------------------------------------------
// KITTI raw 2011_10_03_drive_0027 OXTS

TEST_CASE("KITTI OXTS 0027: 4544 frames over 470.8 s on the 100 Hz grid, 134 filled-in frames masked",
          "[io][data]") {
  const auto log = io::readKittiOxts(test::dataPath(kKittiOxts));
  REQUIRE(log.frames.size() == 4544);  // SOURCE.md: all 4544 frames
  CHECK(log.first_date == "2011-10-03");
  CHECK(log.frames.front().t == Approx(46534.997993).margin(1e-6));  // SOURCE.md, to 1 us
  CHECK(log.frames.front().t_ns == 46534997992704LL);                // timestamps.txt line 1, exact
  CHECK(log.frames.back().t - log.frames.front().t == Approx(470.8).margin(0.05));
  // SOURCE.md: dt on the 10 ms packet grid: 0.10 s x 2911, 0.11 x 1625, 0.09 x 5, 0.08 x 1, 0.12 x 1.
  std::map<long, int> dt_counts;  // dt in units of 10 ms
  for (std::size_t i = 1; i < log.frames.size(); ++i)
    ++dt_counts[std::lround((log.frames[i].t - log.frames[i - 1].t) / 0.01)];
  CHECK(dt_counts == std::map<long, int>{{8, 1}, {9, 5}, {10, 2911}, {11, 1625}, {12, 1}});

  // SOURCE.md: posmode 6: 737, 5: 2992, 4: 666, 0: 15, -1: 134; navstat always 4; numsats 4-11.
  std::map<int, int> posmode;
  int min_sats = 99, max_sats = 0;
  for (const auto& f : log.frames) {
    ++posmode[f.oxts.posmode];
    REQUIRE(f.oxts.navstat == 4);
    min_sats = std::min(min_sats, f.oxts.numsats);
    max_sats = std::max(max_sats, f.oxts.numsats);
  }
  CHECK(posmode == std::map<int, int>{{-1, 134}, {0, 15}, {4, 666}, {5, 2992}, {6, 737}});
  CHECK(min_sats == 4);
  CHECK(max_sats == 11);
  // The filled-in frames are exactly the runs SOURCE.md lists.
  const std::vector<std::pair<int, int>> runs = {{0, 13},     {347, 361},   {1913, 1927}, {1955, 1969}, {2115, 2129},
                                                 {2275, 2289}, {2687, 2701}, {2944, 2959}, {2966, 2979}};
  std::vector<bool> expected(log.frames.size(), false);
  for (const auto& r : runs)
    for (int i = r.first; i <= r.second; ++i) expected[static_cast<std::size_t>(i)] = true;
  const auto gt = io::kittiOxtsToGroundTruth(log, io::kittiOxtsFirstFixOrigin(log));
  REQUIRE(gt.states.size() == log.frames.size());
  int masked = 0;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    REQUIRE(log.frames[i].positionFilledIn() == expected[i]);
    REQUIRE(gt.states[i].filled_in == log.frames[i].anyFilledIn());
    masked += gt.states[i].filled_in ? 1 : 0;
  }
  CHECK(masked == 134);
  // The GNSS fixes skip the filled-in (-1) and no-solution (0) frames: 4544 - 134 - 15.
  int n_fix = 0;
  for (const auto& f : log.frames) n_fix += io::kittiOxtsGnssFix(f, 2.0).has_value() ? 1 : 0;
  CHECK(n_fix == 4544 - 134 - 15);
  // Why they must be masked (SOURCE.md check 3): in frames 0-13 every position step is 0.829 m
  // (quoted to 1 mm) while vf * dt is only 0.70-0.81 m: the step / (vf dt) ratio stays above 1.02
  // (SOURCE.md: it decays from 1.18 to 1.04). In trusted moving frames the same ratio has a
  // median within 1 % of 1 (single ratios scatter by ~2 % from the 10 ms stamp quantisation).
  const io::LocalEnu enu0(io::Geodetic{log.frames[0].oxts.lat_deg, log.frames[0].oxts.lon_deg, log.frames[0].oxts.alt_m});
  auto stepRatio = [&](std::size_t i, double* step_m) {
    const auto& a = log.frames[i - 1].oxts;
    const auto& b = log.frames[i].oxts;
    *step_m = (enu0.toEnu({b.lat_deg, b.lon_deg, b.alt_m}) - enu0.toEnu({a.lat_deg, a.lon_deg, a.alt_m})).norm();
    return *step_m / (0.5 * (a.v_level_m_s.x() + b.v_level_m_s.x()) * (log.frames[i].t - log.frames[i - 1].t));
  };
  for (std::size_t i = 1; i <= 13; ++i) {
    double step = 0.0;
    const double ratio = stepRatio(i, &step);
    CHECK(step == Approx(0.829).margin(1.5e-3));
    CHECK(ratio > 1.02);
  }
  std::vector<double> trusted_ratio;
  for (std::size_t i = 15; i < 340; ++i) {
    double step = 0.0;
    if (!log.frames[i].anyFilledIn() && log.frames[i].oxts.v_level_m_s.x() > 2.0) trusted_ratio.push_back(stepRatio(i, &step));
  }
  REQUIRE(trusted_ratio.size() > 100);
  CHECK(median(trusted_ratio) == Approx(1.0).margin(0.01));
}

TEST_CASE("KITTI OXTS 0027 as ENU ground truth: 3723.7 m path, heading matches velocity, gravity at the stop",
          "[io][data]") {
  const auto log = io::readKittiOxts(test::dataPath(kKittiOxts));
  REQUIRE(log.frames.size() == 4544);
  const io::Geodetic origin{log.frames[0].oxts.lat_deg, log.frames[0].oxts.lon_deg, log.frames[0].oxts.alt_m};
  const auto gt = io::kittiOxtsToGroundTruth(log, origin);  // origin at frame 0, as SOURCE.md check 1
  const auto& s = gt.states;
  double path_m = 0.0, speed_dist_m = 0.0, odo_dist_m = 0.0, max_speed = 0.0;
  double lo_z = 1e9, hi_z = -1e9;
  for (std::size_t i = 1; i < s.size(); ++i) {
    path_m += (s[i].state.p_w_b - s[i - 1].state.p_w_b).norm();
    const double dt = s[i].state.t - s[i - 1].state.t;
    speed_dist_m += 0.5 * (s[i].state.v_w.head<2>().norm() + s[i - 1].state.v_w.head<2>().norm()) * dt;
    max_speed = std::max(max_speed, s[i].v_level_m_s.x());
    odo_dist_m += 0.5 * (io::kittiOxtsForwardSpeed(log.frames[i]).speed + io::kittiOxtsForwardSpeed(log.frames[i - 1]).speed) * dt;
  }
  for (const auto& x : s) {
    lo_z = std::min(lo_z, x.state.p_w_b.z());
    hi_z = std::max(hi_z, x.state.p_w_b.z());
  }
  // SOURCE.md check 1: path from lat/lon/alt via ECEF/ENU 3723.7 m (to 0.1 m); integrated
  // horizontal speed 3720.0 m, which the forward speed vf integrates to with the trapezoid rule
  // (the rule is not stated: allow 0.5 m); |v_w| horizontal, the same speed from vn/ve, within 3 m.
  CHECK(path_m == Approx(3723.7).margin(0.1));
  CHECK(odo_dist_m == Approx(3720.0).margin(0.5));
  CHECK(speed_dist_m == Approx(odo_dist_m).margin(3.0));
  CHECK(max_speed == Approx(12.85).margin(0.01));
  CHECK(hi_z - lo_z == Approx(2.6).margin(0.1));

  // Heading: the body x axis of q_w_b against the velocity direction while moving (> 2 m/s,
  // not filled in). SOURCE.md: yaw vs atan2(vn, ve) mean -0.03 deg, std 1.3 deg; allow a mean
  // within 0.1 deg and a std below 2 deg (a yaw sign/offset error gives tens of degrees).
  std::vector<double> err_deg;
  for (const auto& x : s) {
    if (x.filled_in || x.state.v_w.head<2>().norm() < 2.0) continue;
    const Eigen::Vector3d fwd = x.state.q_w_b * Eigen::Vector3d::UnitX();
    double d = std::atan2(fwd.y(), fwd.x()) - std::atan2(x.state.v_w.y(), x.state.v_w.x());
    d = std::remainder(d, 2.0 * M_PI);
    err_deg.push_back(d * 180.0 / M_PI);
  }
  REQUIRE(err_deg.size() > 3000);
  const double mean = std::accumulate(err_deg.begin(), err_deg.end(), 0.0) / static_cast<double>(err_deg.size());
  double var = 0.0;
  for (double e : err_deg) var += (e - mean) * (e - mean) / static_cast<double>(err_deg.size());
  CHECK(std::fabs(mean) < 0.1);
  CHECK(std::sqrt(var) < 2.0);

  // SOURCE.md check 2: the 7 stationary frames 545-551 read |a| = 9.807 m/s^2 (to 1 mm/s^2). The
  // car still rocks there (ax -0.69..+0.31 m/s^2 frame to frame), so the attitude check uses the
  // mean over the 7 frames: R_w_b * mean(f_b) must point up within 0.3 deg (roll -0.35 deg there:
  // a roll sign error alone tilts it by 0.7 deg).
  double a_static = 0.0;
  Eigen::Vector3d f_w = Eigen::Vector3d::Zero();
  for (std::size_t i = 545; i <= 551; ++i) {
    const io::ImuSample imu = io::kittiOxtsImu(log.frames[i]);
    REQUIRE(imu.t == log.frames[i].t);
    REQUIRE(std::fabs(io::kittiOxtsForwardSpeed(log.frames[i]).speed) < 0.05);  // the stop
    a_static += imu.accel_b.norm() / 7.0;
    f_w += (s[i].state.q_w_b * imu.accel_b) / 7.0;
  }
  CHECK(a_static == Approx(9.807).margin(1e-3));
  CHECK(std::acos(f_w.normalized().z()) * 180.0 / M_PI < 0.3);
  // Roll and pitch over the whole drive: the body accel and rates rotated into the level frame
  // (R_level_b = Rz(-yaw) R_w_b; the meridian convergence between W and the local frame is
  // < 0.01 deg here) equal the OXTS's own level-frame af/al/au and wf/wl/wu. Measured with the
  // devkit convention: rms 0.025 m/s^2 and 0.0006 rad/s (the OXTS filters its level outputs);
  // a pitch sign error gives 0.21 m/s^2 and 0.0055 rad/s, a roll sign error 0.64 and 0.012.
  // Allow 0.05 m/s^2 and 0.002 rad/s: well below either error.
  double sq_a = 0.0, sq_w = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Eigen::Matrix3d R_level_b =
        Eigen::AngleAxisd(-log.frames[i].oxts.yaw_rad, Eigen::Vector3d::UnitZ()) * s[i].state.q_w_b.toRotationMatrix();
    sq_a += (R_level_b * log.frames[i].oxts.accel_b_m_s2 - s[i].accel_level_m_s2).squaredNorm();
    sq_w += (R_level_b * log.frames[i].oxts.gyro_b_rad_s - s[i].gyro_level_rad_s).squaredNorm();
  }
  const double rms_a = std::sqrt(sq_a / static_cast<double>(s.size()));
  const double rms_w = std::sqrt(sq_w / static_cast<double>(s.size()));
  INFO("level-frame rms: accel " << rms_a << " m/s^2, rate " << rms_w << " rad/s");
  CHECK(rms_a < 0.05);
  CHECK(rms_w < 0.002);
  double az = 0.0;
  for (const auto& f : log.frames) az += io::kittiOxtsImu(f).accel_b.z() / static_cast<double>(log.frames.size());
  CHECK(az == Approx(9.8006).margin(1e-4));

  // ENU round trip on the real fixes: geodetic -> ENU -> geodetic -> ENU within 1 mm.
  const io::LocalEnu enu(origin);
  double worst = 0.0;
  for (const auto& f : log.frames) {
    const auto fix = io::kittiOxtsGnssFix(f, 2.0);
    if (!fix) continue;
    REQUIRE(fix->cov_enu(0, 0) == Approx(f.oxts.pos_accuracy_m * f.oxts.pos_accuracy_m));
    REQUIRE(fix->cov_enu(2, 2) == Approx(4.0 * f.oxts.pos_accuracy_m * f.oxts.pos_accuracy_m));
    const Eigen::Vector3d p = enu.toEnu({fix->lat_deg, fix->lon_deg, fix->height_m});
    worst = std::max(worst, (enu.toEnu(enu.toGeodetic(p)) - p).norm());
  }
  CHECK(worst < 1e-3);
}

TEST_CASE("KITTI OXTS reader names the file and line of a corrupted copy", "[io][data]") {
  test::ScratchDir dir("real_logs_kitti");
  const std::string src = test::dataPath(kKittiOxts);
  const std::string d = dir.str();
  std::filesystem::create_directories(d + "/data");
  const auto stamps = headLines(src + "/timestamps.txt", 2);  // 3 lines = 3 frames (no header)
  auto copyFrames = [&](int n) {
    for (int i = 0; i < n; ++i) {
      const std::string name = "/data/000000000" + std::to_string(i) + ".txt";
      std::filesystem::copy_file(src + name, d + name, std::filesystem::copy_options::overwrite_existing);
    }
  };
  test::writeLines(d + "/timestamps.txt", stamps);
  copyFrames(3);
  REQUIRE(io::readKittiOxts(d).frames.size() == 3);  // the clean copy reads

  auto bad = stamps;
  bad[1] = "2011-10-03 12:55:35.0979911x8";
  test::writeLines(d + "/timestamps.txt", bad);
  requireDataError([&] { io::readKittiOxts(d); }, d + "/timestamps.txt", 2, "malformed");
  bad = stamps;
  bad[2] = stamps[0];
  test::writeLines(d + "/timestamps.txt", bad);
  requireDataError([&] { io::readKittiOxts(d); }, d + "/timestamps.txt", 3, "strictly increasing");
  test::writeLines(d + "/timestamps.txt", stamps);

  const std::string f1 = d + "/data/0000000001.txt";
  auto rec = test::readLines(f1);
  auto cut = rec;
  cut[0] = cut[0].substr(0, cut[0].rfind(' '));  // 29 numbers
  test::writeLines(f1, cut);
  requireDataError([&] { io::readKittiOxts(d); }, f1, 1, "expected 30");
  cut = rec;
  cut[0].replace(cut[0].rfind(' ') + 1, std::string::npos, "-1.5");  // orimode -1.5
  test::writeLines(f1, cut);
  requireDataError([&] { io::readKittiOxts(d); }, f1, 1, "orimode");
  cut = rec;
  {
    std::size_t pos = 0;
    for (int k = 0; k < 23; ++k) pos = cut[0].find(' ', pos) + 1;  // start of field 24
    cut[0] = cut[0].substr(0, pos) + "0.0" + cut[0].substr(cut[0].find(' ', pos));
  }
  test::writeLines(f1, cut);  // pos_accuracy 0: a singular covariance
  requireDataError([&] { io::readKittiOxts(d); }, f1, 1, "pos_accuracy");
  cut = rec;
  cut.push_back(rec[0]);  // two records in one file
  test::writeLines(f1, cut);
  requireDataError([&] { io::readKittiOxts(d); }, f1, 2, "exactly one record");
  std::filesystem::remove(f1);
  requireDataError([&] { io::readKittiOxts(d); }, f1, 0, "cannot open");
  copyFrames(3);
  std::filesystem::copy_file(src + "/data/0000000003.txt", d + "/data/0000000003.txt");
  requireDataError([&] { io::readKittiOxts(d); }, d + "/data/0000000003.txt", 0, "without a timestamp");
}

TEST_CASE("KITTI OXTS 0027: the Hermite gap bridge of the gyro gets the heading through the filled-in turn",
          "[io][data]") {
  // Frames 2115-2129 are filled in (masked) in the middle of a turn; the OXTS yaw changes by
  // 52.61 deg from frame 2114 to 2130 (1.67 s). Integrated body yaw rate across the gap: one
  // trapezoid step between the measured ends gives 43.54 deg (the rate peaks inside the gap); the
  // bridge's samples, 53.9 deg. The bound (2 deg) covers the bridge's 1.4 deg: the end slopes are
  // one-sided differences of a 10 Hz INS output, and roll/pitch turn the body z off the vertical.
  const auto log = io::readKittiOxts(test::dataPath(kKittiOxts));
  std::vector<io::ImuSample> imu;
  for (std::size_t i = 2100; i <= 2145; ++i) {
    if (log.frames[i].anyFilledIn()) continue;
    imu.push_back(io::kittiOxtsImu(log.frames[i]));
  }
  const double ta = log.frames[2114].t, tb = log.frames[2130].t;
  REQUIRE(log.frames[2114].anyFilledIn() == false);
  REQUIRE(log.frames[2115].anyFilledIn());
  REQUIRE(log.frames[2129].anyFilledIn());
  REQUIRE(log.frames[2130].anyFilledIn() == false);
  const double yaw_change = (log.frames[2130].oxts.yaw_rad - log.frames[2114].oxts.yaw_rad) * 180.0 / M_PI;
  CHECK(yaw_change == Approx(52.61).margin(0.01));
  auto integrate = [&](const std::vector<io::ImuSample>& v) {
    double sum = 0.0;
    for (std::size_t i = 1; i < v.size(); ++i)
      if (v[i - 1].t >= ta - 1e-6 && v[i].t <= tb + 1e-6) sum += 0.5 * (v[i].gyro_b.z() + v[i - 1].gyro_b.z()) * (v[i].t - v[i - 1].t);
    return sum * 180.0 / M_PI;
  };
  io::GapBridgeReport rep;
  const auto bridged = io::bridgeImuGaps(imu, io::GapBridgeOptions(), &rep);
  CHECK(rep.gaps == 1);
  CHECK(rep.samples_added == 16);  // 1.67 s in steps of at most 0.1 s
  const double linear = integrate(imu), hermite = integrate(bridged);
  INFO("OXTS yaw change " << yaw_change << " deg; trapezoid " << linear << " deg; bridged " << hermite << " deg");
  CHECK(std::abs(linear - yaw_change) > 8.0);
  CHECK(std::abs(hermite - yaw_change) < 2.0);
}
