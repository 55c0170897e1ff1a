// The inertial/GNSS sliding window (pipeline/inertial_gnss.h) on a real log: the first 20 s of the
// comma2k19 RAV4 segment (EON IMU + CAN speed + u-blox fixes), with the shipped rig file
// config/rigs/comma2k19.yaml; and the rig reader's errors.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>


#include "data_path.h"
#include "raillomer/graph/errors.h"
#include "raillomer/io/comma2k19.h"
#include "raillomer/io/geodesy.h"
#include "raillomer/pipeline/inertial_gnss.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

using namespace raillomer;

namespace {

// The project's config folder, found from this file's location (tests/io/ -> config/).
std::string rigPath(const std::string& name) {
  return (std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "config" / "rigs" / name)
      .string();
}

const std::string kComma = "comma2k19_rav4_highway_imu_can_gnss_60s/csv/";
// Slice length: 20 s = 1/3 of the segment (~280 m at 8-17 m/s), ~200 fixes, ~40 keyframes.
constexpr double kSliceS = 20.0;

struct Slice {
  pipeline::InertialGnssRig rig;
  std::vector<io::ImuSample> imu;
  std::vector<io::OdometerSample> odo;
  std::vector<pipeline::GnssFixEnu> fixes;
  pipeline::ReferenceTrack ref;
  pipeline::InitialState init;
  double t_end = 0.0;
  double scale_ref = 0.0;  // reference path / CAN distance over the slice
};

Slice loadSlice() {
  Slice s;
  s.rig = pipeline::loadInertialGnssRig(rigPath("comma2k19.yaml"));
  s.imu = io::readComma2k19Imu(test::dataPath(kComma + "imu.csv"), io::Comma2k19Gyro::kBiasCorrected);
  s.odo = io::comma2k19Odometer(io::readComma2k19CanSpeed(test::dataPath(kComma + "can_speed.csv")));
  const auto gt = io::comma2k19GroundTruthToEnu(io::readComma2k19GroundTruth(test::dataPath(kComma + "groundtruth_pose_ecef.csv")));
  for (const auto& g : gt.states) {
    s.ref.t.push_back(g.t);
    s.ref.p_w.push_back(g.p_w_b);
  }
  size_t k = 0;
  while (s.imu[k].t < gt.states.front().t || s.imu[k].t < s.odo.front().t) ++k;
  // Start at the first reference pose on or after the first usable IMU sample, exactly.
  size_t g = 0;
  while (gt.states[g].t < s.imu[k].t) ++g;
  s.init.t = gt.states[g].t;
  s.init.T_w_b.translation() = gt.states[g].p_w_b;
  s.init.T_w_b.linear() = gt.states[g].q_w_b.toRotationMatrix();
  s.init.v_w = gt.states[g].v_w;
  s.t_end = s.init.t + kSliceS;
  const io::LocalEnu enu(gt.origin);
  for (const auto& f : io::readComma2k19GnssFixes(test::dataPath(kComma + "gnss_ublox_fix.csv"))) {
    if (f.t < s.init.t || f.t > s.t_end) continue;
    const io::GnssFix gf = io::toGnssFix(f, s.rig.gnss_horizontal_sigma_m, s.rig.gnss_vertical_sigma_m);
    s.fixes.push_back({gf.t, enu.toEnu(io::Geodetic{gf.lat_deg, gf.lon_deg, gf.height_m}), gf.cov_enu});
  }
  double can = 0.0;
  for (size_t i = 1; i < s.odo.size(); ++i) {
    const double a = std::max(s.odo[i - 1].t, s.init.t), b = std::min(s.odo[i].t, s.t_end);
    if (b > a) can += 0.5 * (s.odo[i - 1].speed + s.odo[i].speed) * (b - a);
  }
  s.scale_ref = s.ref.pathLength(s.init.t, s.t_end) / can;
  return s;
}

}  // namespace

TEST_CASE("comma2k19 20 s: IMU+odometer+GNSS window beats the raw u-blox fixes and recovers the wheel-speed scale",
          "[pipeline][data]") {
  const Slice s = loadSlice();
  REQUIRE(s.fixes.size() > 150);  // 10 Hz over 20 s

  std::vector<double> ft;
  std::vector<Eigen::Vector3d> fp;
  for (const auto& f : s.fixes) {
    ft.push_back(f.t);
    fp.push_back(f.p_w);
  }
  const auto raw = pipeline::positionError(ft, fp, s.ref, true);

  pipeline::RunOptions ro;
  ro.use_odometer = true;
  ro.use_gnss = true;
  ro.t_end = s.t_end;
  const auto res = pipeline::runInertialGnss(s.rig, s.init, s.imu, s.odo, s.fixes, ro);
  REQUIRE(res.failed_solves == 0);
  // Every fix whose validity time (stamp - latency) falls between the first keyframe and the
  // last IMU sample used becomes a factor; the others are outside the estimated interval.
  double t_imu_last = s.init.t;
  for (const auto& m : s.imu)
    if (m.t <= s.t_end) t_imu_last = m.t;
  int expected = 0;
  for (const auto& f : s.fixes) {
    const double tv = f.t - s.rig.gnss_latency_s;
    if (tv >= s.init.t && tv <= t_imu_last) ++expected;
  }
  REQUIRE(res.gnss_factors == expected);
  std::vector<double> kt;
  std::vector<Eigen::Vector3d> kp;
  for (const auto& k : res.smoothed) {
    kt.push_back(k.t);
    kp.push_back(k.p_w_b);
  }
  REQUIRE(kt.size() >= 35);  // one keyframe per 0.5 s
  const auto ate = pipeline::positionError(kt, kp, s.ref, true);
  const double scale = res.smoothed.back().odom_scale;
  INFO("ATE RMSE " << ate.rmse_m << " m vs raw fixes " << raw.rmse_m << " m; scale " << scale << " vs reference "
                   << s.scale_ref);
  // Fusion must be better than the fixes it is fed, both aligned the same way (SE(3) Umeyama):
  // this is the criterion, no margin is needed for a strict comparison of two errors.
  CHECK(ate.rmse_m < raw.rmse_m);
  // Scale: the reference implies ~1.0085 (CAN distance 0.8 % short). 0.4 % is half of that
  // offset, so an estimator that did not move the scale from its initial 1.0 fails; it is 4x
  // what 20 s of 0.3 m-scatter fixes over ~280 m constrain (~0.1 %), leaving room for the
  // fixes' along-track latency residual.
  CHECK(std::abs(scale - 1.0) > 0.004);
  CHECK(std::abs(scale / s.scale_ref - 1.0) < 0.004);
}

TEST_CASE("comma2k19 20 s: without GNSS the IMU+odometer trajectory drifts, GNSS halves its aligned error at least", "[pipeline][data]") {
  const Slice s = loadSlice();
  pipeline::RunOptions ro;
  ro.use_odometer = true;
  ro.use_gnss = false;
  ro.t_end = s.t_end;
  const auto res = pipeline::runInertialGnss(s.rig, s.init, s.imu, s.odo, s.fixes, ro);
  REQUIRE(res.gnss_factors == 0);
  // Without GNSS the scale has nothing to learn from but its prior: it must stay within the
  // prior's 1 sigma (0.05) of 1 -- a scale moving by more would be fitting noise.
  CHECK(std::abs(res.smoothed.back().odom_scale - 1.0) < s.rig.init_odom_scale_sigma);
  // Dead reckoning accumulates the 0.85 % scale error (2.4 m along track over ~280 m) and the
  // attitude/bias drift, which an SE(3) alignment cannot remove (they grow with time); the
  // GNSS-aided run is held to the fixes. Compare the aligned ATE of both runs: the aided one
  // must be smaller by at least 2x (the full 60 s run gives 0.20 m against 3.6 m, 18x).
  auto ate = [&](const pipeline::InertialGnssResult& r) {
    std::vector<double> t;
    std::vector<Eigen::Vector3d> p;
    for (const auto& k : r.smoothed) {
      t.push_back(k.t);
      p.push_back(k.p_w_b);
    }
    return pipeline::positionError(t, p, s.ref, true).rmse_m;
  };
  ro.use_gnss = true;
  const auto aided = pipeline::runInertialGnss(s.rig, s.init, s.imu, s.odo, s.fixes, ro);
  const double dead_reckoning_ate = ate(res), aided_ate = ate(aided);
  INFO("aligned ATE: dead reckoning " << dead_reckoning_ate << " m, GNSS-aided " << aided_ate << " m");
  CHECK(2.0 * aided_ate < dead_reckoning_ate);
}

TEST_CASE("rig reader: a missing key is a ConfigError naming the file, the line and the full key", "[pipeline]") {
  const std::string src = rigPath("comma2k19.yaml");
  std::ifstream in(src);
  REQUIRE(in);
  const auto dir = std::filesystem::temp_directory_path() / "raillomer_test_inertial_gnss";
  std::filesystem::create_directories(dir);
  const std::string bad = (dir / "no_latency.yaml").string();
  {
    std::ofstream out(bad);
    std::string line;
    while (std::getline(in, line))
      if (line.find("latency_s:") == std::string::npos) out << line << "\n";
  }
  try {
    pipeline::loadInertialGnssRig(bad);
    FAIL("no ConfigError for a rig file without gnss.latency_s");
  } catch (const ConfigError& e) {
    INFO(e.what());
    CHECK(e.file() == bad);
    CHECK(e.key() == "gnss.latency_s");
    CHECK(e.line() > 0);
  }
  std::filesystem::remove_all(dir);
}
