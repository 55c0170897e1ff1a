// The front-end check against ground truth (pipeline/registration_check.h) on sim-test-straight:
// the OLIS registration from the true pose against a map at the true poses.
#include <cmath>
#include <stdexcept>
#include <string>

#include "raillomer/pipeline/olis_config.h"
#include "raillomer/pipeline/registration_check.h"
#include "raillomer/sim/scenario.h"
#include "raillomer_catch.h"

namespace {

using raillomer::pipeline::checkRegistrationAtTruth;
using raillomer::pipeline::OlisConfig;
using raillomer::pipeline::RegistrationCheckOptions;

const std::string kConfigDir = RAILLOMER_SOURCE_CONFIG_DIR;

raillomer::sim::Scenario straight() {
  return raillomer::sim::loadScenario(
      raillomer::sim::resolveScenarioPath("sim-test-straight", raillomer::sim::defaultConfigDir()));
}

}  // namespace

TEST_CASE("registration at the true pose succeeds on every frame of the straight, is unbiased, and scatters as "
          "its information claims",
          "[pipeline][olis][registration_check]") {
  const OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  RegistrationCheckOptions options;
  options.band_s = 10.0;
  const auto report = checkRegistrationAtTruth(straight(), config, options);
  const auto& all = report.total;
  INFO(raillomer::pipeline::formatRegistrationCheck(report));
  // 30 s at 10 Hz; the map is ready after 5 keyframes (5 m of travel, ~5.2 s into the run).
  CHECK(report.lidar_frames == 299);
  REQUIRE(all.frames >= 200);
  // 370-450 plane features per frame on this line (masts, clutter, the track bed): a failed
  // registration from the truth would be a front-end defect.
  CHECK(all.succeeded == all.frames);
  // The error against the truth is the registration's own: 2 cm range noise over ~200 plane
  // matches. A deskew to the wrong end of the frame would cost the 0.1 s travel (up to 0.8 m),
  // a wrong extrinsic its lever arm: 5 cm is the configured plane sigma.
  CHECK(all.median_translation_error_m < 0.05);
  // The information's claim: if it is right, the median tilt error is 0.83 of the claimed RMS
  // (a 2-D Gaussian), times the ratio of the true residual scatter to the configured 5 cm plane
  // sigma (0.5-1 here). A factor of 2 either way means the information is mis-scaled (e.g. a
  // sigma used as a variance would be a factor 20 at 5 cm).
  REQUIRE(std::isfinite(all.median_predicted_tilt_sigma_deg));
  const double ratio = all.median_tilt_error_deg / all.median_predicted_tilt_sigma_deg;
  CHECK(ratio > 0.5);
  CHECK(ratio < 2.0);
  // Unbiased: the signed means are a small part of the scatter (a bias is what tilts or lifts a
  // map built from these registrations).
  CHECK(std::abs(all.mean_roll_error_deg) < 0.5 * all.median_tilt_error_deg);
  CHECK(std::abs(all.mean_pitch_error_deg) < 0.5 * all.median_tilt_error_deg);
  CHECK(std::abs(all.mean_vertical_error_m) < 0.5 * all.median_translation_error_m);
  // The same for the yaw and the lateral position (a pivot about a point ahead would show in both,
  // of opposite signs, as on sim-ch-long's open country: RESULTS, straight-track section).
  CHECK(std::abs(all.mean_yaw_error_deg) < 0.5 * all.median_yaw_error_deg);
  CHECK(std::abs(all.mean_lateral_error_m) < 0.5 * all.median_translation_error_m);
  // And along the track: a map that pulls the scan back towards the viewpoints it was built from
  // would show a negative mean (as in sim-ch-tunnel's tunnels: RESULTS, degeneracy section).
  CHECK(std::abs(all.mean_along_error_m) < 0.5 * all.median_translation_error_m);
  // The bands cover the run, in order, and add up to the total.
  REQUIRE(report.bands.size() == 3);
  int frames = 0;
  for (std::size_t i = 0; i < report.bands.size(); ++i) {
    CHECK(report.bands[i].t_begin_s == Approx(10.0 * static_cast<double>(i)));
    frames += report.bands[i].frames;
  }
  CHECK(frames == all.frames);
}

TEST_CASE("the registration check stops at the duration, and rejects bad options and the rail-head term",
          "[pipeline][olis][registration_check]") {
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  RegistrationCheckOptions options;
  options.duration_s = 8.0;
  const auto report = checkRegistrationAtTruth(straight(), config, options);
  CHECK(report.lidar_frames == 80);
  CHECK(report.total.t_end_s <= 8.0 + 1e-9);
  CHECK(report.total.frames > 0);

  RegistrationCheckOptions bad;
  bad.band_s = 0.0;
  CHECK_THROWS_AS(checkRegistrationAtTruth(straight(), config, bad), std::invalid_argument);
  bad = RegistrationCheckOptions();
  bad.duration_s = -1.0;
  CHECK_THROWS_AS(checkRegistrationAtTruth(straight(), config, bad), std::invalid_argument);
  bad = RegistrationCheckOptions();
  bad.min_map_keyframes = 0;
  CHECK_THROWS_AS(checkRegistrationAtTruth(straight(), config, bad), std::invalid_argument);

  config.rail.rail_points = raillomer::pipeline::OlisRailConfig::RailPoints::kVertical;
  CHECK_THROWS_WITH(checkRegistrationAtTruth(straight(), config, options),
                    Catch::Contains("olis.yaml") && Catch::Contains("rail.rail_points"));
}
