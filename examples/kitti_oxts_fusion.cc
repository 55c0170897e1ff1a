// Run 3 of issue 6: KITTI raw drive 0027 (471 s, 3.7 km, = odometry seq 00) through the
// inertial/GNSS sliding window (pipeline/inertial_gnss.h): the synced 10 Hz OXTS IMU + the
// forward speed vf (odometer) + GNSS fixes decimated to one every --fix-interval-s (10 s), and
// the same with a --outage-s (60 s) outage in the middle. Baseline: 2-D dead reckoning with vf
// and the body yaw rate wz, restarted from the OXTS state (position, yaw) at every used fix.
//
//   kitti_oxts_fusion [--config FILE] [--data DIR] [--fix-interval-s S (10)] [--outage-s S (60)]
//                     [--outage-centre-s S (s after t0; default the middle of the drive)]
//                     [--gap-bridge hermite|linear (hermite)]
//                     diagnostics of the bridge: [--slope-samples N (2)] [--hermite-accel 0|1 (0)]
//
// Initialization: the first keyframe starts from the OXTS state at the first frame with a GPS
// solution (frames 0-13 are filled in), with the prior sigmas of the rig file. Errors are
// against every OXTS position that is a measurement (posmode/velmode/orimode != -1) at a
// keyframe time (keyframes fall on OXTS frames), in W without alignment (the fixes and the
// reference are the same OXTS solution, so W is shared), horizontal (2-D, what the baseline
// estimates) and for the estimator also 3-D.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "raillomer/factors/preintegrated_imu_odom.h"
#include "raillomer/graph/errors.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/gap_bridge.h"
#include "raillomer/io/kitti_oxts.h"
#include "raillomer/pipeline/inertial_gnss.h"

using namespace raillomer;

namespace {

const char* stringArg(int argc, char** argv, const char* name, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  return fallback;
}

struct Stats {
  double rmse = 0.0, max = 0.0;
  int n = 0;
};
Stats stats(const std::vector<double>& e) {
  Stats s;
  for (double x : e) {
    s.rmse += x * x;
    s.max = std::max(s.max, x);
  }
  s.n = static_cast<int>(e.size());
  s.rmse = e.empty() ? NAN : std::sqrt(s.rmse / e.size());
  return s;
}
double yawOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d R = q.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

// The smoothed keyframe trajectory at every IMU sample: each sample between keyframes k and k+1
// is predicted from keyframe k's estimate (pose, velocity, biases) through the IMU preintegration
// to that sample (<= one keyframe interval of inertial prediction; the odometer is not needed).
std::vector<std::pair<double, Eigen::Vector3d>> densify(const std::vector<pipeline::KeyframeEstimate>& kfs,
                                                        const std::vector<io::ImuSample>& imu,
                                                        const factors::ImuOdomParams& rig_params) {
  factors::ImuOdomParams params = rig_params;
  params.use_odometer = false;
  const Eigen::Vector3d g_w(0.0, 0.0, params.gravity_mps2);
  std::vector<std::pair<double, Eigen::Vector3d>> out;
  size_t s = 0;
  for (size_t k = 0; k < kfs.size(); ++k) {
    const auto& e = kfs[k];
    const double t_next = k + 1 < kfs.size() ? kfs[k + 1].t : imu.back().t + 1.0;
    while (s < imu.size() && imu[s].t < e.t - 1e-6) ++s;
    if (s >= imu.size()) break;
    factors::PreintegratedImuOdom::Vector6d b;
    b << e.accel_bias, e.gyro_bias;
    factors::PreintegratedImuOdom pre(params, b, 1.0, imu[s].accel_b, imu[s].gyro_b, 0.0);
    out.emplace_back(imu[s].t, e.p_w_b);
    for (size_t i = s + 1; i < imu.size() && imu[i].t < t_next - 1e-6; ++i) {
      pre.integrate(imu[i].t - imu[i - 1].t, imu[i].accel_b, imu[i].gyro_b, 0.0);
      const double dt = pre.deltaT();
      out.emplace_back(imu[i].t, e.p_w_b + e.v_w * dt - 0.5 * g_w * dt * dt + e.q_w_b * pre.alpha());
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--help") == 0) {
      std::printf("usage: kitti_oxts_fusion [--config FILE] [--data DIR] [--fix-interval-s S (10)] [--outage-s S (60)]\n"
                  "  [--outage-centre-s S (s after t0; default: the middle of the drive)] [--gap-bridge hermite|linear]\n"
                  "  diagnostics of the bridge: [--slope-samples N (2)] [--hermite-accel 0|1 (0)]\n"
                  "  default config %s/rigs/kitti_0027.yaml\n  default data %s/kitti_raw_2011_10_03_drive_0027_oxts_sync\n",
                  RAILLOMER_CONFIG_DIR, RAILLOMER_SHARED_DATA);
      return 0;
    }
  const std::string config_path =
      stringArg(argc, argv, "--config", (std::string(RAILLOMER_CONFIG_DIR) + "/rigs/kitti_0027.yaml").c_str());
  const std::string data_dir = stringArg(
      argc, argv, "--data", (std::string(RAILLOMER_SHARED_DATA) + "/kitti_raw_2011_10_03_drive_0027_oxts_sync").c_str());
  const double fix_interval_s = std::atof(stringArg(argc, argv, "--fix-interval-s", "10"));
  const double outage_s = std::atof(stringArg(argc, argv, "--outage-s", "60"));
  const std::string gap_bridge = stringArg(argc, argv, "--gap-bridge", "hermite");
  if (gap_bridge != "hermite" && gap_bridge != "linear") {
    std::fprintf(stderr, "kitti_oxts_fusion: --gap-bridge must be hermite or linear, got '%s'\n", gap_bridge.c_str());
    return 2;
  }
  if (!(fix_interval_s > 0.0) || outage_s < 0.0) {
    std::fprintf(stderr, "kitti_oxts_fusion: --fix-interval-s must be > 0 and --outage-s >= 0\n");
    return 2;
  }
  pipeline::InertialGnssRig rig;
  try {
    rig = pipeline::loadInertialGnssRig(config_path);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "kitti_oxts_fusion: %s\n", e.what());
    return 2;
  }
  io::KittiOxtsLog log;
  io::KittiOxtsGroundTruth gt;
  try {
    log = io::readKittiOxts(data_dir + "/oxts");
    gt = io::kittiOxtsToGroundTruth(log, io::kittiOxtsFirstFixOrigin(log));
  } catch (const io::DataError& e) {
    std::fprintf(stderr, "kitti_oxts_fusion: %s\n", e.what());
    return 1;
  }
  const io::LocalEnu enu(gt.origin);
  const size_t n = log.frames.size();
  std::vector<io::ImuSample> imu;
  std::vector<io::OdometerSample> odo;
  // Filled-in frames (mode -1) are not measurements (SOURCE.md check 3): they are left out of
  // the IMU and odometer streams. --gap-bridge hermite (default) fills each gap with synthetic
  // samples on the cubic Hermite through the measured samples around it and their neighbours'
  // slopes (io/gap_bridge.h); linear leaves one trapezoid step over up to 1.6 s.
  int masked = 0;
  for (const auto& f : log.frames) {
    if (f.anyFilledIn()) {
      ++masked;
      continue;
    }
    imu.push_back(io::kittiOxtsImu(f));
    odo.push_back(io::kittiOxtsForwardSpeed(f));
  }
  io::GapBridgeReport bridged;
  if (gap_bridge == "hermite") {
    io::GapBridgeOptions bo;  // a gap: a step > 0.15 s (the stamps are 0.08-0.12 s apart)
    bo.slope_samples = std::atoi(stringArg(argc, argv, "--slope-samples", "2"));
    bo.hermite_accel = std::atoi(stringArg(argc, argv, "--hermite-accel", "0")) != 0;
    try {
      imu = io::bridgeImuGaps(imu, bo, &bridged);
      odo = io::bridgeOdometerGaps(odo, bo);
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "kitti_oxts_fusion: %s\n", e.what());
      return 2;
    }
  }
  size_t s0 = 0;
  while (s0 < n && (log.frames[s0].anyFilledIn() || log.frames[s0].oxts.posmode <= 0)) ++s0;
  const double t0 = log.frames.at(s0).t;
  pipeline::InitialState init;
  init.t = t0;
  init.T_w_b.translation() = gt.states[s0].state.p_w_b;
  init.T_w_b.linear() = gt.states[s0].state.q_w_b.toRotationMatrix();
  init.v_w = gt.states[s0].state.v_w;

  // Reference: the measured OXTS positions (filled-in frames masked) by time.
  pipeline::ReferenceTrack ref;
  std::vector<bool> measured(n, false);
  for (size_t k = 0; k < n; ++k) {
    measured[k] = !gt.states[k].filled_in;
    if (measured[k]) {
      ref.t.push_back(log.frames[k].t);
      ref.p_w.push_back(gt.states[k].state.p_w_b);
    }
  }
  auto frameAt = [&](double t) {  // index of the frame stamped t (keyframes fall on frames)
    const auto it = std::lower_bound(log.frames.begin(), log.frames.end(), t - 1e-6,
                                     [](const io::KittiOxtsFrame& f, double x) { return f.t < x; });
    return static_cast<size_t>(it - log.frames.begin());
  };

  // Decimated fixes: the first frame with a GPS solution at or after t0 + m * interval.
  std::vector<size_t> fix_frames;
  double next = t0;
  for (size_t k = s0; k < n; ++k) {
    if (log.frames[k].t + 1e-9 < next) continue;
    if (!io::kittiOxtsGnssFix(log.frames[k], rig.gnss_vertical_sigma_m / rig.gnss_horizontal_sigma_m)) continue;
    fix_frames.push_back(k);
    next += fix_interval_s * std::ceil((log.frames[k].t + 1e-9 - next) / fix_interval_s + 1e-12);
    if (next <= log.frames[k].t) next += fix_interval_s;
  }
  const double t_end = log.frames.back().t;
  // The outage is centred in the drive unless --outage-centre-s (s after t0) says otherwise.
  const double centre_arg = std::atof(stringArg(argc, argv, "--outage-centre-s", "-1"));
  const double t_mid = centre_arg >= 0.0 ? t0 + centre_arg : 0.5 * (t0 + t_end);
  const double out_a = t_mid - 0.5 * outage_s, out_b = t_mid + 0.5 * outage_s;
  auto makeFixes = [&](bool outage, std::vector<size_t>* used) {
    std::vector<pipeline::GnssFixEnu> out;
    for (size_t k : fix_frames) {
      const double t = log.frames[k].t;
      if (outage && t >= out_a && t <= out_b) continue;
      const auto f = io::kittiOxtsGnssFix(log.frames[k], rig.gnss_vertical_sigma_m / rig.gnss_horizontal_sigma_m);
      pipeline::GnssFixEnu e;
      e.t = t;
      e.p_w = enu.toEnu(io::Geodetic{f->lat_deg, f->lon_deg, f->height_m});
      e.cov_w = Eigen::Vector3d(rig.gnss_horizontal_sigma_m * rig.gnss_horizontal_sigma_m,
                                rig.gnss_horizontal_sigma_m * rig.gnss_horizontal_sigma_m,
                                rig.gnss_vertical_sigma_m * rig.gnss_vertical_sigma_m).asDiagonal();
      out.push_back(e);
      used->push_back(k);
    }
    return out;
  };

  // Baseline: 2-D dead reckoning (vf, wz), trapezoid, restarted at every used fix frame.
  auto baseline = [&](const std::vector<size_t>& used) {
    std::vector<Eigen::Vector2d> p(n, Eigen::Vector2d::Zero());
    size_t u = 0;
    double yaw = 0.0;
    for (size_t k = s0; k < n; ++k) {
      const bool restart = k == s0 || (u < used.size() && used[u] == k);
      if (restart) {
        p[k] = gt.states[k].state.p_w_b.head<2>();
        yaw = yawOf(gt.states[k].state.q_w_b);
        if (u < used.size() && used[u] == k) ++u;
        continue;
      }
      const double dt = log.frames[k].t - log.frames[k - 1].t;
      const double w = 0.5 * (log.frames[k].oxts.gyro_b_rad_s.z() + log.frames[k - 1].oxts.gyro_b_rad_s.z());
      const double v = 0.5 * (log.frames[k].oxts.v_level_m_s.x() + log.frames[k - 1].oxts.v_level_m_s.x());
      const double yaw_mid = yaw + 0.5 * w * dt;
      p[k] = p[k - 1] + v * dt * Eigen::Vector2d(std::cos(yaw_mid), std::sin(yaw_mid));
      yaw += w * dt;
    }
    return p;
  };

  std::printf("kitti_oxts_fusion: rig %s (%s)\n  data %s\n", rig.name.c_str(), config_path.c_str(), data_dir.c_str());
  std::printf("  frames %zu..%zu (%.1f s, reference path %.1f m); keyframes every %.1f s, window %d; init from the "
              "OXTS state at frame %zu\n",
              s0, n - 1, t_end - t0, ref.pathLength(t0, t_end), rig.keyframe_interval_s, rig.window_keyframes, s0);
  std::printf("  fixes: one every %.0f s (%zu); outage [%.1f, %.1f] s after t0 (%.1f m driven); %d filled-in frames "
              "masked out of the IMU/odometer streams and the reference\n", fix_interval_s,
              fix_frames.size(), out_a - t0, out_b - t0, outage_s > 0 ? ref.pathLength(out_a, out_b) : 0.0, masked);
  std::printf("  gap bridge: %s (%d gaps, %.1f s, %d synthetic IMU samples%s)\n\n", gap_bridge.c_str(), bridged.gaps,
              bridged.bridged_s, bridged.samples_added,
              gap_bridge == "hermite" ? "; gyro and speed on the Hermite, accelerometer on the straight line" : "");

  struct Config {
    const char* name;
    bool odo, outage;
  };
  const Config configs[] = {{"IMU+ODO+GNSS", true, false},
                            {"IMU+GNSS", false, false},
                            {"IMU+ODO+GNSS outage", true, true},
                            {"IMU+GNSS outage", false, true}};
  std::printf("  %-20s %5s %14s %14s %12s %17s %16s %9s\n", "configuration", "fixes", "2-D RMSE/MAX", "3-D RMSE/MAX",
              "baseline 2-D", "outage-end err", "baseline end", "ms/upd");
  for (const auto& c : configs) {
    if (c.outage && outage_s <= 0.0) continue;
    std::vector<size_t> used;
    const auto fixes = makeFixes(c.outage, &used);
    pipeline::RunOptions ro;
    ro.use_odometer = c.odo;
    ro.use_gnss = true;
    pipeline::InertialGnssResult res;
    try {
      res = pipeline::runInertialGnss(rig, init, imu, odo, fixes, ro);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "kitti_oxts_fusion: %s: %s\n", c.name, e.what());
      return 1;
    }
    const auto base = baseline(used);
    std::vector<double> e2, e3, b2;
    for (const auto& k : res.smoothed) {
      const size_t f = frameAt(k.t);
      if (f >= n || !measured[f]) continue;
      const Eigen::Vector3d r = gt.states[f].state.p_w_b;
      e2.push_back((k.p_w_b - r).head<2>().norm());
      e3.push_back((k.p_w_b - r).norm());
      b2.push_back((base[f] - r.head<2>()).norm());
    }
    const Stats s2 = stats(e2), s3 = stats(e3), sb = stats(b2);
    // Every measured OXTS position: the keyframes densified to all IMU samples (= frames).
    std::vector<double> a2, a3, ab2;
    for (const auto& [t, p] : densify(res.smoothed, imu, rig.imu)) {
      const size_t f = frameAt(t);
      if (f >= n || !measured[f] || std::abs(log.frames[f].t - t) > 1e-6) continue;
      const Eigen::Vector3d r = gt.states[f].state.p_w_b;
      a2.push_back((p - r).head<2>().norm());
      a3.push_back((p - r).norm());
      ab2.push_back((base[f] - r.head<2>()).norm());
    }
    const Stats d2 = stats(a2), d3 = stats(a3), db = stats(ab2);
    char end_est[48] = "-", end_base[48] = "-";
    if (c.outage) {
      // Online estimate at the last keyframe inside the outage, and the baseline at that frame.
      const pipeline::KeyframeEstimate* end = nullptr;
      for (const auto& k : res.online)
        if (k.t <= out_b) end = &k;
      const size_t f = end ? frameAt(end->t) : n;
      if (f < n) {
        const Eigen::Vector3d r = gt.states[f].state.p_w_b;
        std::snprintf(end_est, sizeof end_est, "%.2f m (%.1f s)", (end->p_w_b - r).head<2>().norm(), end->t - out_a);
        std::snprintf(end_base, sizeof end_base, "%.2f m", (base[f] - r.head<2>()).norm());
      }
    }
    const double mean_ms = std::accumulate(res.update_time_ms.begin(), res.update_time_ms.end(), 0.0) /
                           std::max<size_t>(1, res.update_time_ms.size());
    std::printf("  %-20s %5d %6.3f/%6.3f m %6.3f/%6.3f m %5.3f/%5.2f m %17s %16s %5.2f\n", c.name, res.gnss_factors,
                s2.rmse, s2.max, s3.rmse, s3.max, sb.rmse, sb.max, end_est, end_base, mean_ms);
    std::printf("  %-20s %5s %6.3f/%6.3f m %6.3f/%6.3f m %5.3f/%5.2f m   (all %d measured OXTS frames)\n", "",
                "", d2.rmse, d2.max, d3.rmse, d3.max, db.rmse, db.max, d2.n);
    if (res.failed_solves > 0) std::printf("  note: %s: %d solves unusable\n", c.name, res.failed_solves);
    if (c.odo) std::printf("  %s: odometer scale at the end %.5f (vf needs none: expect 1)\n", c.name,
                           res.smoothed.back().odom_scale);
  }
  std::printf("  (errors at %s keyframes (first line) and at every measured OXTS frame (second line, keyframes\n"
              "   densified by IMU prediction) against the OXTS positions, in W without alignment;\n"
              "   outage-end err: online horizontal error at the last keyframe inside the outage (time into it))\n",
              "the");
  return 0;
}
