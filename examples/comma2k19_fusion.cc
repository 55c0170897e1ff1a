// Run 2 of issue 6: the comma2k19 RAV4 highway segment (60 s, 1.01 km) through the inertial/GNSS
// sliding window (pipeline/inertial_gnss.h): EON IMU + CAN wheel speed (odometer, with the scale
// state) + u-blox fixes, with marginalization; and a GNSS outage in the middle, with and without
// the odometer. Prints one table of every configuration with the raw u-blox fixes beside it.
//
//   comma2k19_fusion [--config FILE] [--data DIR] [--outage-s S (30)] [--duration-s S (0 = all)]
//
// Initialization: the first keyframe starts from the reference pose and velocity at t0 (biases
// 0, scale 1), with the prior sigmas of the rig file. Errors are against the reference poses
// (comma's fused estimate of the camera, SOURCE.md), interpolated at the keyframe times.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "raillomer/graph/errors.h"
#include "raillomer/io/comma2k19.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/geodesy.h"
#include "raillomer/pipeline/inertial_gnss.h"

using namespace raillomer;

namespace {

const char* stringArg(int argc, char** argv, const char* name, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  return fallback;
}

struct RunRow {
  std::string name;
  pipeline::PositionErrorStats ate, raw;
  double scale = NAN;
  double drift_m = NAN, drift_percent = NAN;
  double mean_ms = 0.0, max_ms = 0.0;
  int gnss = 0;
};

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--help") == 0) {
      std::printf("usage: comma2k19_fusion [--config FILE] [--data DIR] [--outage-s S (30)] [--duration-s S (0 = all)]\n"
                  "  default config %s/rigs/comma2k19.yaml\n  default data %s/comma2k19_rav4_highway_imu_can_gnss_60s\n",
                  RAILLOMER_CONFIG_DIR, RAILLOMER_SHARED_DATA);
      return 0;
    }
  const std::string config_path =
      stringArg(argc, argv, "--config", (std::string(RAILLOMER_CONFIG_DIR) + "/rigs/comma2k19.yaml").c_str());
  const std::string data_dir = stringArg(
      argc, argv, "--data", (std::string(RAILLOMER_SHARED_DATA) + "/comma2k19_rav4_highway_imu_can_gnss_60s").c_str());
  const double outage_s = std::atof(stringArg(argc, argv, "--outage-s", "30"));
  const double duration_s = std::atof(stringArg(argc, argv, "--duration-s", "0"));

  pipeline::InertialGnssRig rig;
  try {
    rig = pipeline::loadInertialGnssRig(config_path);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "comma2k19_fusion: %s\n", e.what());
    return 2;
  }
  std::vector<io::ImuSample> imu;
  std::vector<io::OdometerSample> odo;
  std::vector<io::Comma2k19Fix> ublox;
  io::Comma2k19GroundTruthEnu gt;
  try {
    imu = io::readComma2k19Imu(data_dir + "/csv/imu.csv", io::Comma2k19Gyro::kBiasCorrected);
    odo = io::comma2k19Odometer(io::readComma2k19CanSpeed(data_dir + "/csv/can_speed.csv"));
    ublox = io::readComma2k19GnssFixes(data_dir + "/csv/gnss_ublox_fix.csv");
    gt = io::comma2k19GroundTruthToEnu(io::readComma2k19GroundTruth(data_dir + "/csv/groundtruth_pose_ecef.csv"));
  } catch (const io::DataError& e) {
    std::fprintf(stderr, "comma2k19_fusion: %s\n", e.what());
    return 1;
  }
  const io::LocalEnu enu(gt.origin);
  pipeline::ReferenceTrack ref;
  for (const auto& s : gt.states) {
    ref.t.push_back(s.t);
    ref.p_w.push_back(s.p_w_b);
  }
  // Start: the first IMU sample inside the reference and the odometer spans.
  size_t s0 = 0;
  while (s0 < imu.size() && (imu[s0].t < ref.t.front() || imu[s0].t < odo.front().t)) ++s0;
  const double t0 = imu.at(s0).t;
  const double t_last = std::min({ref.t.back(), odo.back().t, imu.back().t});
  const double t_end = duration_s > 0.0 ? std::min(t_last, t0 + duration_s) : t_last;
  size_t g = 0;
  while (g + 2 < gt.states.size() && gt.states[g + 1].t < t0) ++g;
  const auto& ga = gt.states[g];
  const auto& gb = gt.states[g + 1];
  const double u = (t0 - ga.t) / (gb.t - ga.t);
  pipeline::InitialState init;
  init.t = t0;
  init.T_w_b.translation() = ga.p_w_b + u * (gb.p_w_b - ga.p_w_b);
  init.T_w_b.linear() = ga.q_w_b.slerp(u, gb.q_w_b).toRotationMatrix();
  init.v_w = ga.v_w + u * (gb.v_w - ga.v_w);

  std::vector<pipeline::GnssFixEnu> fixes;
  for (const auto& f : ublox) {
    if (f.t < t0 || f.t > t_end) continue;
    const io::GnssFix gf = io::toGnssFix(f, rig.gnss_horizontal_sigma_m, rig.gnss_vertical_sigma_m);
    pipeline::GnssFixEnu e;
    e.t = gf.t;
    e.p_w = enu.toEnu(io::Geodetic{gf.lat_deg, gf.lon_deg, gf.height_m});
    e.cov_w = gf.cov_enu;
    fixes.push_back(e);
  }
  // Raw-fix baselines (aligned the same way as the estimates), at the stamps and latency-corrected.
  std::vector<double> ft, ft_corr;
  std::vector<Eigen::Vector3d> fp;
  for (const auto& f : fixes) {
    ft.push_back(f.t);
    ft_corr.push_back(f.t - rig.gnss_latency_s);
    fp.push_back(f.p_w);
  }
  const auto raw = pipeline::positionError(ft, fp, ref, true);
  const auto raw_corr = pipeline::positionError(ft_corr, fp, ref, true);

  // Odometer scale the reference implies over the run: reference path / CAN distance.
  double can_dist = 0.0;
  for (size_t k = 1; k < odo.size(); ++k) {
    const double a = std::max(odo[k - 1].t, t0), b = std::min(odo[k].t, t_end);
    if (b > a) can_dist += 0.5 * (odo[k - 1].speed + odo[k].speed) * (b - a);
  }
  const double path = ref.pathLength(t0, t_end);
  const double scale_ref = path / can_dist;

  // Outage in the middle: fixes valid inside [t_mid - outage/2, t_mid + outage/2] are dropped.
  const double t_mid = 0.5 * (t0 + t_end);
  const double out_a = t_mid - 0.5 * outage_s, out_b = t_mid + 0.5 * outage_s;
  std::vector<pipeline::GnssFixEnu> fixes_outage;
  for (const auto& f : fixes) {
    const double tv = f.t - rig.gnss_latency_s;
    if (tv < out_a || tv > out_b) fixes_outage.push_back(f);
  }
  const double outage_path = outage_s > 0.0 ? ref.pathLength(out_a, out_b) : 0.0;

  std::printf("comma2k19_fusion: rig %s (%s)\n  data %s\n", rig.name.c_str(), config_path.c_str(), data_dir.c_str());
  std::printf("  %.1f s from t0 = %.3f (boot), reference path %.1f m, CAN distance %.1f m -> implied scale %.4f\n",
              t_end - t0, t0, path, can_dist, scale_ref);
  std::printf("  keyframes every %.2f s, window %d; init from the reference state at t0; %zu u-blox fixes\n",
              rig.keyframe_interval_s, rig.window_keyframes, fixes.size());
  std::printf("  raw u-blox fixes, SE(3)-aligned: RMSE %.3f m MAX %.3f m at their stamps; RMSE %.3f m MAX %.3f m "
              "with the %.3f s latency removed\n",
              raw.rmse_m, raw.max_m, raw_corr.rmse_m, raw_corr.max_m, rig.gnss_latency_s);
  if (outage_s > 0.0)
    std::printf("  outage: fixes valid in [%.1f, %.1f] s after t0 dropped (%zu left), %.1f m driven in it\n", out_a - t0,
                out_b - t0, fixes_outage.size(), outage_path);

  struct Config {
    const char* name;
    bool odo, gnss, outage;
  };
  const Config configs[] = {{"IMU+ODO+GNSS", true, true, false},
                            {"IMU+GNSS", false, true, false},
                            {"IMU+ODO+GNSS outage", true, true, true},
                            {"IMU+GNSS outage", false, true, true},
                            {"IMU+ODO (no GNSS)", true, false, false},
                            {"IMU only (no GNSS)", false, false, false}};
  std::vector<RunRow> rows;
  for (const auto& c : configs) {
    if (c.outage && outage_s <= 0.0) continue;
    pipeline::RunOptions ro;
    ro.use_odometer = c.odo;
    ro.use_gnss = c.gnss;
    ro.t_end = t_end;
    pipeline::InertialGnssResult res;
    try {
      res = pipeline::runInertialGnss(rig, init, imu, odo, c.outage ? fixes_outage : fixes, ro);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "comma2k19_fusion: %s: %s\n", c.name, e.what());
      return 1;
    }
    RunRow row;
    row.name = c.name;
    row.gnss = res.gnss_factors;
    std::vector<double> t;
    std::vector<Eigen::Vector3d> p;
    for (const auto& k : res.smoothed) {
      t.push_back(k.t);
      p.push_back(k.p_w_b);
    }
    row.ate = pipeline::positionError(t, p, ref, true);
    row.raw = raw;
    if (c.odo) row.scale = res.smoothed.back().odom_scale;
    if (c.outage) {
      // Drift over the outage from the online (real-time) estimates: the change of the error
      // between the last keyframe before the outage and the last keyframe inside it.
      const pipeline::KeyframeEstimate* before = nullptr;
      const pipeline::KeyframeEstimate* end = nullptr;
      for (const auto& k : res.online) {
        if (k.t <= out_a) before = &k;
        if (k.t <= out_b) end = &k;
      }
      Eigen::Vector3d ra, rb;
      if (before && end && ref.interpolate(before->t, &ra) && ref.interpolate(end->t, &rb)) {
        row.drift_m = ((end->p_w_b - rb) - (before->p_w_b - ra)).norm();
        row.drift_percent = 100.0 * row.drift_m / ref.pathLength(before->t, end->t);
        const Eigen::Vector3d d = (end->p_w_b - rb) - (before->p_w_b - ra);
        std::printf("  %s: outage drift E %.2f N %.2f U %.2f m over %.1f s; gyro bias at its start (%.2e, %.2e, %.2e) "
                    "rad/s, accel bias (%.3f, %.3f, %.3f) m/s^2\n",
                    c.name, d.x(), d.y(), d.z(), end->t - before->t, before->gyro_bias.x(), before->gyro_bias.y(),
                    before->gyro_bias.z(), before->accel_bias.x(), before->accel_bias.y(), before->accel_bias.z());
      }
    }
    row.mean_ms = std::accumulate(res.update_time_ms.begin(), res.update_time_ms.end(), 0.0) /
                  std::max<size_t>(1, res.update_time_ms.size());
    for (double ms : res.update_time_ms) row.max_ms = std::max(row.max_ms, ms);
    rows.push_back(row);
    if (res.failed_solves > 0) std::printf("  note: %s: %d solves unusable\n", c.name, res.failed_solves);
  }
  std::printf("\n  %-22s %6s %10s %9s %14s %10s %9s %11s %9s\n", "configuration", "fixes", "ATE RMSE", "ATE MAX",
              "raw fix RMSE", "scale", "drift m", "drift %", "ms/upd");
  for (const auto& r : rows) {
    char scale[32] = "-", drift[32] = "-", driftp[32] = "-";
    if (!std::isnan(r.scale)) std::snprintf(scale, sizeof scale, "%.4f", r.scale);
    if (!std::isnan(r.drift_m)) std::snprintf(drift, sizeof drift, "%.2f", r.drift_m);
    if (!std::isnan(r.drift_percent)) std::snprintf(driftp, sizeof driftp, "%.2f", r.drift_percent);
    std::printf("  %-22s %6d %8.3f m %7.3f m %6.3f/%.3f m %10s %9s %11s %5.2f (max %.1f)\n", r.name.c_str(), r.gnss,
                r.ate.rmse_m, r.ate.max_m, raw.rmse_m, raw_corr.rmse_m, scale, drift, driftp, r.mean_ms, r.max_ms);
  }
  std::printf("  (ATE: SE(3)-aligned keyframe positions against the reference; raw fix RMSE: stamps / latency removed;\n"
              "   scale: last keyframe, reference implies %.4f; drift: online estimate, change of the error over the "
              "outage)\n", scale_ref);
  return 0;
}
