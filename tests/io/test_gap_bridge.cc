// The cubic Hermite gap bridge (io/gap_bridge.h) on synthetic streams with known answers: no gap
// leaves the stream as it is, a linear signal is bridged exactly, a smooth bump is integrated far
// better than by the trapezoid, the accelerometer channels stay on the straight line by default,
// and bad input is refused.
#include <cmath>
#include <stdexcept>
#include <vector>

#include "raillomer/io/gap_bridge.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

// Samples of f every 0.1 s on [0, 4] s, without those strictly inside (gap_a, gap_b).
template <typename F>
std::vector<io::ImuSample> imuWithGap(F f, double gap_a, double gap_b) {
  std::vector<io::ImuSample> v;
  for (int i = 0; i <= 40; ++i) {
    const double t = 0.1 * i;
    if (t > gap_a + 1e-9 && t < gap_b - 1e-9) continue;
    io::ImuSample s;
    s.t = t;
    s.gyro_b = Eigen::Vector3d(0.0, 0.0, f(t));
    s.accel_b = Eigen::Vector3d(f(t), 0.0, 9.81);
    v.push_back(s);
  }
  return v;
}

double trapezoidZ(const std::vector<io::ImuSample>& v, double a, double b) {
  double sum = 0.0;
  for (std::size_t i = 1; i < v.size(); ++i)
    if (v[i - 1].t >= a - 1e-9 && v[i].t <= b + 1e-9) sum += 0.5 * (v[i].gyro_b.z() + v[i - 1].gyro_b.z()) * (v[i].t - v[i - 1].t);
  return sum;
}

}  // namespace

TEST_CASE("the gap bridge leaves a stream without gaps unchanged", "[io]") {
  const auto v = imuWithGap([](double t) { return std::sin(t); }, 10.0, 10.0);
  io::GapBridgeReport rep;
  const auto out = io::bridgeImuGaps(v, io::GapBridgeOptions(), &rep);
  REQUIRE(out.size() == v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    CHECK(out[i].t == v[i].t);
    CHECK(out[i].gyro_b == v[i].gyro_b);
    CHECK(out[i].accel_b == v[i].accel_b);
  }
  CHECK(rep.gaps == 0);
  CHECK(rep.samples_added == 0);
}

TEST_CASE("the gap bridge reproduces a linear signal exactly and reports what it added", "[io]") {
  auto f = [](double t) { return 0.2 + 0.3 * t; };
  const auto v = imuWithGap(f, 1.0, 2.6);  // 1.6 s gap: 15 samples removed
  REQUIRE(v.size() == 41 - 15);
  io::GapBridgeReport rep;
  const auto out = io::bridgeImuGaps(v, io::GapBridgeOptions(), &rep);
  CHECK(rep.gaps == 1);
  CHECK(rep.samples_added == 15);  // every 0.1 s again
  CHECK(rep.bridged_s == Approx(1.6));
  REQUIRE(out.size() == 41);
  for (std::size_t i = 0; i < out.size(); ++i) {
    CHECK(out[i].t == Approx(0.1 * static_cast<double>(i)).margin(1e-12));
    // Slopes of a line are exact from any two of its samples: the Hermite is the line.
    CHECK(out[i].gyro_b.z() == Approx(f(out[i].t)).margin(1e-12));
    CHECK(out[i].accel_b.x() == Approx(f(out[i].t)).margin(1e-12));
    CHECK(out[i].accel_b.z() == 9.81);
  }
  // The odometer stream is bridged the same way.
  std::vector<io::OdometerSample> odo;
  for (const auto& s : v) odo.push_back({s.t, f(s.t)});
  const auto odo_out = io::bridgeOdometerGaps(odo, io::GapBridgeOptions());
  REQUIRE(odo_out.size() == 41);
  for (const auto& s : odo_out) CHECK(s.speed == Approx(f(s.t)).margin(1e-12));
}

TEST_CASE("the gap bridge follows a yaw-rate bump inside a gap that the trapezoid cuts straight", "[io]") {
  // A turn: the yaw rate rises from 0.2 to 0.6 rad/s and back over [0.5, 3.5] s, peaking in the
  // middle of a 1.6 s gap [1.2, 2.8] s (the shape of KITTI 0027's frames 2115-2129).
  auto f = [](double t) {
    if (t < 0.5 || t > 3.5) return 0.2;
    return 0.2 + 0.2 * (1.0 - std::cos(2.0 * M_PI * (t - 0.5) / 3.0));
  };
  const auto v = imuWithGap(f, 1.2, 2.8);
  const auto out = io::bridgeImuGaps(v, io::GapBridgeOptions());
  // The exact integral over the gap, against one trapezoid step and the bridged samples.
  double exact = 0.0;
  const int n = 16000;
  for (int i = 0; i < n; ++i) exact += f(1.2 + 1.6 * (i + 0.5) / n) * 1.6 / n;
  const double trapezoid = 0.5 * (f(1.2) + f(2.8)) * 1.6;
  const double bridged = trapezoidZ(out, 1.2, 2.8);
  INFO("exact " << exact << " rad, one trapezoid " << trapezoid << ", bridged " << bridged);
  // The trapezoid misses the bump's top: 0.223 of 0.830 rad. The Hermite's end slopes are
  // one-sided differences (the slope half a step before each end, not at it) and a cubic is not
  // a cosine, so it is not exact: it leaves 0.050 rad. The bound asks for a 4 x smaller error.
  CHECK(std::abs(trapezoid - exact) > 0.2);
  CHECK(std::abs(bridged - exact) < 0.25 * std::abs(trapezoid - exact));
  // The accelerometer channels stay on the straight line by default; opted in, they bend too.
  for (const auto& s : out)
    if (s.t > 1.2 + 1e-9 && s.t < 2.8 - 1e-9)
      CHECK(s.accel_b.x() == Approx(f(1.2) + (s.t - 1.2) / 1.6 * (f(2.8) - f(1.2))).margin(1e-12));
  io::GapBridgeOptions all;
  all.hermite_accel = true;
  const auto out_all = io::bridgeImuGaps(v, all);
  REQUIRE(out_all.size() == out.size());
  for (std::size_t i = 0; i < out.size(); ++i) CHECK(out_all[i].accel_b.x() == Approx(out[i].gyro_b.z()).margin(1e-12));
}

TEST_CASE("the gap bridge uses the secant where a gap has one measured sample on a side", "[io]") {
  // Two samples, 1 s apart: no neighbour on either side, the bridge is the straight line.
  std::vector<io::OdometerSample> odo{{0.0, 1.0}, {1.0, 3.0}};
  const auto out = io::bridgeOdometerGaps(odo, io::GapBridgeOptions());
  REQUIRE(out.size() == 11);
  for (const auto& s : out) CHECK(s.speed == Approx(1.0 + 2.0 * s.t).margin(1e-12));
}

TEST_CASE("the gap bridge refuses unordered stamps and bad options, naming them", "[io]") {
  std::vector<io::OdometerSample> odo{{0.0, 1.0}, {0.5, 1.0}, {0.5, 1.0}};
  try {
    io::bridgeOdometerGaps(odo, io::GapBridgeOptions());
    FAIL("repeated stamps were accepted");
  } catch (const std::invalid_argument& e) {
    CHECK_THAT(e.what(), Catch::Contains("sample 2"));
  }
  io::GapBridgeOptions bad;
  bad.step_s = 0.0;
  CHECK_THROWS_AS(io::bridgeOdometerGaps({{0.0, 1.0}}, bad), std::invalid_argument);
  bad = io::GapBridgeOptions();
  bad.max_step_s = 0.05;  // below step_s
  CHECK_THROWS_AS(io::bridgeOdometerGaps({{0.0, 1.0}}, bad), std::invalid_argument);
  bad = io::GapBridgeOptions();
  bad.slope_samples = 1;
  CHECK_THROWS_WITH(io::bridgeOdometerGaps({{0.0, 1.0}}, bad), Catch::Contains("slope_samples"));
}
