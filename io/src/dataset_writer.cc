#include "raillomer/io/dataset_writer.h"

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "raillomer/io/calibration_yaml.h"
#include "raillomer/io/dataset_format.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/image_file.h"
#include "raillomer/io/pcd.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {

// The GNSS covariance is written as its upper triangle; a lower triangle that differs by more
// than this relative amount would be lost, so the writer refuses it.
constexpr double kCovSymmetryRelTol = 1e-12;

void appendValues(std::string& line, std::initializer_list<double> values, const char* what) {
  for (double v : values) {
    if (!std::isfinite(v)) throw std::invalid_argument(std::string("DatasetWriter: non-finite ") + what);
    line += ',';
    line += formatDouble(v);
  }
}

}  // namespace

DatasetWriter::DatasetWriter(const std::string& dir, const Calibration& calibration) : dir_(dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw DataError(dir_, 0, "cannot create dataset folder: " + ec.message());
  writeCalibrationYaml(dir_ + "/" + dataset::kCalibrationFile, calibration);
  open(imu_, dataset::kImuFile, dataset::kImuHeader);
  open(odom_, dataset::kOdometerFile, dataset::kOdometerHeader);
  open(gnss_, dataset::kGnssFile, dataset::kGnssHeader);
  open(gt_tum_, dataset::kGroundTruthTumFile, dataset::kGroundTruthTumHeader);
  open(gt_states_, dataset::kGroundTruthStatesFile, dataset::kGroundTruthStatesHeader);
  open(lidar_, dataset::kLidarIndexFile, dataset::kLidarIndexHeader);
  open(images_, dataset::kImagesIndexFile, dataset::kImagesIndexHeader);
}

DatasetWriter::~DatasetWriter() {
  try {
    close();
  } catch (...) {
    // A destructor must not throw; call close() explicitly to see write errors.
  }
}

void DatasetWriter::open(Sink& sink, const std::string& name, const std::string& header) {
  sink.path = dir_ + "/" + name;
  sink.out.open(sink.path, std::ios::out | std::ios::trunc);
  if (!sink.out) throw DataError(sink.path, 0, "cannot create file");
  sink.out << header << '\n';
}

std::int64_t DatasetWriter::checkTime(Sink& sink, double t_s) {
  if (closed_) throw std::logic_error("DatasetWriter: write after close()");
  const std::int64_t t_ns = secondsToNs(t_s);
  if (sink.any && t_ns <= sink.last_t_ns)
    throw std::invalid_argument("DatasetWriter: " + sink.path + ": time " + formatSeconds9(t_s) +
                                " s is not after the previous one " +
                                formatSeconds9(nsToSeconds(sink.last_t_ns)) +
                                " s (at 1 ns resolution); times must strictly increase");
  sink.any = true;
  sink.last_t_ns = t_ns;
  return t_ns;
}

void DatasetWriter::write(const SensorMessage& m) {
  std::visit(
      [this](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, ImuSample>) writeImu(x);
        else if constexpr (std::is_same_v<T, OdometerSample>) writeOdometer(x);
        else if constexpr (std::is_same_v<T, GnssFix>) writeGnss(x);
        else if constexpr (std::is_same_v<T, LidarFrame>) writeLidar(x);
        else writeImage(x);
      },
      m);
}

void DatasetWriter::writeImu(const ImuSample& s) {
  std::string line = std::to_string(checkTime(imu_, s.t));
  appendValues(line, {s.gyro_b.x(), s.gyro_b.y(), s.gyro_b.z(), s.accel_b.x(), s.accel_b.y(), s.accel_b.z()},
               "IMU value");
  imu_.out << line << '\n';
}

void DatasetWriter::writeOdometer(const OdometerSample& s) {
  std::string line = std::to_string(checkTime(odom_, s.t));
  appendValues(line, {s.speed}, "odometer speed");
  odom_.out << line << '\n';
}

void DatasetWriter::writeGnss(const GnssFix& f) {
  const Eigen::Matrix3d& c = f.cov_enu;
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j)
      if (std::fabs(c(i, j) - c(j, i)) > kCovSymmetryRelTol * std::max(1.0, std::fabs(c(i, j))))
        throw std::invalid_argument("DatasetWriter: GNSS covariance is not symmetric");
  std::string line = std::to_string(checkTime(gnss_, f.t));
  appendValues(line, {f.lat_deg, f.lon_deg, f.height_m, c(0, 0), c(0, 1), c(0, 2), c(1, 1), c(1, 2), c(2, 2)},
               "GNSS value");
  gnss_.out << line << '\n';
}

void DatasetWriter::ensureDir(bool& created, const char* name) {
  if (created) return;
  const std::string path = dir_ + "/" + name;
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw DataError(path, 0, "cannot create folder: " + ec.message());
  created = true;
}

void DatasetWriter::writeLidar(const LidarFrame& f) {
  if (closed_) throw std::logic_error("DatasetWriter: write after close()");
  if (!std::isfinite(f.duration_s) || f.duration_s < 0)
    throw std::invalid_argument("DatasetWriter: LiDAR frame at " + formatDouble(f.t) + " s: duration " +
                                formatDouble(f.duration_s) + " s is not a finite value >= 0");
  const std::int64_t duration_ns = secondsToNs(f.duration_s);
  const double stored_duration_s = nsToSeconds(duration_ns);
  for (std::size_t i = 0; i < f.points.size(); ++i) {
    const LidarPoint& p = f.points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(p.intensity))
      throw std::invalid_argument("DatasetWriter: LiDAR frame at " + formatDouble(f.t) + " s: point " +
                                  std::to_string(i) + " has a non-finite coordinate or intensity");
    if (!pcdTimeOffsetInRange(p.time_offset_s, stored_duration_s))
      throw std::invalid_argument("DatasetWriter: LiDAR frame at " + formatDouble(f.t) + " s: point " +
                                  std::to_string(i) + " has time offset " + formatDouble(f.points[i].time_offset_s) +
                                  " s outside [0, " + formatDouble(stored_duration_s) + "] s (duration at 1 ns)");
  }
  const std::int64_t t_ns = checkTime(lidar_, f.t);
  ensureDir(lidar_dir_created_, dataset::kLidarDir);
  const std::string file = std::string(dataset::kLidarDir) + "/" + std::to_string(t_ns) + dataset::kLidarFileExtension;
  writePcd(dir_ + "/" + file, f.points, stored_duration_s);
  lidar_.out << t_ns << ',' << duration_ns << ',' << f.points.size() << ',' << file << '\n';
}

void DatasetWriter::writeImage(const CameraImage& im) {
  if (closed_) throw std::logic_error("DatasetWriter: write after close()");
  if (im.width <= 0 || im.height <= 0 ||
      im.pixels.size() != static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height))
    throw std::invalid_argument("DatasetWriter: image at " + formatDouble(im.t) + " s: size " +
                                std::to_string(im.width) + "x" + std::to_string(im.height) + " with " +
                                std::to_string(im.pixels.size()) + " pixels; expected positive sizes and width * height pixels");
  const std::int64_t t_ns = checkTime(images_, im.t);
  ensureDir(images_dir_created_, dataset::kImagesDir);
  const std::string file = std::string(dataset::kImagesDir) + "/" + std::to_string(t_ns) + dataset::kImageFileExtension;
  writePng(dir_ + "/" + file, im);
  images_.out << t_ns << ',' << im.width << ',' << im.height << ',' << file << '\n';
}

void DatasetWriter::writeGroundTruth(const GroundTruthState& s) {
  const std::int64_t t_ns = checkTime(gt_states_, s.t);
  gt_tum_.last_t_ns = t_ns;
  const Eigen::Quaterniond& q = s.q_w_b;
  std::string tum = formatSeconds9(s.t);
  for (double v : {s.p_w_b.x(), s.p_w_b.y(), s.p_w_b.z(), q.x(), q.y(), q.z(), q.w()}) {
    if (!std::isfinite(v)) throw std::invalid_argument("DatasetWriter: non-finite ground-truth pose");
    tum += ' ';
    tum += formatDouble(v);
  }
  std::string line = std::to_string(t_ns);
  appendValues(line,
               {s.p_w_b.x(), s.p_w_b.y(), s.p_w_b.z(), q.x(), q.y(), q.z(), q.w(), s.v_w.x(), s.v_w.y(),
                s.v_w.z(), s.accel_bias.x(), s.accel_bias.y(), s.accel_bias.z(), s.gyro_bias.x(),
                s.gyro_bias.y(), s.gyro_bias.z(), s.odom_scale},
               "ground-truth value");
  gt_tum_.out << tum << '\n';
  gt_states_.out << line << '\n';
}

void DatasetWriter::close() {
  if (closed_) return;
  closed_ = true;
  for (Sink* s : {&imu_, &odom_, &gnss_, &gt_tum_, &gt_states_, &lidar_, &images_}) {
    if (!s->out.is_open()) continue;
    s->out.close();
    if (!s->out) throw DataError(s->path, 0, "write failed (disk full or file removed?)");
  }
}

}  // namespace raillomer::io
