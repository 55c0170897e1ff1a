#include "raillomer/io/dataset_reader.h"

#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

#include "line_reader.h"
#include "raillomer/io/calibration_yaml.h"
#include "raillomer/io/dataset_format.h"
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

  // Reads the next row; false at end of file.
  bool next(std::int64_t& t_ns, std::vector<double>& values) {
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
    values.resize(columns_.size() - 1);
    for (std::size_t i = 1; i < columns_.size(); ++i) values[i - 1] = detail::finiteField(reader_, fields_, i, columns_[i]);
    return true;
  }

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
  enum Source { kImu = 0, kOdometer = 1, kGnss = 2, kSources = 3 };
  explicit Impl(const std::string& dir)
      : files{CsvSensorFile(dir + "/" + dataset::kImuFile, "IMU file", dataset::kImuHeader),
              CsvSensorFile(dir + "/" + dataset::kOdometerFile, "odometer file", dataset::kOdometerHeader),
              CsvSensorFile(dir + "/" + dataset::kGnssFile, "GNSS file", dataset::kGnssHeader)} {
    for (int s = 0; s < kSources; ++s) advance(s);
  }

  // Reads the next message of source s into pending[s] (or clears it at end of file).
  void advance(int s) {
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
  std::array<std::optional<SensorMessage>, kSources> pending;
  std::array<std::int64_t, kSources> pending_ns{};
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
  for (int s = 0; s < Impl::kSources; ++s)
    if (impl_->pending[s] && (best < 0 || impl_->pending_ns[s] < impl_->pending_ns[best])) best = s;
  if (best < 0) return std::nullopt;
  std::optional<SensorMessage> out = std::move(impl_->pending[best]);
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
