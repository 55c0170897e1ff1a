#pragma once
// The simulated sensor stream (issue 4): IMU, wheel odometer and GNSS generated lazily, tick by
// tick on the IMU clock, and merged in time order with their clock offsets; memory stays bounded
// (a look-ahead of at most the spread of the clock offsets), so a 25 km run streams through.
//
// Sensor models (units in scenario.h):
//  IMU   ideal rate/specific force from Trajectory + bias + white noise. Discretization: white
//        noise sigma per sample = density * sqrt(rate); bias random walk step sigma =
//        random_walk_density * sqrt(dt); initial biases drawn once.
//  Odo   signed speed along the odometer x axis of the true velocity of the odometer point,
//        divided by the scale c (paper eq. 6: c * measured = true), c = mean + first-order
//        Gauss-Markov drift, plus white noise and quantization; slip (traction) and slide
//        (braking) bursts multiply the reading by (1 + e(t)), e a half-sine bump.
//  GNSS  antenna position (lever arm p_b_ant) + first-order Gauss-Markov error per axis,
//        multipath outliers, no fix inside tunnels, degraded near portals; reported covariance
//        from the nominal sigma, sometimes optimistic; output in WGS84 via io::LocalEnu.
//  LiDAR (issue 5, on request) one frame per 1 / lidar.rate_hz, stamped at its start, cast into the
//        Scene from the moving sensor (LidarModel); only frames that end inside the run.
//  Camera (issue 5, on request) one image per 1 / camera.rate_hz at mid-exposure time, rendered
//        from the same Scene (CameraModel); night from the scenario, tunnel lighting from the track.
// Ground truth is the true state at every IMU tick (true time, before the clock offsets).
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <queue>
#include <vector>

#include "raillomer/io/geodesy.h"
#include "raillomer/io/sensor_stream.h"
#include "raillomer/sim/camera_model.h"
#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/random.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/scenario.h"

namespace raillomer::sim {

// Track + speed profile + body trajectory of one scenario.
class World {
 public:
  explicit World(const Scenario& scenario);
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  const Track& track() const { return track_; }
  const SpeedProfile& profile() const { return profile_; }
  const Trajectory& trajectory() const { return trajectory_; }

 private:
  Track track_;
  SpeedProfile profile_;
  Trajectory trajectory_;
};

// The random processes that belong to the ground truth (IMU biases, odometer scale), stepped at
// every IMU tick; shared by SimulatedStream and SimulatedGroundTruth so both see the same values.
class TruthProcesses {
 public:
  explicit TruthProcesses(const Scenario& scenario);
  // Values at the current tick.
  const Eigen::Vector3d& gyroBias() const { return gyro_bias_; }
  const Eigen::Vector3d& accelBias() const { return accel_bias_; }
  double odomScale() const { return scale_mean_ + scale_dev_; }
  void step();  // advance by one IMU period

 private:
  Random rng_;
  double dt_, gyro_rw_step_, accel_rw_step_, scale_mean_, scale_phi_, scale_drive_;
  Eigen::Vector3d gyro_bias_, accel_bias_;
  double scale_dev_ = 0.0;
};

// Side information for previews and tests (true values behind each measurement).
struct OdometerDiagnostics {
  double t = 0.0;           // true time
  double true_speed = 0.0;  // m/s, signed along O x
  double odom_scale = 1.0;
  double slip = 0.0;        // relative slip/slide error applied (0 outside bursts)
  bool emitted = false;     // false when dropped
};
struct GnssDiagnostics {
  double t = 0.0;
  Eigen::Vector3d true_antenna_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d error_w = Eigen::Vector3d::Zero();  // fix minus truth (ENU)
  bool in_tunnel = false;
  bool near_portal = false;
  bool outlier = false;
  bool optimistic = false;
  bool emitted = false;     // false in tunnels and dropouts
};

// Which of the expensive sensors a stream generates (IMU, odometer and GNSS always).
struct SensorSelection {
  bool lidar = false;
  bool camera = false;
  static SensorSelection all() { return {true, true}; }
};

class SimulatedStream : public io::SensorStream {
 public:
  explicit SimulatedStream(const Scenario& scenario, SensorSelection sensors = {});
  ~SimulatedStream() override;
  SimulatedStream(const SimulatedStream&) = delete;  // holds references into its own members
  SimulatedStream& operator=(const SimulatedStream&) = delete;

  std::optional<io::SensorMessage> next() override;
  const io::Calibration& calibration() const override { return calibration_; }

  // Called for every IMU tick with the ground truth, as the stream is generated.
  void setGroundTruthSink(std::function<void(const io::GroundTruthState&)> sink) { gt_sink_ = std::move(sink); }
  void setOdometerDiagnosticsSink(std::function<void(const OdometerDiagnostics&)> sink) {
    odo_sink_ = std::move(sink);
  }
  void setGnssDiagnosticsSink(std::function<void(const GnssDiagnostics&)> sink) { gnss_sink_ = std::move(sink); }

  const World& world() const { return *world_; }
  const Scenario& scenario() const { return scenario_; }
  // The 3-D scene (built only when LiDAR or camera is selected, else null).
  const Scene* scene() const { return scene_.get(); }
  // Chainage interval a sensor frame at chainage s needs from the scene (m either side).
  static constexpr double kViewHalfLengthM = 320.0;
  std::size_t imuTickCount() const { return tick_count_; }  // ticks in the whole run
  // Largest number of messages held back so far for the time-ordered merge: bounded by the spread
  // of the clock offsets times the total message rate, whatever the run length.
  std::size_t maxPending() const { return max_pending_; }

 private:
  struct Dropouts {
    Dropouts(const StreamTiming& timing, std::uint64_t seed);
    bool dropped(double t);  // t non-decreasing between calls
    const StreamTiming& timing;
    Random rng;
    double gap_begin = 0.0, gap_end = -1.0;
  };
  struct Pending {
    double stamp;
    int order;  // stream priority for equal stamps: IMU, odometer, GNSS, LiDAR, camera
    std::uint64_t sequence;
    io::SensorMessage message;
  };
  struct Later {
    bool operator()(const Pending& a, const Pending& b) const {
      if (a.stamp != b.stamp) return a.stamp > b.stamp;
      if (a.order != b.order) return a.order > b.order;
      return a.sequence > b.sequence;
    }
  };
  void tick();
  void push(double stamp, int order, io::SensorMessage m);
  void odometer(const KinematicState& st, double t);
  void gnss(const KinematicState& st, double t);
  void lidarFrame(double t);
  void cameraImage(double t);

  Scenario scenario_;
  io::Calibration calibration_;
  std::unique_ptr<World> world_;
  io::LocalEnu enu_;
  TruthProcesses truth_;
  Random imu_noise_rng_, odo_noise_rng_, slip_rng_, gnss_error_rng_, gnss_event_rng_;
  Dropouts imu_drop_, odo_drop_, gnss_drop_, lidar_drop_, camera_drop_;
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<LidarModel> lidar_;
  std::unique_ptr<CameraModel> camera_;
  std::size_t lidar_every_ = 0, camera_every_ = 0;  // IMU ticks per frame (0: not generated)
  std::size_t tick_count_ = 0, next_tick_ = 0;
  int odo_every_ = 1, gnss_every_ = 1;
  double imu_gyro_sigma_, imu_accel_sigma_, min_offset_;
  std::uint64_t sequence_ = 0;
  std::size_t max_pending_ = 0;
  std::vector<Pending> queue_;
  std::mutex push_mutex_;  // the camera image is pushed from its own thread  // a heap ordered by Later (earliest on top): frames are moved out, not copied
  // Odometer slip burst state.
  double burst_begin_ = 0.0, burst_duration_ = 0.0, burst_magnitude_ = 0.0;
  // GNSS state.
  Eigen::Vector3d gnss_error_ = Eigen::Vector3d::Zero();
  double gnss_phi_ = 0.0;
  double optimistic_until_ = -1.0;
  std::function<void(const io::GroundTruthState&)> gt_sink_;
  std::function<void(const OdometerDiagnostics&)> odo_sink_;
  std::function<void(const GnssDiagnostics&)> gnss_sink_;
};

// Ground truth at every IMU tick (true time), independent of the sensor stream.
class SimulatedGroundTruth : public io::GroundTruthSource {
 public:
  explicit SimulatedGroundTruth(const Scenario& scenario);
  std::optional<io::GroundTruthState> next() override;

 private:
  Scenario scenario_;
  std::unique_ptr<World> world_;
  TruthProcesses truth_;
  std::size_t tick_count_ = 0, next_tick_ = 0;
};

// Number of IMU ticks of a run: samples at k / rate for k = 0 .. floor(duration * rate).
std::size_t imuTickCount(const Scenario& scenario, const SpeedProfile& profile);
// Ground truth of one tick.
io::GroundTruthState groundTruth(const KinematicState& st, const TruthProcesses& truth);

}  // namespace raillomer::sim
