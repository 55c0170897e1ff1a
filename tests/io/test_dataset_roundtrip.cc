// Dataset folder round trip: what DatasetWriter writes, DatasetReader reads back identically
// (values bit-exact, times within 0.5 ns, the file resolution) and in global time order.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "io_test_util.h"
#include "raillomer/io/calibration_yaml.h"
#include "raillomer/io/dataset_reader.h"
#include "raillomer/io/text_format.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

// Sensor times are stored as integer ns = llround(t * 1e9) and read back as ns / 1e9: the
// rounding moves t by at most 0.5 ns, plus one rounding of t * 1e9 and one of ns / 1e9
// (relative 1.1e-16 each; at t < 2000 s that is < 1e-12 s). Hence 0.5e-9 + 1e-12 s.
constexpr double kTimeTolS = 0.5e-9 + 1e-12;

int sourceIndex(const io::SensorMessage& m) { return static_cast<int>(m.index()); }

}  // namespace

TEST_CASE("dataset round trip returns every message with identical values, times within 0.5 ns", "[io]") {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    std::mt19937_64 rng(seed);
    test::ScratchDir dir("roundtrip" + std::to_string(seed));
    const io::Calibration calib = test::randomCalibration(rng);
    const test::RandomDataset d = test::randomDataset(rng, 300, 80, 10, 60);
    test::writeDataset(dir.str(), calib, d);

    // Expected order: by integer ns, ties broken IMU < odometer < GNSS (documented).
    std::vector<io::SensorMessage> expected = d.messages;
    std::stable_sort(expected.begin(), expected.end(), [](const auto& a, const auto& b) {
      const auto ta = io::secondsToNs(io::messageTime(a)), tb = io::secondsToNs(io::messageTime(b));
      return ta != tb ? ta < tb : sourceIndex(a) < sourceIndex(b);
    });

    io::DatasetReader reader(dir.str());
    std::size_t i = 0;
    while (auto m = reader.next()) {
      REQUIRE(i < expected.size());
      const auto& e = expected[i];
      REQUIRE(m->index() == e.index());
      REQUIRE(std::fabs(io::messageTime(*m) - io::messageTime(e)) <= kTimeTolS);
      if (auto* imu = std::get_if<io::ImuSample>(&*m)) {
        CHECK(imu->gyro_b == std::get<io::ImuSample>(e).gyro_b);
        CHECK(imu->accel_b == std::get<io::ImuSample>(e).accel_b);
      } else if (auto* odo = std::get_if<io::OdometerSample>(&*m)) {
        CHECK(odo->speed == std::get<io::OdometerSample>(e).speed);
      } else {
        const auto& a = std::get<io::GnssFix>(*m);
        const auto& b = std::get<io::GnssFix>(e);
        CHECK(a.lat_deg == b.lat_deg);
        CHECK(a.lon_deg == b.lon_deg);
        CHECK(a.height_m == b.height_m);
        // The file holds the upper triangle (the writer refuses asymmetry above 1e-12
        // relative), so the expected matrix is the written one mirrored from its upper part.
        Eigen::Matrix3d upper = b.cov_enu.triangularView<Eigen::Upper>();
        upper.triangularView<Eigen::StrictlyLower>() = upper.transpose();
        CHECK(a.cov_enu == upper);
      }
      if (i > 0) CHECK(io::messageTime(*m) >= io::messageTime(expected[i - 1]) - kTimeTolS);
      ++i;
    }
    CHECK(i == expected.size());

    REQUIRE(reader.hasGroundTruth());
    auto gt = reader.groundTruth();
    std::size_t k = 0;
    while (auto s = gt->next()) {
      REQUIRE(k < d.states.size());
      const auto& e = d.states[k];
      CHECK(std::fabs(s->t - e.t) <= kTimeTolS);
      CHECK(s->p_w_b == e.p_w_b);
      CHECK(s->q_w_b.coeffs() == e.q_w_b.coeffs());
      CHECK(s->v_w == e.v_w);
      CHECK(s->accel_bias == e.accel_bias);
      CHECK(s->gyro_bias == e.gyro_bias);
      CHECK(s->odom_scale == e.odom_scale);
      ++k;
    }
    CHECK(k == d.states.size());

    // Calibration: scalars bit-exact; rotations go through a quaternion (about 1e-16 per entry,
    // so 1e-15 bounds the round trip of a rotation matrix).
    const io::Calibration& c = reader.calibration();
    CHECK(c.rig_name == calib.rig_name);
    CHECK(c.gravity == calib.gravity);
    CHECK(c.imu_rate_hz == calib.imu_rate_hz);
    CHECK(c.imu.gyro_noise_density == calib.imu.gyro_noise_density);
    CHECK(c.imu.accel_noise_density == calib.imu.accel_noise_density);
    CHECK(c.imu.gyro_bias_random_walk == calib.imu.gyro_bias_random_walk);
    CHECK(c.imu.accel_bias_random_walk == calib.imu.accel_bias_random_walk);
    CHECK(c.odom_rate_hz == calib.odom_rate_hz);
    CHECK(c.odom_speed_noise == calib.odom_speed_noise);
    CHECK(c.odom_scale_random_walk == calib.odom_scale_random_walk);
    CHECK(c.gnss_rate_hz == calib.gnss_rate_hz);
    CHECK(c.gnss_latency_s == calib.gnss_latency_s);
    CHECK(c.p_b_ant == calib.p_b_ant);
    CHECK(c.origin_lat_deg == calib.origin_lat_deg);
    CHECK(c.origin_lon_deg == calib.origin_lon_deg);
    CHECK(c.origin_height_m == calib.origin_height_m);
    constexpr double kRotTol = 1e-15;
    CHECK((c.T_b_o.matrix() - calib.T_b_o.matrix()).cwiseAbs().maxCoeff() <= kRotTol);
    CHECK((c.T_b_l.matrix() - calib.T_b_l.matrix()).cwiseAbs().maxCoeff() <= kRotTol);
    CHECK((c.T_b_c.matrix() - calib.T_b_c.matrix()).cwiseAbs().maxCoeff() <= kRotTol);
  }
}

TEST_CASE("times that are whole nanoseconds round-trip to the identical double", "[io]") {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::int64_t> ns(0, 4'000'000'000'000LL);  // up to ~67 min
  for (int i = 0; i < 10000; ++i) {
    const double t = io::nsToSeconds(ns(rng));  // the double the reader produces for this ns
    REQUIRE(io::nsToSeconds(io::secondsToNs(t)) == t);
    REQUIRE(io::parseSecondsToNs(io::formatSeconds9(t)) == io::secondsToNs(t));
  }
}

TEST_CASE("a sensor with a header-only file yields no messages and the others still stream", "[io]") {
  std::mt19937_64 rng(11);
  test::ScratchDir dir("headeronly");
  test::RandomDataset d = test::randomDataset(rng, 20, 0, 0, 0);
  test::writeDataset(dir.str(), test::randomCalibration(rng), d);
  io::DatasetReader reader(dir.str());
  int n = 0;
  while (auto m = reader.next()) {
    CHECK(std::holds_alternative<io::ImuSample>(*m));
    ++n;
  }
  CHECK(n == 20);
}

TEST_CASE("the writer refuses non-increasing times and non-finite values", "[io]") {
  test::ScratchDir dir("writerrefuses");
  io::DatasetWriter w(dir.str(), io::Calibration{});
  io::ImuSample s;
  s.t = 1.0;
  w.write(s);
  CHECK_THROWS_AS(w.write(s), std::invalid_argument);  // duplicate time
  s.t = 0.5;
  CHECK_THROWS_AS(w.write(s), std::invalid_argument);  // going back
  s.t = 2.0;
  s.accel_b.x() = std::nan("");
  CHECK_THROWS_AS(w.write(s), std::invalid_argument);
  io::OdometerSample o;
  o.t = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(w.write(o), std::invalid_argument);
  w.close();
  CHECK_THROWS_AS(w.write(io::OdometerSample{}), std::logic_error);
}
