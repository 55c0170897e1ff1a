// `raillomer check-registration --config FILE --sim SCENARIO [--duration S] [--band S]
//  [--no-point-noise] [--no-suspension]`: the OLIS LiDAR front end against the simulator's ground
// truth, apart from the estimator (pipeline/registration_check.h). Prints one row per time band.
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include "commands.h"
#include "raillomer/io/text_format.h"
#include "raillomer/pipeline/olis_config.h"
#include "raillomer/pipeline/registration_check.h"
#include "raillomer/sim/scenario.h"

namespace {

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: raillomer check-registration --config FILE --sim SCENARIO [--duration S] [--band S]\n"
               "                                    [--no-point-noise] [--no-suspension]\n"
               "  Registers every LiDAR frame of a simulated scenario from its true pose against a local\n"
               "  map built at the true poses (true-motion deskew; the configuration's features, map,\n"
               "  keyframe spacing and registration), and prints per time band: the success rate, the\n"
               "  features and matches at the truth, the error against the truth, the RMS tilt error the\n"
               "  registration's information predicts, and the signed mean roll/pitch/height error.\n"
               "  --config FILE     OLIS configuration (config/olis.yaml); rail.rail_points must be off\n"
               "  --sim SCENARIO    preset name (%s/scenarios/<name>.yaml) or a scenario YAML path\n"
               "  --duration S      only the first S seconds (default: the whole scenario)\n"
               "  --band S          report band length in seconds (default 30)\n"
               "  --no-point-noise  LiDAR range and angular noise set to 0 (what the sampling alone does)\n"
               "  --no-suspension   car-body bounce, sway, roll and pitch set to 0\n"
               "Exit status: 0 done, 1 configuration or runtime error, 2 usage error.\n",
               raillomer::sim::defaultConfigDir().c_str());
}

int runCheckRegistration(int argc, char** argv) {
  std::string config_path, sim_name;
  raillomer::pipeline::RegistrationCheckOptions options;
  bool point_noise = true, suspension = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--no-point-noise") {
      point_noise = false;
    } else if (a == "--no-suspension") {
      suspension = false;
    } else if (a == "--config" || a == "--sim" || a == "--duration" || a == "--band") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "check-registration: %s needs a value\n", a.c_str());
        usage(stderr);
        return 2;
      }
      const char* v = argv[++i];
      if (a == "--config") config_path = v;
      if (a == "--sim") sim_name = v;
      if (a == "--duration" || a == "--band") {
        const auto x = raillomer::io::parseDouble(v);
        if (!x || !std::isfinite(*x) || *x <= 0.0) {
          std::fprintf(stderr, "check-registration: %s '%s' is not a number > 0 (seconds)\n", a.c_str(), v);
          return 2;
        }
        (a == "--duration" ? options.duration_s : options.band_s) = *x;
      }
    } else {
      std::fprintf(stderr, "check-registration: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (config_path.empty() || sim_name.empty()) {
    std::fprintf(stderr, "check-registration: need --config and --sim\n");
    usage(stderr);
    return 2;
  }
  try {
    const raillomer::pipeline::OlisConfig config = raillomer::pipeline::loadOlisConfig(config_path);
    raillomer::sim::Scenario scenario = raillomer::sim::loadScenario(
        raillomer::sim::resolveScenarioPath(sim_name, raillomer::sim::defaultConfigDir()));
    if (!point_noise) {
      scenario.rig.lidar.range_noise_m = 0.0;
      scenario.rig.lidar.angular_noise_deg = 0.0;
    }
    if (!suspension) scenario.suspension.bounce_m = scenario.suspension.sway_m = scenario.suspension.roll_rad =
        scenario.suspension.pitch_rad = 0.0;
    std::printf("%s", raillomer::pipeline::formatRegistrationCheck(
                          raillomer::pipeline::checkRegistrationAtTruth(scenario, config, options))
                          .c_str());
    return 0;
  } catch (const std::exception& e) {
    // Configuration, scenario and data errors name their file, line and key in what().
    std::fprintf(stderr, "check-registration: %s\n", e.what());
    return 1;
  }
}

const raillomer::cli::CommandRegistration kRegistration(
    {"check-registration", "the LiDAR front end against the simulator's truth: registration error per band",
     &runCheckRegistration});

}  // namespace
