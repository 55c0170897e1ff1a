#pragma once
// Writes a RailLoMer dataset folder (format: docs/DATASET.md):
//   calibration.yaml, imu.csv, odometer.csv, gnss.csv, groundtruth.tum, groundtruth_states.csv,
//   lidar.csv + lidar/<t_ns>.pcd (one binary PCD per LiDAR frame), images.csv +
//   images/<t_ns>.png (one 8-bit gray PNG per camera image).
// Every index and sensor file is created with its header; a stream without LiDAR or camera
// leaves lidar.csv / images.csv header-only (the folders lidar/ and images/ are created with
// the first frame / image).
// Sensor timestamps are written as integer nanoseconds (llround(t * 1e9)); the reader returns
// t_ns / 1e9, which is within 0.5 ns of the written double. Every other number is written in
// the shortest form that parses back to the identical double (std::to_chars), so values
// round-trip bit-exactly. Each file must receive strictly increasing times; write() and
// writeGroundTruth() throw std::invalid_argument on a non-increasing time or a non-finite
// value (a caller bug: the file would be unreadable).
#include <cstdint>
#include <fstream>
#include <string>

#include "raillomer/io/calibration.h"
#include "raillomer/io/messages.h"

namespace raillomer::io {

class DatasetWriter {
 public:
  // Creates dir (and parents) if needed, writes calibration.yaml and the headers of all files.
  // Throws DataError when a file cannot be created.
  DatasetWriter(const std::string& dir, const Calibration& calibration);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Appends to imu.csv / odometer.csv / gnss.csv according to the alternative held; a LidarFrame
  // is written to lidar/<t_ns>.pcd, then listed in lidar.csv (t_ns, duration_ns, points, file),
  // a CameraImage to images/<t_ns>.png, then listed in images.csv (t_ns, width, height, file), so
  // an index line never names a file that was not completely written. A frame must have a
  // finite duration >= 0 and finite points with time offsets in [0, duration] (checked against
  // the duration rounded to ns, as the reader sees it); an image positive sizes and width *
  // height pixels; otherwise std::invalid_argument and nothing is written.
  void write(const SensorMessage& m);
  // Appends to groundtruth.tum (pose, 9-decimal seconds) and groundtruth_states.csv (full state).
  void writeGroundTruth(const GroundTruthState& s);
  // Flushes and closes all files; throws DataError if a write failed. The destructor also
  // closes (without throwing). Calling write() after close() throws std::logic_error.
  void close();

  const std::string& directory() const { return dir_; }

 private:
  struct Sink {
    std::string path;
    std::ofstream out;
    std::int64_t last_t_ns = 0;
    bool any = false;
  };
  void open(Sink& sink, const std::string& name, const std::string& header);
  std::int64_t checkTime(Sink& sink, double t_s);
  void writeImu(const ImuSample& s);
  void writeOdometer(const OdometerSample& s);
  void writeGnss(const GnssFix& f);
  void writeLidar(const LidarFrame& f);
  void writeImage(const CameraImage& im);
  void ensureDir(bool& created, const char* name);

  std::string dir_;
  bool closed_ = false;
  Sink imu_, odom_, gnss_, gt_tum_, gt_states_, lidar_, images_;
  bool lidar_dir_created_ = false, images_dir_created_ = false;
};

}  // namespace raillomer::io
