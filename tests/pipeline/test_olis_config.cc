// The OLIS configuration reader is strict: the shipped files load (and the ablations differ in
// exactly their switch), and a missing key, an unknown key, a wrong type or an out-of-range value
// is a ConfigError naming the file, the line and the full key.
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "raillomer/graph/errors.h"
#include "raillomer/pipeline/olis_config.h"
#include "raillomer_catch.h"

namespace {

using raillomer::ConfigError;
using raillomer::pipeline::loadOlisConfig;
using raillomer::pipeline::OlisConfig;
using raillomer::pipeline::OlisLidarConfig;

const std::string kConfigDir = RAILLOMER_SOURCE_CONFIG_DIR;

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Writes text to a temporary file and returns its path.
std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = std::string(P_tmpdir) + "/raillomer_test_" + name + ".yaml";
  std::ofstream(path) << text;
  return path;
}

// 1-based line of the first occurrence of `needle` in text.
int lineOf(const std::string& text, const std::string& needle) {
  const size_t pos = text.find(needle);
  REQUIRE(pos != std::string::npos);
  int line = 1;
  for (size_t i = 0; i < pos; ++i) line += text[i] == '\n';
  return line;
}

// Replaces the first occurrence of `from` (must exist).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t pos = text.find(from);
  REQUIRE(pos != std::string::npos);
  return text.replace(pos, from.size(), to);
}

ConfigError loadError(const std::string& path) {
  try {
    loadOlisConfig(path);
  } catch (const ConfigError& e) {
    return e;
  }
  FAIL("no ConfigError for " << path);
  return ConfigError("", 0, "", "", "");
}

// Loads `base` with `from` replaced by the whole line `to` from a temporary file `name`: the
// error names that file, the line of `to` and the key. Returned for further checks.
ConfigError errorOfEdit(const std::string& base, const std::string& from, const std::string& to,
                        const std::string& name, const std::string& key) {
  const std::string text = replaced(base, from, to);
  const std::string path = writeTemp(name, text);
  const ConfigError e = loadError(path);
  CHECK(e.key() == key);
  CHECK(e.line() == lineOf(text, to));
  CHECK(e.file() == path);
  return e;
}

}  // namespace

TEST_CASE("shipped OLIS configurations load and the ablations differ only in their switch", "[pipeline][olis]") {
  const OlisConfig full = loadOlisConfig(kConfigDir + "/olis.yaml");
  const OlisConfig no_rail = loadOlisConfig(kConfigDir + "/olis_no_rail.yaml");
  const OlisConfig no_odom = loadOlisConfig(kConfigDir + "/olis_no_odom.yaml");
  CHECK(full.use_odometer);
  CHECK(full.use_rail_plane);
  CHECK(no_rail.use_odometer);
  CHECK_FALSE(no_rail.use_rail_plane);
  CHECK_FALSE(no_odom.use_odometer);
  CHECK(no_odom.use_rail_plane);
  CHECK(full.window_states == no_rail.window_states);
  CHECK(full.window_states == no_odom.window_states);
  CHECK(full.lidar.max_plane_factors == no_odom.lidar.max_plane_factors);
  // The rotation gate ships without re-acquisition, the same in all three.
  for (const OlisConfig* c : {&full, &no_rail, &no_odom}) {
    CHECK(c->lidar.max_correction_deg == 0.5);
    CHECK(c->lidar.reacquire_after_frames == 0);
    CHECK(c->lidar.rotationGateDeg(1000) == 0.5);
    CHECK(c->lidar.tilt_information_fraction == 1.0);
    CHECK(c->lidar.vertical_information_fraction == 0.0);
    // Outside tunnels: in every frame until its registration finds a corridor (pipeline/olis.cc),
    // judged by the along-track ratio, that is a tunnel's (pipeline/tunnel_detector.h).
    CHECK(c->lidar.vertical_information_when == OlisLidarConfig::VerticalWhen::kOutsideTunnels);
    CHECK(c->lidar.tunnel.window_m == 200.0);
    CHECK(c->lidar.tunnel.min_corridor_fraction == 0.5);
    CHECK(c->lidar.receding_min_speed_mps == 0.2);
    CHECK(c->lidar.verticalFractionApplies(Eigen::Vector3d(-0.3, 0.1, 0.0)));
    CHECK(c->lidar.verticalFractionApplies(Eigen::Vector3d(20.0, 0.0, 0.0)));
    CHECK(c->lidar.grazing_fallback_incidence_deg == 4.0);
    CHECK(c->lidar.along_track_corridor_ratio == 0.1);
    CHECK(c->lidar.features.thin_max_width_m == 0.5);
    // Keyframes 2 m apart, 1 m in a corridor.
    CHECK(c->keyframes.min_translation_m == 2.0);
    CHECK(c->keyframes.dense_min_translation_m == 1.0);
    CHECK(c->lidar.threads == 2);  // this machine's 2 cores
    // The straight-track heading constraint ships on, with the thresholds straight_track.h
    // derives.
    CHECK(c->straight_track.enabled);
    CHECK(c->straight_track.window_m == 100.0);
    CHECK(c->straight_track.max_span_rad == 0.002);
    CHECK(c->straight_track.short_window_m == 30.0);
    CHECK(c->straight_track.max_short_change_rad == 0.0015);
    CHECK(c->straight_track.min_speed_mps == 3.0);
    CHECK(c->straight_track.max_bias_change_radps == 1e-4);
    CHECK(c->straight_track.sigma_rad == 0.002);
    CHECK(c->straight_track.huber_scale == 3.0);
    // The cross-level factor on straights ships off (RESULTS, "The rail plane as a level
    // reference on straights").
    CHECK_FALSE(c->rail.level_on_straights);
    CHECK(c->rail.level_delay_states == 0);
    CHECK(c->rail.plane_baseline_states == 7);
    CHECK(c->rail.plane_along_curve);
  }
  CHECK(full.rail.track_mountings.count("sim-hq-longitudinal") == 1);
  CHECK(full.rail.track_mountings.count("sim-ch-lateral") == 1);
  // The files are identical apart from the name and the switch (so an ablation removes one thing).
  const std::string a = readText(kConfigDir + "/olis.yaml");
  const std::string b = readText(kConfigDir + "/olis_no_odom.yaml");
  CHECK(a.substr(a.find("window:")) == b.substr(b.find("window:")));
  const std::string c = readText(kConfigDir + "/olis_no_rail.yaml");
  CHECK(a.substr(a.find("window:")) == c.substr(c.find("window:")));
}

TEST_CASE("OLIS config errors name the file, the line and the key", "[pipeline][olis]") {
  const std::string base = readText(kConfigDir + "/olis.yaml");

  SECTION("missing key") {
    const std::string text = replaced(base, "    max_solve_time_s: 1.0", "");
    const std::string path = writeTemp("olis_missing", text);
    const ConfigError e = loadError(path);
    CHECK(e.file() == path);
    CHECK(e.key() == "window.solver.max_solve_time_s");
    CHECK(e.line() == lineOf(text, "    linear_solver:"));  // the line of the map that lacks it
    CHECK(std::string(e.what()).find("window.solver.max_solve_time_s") != std::string::npos);
  }
  SECTION("unknown (misspelt) key") {
    const std::string text = replaced(base, "  min_rotation_deg:", "  min_rotation_degs:");
    const std::string path = writeTemp("olis_unknown", text);
    const ConfigError e = loadError(path);
    // The required key is missing first, or the misspelt one is reported: both name the section.
    CHECK(e.key().rfind("keyframes.min_rotation_deg", 0) == 0);
    CHECK(e.file() == path);
  }
  SECTION("extra key") {
    const std::string text = replaced(base, "keyframes:\n", "keyframes:\n  min_interval_s: 0.5\n");
    const std::string path = writeTemp("olis_extra", text);
    const ConfigError e = loadError(path);
    CHECK(e.key() == "keyframes.min_interval_s");
    CHECK(e.line() == lineOf(text, "  min_interval_s: 0.5"));
  }
  SECTION("wrong type") {
    const ConfigError e =
        errorOfEdit(base, "use_odometer: true", "use_odometer: often", "olis_type", "use_odometer");
    CHECK(e.found() == "'often'");
  }
  SECTION("out of range") {
    errorOfEdit(base, "  states: 8", "  states: 1", "olis_range", "window.states");
  }
  SECTION("front-end section value") {
    errorOfEdit(base, "    plane_leaf_m: 0.6", "    plane_leaf_m: -0.6", "olis_leaf", "lidar.features.plane_leaf_m");
  }
  SECTION("a re-acquisition gate tighter than the gate it widens") {
    const ConfigError e = errorOfEdit(replaced(base, "  reacquire_after_frames: 0 ", "  reacquire_after_frames: 2 "),
                                      "  reacquire_correction_deg: 0.5 ", "  reacquire_correction_deg: 0.1",
                                      "olis_reacquire", "lidar.reacquire_correction_deg");
    CHECK(e.found() == "0.100000");
  }
  SECTION("a tilt information fraction outside (0, 1]") {
    errorOfEdit(base, "  tilt_information_fraction: 1.0 ", "  tilt_information_fraction: 0 ", "olis_tilt_zero",
                "lidar.tilt_information_fraction");
    errorOfEdit(base, "  tilt_information_fraction: 1.0 ", "  tilt_information_fraction: 1.5 ", "olis_tilt_big",
                "lidar.tilt_information_fraction");
  }
  SECTION("a vertical information fraction outside [0, 1], or with the tilt fraction; a bad when or speed") {
    const std::string key = "  vertical_information_fraction: 0 ";
    errorOfEdit(base, key, "  vertical_information_fraction: -0.1 ", "olis_vertical_negative",
                "lidar.vertical_information_fraction");
    errorOfEdit(base, key, "  vertical_information_fraction: 1.5 ", "olis_vertical_big",
                "lidar.vertical_information_fraction");
    const ConfigError e =
        errorOfEdit(replaced(base, "  tilt_information_fraction: 1.0 ", "  tilt_information_fraction: 0.5 "), key,
                    "  vertical_information_fraction: 0.5 ", "olis_vertical_and_tilt",
                    "lidar.vertical_information_fraction");
    CHECK(e.found() == "0.500000");
    errorOfEdit(base, "  vertical_information_when: outside_tunnels ", "  vertical_information_when: sometimes ",
                "olis_vertical_when", "lidar.vertical_information_when");
    errorOfEdit(base, "  receding_min_speed_mps: 0.2 ", "  receding_min_speed_mps: 0 ", "olis_receding_speed",
                "lidar.receding_min_speed_mps");
    // outside_corridors and outside_tunnels judge a corridor by lidar.along_track_corridor_ratio:
    // refused while it is 0.
    const std::string no_ratio = replaced(base, "  along_track_corridor_ratio: 0.1 ", "  along_track_corridor_ratio: 0 ");
    const ConfigError ot = loadError(writeTemp("olis_vertical_tunnels", no_ratio));
    CHECK(ot.key() == "lidar.vertical_information_when");
    CHECK(ot.line() == lineOf(no_ratio, "  vertical_information_when: outside_tunnels"));
    CHECK(ot.found() == "outside_tunnels");
    const std::string corridors_no_ratio =
        replaced(no_ratio, "  vertical_information_when: outside_tunnels ", "  vertical_information_when: outside_corridors ");
    const ConfigError oc = loadError(writeTemp("olis_vertical_corridors", corridors_no_ratio));
    CHECK(oc.key() == "lidar.vertical_information_when");
    CHECK(oc.found() == "outside_corridors");
  }
  SECTION("tunnel settings: missing, a window of 0, a fraction of 0 or above 1") {
    const std::string text = replaced(base, "    min_corridor_fraction: 0.5 ", "    min_corridor_fractoin: 0.5 ");
    const ConfigError unknown = loadError(writeTemp("olis_tunnel_unknown", text));
    CHECK(unknown.key() == "lidar.tunnel.min_corridor_fraction");  // the missing key is reported first
    errorOfEdit(base, "    window_m: 200 ", "    window_m: 0 ", "olis_tunnel_window", "lidar.tunnel.window_m");
    errorOfEdit(base, "    min_corridor_fraction: 0.5 ", "    min_corridor_fraction: 0 ", "olis_tunnel_fraction_zero",
                "lidar.tunnel.min_corridor_fraction");
    const ConfigError e = errorOfEdit(base, "    min_corridor_fraction: 0.5 ", "    min_corridor_fraction: 1.2 ",
                                      "olis_tunnel_fraction_big", "lidar.tunnel.min_corridor_fraction");
    CHECK(e.found() == "'1.2'");
  }
  SECTION("straight-track settings: missing, out of range, a short window longer than the window") {
    const std::string text = replaced(base, "  max_short_change_rad: 0.0015\n", "");
    const ConfigError missing = loadError(writeTemp("olis_straight_missing", text));
    CHECK(missing.key() == "straight_track.max_short_change_rad");
    CHECK(missing.line() == lineOf(text, "  enabled: true                  # each state"));
    errorOfEdit(base, "  sigma_rad: 0.002 ", "  sigma_rad: 0 ", "olis_straight_sigma", "straight_track.sigma_rad");
    errorOfEdit(base, "  window_m: 100 ", "  window_m: -100 ", "olis_straight_window", "straight_track.window_m");
    errorOfEdit(base, "  min_speed_mps: 3.0 ", "  min_speed_mps: -1 ", "olis_straight_speed",
                "straight_track.min_speed_mps");
    const ConfigError e = errorOfEdit(base, "  short_window_m: 30 ", "  short_window_m: 150 ", "olis_straight_short",
                                      "straight_track.short_window_m");
    CHECK(e.found() == "150.000000");
  }
  SECTION("the vertical fraction applies always, or while receding, and never at 1") {
    OlisLidarConfig l;
    l.vertical_information_fraction = 0.0;
    l.vertical_information_when = OlisLidarConfig::VerticalWhen::kAlways;
    CHECK(l.verticalFractionApplies(Eigen::Vector3d(5.0, 0.0, 0.0)));
    l.vertical_information_when = OlisLidarConfig::VerticalWhen::kReceding;
    CHECK_FALSE(l.verticalFractionApplies(Eigen::Vector3d(5.0, 0.0, 0.0)));
    CHECK(l.verticalFractionApplies(Eigen::Vector3d(-5.0, 0.0, 0.0)));
    // Outside corridors: in every frame until the registration finds a corridor (pipeline/olis.cc).
    l.vertical_information_when = OlisLidarConfig::VerticalWhen::kOutsideCorridors;
    CHECK(l.verticalFractionApplies(Eigen::Vector3d(5.0, 0.0, 0.0)));
    CHECK(l.verticalFractionApplies(Eigen::Vector3d(-5.0, 0.0, 0.0)));
    // Outside tunnels likewise (pipeline/olis.cc takes it back in a tunnel's corridor frames).
    l.vertical_information_when = OlisLidarConfig::VerticalWhen::kOutsideTunnels;
    CHECK(l.verticalFractionApplies(Eigen::Vector3d(5.0, 0.0, 0.0)));
    CHECK(l.verticalFractionApplies(Eigen::Vector3d(-5.0, 0.0, 0.0)));
    l.vertical_information_fraction = 1.0;
    CHECK_FALSE(l.verticalFractionApplies(Eigen::Vector3d(-5.0, 0.0, 0.0)));
  }
  SECTION("a grazing fallback at or above the incidence it relaxes, or negative") {
    const ConfigError e = errorOfEdit(base, "  grazing_fallback_incidence_deg: 4 ",
                                      "  grazing_fallback_incidence_deg: 8 ", "olis_fallback_high",
                                      "lidar.grazing_fallback_incidence_deg");
    CHECK(e.found() == "8.000000");
    errorOfEdit(base, "  grazing_fallback_incidence_deg: 4 ", "  grazing_fallback_incidence_deg: -1 ",
                "olis_fallback_negative", "lidar.grazing_fallback_incidence_deg");
  }
  SECTION("an along-track share outside [0, 1)") {
    const std::string key = "  along_track_corridor_ratio: 0.1 ";
    const ConfigError e = errorOfEdit(base, key, "  along_track_corridor_ratio: 1 ", "olis_along_one",
                                      "lidar.along_track_corridor_ratio");
    CHECK(e.found() == "1.000000");
    errorOfEdit(base, key, "  along_track_corridor_ratio: -0.1 ", "olis_along_negative",
                "lidar.along_track_corridor_ratio");
  }
  SECTION("LiDAR front-end threads outside [1, 16], or under their old key") {
    const std::string key = "  threads: 2 ";
    errorOfEdit(base, key, "  threads: 0 ", "olis_threads_zero", "lidar.threads");
    const ConfigError e = errorOfEdit(base, key, "  threads: 17 ", "olis_threads_many", "lidar.threads");
    CHECK(e.found() == "'17'");
    // The feature passes' own key went with their per-call threads: an obsolete key is refused.
    errorOfEdit(base, "    plane_leaf_m: 0.6", "    threads: 1\n    plane_leaf_m: 0.6", "olis_features_threads",
                "lidar.features.threads");
  }
  SECTION("LiDAR weight mode outside its choices") {
    errorOfEdit(base, "    mode: scalar", "    mode: adaptive", "olis_weight_mode", "lidar.consistency_weight.mode");
  }
  SECTION("LiDAR weight clamp below 1") {
    errorOfEdit(base, "    max_weight: 10.0", "    max_weight: 0.5",
                "olis_weight_clamp", "lidar.consistency_weight.max_weight");
  }
  SECTION("negative rest keyframe interval") {
    errorOfEdit(base, "  rest_interval_s: 0.0", "  rest_interval_s: -0.5",
                "olis_rest_interval", "keyframes.rest_interval_s");
    errorOfEdit(base, "  dense_min_translation_m: 1.0 ", "  dense_min_translation_m: -1.0 ",
                "olis_corridor_keyframes", "keyframes.dense_min_translation_m");
  }
  SECTION("unknown rail point mode") {
    errorOfEdit(base, "  rail_points: off", "  rail_points: edges", "olis_rail_points", "rail.rail_points");
  }
  SECTION("non-positive rail point leaf") {
    errorOfEdit(base, "  rail_point_leaf_m: 0.5", "  rail_point_leaf_m: 0",
                "olis_rail_point_leaf", "rail.rail_point_leaf_m");
  }
  SECTION("rail-plane baseline") {
    // The partner must still be in the window (window.states 8: at most 7 back), and 1 back at least.
    errorOfEdit(base, "  plane_baseline_states: 7 ", "  plane_baseline_states: 8 ", "olis_plane_baseline",
                "rail.plane_baseline_states");
    errorOfEdit(base, "  plane_baseline_states: 7 ", "  plane_baseline_states: 0 ", "olis_plane_baseline_zero",
                "rail.plane_baseline_states");
  }
  SECTION("rail plane along curves") {
    errorOfEdit(base, "  plane_along_curve: true ", "  plane_along_curve: yes please ", "olis_plane_along_curve",
                "rail.plane_along_curve");
  }
  SECTION("cross level on straights") {
    // The delay must leave the state in the window (window.states 8: at most 7).
    errorOfEdit(base, "  level_delay_states: 0 ", "  level_delay_states: 8 ", "olis_level_delay",
                "rail.level_delay_states");
    errorOfEdit(base, "  level_delay_states: 0 ", "  level_delay_states: -1 ", "olis_level_delay_neg",
                "rail.level_delay_states");
    // It needs the straight-track detector.
    std::string edited = base;
    edited.replace(edited.find("  level_on_straights: false"), 27, "  level_on_straights: true ");
    const std::string::size_type st = edited.find("straight_track:");
    edited.replace(edited.find("  enabled: true", st), 15, "  enabled: false");
    const std::string path = writeTemp("olis_level_no_straights", edited);
    const ConfigError e = loadError(path);
    CHECK(e.key() == "rail.level_on_straights");
    CHECK(e.line() > 0);
  }
  SECTION("missing file") {
    const ConfigError e = loadError("/nonexistent/olis.yaml");
    CHECK(e.file() == "/nonexistent/olis.yaml");
    CHECK(e.line() == 0);
  }
}

TEST_CASE("the LiDAR weight keys load into the configuration", "[pipeline][olis]") {
  using Mode = raillomer::pipeline::OlisLidarWeightConfig::Mode;
  const std::string base = readText(kConfigDir + "/olis.yaml");
  const OlisConfig shipped = loadOlisConfig(kConfigDir + "/olis.yaml");
  CHECK(shipped.lidar.consistency_weight.mode == Mode::kScalar);
  CHECK(shipped.lidar.consistency_weight.window_frames == 30);
  CHECK(shipped.lidar.consistency_weight.max_weight == 10.0);
  for (const auto& [name, mode] : {std::pair<std::string, Mode>{"off", Mode::kOff}, {"scalar", Mode::kScalar},
                                   {"per_axis", Mode::kPerAxis}}) {
    INFO("mode " << name);
    std::string text = replaced(base, "    mode: scalar", "    mode: " + name);
    text = replaced(text, "    window_frames: 30", "    window_frames: 7");
    const OlisConfig c = loadOlisConfig(writeTemp("olis_weight_" + name, text));
    CHECK(c.lidar.consistency_weight.mode == mode);
    CHECK(c.lidar.consistency_weight.window_frames == 7);
  }
}
