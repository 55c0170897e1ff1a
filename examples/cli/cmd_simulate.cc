// `raillomer simulate SCENARIO [--out DIR] [--preview DIR] [--summary] [--seed N] [--no-lidar] [--no-camera]`:
// runs the railway simulator (sim/) on a scenario (a preset name from config/scenarios or a YAML
// path) and writes a dataset folder through io::DatasetWriter (streamed: memory does not grow
// with the run), and/or preview plots (gnuplot PNGs, LiDAR views, camera frames).
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <variant>

#include "commands.h"
#include "raillomer/io/dataset_writer.h"
#include "raillomer/io/errors.h"
#include "raillomer/sim/preview.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/simulated_stream.h"

namespace {

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: raillomer simulate SCENARIO [--out DIR] [--preview DIR] [--summary] [--seed N]\n"
               "                                   [--no-lidar] [--no-camera]\n"
               "  SCENARIO       preset name (%s/scenarios/<name>.yaml) or a scenario YAML path\n"
               "  --out DIR      write the dataset folder (calibration.yaml, imu.csv, odometer.csv,\n"
               "                 gnss.csv, lidar.csv + lidar/*.pcd, images.csv + images/*.png,\n"
               "                 groundtruth.tum, groundtruth_states.csv; docs/DATASET.md)\n"
               "  --no-lidar     do not simulate the LiDAR (--out)\n"
               "  --no-camera    do not simulate the camera (--out)\n"
               "  --preview DIR  write PNG plots (track plan/profile, speed, sensor errors, a LiDAR frame\n"
               "                 top-down and side-on, camera frames by day, night and in a tunnel;\n"
               "                 needs gnuplot)\n"
               "  --seed N       override the scenario's seed\n"
               "  --summary      only print the run's duration and distance (no sensor data)\n"
               "At least one of --out, --preview and --summary is required.\n",
               raillomer::sim::defaultConfigDir().c_str());
}

int runSimulate(int argc, char** argv) {
  std::string scenario_arg, out_dir, preview_dir, seed_arg;
  bool summary_only = false;
  raillomer::sim::SensorSelection sensors = raillomer::sim::SensorSelection::all();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& target) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "simulate: %s needs a value\n", a.c_str());
        return false;
      }
      target = argv[++i];
      return true;
    };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--out") {
      if (!value(out_dir)) return 2;
    } else if (a == "--preview") {
      if (!value(preview_dir)) return 2;
    } else if (a == "--no-lidar") {
      sensors.lidar = false;
    } else if (a == "--no-camera") {
      sensors.camera = false;
    } else if (a == "--summary") {
      summary_only = true;
    } else if (a == "--seed") {
      if (!value(seed_arg)) return 2;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "simulate: unknown option '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    } else if (scenario_arg.empty()) {
      scenario_arg = a;
    } else {
      std::fprintf(stderr, "simulate: more than one scenario given ('%s', '%s')\n", scenario_arg.c_str(), a.c_str());
      return 2;
    }
  }
  if (scenario_arg.empty() || (out_dir.empty() && preview_dir.empty() && !summary_only)) {
    usage(stderr);
    return 2;
  }
  try {
    const std::string path = raillomer::sim::resolveScenarioPath(scenario_arg, raillomer::sim::defaultConfigDir());
    if (!std::filesystem::exists(path)) {
      std::fprintf(stderr, "simulate: no scenario '%s' (looked for %s; give a preset name or a YAML path)\n",
                   scenario_arg.c_str(), path.c_str());
      return 1;
    }
    raillomer::sim::Scenario scenario = raillomer::sim::loadScenario(path);
    if (!seed_arg.empty()) {
      char* end = nullptr;
      const unsigned long long seed = std::strtoull(seed_arg.c_str(), &end, 10);
      if (end == seed_arg.c_str() || *end != '\0') {
        std::fprintf(stderr, "simulate: --seed expects a non-negative integer, got '%s'\n", seed_arg.c_str());
        return 2;
      }
      scenario.seed = seed;
    }
    if (summary_only) {
      const raillomer::sim::SpeedProfile profile(scenario.run);
      const raillomer::sim::Track track(scenario.track, scenario.seed);
      std::printf("scenario %s: %.1f s, %.3f km (chainage %.1f .. %.1f m of a %.3f km line), %s\n",
                  scenario.name.c_str(), profile.duration(), profile.distance() / 1000.0, profile.startChainage(),
                  profile.endChainage(), track.length() / 1000.0, scenario.run.backward ? "backward" : "forward");
    }
    if (!out_dir.empty()) {
      raillomer::sim::SimulatedStream stream(scenario, sensors);
      raillomer::io::DatasetWriter writer(out_dir, stream.calibration());
      stream.setGroundTruthSink([&](const raillomer::io::GroundTruthState& g) { writer.writeGroundTruth(g); });
      // Messages per type, in SensorMessage's alternative order.
      std::size_t counts[std::variant_size_v<raillomer::io::SensorMessage>] = {};
      const double duration = stream.world().profile().duration();
      const bool heavy = sensors.lidar || sensors.camera;
      int next_percent = 10;
      while (auto m = stream.next()) {
        writer.write(*m);
        ++counts[m->index()];
        const double t = raillomer::io::messageTime(*m);
        if (heavy && duration > 0.0 && t >= 0.01 * next_percent * duration) {
          std::fprintf(stderr, "simulate %s: %3d %% (%.0f of %.0f s)\n", scenario.name.c_str(), next_percent, t,
                       duration);
          next_percent += 10;
        }
      }
      writer.close();
      const raillomer::sim::SpeedProfile& profile = stream.world().profile();
      std::printf("simulate %s: %.1f s, %.3f km, %s, imu %zu, odometer %zu, gnss %zu, lidar %zu, camera %zu -> %s\n",
                  scenario.name.c_str(), profile.duration(), profile.distance() / 1000.0,
                  scenario.run.backward ? "backward" : "forward", counts[0], counts[1], counts[2], counts[3],
                  counts[4], out_dir.c_str());
    }
    if (!preview_dir.empty()) {
      std::vector<std::string> files = raillomer::sim::writePreview(scenario, preview_dir);
      std::vector<std::string> notes;
      const std::vector<std::string> sensor_files = raillomer::sim::writeSensorPreview(scenario, preview_dir, &notes);
      files.insert(files.end(), sensor_files.begin(), sensor_files.end());
      for (const std::string& n : notes) std::printf("simulate %s: note: %s\n", scenario.name.c_str(), n.c_str());
      std::printf("simulate %s: preview %zu images -> %s\n", scenario.name.c_str(), files.size(),
                  preview_dir.c_str());
    }
  } catch (const raillomer::sim::ConfigError& e) {
    std::fprintf(stderr, "simulate: %s\n", e.what());
    return 1;
  } catch (const raillomer::io::DataError& e) {
    std::fprintf(stderr, "simulate: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "simulate: %s\n", e.what());
    return 1;
  }
  return 0;
}

const raillomer::cli::CommandRegistration kRegistration(
    {"simulate", "generate a simulated railway dataset (IMU, odometer, GNSS, LiDAR, camera, ground truth)",
     &runSimulate});

}  // namespace
