#pragma once
// Helpers of the io tests: scratch folders, random valid datasets, file editing.
#include <filesystem>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "raillomer/io/calibration.h"
#include "raillomer/io/dataset_writer.h"
#include "raillomer/io/messages.h"

namespace raillomer::test {

// A fresh empty folder under the system temp dir, unique to this process and name, removed at
// the end of the scope.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("raillomer_io_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string str() const { return path_.string(); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline std::vector<std::string> readLines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

inline void writeLines(const std::string& path, const std::vector<std::string>& lines, bool final_newline = true) {
  std::ofstream out(path, std::ios::trunc);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    out << lines[i];
    if (i + 1 < lines.size() || final_newline) out << '\n';
  }
}

// A calibration with every field set to a distinct non-trivial value.
inline io::Calibration randomCalibration(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto pose = [&] {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(Eigen::Vector4d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, u(rng) + 0.1).normalized())
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * 4.0;
    return T;
  };
  io::Calibration c;
  c.rig_name = "rig-" + std::to_string(rng() % 1000);
  c.gravity = 9.78 + 0.05 * u(rng);
  c.imu_rate_hz = 100 + 400 * u(rng);
  c.imu.gyro_noise_density = 1e-4 * u(rng);
  c.imu.accel_noise_density = 1e-2 * u(rng);
  c.imu.gyro_bias_random_walk = 1e-5 * u(rng);
  c.imu.accel_bias_random_walk = 1e-3 * u(rng);
  c.odom_rate_hz = 10 + 100 * u(rng);
  c.odom_speed_noise = 0.1 * u(rng);
  c.odom_scale_random_walk = 1e-4 * u(rng);
  c.T_b_o = pose();
  c.gnss_rate_hz = 1 + 9 * u(rng);
  c.p_b_ant = Eigen::Vector3d(u(rng), u(rng), u(rng) + 2.0);
  c.gnss_latency_s = 0.1 * (u(rng) - 0.5);
  c.T_b_l = pose();
  c.T_b_c = pose();
  c.origin_lat_deg = 180 * (u(rng) - 0.5);
  c.origin_lon_deg = 360 * (u(rng) - 0.5);
  c.origin_height_m = 1000 * u(rng);
  c.lidar_slot_rate_hz = 1e5 + 4e5 * u(rng);
  return c;
}

// Random valid messages of all three sensors over about duration_s, times with arbitrary
// sub-nanosecond parts (not multiples of 1 ns), so the ns rounding is exercised.
struct RandomDataset {
  std::vector<io::SensorMessage> messages;     // in per-sensor write order
  std::vector<io::GroundTruthState> states;
};

inline RandomDataset randomDataset(std::mt19937_64& rng, int n_imu, int n_odom, int n_gnss, int n_gt) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  RandomDataset d;
  const double t0 = 1000.0 * u(rng);
  // Steps of at least 1 ms keep successive times distinct at 1 ns resolution.
  auto times = [&](int n, double mean_dt) {
    std::vector<double> t;
    double x = t0 + mean_dt * u(rng);
    for (int i = 0; i < n; ++i) {
      t.push_back(x);
      x += 1e-3 + mean_dt * u(rng);
    }
    return t;
  };
  for (double t : times(n_imu, 0.005)) {
    io::ImuSample s;
    s.t = t;
    s.gyro_b = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.1;
    s.accel_b = Eigen::Vector3d(g(rng), g(rng), 9.81 + g(rng));
    d.messages.push_back(s);
  }
  for (double t : times(n_odom, 0.02)) {
    io::OdometerSample s;
    s.t = t;
    s.speed = 30.0 * g(rng);  // signed
    d.messages.push_back(s);
  }
  for (double t : times(n_gnss, 0.3)) {
    io::GnssFix f;
    f.t = t;
    f.lat_deg = 180 * (u(rng) - 0.5);
    f.lon_deg = 360 * (u(rng) - 0.5);
    f.height_m = 100 * g(rng);
    Eigen::Matrix3d a;
    for (int k = 0; k < 9; ++k) a(k / 3, k % 3) = g(rng);
    f.cov_enu = a * a.transpose() + 0.01 * Eigen::Matrix3d::Identity();
    d.messages.push_back(f);
  }
  for (double t : times(n_gt, 0.01)) {
    io::GroundTruthState s;
    s.t = t;
    s.p_w_b = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 100.0;
    s.q_w_b = Eigen::Quaterniond(Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)).normalized());
    s.v_w = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 10.0;
    s.accel_bias = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.01;
    s.gyro_bias = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.001;
    s.odom_scale = 1.0 + 0.01 * g(rng);
    d.states.push_back(s);
  }
  return d;
}

// A LiDAR frame of n random points (coordinates within +-200 m, intensities in [0, 255], time
// offsets in [0, duration_s]; the first and last points sit exactly on the bounds 0 and
// float(duration_s) when n >= 2).
inline io::LidarFrame randomLidarFrame(std::mt19937_64& rng, double t, double duration_s, std::size_t n) {
  std::uniform_real_distribution<float> coord(-200.f, 200.f), intensity(0.f, 255.f);
  std::uniform_real_distribution<double> frac(0.0, 1.0);
  io::LidarFrame f;
  f.t = t;
  f.duration_s = duration_s;
  f.points.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    io::LidarPoint& p = f.points[i];
    p.x = coord(rng);
    p.y = coord(rng);
    p.z = coord(rng) * 0.1f;
    p.intensity = intensity(rng);
    p.time_offset_s = static_cast<float>(duration_s * frac(rng));  // <= float(duration_s): rounding is monotonic
  }
  if (n >= 2) {
    f.points.front().time_offset_s = 0.f;
    f.points.back().time_offset_s = static_cast<float>(duration_s);
  }
  return f;
}

// An image of random 8-bit pixels.
inline io::CameraImage randomImage(std::mt19937_64& rng, double t, int width, int height) {
  io::CameraImage im;
  im.t = t;
  im.width = width;
  im.height = height;
  im.pixels.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  for (auto& px : im.pixels) px = static_cast<std::uint8_t>(rng() & 0xff);
  return im;
}

// Adds n_frames LiDAR frames (0.1 s, n_points points each, 10 Hz) and n_images images (w x h,
// 20 Hz) to d, starting at the time of d's first message (so that equal times across streams
// occur: the first frame, the first image and the first message share one time).
inline void addFramesAndImages(RandomDataset& d, std::mt19937_64& rng, int n_frames, std::size_t n_points, int n_images,
                               int w, int h) {
  const double t0 = d.messages.empty() ? 10.0 : io::messageTime(d.messages.front());
  constexpr double kFrameDurationS = 0.1;
  for (int k = 0; k < n_frames; ++k) d.messages.push_back(randomLidarFrame(rng, t0 + 0.1 * k, kFrameDurationS, n_points));
  for (int k = 0; k < n_images; ++k) d.messages.push_back(randomImage(rng, t0 + 0.05 * k, w, h));
}

inline void writeDataset(const std::string& dir, const io::Calibration& calib, const RandomDataset& d) {
  io::DatasetWriter w(dir, calib);
  for (const auto& m : d.messages) w.write(m);
  for (const auto& s : d.states) w.writeGroundTruth(s);
  w.close();
}

}  // namespace raillomer::test
