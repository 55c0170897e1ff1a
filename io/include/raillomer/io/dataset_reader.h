#pragma once
// Reads a RailLoMer dataset folder (docs/DATASET.md) back into messages, streaming: each sensor
// file is read line by line and merged in time order with one pending message per file, so
// memory stays bounded whatever the length of the recording. LiDAR frames (lidar.csv +
// lidar/*.pcd) and camera images (images.csv + images/*.png) are merged from their index files;
// a frame file is loaded only when its message is returned (one file per next() call).
//
// Every problem throws DataError naming the file, the line and what was expected: a missing
// file, a wrong header (the units are part of the column names), a wrong column count, a
// non-numeric, NaN or infinite field, a time not strictly after the previous line of the same
// file (unsorted or duplicate), a truncated last line, or an implausible value (latitude out of
// range, covariance not positive, quaternion not unit). Index lines name an existing frame file
// whose point count / image size matches the line (else DataError naming the index file and
// line); errors inside a .pcd / .png file name that file (and header line or point index) and,
// in the message, the index line that lists it.
#include <memory>
#include <optional>
#include <string>

#include "raillomer/io/calibration.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/messages.h"
#include "raillomer/io/sensor_stream.h"

namespace raillomer::io {

class DatasetReader : public SensorStream {
 public:
  // Opens dir: reads calibration.yaml and checks the headers of imu.csv, odometer.csv and
  // gnss.csv (all required; a sensor without data has a header-only file) and of lidar.csv and
  // images.csv (optional: absent in datasets written before them means no LiDAR / camera; a
  // lidar/ or images/ folder without its index file is an error).
  explicit DatasetReader(const std::string& dir);
  ~DatasetReader() override;

  // Next message in time order. Equal times across files come IMU, then odometer, then GNSS,
  // then LiDAR, then camera (the order of SensorMessage's alternatives).
  std::optional<SensorMessage> next() override;
  const Calibration& calibration() const override { return calibration_; }

  // Whether groundtruth_states.csv exists, and a new streaming reader of it.
  bool hasGroundTruth() const;
  std::unique_ptr<GroundTruthSource> groundTruth() const;

  const std::string& directory() const { return dir_; }

 private:
  struct Impl;
  std::string dir_;
  Calibration calibration_;
  std::unique_ptr<Impl> impl_;
};

// Streaming reader of a groundtruth_states.csv file (full state: pose, velocity, biases, scale).
class GroundTruthStatesReader : public GroundTruthSource {
 public:
  explicit GroundTruthStatesReader(const std::string& path);
  ~GroundTruthStatesReader() override;
  std::optional<GroundTruthState> next() override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace raillomer::io
