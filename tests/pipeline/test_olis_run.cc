// End-to-end OLIS runs on a short simulated scenario (sim-test-straight: start from rest,
// accelerate to 30 km/h on a straight jointed line over a grade change). The simulated messages
// of the first kDataS seconds are generated once and replayed into the full configuration and
// the two ablations (config/olis.yaml, olis_no_rail.yaml, olis_no_odom.yaml).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <numeric>
#include <string>
#include <vector>

#include <unistd.h>

#include "raillomer/eval/metrics.h"
#include "raillomer/pipeline/olis.h"
#include "raillomer/pipeline/olis_config.h"
#include "raillomer/pipeline/olis_initializer.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/simulated_stream.h"
#include "raillomer_catch.h"

namespace {

using raillomer::pipeline::Olis;
using raillomer::pipeline::OlisConfig;
using raillomer::pipeline::OlisLidarConfig;

const std::string kConfigDir = RAILLOMER_SOURCE_CONFIG_DIR;
// Seconds of data: 2 s standing (the initializer's span), then ~7 s accelerating at 1 m/s^2 to
// 7 m/s: about 25 m of track. Short enough for a unit test (the three runs share the messages).
constexpr double kDataS = 10.0;

struct Recording {
  std::vector<raillomer::io::SensorMessage> messages;
  std::vector<raillomer::io::StampedPose> truth;  // every 4th IMU tick (100 Hz)
  std::vector<Eigen::Vector3d> truth_v_w;          // the velocity at the same ticks
  raillomer::pipeline::OlisRig rig;
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  // the simulated IMU's turn-on bias (B)
};

// The first `seconds` of a scenario's simulated messages, and its truth every 4th IMU tick;
// `edit` changes the loaded scenario first.
Recording record(const std::string& scenario_name, double seconds,
                 const std::function<void(raillomer::sim::Scenario&)>& edit = {}) {
  Recording r;
  auto scenario = raillomer::sim::loadScenario(
      raillomer::sim::resolveScenarioPath(scenario_name, raillomer::sim::defaultConfigDir()));
  if (edit) edit(scenario);
  raillomer::sim::SensorSelection sensors;
  sensors.lidar = true;
  raillomer::sim::SimulatedStream stream(scenario, sensors);
  std::size_t tick = 0;
  stream.setGroundTruthSink([&](const raillomer::io::GroundTruthState& s) {
    if (tick == 0) r.accel_bias = s.accel_bias;
    if (tick++ % 4 == 0) {
      r.truth.push_back({s.t, s.p_w_b, s.q_w_b});
      r.truth_v_w.push_back(s.v_w);
    }
  });
  while (auto m = stream.next()) {
    if (raillomer::io::messageTime(*m) > seconds) break;
    r.messages.push_back(std::move(*m));
  }
  r.rig.calibration = stream.calibration();
  r.rig.T_track_l = scenario.rig.T_v_b * scenario.rig.T_b_l;
  return r;
}

// The first kDataS seconds of sim-test-straight, shared by most cases.
const Recording& recording() {
  static const Recording rec = record("sim-test-straight", kDataS);
  return rec;
}

struct RunResult {
  raillomer::pipeline::OlisStats stats;
  std::vector<raillomer::pipeline::OlisStateEstimate> states;
  raillomer::eval::AteResult ate;
  double tilt_rmse_deg = 0.0;  // roll/pitch error over the ATE's pairs, as `raillomer run` reports it
  std::size_t map_points = 0;
  std::string map_bytes;  // the written PCD map
};

RunResult run(const OlisConfig& config, const Recording& rec = recording()) {
  Olis olis(config, rec.rig);
  for (const auto& m : rec.messages) olis.process(m);
  olis.finish();
  RunResult r;
  r.stats = olis.stats();
  r.states = olis.states();
  // ctest runs the cases of this file in parallel processes: one file per process and run.
  static int run_index = 0;
  const std::string map_path = (std::filesystem::temp_directory_path() /
                                ("raillomer_test_olis_run_map_" + std::to_string(::getpid()) + "_" +
                                 std::to_string(run_index++) + ".pcd"))
                                   .string();
  r.map_points = olis.writeMap(map_path);
  std::ifstream in(map_path, std::ios::binary);
  r.map_bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  std::filesystem::remove(map_path);
  const auto traj = olis.trajectory();
  r.ate = raillomer::eval::computeAte(traj, rec.truth, raillomer::eval::AlignMode::kYaw);
  double sum = 0.0;
  for (const auto& [ie, ig] : r.ate.association.pairs) {
    const double e = raillomer::pipeline::tiltError(traj[ie].q, rec.truth[ig].q);  // W's z is up in both
    sum += e * e;
  }
  if (!r.ate.association.pairs.empty())
    r.tilt_rmse_deg = std::sqrt(sum / static_cast<double>(r.ate.association.pairs.size())) * 180.0 / M_PI;
  return r;
}

// config/olis.yaml with the settings that the corridor revision changed back at their earlier
// values: thin edges off, keyframes 1 m apart everywhere, the LiDAR's height and tilt withheld only
// while it recedes, no along-track withholding, the straight-track constraint off; the rail
// plane over consecutive frames, as before the rail-plane baseline revision; and the odometer's
// vertical constraint at 0.02 m/s/sqrt(Hz), as before the tunnel revision; the partner's rail
// plane held as one plane, as before the curve revision. The options
// tested in that context were measured and documented in it (benchmarks/RESULTS.md); with the
// height and tilt withheld in every frame, for one, a frame's factors become one pose prior.
OlisConfig earlierContext() {
  OlisConfig c = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  c.lidar.features.thin_max_width_m = 0.0;
  c.keyframes.min_translation_m = 1.0;
  c.keyframes.dense_min_translation_m = 0.0;
  c.lidar.vertical_information_when = OlisLidarConfig::VerticalWhen::kReceding;
  c.lidar.along_track_corridor_ratio = 0.0;
  c.straight_track.enabled = false;
  c.rail.plane_baseline_states = 1;
  c.odom_vertical_noise_density = 0.02;
  c.rail.plane_along_curve = false;
  return c;
}

RunResult run(const std::string& config_file) {
  return run(raillomer::pipeline::loadOlisConfig(kConfigDir + "/" + config_file));
}

}  // namespace

TEST_CASE("OLIS gives the same result and map with its work on one thread or spread over two",
          "[pipeline][olis]") {
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  REQUIRE(config.lidar.threads == 2);         // the shipped settings: the front end's passes in pieces
  REQUIRE(config.rail.extract_in_parallel);  // on a pool of 2, the rails beside the features,
  REQUIRE(config.map.write_in_background);   // the output map voxelised on a worker thread
  const RunResult parallel = run(config);
  config.lidar.threads = 1;
  const RunResult one_pool_thread = run(config);  // the map writer still on its own thread
  config.rail.extract_in_parallel = false;
  config.map.write_in_background = false;
  const RunResult sequential = run(config);
  REQUIRE(one_pool_thread.states.size() == parallel.states.size());
  CHECK(one_pool_thread.map_bytes == parallel.map_bytes);
  CHECK(one_pool_thread.stats.edge_features == parallel.stats.edge_features);
  CHECK(one_pool_thread.stats.plane_features == parallel.stats.plane_features);
  for (std::size_t i = 0; i < parallel.states.size(); ++i)
    REQUIRE(one_pool_thread.states[i].T_w_b.matrix() == parallel.states[i].T_w_b.matrix());
  CHECK(parallel.map_points > 1000);
  CHECK(parallel.map_points == sequential.map_points);
  CHECK(parallel.map_bytes == sequential.map_bytes);  // byte for byte
  REQUIRE(parallel.states.size() == sequential.states.size());
  REQUIRE(parallel.states.size() > 50);
  CHECK(parallel.stats.rail_found == sequential.stats.rail_found);
  CHECK(parallel.stats.rail_factors == sequential.stats.rail_factors);
  CHECK(parallel.stats.rail_found > parallel.states.size() / 2);
  for (std::size_t i = 0; i < parallel.states.size(); ++i) {
    // Bit-identical: the same computations on the same inputs, only on another thread.
    REQUIRE(parallel.states[i].T_w_b.matrix() == sequential.states[i].T_w_b.matrix());
    REQUIRE(parallel.states[i].v_w == sequential.states[i].v_w);
  }
  // The total is the frame's wall time: never below its longest stage; in the sequential run the
  // stages are timed one after another inside it, so it covers their sum (1 % for the clock reads).
  REQUIRE(parallel.stats.timing.size() == sequential.stats.timing.size());
  for (const auto& t : parallel.stats.timing) {
    REQUIRE(t.wall_ms > 0.0);
    CHECK(t.wall_ms >= std::max({t.preprocessing_ms, t.features_ms, t.matching_ms, t.optimization_ms}));
  }
  for (const auto& t : sequential.stats.timing) CHECK(t.wall_ms >= 0.99 * t.stage_sum_ms());
}

TEST_CASE("OLIS on a short simulated run tracks the ground truth and the ablations remove their part",
          "[pipeline][olis]") {
  const RunResult full = run("olis.yaml");
  const double path_m = full.ate.distance_m.back();
  INFO("full: ATE rmse " << full.ate.translation_m.rmse << " m, max " << full.ate.translation_m.max << " m over "
                         << path_m << " m; states " << full.stats.states << ", registration ok "
                         << full.stats.registration_ok << ", rail factors " << full.stats.rail_factors);
  REQUIRE(full.stats.init.has_value());
  CHECK(full.stats.init->stationary);  // the run starts with a dwell
  // One state per 0.1 s frame after the 2 s initializer span (frames ending before it are skipped).
  CHECK(full.stats.states >= static_cast<std::size_t>((kDataS - 2.5) * 10));
  CHECK(path_m > 15.0);  // it moved (so that the bound below means something)
  // Bound: 0.1 m over ~25 m (0.4 %). Measured 0.012 m; the lead's acceptance target is 0.1 %
  // of distance on the long twins, where the start-up and the 4-DoF alignment weigh less.
  CHECK(full.ate.translation_m.rmse < 0.1);
  // The LiDAR does its part: most frames register to the local map (while standing at the
  // start the scan repeats the map and a share of the frames end without enough new
  // correspondences: 47 of 80 measured).
  CHECK(full.stats.registration_ok > full.stats.states / 2);
  CHECK(full.stats.rail_factors > full.stats.states / 2);
  // The odometer scale state is estimated (true c = 1.02 +- 0.005 in this rig, start at 1.0).
  CHECK(full.states.back().odom_scale > 1.005);

  // The per-scan report (scans.csv of `raillomer run`): one row per frame after the first state,
  // agreeing with the run's counters, each row consistent with the gate and the thresholds.
  const OlisConfig cfg = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  using Reg = raillomer::pipeline::OlisScanReport::Registration;
  const auto& scans = full.stats.scans;
  REQUIRE(scans.size() + 1 == full.stats.states);
  std::size_t ok = 0, rejected = 0, failed = 0, degenerate = 0, rails = 0;
  for (std::size_t n = 0; n < scans.size(); ++n) {
    const auto& r = scans[n];
    INFO("scan " << n << " at t = " << r.t << ": " << raillomer::pipeline::registrationName(r.registration));
    if (n > 0) CHECK(r.t > scans[n - 1].t);
    CHECK(r.edge_features + r.plane_features > 0);
    if (r.rail_found) ++rails;
    if (r.degenerate_directions > 0) ++degenerate;
    switch (r.registration) {
      case Reg::kOk:
        ++ok;
        CHECK(r.matched_edges + r.matched_planes >= cfg.lidar.registration.min_correspondences);
        CHECK(r.correction_m <= cfg.lidar.max_correction_m);
        CHECK(std::abs(r.correction_b.norm() - r.correction_m) < 1e-9);
        CHECK((r.sigma_b.array() > 0.0).all());  // an accepted registration has a positive-definite H
        CHECK((r.sigma_b.array() < 1.0).all());  // and locates the scan to better than 1 m
        CHECK(r.correction_deg <= cfg.lidar.max_correction_deg);
        for (int i = 0; i < 6; ++i) CHECK(r.relative_eigenvalues(i) > 0.0);
        for (int i = 1; i < 6; ++i) CHECK(r.relative_eigenvalues(i) >= r.relative_eigenvalues(i - 1));
        break;
      case Reg::kRejected:
        ++rejected;
        CHECK((r.correction_m > cfg.lidar.max_correction_m || r.correction_deg > cfg.lidar.max_correction_deg));
        break;
      case Reg::kFailed:
      case Reg::kNoMap:
        ++failed;
        CHECK(r.degenerate_directions == 0);  // degeneracy is judged on accepted registrations only
        break;
    }
  }
  CHECK(ok == full.stats.registration_ok);
  CHECK(rejected == full.stats.registration_rejected);
  CHECK(failed == full.stats.registration_failed);
  CHECK(degenerate == full.stats.degenerate_frames);
  // stats.rail_found also counts the initializing frame, which has no scan row.
  CHECK(rails <= full.stats.rail_found);
  CHECK(rails + 1 >= full.stats.rail_found);

  const RunResult no_rail = run("olis_no_rail.yaml");
  INFO("no rail: ATE rmse " << no_rail.ate.translation_m.rmse << " m");
  CHECK(no_rail.stats.rail_factors == 0);
  CHECK(no_rail.stats.rail_found == 0);  // the extractor does not even run
  CHECK(no_rail.ate.translation_m.rmse < 0.1);

  const RunResult no_odom = run("olis_no_odom.yaml");
  INFO("no odometer: ATE rmse " << no_odom.ate.translation_m.rmse << " m");
  for (const auto& s : no_odom.states) REQUIRE(s.odom_scale == 1.0);  // no scale state
  CHECK(no_odom.stats.rail_factors > 0);
  CHECK(no_odom.ate.translation_m.rmse < 0.2);  // IMU + LiDAR only: looser (feature-poor open line)
}

TEST_CASE("the scatter-matched LiDAR weight is the clamped running mean of the reported corrections",
          "[pipeline][olis]") {
  using Mode = raillomer::pipeline::OlisLidarWeightConfig::Mode;
  using Reg = raillomer::pipeline::OlisScanReport::Registration;
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  config.lidar.consistency_weight.mode = Mode::kOff;
  const RunResult off = run(config);
  for (const auto& r : off.stats.scans) REQUIRE(r.lidar_weight_b == Eigen::Vector3d::Ones());

  config.lidar.consistency_weight.mode = Mode::kPerAxis;
  config.lidar.consistency_weight.window_frames = 10;
  config.lidar.consistency_weight.max_weight = 4.0;
  const RunResult axis = run(config);
  INFO("per axis: ATE rmse " << axis.ate.translation_m.rmse << " m");
  // Replayed from the report: each accepted frame adds (correction / claimed sigma)^2 per axis of
  // B to a running mean over window_frames; the weight is that mean clamped to [1, max_weight].
  Eigen::Vector3d mean = Eigen::Vector3d::Ones();
  int above_one = 0;
  for (const auto& r : axis.stats.scans) {
    INFO("scan at t = " << r.t);
    if (r.registration == Reg::kOk) {
      REQUIRE((r.sigma_b.array() > 0.0).all());
      const Eigen::Vector3d z = r.correction_b.cwiseQuotient(r.sigma_b).cwiseAbs2();
      mean += (z - mean) / 10.0;
    }
    const Eigen::Vector3d expected = mean.cwiseMax(1.0).cwiseMin(4.0);
    for (int i = 0; i < 3; ++i) {
      // Relative 1e-9: the report's sigma is the square root of the variance used, squared back.
      CHECK(r.lidar_weight_b(i) == Approx(expected(i)).epsilon(1e-9));
      CHECK(r.lidar_weight_b(i) >= 1.0);
      CHECK(r.lidar_weight_b(i) <= 4.0);
    }
    if (r.lidar_weight_b.maxCoeff() > 1.0 + 1e-6) ++above_one;
  }
  // The registrations scatter more than they claim on some axis (else the weight tests nothing).
  CHECK(above_one > 10);
  // The factors change, so does the estimate; it still tracks (the run test's bound).
  REQUIRE(axis.states.size() == off.states.size());
  CHECK(axis.states.back().T_w_b.translation() != off.states.back().T_w_b.translation());
  CHECK(axis.ate.translation_m.rmse < 0.1);

  config.lidar.consistency_weight.mode = Mode::kScalar;
  const RunResult scalar = run(config);
  for (const auto& r : scalar.stats.scans) {
    CHECK(r.lidar_weight_b(1) == r.lidar_weight_b(0));
    CHECK(r.lidar_weight_b(2) == r.lidar_weight_b(0));
    CHECK(r.lidar_weight_b(0) >= 1.0);
    CHECK(r.lidar_weight_b(0) <= 4.0);
  }
  CHECK(scalar.ate.translation_m.rmse < 0.1);
}

TEST_CASE("a tight rotation gate widens after a run of gated frames and narrows on the next accepted one",
          "[pipeline][olis]") {
  using Reg = raillomer::pipeline::OlisScanReport::Registration;
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  // 0.15 deg: this run's rotation corrections from the prediction spread over 0.05-1.5 deg
  // (median 0.17), so that the tight gate both accepts and rejects here.
  config.lidar.max_correction_deg = 0.15;
  config.lidar.reacquire_after_frames = 0;
  const RunResult tight = run(config);
  CHECK(tight.stats.registration_reacquired == 0);
  for (const auto& r : tight.stats.scans)
    if (r.registration == Reg::kOk) CHECK(r.correction_deg <= 0.15);

  config.lidar.reacquire_after_frames = 2;
  config.lidar.reacquire_correction_deg = 0.5;
  const RunResult re = run(config);
  INFO("tight: rejected " << tight.stats.registration_rejected << ", ok " << tight.stats.registration_ok
                          << "; re-acquiring: rejected " << re.stats.registration_rejected << ", ok "
                          << re.stats.registration_ok << " (" << re.stats.registration_reacquired << " widened)");
  // Replayed from the report: the gate of a frame is the wide one after two or more gated frames
  // in a row; an accepted frame ends the run, a failed registration neither ends nor extends it.
  int in_a_row = 0;
  std::size_t widened = 0, widened_gates = 0;
  for (const auto& r : re.stats.scans) {
    INFO("scan at t = " << r.t << ": " << raillomer::pipeline::registrationName(r.registration) << ", "
                        << in_a_row << " gated before it");
    const double gate = in_a_row >= 2 ? 0.5 : 0.15;
    CHECK(config.lidar.rotationGateDeg(in_a_row) == gate);
    if (r.registration == Reg::kOk) {
      CHECK(r.correction_deg <= gate);
      if (r.correction_deg > 0.15) ++widened;
      if (gate > 0.15) ++widened_gates;
      in_a_row = 0;
    } else if (r.registration == Reg::kRejected) {
      CHECK((r.correction_m > config.lidar.max_correction_m || r.correction_deg > gate));
      ++in_a_row;
    }
  }
  CHECK(widened == re.stats.registration_reacquired);
  CHECK(widened > 0);        // the wide gate let some frames back in
  CHECK(widened_gates > 0);  // frames accepted by the wide gate, each ending its run (the reset)
  CHECK(re.stats.registration_rejected < tight.stats.registration_rejected);
  CHECK(re.ate.translation_m.rmse < 0.1);  // the run test's bound
}

TEST_CASE("OLIS takes the LiDAR slot rate from the calibration when it states one, else from the config",
          "[pipeline][olis]") {
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  config.lidar.features.slot_rate_hz = 123456.0;  // differs from the simulated sensor's 240,000
  raillomer::pipeline::OlisRig rig = recording().rig;
  REQUIRE(rig.calibration.lidar_slot_rate_hz == 240000.0);  // the simulator writes its rate
  {
    const Olis olis(config, rig);
    CHECK(olis.stats().slot_rate_from_calibration);
    CHECK(olis.stats().lidar_slot_rate_hz == 240000.0);
  }
  rig.calibration.lidar_slot_rate_hz = 0.0;  // a dataset whose calibration does not say
  const Olis olis(config, rig);
  CHECK_FALSE(olis.stats().slot_rate_from_calibration);
  CHECK(olis.stats().lidar_slot_rate_hz == 123456.0);
}

TEST_CASE("standing frames join the map every keyframes.rest_interval_s while the vehicle stands",
          "[pipeline][olis]") {
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  REQUIRE(config.keyframes.rest_interval_s == 0.0);  // shipped off (RESULTS: mixed, one divergence)
  // The recording stands for ~2.3 s. With a 1 s initializer span the first state is at ~1.1 s,
  // so ~1.2 s of standing is left after it (the shipped 2 s span ends just when the train sets off).
  config.init.duration_s = 1.0;
  config.keyframes.rest_interval_s = 0.0;
  const RunResult off = run(config);
  config.keyframes.rest_interval_s = 0.2;
  const RunResult rest = run(config);
  // End of the standing span from the ground truth: the last pose within 1 mm of the first.
  const auto& truth = recording().truth;
  double t_stand = truth.front().t;
  for (const auto& p : truth) {
    if ((p.p - truth.front().p).norm() > 1e-3) break;
    t_stand = p.t;
  }
  REQUIRE(t_stand > 1.6);
  auto standingKeyframes = [&](const RunResult& r) {
    std::vector<double> t;
    for (const auto& s : r.states)
      if (s.keyframe && s.t <= t_stand) t.push_back(s.t);
    return t;
  };
  const std::vector<double> k_off = standingKeyframes(off), k_rest = standingKeyframes(rest);
  INFO("standing until " << t_stand << " s; keyframes in it: " << k_off.size() << " without, " << k_rest.size()
                         << " with rest_interval_s = 0.2");
  // Without it only the first state is a keyframe while standing (the motion criteria see no
  // motion); with it one every 0.2 s (the frame's mean odometer speed below
  // init.stationary_speed_mps; 0.1 s frames, so every second frame): 1 + 5 in the ~1.2 s.
  CHECK(k_off.size() == 1);
  REQUIRE(k_rest.size() >= 5);
  for (std::size_t i = 1; i < k_rest.size(); ++i) CHECK(k_rest[i] - k_rest[i - 1] == Approx(0.2).margin(1e-6));
  // The first keyframe is the same state; afterwards the runs differ (the map does).
  CHECK(k_rest.front() == k_off.front());
  REQUIRE(rest.states.size() == off.states.size());
  CHECK(rest.stats.keyframes > off.stats.keyframes);
  // Both track (the run test's bound).
  CHECK(off.ate.translation_m.rmse < 0.1);
  CHECK(rest.ate.translation_m.rmse < 0.1);
}

TEST_CASE("rail-head points are matched against the rail map and become window factors in both modes",
          "[pipeline][olis]") {
  OlisConfig config = earlierContext();
  REQUIRE(config.rail.rail_points == raillomer::pipeline::OlisRailConfig::RailPoints::kOff);  // shipped off
  const RunResult off = run(config);
  CHECK(std::string(raillomer::pipeline::OlisRailConfig::railPointsName(config.rail.rail_points)) == "off");
  CHECK(off.stats.rail_edge_points == 0);
  CHECK(off.stats.rail_edge_factors == 0);
  using Mode = raillomer::pipeline::OlisRailConfig::RailPoints;
  for (const Mode mode : {Mode::kLine, Mode::kVertical}) {
    config.rail.rail_points = mode;
    const RunResult on = run(config);
    CHECK(std::string(raillomer::pipeline::OlisRailConfig::railPointsName(config.rail.rail_points)) ==
          (mode == Mode::kLine ? "line" : "vertical"));
    INFO("mode " << raillomer::pipeline::OlisRailConfig::railPointsName(mode) << ": rail-head points " << on.stats.rail_edge_points << ", factors "
                 << on.stats.rail_edge_factors << ", LiDAR factors " << on.stats.lidar_factors << " (off "
                 << off.stats.lidar_factors << "), ATE " << on.ate.translation_m.rmse << " m");
    // The rails are found in most frames of this straight (the run test: > 80 %); ~14 points per
    // frame survive the 0.5 m voxel, and most of them match the rail map once it holds a few
    // keyframes (sim-test-straight, 30 s: 6.7 factors per frame).
    REQUIRE(on.stats.rail_found > on.stats.states / 2);
    CHECK(on.stats.rail_edge_points > 5 * on.stats.rail_found);
    CHECK(on.stats.rail_edge_factors > on.stats.states);
    CHECK(on.stats.lidar_factors > off.stats.lidar_factors);
    // The run still tracks (the run test's bound).
    CHECK(on.ate.translation_m.rmse < 0.1);
  }
  // Without the rail plane the rails are still detected for the points, but no rail-plane factor
  // is added.
  config.use_rail_plane = false;
  config.rail.rail_points = Mode::kVertical;
  const RunResult no_plane = run(config);
  CHECK(no_plane.stats.rail_found > no_plane.stats.states / 2);
  CHECK(no_plane.stats.rail_factors == 0);
  CHECK(no_plane.stats.rail_edge_factors > 0);
}

TEST_CASE("a tilt information fraction below 1 leaves the tilt to the IMU and keeps translation and yaw",
          "[pipeline][olis]") {
  OlisConfig config = earlierContext();
  REQUIRE(config.lidar.tilt_information_fraction == 1.0);  // shipped off
  const RunResult shipped = run(config);
  config.lidar.tilt_information_fraction = 0.05;
  const RunResult low = run(config);
  REQUIRE(shipped.ate.association.pairs.size() > 50);
  REQUIRE(low.ate.association.pairs.size() > 50);
  const double tilt_shipped = shipped.tilt_rmse_deg, tilt_low = low.tilt_rmse_deg;
  INFO("tilt RMSE: shipped " << tilt_shipped << " deg, fraction 0.05 " << tilt_low << " deg; ATE "
                             << shipped.ate.translation_m.rmse << " / " << low.ate.translation_m.rmse << " m");
  // Measured 0.0355 against 0.0516 deg (0.69) and 0.0230 against 0.0216 m (1.07): the bounds
  // leave room for rounding-level changes elsewhere, which move a run like this by some per cent.
  CHECK(tilt_low < 0.8 * tilt_shipped);
  CHECK(low.ate.translation_m.rmse < 1.25 * shipped.ate.translation_m.rmse);
  CHECK(low.ate.translation_m.rmse < 0.1);  // the run test's bound
}

TEST_CASE("while the LiDAR recedes from what it sees, height, roll and pitch follow the IMU and odometer",
          "[pipeline][olis]") {
  OlisConfig config = earlierContext();
  REQUIRE(config.lidar.vertical_information_fraction == 0.0);  // shipped: none kept
  REQUIRE(config.lidar.vertical_information_when == OlisLidarConfig::VerticalWhen::kReceding);
  const OlisConfig receding = config;
  // sim-test-backward (body x against the motion, 188 m over 28 s): the LiDAR looks back at the
  // track it has passed.
  const Recording rec = record("sim-test-backward", 1e9);
  const RunResult shipped = run(config, rec);
  config.lidar.vertical_information_fraction = 1.0;  // the LiDAR's vertical information in full
  const RunResult full = run(config, rec);
  REQUIRE(shipped.ate.association.pairs.size() > 200);
  REQUIRE(full.ate.association.pairs.size() > 200);
  INFO("vertical RMSE: shipped " << shipped.ate.vertical_m.rmse << " m, fraction 1 " << full.ate.vertical_m.rmse
                                 << " m; tilt " << shipped.tilt_rmse_deg << " / " << full.tilt_rmse_deg << " deg; ATE "
                                 << shipped.ate.translation_m.rmse << " / " << full.ate.translation_m.rmse
                                 << " m; frames withheld " << shipped.stats.vertical_withheld_frames);
  // Backward from 0.2 m/s on: the frames past the start of the ~280 states,
  // less the failed and gated registrations.
  CHECK(shipped.stats.vertical_withheld_frames > 100);
  CHECK(full.stats.vertical_withheld_frames == 0);
  // Measured: vertical 0.0252 against 0.0523 m (0.48), tilt 0.035 against 0.039 deg, ATE 0.206
  // against 0.363 m; 126 frames withheld. The bounds leave room for rounding-level changes elsewhere, which move a
  // run like this by some per cent.
  CHECK(shipped.ate.vertical_m.rmse < 0.7 * full.ate.vertical_m.rmse);
  CHECK(shipped.tilt_rmse_deg < 1.1 * full.tilt_rmse_deg);
  CHECK(shipped.ate.translation_m.rmse < full.ate.translation_m.rmse);
  // Forward (sim-test-straight) the LiDAR approaches what it sees: the switch stays off, and the
  // run is the one with the fraction at 1.
  const RunResult forward = run(receding);
  config.lidar.vertical_information_fraction = 1.0;
  const RunResult forward_full = run(config);
  CHECK(forward.stats.vertical_withheld_frames == 0);
  REQUIRE(forward.states.size() == forward_full.states.size());
  for (std::size_t i = 0; i < forward.states.size(); ++i)
    CHECK(forward.states[i].T_w_b.matrix() == forward_full.states[i].T_w_b.matrix());
}

TEST_CASE("the grazing fallback tries every failed registration again at the lower incidence",
          "[pipeline][olis]") {
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  REQUIRE(config.lidar.grazing_fallback_incidence_deg == 4.0);  // shipped: 4 deg under the 8 deg cut
  // A strict incidence cut makes the short run's registrations fail for want of plane matches
  // (its ground is what the cut removes); the shipped 8 deg is then the fallback.
  config.lidar.registration.correspondence.plane_min_incidence_deg = 30.0;
  config.lidar.grazing_fallback_incidence_deg = 0.0;
  const RunResult off = run(config);
  CHECK(off.stats.registration_grazing_fallback == 0);
  config.lidar.grazing_fallback_incidence_deg = 8.0;
  const RunResult on = run(config);
  INFO("off: failed " << off.stats.registration_failed << ", ok " << off.stats.registration_ok << "; on: retried "
                      << on.stats.registration_grazing_fallback << ", failed " << on.stats.registration_failed
                      << ", ok " << on.stats.registration_ok);
  REQUIRE(off.stats.registration_failed > 0);
  // Every failure was retried (a frame that still fails counts in both), and the matches at the
  // lower incidence rescue some of them.
  CHECK(on.stats.registration_grazing_fallback >= on.stats.registration_failed);
  CHECK(on.stats.registration_failed < on.stats.registration_grazing_fallback);
  CHECK(on.stats.registration_failed < off.stats.registration_failed);
  // The bound of the short run's accuracy test (ATE RMSE below 0.1 m over ~25 m).
  CHECK(on.ate.translation_m.rmse < 0.1);
}

TEST_CASE("on a straight the heading constraint starts after window_m and holds each state at one reference",
          "[pipeline][olis][straight]") {
  // The whole of sim-test-straight (30 s: 2 s standing, to 30 km/h at 1 m/s^2, braking to a
  // stop, 3 s standing; 108 m of straight track). The shipped 100 m window would leave nothing
  // of it: 40 m here (and 15 m for the short change test).
  const Recording rec = record("sim-test-straight", 1e9);
  OlisConfig config = earlierContext();
  REQUIRE(raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml").straight_track.enabled);  // shipped on
  config.straight_track.enabled = true;
  config.straight_track.window_m = 40.0;
  config.straight_track.short_window_m = 15.0;
  const RunResult on = run(config, rec);
  config.straight_track.enabled = false;
  const RunResult off = run(config, rec);
  INFO("heading factors " << on.stats.heading_factors << " of " << on.stats.states << " states; ATE "
                          << on.ate.translation_m.rmse << " / " << off.ate.translation_m.rmse << " m; rotation "
                          << on.ate.rotation_deg.rmse << " / " << off.ate.rotation_deg.rmse << " deg");
  // One straight, recognised once 40 m lie behind and kept until the speed falls below 3 m/s
  // while braking: measured 84 states of 279. Nothing ends it: the line is straight and the bias
  // estimate settles by then.
  CHECK(on.stats.straights == 1);
  CHECK(on.stats.heading_factors > 40);
  CHECK(on.stats.heading_factors < on.stats.states / 2);
  CHECK(on.stats.straight_exits_span + on.stats.straight_exits_short + on.stats.straight_exits_bias == 0);
  std::size_t flagged = 0;
  for (const auto& s : on.stats.scans) flagged += s.on_straight ? 1 : 0;
  CHECK(flagged == on.stats.heading_factors);
  // Off: no straight is looked for.
  CHECK(off.stats.straights == 0);
  CHECK(off.stats.heading_factors == 0);
  // Both track the truth within the run test's 0.1 m (measured 0.041 and 0.043 m).
  REQUIRE(on.ate.association.pairs.size() > 200);
  CHECK(on.ate.translation_m.rmse < 0.1);
  CHECK(off.ate.translation_m.rmse < 0.1);
}

TEST_CASE("on a straight the cross-level factor makes the roll absolute: a turn-on bias no longer tilts the estimate",
          "[pipeline][olis][straight]") {
  // sim-test-straight (the whole 30 s, centred LiDAR) with a lateral accelerometer turn-on bias
  // of -4.6 mg (drawn at 3 mg per axis; 100 ug in the rig): the initial gravity estimate takes
  // it for a roll of b_y / g, 4.6 mrad. The estimator is told that the bias is unknown (prior
  // sigma 50 mg); the IMU and the odometer cannot tell that roll from the bias on a straight, and
  // the LiDAR's map, built from the first frames, carries the same roll.
  const Recording rec = record("sim-test-straight", 1e9, [](raillomer::sim::Scenario& s) {
    s.rig.imu.accel_bias_initial_sigma = 3.0e-3 * 9.80665;
  });
  INFO("simulated accelerometer bias " << 1e3 / 9.80665 * rec.accel_bias.transpose() << " mg");
  REQUIRE(std::abs(rec.accel_bias.y()) > 2.0e-3 * 9.80665);  // the seed's draw: a roll worth testing
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  config.init.accel_bias_sigma_mps2 = 0.5;
  config.straight_track.window_m = 40.0;  // as the heading-constraint case: 108 m of straight
  config.straight_track.short_window_m = 15.0;
  // Solved to convergence: with the shipped 4 LM iterations per frame the roll moves towards the
  // truth at ~0.17 mg of bias per second only (measured: 4.5 -> 3.5 mrad by the end of the
  // straight; RESULTS, "The rail plane as a level reference on straights, and converged window
  // solves").
  config.solver.max_iterations = 30;
  config.rail.level_on_straights = true;
  config.rail.level_delay_states = 7;
  const RunResult on = run(config, rec);
  config.rail.level_on_straights = false;
  const RunResult off = run(config, rec);
  // Mean roll error (rad) of the states from t = 20 s with speed >= 3 m/s (the straight
  // recognised, before the braking's end): the component of the tilt error about B's x (the
  // forward axis of this rig).
  auto rollError = [&](const RunResult& r) {
    double sum = 0.0;
    int n = 0;
    std::size_t g = 0;
    for (const auto& e : r.states) {
      if (e.t < 20.0 || e.v_w.norm() < 3.0) continue;
      while (g + 1 < rec.truth.size() && rec.truth[g + 1].t <= e.t + 1e-6) ++g;
      const Eigen::Vector3d up_e = e.T_w_b.linear().transpose() * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d up_t = rec.truth[g].q.toRotationMatrix().transpose() * Eigen::Vector3d::UnitZ();
      sum += up_e.y() - up_t.y();
      ++n;
    }
    REQUIRE(n > 20);
    return sum / n;
  };
  const double roll_on = rollError(on), roll_off = rollError(off);
  INFO("cross-level factors " << on.stats.level_factors << " of " << on.stats.states << " states ("
                              << on.stats.heading_factors << " on the straight); mean roll error "
                              << 1e3 * roll_on << " / " << 1e3 * roll_off << " mrad; ATE "
                              << on.ate.translation_m.rmse << " / " << off.ate.translation_m.rmse << " m");
  // A factor for every state on the straight whose rails were found, given 7 states later while
  // the straight lasts: fewer than the heading factors by at least the 7 still queued at its end.
  CHECK(on.stats.level_factors > 30);
  CHECK(on.stats.level_factors + 7 <= on.stats.heading_factors);
  CHECK(off.stats.level_factors == 0);
  // Off: the roll error is the bias over g, within 1 mrad (nothing else observes it; measured
  // -4.81 against 4.59 mrad). On: within 1 mrad of the truth (measured 0.09 mrad). One factor's
  // sigma is ~5 mrad (twice the detection's); 72 of them average to 0.6 mrad, and the centred
  // LiDAR's plane has no measurable bias (sim-hq-short: -0.11 mrad mean over 2446 straight
  // frames; RESULTS).
  CHECK(std::abs(std::abs(roll_off) - std::abs(rec.accel_bias.y()) / 9.80665) < 1.0e-3);
  CHECK(std::abs(roll_on) < 1.0e-3);
}

TEST_CASE("a rail-plane baseline of 7 states sees the climb against the track that consecutive frames cannot",
          "[pipeline][olis][rail]") {
  // sim-test-straight, the whole 30 s. What the estimate climbs against the track is the body's
  // velocity along its own up axis, which is ~0 in truth (bounce and irregularity only). The
  // IMU sees no constant one, the LiDAR's height is withheld outside corridors, and the
  // odometer's vertical constraint is loosened here (0.2 m/s/sqrt(Hz), 30 times the shipped) so
  // that the rail plane is what holds it. Over one frame a climb of 25 mm/s (sim-hq-long's,
  // RESULTS) changes the LiDAR's height over the rails by 2.5 mm against the pair's 2.8 cm offset
  // sigma; over 7 frames by seven times that.
  const Recording rec = record("sim-test-straight", 1e9);
  REQUIRE(rec.truth_v_w.size() == rec.truth.size());
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  config.odom_vertical_noise_density = 0.2;
  config.rail.plane_baseline_states = 7;
  const RunResult seven = run(config, rec);
  config.rail.plane_baseline_states = 1;
  const RunResult one = run(config, rec);
  config.use_rail_plane = false;
  const RunResult none = run(config, rec);
  // The error of the velocity along B's z (m/s) over the states at >= 3 m/s, averaged over
  // each second (10 states): what integrates into height. Its RMS over those seconds (here
  // about the per-state RMS: the error is slow).
  auto climbError = [&](const RunResult& r) {
    std::vector<double> errors;
    std::size_t g = 0;
    for (const auto& e : r.states) {
      if (e.v_w.norm() < 3.0) continue;
      while (g + 1 < rec.truth.size() && rec.truth[g + 1].t <= e.t + 1e-6) ++g;
      const double vz_e = (e.T_w_b.linear().transpose() * e.v_w).z();
      const double vz_t = (rec.truth[g].q.toRotationMatrix().transpose() * rec.truth_v_w[g]).z();
      errors.push_back(vz_e - vz_t);
    }
    REQUIRE(errors.size() > 100);
    double sum = 0.0;
    int n = 0;
    for (std::size_t j = 0; j + 10 <= errors.size(); j += 10) {
      const double mean = std::accumulate(errors.begin() + j, errors.begin() + j + 10, 0.0) / 10.0;
      sum += mean * mean;
      ++n;
    }
    return std::sqrt(sum / n);
  };
  const double c7 = climbError(seven), c1 = climbError(one), c0 = climbError(none);
  INFO("climb error RMS " << 1e3 * c7 << " / " << 1e3 * c1 << " / " << 1e3 * c0
                          << " mm/s (baseline 7 / 1 / no rail plane); vertical RMSE " << seven.ate.vertical_m.rmse
                          << " / " << one.ate.vertical_m.rmse << " / " << none.ate.vertical_m.rmse << " m; rail factors "
                          << seven.stats.rail_factors << " / " << one.stats.rail_factors);
  // Each frame whose rails were found gets one factor when a partner was found in the span: with
  // 7 states a frame follows a miss more often than with 1.
  CHECK(one.stats.rail_factors > 200);
  CHECK(seven.stats.rail_factors >= one.stats.rail_factors);
  CHECK(none.stats.rail_factors == 0);
  // Measured: climb error 5.5 / 8.9 / 7.7 mm/s, vertical RMSE 0.038 / 0.071 / 0.063 m. The run is
  // deterministic (fixed seeds, the same result on any thread count); the bounds keep a margin
  // of about a fifth of each ratio (0.62, 0.71, 0.54, 0.61) against compiler-level changes.
  CHECK(c7 < 0.75 * c1);
  CHECK(c7 < 0.85 * c0);
  CHECK(seven.ate.vertical_m.rmse < 0.65 * one.ate.vertical_m.rmse);
  CHECK(seven.ate.vertical_m.rmse < 0.75 * none.ate.vertical_m.rmse);
}

TEST_CASE("in a canted curve the partner's rail plane carried along the curve no longer pulls the climb",
          "[pipeline][olis][rail]") {
  // sim-test-curve, the whole run: a 400 m curve with 120 mm cant between 80 m transitions, on a
  // grade change. With the 7-state baseline a pair spans ~10 m here (14 m/s): held as one plane,
  // the partner's plane is off by dpsi * sin(cant) ~ 2 mrad in angle (factors/rail_plane.h),
  // a steady pull on the pair's relative pitch that the climb follows.
  const Recording rec = record("sim-test-curve", 1e9);
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  REQUIRE(config.rail.plane_along_curve);  // shipped on
  const RunResult carried = run(config, rec);
  config.rail.plane_along_curve = false;
  const RunResult held = run(config, rec);
  // The vertical part of RPE over 10 m (eval/metrics.h): the climb the frame-to-frame
  // constraints act on, a steady attitude error cancelled.
  const double v_carried = raillomer::eval::computeRpe(carried.ate, 10.0).vertical_percent.rmse;
  const double v_held = raillomer::eval::computeRpe(held.ate, 10.0).vertical_percent.rmse;
  INFO("RPE 10 m vertical " << v_carried << " / " << v_held << " % (carried / held); tilt RMSE "
                            << carried.tilt_rmse_deg << " / " << held.tilt_rmse_deg << " deg; rail factors "
                            << carried.stats.rail_factors << " / " << held.stats.rail_factors);
  // The same factors, only their partner's plane moved.
  CHECK(carried.stats.rail_factors == held.stats.rail_factors);
  CHECK(carried.stats.rail_factors > 200);
  // Measured: 0.0205 / 0.0394 %, ratio 0.52. Deterministic (fixed seeds); the bound keeps a
  // margin of about a third of the ratio against compiler-level changes.
  CHECK(v_carried < 0.7 * v_held);
}

TEST_CASE("in a tunnel the along-track withholding gives the window the LiDAR's information less the along-track "
          "position",
          "[pipeline][olis]") {
  // sim-test-tunnel: 30 s at 100 km/h from a moving start, through a 300 m tunnel (10.4-21.2 s).
  const Recording rec = record("sim-test-tunnel", 1e9);
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  const double shipped = config.lidar.along_track_corridor_ratio;
  // The LiDAR's height and tilt in every frame of both runs (forward, it never recedes), so that
  // the two differ only in the withholding (outside_corridors would follow the ratio).
  config.lidar.vertical_information_when = OlisLidarConfig::VerticalWhen::kReceding;
  config.lidar.along_track_corridor_ratio = 0.1;
  const RunResult on = run(config, rec);
  config.lidar.along_track_corridor_ratio = 0.0;
  const RunResult off = run(config, rec);
  INFO("shipped ratio " << shipped << "; withheld " << on.stats.along_withheld_frames << " of " << on.stats.states
                        << " states; ATE " << on.ate.translation_m.rmse << " / " << off.ate.translation_m.rmse << " m");
  // Frames whose factors hold less than a tenth as much translation information along the track
  // as across it: measured 36 of 280, most of them at the portal and in the tunnel (a tunnel frame
  // ~0.01 / 0.7; open country's bed has both low; sim-test-straight's line 0.28 along:
  // test_features_sim.cc).
  CHECK(on.stats.along_withheld_frames > 5);
  CHECK(on.stats.along_withheld_frames < on.stats.states / 4);
  std::size_t flagged = 0, flagged_in_tunnel = 0;
  for (const auto& s : on.stats.scans) {
    if (!s.along_withheld) continue;
    ++flagged;
    // Only accepted registrations in points mode give factors to withhold from.
    CHECK(s.registration == raillomer::pipeline::OlisScanReport::Registration::kOk);
    CHECK(s.degenerate_directions == 0);
    if (s.t > 9.0 && s.t < 22.0) ++flagged_in_tunnel;  // the portal's approach and the tunnel
  }
  CHECK(flagged == on.stats.along_withheld_frames);
  CHECK(flagged_in_tunnel * 2 > flagged);
  CHECK(off.stats.along_withheld_frames == 0);
  // Both track the truth. The start at 100 km/h with the odometer scale state at its prior
  // (the true scale 1.5 % below it) costs metres along the track over the 830 m (measured 1.23 m
  // off, 1.47 m on); 3.5 m leaves room for the rest, a divergence would be tens of metres.
  REQUIRE(on.ate.association.pairs.size() > 250);
  CHECK(on.ate.translation_m.rmse < 3.5);
  CHECK(off.ate.translation_m.rmse < 3.5);
}

TEST_CASE("outside corridors height and tilt follow the IMU and odometer; a corridor (outside tunnels: a "
          "tunnel's) keeps the LiDAR's, and its keyframes closer together",
          "[pipeline][olis]") {
  // sim-test-tunnel at 40 km/h (1.11 m a frame) from chainage 180 m: 10.8 s of open line, then
  // 19 s in the tunnel (300-600 m).
  const Recording rec = record("sim-test-tunnel", 30.0, [](raillomer::sim::Scenario& s) {
    s.run.start_m = 180.0;
    s.run.start_speed_mps = 40.0 / 3.6;
  });
  const double tunnel_t = (300.0 - 180.0) / (40.0 / 3.6);
  OlisConfig config = raillomer::pipeline::loadOlisConfig(kConfigDir + "/olis.yaml");
  REQUIRE(config.lidar.vertical_information_fraction == 0.0);
  config.lidar.along_track_corridor_ratio = 0.1;
  config.lidar.vertical_information_when = OlisLidarConfig::VerticalWhen::kOutsideCorridors;
  // The rail plane over consecutive frames: over 7 (shipped) it holds part of the height too,
  // and the comparison below is between the walls and the IMU/odometer.
  config.rail.plane_baseline_states = 1;
  config.keyframes.min_translation_m = 2.0;  // every second frame at 1.11 m a frame...
  config.keyframes.dense_min_translation_m = 1.0;  // ...every frame in a corridor
  const RunResult on = run(config, rec);
  config.keyframes.dense_min_translation_m = 0.0;  // 2 m everywhere
  const RunResult spaced = run(config, rec);
  config.lidar.vertical_information_when = OlisLidarConfig::VerticalWhen::kAlways;
  const RunResult always = run(config, rec);
  config.keyframes.dense_min_translation_m = 1.0;
  config.lidar.vertical_information_when = OlisLidarConfig::VerticalWhen::kOutsideTunnels;
  const RunResult tunnels = run(config, rec);

  // Keyframe shares of the accepted frames, corridor or not, by the state at the frame's end.
  struct Shares {
    std::size_t all_corridor = 0, corridor_in_tunnel = 0;  // every accepted frame
    std::size_t corridor = 0, corridor_kf = 0, open = 0, open_kf = 0;  // once the map is full
  };
  // From the frame after the local map first held max_keyframes (before, every frame 1 m on is a
  // keyframe too: the dense spacing while the map fills).
  auto shares = [&](const RunResult& r) {
    Shares sh;
    std::size_t next = 0;
    int keyframes = 0;
    for (const auto& scan : r.stats.scans) {
      // The scan's frame ends at its state's time: the same double (OlisScanReport::t).
      while (next < r.states.size() && r.states[next].t < scan.t) keyframes += r.states[next++].keyframe;
      REQUIRE(next < r.states.size());
      REQUIRE(r.states[next].t == scan.t);
      const bool ok = scan.registration == raillomer::pipeline::OlisScanReport::Registration::kOk;
      CHECK((!scan.corridor || ok));  // only an accepted registration is judged
      if (scan.corridor) {
        ++sh.all_corridor;
        if (scan.t > tunnel_t) ++sh.corridor_in_tunnel;
      }
      if (!ok || keyframes < config.map.local_map.max_keyframes) continue;
      if (scan.corridor) {
        ++sh.corridor;
        if (r.states[next].keyframe) ++sh.corridor_kf;
      } else {
        ++sh.open;
        if (r.states[next].keyframe) ++sh.open_kf;
      }
    }
    return sh;
  };
  const Shares a = shares(on), b = shares(spaced);
  INFO("corridor frames " << on.stats.corridor_frames << " (" << a.corridor_in_tunnel << " in the tunnel) of "
                          << on.stats.registration_ok << " accepted; keyframes of them " << a.corridor_kf
                          << ", of the others " << a.open_kf << " of " << a.open << "; spaced: " << b.corridor_kf
                          << " of " << b.corridor << ", " << b.open_kf << " of " << b.open << "; ATE "
                          << on.ate.translation_m.rmse << " / " << spaced.ate.translation_m.rmse << " / "
                          << always.ate.translation_m.rmse << " m; vertical " << on.ate.vertical_m.rmse << " / "
                          << spaced.ate.vertical_m.rmse << " / " << always.ate.vertical_m.rmse << " m; tilt "
                          << on.tilt_rmse_deg << " / " << spaced.tilt_rmse_deg << " / " << always.tilt_rmse_deg
                          << " deg");
  CHECK(a.all_corridor == on.stats.corridor_frames);
  CHECK(on.stats.corridor_frames > 20);
  CHECK(a.corridor_in_tunnel * 10 > a.all_corridor * 9);
  // Outside corridors every accepted frame has its height and tilt withheld, in a corridor none.
  for (const auto& scan : on.stats.scans)
    CHECK(scan.vertical_withheld ==
          (scan.registration == raillomer::pipeline::OlisScanReport::Registration::kOk && !scan.corridor));
  CHECK(on.stats.vertical_withheld_frames + on.stats.corridor_frames == on.stats.registration_ok);
  CHECK(always.stats.vertical_withheld_frames == always.stats.registration_ok);
  // A corridor frame is a keyframe after 1 m (all of them, at 1.11 m a frame), any other after
  // 2 m (every second one); without the corridor spacing the corridor frames too are every second.
  CHECK(a.corridor_kf == a.corridor);
  CHECK(std::abs(static_cast<double>(a.open_kf) / a.open - 0.5) < 0.1);
  CHECK(std::abs(static_cast<double>(b.corridor_kf) / b.corridor - 0.5) < 0.1);
  CHECK(std::abs(static_cast<double>(b.open_kf) / b.open - 0.5) < 0.1);
  // What the mode is for: the walls and roof hold the height that the IMU and odometer alone
  // let drift. Measured vertical RMSE 0.012 / 0.014 m against 0.061 m with the fraction applied
  // in every frame; half of it is a margin that a change of a few per cent elsewhere keeps.
  REQUIRE(on.ate.association.pairs.size() > 250);
  CHECK(on.ate.vertical_m.rmse < 0.5 * always.ate.vertical_m.rmse);
  CHECK(spaced.ate.vertical_m.rmse < 0.5 * always.ate.vertical_m.rmse);
  // All three track the truth: measured 0.23 / 0.30 / 0.35 m over the 333 m; 1 m (0.3 %) leaves
  // room for rounding-level changes, a divergence would be tens of metres.
  CHECK(on.ate.translation_m.rmse < 1.0);
  CHECK(spaced.ate.translation_m.rmse < 1.0);
  CHECK(always.ate.translation_m.rmse < 1.0);

  // Outside tunnels: a corridor frame keeps the LiDAR's height and tilt only once corridor frames
  // cover half of the last 200 m (pipeline/tunnel_detector.h), inside the 300 m tunnel from ~110 m
  // on: none before the portal, and most of the tunnel's corridor frames.
  std::size_t tunnel_frames = 0, tunnel_corridor = 0, before_portal = 0;
  for (const auto& scan : tunnels.stats.scans) {
    const bool ok = scan.registration == raillomer::pipeline::OlisScanReport::Registration::kOk;
    if (scan.tunnel) {
      ++tunnel_frames;
      CHECK(scan.corridor);
      if (scan.t < tunnel_t) ++before_portal;
    }
    if (scan.corridor && scan.t > tunnel_t) ++tunnel_corridor;
    CHECK(scan.vertical_withheld == (ok && !scan.tunnel));
  }
  INFO("tunnel frames " << tunnel_frames << " of " << tunnel_corridor << " corridor frames in the tunnel; "
                        << "vertical " << tunnels.ate.vertical_m.rmse << " m, ATE "
                        << tunnels.ate.translation_m.rmse << " m");
  CHECK(tunnel_frames == tunnels.stats.tunnel_frames);
  CHECK(before_portal == 0);
  CHECK(on.stats.tunnel_frames == 0);  // judged only outside_tunnels
  // 300 m of tunnel at 1.11 m a frame, ~110 m of it before the share passes 0.5: ~60 % of its
  // corridor frames (measured 110 of 180). Half leaves room for a corridor test that flags a few
  // frames fewer. Its vertical RMSE lies between the two above (measured 0.043 m: the tunnel's
  // first 110 m follow the IMU/odometer), its ATE with them (0.32 m).
  CHECK(tunnel_frames * 2 > tunnel_corridor);
  CHECK(tunnels.ate.vertical_m.rmse < always.ate.vertical_m.rmse);
  CHECK(tunnels.ate.translation_m.rmse < 1.0);
}

