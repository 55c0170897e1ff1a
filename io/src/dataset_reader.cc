#include "raillomer/io/dataset_reader.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

#include "line_reader.h"
#include "raillomer/io/calibration_yaml.h"
#include "raillomer/io/dataset_format.h"
#include "raillomer/io/image_file.h"
#include "raillomer/io/pcd.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {

// Unit quaternion tolerance for ground-truth orientations: the writer emits exact doubles of a
// normalized quaternion (norm error ~1e-16); 1e-6 also admits 7-digit hand-made files.
constexpr double kQuaternionNormTolerance = 1e-6;
// Cauchy-Schwarz check of a covariance: |c_ij| <= sqrt(c_ii c_jj) (1 + this), the margin
// allowing for the last-digit rounding of a perfectly correlated pair.
constexpr double kCorrelationMargin = 1e-9;

std::vector<std::string> splitHeader(const std::string& header) {
  std::vector<std::string> names;
  std::vector<std::string_view> parts;
  detail::splitChar(header, ',', parts);
  for (auto p : parts) names.emplace_back(p);
  return names;
}

// A CSV file of the dataset: header check, then rows of an integer ns time + finite doubles.
class CsvSensorFile {
 public:
  CsvSensorFile(const std::string& path, const std::string& what, const std::string& header)
      : reader_(path, what), columns_(splitHeader(header)) {
    std::string line;
    if (!reader_.next(line)) throw DataError(path, 1, "empty file; expected the header line '" + header + "'");
    std::vector<std::string_view> found;
    detail::splitChar(line, ',', found);
    for (std::size_t i = 0; i < std::max(found.size(), columns_.size()); ++i) {
      const std::string f = i < found.size() ? std::string(found[i]) : "<missing>";
      const std::string e = i < columns_.size() ? columns_[i] : "<nothing>";
      if (f != e)
        reader_.fail("bad header: column " + std::to_string(i + 1) + " is '" + f + "', expected '" + e +
                     "' (the header carries the units and must be exactly '" + header + "')");
    }
  }

  // Reads the next row, checking the column count and the time column; false at end of file.
  // The fields stay valid until the next call.
  bool nextRaw(std::int64_t& t_ns, const std::vector<std::string_view>*& fields) {
    if (!reader_.next(line_)) return false;
    detail::splitChar(line_, ',', fields_);
    if (fields_.size() != columns_.size())
      reader_.fail("wrong column count: found " + std::to_string(fields_.size()) + " comma-separated fields, expected " +
                   std::to_string(columns_.size()) + " (" + joinedColumns() + ")");
    const auto t = parseInt64(fields_[0]);
    if (!t)
      reader_.fail("column 1 (" + columns_[0] + "): '" + std::string(fields_[0]) +
                   "' is not an integer; expected the time in integer nanoseconds");
    if (any_ && *t <= last_t_ns_)
      reader_.fail("time " + std::to_string(*t) + " ns is " + (*t == last_t_ns_ ? "a duplicate of" : "before") +
                   " the previous line's " + std::to_string(last_t_ns_) + " ns; expected strictly increasing times");
    any_ = true;
    last_t_ns_ = *t;
    t_ns = *t;
    fields = &fields_;
    return true;
  }

  // Reads the next row of an integer ns time + finite doubles; false at end of file.
  bool next(std::int64_t& t_ns, std::vector<double>& values) {
    const std::vector<std::string_view>* fields = nullptr;
    if (!nextRaw(t_ns, fields)) return false;
    values.resize(columns_.size() - 1);
    for (std::size_t i = 1; i < columns_.size(); ++i) values[i - 1] = detail::finiteField(reader_, fields_, i, columns_[i]);
    return true;
  }

  long lineNumber() const { return reader_.lineNumber(); }
  const std::string& path() const { return reader_.path(); }
  [[noreturn]] void fail(const std::string& message) const { reader_.fail(message); }
  const std::string& column(std::size_t i) const { return columns_[i]; }

 private:
  std::string joinedColumns() const {
    std::string s;
    for (const auto& c : columns_) s += (s.empty() ? "" : ",") + c;
    return s;
  }
  detail::LineReader reader_;
  std::vector<std::string> columns_;
  std::string line_;
  std::vector<std::string_view> fields_;
  std::int64_t last_t_ns_ = 0;
  bool any_ = false;
};

// One line of lidar.csv (a = duration_ns, b = points) or images.csv (a = width, b = height).
struct IndexEntry {
  std::int64_t t_ns = 0;
  std::int64_t a = 0, b = 0;
  std::string file;  // relative to the dataset folder, e.g. "lidar/123.pcd"
  long line = 0;     // 1-based line in the index file
};

// lidar.csv or images.csv: rows t_ns, two integer columns, the relative path of the frame file.
// Optional: absent means no such sensor (a dataset written before part 2); then the folder must
// be absent too (frame files without their index would be silently ignored).
class IndexFile {
 public:
  IndexFile(const std::string& dir, const char* name, const std::string& what, const char* header, const char* subdir,
            const char* extension, std::int64_t min_a, std::int64_t min_b)
      : dir_(dir), subdir_(subdir), extension_(extension), min_a_(min_a), min_b_(min_b) {
    const std::string path = dir + "/" + name;
    if (!std::filesystem::exists(path)) {
      if (std::filesystem::exists(dir + "/" + subdir))
        throw DataError(path, 0,
                        std::string("missing index: the folder ") + subdir + "/ exists but " + name +
                            " does not; expected " + name + " listing its files (docs/DATASET.md)");
      return;
    }
    file_.emplace(path, what, header);
  }

  // Reads and checks the next line; false at end of file (or when the index is absent).
  bool next(IndexEntry& e) {
    const std::vector<std::string_view>* fields = nullptr;
    if (!file_ || !file_->nextRaw(e.t_ns, fields)) return false;
    e.line = file_->lineNumber();
    e.a = intColumn(*fields, 1, min_a_);
    e.b = intColumn(*fields, 2, min_b_);
    e.file = std::string((*fields)[3]);
    const std::string prefix = subdir_ + "/";
    const std::string_view stem = std::string_view(e.file).substr(
        std::min(prefix.size(), e.file.size()),
        e.file.size() >= prefix.size() + extension_.size() ? e.file.size() - prefix.size() - extension_.size() : 0);
    const bool shape_ok = e.file.size() > prefix.size() + extension_.size() && e.file.compare(0, prefix.size(), prefix) == 0 &&
                          e.file.compare(e.file.size() - extension_.size(), extension_.size(), extension_) == 0 &&
                          stem.find('/') == std::string_view::npos && stem.find('\\') == std::string_view::npos &&
                          stem != "." && stem != "..";
    if (!shape_ok)
      file_->fail("column 4 (file): '" + e.file + "' is not a file name of the form '" + prefix + "NAME" + extension_ +
                  "'; expected a file directly in the folder " + subdir_ + "/ of the dataset");
    if (!std::filesystem::is_regular_file(dir_ + "/" + e.file))
      file_->fail("column 4 (file): the referenced file '" + e.file + "' does not exist (" + dir_ + "/" + e.file +
                  "); expected the file this line lists");
    return true;
  }

  // Fails naming the index file and the line of entry e.
  [[noreturn]] void fail(const IndexEntry& e, const std::string& message) const {
    throw DataError(file_->path(), e.line, message);
  }
  std::string fullPath(const IndexEntry& e) const { return dir_ + "/" + e.file; }
  const std::string& path() const { return file_->path(); }
  const std::string& column(std::size_t i) const { return file_->column(i); }

 private:
  std::int64_t intColumn(const std::vector<std::string_view>& fields, std::size_t i, std::int64_t min) const {
    const auto v = parseInt64(fields[i]);
    const std::string col = "column " + std::to_string(i + 1) + " (" + file_->column(i) + ")";
    if (!v) file_->fail(col + ": '" + std::string(fields[i]) + "' is not an integer; expected an integer >= " + std::to_string(min));
    if (*v < min || *v > std::numeric_limits<int>::max())
      file_->fail(col + ": " + std::to_string(*v) + " is out of range; expected an integer in [" + std::to_string(min) +
                  ", " + std::to_string(std::numeric_limits<int>::max()) + "]");
    return *v;
  }
  std::string dir_, subdir_, extension_;
  std::int64_t min_a_, min_b_;
  std::optional<CsvSensorFile> file_;
};

void checkUnitQuaternion(const CsvSensorFile& f, const Eigen::Quaterniond& q) {
  if (std::fabs(q.norm() - 1.0) > kQuaternionNormTolerance)
    f.fail("quaternion (q_x, q_y, q_z, q_w) has norm " + formatDouble(q.norm()) + "; expected a unit quaternion");
}

}  // namespace

// ---------------------------------------------------------------- ground truth

struct GroundTruthStatesReader::Impl {
  explicit Impl(const std::string& path)
      : file(path, "ground-truth states file", dataset::kGroundTruthStatesHeader) {}
  CsvSensorFile file;
  std::vector<double> v;
};

GroundTruthStatesReader::GroundTruthStatesReader(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
GroundTruthStatesReader::~GroundTruthStatesReader() = default;

std::optional<GroundTruthState> GroundTruthStatesReader::next() {
  std::int64_t t_ns = 0;
  auto& v = impl_->v;
  if (!impl_->file.next(t_ns, v)) return std::nullopt;
  GroundTruthState s;
  s.t = nsToSeconds(t_ns);
  s.p_w_b = Eigen::Vector3d(v[0], v[1], v[2]);
  s.q_w_b = Eigen::Quaterniond(v[6], v[3], v[4], v[5]);
  checkUnitQuaternion(impl_->file, s.q_w_b);
  s.v_w = Eigen::Vector3d(v[7], v[8], v[9]);
  s.accel_bias = Eigen::Vector3d(v[10], v[11], v[12]);
  s.gyro_bias = Eigen::Vector3d(v[13], v[14], v[15]);
  s.odom_scale = v[16];
  if (!(s.odom_scale > 0))
    impl_->file.fail("column 18 (odom_scale): " + formatDouble(s.odom_scale) + " is not positive; expected a scale > 0");
  return s;
}

// ---------------------------------------------------------------- sensors

struct DatasetReader::Impl {
  // Sources in the order of SensorMessage's alternatives, which is also the order of equal times.
  enum Source { kImu = 0, kOdometer = 1, kGnss = 2, kSources = 3, kLidar = 3, kImages = 4, kAllSources = 5 };
  explicit Impl(const std::string& dir)
      : files{CsvSensorFile(dir + "/" + dataset::kImuFile, "IMU file", dataset::kImuHeader),
              CsvSensorFile(dir + "/" + dataset::kOdometerFile, "odometer file", dataset::kOdometerHeader),
              CsvSensorFile(dir + "/" + dataset::kGnssFile, "GNSS file", dataset::kGnssHeader)},
        index{IndexFile(dir, dataset::kLidarIndexFile, "LiDAR index file", dataset::kLidarIndexHeader,
                        dataset::kLidarDir, dataset::kLidarFileExtension, 0, 0),
              IndexFile(dir, dataset::kImagesIndexFile, "image index file", dataset::kImagesIndexHeader,
                        dataset::kImagesDir, dataset::kImageFileExtension, 1, 1)} {
    for (int s = 0; s < kAllSources; ++s) advance(s);
  }

  bool hasPending(int s) const { return s < kSources ? pending[s].has_value() : entry_valid[s - kSources]; }

  // The pending message of source s; a LiDAR frame or image is loaded from its file only now,
  // so at most one frame file is in memory at a time.
  SensorMessage take(int s) {
    if (s < kSources) return std::move(*pending[s]);
    const IndexFile& idx = index[s - kSources];
    const IndexEntry& e = entries[s - kSources];
    const double t = nsToSeconds(e.t_ns);
    const std::string where = "; the file is listed at " + idx.path() + ":" + std::to_string(e.line);
    if (s == kLidar) {
      LidarFrame f;
      try {
        f = readPcd(idx.fullPath(e), t, nsToSeconds(e.a));
      } catch (const DataError& err) {
        throw DataError(err.file(), err.line(), err.message() + where);
      }
      if (static_cast<std::int64_t>(f.points.size()) != e.b)
        idx.fail(e, "column 3 (points): the index says " + std::to_string(e.b) + " points but " + e.file + " holds " +
                        std::to_string(f.points.size()) + "; expected the POINTS count of the file");
      return f;
    }
    CameraImage im;
    try {
      im = readPng(idx.fullPath(e), t);
    } catch (const DataError& err) {
      throw DataError(err.file(), err.line(), err.message() + where);
    }
    if (im.width != e.a || im.height != e.b)
      idx.fail(e, "columns 2-3 (width, height): the index says " + std::to_string(e.a) + "x" + std::to_string(e.b) +
                      " but " + e.file + " is " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                      "; expected the size of the image file");
    return im;
  }

  // Reads the next message of source s into pending[s] (or clears it at end of file).
  void advance(int s) {
    if (s >= kSources) {
      const int k = s - kSources;
      entry_valid[k] = index[k].next(entries[k]);
      if (entry_valid[k]) pending_ns[s] = entries[k].t_ns;
      return;
    }
    std::int64_t t_ns = 0;
    if (!files[s].next(t_ns, values)) {
      pending[s].reset();
      return;
    }
    pending_ns[s] = t_ns;
    const double t = nsToSeconds(t_ns);
    const auto& v = values;
    if (s == kImu) {
      ImuSample m;
      m.t = t;
      m.gyro_b = Eigen::Vector3d(v[0], v[1], v[2]);
      m.accel_b = Eigen::Vector3d(v[3], v[4], v[5]);
      pending[s] = m;
    } else if (s == kOdometer) {
      OdometerSample m;
      m.t = t;
      m.speed = v[0];
      pending[s] = m;
    } else {
      GnssFix m;
      m.t = t;
      m.lat_deg = v[0];
      m.lon_deg = v[1];
      m.height_m = v[2];
      if (std::fabs(m.lat_deg) > 90) files[s].fail("column 2 (lat_deg): " + formatDouble(m.lat_deg) + " is outside [-90, 90] deg");
      if (std::fabs(m.lon_deg) > 180) files[s].fail("column 3 (lon_deg): " + formatDouble(m.lon_deg) + " is outside [-180, 180] deg");
      m.cov_enu << v[3], v[4], v[5], v[4], v[6], v[7], v[5], v[7], v[8];
      const std::array<int, 3> diag_col{5, 8, 10};
      for (int i = 0; i < 3; ++i)
        if (!(m.cov_enu(i, i) > 0))
          files[s].fail("column " + std::to_string(diag_col[i]) + " (" + files[s].column(diag_col[i] - 1) + "): variance " +
                        formatDouble(m.cov_enu(i, i)) + " is not positive; expected a variance > 0 m^2");
      for (int i = 0; i < 3; ++i)
        for (int j = i + 1; j < 3; ++j)
          if (std::fabs(m.cov_enu(i, j)) > std::sqrt(m.cov_enu(i, i) * m.cov_enu(j, j)) * (1 + kCorrelationMargin))
            files[s].fail("covariance entry (" + std::to_string(i) + "," + std::to_string(j) +
                          ") exceeds sqrt of the product of its variances; expected a valid covariance (|correlation| <= 1)");
      pending[s] = m;
    }
  }

  std::array<CsvSensorFile, kSources> files;
  std::array<IndexFile, 2> index;
  std::array<IndexEntry, 2> entries;
  std::array<bool, 2> entry_valid{};
  std::array<std::optional<SensorMessage>, kSources> pending;
  std::array<std::int64_t, kAllSources> pending_ns{};
  std::vector<double> values;
};

DatasetReader::DatasetReader(const std::string& dir) : dir_(dir) {
  if (!std::filesystem::is_directory(dir_)) throw DataError(dir_, 0, "dataset folder does not exist");
  calibration_ = readCalibrationYaml(dir_ + "/" + dataset::kCalibrationFile);
  impl_ = std::make_unique<Impl>(dir_);
}

DatasetReader::~DatasetReader() = default;

std::optional<SensorMessage> DatasetReader::next() {
  int best = -1;
  for (int s = 0; s < Impl::kAllSources; ++s)
    if (impl_->hasPending(s) && (best < 0 || impl_->pending_ns[s] < impl_->pending_ns[best])) best = s;
  if (best < 0) return std::nullopt;
  std::optional<SensorMessage> out = impl_->take(best);
  impl_->advance(best);
  return out;
}

bool DatasetReader::hasGroundTruth() const {
  return std::filesystem::exists(dir_ + "/" + dataset::kGroundTruthStatesFile);
}

std::unique_ptr<GroundTruthSource> DatasetReader::groundTruth() const {
  return std::make_unique<GroundTruthStatesReader>(dir_ + "/" + dataset::kGroundTruthStatesFile);
}

}  // namespace raillomer::io
