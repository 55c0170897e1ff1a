// Property tests of the dataset reader's errors: write a valid random dataset (fixed seeds),
// corrupt one file at a random line in one way, read everything, and require a DataError that
// names that file and that line (and says what is wrong).
#include <filesystem>

#include "io_test_util.h"
#include "raillomer/io/dataset_format.h"
#include "raillomer/io/dataset_reader.h"
#include "raillomer/io/errors.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

enum class Corruption { kNan, kInf, kNonNumeric, kMissingColumn, kExtraColumn, kTruncated, kDuplicateTime,
                        kUnsortedTime, kBadHeaderUnit, kNonIntegerTime };

const char* name(Corruption c) {
  switch (c) {
    case Corruption::kNan: return "NaN";
    case Corruption::kInf: return "Inf";
    case Corruption::kNonNumeric: return "non-numeric";
    case Corruption::kMissingColumn: return "missing column";
    case Corruption::kExtraColumn: return "extra column";
    case Corruption::kTruncated: return "truncated";
    case Corruption::kDuplicateTime: return "duplicate time";
    case Corruption::kUnsortedTime: return "unsorted time";
    case Corruption::kBadHeaderUnit: return "bad header unit";
    case Corruption::kNonIntegerTime: return "non-integer time";
  }
  return "?";
}

// Words the message must contain for each corruption (the "what was expected" part).
const char* expectedPhrase(Corruption c) {
  switch (c) {
    case Corruption::kNan:
    case Corruption::kInf: return "not finite";
    case Corruption::kNonNumeric: return "not a number";
    case Corruption::kMissingColumn:
    case Corruption::kExtraColumn: return "wrong column count";
    case Corruption::kTruncated: return "truncated";
    case Corruption::kDuplicateTime: return "duplicate";
    case Corruption::kUnsortedTime: return "strictly increasing";
    case Corruption::kBadHeaderUnit: return "bad header";
    case Corruption::kNonIntegerTime: return "integer nanoseconds";
  }
  return "?";
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string f;
  while (std::getline(ss, f, ',')) out.push_back(f);
  return out;
}

std::string join(const std::vector<std::string>& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s;
}

// Corrupts `lines` (0 = header) and returns the 1-based line number the error must name.
long corrupt(std::vector<std::string>& lines, Corruption c, std::mt19937_64& rng, bool& final_newline) {
  const std::size_t n_data = lines.size() - 1;
  // Lines 2..: unsorted/duplicate need a previous data line, so start at data line 2 for them.
  const bool needs_previous = c == Corruption::kDuplicateTime || c == Corruption::kUnsortedTime;
  std::uniform_int_distribution<std::size_t> pick(needs_previous ? 2 : 1, n_data);
  std::size_t idx = c == Corruption::kBadHeaderUnit ? 0 : pick(rng);
  auto fields = split(lines[idx]);
  std::uniform_int_distribution<std::size_t> value_col(1, fields.size() - 1);
  switch (c) {
    case Corruption::kNan: fields[value_col(rng)] = "nan"; break;
    case Corruption::kInf: fields[value_col(rng)] = (rng() % 2) ? "inf" : "-inf"; break;
    case Corruption::kNonNumeric: fields[value_col(rng)] = (rng() % 2) ? "abc" : "1.5.2"; break;
    case Corruption::kMissingColumn: fields.erase(fields.begin() + static_cast<long>(value_col(rng))); break;
    case Corruption::kExtraColumn: fields.push_back("0.5"); break;
    case Corruption::kTruncated: {
      // Cut the file inside line idx: keep 1..len characters of it and nothing after.
      std::uniform_int_distribution<std::size_t> keep(1, lines[idx].size());
      lines[idx] = lines[idx].substr(0, keep(rng));
      lines.resize(idx + 1);
      final_newline = false;
      return static_cast<long>(idx) + 1;
    }
    case Corruption::kDuplicateTime: fields[0] = split(lines[idx - 1])[0]; break;
    case Corruption::kUnsortedTime:
      fields[0] = std::to_string(std::stoll(split(lines[idx - 1])[0]) - 1 - static_cast<long long>(rng() % 1000));
      break;
    case Corruption::kBadHeaderUnit: {
      std::string& col = fields[value_col(rng)];
      const auto us = col.find('_');
      col = col.substr(0, us) + "_furlongs";
      break;
    }
    case Corruption::kNonIntegerTime: fields[0] += ".5"; break;
  }
  lines[idx] = join(fields);
  return static_cast<long>(idx) + 1;
}

void readAll(const std::string& dir) {
  io::DatasetReader reader(dir);
  while (reader.next()) {
  }
  if (reader.hasGroundTruth()) {
    auto gt = reader.groundTruth();
    while (gt->next()) {
    }
  }
}

}  // namespace

TEST_CASE("every corruption of every dataset file is reported with that file and line", "[io]") {
  const std::vector<std::string> files = {io::dataset::kImuFile, io::dataset::kOdometerFile, io::dataset::kGnssFile,
                                          io::dataset::kGroundTruthStatesFile};
  const std::vector<Corruption> kinds = {
      Corruption::kNan, Corruption::kInf, Corruption::kNonNumeric, Corruption::kMissingColumn,
      Corruption::kExtraColumn, Corruption::kTruncated, Corruption::kDuplicateTime, Corruption::kUnsortedTime,
      Corruption::kBadHeaderUnit, Corruption::kNonIntegerTime};
  test::ScratchDir dir("corrupt");
  int cases = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    for (const auto& file : files) {
      for (Corruption kind : kinds) {
        std::mt19937_64 rng(seed * 1000 + static_cast<std::uint64_t>(kind) * 10 + file.size());
        std::filesystem::remove_all(dir.str());
        test::writeDataset(dir.str(), test::randomCalibration(rng), test::randomDataset(rng, 60, 30, 12, 25));
        const std::string path = dir.file(file);
        auto lines = test::readLines(path);
        bool final_newline = true;
        const long bad_line = corrupt(lines, kind, rng, final_newline);
        test::writeLines(path, lines, final_newline);
        INFO("seed " << seed << ", file " << file << ", corruption " << name(kind) << ", line " << bad_line);
        bool thrown = false;
        try {
          readAll(dir.str());
        } catch (const io::DataError& e) {
          thrown = true;
          INFO("message: " << e.what());
          CHECK(e.file() == path);
          CHECK(e.line() == bad_line);
          CHECK(std::string(e.what()).find(expectedPhrase(kind)) != std::string::npos);
          CHECK(std::string(e.what()).find(path + ":" + std::to_string(bad_line) + ":") == 0);
        }
        CHECK(thrown);
        ++cases;
      }
    }
  }
  CHECK(cases == 3 * 4 * 10);
}

TEST_CASE("every CSV corruption of lidar.csv and images.csv is reported with that file and line", "[io][lidar][camera]") {
  // NaN/Inf/non-numeric do not apply as such (the value columns are integers and a file name);
  // test_lidar_images.cc covers the column contents.
  const std::vector<Corruption> kinds = {Corruption::kMissingColumn, Corruption::kExtraColumn, Corruption::kTruncated,
                                         Corruption::kDuplicateTime, Corruption::kUnsortedTime,
                                         Corruption::kBadHeaderUnit, Corruption::kNonIntegerTime};
  test::ScratchDir dir("corruptindex");
  int cases = 0;
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    for (const std::string file : {io::dataset::kLidarIndexFile, io::dataset::kImagesIndexFile}) {
      for (Corruption kind : kinds) {
        std::mt19937_64 rng(seed * 1000 + static_cast<std::uint64_t>(kind) * 10 + file.size());
        std::filesystem::remove_all(dir.str());
        test::RandomDataset d = test::randomDataset(rng, 20, 5, 2, 0);
        test::addFramesAndImages(d, rng, 6, 30, 6, 8, 6);
        test::writeDataset(dir.str(), test::randomCalibration(rng), d);
        const std::string path = dir.file(file);
        auto lines = test::readLines(path);
        bool final_newline = true;
        const long bad_line = corrupt(lines, kind, rng, final_newline);
        test::writeLines(path, lines, final_newline);
        INFO("seed " << seed << ", file " << file << ", corruption " << name(kind) << ", line " << bad_line);
        bool thrown = false;
        try {
          readAll(dir.str());
        } catch (const io::DataError& e) {
          thrown = true;
          INFO("message: " << e.what());
          CHECK(e.file() == path);
          CHECK(e.line() == bad_line);
          CHECK(std::string(e.what()).find(expectedPhrase(kind)) != std::string::npos);
        }
        CHECK(thrown);
        ++cases;
      }
    }
  }
  CHECK(cases == 2 * 2 * 7);
}

TEST_CASE("a missing dataset file is reported by name", "[io]") {
  for (const std::string file : {io::dataset::kCalibrationFile, io::dataset::kImuFile, io::dataset::kOdometerFile,
                                 io::dataset::kGnssFile}) {
    std::mt19937_64 rng(5);
    test::ScratchDir dir("missing");
    test::writeDataset(dir.str(), test::randomCalibration(rng), test::randomDataset(rng, 5, 5, 5, 5));
    std::filesystem::remove(dir.file(file));
    INFO(file);
    try {
      io::DatasetReader reader(dir.str());
      FAIL("no error for a missing " << file);
    } catch (const io::DataError& e) {
      CHECK(e.file() == dir.file(file));
      CHECK(e.line() == 0);
      CHECK(std::string(e.what()).find("missing") != std::string::npos);
    }
  }
}

TEST_CASE("implausible GNSS values are rejected with their line", "[io]") {
  std::mt19937_64 rng(9);
  test::ScratchDir dir("gnssvalues");
  const std::vector<std::pair<std::size_t, std::string>> edits = {
      {1, "91"}, {2, "-181"}, {4, "0"}, {7, "-1"}, {5, "1e9"}};  // lat, lon, var_ee, var_nn, cov_en
  for (const auto& [col, value] : edits) {
    std::filesystem::remove_all(dir.str());
    test::writeDataset(dir.str(), test::randomCalibration(rng), test::randomDataset(rng, 5, 5, 8, 0));
    auto lines = test::readLines(dir.file(io::dataset::kGnssFile));
    const std::size_t idx = 1 + rng() % (lines.size() - 1);
    auto f = split(lines[idx]);
    f[col] = value;
    lines[idx] = join(f);
    test::writeLines(dir.file(io::dataset::kGnssFile), lines);
    INFO("column " << col + 1 << " = " << value);
    try {
      readAll(dir.str());
      FAIL("accepted");
    } catch (const io::DataError& e) {
      CHECK(e.file() == dir.file(io::dataset::kGnssFile));
      CHECK(e.line() == static_cast<long>(idx) + 1);
    }
  }
}
