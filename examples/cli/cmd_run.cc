// `raillomer run --config FILE (--data DIR | --sim SCENARIO) --out DIR`: runs the OLIS pipeline
// (pipeline/olis.h) over a dataset folder or a simulated scenario, streaming, and writes the
// trajectory (TUM), the voxelised map (binary PCD), the per-stage timing table and, when ground
// truth exists, the ATE table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "raillomer/eval/metrics.h"
#include "raillomer/graph/errors.h"
#include "raillomer/io/dataset_format.h"
#include "raillomer/io/dataset_reader.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"
#include "raillomer/io/tum.h"
#include "raillomer/pipeline/olis.h"
#include "raillomer/pipeline/olis_config.h"
#include "raillomer/pipeline/olis_initializer.h"
#include "raillomer/sim/config_error.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/simulated_stream.h"

namespace {

namespace fs = std::filesystem;
using raillomer::pipeline::Olis;
using raillomer::pipeline::OlisConfig;
using raillomer::pipeline::OlisFrameTiming;

// Ground truth kept at about this rate (Hz) for the ATE: the states are at LiDAR frame ends,
// which fall on the IMU ticks, and a 100 Hz grid of ticks includes every 10 Hz frame end; memory
// stays ~8 MB on a 25 km (1325 s) run instead of 34 MB at 400 Hz.
constexpr double kGroundTruthRateHz = 100.0;
constexpr double kRpeDeltaM = 10.0;  // segment length of the relative errors in ate.txt

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: raillomer run --config FILE (--data DIR | --sim SCENARIO) --out DIR [options]\n"
               "  --config FILE      OLIS configuration (config/olis.yaml; ablations olis_no_rail.yaml,\n"
               "                     olis_no_odom.yaml)\n"
               "  --data DIR         a dataset folder (docs/DATASET.md); ground truth from groundtruth.tum\n"
               "                     or groundtruth_states.csv when present\n"
               "  --sim SCENARIO     a simulated scenario: preset name (sim-test-straight, sim-hq-short, ...)\n"
               "                     or a scenario YAML path; ground truth from the simulator\n"
               "  --out DIR          output folder: trajectory.tum, trajectory_online.tum, states.csv\n"
               "                     (every state: pose, velocity, biases, odometer scale), map.pcd,\n"
               "                     timing.txt, summary.txt, scans.csv (per LiDAR frame: registration\n"
               "                     outcome, correspondences, correction, degeneracy eigenvalues,\n"
               "                     rails found); with ground truth also ate.txt,\n"
               "                     groundtruth.tum (100 Hz, the poses the ATE used) and, from the\n"
               "                     simulator or groundtruth_states.csv, groundtruth_states.csv (100 Hz)\n"
               "  --duration S       process only the first S seconds of data\n"
               "  --quiet            no progress lines\n"
               "Exit status: 0 done, 1 configuration, data or runtime error, 2 usage error.\n");
}

// The full states in the dataset's groundtruth_states.csv format (docs/DATASET.md), so an
// estimate and its ground truth are read by the same code.
void writeStatesCsv(const std::string& path, const std::vector<raillomer::io::GroundTruthState>& states) {
  std::ofstream out(path);
  if (!out) throw raillomer::io::DataError(path, 0, "cannot create the file");
  out << raillomer::io::dataset::kGroundTruthStatesHeader << '\n';
  for (const auto& s : states) {
    out << std::llround(s.t * 1e9);
    for (double v : {s.p_w_b.x(), s.p_w_b.y(), s.p_w_b.z(), s.q_w_b.x(), s.q_w_b.y(), s.q_w_b.z(), s.q_w_b.w(),
                     s.v_w.x(), s.v_w.y(), s.v_w.z(), s.accel_bias.x(), s.accel_bias.y(), s.accel_bias.z(),
                     s.gyro_bias.x(), s.gyro_bias.y(), s.gyro_bias.z(), s.odom_scale})
      out << ',' << raillomer::io::formatDouble(v);
    out << '\n';
  }
  if (!out) throw raillomer::io::DataError(path, 0, "write failed");
}

// One row per LiDAR frame after the first state: what the registration gave (OlisScanReport).
void writeScansCsv(const std::string& path, const std::vector<raillomer::pipeline::OlisScanReport>& scans) {
  std::ofstream out(path);
  if (!out) throw raillomer::io::DataError(path, 0, "cannot create the file");
  out << "#timestamp [ns],registration,edge_features,plane_features,matched_edges,matched_planes,"
         "planes_too_far,planes_grazing,correction_m,correction_deg,correction_x_b,correction_y_b,correction_z_b,sigma_x_b,sigma_y_b,sigma_z_b,nu_1,nu_2,nu_3,nu_4,nu_5,nu_6,degenerate_directions,rail_found,weight_x_b,weight_y_b,weight_z_b,matched_rails,grazing_fallback,on_straight,along_withheld,corridor,vertical_withheld,tunnel\n";
  for (const auto& r : scans) {
    out << std::llround(r.t * 1e9) << ',' << raillomer::pipeline::registrationName(r.registration) << ','
        << r.edge_features << ',' << r.plane_features << ',' << r.matched_edges << ',' << r.matched_planes << ','
        << r.planes_too_far << ',' << r.planes_grazing << ','
        << raillomer::io::formatDouble(r.correction_m) << ',' << raillomer::io::formatDouble(r.correction_deg);
    for (int i = 0; i < 3; ++i) out << ',' << raillomer::io::formatDouble(r.correction_b(i));
    for (int i = 0; i < 3; ++i) out << ',' << raillomer::io::formatDouble(r.sigma_b(i));
    for (int i = 0; i < 6; ++i) out << ',' << raillomer::io::formatDouble(r.relative_eigenvalues(i));
    out << ',' << r.degenerate_directions << ',' << (r.rail_found ? 1 : 0);
    for (int i = 0; i < 3; ++i) out << ',' << raillomer::io::formatDouble(r.lidar_weight_b(i));
    out << ',' << r.matched_rail_points << ',' << (r.grazing_fallback ? 1 : 0) << ',' << (r.on_straight ? 1 : 0) << ',' << (r.along_withheld ? 1 : 0)
        << ',' << (r.corridor ? 1 : 0) << ',' << (r.vertical_withheld ? 1 : 0) << ','
        << (r.tunnel ? 1 : 0) << '\n';
  }
  if (!out) throw raillomer::io::DataError(path, 0, "write failed");
}

struct StageStats {
  double mean = 0.0, median = 0.0, p95 = 0.0, max = 0.0;
};

StageStats stageStats(std::vector<double> v) {
  StageStats s;
  if (v.empty()) return s;
  double sum = 0.0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  std::sort(v.begin(), v.end());
  s.median = v[v.size() / 2];
  s.p95 = v[std::min(v.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(v.size())))];
  s.max = v.back();
  return s;
}

std::string timingTable(const std::vector<OlisFrameTiming>& timing) {
  struct Col {
    const char* name;
    double (*get)(const OlisFrameTiming&);
  };
  const Col cols[] = {
      {"preprocessing", [](const OlisFrameTiming& t) { return t.preprocessing_ms; }},
      {"features", [](const OlisFrameTiming& t) { return t.features_ms; }},
      {"matching", [](const OlisFrameTiming& t) { return t.matching_ms; }},
      {"rail plane", [](const OlisFrameTiming& t) { return t.rail_ms; }},
      {"optimization", [](const OlisFrameTiming& t) { return t.optimization_ms; }},
      {"marginalization", [](const OlisFrameTiming& t) { return t.marginalization_ms; }},
      {"total (wall)", [](const OlisFrameTiming& t) { return t.total_ms(); }},
  };
  std::ostringstream os;
  char line[160];
  // The total is the frame's wall time: stages may overlap (the rail extraction can run beside
  // the feature extraction, rail.extract_in_parallel), so it is not the sum of the rows.
  std::snprintf(line, sizeof line, "per-stage time per scan (ms, %zu scans)\n  %-16s %9s %9s %9s %9s\n",
                timing.size(), "stage", "mean", "median", "p95", "max");
  os << line;
  for (const Col& c : cols) {
    std::vector<double> v;
    v.reserve(timing.size());
    for (const auto& t : timing) v.push_back(c.get(t));
    const StageStats s = stageStats(v);
    std::snprintf(line, sizeof line, "  %-16s %9.3f %9.3f %9.3f %9.3f\n", c.name, s.mean, s.median, s.p95, s.max);
    os << line;
  }
  return os.str();
}

int runRun(int argc, char** argv) {
  std::string config_path, data_dir, sim_name, out_dir;
  double duration = 0.0;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) return nullptr;
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--config" || a == "--data" || a == "--sim" || a == "--out" || a == "--duration") {
      const char* v = value();
      if (!v) {
        std::fprintf(stderr, "run: %s needs a value\n", a.c_str());
        usage(stderr);
        return 2;
      }
      if (a == "--config") config_path = v;
      if (a == "--data") data_dir = v;
      if (a == "--sim") sim_name = v;
      if (a == "--out") out_dir = v;
      if (a == "--duration") {
        const auto x = raillomer::io::parseDouble(v);
        if (!x || !std::isfinite(*x) || *x <= 0.0) {
          std::fprintf(stderr, "run: --duration '%s' is not a number > 0 (seconds)\n", v);
          return 2;
        }
        duration = *x;
      }
    } else if (a == "--quiet") {
      quiet = true;
    } else {
      std::fprintf(stderr, "run: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (config_path.empty() || out_dir.empty() || (data_dir.empty() == sim_name.empty())) {
    std::fprintf(stderr, "run: need --config, --out and exactly one of --data / --sim\n");
    usage(stderr);
    return 2;
  }

  try {
    const OlisConfig config = raillomer::pipeline::loadOlisConfig(config_path);
    fs::create_directories(out_dir);

    // The stream, the rig and the ground truth.
    std::unique_ptr<raillomer::io::SensorStream> stream;
    raillomer::pipeline::OlisRig rig;
    std::vector<raillomer::io::StampedPose> groundtruth;
    std::vector<raillomer::io::GroundTruthState> groundtruth_states;
    std::string source;
    std::size_t gt_tick = 0, gt_every = 1;
    auto keepGroundTruth = [&](const raillomer::io::GroundTruthState& s) {
      if (gt_tick++ % gt_every != 0) return;
      groundtruth.push_back({s.t, s.p_w_b, s.q_w_b});
      groundtruth_states.push_back(s);
    };
    if (!sim_name.empty()) {
      const auto scenario = raillomer::sim::loadScenario(
          raillomer::sim::resolveScenarioPath(sim_name, raillomer::sim::defaultConfigDir()));
      raillomer::sim::SensorSelection sensors;
      sensors.lidar = true;  // the camera is not used by OLIS: not rendered
      auto sim = std::make_unique<raillomer::sim::SimulatedStream>(scenario, sensors);
      gt_every = static_cast<std::size_t>(std::max(1.0, std::round(scenario.rig.imu.rate_hz / kGroundTruthRateHz)));
      sim->setGroundTruthSink(keepGroundTruth);
      rig.calibration = sim->calibration();
      rig.T_track_l = scenario.rig.T_v_b * scenario.rig.T_b_l;
      source = "simulated scenario " + scenario.name + " (" + scenario.file + ")";
      stream = std::move(sim);
    } else {
      auto reader = std::make_unique<raillomer::io::DatasetReader>(data_dir);
      rig.calibration = reader->calibration();
      rig.T_track_l = raillomer::pipeline::trackMountingFor(config, rig.calibration.rig_name);
      const fs::path tum = fs::path(data_dir) / "groundtruth.tum";
      if (fs::exists(tum)) {
        groundtruth = raillomer::io::readTum(tum.string());
      } else if (reader->hasGroundTruth()) {
        gt_every = static_cast<std::size_t>(std::max(1.0, std::round(rig.calibration.imu_rate_hz / kGroundTruthRateHz)));
        auto gt = reader->groundTruth();
        while (auto s = gt->next()) keepGroundTruth(*s);
      }
      source = "dataset " + data_dir;
      stream = std::move(reader);
    }
    if (config.use_rail_plane && !rig.T_track_l) {
      std::fprintf(stderr,
                   "run: %s: the rig '%s' has no entry under rail.track_mountings (needed with use_rail_plane: "
                   "true); add its nominal LiDAR pose over the track\n",
                   config_path.c_str(), rig.calibration.rig_name.c_str());
      return 1;
    }

    Olis olis(config, rig);
    if (!quiet) olis.setProgressSink([](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
    const auto wall0 = std::chrono::steady_clock::now();
    double t_first = NAN, t_last = NAN;
    while (auto m = stream->next()) {
      const double t = raillomer::io::messageTime(*m);
      if (std::isnan(t_first)) t_first = t;
      if (duration > 0.0 && t > t_first + duration) break;
      t_last = t;
      olis.process(*m);
    }
    olis.finish();
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (!olis.initialized()) {
      std::fprintf(stderr, "run: %s: OLIS never initialized (no LiDAR frame with %.2f s of IMU%s data before it)\n",
                   source.c_str(), config.init.duration_s, config.use_odometer ? " and odometer" : "");
      return 1;
    }

    // Outputs.
    const auto traj = olis.trajectory();
    raillomer::io::writeTum((fs::path(out_dir) / "trajectory.tum").string(), traj);
    raillomer::io::writeTum((fs::path(out_dir) / "trajectory_online.tum").string(), olis.onlineTrajectory());
    {
      std::vector<raillomer::io::GroundTruthState> est;
      est.reserve(olis.states().size());
      for (const auto& e : olis.states()) {
        raillomer::io::GroundTruthState s;
        s.t = e.t;
        s.p_w_b = e.T_w_b.translation();
        s.q_w_b = Eigen::Quaterniond(e.T_w_b.rotation()).normalized();
        s.v_w = e.v_w;
        s.accel_bias = e.accel_bias;
        s.gyro_bias = e.gyro_bias;
        s.odom_scale = e.odom_scale;
        est.push_back(s);
      }
      writeStatesCsv((fs::path(out_dir) / "states.csv").string(), est);
    }
    const std::size_t map_points = olis.writeMap((fs::path(out_dir) / "map.pcd").string());
    const auto& st = olis.stats();
    writeScansCsv((fs::path(out_dir) / "scans.csv").string(), st.scans);
    const std::string table = timingTable(st.timing);

    std::ostringstream summary;
    summary << "raillomer run: " << config.name << " (" << config_path << ") on " << source << "\n";
    if (st.init) summary << "  " << st.init->summary() << "\n";
    char buf[1024];  // the longest line (registration counts) is ~370 characters
    std::snprintf(buf, sizeof buf,
                  "  data %.1f s in %.1f s wall (%.2fx real time); %zu LiDAR frames, %zu states, %zu keyframes, "
                  "%zu skipped before init\n",
                  t_last - t_first, wall_s, (t_last - t_first) / std::max(wall_s, 1e-9), st.lidar_frames, st.states,
                  st.keyframes, st.frames_before_init);
    summary << buf;
    const double n = static_cast<double>(std::max<std::size_t>(st.states, 1));
    std::snprintf(buf, sizeof buf,
                  "  points/frame %.0f in, %.0f kept (slot rate %.0f /s from the %s); features/frame %.0f edges, "
                  "%.0f planes; LiDAR factors/frame %.0f\n",
                  st.input_points / n, st.preprocessed_points / n, st.lidar_slot_rate_hz,
                  st.slot_rate_from_calibration ? "calibration" : "config", st.edge_features / n,
                  st.plane_features / n, st.lidar_factors / n);
    summary << buf;
    std::snprintf(buf, sizeof buf,
                  "  registration ok %zu (%zu by a widened gate), failed %zu, rejected by the gate %zu, retried at the grazing fallback %zu, vertical from the IMU/odometer %zu, along-track from the IMU/odometer %zu, corridor frames %zu (in tunnels %zu); degenerate frames %zu; rail plane found %zu/%zu (%.1f %%), "
                  "rail factors %zu, rail-head points (%s) /frame %.1f (%.1f factors); failed solves %zu; wheel slip %zu episodes, %zu frames\n",
                  st.registration_ok, st.registration_reacquired, st.registration_failed, st.registration_rejected, st.registration_grazing_fallback, st.vertical_withheld_frames, st.along_withheld_frames, st.corridor_frames, st.tunnel_frames, st.degenerate_frames, st.rail_found, st.states,
                  100.0 * st.rail_found / n, st.rail_factors, raillomer::pipeline::OlisRailConfig::railPointsName(config.rail.rail_points), st.rail_edge_points / n, st.rail_edge_factors / n,
                  st.failed_solves, st.slip_episodes, st.slip_frames);
    summary << buf;
    if (config.straight_track.enabled) {
      std::snprintf(buf, sizeof buf,
                    "  straight track: %zu straights, heading factors on %zu/%zu states (%.1f %%); ended by the span "
                    "test %zu, the short-change test %zu, the bias guard %zu; cross-level factors %zu\n",
                    st.straights, st.heading_factors, st.states, 100.0 * st.heading_factors / n,
                    st.straight_exits_span, st.straight_exits_short, st.straight_exits_bias, st.level_factors);
      summary << buf;
    }
    if (!olis.states().empty()) {
      const auto& last = olis.states().back();
      std::snprintf(buf, sizeof buf,
                    "  last state: odometer scale %.4f, accel bias [%.4f %.4f %.4f] m/s^2, gyro bias [%.2e %.2e %.2e] "
                    "rad/s\n",
                    last.odom_scale, last.accel_bias.x(), last.accel_bias.y(), last.accel_bias.z(), last.gyro_bias.x(),
                    last.gyro_bias.y(), last.gyro_bias.z());
      summary << buf;
    }
    std::snprintf(buf, sizeof buf, "  map: %zu points (voxel %.2f m) in %s\n", map_points, config.map.output_leaf_m,
                  (fs::path(out_dir) / "map.pcd").string().c_str());
    summary << buf;

    std::string ate_text;
    if (!groundtruth.empty()) raillomer::io::writeTum((fs::path(out_dir) / "groundtruth.tum").string(), groundtruth);
    if (!groundtruth_states.empty())
      writeStatesCsv((fs::path(out_dir) / raillomer::io::dataset::kGroundTruthStatesFile).string(), groundtruth_states);
    if (!groundtruth.empty() && traj.size() >= 10) {
      try {
        // 4-DoF alignment (yaw + translation): without GNSS, OLIS sees gravity (roll and pitch are
        // observable) but not the heading or the position, and a straight track leaves the
        // SE(3) rotation about the track direction undetermined.
        const auto ate = raillomer::eval::computeAte(traj, groundtruth, raillomer::eval::AlignMode::kYaw);
        const double dist = ate.distance_m.empty() ? 0.0 : ate.distance_m.back();
        std::ostringstream a;
        std::snprintf(buf, sizeof buf,
                      "ATE after 4-DoF (yaw + translation) alignment (%zu poses, %.1f m of ground-truth path)\n"
                      "  %-28s %10s %10s %10s %10s\n",
                      ate.association.pairs.size(), dist, "", "rmse", "mean", "median", "max");
        a << buf;
        auto row = [&](const char* name, const raillomer::eval::ErrorStats& st) {
          std::snprintf(buf, sizeof buf, "  %-28s %10.4f %10.4f %10.4f %10.4f\n", name, st.rmse, st.mean, st.median,
                        st.max);
          a << buf;
        };
        row("translation [m]", ate.translation_m);
        row("  vertical [m]", ate.vertical_m);
        row("  horizontal [m]", ate.horizontal_m);
        row("rotation [deg]", ate.rotation_deg);
        // Roll/pitch error against gravity: independent of the alignment (W's z is up in both).
        std::vector<double> tilt_deg;
        for (const auto& [ie, ig] : ate.association.pairs)
          tilt_deg.push_back(raillomer::pipeline::tiltError(traj[ie].q, groundtruth[ig].q) * 180.0 / M_PI);
        row("tilt [deg]", raillomer::eval::computeStats(tilt_deg));
        // Relative errors over kRpeDeltaM of track (a few frames at line speed): what the frame-to-frame
        // constraints (IMU, odometer, rail plane) act on. Absent when the path is shorter.
        if (dist >= kRpeDeltaM) {
          const auto rpe = raillomer::eval::computeRpe(ate, kRpeDeltaM);
          char name[48];
          std::snprintf(name, sizeof name, "RPE %g m rotation [deg/100m]", kRpeDeltaM);
          row(name, rpe.rotation_deg_per_100m);
          std::snprintf(name, sizeof name, "RPE %g m tilt [deg/100m]", kRpeDeltaM);
          row(name, rpe.tilt_deg_per_100m);
          std::snprintf(name, sizeof name, "RPE %g m vertical [%%]", kRpeDeltaM);
          row(name, rpe.vertical_percent);
        }
        std::snprintf(buf, sizeof buf, "  ATE RMSE / distance: %.4f %%\n",
                      dist > 0.0 ? 100.0 * ate.translation_m.rmse / dist : 0.0);
        a << buf;
        if (ate.alignment.degenerate)
          a << "  note: the path has no horizontal extent, so the alignment's yaw is not determined\n";
        ate_text = a.str();
        std::ofstream((fs::path(out_dir) / "ate.txt").string()) << ate_text;
      } catch (const std::exception& e) {
        ate_text = std::string("ATE not computed: ") + e.what() + "\n";
      }
    }
    std::ofstream((fs::path(out_dir) / "timing.txt").string()) << table;
    std::ofstream((fs::path(out_dir) / "summary.txt").string()) << summary.str() << table << ate_text;
    std::printf("%s%s%s", summary.str().c_str(), table.c_str(), ate_text.c_str());
    return 0;
  } catch (const raillomer::ConfigError& e) {
    std::fprintf(stderr, "run: %s\n", e.what());
    return 1;
  } catch (const raillomer::sim::ConfigError& e) {
    std::fprintf(stderr, "run: %s\n", e.what());
    return 1;
  } catch (const raillomer::io::DataError& e) {
    std::fprintf(stderr, "run: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "run: error: %s\n", e.what());
    return 1;
  }
}

const raillomer::cli::CommandRegistration kRegistration(
    {"run", "run OLIS over a dataset or a simulated scenario: trajectory, map, timing, ATE", &runRun});

}  // namespace
