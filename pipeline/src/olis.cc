// OLIS streaming sliding-window estimator (olis.h).
#include "raillomer/pipeline/olis.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <future>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include <unistd.h>  // getpid: the map spool file is per process

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "nav_state_blocks.h"
#include "raillomer/factors/cross_level.h"
#include "raillomer/factors/heading.h"
#include "raillomer/factors/imu_odom_factor.h"
#include "raillomer/factors/preintegrated_imu_odom.h"
#include "raillomer/factors/rail_plane.h"
#include "raillomer/graph/errors.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/linear_factor.h"
#include "raillomer/graph/manifold.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/robust_kernel.h"
#include "raillomer/graph/sliding_window.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/thread_pool.h"
#include "raillomer/graph/values.h"
#include "raillomer/lidar/correspondence.h"
#include "raillomer/lidar/degeneracy.h"
#include "raillomer/lidar/deskew.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/local_map.h"
#include "raillomer/lidar/preprocess.h"
#include "raillomer/lidar/registration.h"
#include "raillomer/lidar/voxel.h"
#include "raillomer/pipeline/olis_map.h"
#include "raillomer/rail/rail_extractor.h"

namespace raillomer::pipeline {
namespace {

using Clock = std::chrono::steady_clock;
using Vector6d = factors::PreintegratedImuOdom::Vector6d;

// Two times closer than this are the same instant (1 ns: the resolution of the file formats).
constexpr double kSameTimeS = 1e-9;
constexpr double kDegToRad = M_PI / 180.0;
// Coordinates of the W tangent [dp, R dtheta] that lidar.vertical_information_fraction gives back
// in full: the horizontal translation and the yaw (not the height, roll and pitch).
constexpr std::array<bool, 6> kKeepHorizontal{true, true, false, false, false, true};
// ... and that lidar.tilt_information_fraction gives back: the translation and the yaw.
constexpr std::array<bool, 6> kKeepTranslationYaw{true, true, true, false, false, true};
// lidar::marginalRows in the track's axes [along, left, up] and W's rotation: all but the along-track position.
constexpr std::array<bool, 6> kKeepAllButAlong{false, true, true, true, true, true};

// A linear prior with rows J (and zero offset) on the pose `key`, anchored at T: the LiDAR's
// registration prior and its marginal priors.
FactorPtr linearPosePrior(const char* name, Key key, const Eigen::Isometry3d& T, const Eigen::MatrixXd& J) {
  return std::make_shared<LinearFactor>(name, std::vector<Key>{key}, std::vector<ManifoldPtr>{manifolds::pose()},
                                        std::vector<Eigen::VectorXd>{poseToAmbient(T)}, J,
                                        Eigen::VectorXd::Zero(J.rows()), false);
}

// The whitened information of single-pose factors (the frame's LiDAR factors) at T.
lidar::Matrix6d informationAt(const std::vector<FactorPtr>& factors, const Eigen::Isometry3d& T) {
  lidar::PoseInformation pi;
  const Eigen::Matrix<double, 7, 1> x = poseToAmbient(T);
  const double* params[1] = {x.data()};
  for (const FactorPtr& f : factors) pi.addFactor(*f, params, 0);
  return pi.matrix();
}

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string timeString(double t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", t);
  return buf;
}

struct ImuOdoSample {
  double t = 0.0;
  Eigen::Vector3d acc_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_b = Eigen::Vector3d::Zero();
  double speed = 0.0;
};

// A state of the window with what OLIS keeps beside the graph.
struct StateInfo {
  double t = 0.0;
  bool keyframe = false;
  bool corridor = false;  // the frame's registration information is a corridor's
  // For the output map (keyframes only): deskewed points in L(t) and their intensities.
  std::vector<Eigen::Vector3f> points_l;
  std::vector<float> intensity;
};

// The position block [H^-1]_pp (W) of a registration's information H ([dp, dtheta], dp in W),
// when H is positive definite.
std::optional<Eigen::Matrix3d> positionCovarianceW(const Eigen::Matrix<double, 6, 6>& H) {
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0.0).all()) return std::nullopt;
  return Eigen::Matrix3d(ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity()).topLeftCorner<3, 3>());
}

// Standard deviation of the position in B that covariance claims: sqrt(diag(R^T P_w R)); zero
// without one (H not positive definite).
Eigen::Vector3d claimedPositionSigmaInB(const std::optional<Eigen::Matrix3d>& P_w, const Eigen::Matrix3d& R_w_b) {
  if (!P_w) return Eigen::Vector3d::Zero();
  return (R_w_b.transpose() * *P_w * R_w_b).diagonal().cwiseMax(0.0).cwiseSqrt();
}

}  // namespace

const char* registrationName(OlisScanReport::Registration r) {
  switch (r) {
    case OlisScanReport::Registration::kNoMap: return "no_map";
    case OlisScanReport::Registration::kFailed: return "failed";
    case OlisScanReport::Registration::kRejected: return "rejected";
    case OlisScanReport::Registration::kOk: return "ok";
  }
  return "unknown";
}

std::optional<Eigen::Isometry3d> trackMountingFor(const OlisConfig& config, const std::string& rig_name) {
  const auto it = config.rail.track_mountings.find(rig_name);
  if (it == config.rail.track_mountings.end()) return std::nullopt;
  return it->second;
}

struct Olis::Impl {
  Impl(const OlisConfig& c, const OlisRig& r);

  void process(const io::SensorMessage& m);
  void tryProcessFrames();
  bool frameReady(const io::LidarFrame& f) const;
  bool initialize(const io::LidarFrame& f);
  void processFrame(const io::LidarFrame& f);
  void trimBuffers();
  void finish();

  // Sensor access.
  double speedAt(double t) const;
  bool standing(double t0, double t1, const Eigen::Vector3d& v_w_t1) const;
  ImuOdoSample sampleAt(double t) const;  // IMU (interpolated) + speed at t
  std::vector<io::ImuSample> imuSpan(double t0, double t1) const;
  std::vector<io::OdometerSample> odoSpan(double t0, double t1) const;

  // LiDAR front end on one frame, deskewed to t1 with the given motion state.
  struct LidarResult {
    lidar::PreprocessedFrame deskewed;
    std::vector<Eigen::Vector3d> edges_l, planes_l;
    std::vector<Eigen::Vector3d> rails_l;  // rail-head points (rail.rail_points), down-sampled
    rail::RailDetection rail;
    bool has_rail = false;
  };
  LidarResult frontEnd(const io::LidarFrame& f, const Eigen::Quaterniond& q_w_b0, const Eigen::Vector3d& v_w0,
                       const Vector6d& bias, double scale, bool odometer_slipping, OlisFrameTiming* timing);
  // Feeds the IMU samples in (t0, t1] to the slip detector; true when any of them is flagged.
  bool detectSlip(double t0, double t1, const Eigen::Matrix3d& R_w_b, const Vector6d& bias, double scale);

  void addStateBlocks(std::uint64_t i, const Eigen::Isometry3d& T, const Eigen::Vector3d& v, const Vector6d& b,
                      double c);
  OlisStateEstimate readState(std::uint64_t i) const;
  void keyframeAndMap(std::uint64_t k, const LidarResult& lr);
  void marginalizeIfFull(OlisFrameTiming* timing);
  void finalizeState(std::uint64_t id);
  void progress(double t);

  OlisConfig config;
  // Scatter-matched weight of the window's edge/plane factors per axis of B (lidar.consistency_weight).
  Eigen::Vector3d lidar_consistency = Eigen::Vector3d::Ones();  // running mean of (correction / claimed)^2
  Eigen::Vector3d lidar_weight_b = Eigen::Vector3d::Ones();     // clamped, what the factors get
  int gated_in_a_row = 0;  // registrations rejected by the gate since the last accepted one
  void updateConsistencyWeight(const Eigen::Vector3d& dp_w, const std::optional<Eigen::Matrix3d>& P_w,
                               const Eigen::Matrix3d& R_w_b);
  OlisRig rig;
  factors::ImuOdomParams params;
  factors::ImuOdomParams params_slip;  // params with the forward speed all but dropped
  std::optional<WheelSlipDetector> slip_detector;
  std::optional<StraightTrackDetector> straight_detector;
  std::optional<TunnelDetector> tunnel_detector;  // lidar.vertical_information_when: outside_tunnels
  Eigen::Vector3d forward_b = Eigen::Vector3d::UnitX();  // the track's forward axis in B: R_b_o e_x
  lidar::FeatureWorkspace feature_workspace;  // scratch of extractFeatures, reused every frame
  ThreadPool pool;                            // lidar.threads: the front end's passes and the rail job
  Eigen::Isometry3d T_b_l, T_b_o;
  bool odo;
  std::optional<rail::RailExtractor> rail_extractor;

  std::deque<io::ImuSample> imu;
  std::deque<io::OdometerSample> odom;
  std::deque<io::LidarFrame> frames;

  std::unique_ptr<SlidingWindow> window;
  lidar::LocalMap local_map;
  lidar::LocalMap rail_map;  // rail-head points of the same keyframes (rail.rail_points), as edges
  std::unique_ptr<KeyframeMapSink> map_writer;
  std::map<std::uint64_t, StateInfo> info;
  bool is_initialized = false;
  std::uint64_t last_id = 0;
  Eigen::Isometry3d last_keyframe_pose = Eigen::Isometry3d::Identity();
  double last_keyframe_t = 0.0;
  bool stood_since_keyframe = false;  // every frame since the last keyframe (and it) was standing
  // The last rail.plane_baseline_states states' rail planes (has_rail false: none found), oldest
  // first: the rail-plane factor's partners. Only what the factor takes, not the rails' points.
  struct RecentRail {
    std::uint64_t id;
    bool has_rail;
    Eigen::Vector3d n_l;
    double d_l, sigma_angle_rad, sigma_offset_m;
    Eigen::Vector3d centroid_l;  // the two rails' inlier centroids' midpoint, where the plane was fitted
  };
  std::deque<RecentRail> recent_rails;
  void rememberRail(std::uint64_t id, const LidarResult& lr);
  // States on the current straight waiting for their cross-level factor (rail.level_on_straights,
  // rail.level_delay_states): id, the rail plane's lateral axis in B, its sigma.
  struct PendingLevel {
    std::uint64_t id;
    Eigen::Vector3d l_b;
    double sigma;
  };
  std::deque<PendingLevel> pending_level;

  std::vector<OlisStateEstimate> final_states;
  std::vector<io::StampedPose> online;
  OlisStats stats;
  std::function<void(const std::string&)> progress_sink;
  double next_progress_t = -1.0;
  double distance_m = 0.0;
  Eigen::Vector3d last_online_p = Eigen::Vector3d::Zero();
  double last_imu_t = -HUGE_VAL, last_odo_t = -HUGE_VAL;
  bool finished = false;
};

Olis::Impl::Impl(const OlisConfig& c, const OlisRig& r)
    : config(c),
      rig(r),
      pool(c.lidar.threads),
      odo(c.use_odometer),
      local_map(c.map.local_map),
      rail_map(c.map.local_map) {
  const io::Calibration& cal = rig.calibration;
  T_b_l = cal.T_b_l;
  T_b_o = cal.T_b_o;
  // The slot rate is the sensor's: the data's calibration, when it states it, over the config.
  if (cal.lidar_slot_rate_hz > 0.0) config.lidar.features.slot_rate_hz = cal.lidar_slot_rate_hz;
  stats.lidar_slot_rate_hz = config.lidar.features.slot_rate_hz;
  stats.slot_rate_from_calibration = cal.lidar_slot_rate_hz > 0.0;
  if (odo && c.nonholonomic_at_track_origin) {
    if (!rig.T_track_l)
      throw std::invalid_argument("Olis: imu_odometer.nonholonomic_at_track_origin is on but the rig '" + cal.rig_name +
                                  "' has no track frame: add its nominal LiDAR mounting under rail.track_mountings in " +
                                  c.source_file + " or set the option to false");
    // The track frame's origin in B: T_b_track = T_b_l T_track_l^-1. O keeps its axes.
    T_b_o.translation() = (T_b_l * rig.T_track_l->inverse()).translation();
  }
  params.gravity_mps2 = cal.gravity;
  params.accel_noise_density = cal.imu.accel_noise_density * c.imu_noise_scale;
  params.gyro_noise_density = cal.imu.gyro_noise_density * c.imu_noise_scale;
  params.accel_bias_random_walk = cal.imu.accel_bias_random_walk * c.imu_noise_scale;
  params.gyro_bias_random_walk = cal.imu.gyro_bias_random_walk * c.imu_noise_scale;
  if (!(params.accel_noise_density > 0.0) || !(params.gyro_noise_density > 0.0))
    throw std::invalid_argument("Olis: the calibration's IMU noise densities must be > 0 (rig '" + cal.rig_name + "')");
  params.use_odometer = odo;
  params.R_b_o = T_b_o.rotation();
  params.p_b_o = T_b_o.translation();
  const double odo_rate = cal.odom_rate_hz > 0.0 ? cal.odom_rate_hz : 100.0;
  params.odom_speed_noise_density =
      std::max(cal.odom_speed_noise / std::sqrt(odo_rate), 1e-4) * c.odom_speed_noise_scale;
  params.odom_lateral_noise_density = c.odom_lateral_noise_density;
  params.odom_vertical_noise_density = c.odom_vertical_noise_density;
  params.odom_scale_random_walk = std::max(cal.odom_scale_random_walk, c.odom_scale_random_walk);
  params.reserve_samples = 128;
  params_slip = params;
  params_slip.odom_speed_noise_density = std::max(params.odom_speed_noise_density, c.slip_speed_noise_density);
  if (odo && c.wheel_slip.enabled) slip_detector.emplace(c.wheel_slip);
  forward_b = cal.T_b_o.rotation() * Eigen::Vector3d::UnitX();
  if (c.straight_track.enabled) straight_detector.emplace(c.straight_track);
  if (c.lidar.vertical_information_when == OlisLidarConfig::VerticalWhen::kOutsideTunnels)
    tunnel_detector.emplace(c.lidar.tunnel);

  SlidingWindowOptions wopts;
  wopts.max_keyframes = c.window_states;
  wopts.solver = c.solver;
  window = std::make_unique<SlidingWindow>(wopts);

  if (c.use_rail_plane || config.rail.railPointsOn()) {
    if (!rig.T_track_l)
      throw std::invalid_argument(std::string("Olis: ") + (c.use_rail_plane ? "use_rail_plane" : "rail.rail_points") +
                                  " is on but the rig '" + cal.rig_name +
                                  "' has no nominal LiDAR mounting over the track: add it under "
                                  "rail.track_mountings in " + c.source_file);
    rail::RailExtractorConfig rc = c.rail.extractor;
    rc.T_track_l = *rig.T_track_l;
    rail_extractor.emplace(rc);
  }
  const std::string temp = (std::filesystem::temp_directory_path() /
                            ("raillomer_olis_map_" + std::to_string(::getpid()) + "_" +
                             std::to_string(reinterpret_cast<std::uintptr_t>(this)) + ".bin"))
                               .string();
  map_writer = std::make_unique<KeyframeMapSink>(
      std::make_unique<VoxelMapWriter>(c.map.output_leaf_m, c.map.flush_distance_m, temp), c.map.write_in_background);
}

void Olis::Impl::process(const io::SensorMessage& m) {
  if (finished) throw std::logic_error("Olis::process after finish()");
  if (const auto* s = std::get_if<io::ImuSample>(&m)) {
    if (s->t < last_imu_t - kSameTimeS)
      throw std::runtime_error("olis: IMU sample at t = " + timeString(s->t) + " s is older than the previous one (" +
                               timeString(last_imu_t) + " s)");
    if (s->t <= last_imu_t + kSameTimeS) return;  // duplicate time: the first sample is kept
    last_imu_t = s->t;
    imu.push_back(*s);
    ++stats.imu_samples;
  } else if (const auto* s = std::get_if<io::OdometerSample>(&m)) {
    ++stats.odometer_samples;
    if (!odo) return;
    if (s->t < last_odo_t - kSameTimeS)
      throw std::runtime_error("olis: odometer sample at t = " + timeString(s->t) + " s is older than the previous one");
    if (s->t <= last_odo_t + kSameTimeS) return;
    last_odo_t = s->t;
    odom.push_back(*s);
  } else if (const auto* f = std::get_if<io::LidarFrame>(&m)) {
    ++stats.lidar_frames;
    frames.push_back(*f);
  } else {
    ++stats.ignored_messages;
    return;
  }
  tryProcessFrames();
}

bool Olis::Impl::frameReady(const io::LidarFrame& f) const {
  const double t1 = f.t + f.duration_s;
  const double margin = is_initialized ? 0.0 : 0.5 * config.init.speed_average_s;
  if (imu.empty() || imu.back().t < t1 + margin - kSameTimeS) return false;
  if (odo && (odom.empty() || odom.back().t < t1 + margin - kSameTimeS)) return false;
  return true;
}

void Olis::Impl::tryProcessFrames() {
  while (!frames.empty() && frameReady(frames.front())) {
    const io::LidarFrame f = std::move(frames.front());
    frames.pop_front();
    if (!is_initialized) {
      if (!initialize(f)) ++stats.frames_before_init;
    } else {
      const double t1 = f.t + f.duration_s;
      if (t1 <= info.at(last_id).t + kSameTimeS) {  // a frame ending before the newest state
        ++stats.frames_before_init;
        continue;
      }
      processFrame(f);
    }
    trimBuffers();
  }
  if (!is_initialized) {
    // Keep only what the initializer can still use (bounded while waiting for a frame).
    const double keep = config.init.duration_s + config.init.speed_average_s + 1.0;
    while (imu.size() > 2 && imu.back().t - imu.front().t > keep) imu.pop_front();
    while (odom.size() > 2 && odom.back().t - odom.front().t > keep) odom.pop_front();
  }
}

void Olis::Impl::trimBuffers() {
  if (!is_initialized) return;
  // Keep data from a little before the newest state (interpolation at its time and the next
  // frame's deskew span, which starts at the frame start).
  double t_keep = info.at(last_id).t;
  if (!frames.empty()) t_keep = std::min(t_keep, frames.front().t);
  t_keep -= 0.05;  // s: a few IMU periods and one odometer period before
  while (imu.size() > 2 && imu[1].t < t_keep) imu.pop_front();
  while (odom.size() > 2 && odom[1].t < t_keep) odom.pop_front();
}

// The vehicle stands through [t0, t1]: the mean odometer speed magnitude over the samples in
// it (and the one before) below init.stationary_speed_mps; without the odometer, the estimated
// speed at t1 below it. The mean, not every sample: an odometer whose white noise reaches the
// threshold (the simulator's 0.02 m/s per sample against 0.05 m/s) would otherwise break a
// standstill into pieces every few frames; over a 0.1 s frame its mean is good to ~0.006 m/s.
bool Olis::Impl::standing(double t0, double t1, const Eigen::Vector3d& v_w_t1) const {
  const double thr = config.init.stationary_speed_mps;
  if (!odo) return v_w_t1.norm() < thr;
  auto it = std::lower_bound(odom.begin(), odom.end(), t0,
                             [](const io::OdometerSample& s, double x) { return s.t < x; });
  if (it != odom.begin()) --it;
  double sum = 0.0;
  int n = 0;
  for (; it != odom.end() && it->t <= t1 + kSameTimeS; ++it) {
    sum += std::abs(it->speed);
    ++n;
  }
  return n > 0 && sum / n < thr;
}

double Olis::Impl::speedAt(double t) const {
  if (!odo) return 0.0;
  if (odom.empty() || t < odom.front().t - kSameTimeS || t > odom.back().t + kSameTimeS)
    throw std::runtime_error("olis: no odometer speed at t = " + timeString(t) + " s (odometer buffer covers " +
                             (odom.empty() ? std::string("nothing") :
                              "[" + timeString(odom.front().t) + ", " + timeString(odom.back().t) + "] s") + ")");
  auto it = std::lower_bound(odom.begin(), odom.end(), t,
                             [](const io::OdometerSample& s, double x) { return s.t < x; });
  if (it == odom.begin()) return it->speed;
  if (it == odom.end()) return odom.back().speed;
  const auto& b = *it;
  const auto& a = *(it - 1);
  return a.speed + (t - a.t) / (b.t - a.t) * (b.speed - a.speed);
}

ImuOdoSample Olis::Impl::sampleAt(double t) const {
  if (imu.empty() || t < imu.front().t - kSameTimeS || t > imu.back().t + kSameTimeS)
    throw std::runtime_error("olis: no IMU data at t = " + timeString(t) + " s (IMU buffer covers " +
                             (imu.empty() ? std::string("nothing") :
                              "[" + timeString(imu.front().t) + ", " + timeString(imu.back().t) + "] s") + ")");
  auto it = std::lower_bound(imu.begin(), imu.end(), t, [](const io::ImuSample& s, double x) { return s.t < x; });
  ImuOdoSample s;
  s.t = t;
  if (it == imu.end()) --it;
  if (it == imu.begin() || std::abs(it->t - t) <= kSameTimeS) {
    s.acc_b = it->accel_b;
    s.gyro_b = it->gyro_b;
  } else {
    const auto& b = *it;
    const auto& a = *(it - 1);
    const double u = (t - a.t) / (b.t - a.t);
    s.acc_b = a.accel_b + u * (b.accel_b - a.accel_b);
    s.gyro_b = a.gyro_b + u * (b.gyro_b - a.gyro_b);
  }
  s.speed = speedAt(t);
  return s;
}

std::vector<io::ImuSample> Olis::Impl::imuSpan(double t0, double t1) const {
  // The samples inside [t0, t1] plus one on each side (the deskew model must cover the span).
  std::vector<io::ImuSample> out;
  for (size_t i = 0; i < imu.size(); ++i) {
    const bool inside = imu[i].t >= t0 - kSameTimeS && imu[i].t <= t1 + kSameTimeS;
    const bool before = i + 1 < imu.size() && imu[i].t < t0 && imu[i + 1].t >= t0 - kSameTimeS;
    const bool after = i > 0 && imu[i].t > t1 && imu[i - 1].t <= t1 + kSameTimeS;
    if (inside || before || after) out.push_back(imu[i]);
  }
  return out;
}

std::vector<io::OdometerSample> Olis::Impl::odoSpan(double t0, double t1) const {
  std::vector<io::OdometerSample> out;
  for (size_t i = 0; i < odom.size(); ++i) {
    const bool inside = odom[i].t >= t0 && odom[i].t <= t1;
    const bool before = i + 1 < odom.size() && odom[i].t < t0 && odom[i + 1].t >= t0;
    const bool after = i > 0 && odom[i].t > t1 && odom[i - 1].t <= t1;
    if (inside || before || after) out.push_back(odom[i]);
  }
  return out;
}

Olis::Impl::LidarResult Olis::Impl::frontEnd(const io::LidarFrame& f, const Eigen::Quaterniond& q_w_b0,
                                             const Eigen::Vector3d& v_w0, const Vector6d& bias, double scale,
                                             bool odometer_slipping, OlisFrameTiming* timing) {
  LidarResult out;
  const double t1 = f.t + f.duration_s;
  auto t0 = Clock::now();
  const std::vector<io::ImuSample> imu_span = imuSpan(f.t, t1);
  std::vector<lidar::BodyMotionSample> body;
  if (odo && !odometer_slipping) {
    body = lidar::bodySamplesFromImuOdometer(imu_span, odoSpan(f.t, t1), bias.tail<3>(), scale, T_b_o,
                                             config.lidar.deskew.max_extrapolation_s);
  } else {
    body = lidar::bodySamplesFromImuVelocity(imu_span, bias.tail<3>(), bias.head<3>(), q_w_b0, v_w0,
                                             params.gravity_mps2);
  }
  const lidar::MotionModel model(body, f.t, t1, T_b_l, config.lidar.deskew);
  const lidar::PreprocessedFrame pre = lidar::preprocess(f, config.lidar.preprocess);
  out.deskewed = lidar::deskew(pre, model, &pool);
  stats.input_points += pre.stats.input;
  stats.preprocessed_points += pre.stats.kept;
  timing->preprocessing_ms += msSince(t0);

  // The rail extraction reads the same deskewed points as the feature extraction and shares
  // nothing else with it (RailExtractor::extract is const): with extract_in_parallel it runs as
  // a job on the pool meanwhile. The job must end before what it refers to (out, rail_ms): a
  // guard waits for it whichever way this function leaves.
  double rail_ms = 0.0;
  auto extractRail = [&] {
    const auto t_rail = Clock::now();
    rail::RailDetection d = rail_extractor->extract(out.deskewed.points);
    rail_ms = msSince(t_rail);
    return d;
  };
  rail::RailDetection rail_result;
  std::future<void> rail_job;
  struct JoinGuard {
    std::future<void>* job;
    ~JoinGuard() {
      if (job->valid()) job->wait();
    }
  } join_rail{&rail_job};
  if (rail_extractor && config.rail.extract_in_parallel && pool.threads() > 1)
    rail_job = pool.submit([&] { rail_result = extractRail(); });

  t0 = Clock::now();
  const lidar::FeatureSet fs = lidar::extractFeatures(out.deskewed, config.lidar.features, &feature_workspace, &pool);
  out.edges_l.reserve(fs.edges_l.size());
  out.planes_l.reserve(fs.planes_l.size());
  for (const auto& p : fs.edges_l) out.edges_l.push_back(p.cast<double>());
  for (const auto& p : fs.planes_l) out.planes_l.push_back(p.cast<double>());
  stats.edge_features += out.edges_l.size();
  stats.plane_features += out.planes_l.size();
  timing->features_ms += msSince(t0);

  if (rail_extractor) {
    if (rail_job.valid()) {
      rail_job.get();  // rethrows what the extraction threw
      out.rail = std::move(rail_result);
    } else {
      out.rail = extractRail();
    }
    out.has_rail = out.rail.found();
    if (out.has_rail) ++stats.rail_found;
    timing->rail_ms += rail_ms;
    if (out.has_rail && config.rail.railPointsOn()) {
      // The rail heads are straight to a few mm over the 1 m of a map query (radius >= 350 m) and
      // are seen in every frame, where open country offers few other edges.
      std::vector<Eigen::Vector3f> heads = out.rail.left.points_l;
      heads.insert(heads.end(), out.rail.right.points_l.begin(), out.rail.right.points_l.end());
      const std::vector<Eigen::Vector3f> kept = lidar::voxelDownsample(heads, config.rail.rail_point_leaf_m);
      out.rails_l.reserve(kept.size());
      for (const auto& p : kept) out.rails_l.push_back(p.cast<double>());
      stats.rail_edge_points += kept.size();
    }
  }
  return out;
}

bool Olis::Impl::detectSlip(double t0, double t1, const Eigen::Matrix3d& R_w_b, const Vector6d& bias, double scale) {
  if (!slip_detector) return false;
  // Acceleration of the vehicle in B: a_b = (f - b_a) - R_w_b^T g^W; along O's x axis. The
  // attitude of state i serves the whole 0.1 s frame (its tilt changes by far less than the
  // 0.1 deg the estimate is good to), and the lever-arm terms (omega ~ 2e-3 rad/s) are negligible.
  const Eigen::Vector3d g_b = R_w_b.transpose() * Eigen::Vector3d(0.0, 0.0, params.gravity_mps2);
  const Eigen::Vector3d x_o_b = T_b_o.rotation().col(0);
  bool any = false;
  for (const auto& s : imu) {
    if (s.t <= t0 + kSameTimeS) continue;
    if (s.t > t1 + kSameTimeS) break;
    const double a_x = x_o_b.dot(s.accel_b - bias.head<3>() - g_b);
    any = slip_detector->add(s.t, scale * speedAt(s.t), a_x) || any;
  }
  stats.slip_episodes = static_cast<std::size_t>(slip_detector->episodes());
  return any;
}

void Olis::Impl::addStateBlocks(std::uint64_t i, const Eigen::Isometry3d& T, const Eigen::Vector3d& v,
                                const Vector6d& b, double c) {
  detail::addNavState(*window, i, T, v, b, c, odo);
}

OlisStateEstimate Olis::Impl::readState(std::uint64_t i) const {
  const detail::NavState n = detail::readNavState(window->values(), i, odo);
  OlisStateEstimate e;
  e.t = info.at(i).t;
  e.keyframe = info.at(i).keyframe;
  e.T_w_b = n.T_w_b;
  e.v_w = n.v_w;
  e.accel_bias = n.accel_bias;
  e.gyro_bias = n.gyro_bias;
  e.odom_scale = n.odom_scale;
  return e;
}

bool Olis::Impl::initialize(const io::LidarFrame& f) {
  const double t1 = f.t + f.duration_s;
  const double need_from = t1 - config.init.duration_s - 0.5 * config.init.speed_average_s;
  if (imu.empty() || imu.front().t > need_from + kSameTimeS) return false;
  if (odo && (odom.empty() || odom.front().t > need_from + kSameTimeS)) return false;

  GravityInitOptions go;
  go.duration_s = config.init.duration_s;
  go.speed_average_s = config.init.speed_average_s;
  go.stationary_speed_mps = config.init.stationary_speed_mps;
  go.use_odometer = odo;
  go.gravity_mps2 = params.gravity_mps2;
  go.R_b_o = params.R_b_o;
  go.p_b_o = params.p_b_o;
  const std::vector<io::ImuSample> iv(imu.begin(), imu.end());
  const std::vector<io::OdometerSample> ov(odom.begin(), odom.end());
  const GravityInitResult g = initializeGravity(iv, ov, t1, go);
  stats.init = g;

  Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
  T0.linear() = g.q_w_b.toRotationMatrix();
  Vector6d b0;
  b0 << Eigen::Vector3d::Zero(), g.gyro_bias;
  const double c0 = 1.0;
  // Deskew the first frame with the motion at its end (constant over 0.1 s: it is only the
  // first map keyframe).
  const auto t_frame = Clock::now();
  OlisFrameTiming timing;
  timing.t = t1;
  const Eigen::Vector3d v_w0 = g.v_w;
  LidarResult lr = frontEnd(f, g.q_w_b, v_w0, b0, c0, false, &timing);

  const std::uint64_t k = 0;
  info[k].t = t1;
  addStateBlocks(k, T0, g.v_w, b0, c0);
  {
    // Prior around the initializer's estimate. Rotation: tilt and yaw sigmas about W's axes
    // (whitened J = diag(1/sigma) R_w_b for the right perturbation).
    const auto& ic = config.init;
    const int dim = odo ? 16 : 15;
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(dim, dim);
    J.block<3, 3>(0, 0) = Eigen::Matrix3d::Identity() / ic.position_sigma_m;
    const Eigen::Vector3d rot_sig(ic.tilt_sigma_deg * kDegToRad, ic.tilt_sigma_deg * kDegToRad,
                                  ic.yaw_sigma_deg * kDegToRad);
    J.block<3, 3>(3, 3) = rot_sig.cwiseInverse().asDiagonal() * T0.rotation();
    const double vs = odo ? ic.velocity_sigma_mps : ic.velocity_sigma_no_odometer_mps;
    J.block<3, 3>(6, 6) = Eigen::Matrix3d::Identity() / vs;
    J.block<3, 3>(9, 9) = Eigen::Matrix3d::Identity() / ic.accel_bias_sigma_mps2;
    J.block<3, 3>(12, 12) = Eigen::Matrix3d::Identity() / ic.gyro_bias_sigma_radps;
    std::vector<Key> keys{X(k), V(k), B(k)};
    std::vector<ManifoldPtr> mans{manifolds::pose(), manifolds::vector(3), manifolds::vector(6)};
    std::vector<Eigen::VectorXd> x0{poseToAmbient(T0), g.v_w, b0};
    if (odo) {
      J(15, 15) = 1.0 / ic.odom_scale_sigma;
      keys.push_back(C(k));
      mans.push_back(manifolds::vector(1));
      x0.push_back(Eigen::VectorXd::Constant(1, c0));
    }
    window->addFactor(std::make_shared<LinearFactor>("olis_initial_prior", keys, mans, x0, J,
                                                     Eigen::VectorXd::Zero(dim), false));
  }
  is_initialized = true;
  last_id = k;
  ++stats.states;
  online.push_back({t1, T0.translation(), g.q_w_b});
  last_online_p = T0.translation();
  // First keyframe.
  info[k].keyframe = true;
  keyframeAndMap(k, lr);
  rememberRail(k, lr);
  timing.wall_ms = msSince(t_frame);
  stats.timing.push_back(timing);
  next_progress_t = t1 + config.progress_interval_s;
  return true;
}

void Olis::Impl::keyframeAndMap(std::uint64_t k, const LidarResult& lr) {
  const Eigen::Isometry3d T_w_b = window->values().pose(X(k));
  StateInfo& si = info.at(k);
  // Standing through this frame (the first state: through the frame that ends at it).
  const double t_prev = k != 0 ? info.at(k - 1).t : si.t - 0.1;
  const bool stands = config.keyframes.rest_interval_s > 0.0 && standing(t_prev, si.t, window->values().vector(V(k)));
  bool anchored = false;
  if (k != 0) {
    const Eigen::Isometry3d d = last_keyframe_pose.inverse() * T_w_b;
    const double angle = Eigen::AngleAxisd(d.rotation()).angle();
    si.keyframe = d.translation().norm() > config.keyframes.minTranslation(si.corridor, local_map.numKeyframes(),
                                                                           config.map.local_map.max_keyframes) ||
                  angle > config.keyframes.min_rotation_deg * kDegToRad;
    if (!si.keyframe && stands && si.t - last_keyframe_t > config.keyframes.rest_interval_s - kSameTimeS) {
      si.keyframe = true;
      // At the last keyframe's pose when the vehicle has stood since that keyframe: at the
      // estimate, the frame would carry the estimate's drift at rest (the yaw from the gyro bias
      // error) into the map, which then follows the drift instead of exposing it. Otherwise (it
      // stopped within min_translation_m of a keyframe taken in motion) at the estimate, which
      // becomes the pose later frames of this stop join at.
      anchored = stood_since_keyframe;
    }
  }
  stood_since_keyframe = stood_since_keyframe && stands;
  if (!si.keyframe) return;
  ++stats.keyframes;
  const Eigen::Isometry3d T_map = anchored ? last_keyframe_pose : T_w_b;
  last_keyframe_pose = T_map;
  last_keyframe_t = si.t;
  stood_since_keyframe = stands;
  const Eigen::Isometry3d T_w_l = T_map * T_b_l;
  std::vector<Eigen::Vector3d> ew, pw;
  ew.reserve(lr.edges_l.size());
  pw.reserve(lr.planes_l.size());
  for (const auto& p : lr.edges_l) ew.push_back(T_w_l * p);
  for (const auto& p : lr.planes_l) pw.push_back(T_w_l * p);
  local_map.insertKeyframe(k, std::move(ew), std::move(pw));
  if (config.rail.railPointsOn()) {
    // Every keyframe, with or without rails, so that both maps hold the same keyframes.
    std::vector<Eigen::Vector3d> rw;
    rw.reserve(lr.rails_l.size());
    for (const auto& p : lr.rails_l) rw.push_back(T_w_l * p);
    rail_map.insertKeyframe(k, std::move(rw), {});
  }
  const int stride = config.map.point_stride;
  const auto& pts = lr.deskewed.points;
  si.points_l.reserve(pts.size() / static_cast<size_t>(stride) + 1);
  si.intensity.reserve(pts.size() / static_cast<size_t>(stride) + 1);
  for (size_t i = 0; i < pts.size(); i += static_cast<size_t>(stride)) {
    si.points_l.emplace_back(pts[i].x, pts[i].y, pts[i].z);
    si.intensity.push_back(pts[i].intensity);
  }
}

// dp_w: the accepted correction's translation; P_w: its claimed covariance (positionCovarianceW).
void Olis::Impl::updateConsistencyWeight(const Eigen::Vector3d& dp_w, const std::optional<Eigen::Matrix3d>& P_w,
                                         const Eigen::Matrix3d& R_w_b) {
  const OlisLidarWeightConfig& wc = config.lidar.consistency_weight;
  if (wc.mode == OlisLidarWeightConfig::Mode::kOff || !P_w) return;
  Eigen::Vector3d z;
  if (wc.mode == OlisLidarWeightConfig::Mode::kScalar) {
    const Eigen::LDLT<Eigen::Matrix3d> lp(*P_w);
    if (lp.info() != Eigen::Success) return;
    z.setConstant(dp_w.dot(lp.solve(dp_w)) / 3.0);
  } else {
    const Eigen::Vector3d dp_b = R_w_b.transpose() * dp_w;
    const Eigen::Vector3d var_b = (R_w_b.transpose() * *P_w * R_w_b).diagonal();
    if (!(var_b.array() > 0.0).all()) return;
    z = dp_b.cwiseAbs2().cwiseQuotient(var_b);
  }
  if (!z.allFinite()) return;
  lidar_consistency += (z - lidar_consistency) / static_cast<double>(wc.window_frames);
  lidar_weight_b = lidar_consistency.cwiseMax(1.0).cwiseMin(wc.max_weight);
}

void Olis::Impl::processFrame(const io::LidarFrame& f) {
  const auto t_frame = Clock::now();
  OlisFrameTiming timing;
  const double t1 = f.t + f.duration_s;
  timing.t = t1;
  const std::uint64_t i = last_id;
  const std::uint64_t k = i + 1;
  auto t0 = Clock::now();

  // 1. Preintegration from state i to t1 and the prediction; in a frame with wheel slip the
  // odometer's forward speed is all but dropped.
  const OlisStateEstimate ei = readState(i);
  Vector6d b_i;
  b_i << ei.accel_bias, ei.gyro_bias;
  const bool slipping = detectSlip(ei.t, t1, ei.T_w_b.rotation(), b_i, ei.odom_scale);
  if (slipping) ++stats.slip_frames;
  ImuOdoSample last = sampleAt(ei.t);
  auto pre = std::make_shared<factors::PreintegratedImuOdom>(slipping ? params_slip : params, b_i, ei.odom_scale,
                                                             last.acc_b, last.gyro_b, last.speed);
  auto integrate = [&](const ImuOdoSample& s) {
    const double dt = s.t - last.t;
    if (dt <= kSameTimeS) return;
    if (!pre->integrate(dt, s.acc_b, s.gyro_b, s.speed))
      throw std::runtime_error("olis: non-finite IMU/odometer sample at t = " + timeString(s.t) + " s");
    last = s;
  };
  for (const auto& s : imu) {
    if (s.t <= ei.t + kSameTimeS) continue;
    if (s.t >= t1 - kSameTimeS) break;
    ImuOdoSample x;
    x.t = s.t;
    x.acc_b = s.accel_b;
    x.gyro_b = s.gyro_b;
    x.speed = speedAt(s.t);
    integrate(x);
  }
  integrate(sampleAt(t1));
  const Eigen::Vector3d g_w(0.0, 0.0, params.gravity_mps2);
  const auto corr = pre->corrected(b_i);
  const double dT = pre->deltaT();
  const Eigen::Matrix3d R_i = ei.T_w_b.rotation();
  Eigen::Isometry3d T_pred = Eigen::Isometry3d::Identity();
  T_pred.translation() = ei.T_w_b.translation() + ei.v_w * dT - 0.5 * g_w * dT * dT + R_i * corr.alpha;
  T_pred.linear() = (Eigen::Quaterniond(R_i) * corr.gamma).normalized().toRotationMatrix();
  const Eigen::Vector3d v_pred = ei.v_w - g_w * dT + R_i * corr.beta;
  timing.preprocessing_ms += msSince(t0);

  // Motion at the frame start for the IMU-only deskew: the state i estimate (frames are
  // contiguous, so the frame starts at state i's time).
  const Eigen::Quaterniond q_i(R_i);
  LidarResult lr = frontEnd(f, q_i, ei.v_w, b_i, ei.odom_scale, slipping, &timing);

  // 3. Registration from the prediction, degeneracy-aware, then the window's LiDAR factors.
  t0 = Clock::now();
  Eigen::Isometry3d T_init = T_pred;
  // lidar.vertical_information_fraction in this frame (always, or while the LiDAR recedes from
  // what it sees: the predicted velocity along L's x axis; the lever arm's share is negligible;
  // outside_corridors: until the registration below finds a corridor).
  bool vertical_withheld = config.lidar.verticalFractionApplies(
      (T_pred.rotation() * T_b_l.rotation()).transpose() * v_pred);
  double vert_g = vertical_withheld ? config.lidar.vertical_information_fraction : 1.0;
  // The predicted travel over this frame, for the tunnel and straight-track detectors. The tunnel
  // detector sees every frame: that travel, and whether an accepted registration found a corridor
  // (below; a frame without one is no corridor).
  const double frame_ds = (T_pred.translation() - ei.T_w_b.translation()).norm();
  bool tunnel_updated = false;
  std::vector<FactorPtr> lidar_factors;
  OlisScanReport scan;
  scan.t = t1;
  scan.edge_features = static_cast<int>(lr.edges_l.size());
  scan.plane_features = static_cast<int>(lr.planes_l.size());
  scan.rail_found = lr.has_rail;
  if (local_map.numKeyframes() > 0 && !lr.planes_l.empty()) {
    // One neighbour cache for this frame's registration and its final correspondences (same map,
    // same features; lidar/correspondence.h).
    lidar::CorrespondenceSearch search, rail_search;
    const bool use_rails = config.rail.railPointsOn() && !lr.rails_l.empty() &&
                           rail_map.numPoints(lidar::FeatureKind::Edge) > 0;
    lidar::LineMapTerm rails{&rail_map, &lr.rails_l, &rail_search};
    rails.vertical_only = config.rail.rail_points == OlisRailConfig::RailPoints::kVertical;  // W: up = +z
    // This frame's registration settings: the configuration's, or with the grazing fallback.
    lidar::RegistrationConfig registration = config.lidar.registration;
    lidar::RegistrationResult reg = lidar::registerScanToMap(
        local_map, lr.edges_l, lr.planes_l, T_pred, T_b_l, registration, &search, use_rails ? &rails : nullptr, &pool);
    if (!reg.ok && config.lidar.grazing_fallback_incidence_deg > 0.0) {
      registration.correspondence.plane_min_incidence_deg = config.lidar.grazing_fallback_incidence_deg;
      reg = lidar::registerScanToMap(local_map, lr.edges_l, lr.planes_l, T_pred, T_b_l, registration, &search,
                                     use_rails ? &rails : nullptr, &pool);
      ++stats.registration_grazing_fallback;
      scan.grazing_fallback = true;
    }
    bool use_points = config.lidar.window_factors == OlisLidarConfig::WindowFactors::kPoints;
    Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
    bool accepted = reg.ok;
    scan.registration = OlisScanReport::Registration::kFailed;
    scan.matched_edges = reg.num_edges;
    scan.matched_planes = reg.num_planes;
    scan.planes_too_far = reg.last_stats.plane_rejected[static_cast<int>(lidar::FitStatus::TooFar)];
    scan.planes_grazing = reg.last_stats.plane_grazing;
    scan.matched_rail_points = reg.num_lines;
    if (reg.ok) {
      delta.head<3>() = reg.T_w_b.translation() - T_pred.translation();
      delta.tail<3>() = so3::log<double>(Eigen::Matrix3d(T_pred.rotation().transpose() * reg.T_w_b.rotation()));
      const double correction_m = delta.head<3>().norm(), correction_rad = delta.tail<3>().norm();
      scan.correction_m = correction_m;
      scan.correction_deg = correction_rad / kDegToRad;
      scan.correction_b = T_pred.rotation().transpose() * delta.head<3>();
      // Gate: over one 0.1 s frame the IMU/odometer prediction is good to centimetres; a larger
      // LiDAR correction is a wrong registration (repetitive or ambiguous structure).
      // A tight rotation gate widens after a run of gated frames (lidar.reacquire_after_frames).
      const double gate_deg = config.lidar.rotationGateDeg(gated_in_a_row);
      if (correction_m > config.lidar.max_correction_m || correction_rad > gate_deg * kDegToRad) {
        accepted = false;
        ++stats.registration_rejected;
        ++gated_in_a_row;
        scan.registration = OlisScanReport::Registration::kRejected;
      } else if (correction_rad > config.lidar.max_correction_deg * kDegToRad) {
        ++stats.registration_reacquired;  // passed only because the gate was widened
      }
    }
    if (accepted) {
      ++stats.registration_ok;
      gated_in_a_row = 0;
      const lidar::DegeneracyReport dr = lidar::analyzeDegeneracy(reg.information, config.lidar.degeneracy);
      const bool degenerate = dr.isDegenerate();
      const bool corridor = lidar::isCorridor(reg.information, reg.T_w_b.rotation() * forward_b,
                                              config.lidar.along_track_corridor_ratio);
      info[k].corridor = corridor;
      scan.corridor = corridor;
      if (corridor) ++stats.corridor_frames;
      bool keep_vertical =
          config.lidar.vertical_information_when == OlisLidarConfig::VerticalWhen::kOutsideCorridors && corridor;
      if (tunnel_detector) {
        keep_vertical = tunnel_detector->update(frame_ds, corridor);
        tunnel_updated = true;
        scan.tunnel = keep_vertical;
        if (keep_vertical) ++stats.tunnel_frames;
      }
      if (vertical_withheld && keep_vertical) {
        // lidar.vertical_information_when outside_corridors / outside_tunnels: walls and roof keep
        // their height and tilt.
        vertical_withheld = false;
        vert_g = 1.0;
      }
      scan.registration = OlisScanReport::Registration::kOk;
      scan.relative_eigenvalues = dr.relative_eigenvalues;
      const std::optional<Eigen::Matrix3d> P_w = positionCovarianceW(reg.information);  // one LDLT for both
      scan.sigma_b = claimedPositionSigmaInB(P_w, T_pred.rotation());
      updateConsistencyWeight(delta.head<3>(), P_w, T_pred.rotation());
      scan.degenerate_directions = dr.num_degenerate;
      delta = dr.projectUpdate(delta);
      // The prediction moved by an update [dp in W, dtheta in B].
      auto updated = [&T_pred](const Eigen::Matrix<double, 6, 1>& d) {
        Eigen::Isometry3d T = T_pred;
        T.translation() += d.head<3>();
        T.linear() = T_pred.rotation() * so3::exp<double>(Eigen::Vector3d(d.tail<3>()));
        return T;
      };
      // The registered pose (the projected update): the anchor of the registration's pose prior.
      const Eigen::Isometry3d T_reg = updated(delta);
      if (vertical_withheld) {
        ++stats.vertical_withheld_frames;
        scan.vertical_withheld = true;
        // The LiDAR's height and tilt are not the window's (lidar.vertical_information_fraction):
        // the new state starts there at the IMU/odometer prediction, not at the registration. The
        // window's few damped LM steps hardly move a direction this weakly constrained, so a
        // start at the registered height and tilt would keep them.
        delta(2) = 0.0;
        const Eigen::Vector3d rot_w = T_pred.rotation() * delta.tail<3>();
        delta.tail<3>() = T_pred.rotation().transpose() * Eigen::Vector3d(0.0, 0.0, rot_w.z());
      }
      if (degenerate) ++stats.degenerate_frames;
      T_init = updated(delta);
      if (degenerate || !use_points) {
        // The registration as a pose prior on X(k), only along its well-constrained directions:
        // H_s = D^-1 H D^-1 in the tangent x_s = D x = [dp, l dtheta]; rows sqrt(lambda) u^T of
        // its eigen-directions above the threshold, times D (so along the degenerate ones the
        // LiDAR adds no information and the IMU/odometer decide).
        const double l = config.lidar.degeneracy.rotation_length_scale_m;
        Eigen::Matrix<double, 6, 1> dvec;
        dvec << 1, 1, 1, l, l, l;
        const Eigen::Matrix<double, 6, 6> Dinv = dvec.cwiseInverse().asDiagonal();
        const Eigen::Matrix<double, 6, 6> Hs = Dinv * reg.information * Dinv;
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(Hs);
        // The same two tests as lidar::analyzeDegeneracy: relative to the translation trace,
        // and absolute (0 = off).
        const double trace_tt = std::max(Hs.topLeftCorner<3, 3>().trace(), 1e-300);
        std::vector<int> keep;
        for (int d = 0; d < 6; ++d) {
          const double lambda = es.eigenvalues()[d];
          if (lambda / trace_tt >= config.lidar.degeneracy.min_relative_eigenvalue &&
              lambda >= config.lidar.degeneracy.min_eigenvalue && lambda > 0.0)
            keep.push_back(d);
        }
        if (!keep.empty()) {
          Eigen::MatrixXd J(static_cast<Eigen::Index>(keep.size()), 6);
          for (size_t r = 0; r < keep.size(); ++r)
            J.row(static_cast<Eigen::Index>(r)) =
                std::sqrt(es.eigenvalues()[keep[r]] * config.lidar.registration_information_scale) *
                es.eigenvectors().col(keep[r]).transpose() * Eigen::Matrix<double, 6, 6>(dvec.asDiagonal());
          if (vert_g < 1.0) {
            // g of the prior, and the other 1 - g marginalised over the height and the tilt
            // (lidar.vertical_information_fraction).
            const Eigen::Matrix<double, 6, 6> Hr = J.transpose() * J;
            const auto Jh = lidar::marginalRowsW(Hr, T_reg.rotation(), kKeepHorizontal, 1.0 - vert_g);
            const Eigen::Index kept_rows = vert_g > 0.0 ? J.rows() : 0;  // fraction 0: none of J
            Eigen::MatrixXd Js(kept_rows + (Jh ? Jh->rows() : 0), 6);
            Js.topRows(kept_rows) = std::sqrt(vert_g) * J.topRows(kept_rows);
            if (Jh) Js.bottomRows(Jh->rows()) = *Jh;
            J = Js;
          }
          if (J.rows() > 0) lidar_factors.push_back(linearPosePrior("lidar_registration_prior", X(k), T_reg, J));
        }
        use_points = false;
      }
    } else {
      if (!reg.ok) ++stats.registration_failed;
      use_points = false;  // no LiDAR information this frame: the IMU/odometer carry it
    }
    if (use_points) {
      lidar::Correspondences cs = lidar::findCorrespondences(local_map, lr.edges_l, lr.planes_l, T_init, T_b_l,
                                                             registration.correspondence, &search, &pool);
      auto thin = [](auto& v, int cap) {
        if (static_cast<int>(v.size()) <= cap) return;
        std::remove_reference_t<decltype(v)> out;
        out.reserve(static_cast<size_t>(cap));
        const double step = static_cast<double>(v.size()) / cap;
        for (int j = 0; j < cap; ++j) out.push_back(v[static_cast<size_t>(j * step)]);
        v.swap(out);
      };
      thin(cs.edges, config.lidar.max_edge_factors);
      thin(cs.planes, config.lidar.max_plane_factors);
      if (use_rails) {
        // The rail heads' matches come on top of the (thinned) general ones, under the edge cap.
        lidar::Correspondences cr =
            lidar::lineCorrespondences(rails, T_init, T_b_l, registration.correspondence, nullptr, &pool);
        thin(cr.edges, config.lidar.max_edge_factors);
        thin(cr.planes, config.lidar.max_edge_factors);
        stats.rail_edge_factors += cr.edges.size() + cr.planes.size();
        cs.edges.insert(cs.edges.end(), cr.edges.begin(), cr.edges.end());
        cs.planes.insert(cs.planes.end(), cr.planes.begin(), cr.planes.end());
      }
      const double tilt_f = config.lidar.tilt_information_fraction;
      const double kept = std::min(tilt_f, vert_g);  // the config allows one of the two below 1
      // With nothing kept (vertical fraction 0) the factors are built at full weight only to give
      // their information to the prior below, which then replaces them.
      const double factor_share = kept > 0.0 ? kept : 1.0;
      const bool weighted = config.lidar.consistency_weight.mode != OlisLidarWeightConfig::Mode::kOff;
      if (!weighted && factor_share == 1.0) {
        lidar_factors = lidar::makeLidarFactors(cs, X(k), T_b_l, registration.correspondence);
      } else {
        // Variances times the scatter-matched weight, and over the kept share
        // (lidar.tilt_information_fraction or lidar.vertical_information_fraction).
        const Eigen::Matrix3d R = T_init.rotation();
        const Eigen::Vector3d w_b = weighted ? lidar_weight_b : Eigen::Vector3d::Ones();
        lidar_factors = lidar::makeLidarFactors(cs, X(k), T_b_l, registration.correspondence,
                                                R * (w_b / factor_share).asDiagonal() * R.transpose());
      }
      if (kept < 1.0 && !lidar_factors.empty()) {
        // The factors now hold `kept` of their information H; a linear prior at the registered
        // pose gives the other 1 - kept back, marginalised over the tilt (translation and yaw
        // rows) or over the height and the tilt (horizontal translation and yaw rows), so that
        // roll and pitch, or also the height, lean less on the LiDAR. The factors' information
        // is kept H, hence the share (1 - kept) / kept of it.
        const lidar::Matrix6d H = informationAt(lidar_factors, T_init);
        const double share = kept > 0.0 ? (1.0 - kept) / kept : 1.0;
        if (kept == 0.0) lidar_factors.clear();
        const auto J = lidar::marginalRowsW(H, T_init.rotation(),
                                            tilt_f < 1.0 ? kKeepTranslationYaw : kKeepHorizontal, share);
        if (J)
          lidar_factors.push_back(
              linearPosePrior(tilt_f < 1.0 ? "lidar_translation_yaw" : "lidar_horizontal", X(k), T_init, *J));
      }
      if (odo && config.lidar.along_track_corridor_ratio > 0.0 && !lidar_factors.empty()) {
        // lidar.along_track_corridor_ratio: a corridor (the factors' translation information along
        // the track a small part of that across it), so none along it; the rest as one linear prior
        // at T_init. Only with the odometer: without it nothing else would hold the position along
        // the track. Whitened, as the other marginal priors here (robust-weighted, all three seeds
        // of sim-ch-tunnel came out worse than without the option: RESULTS).
        const lidar::Matrix6d H = informationAt(lidar_factors, T_init);
        const Eigen::Vector3d fwd_w = T_init.rotation() * forward_b;
        if (lidar::isCorridor(H, fwd_w, config.lidar.along_track_corridor_ratio)) {
          // isCorridor holds only when the frame exists. Columns: along, left, up (W).
          const Eigen::Matrix3d R_w_track = *lidar::horizontalTrackFrame(fwd_w);
          const auto J = lidar::marginalRows(H, R_w_track, T_init.rotation(), kKeepAllButAlong, 1.0);
          lidar_factors.clear();
          if (J) lidar_factors.push_back(linearPosePrior("lidar_without_along", X(k), T_init, *J));
          ++stats.along_withheld_frames;
          scan.along_withheld = true;
        }
      }
    }
  } else {
    ++stats.registration_failed;
  }
  if (tunnel_detector && !tunnel_updated) tunnel_detector->update(frame_ds, false);
  scan.lidar_weight_b = lidar_weight_b;
  timing.matching_ms += msSince(t0);

  // New state and its factors.
  info[k].t = t1;
  addStateBlocks(k, T_init, v_pred, b_i, ei.odom_scale);
  window->addFactor(std::make_shared<factors::ImuOdomFactor>(i, k, pre));
  for (auto& fac : lidar_factors) window->addFactor(fac);
  stats.lidar_factors += lidar_factors.size();
  if (config.use_rail_plane && lr.has_rail) {
    // The partner: the oldest detection within rail.plane_baseline_states states back.
    const auto partner = std::find_if(recent_rails.begin(), recent_rails.end(),
                                      [](const RecentRail& r) { return r.has_rail; });
    if (partner != recent_rails.end()) {
      const RecentRail& pr = *partner;
      const double sa = config.rail.sigma_scale * std::sqrt(pr.sigma_angle_rad * pr.sigma_angle_rad +
                                                            lr.rail.sigma_angle_rad * lr.rail.sigma_angle_rad);
      const double so = config.rail.sigma_scale * std::sqrt(pr.sigma_offset_m * pr.sigma_offset_m +
                                                            lr.rail.sigma_offset_m * lr.rail.sigma_offset_m);
      // Carried along the curve at the estimates: the partner's, and this frame's initial pose.
      const factors::LidarPlane from =
          config.rail.plane_along_curve
              ? factors::carryPlaneAlongCurve(pr.n_l, pr.d_l, pr.centroid_l, window->values().pose(X(pr.id)),
                                              T_init, T_b_l, forward_b)
              : factors::LidarPlane{pr.n_l, pr.d_l};
      window->addFactor(std::make_shared<factors::RailPlaneFactor>(
          X(partner->id), X(k), from.n_l, from.d_l, lr.rail.n_l, lr.rail.d_l, T_b_l,
          NoiseModel::diagonal(Eigen::Vector3d(sa, sa, so)), RobustKernel::huber(config.rail.huber_scale)));
      ++stats.rail_factors;
    }
  }
  rememberRail(k, lr);
  if (straight_detector) {
    // The gyro's heading increment over this frame (the prediction's rotation against state
    // i's, current bias) and the predicted distance: the detector judges straightness from the
    // IMU alone, never from the LiDAR registration this constraint corrects.
    const double psi_pred = factors::headingOf(T_pred.rotation(), forward_b);
    const double dpsi = factors::angleDifference(psi_pred, factors::headingOf(R_i, forward_b));
    const bool was_on = straight_detector->onStraight();
    const auto ref = straight_detector->update(frame_ds, dpsi, v_pred.norm(), psi_pred, (R_i * ei.gyro_bias).z());
    if (ref && (config.straight_track.in_corridors || !info[k].corridor)) {
      window->addFactor(std::make_shared<factors::HeadingFactor>(
          X(k), forward_b, *ref, NoiseModel::isotropic(1, config.straight_track.sigma_rad),
          RobustKernel::huber(config.straight_track.huber_scale)));
      ++stats.heading_factors;
      scan.on_straight = true;
    }
    if (config.use_rail_plane && config.rail.level_on_straights) {
      // The rails' plane on a straight is level across the track: its lateral axis horizontal.
      // Queued, and given to the state level_delay_states back once the straight has lasted that
      // long; the queue empties as soon as the detector leaves the straight.
      if (!ref) {
        pending_level.clear();
      } else {
        if (lr.has_rail) {
          const Eigen::Vector3d t_l = lr.rail.left.direction_l + lr.rail.right.direction_l;
          pending_level.push_back({k, T_b_l.rotation() * factors::planeLateralAxis(lr.rail.n_l, t_l),
                                   config.rail.sigma_scale * lr.rail.sigma_angle_rad});
        }
        while (!pending_level.empty() &&
               pending_level.front().id + static_cast<std::uint64_t>(config.rail.level_delay_states) <= k) {
          const PendingLevel& p = pending_level.front();
          window->addFactor(std::make_shared<factors::CrossLevelFactor>(
              X(p.id), p.l_b, 0.0, NoiseModel::isotropic(1, p.sigma), RobustKernel::huber(config.rail.huber_scale)));
          ++stats.level_factors;
          pending_level.pop_front();
        }
      }
    }
    if (!was_on && straight_detector->onStraight()) ++stats.straights;
    if (was_on && !straight_detector->onStraight()) {
      switch (straight_detector->lastExit()) {
        case StraightTrackDetector::Exit::kSpan: ++stats.straight_exits_span; break;
        case StraightTrackDetector::Exit::kShortChange: ++stats.straight_exits_short; break;
        case StraightTrackDetector::Exit::kBias: ++stats.straight_exits_bias; break;
        case StraightTrackDetector::Exit::kNone: break;
      }
    }
  }
  last_id = k;
  ++stats.states;

  // 5. Window optimization.
  t0 = Clock::now();
  const SolveSummary s = window->optimize();
  if (!s.usable) ++stats.failed_solves;
  timing.optimization_ms += msSince(t0);
  const OlisStateEstimate ek = readState(k);
  online.push_back({t1, ek.T_w_b.translation(), Eigen::Quaterniond(ek.T_w_b.rotation()).normalized()});
  distance_m += (ek.T_w_b.translation() - last_online_p).norm();
  last_online_p = ek.T_w_b.translation();

  // Keyframe: the features enter the local map at the optimized pose.
  t0 = Clock::now();
  keyframeAndMap(k, lr);
  timing.matching_ms += msSince(t0);

  // 6. Marginalization.
  marginalizeIfFull(&timing);
  timing.wall_ms = msSince(t_frame);
  stats.timing.push_back(timing);
  stats.scans.push_back(scan);
  progress(t1);
}

void Olis::Impl::finalizeState(std::uint64_t id) {
  const OlisStateEstimate e = readState(id);
  final_states.push_back(e);
  StateInfo& si = info.at(id);
  if (si.keyframe && !si.points_l.empty()) {
    // The state leaves the window here: its points move to the map sink (transformed to W and
    // voxelised on its worker thread with map.write_in_background).
    map_writer->add(std::move(si.points_l), (e.T_w_b * T_b_l).cast<float>(), std::move(si.intensity),
                    e.T_w_b.translation());
  }
  info.erase(id);
}

void Olis::Impl::marginalizeIfFull(OlisFrameTiming* timing) {
  const auto t0 = Clock::now();
  while (window->needsMarginalization()) {
    const std::uint64_t oldest = window->stateIds().front();
    finalizeState(oldest);
    window->marginalizeOldest();
  }
  timing->marginalization_ms += msSince(t0);
}

void Olis::Impl::rememberRail(std::uint64_t id, const LidarResult& lr) {
  recent_rails.push_back({id, lr.has_rail, lr.rail.n_l, lr.rail.d_l, lr.rail.sigma_angle_rad, lr.rail.sigma_offset_m,
                          0.5 * (lr.rail.left.point_l + lr.rail.right.point_l)});
  while (recent_rails.size() > static_cast<size_t>(config.rail.plane_baseline_states)) recent_rails.pop_front();
}

void Olis::Impl::progress(double t) {
  if (!progress_sink || config.progress_interval_s <= 0.0 || t < next_progress_t) return;
  next_progress_t = t + config.progress_interval_s;
  double sum = 0.0;
  for (const auto& x : stats.timing) sum += x.total_ms();
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(1);
  os << "olis: t=" << t << " s, " << stats.states << " states, " << stats.keyframes << " keyframes, "
     << distance_m << " m, " << (stats.timing.empty() ? 0.0 : sum / stats.timing.size()) << " ms/frame, rail "
     << (stats.states ? 100.0 * stats.rail_found / stats.states : 0.0) << " %, degenerate " << stats.degenerate_frames;
  progress_sink(os.str());
}

void Olis::Impl::finish() {
  if (finished) return;
  finished = true;
  stats.frames_before_init += frames.size();  // never covered by IMU/odometer data
  frames.clear();
  if (!is_initialized) return;
  for (const auto id : window->stateIds()) finalizeState(id);
}

// ---- Olis

Olis::Olis(const OlisConfig& config, const OlisRig& rig) : impl_(std::make_unique<Impl>(config, rig)) {}
Olis::~Olis() = default;
void Olis::process(const io::SensorMessage& message) { impl_->process(message); }
void Olis::finish() { impl_->finish(); }
bool Olis::initialized() const { return impl_->is_initialized; }
const std::vector<OlisStateEstimate>& Olis::states() const { return impl_->final_states; }
std::vector<io::StampedPose> Olis::trajectory() const {
  std::vector<io::StampedPose> out;
  out.reserve(impl_->final_states.size());
  for (const auto& s : impl_->final_states)
    out.push_back({s.t, s.T_w_b.translation(), Eigen::Quaterniond(s.T_w_b.rotation()).normalized()});
  return out;
}
std::vector<io::StampedPose> Olis::onlineTrajectory() const { return impl_->online; }
const OlisStats& Olis::stats() const { return impl_->stats; }
std::size_t Olis::writeMap(const std::string& path) { return impl_->map_writer->write(path); }
std::size_t Olis::mapVoxelsInMemory() const { return impl_->map_writer->voxelsInMemory(); }
void Olis::setProgressSink(std::function<void(const std::string&)> sink) { impl_->progress_sink = std::move(sink); }

}  // namespace raillomer::pipeline
