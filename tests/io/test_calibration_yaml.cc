// calibration.yaml: strict reading with file, line and key in every error; no silent defaults.

#include "io_test_util.h"
#include "raillomer/io/calibration_yaml.h"
#include "raillomer/io/errors.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

// Writes a valid calibration, applies `edit` to its lines, reads it back, and returns the error.
template <typename Edit>
io::DataError errorAfterEdit(const test::ScratchDir& dir, Edit edit) {
  std::mt19937_64 rng(3);
  const std::string path = dir.file("calibration.yaml");
  io::writeCalibrationYaml(path, test::randomCalibration(rng));
  auto lines = test::readLines(path);
  edit(lines);
  test::writeLines(path, lines);
  try {
    io::readCalibrationYaml(path);
  } catch (const io::DataError& e) {
    return e;
  }
  FAIL("the edited calibration was accepted");
  return io::DataError("", 0, "");
}

// Index of the first line containing text (aborts the test when absent).
std::size_t find(const std::vector<std::string>& lines, const std::string& text) {
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (lines[i].find(text) != std::string::npos) return i;
  FAIL("line '" << text << "' not found");
  return 0;
}

bool contains(const io::DataError& e, const std::string& s) { return std::string(e.what()).find(s) != std::string::npos; }

}  // namespace

TEST_CASE("calibration yaml round trip keeps every field", "[io]") {
  test::ScratchDir dir("calib_roundtrip");
  std::mt19937_64 rng(17);
  const io::Calibration c = test::randomCalibration(rng);
  io::writeCalibrationYaml(dir.file("c.yaml"), c);
  const io::Calibration r = io::readCalibrationYaml(dir.file("c.yaml"));
  CHECK(r.rig_name == c.rig_name);
  CHECK(r.gravity == c.gravity);
  CHECK(r.imu.accel_bias_random_walk == c.imu.accel_bias_random_walk);
  CHECK(r.gnss_latency_s == c.gnss_latency_s);
  CHECK(r.p_b_ant == c.p_b_ant);
  CHECK(r.origin_height_m == c.origin_height_m);
  CHECK(r.lidar_slot_rate_hz == c.lidar_slot_rate_hz);
  // Rotation through a 17-digit quaternion: entries agree to about 1e-16; 1e-15 is the bound.
  CHECK((r.T_b_c.matrix() - c.T_b_c.matrix()).cwiseAbs().maxCoeff() <= 1e-15);
}

TEST_CASE("the LiDAR slot rate is optional in calibration.yaml and checked when present", "[io]") {
  test::ScratchDir dir("calib_slot_rate");
  std::mt19937_64 rng(18);
  io::Calibration c = test::randomCalibration(rng);
  c.lidar_slot_rate_hz = 0.0;  // not stated: no key written, 0 read back
  io::writeCalibrationYaml(dir.file("c.yaml"), c);
  for (const auto& line : test::readLines(dir.file("c.yaml"))) REQUIRE(line.find("slot_rate_hz") == std::string::npos);
  CHECK(io::readCalibrationYaml(dir.file("c.yaml")).lidar_slot_rate_hz == 0.0);
  c.lidar_slot_rate_hz = -1.0;
  CHECK_THROWS_AS(io::writeCalibrationYaml(dir.file("c.yaml"), c), io::DataError);
  std::size_t line = 0;
  const auto e = errorAfterEdit(dir, [&](auto& lines) {
    line = find(lines, "slot_rate_hz");
    lines[line] = "  slot_rate_hz: 0";
  });
  CHECK(e.line() == static_cast<long>(line) + 1);
  CHECK(contains(e, "lidar.slot_rate_hz"));
}

TEST_CASE("an unknown calibration key is named with its line", "[io]") {
  test::ScratchDir dir("calib_unknown");
  std::size_t line = 0;
  const auto e = errorAfterEdit(dir, [&](auto& lines) {
    line = find(lines, "speed_noise_m_s");
    lines.insert(lines.begin() + static_cast<long>(line) + 1, "  speed_noise_km_h: 3");
  });
  CHECK(e.line() == static_cast<long>(line) + 2);
  CHECK(contains(e, "unknown key 'odometer.speed_noise_km_h'"));
}

TEST_CASE("a repeated calibration key is named with its line", "[io]") {
  test::ScratchDir dir("calib_duplicate");
  std::size_t line = 0;
  const auto e = errorAfterEdit(dir, [&](auto& lines) {
    line = find(lines, "gravity_m_s2");
    lines.insert(lines.begin() + static_cast<long>(line) + 1, "gravity_m_s2: 9.81");
  });
  CHECK(e.line() == static_cast<long>(line) + 2);
  CHECK(contains(e, "duplicate key 'gravity_m_s2'"));
}

TEST_CASE("a missing calibration key is named", "[io]") {
  test::ScratchDir dir("calib_missing");
  const auto e = errorAfterEdit(dir, [&](auto& lines) { lines.erase(lines.begin() + static_cast<long>(find(lines, "latency_s"))); });
  CHECK(contains(e, "missing key 'gnss.latency_s'"));
  CHECK(e.file() == dir.file("calibration.yaml"));
}

TEST_CASE("a wrongly typed calibration value is named with its line and key", "[io]") {
  test::ScratchDir dir("calib_type");
  std::size_t line = 0;
  auto e = errorAfterEdit(dir, [&](auto& lines) {
    line = find(lines, "accel_noise_density");
    lines[line] = "  accel_noise_density_m_s2_sqrt_hz: fast";
  });
  CHECK(e.line() == static_cast<long>(line) + 1);
  CHECK(contains(e, "imu.accel_noise_density_m_s2_sqrt_hz"));
  CHECK(contains(e, "not a number"));
  e = errorAfterEdit(dir, [&](auto& lines) {
    line = find(lines, "p_b_ant_m");
    lines[line] = "  p_b_ant_m: [1, 2]";
  });
  CHECK(e.line() == static_cast<long>(line) + 1);
  CHECK(contains(e, "list of 3 numbers"));
}

TEST_CASE("out-of-range calibration values are named with their line and the valid range", "[io]") {
  test::ScratchDir dir("calib_range");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"gravity_m_s2", "gravity_m_s2: 98.1"},
      {"gyro_noise_density", "  gyro_noise_density_rad_s_sqrt_hz: -1e-4"},
      {"lat_deg", "  lat_deg: 95"},
      {"  rate_hz: ", "  rate_hz: 0"},
  };
  for (const auto& [key, replacement] : cases) {
    std::size_t line = 0;
    const auto e = errorAfterEdit(dir, [&, &key = key, &replacement = replacement](auto& lines) {
      line = find(lines, key);
      lines[line] = replacement;
    });
    INFO(e.what());
    CHECK(e.line() == static_cast<long>(line) + 1);
    CHECK(contains(e, "out of range; expected"));
  }
  std::size_t line = 0;
  const auto e = errorAfterEdit(dir, [&](auto& lines) {
    line = find(lines, "quaternion_xyzw");
    lines[line] = "    quaternion_xyzw: [0, 0, 0, 2]";
  });
  CHECK(e.line() == static_cast<long>(line) + 1);
  CHECK(contains(e, "unit quaternion"));
}

TEST_CASE("a YAML syntax error and a missing calibration file are reported with the file", "[io]") {
  test::ScratchDir dir("calib_syntax");
  const auto e = errorAfterEdit(dir, [&](auto& lines) { lines[find(lines, "imu:")] = "imu: [unclosed"; });
  CHECK(contains(e, "YAML syntax error"));
  CHECK(e.line() > 0);
  CHECK_THROWS_WITH(io::readCalibrationYaml(dir.file("absent.yaml")),
                    Catch::Contains(dir.file("absent.yaml")) && Catch::Contains("missing"));
}
