#include "raillomer/sim/simulated_stream.h"

#include <algorithm>
#include <cmath>
#include <future>
#include <mutex>

namespace raillomer::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;
// Random-stream ids (random.h): one per process so that each is independent of the others.
enum StreamId : std::uint64_t {
  kImuNoise = 1, kTruth = 2, kOdoNoise = 3, kSlip = 4, kGnssError = 5, kGnssEvents = 6,
  kImuDrop = 7, kOdoDrop = 8, kGnssDrop = 9, kScene = 10, kLidar = 11, kCamera = 12, kLidarDrop = 13,
  kCameraDrop = 14,
};
// Stream priority for equal stamps: IMU, odometer, GNSS, LiDAR, camera.
enum Order : int { kOrderImu = 0, kOrderOdo = 1, kOrderGnss = 2, kOrderLidar = 3, kOrderCamera = 4 };
// Share of the outlier magnitude that goes into the vertical (multipath mostly shifts the
// horizontal solution; the vertical is shifted up to this fraction of it, either sign).
constexpr double kOutlierVerticalShare = 0.5;
}  // namespace

World::World(const Scenario& scenario)
    : track_(scenario.track, scenario.seed),
      profile_(scenario.run),
      trajectory_(track_, profile_, scenario.suspension, scenario.rig.T_v_b, scenario.rig.gravity_mps2,
                  scenario.seed) {}

TruthProcesses::TruthProcesses(const Scenario& scenario) : rng_(streamSeed(scenario.seed, kTruth)) {
  const ImuModelConfig& imu = scenario.rig.imu;
  const OdometerModelConfig& odo = scenario.rig.odometer;
  dt_ = 1.0 / imu.rate_hz;
  gyro_rw_step_ = imu.gyro_bias_random_walk * std::sqrt(dt_);
  accel_rw_step_ = imu.accel_bias_random_walk * std::sqrt(dt_);
  for (int i = 0; i < 3; ++i) gyro_bias_[i] = rng_.normal(imu.gyro_bias_initial_sigma);
  for (int i = 0; i < 3; ++i) accel_bias_[i] = rng_.normal(imu.accel_bias_initial_sigma);
  scale_mean_ = odo.scale_mean;
  scale_phi_ = std::exp(-dt_ / odo.scale_correlation_time_s);
  scale_drive_ = odo.scale_sigma * std::sqrt(1.0 - scale_phi_ * scale_phi_);
  scale_dev_ = rng_.normal(odo.scale_sigma);
}

void TruthProcesses::step() {
  for (int i = 0; i < 3; ++i) gyro_bias_[i] += rng_.normal(gyro_rw_step_);
  for (int i = 0; i < 3; ++i) accel_bias_[i] += rng_.normal(accel_rw_step_);
  scale_dev_ = scale_phi_ * scale_dev_ + rng_.normal(scale_drive_);
}

std::size_t imuTickCount(const Scenario& scenario, const SpeedProfile& profile) {
  // 1e-9: a duration that is an exact multiple of the period keeps its last sample.
  return static_cast<std::size_t>(std::floor(profile.duration() * scenario.rig.imu.rate_hz + 1e-9)) + 1;
}

io::GroundTruthState groundTruth(const KinematicState& st, const TruthProcesses& truth) {
  io::GroundTruthState g;
  g.t = st.t;
  g.p_w_b = st.p_w_b;
  g.q_w_b = st.q_w_b;
  g.v_w = st.v_w;
  g.accel_bias = truth.accelBias();
  g.gyro_bias = truth.gyroBias();
  g.odom_scale = truth.odomScale();
  return g;
}

SimulatedStream::Dropouts::Dropouts(const StreamTiming& t, std::uint64_t seed) : timing(t), rng(seed) {
  if (timing.dropout_rate_per_s > 0.0) {
    gap_begin = rng.exponential(1.0 / timing.dropout_rate_per_s);
    gap_end = gap_begin + rng.exponential(timing.dropout_mean_length_s);
  }
}

bool SimulatedStream::Dropouts::dropped(double t) {
  for (const auto& iv : timing.dropout_intervals_s) {
    if (t >= iv.first && t <= iv.second) return true;
  }
  if (timing.dropout_rate_per_s <= 0.0) return false;
  while (t > gap_end) {
    gap_begin = gap_end + rng.exponential(1.0 / timing.dropout_rate_per_s);
    gap_end = gap_begin + rng.exponential(timing.dropout_mean_length_s);
  }
  return t >= gap_begin;
}

SimulatedStream::SimulatedStream(const Scenario& scenario, SensorSelection sensors)
    : scenario_(scenario),
      calibration_(scenario.calibration()),
      world_(std::make_unique<World>(scenario_)),
      enu_(scenario.origin),
      truth_(scenario_),
      imu_noise_rng_(streamSeed(scenario.seed, kImuNoise)),
      odo_noise_rng_(streamSeed(scenario.seed, kOdoNoise)),
      slip_rng_(streamSeed(scenario.seed, kSlip)),
      gnss_error_rng_(streamSeed(scenario.seed, kGnssError)),
      gnss_event_rng_(streamSeed(scenario.seed, kGnssEvents)),
      imu_drop_(scenario_.imu_timing, streamSeed(scenario.seed, kImuDrop)),
      odo_drop_(scenario_.odometer_timing, streamSeed(scenario.seed, kOdoDrop)),
      gnss_drop_(scenario_.gnss_timing, streamSeed(scenario.seed, kGnssDrop)),
      lidar_drop_(scenario_.lidar_timing, streamSeed(scenario.seed, kLidarDrop)),
      camera_drop_(scenario_.camera_timing, streamSeed(scenario.seed, kCameraDrop)) {
  const RigConfig& rig = scenario_.rig;
  tick_count_ = sim::imuTickCount(scenario_, world_->profile());
  odo_every_ = static_cast<int>(std::lround(rig.imu.rate_hz / rig.odometer.rate_hz));
  gnss_every_ = static_cast<int>(std::lround(rig.imu.rate_hz / rig.gnss.rate_hz));
  // Continuous white-noise density -> per-sample sigma (the one place this conversion happens).
  imu_gyro_sigma_ = rig.imu.gyro_noise_density * std::sqrt(rig.imu.rate_hz);
  imu_accel_sigma_ = rig.imu.accel_noise_density * std::sqrt(rig.imu.rate_hz);
  min_offset_ = std::min({scenario_.imu_timing.clock_offset_s, scenario_.odometer_timing.clock_offset_s,
                          scenario_.gnss_timing.clock_offset_s});
  if (sensors.lidar || sensors.camera) {
    scene_ = std::make_unique<Scene>(world_->track(), scenario_.scene, streamSeed(scenario.seed, kScene));
  }
  if (sensors.lidar) {
    lidar_ = std::make_unique<LidarModel>(rig.lidar, streamSeed(scenario.seed, kLidar));
    lidar_every_ = static_cast<std::size_t>(std::lround(rig.imu.rate_hz / rig.lidar.rate_hz));
    min_offset_ = std::min(min_offset_, scenario_.lidar_timing.clock_offset_s);
  }
  if (sensors.camera) {
    camera_ = std::make_unique<CameraModel>(rig.camera, streamSeed(scenario.seed, kCamera));
    camera_every_ = static_cast<std::size_t>(std::lround(rig.imu.rate_hz / rig.camera.rate_hz));
    min_offset_ = std::min(min_offset_, scenario_.camera_timing.clock_offset_s);
  }
  gnss_phi_ = std::exp(-1.0 / (rig.gnss.rate_hz * rig.gnss.correlation_time_s));
  gnss_error_ = Eigen::Vector3d(gnss_error_rng_.normal(rig.gnss.horizontal_sigma_m),
                                gnss_error_rng_.normal(rig.gnss.horizontal_sigma_m),
                                gnss_error_rng_.normal(rig.gnss.vertical_sigma_m));
}

SimulatedStream::~SimulatedStream() = default;

void SimulatedStream::push(double stamp, int order, io::SensorMessage m) {
  const std::lock_guard<std::mutex> lock(push_mutex_);
  queue_.push_back(Pending{stamp, order, sequence_++, std::move(m)});
  std::push_heap(queue_.begin(), queue_.end(), Later{});
  max_pending_ = std::max(max_pending_, queue_.size());
}

std::optional<io::SensorMessage> SimulatedStream::next() {
  const double period = 1.0 / scenario_.rig.imu.rate_hz;
  while (true) {
    if (!queue_.empty()) {
      // Every message still to be generated has a stamp >= (next tick time) + min offset.
      const bool done = next_tick_ >= tick_count_;
      if (done || queue_.front().stamp < static_cast<double>(next_tick_) * period + min_offset_) {
        std::pop_heap(queue_.begin(), queue_.end(), Later{});
        io::SensorMessage m = std::move(queue_.back().message);
        queue_.pop_back();
        return m;
      }
    }
    if (next_tick_ >= tick_count_) return std::nullopt;
    tick();
  }
}

void SimulatedStream::tick() {
  const std::size_t k = next_tick_++;
  const double t = static_cast<double>(k) / scenario_.rig.imu.rate_hz;
  const KinematicState st = world_->trajectory().state(t);
  if (gt_sink_) gt_sink_(groundTruth(st, truth_));

  io::ImuSample imu;
  imu.t = t + scenario_.imu_timing.clock_offset_s;
  for (int i = 0; i < 3; ++i) imu.gyro_b[i] = st.omega_b[i] + truth_.gyroBias()[i] + imu_noise_rng_.normal(imu_gyro_sigma_);
  for (int i = 0; i < 3; ++i)
    imu.accel_b[i] = st.specific_force_b[i] + truth_.accelBias()[i] + imu_noise_rng_.normal(imu_accel_sigma_);
  if (!imu_drop_.dropped(t)) push(imu.t, kOrderImu, imu);

  if (k % static_cast<std::size_t>(odo_every_) == 0) odometer(st, t);
  if (k % static_cast<std::size_t>(gnss_every_) == 0) gnss(st, t);
  const bool lidar_due = lidar_every_ > 0 && k % lidar_every_ == 0;
  const bool camera_due = camera_every_ > 0 && k % camera_every_ == 0;
  if (lidar_due && camera_due) {
    // Both models are independent and each is only partly parallel: render the image on its own
    // thread while this one casts the LiDAR frame (same results as sequential: both are pure
    // functions of the time and their seeds).
    std::future<void> image = std::async(std::launch::async, [this, t] { cameraImage(t); });
    lidarFrame(t);
    image.get();
  } else if (lidar_due) {
    lidarFrame(t);
  } else if (camera_due) {
    cameraImage(t);
  }
  truth_.step();
}

void SimulatedStream::lidarFrame(double t) {
  const double frame_s = 1.0 / scenario_.rig.lidar.rate_hz;
  // Only frames that end inside the run (1e-9: a frame ending exactly at the last tick counts).
  if (t + frame_s > world_->profile().duration() + 1e-9) return;
  if (lidar_drop_.dropped(t)) return;
  const Trajectory& traj = world_->trajectory();
  const Eigen::Isometry3d T_b_l = scenario_.rig.T_b_l;
  const double s = world_->profile().chainage(t);
  const SceneView view = scene_->view(s - kViewHalfLengthM, s + kViewHalfLengthM);
  io::LidarFrame frame = lidar_->frame(t, view, [&](double tau) { return traj.imuPose(tau) * T_b_l; });
  frame.t = t + scenario_.lidar_timing.clock_offset_s;
  const double stamp = frame.t;
  push(stamp, kOrderLidar, std::move(frame));
}

void SimulatedStream::cameraImage(double t) {
  if (camera_drop_.dropped(t)) return;
  const Trajectory& traj = world_->trajectory();
  const Eigen::Isometry3d T_b_c = scenario_.rig.T_b_c;
  const double s = world_->profile().chainage(t);
  const SceneView view = scene_->view(s - kViewHalfLengthM, s + kViewHalfLengthM);
  RenderConditions conditions;
  conditions.night = scenario_.night;
  conditions.in_tunnel = world_->track().inTunnel(s);
  io::CameraImage image = camera_->render(t, conditions, view, [&](double tau) { return traj.imuPose(tau) * T_b_c; });
  image.t = t + scenario_.camera_timing.clock_offset_s;
  const double stamp = image.t;
  push(stamp, kOrderCamera, std::move(image));
}

void SimulatedStream::odometer(const KinematicState& st, double t) {
  const RigConfig& rig = scenario_.rig;
  const OdometerModelConfig& cfg = rig.odometer;
  const WheelSlipConfig& slip = scenario_.slip();
  const Eigen::Matrix3d R_w_b = st.q_w_b.toRotationMatrix();
  const Eigen::Vector3d p_b_o = rig.T_b_o.translation();
  const Eigen::Vector3d v_w_o = st.v_w + R_w_b * st.omega_b.cross(p_b_o);
  const double true_speed = (R_w_b * rig.T_b_o.linear()).col(0).dot(v_w_o);

  // Slip / slide bursts: Poisson starts while accelerating or braking harder than min_accel.
  const double dt = 1.0 / cfg.rate_hz;
  const double u = slip_rng_.uniform();
  if (t >= burst_begin_ + burst_duration_) {
    const bool traction = st.accel_mps2 > slip.min_accel_mps2;
    const bool braking = st.accel_mps2 < -slip.min_accel_mps2;
    const double rate_per_s = traction ? slip.traction_bursts_per_min / 60.0
                              : braking ? slip.braking_bursts_per_min / 60.0 : 0.0;
    if (rate_per_s > 0.0 && u < rate_per_s * dt) {
      burst_begin_ = t;
      burst_duration_ = slip_rng_.uniform(slip.duration_min_s, slip.duration_max_s);
      burst_magnitude_ = traction ? slip_rng_.uniform(slip.slip_min, slip.slip_max)
                                  : -slip_rng_.uniform(slip.slide_min, slip.slide_max);
    }
  }
  double e = 0.0;
  if (t >= burst_begin_ && t < burst_begin_ + burst_duration_) {
    e = burst_magnitude_ * std::sin(kPi * (t - burst_begin_) / burst_duration_);
  }
  const double c = truth_.odomScale();
  double measured = true_speed / c * (1.0 + e) + odo_noise_rng_.normal(cfg.speed_noise_mps);
  if (cfg.quantization_mps > 0.0) measured = std::round(measured / cfg.quantization_mps) * cfg.quantization_mps;

  const bool emitted = !odo_drop_.dropped(t);
  if (emitted) {
    io::OdometerSample o;
    o.t = t + scenario_.odometer_timing.clock_offset_s;
    o.speed = measured;
    push(o.t, kOrderOdo, o);
  }
  if (odo_sink_) odo_sink_(OdometerDiagnostics{t, true_speed, c, e, emitted});
}

void SimulatedStream::gnss(const KinematicState& st, double t) {
  const GnssModelConfig& cfg = scenario_.rig.gnss;
  const Track& track = world_->track();
  if (t > 0.0) {  // the initial error was drawn in the constructor
    const double drive = std::sqrt(1.0 - gnss_phi_ * gnss_phi_);
    gnss_error_.x() = gnss_phi_ * gnss_error_.x() + drive * gnss_error_rng_.normal(cfg.horizontal_sigma_m);
    gnss_error_.y() = gnss_phi_ * gnss_error_.y() + drive * gnss_error_rng_.normal(cfg.horizontal_sigma_m);
    gnss_error_.z() = gnss_phi_ * gnss_error_.z() + drive * gnss_error_rng_.normal(cfg.vertical_sigma_m);
  }
  GnssDiagnostics d;
  d.t = t;
  const double s = st.chainage_m;
  d.in_tunnel = track.inTunnel(s);
  d.near_portal = !d.in_tunnel && track.distanceToPortal(s) < cfg.portal_zone_m;
  const double factor = d.near_portal ? cfg.portal_sigma_factor : 1.0;
  d.error_w = factor * gnss_error_;
  // Fixed number of draws per epoch keeps the event stream aligned whatever happens.
  const double u_outlier = gnss_event_rng_.uniform();
  const double magnitude = gnss_event_rng_.uniform(cfg.outlier_min_m, cfg.outlier_max_m);
  const double angle = gnss_event_rng_.uniform(0.0, 2.0 * kPi);
  const double vertical = gnss_event_rng_.uniform(-1.0, 1.0);
  const double u_optimistic = gnss_event_rng_.uniform();
  const double p_outlier = d.near_portal ? cfg.portal_outlier_probability : cfg.outlier_probability;
  if (u_outlier < p_outlier) {
    d.outlier = true;
    d.error_w += magnitude * Eigen::Vector3d(std::cos(angle), std::sin(angle), kOutlierVerticalShare * vertical);
  }
  if (t >= optimistic_until_ && u_optimistic < cfg.optimistic_episodes_per_min / 60.0 / cfg.rate_hz) {
    optimistic_until_ = t + cfg.optimistic_duration_s;
  }
  d.optimistic = t < optimistic_until_;
  d.true_antenna_w = st.p_w_b + st.q_w_b * scenario_.rig.p_b_ant;
  d.emitted = !d.in_tunnel && !gnss_drop_.dropped(t);
  if (d.emitted) {
    const double report = cfg.reported_sigma_scale * factor * (d.optimistic ? cfg.optimistic_factor : 1.0);
    const io::Geodetic g = enu_.toGeodetic(d.true_antenna_w + d.error_w);
    io::GnssFix fix;
    fix.t = t + scenario_.gnss_timing.clock_offset_s;
    fix.lat_deg = g.lat_deg;
    fix.lon_deg = g.lon_deg;
    fix.height_m = g.height_m;
    const double sh = report * cfg.horizontal_sigma_m, sv = report * cfg.vertical_sigma_m;
    fix.cov_enu = Eigen::Vector3d(sh * sh, sh * sh, sv * sv).asDiagonal();
    push(fix.t, kOrderGnss, fix);
  }
  if (gnss_sink_) gnss_sink_(d);
}

SimulatedGroundTruth::SimulatedGroundTruth(const Scenario& scenario)
    : scenario_(scenario), world_(std::make_unique<World>(scenario_)), truth_(scenario_) {
  tick_count_ = sim::imuTickCount(scenario_, world_->profile());
}

std::optional<io::GroundTruthState> SimulatedGroundTruth::next() {
  if (next_tick_ >= tick_count_) return std::nullopt;
  const double t = static_cast<double>(next_tick_++) / scenario_.rig.imu.rate_hz;
  const io::GroundTruthState g = groundTruth(world_->trajectory().state(t), truth_);
  truth_.step();
  return g;
}

}  // namespace raillomer::sim
