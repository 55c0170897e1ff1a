// Scenario and rig YAML errors name the file, the line and the key path, and say what was
// expected; every preset loads.

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "raillomer/sim/scenario.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {
namespace fs = std::filesystem;

std::string readText(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A scratch folder for the edited files, removed at the end of the test case.
struct ScratchDir {
  fs::path path;
  explicit ScratchDir(const std::string& name)
      : path(fs::temp_directory_path() / ("raillomer_sim_yaml_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() { fs::remove_all(path); }
};

// The reference scenario with its rig path made absolute, one substitution applied, written to
// dir/name.yaml. Returns the file path; *line gets the 1-based line of `marker` in the result.
std::string writeVariant(const ScratchDir& dir, const std::string& name, const std::string& from,
                         const std::string& to, const std::string& marker, int* line) {
  std::string text = readText(test::presetPath("sim-test-straight"));
  const std::string rig = fs::absolute(fs::path(defaultConfigDir()) / "rigs" / "sim-hq-longitudinal.yaml").string();
  text.replace(text.find("../rigs/sim-hq-longitudinal.yaml"), std::string("../rigs/sim-hq-longitudinal.yaml").size(), rig);
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  const std::size_t m = text.find(marker);
  REQUIRE(m != std::string::npos);
  *line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(m), '\n'));
  const std::string file = (dir.path / (name + ".yaml")).string();
  std::ofstream(file) << text;
  return file;
}

std::string loadError(const std::string& file) {
  try {
    loadScenario(file);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

void checkError(const std::string& message, const std::string& file, int line, const std::string& key,
                const std::string& expected) {
  INFO("message: " << message);
  CHECK(message.find(file + ":" + std::to_string(line) + ":") != std::string::npos);
  CHECK(message.find("'" + key + "'") != std::string::npos);
  CHECK(message.find(expected) != std::string::npos);
}

TEST_CASE("every scenario preset loads", "[sim]") {
  for (const auto& entry : fs::directory_iterator(fs::path(defaultConfigDir()) / "scenarios")) {
    INFO(entry.path());
    const Scenario sc = loadScenario(entry.path().string());
    CHECK(sc.name == entry.path().stem().string());
  }
}

TEST_CASE("bad scenario YAML stops with file and line and key and what was expected", "[sim]") {
  const ScratchDir dir("scenario");
  int line = 0;
  SECTION("unknown key") {
    const std::string f = writeVariant(dir, "unknown", "  gauge_m: 1.435\n", "  gauge_m: 1.435\n  colour: red\n",
                                       "  colour: red", &line);
    checkError(loadError(f), f, line, "line.colour", "unknown key");
  }
  SECTION("missing key") {
    const std::string f = writeVariant(dir, "missing", "  gauge_m: 1.435\n", "", "  start: {east_m", &line);
    // A missing key is reported at its map (whose first key is on the marker line).
    checkError(loadError(f), f, line, "line.gauge_m", "missing");
  }
  SECTION("wrong type") {
    const std::string f = writeVariant(dir, "type", "gauge_m: 1.435", "gauge_m: wide", "gauge_m: wide", &line);
    checkError(loadError(f), f, line, "line.gauge_m", "expected a number");
  }
  SECTION("curve radius below 150 m") {
    const std::string f = writeVariant(dir, "radius", "    - straight: {length_m: 1000}\n",
                                       "    - straight: {length_m: 1000}\n    - curve: {radius_m: 90, direction: left, "
                                       "length_m: 50, cant_mm: 50, transition_in_m: 10, transition_out_m: 10}\n",
                                       "    - curve: {radius_m: 90", &line);
    checkError(loadError(f), f, line, "line.horizontal[1].curve.radius_m", "[150,");
  }
  SECTION("cant above 200 mm") {
    const std::string f = writeVariant(dir, "cant", "    - straight: {length_m: 1000}\n",
                                       "    - straight: {length_m: 1000}\n    - curve: {radius_m: 900, direction: left, "
                                       "length_m: 50, cant_mm: 250, transition_in_m: 10, transition_out_m: 10}\n",
                                       "    - curve: {radius_m: 900", &line);
    checkError(loadError(f), f, line, "line.horizontal[1].curve.cant_mm", "[0, 200]");
  }
  SECTION("grade above 40 per mille") {
    const std::string f = writeVariant(dir, "grade", "grade_permille: 4.0,", "grade_permille: 45,",
                                       "grade_permille: 45", &line);
    checkError(loadError(f), f, line, "line.vertical.changes[0].grade_permille", "[-40, 40]");
  }
  SECTION("negative rate") {
    const std::string f = writeVariant(dir, "rate", "rate_mps2: 1.0}", "rate_mps2: -1.0}", "rate_mps2: -1.0", &line);
    checkError(loadError(f), f, line, "run.phases[1].change_speed.rate_mps2", "m/s^2");
  }
  SECTION("unknown phase type") {
    const std::string f = writeVariant(dir, "phase", "- dwell: {duration_s: 2}", "- wait: {duration_s: 2}",
                                       "- wait:", &line);
    checkError(loadError(f), f, line, "run.phases[0].wait", "change_speed | cruise | dwell | stop_at");
  }
  SECTION("a stop closer than the braking distance") {
    const std::string f = writeVariant(dir, "stop", "{name: Halt, at_m: 128}", "{name: Halt, at_m: 60}",
                                       "- stop_at:", &line);
    checkError(loadError(f), f, line, "run.phases[2]", "brake");
  }
  SECTION("YAML syntax error") {
    const std::string f = writeVariant(dir, "syntax", "seed: 11", "seed: [11", "seed: [11", &line);
    const std::string message = loadError(f);
    INFO(message);
    CHECK(message.find(f + ":") != std::string::npos);
    CHECK(message.find("YAML syntax error") != std::string::npos);
  }
}

TEST_CASE("bad rig YAML names the rig file and line and key", "[sim]") {
  const ScratchDir dir("rig");
  std::string text = readText((fs::path(defaultConfigDir()) / "rigs" / "sim-hq-longitudinal.yaml").string());
  const std::string from = "  rate_hz: 100 ";
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), "  rate_hz: -5 ");
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
  const std::string rig = (dir.path / "rig.yaml").string();
  std::ofstream(rig) << text;
  std::string message;
  try {
    loadRig(rig);
  } catch (const ConfigError& e) {
    message = e.what();
  }
  checkError(message, rig, line, "odometer.rate_hz", "Hz");
}

// Loads the rig file with one substitution applied; returns the error message ("" when it loads).
std::string rigVariantError(const ScratchDir& dir, const std::string& from, const std::string& to, int* line,
                            std::string* file) {
  std::string text = readText((fs::path(defaultConfigDir()) / "rigs" / "sim-hq-longitudinal.yaml").string());
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  *line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
  *file = (dir.path / "rig.yaml").string();
  std::ofstream(*file) << text;
  try {
    loadRig(*file);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST_CASE("the rig's lidar and camera sections are strict and name the key", "[sim]") {
  const ScratchDir dir("rig_sensors");
  int line = 0;
  std::string file;
  // A LiDAR rate that does not divide the 400 Hz IMU rate: frames must start on IMU ticks.
  std::string m = rigVariantError(dir, "  rate_hz: 10                    # frames", "  rate_hz: 7  # frames", &line, &file);
  checkError(m, file, line, "lidar.rate_hz", "divides the IMU rate");
  m = rigVariantError(dir, "  range_noise_m: 0.02", "  range_noise_m: -0.02", &line, &file);
  checkError(m, file, line, "lidar.range_noise_m", "metres");
  m = rigVariantError(dir, "  distortion_k1_k2_p1_p2: [-0.10, 0.02, 0.0, 0.0]", "  distortion_k1_k2_p1_p2: [-0.10, 0.02]",
                      &line, &file);
  checkError(m, file, line, "camera.distortion_k1_k2_p1_p2", "4 radial-tangential coefficients");
  m = rigVariantError(dir, "  width_px: 640", "  width_px: 640\n  height: 3", &line, &file);
  CHECK(m.find("camera.height") != std::string::npos);  // unknown key (the real one is height_px)
  // The parsed values arrive in the model configs.
  const RigConfig rig = loadRig((fs::path(defaultConfigDir()) / "rigs" / "sim-hq-longitudinal.yaml").string());
  CHECK(rig.lidar.points_per_second == 240000.0);
  CHECK(rig.lidar.fov_horizontal_deg == 81.7);
  CHECK(rig.camera.intrinsics.width == 640);
  CHECK(rig.camera.intrinsics.k1 == -0.10);
}

TEST_CASE("the scenario's scene section is strict and names the key", "[sim]") {
  const ScratchDir dir("scene");
  int line = 0;
  std::string f = writeVariant(dir, "class", "line_class: general", "line_class: metro", "line_class", &line);
  checkError(loadError(f), f, line, "scene.line_class", "high_speed");
  f = writeVariant(dir, "wire", "contact_wire_height_m: 5.8", "contact_wire_height_m: 9.0", "contact_wire", &line);
  checkError(loadError(f), f, line, "scene.contact_wire_height_m", "metres above top of rail");
  f = writeVariant(dir, "clutter", "min_offset_m: 6, max_offset_m: 60", "min_offset_m: 6, max_offset_m: 3",
                   "min_offset_m", &line);
  checkError(loadError(f), f, line, "scene.clutter.max_offset_m", ">= min_offset_m");
  const Scenario sc = test::loadPreset("sim-ch-tunnel");
  CHECK(sc.scene.line_class == SceneConfig::LineClass::kHighSpeed);
  CHECK(sc.scene.tunnel_clear_area_m2 == 90.0);
}

TEST_CASE("preset names resolve to the config folder and paths are kept", "[sim]") {
  const std::string p = resolveScenarioPath("sim-hq-long", "/cfg");
  CHECK(p == "/cfg/scenarios/sim-hq-long.yaml");
  CHECK(resolveScenarioPath("my/own.yaml", "/cfg") == "my/own.yaml");
  CHECK(fs::exists(test::presetPath("sim-hq-long")));
}

}  // namespace
}  // namespace raillomer::sim
