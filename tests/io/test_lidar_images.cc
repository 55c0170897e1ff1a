// LiDAR frames (lidar.csv + lidar/*.pcd) and camera images (images.csv + images/*.png) in the
// dataset folder: bit-exact round trips, the merge order with the CSV sensors, datasets without
// them, and every error of the strict PCD / PNG / index readers naming file and line.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>

#include "io_test_util.h"
#include "raillomer/io/dataset_format.h"
#include "raillomer/io/dataset_reader.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/image_file.h"
#include "raillomer/io/pcd.h"
#include "raillomer/io/text_format.h"
#include "raillomer_catch.h"

using namespace raillomer;
namespace fs = std::filesystem;

namespace {

// Times: integer ns in the files, hence within 0.5 ns (+ two double roundings, < 1e-12 s at
// t < 2000 s) of the written double; see test_dataset_roundtrip.cc.
constexpr double kTimeTolS = 0.5e-9 + 1e-12;

std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

bool samePointBits(const std::vector<io::LidarPoint>& a, const std::vector<io::LidarPoint>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(io::LidarPoint)) == 0);
}

void readAll(const std::string& dir) {
  io::DatasetReader reader(dir);
  while (reader.next()) {
  }
}

// Runs f, requires a DataError and returns it.
io::DataError requireDataError(const std::function<void()>& f) {
  try {
    f();
  } catch (const io::DataError& e) {
    return e;
  }
  FAIL("no DataError thrown");
  return io::DataError("", 0, "");
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("LiDAR frames and images round-trip bit-exactly, merged with the other sensors in time order",
          "[io][lidar][camera]") {
  for (std::uint64_t seed : {1u, 2u}) {
    std::mt19937_64 rng(seed);
    test::ScratchDir dir("frames" + std::to_string(seed));
    test::RandomDataset d = test::randomDataset(rng, 200, 50, 5, 10);
    test::addFramesAndImages(d, rng, 4, 3000, 6, 64, 48);
    // An empty frame (no returns) is valid too.
    d.messages.push_back(test::randomLidarFrame(rng, io::messageTime(d.messages.front()) + 0.5, 0.1, 0));
    test::writeDataset(dir.str(), test::randomCalibration(rng), d);

    // Expected order: by integer ns, ties IMU < odometer < GNSS < LiDAR < camera (documented);
    // addFramesAndImages puts the first frame and image at the time of the first IMU sample.
    std::vector<io::SensorMessage> expected = d.messages;
    std::stable_sort(expected.begin(), expected.end(), [](const auto& a, const auto& b) {
      const auto ta = io::secondsToNs(io::messageTime(a)), tb = io::secondsToNs(io::messageTime(b));
      return ta != tb ? ta < tb : a.index() < b.index();
    });
    io::DatasetReader reader(dir.str());
    std::size_t i = 0, frames = 0, images = 0;
    while (auto m = reader.next()) {
      REQUIRE(i < expected.size());
      const auto& e = expected[i];
      REQUIRE(m->index() == e.index());
      CHECK(std::fabs(io::messageTime(*m) - io::messageTime(e)) <= kTimeTolS);
      if (auto* f = std::get_if<io::LidarFrame>(&*m)) {
        const auto& ef = std::get<io::LidarFrame>(e);
        CHECK(std::fabs(f->duration_s - ef.duration_s) <= kTimeTolS);
        CHECK(f->points.size() == ef.points.size());
        CHECK(samePointBits(f->points, ef.points));
        ++frames;
      } else if (auto* im = std::get_if<io::CameraImage>(&*m)) {
        const auto& ei = std::get<io::CameraImage>(e);
        CHECK(im->width == ei.width);
        CHECK(im->height == ei.height);
        CHECK(im->pixels == ei.pixels);
        ++images;
      }
      ++i;
    }
    CHECK(i == expected.size());
    CHECK(frames == 5);
    CHECK(images == 6);
    // One file per frame, named by its integer-ns time, and one index line each.
    CHECK(test::readLines(dir.file(io::dataset::kLidarIndexFile)).size() == 1 + 5);
    CHECK(test::readLines(dir.file(io::dataset::kImagesIndexFile)).size() == 1 + 6);
    const auto first = std::find_if(d.messages.begin(), d.messages.end(),
                                    [](const auto& m) { return std::holds_alternative<io::LidarFrame>(m); });
    REQUIRE(first != d.messages.end());
    const auto& first_frame = std::get<io::LidarFrame>(*first);
    CHECK(fs::is_regular_file(dir.file("lidar/" + std::to_string(io::secondsToNs(first_frame.t)) + ".pcd")));
  }
}

TEST_CASE("without LiDAR and camera the index files hold only their header and no frame folder exists",
          "[io][lidar][camera]") {
  std::mt19937_64 rng(3);
  test::ScratchDir dir("noframes");
  test::writeDataset(dir.str(), test::randomCalibration(rng), test::randomDataset(rng, 20, 5, 2, 0));
  CHECK(test::readLines(dir.file(io::dataset::kLidarIndexFile)) ==
        std::vector<std::string>{io::dataset::kLidarIndexHeader});
  CHECK(test::readLines(dir.file(io::dataset::kImagesIndexFile)) ==
        std::vector<std::string>{io::dataset::kImagesIndexHeader});
  CHECK_FALSE(fs::exists(dir.file(io::dataset::kLidarDir)));
  CHECK_FALSE(fs::exists(dir.file(io::dataset::kImagesDir)));
  io::DatasetReader reader(dir.str());
  int n = 0;
  while (auto m = reader.next()) {
    CHECK(m->index() < 3);
    ++n;
  }
  CHECK(n == 27);
}

TEST_CASE("a dataset written before lidar.csv and images.csv existed still reads", "[io][lidar][camera]") {
  std::mt19937_64 rng(4);
  test::ScratchDir dir("legacy");
  test::writeDataset(dir.str(), test::randomCalibration(rng), test::randomDataset(rng, 30, 10, 3, 5));
  fs::remove(dir.file(io::dataset::kLidarIndexFile));
  fs::remove(dir.file(io::dataset::kImagesIndexFile));
  io::DatasetReader reader(dir.str());
  int n = 0;
  while (reader.next()) ++n;
  CHECK(n == 43);
}

TEST_CASE("frame files without their index are an error naming the missing index", "[io][lidar][camera]") {
  for (const std::string index : {io::dataset::kLidarIndexFile, io::dataset::kImagesIndexFile}) {
    std::mt19937_64 rng(5);
    test::ScratchDir dir("noindex");
    test::RandomDataset d = test::randomDataset(rng, 10, 0, 0, 0);
    test::addFramesAndImages(d, rng, 2, 10, 2, 8, 8);
    test::writeDataset(dir.str(), test::randomCalibration(rng), d);
    fs::remove(dir.file(index));
    INFO(index);
    const io::DataError e = requireDataError([&] { readAll(dir.str()); });
    CHECK(e.file() == dir.file(index));
    CHECK(e.line() == 0);
    CHECK(contains(e.what(), "missing index"));
  }
}

TEST_CASE("the writer refuses invalid frames and images and writes nothing for them", "[io][lidar][camera]") {
  std::mt19937_64 rng(6);
  test::ScratchDir dir("writerframes");
  io::DatasetWriter w(dir.str(), io::Calibration{});
  const io::LidarFrame good = test::randomLidarFrame(rng, 1.0, 0.1, 50);
  auto bad = [&](const std::function<void(io::LidarFrame&)>& edit) {
    io::LidarFrame f = good;
    edit(f);
    return f;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  CHECK_THROWS_AS(w.write(bad([](auto& f) { f.points[7].time_offset_s = 0.1001f; })), std::invalid_argument);
  CHECK_THROWS_AS(w.write(bad([](auto& f) { f.points[7].time_offset_s = -1e-6f; })), std::invalid_argument);
  CHECK_THROWS_AS(w.write(bad([&](auto& f) { f.points[3].x = nan; })), std::invalid_argument);
  CHECK_THROWS_AS(w.write(bad([&](auto& f) { f.points[3].intensity = inf; })), std::invalid_argument);
  CHECK_THROWS_AS(w.write(bad([](auto& f) { f.duration_s = -0.1; })), std::invalid_argument);
  CHECK_THROWS_AS(w.write(bad([&](auto& f) { f.duration_s = static_cast<double>(nan); })), std::invalid_argument);
  io::CameraImage im = test::randomImage(rng, 1.0, 16, 8);
  im.pixels.pop_back();
  CHECK_THROWS_AS(w.write(im), std::invalid_argument);
  im = test::randomImage(rng, 1.0, 16, 8);
  im.width = 0;
  CHECK_THROWS_AS(w.write(im), std::invalid_argument);
  // Nothing was written for the refused messages, and the time of the stream did not advance.
  CHECK_FALSE(fs::exists(dir.file(io::dataset::kLidarDir)));
  CHECK_FALSE(fs::exists(dir.file(io::dataset::kImagesDir)));
  w.write(good);
  CHECK_THROWS_AS(w.write(good), std::invalid_argument);  // duplicate time
  io::LidarFrame earlier = good;
  earlier.t = 0.5;
  CHECK_THROWS_AS(w.write(earlier), std::invalid_argument);
  w.write(test::randomImage(rng, 1.0, 16, 8));  // same time as the frame: another stream, fine
  w.close();
  CHECK(test::readLines(dir.file(io::dataset::kLidarIndexFile)).size() == 2);
  CHECK(test::readLines(dir.file(io::dataset::kImagesIndexFile)).size() == 2);
  CHECK_THROWS_AS(w.write(good), std::logic_error);
}

TEST_CASE("a PCD file round-trips bit-exactly, including an empty frame and offsets on the frame bounds",
          "[io][lidar]") {
  std::mt19937_64 rng(7);
  test::ScratchDir dir("pcd");
  for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{24000}}) {
    const io::LidarFrame f = test::randomLidarFrame(rng, 12.5, 0.1, n);
    const std::string path = dir.file("f.pcd");
    io::writePcd(path, f);
    const io::LidarFrame r = io::readPcd(path, 12.5, 0.1);
    CHECK(r.t == 12.5);
    CHECK(r.duration_s == 0.1);
    CHECK(samePointBits(r.points, f.points));
    // Header (11 text lines, the first the PCL comment) + 20 bytes per point, nothing else.
    const std::string bytes = readBytes(path);
    const std::string n_s = std::to_string(n);
    const std::string header = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity t\n"
                               "SIZE 4 4 4 4 4\nTYPE F F F F F\nCOUNT 1 1 1 1 1\nWIDTH " + n_s +
                               "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n_s + "\nDATA binary\n";
    CHECK(bytes.size() == header.size() + 20 * n);
    CHECK(bytes.compare(0, header.size(), header) == 0);
  }
}

TEST_CASE("every malformed PCD header line is reported with its line number", "[io][lidar]") {
  std::mt19937_64 rng(8);
  test::ScratchDir dir("pcdheader");
  const std::string path = dir.file("f.pcd");
  io::writePcd(path, test::randomLidarFrame(rng, 0.0, 0.1, 40));
  const std::string good = readBytes(path);
  const std::size_t data_start = good.find("DATA binary\n") + 12;
  std::vector<std::string> lines;
  {
    std::stringstream ss(good.substr(0, data_start));
    std::string l;
    while (std::getline(ss, l)) lines.push_back(l);
  }
  REQUIRE(lines.size() == 11);
  const std::string data = good.substr(data_start);
  struct Case {
    const char* what;
    std::size_t line;        // 1-based line to replace (0 = none)
    std::string replacement; // "<delete>" removes the line
    long expected_line;
    const char* phrase;
  };
  const std::vector<Case> cases = {
      {"no VERSION line", 2, "<delete>", 2, "expected the VERSION line"},
      {"version 0.6", 2, "VERSION 0.6", 2, "wrong VERSION"},
      {"FIELDS without t", 3, "FIELDS x y z intensity", 3, "wrong FIELDS"},
      {"FIELDS reordered", 3, "FIELDS x y z t intensity", 3, "wrong FIELDS"},
      {"8-byte field", 4, "SIZE 4 4 4 4 8", 4, "wrong SIZE"},
      {"unsigned field", 5, "TYPE F F F F U", 5, "wrong TYPE"},
      {"count 2", 6, "COUNT 1 1 1 1 2", 6, "wrong COUNT"},
      {"WIDTH not a number", 7, "WIDTH forty", 7, "wrong WIDTH"},
      {"WIDTH negative", 7, "WIDTH -40", 7, "wrong WIDTH"},
      {"organized cloud", 8, "HEIGHT 2", 8, "wrong HEIGHT"},
      {"viewpoint translated", 9, "VIEWPOINT 1 0 0 1 0 0 0", 9, "wrong VIEWPOINT"},
      {"POINTS differs from WIDTH", 10, "POINTS 41", 10, "differs from WIDTH"},
      {"ascii data", 11, "DATA ascii", 11, "wrong DATA"},
      {"compressed data", 11, "DATA binary_compressed", 11, "wrong DATA"},
      {"unknown line", 5, "COLOR F", 5, "bad header line"},
  };
  for (const Case& c : cases) {
    std::string text;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      if (i + 1 == c.line && c.replacement == "<delete>") continue;
      text += (i + 1 == c.line ? c.replacement : lines[i]) + "\n";
    }
    writeBytes(path, text + data);
    INFO(c.what);
    const io::DataError e = requireDataError([&] { io::readPcd(path, 0.0, 0.1); });
    INFO(e.what());
    CHECK(e.file() == path);
    CHECK(e.line() == c.expected_line);
    CHECK(contains(e.what(), c.phrase));
  }
  // The header ends after line 5 (the file was cut there): the missing line is named.
  writeBytes(path, good.substr(0, good.find("COUNT")));
  const io::DataError e = requireDataError([&] { io::readPcd(path, 0.0, 0.1); });
  CHECK(e.line() == 6);
  CHECK(contains(e.what(), "header ends early"));
  // Cut inside the DATA line (no line end).
  writeBytes(path, good.substr(0, data_start - 4));
  const io::DataError e2 = requireDataError([&] { io::readPcd(path, 0.0, 0.1); });
  CHECK(e2.line() == 11);
  CHECK(contains(e2.what(), "truncated header"));
}

TEST_CASE("bad PCD data is reported with the point index", "[io][lidar]") {
  std::mt19937_64 rng(9);
  test::ScratchDir dir("pcddata");
  const std::string path = dir.file("f.pcd");
  constexpr std::size_t kPoints = 100;
  io::writePcd(path, test::randomLidarFrame(rng, 0.0, 0.1, kPoints));
  const std::string good = readBytes(path);
  const std::size_t data_start = good.size() - 20 * kPoints;
  auto expectPointError = [&](const std::string& bytes, std::size_t point, const char* phrase) {
    writeBytes(path, bytes);
    const io::DataError e = requireDataError([&] { io::readPcd(path, 0.0, 0.1); });
    INFO(e.what());
    CHECK(e.file() == path);
    CHECK(e.line() == 0);
    CHECK(contains(e.what(), "point " + std::to_string(point) + " (0-based"));
    CHECK(contains(e.what(), phrase));
  };
  // Truncated inside point 57, and exactly after point 56.
  expectPointError(good.substr(0, data_start + 20 * 57 + 7), 57, "truncated data");
  expectPointError(good.substr(0, data_start + 20 * 57), 57, "truncated data");
  expectPointError(good + "xyz", kPoints, "not all zero");
  expectPointError(good + std::string(65536, '\0'), kPoints, "bytes after the last point");
  // Zero padding after the data, as PCL's writer adds up to its page size, is accepted.
  writeBytes(path, good + std::string(4096, '\0'));
  CHECK(io::readPcd(path, 0.0, 0.1).points.size() == kPoints);
  // One bad value per field, at a random point.
  const char* names[5] = {"'x'", "'y'", "'z'", "'intensity'", "'t'"};
  for (int field = 0; field < 5; ++field) {
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::infinity()}) {
      const std::size_t p = rng() % kPoints;
      std::string bytes = good;
      std::memcpy(&bytes[data_start + 20 * p + 4 * static_cast<std::size_t>(field)], &bad, 4);
      INFO("field " << names[field]);
      expectPointError(bytes, p, "not finite");
      CHECK(contains(readBytes(path), "DATA binary"));  // the header was untouched
    }
  }
  for (float off : {-1e-7f, std::nextafter(0.1f, 1.f), 5.f}) {
    const std::size_t p = rng() % kPoints;
    std::string bytes = good;
    std::memcpy(&bytes[data_start + 20 * p + 16], &off, 4);
    INFO("offset " << off);
    expectPointError(bytes, p, "outside the frame");
  }
}

TEST_CASE("PNG images round-trip exactly and bad image files are reported", "[io][camera]") {
  std::mt19937_64 rng(10);
  test::ScratchDir dir("png");
  const std::string path = dir.file("im.png");
  for (auto [w, h] : {std::pair{1, 1}, std::pair{640, 512}, std::pair{37, 5}}) {
    const io::CameraImage im = test::randomImage(rng, 3.0, w, h);
    io::writePng(path, im);
    const io::CameraImage r = io::readPng(path, 3.0);
    CHECK(r.t == 3.0);
    CHECK(r.width == w);
    CHECK(r.height == h);
    CHECK(r.pixels == im.pixels);
  }
  const std::string good = readBytes(path);
  auto expectError = [&](const std::string& bytes, const char* phrase) {
    writeBytes(path, bytes);
    const io::DataError e = requireDataError([&] { io::readPng(path, 0.0); });
    INFO(e.what());
    CHECK(e.file() == path);
    CHECK(contains(e.what(), phrase));
  };
  expectError("P5\n37 5\n255\n", "not a PNG file");
  expectError(good.substr(0, 20), "no IHDR");
  expectError(good.substr(0, good.size() / 2), "cannot decode");
  fs::remove(path);
  const io::DataError e = requireDataError([&] { io::readPng(path, 0.0); });
  CHECK(contains(e.what(), "missing"));
}

TEST_CASE("index lines that do not match their frame file are reported with the index file and line",
          "[io][lidar][camera]") {
  test::ScratchDir dir("indexerrors");
  struct Case {
    const char* what;
    const char* index;
    std::size_t column;  // 0-based column to replace, or 99: delete the referenced file, 98: damage it
    std::string value;
    bool error_in_index;  // false: the error names the frame file, and the index line in the message
    const char* phrase;
  };
  const std::vector<Case> cases = {
      {"point count", io::dataset::kLidarIndexFile, 2, "<+1>", true, "column 3 (points)"},
      {"point count not an integer", io::dataset::kLidarIndexFile, 2, "12.5", true, "not an integer"},
      {"negative duration", io::dataset::kLidarIndexFile, 1, "-1", true, "out of range"},
      {"duration shorter than the offsets", io::dataset::kLidarIndexFile, 1, "50000000", false, "outside the frame"},
      {"file outside lidar/", io::dataset::kLidarIndexFile, 3, "../lidar/1.pcd", true, "column 4 (file)"},
      {"file in a sub-folder", io::dataset::kLidarIndexFile, 3, "lidar/a/1.pcd", true, "column 4 (file)"},
      {"file of another type", io::dataset::kLidarIndexFile, 3, "lidar/1.png", true, "column 4 (file)"},
      {"missing frame file", io::dataset::kLidarIndexFile, 99, "", true, "does not exist"},
      {"damaged frame file", io::dataset::kLidarIndexFile, 98, "", false, "VERSION"},
      {"image width", io::dataset::kImagesIndexFile, 1, "<+1>", true, "columns 2-3 (width, height)"},
      {"image height", io::dataset::kImagesIndexFile, 2, "<+1>", true, "columns 2-3 (width, height)"},
      {"zero width", io::dataset::kImagesIndexFile, 1, "0", true, "out of range"},
      {"image in lidar/", io::dataset::kImagesIndexFile, 3, "lidar/1.png", true, "column 4 (file)"},
      {"missing image file", io::dataset::kImagesIndexFile, 99, "", true, "does not exist"},
      {"damaged image file", io::dataset::kImagesIndexFile, 98, "", false, "not a PNG"},
  };
  int k = 0;
  for (const Case& c : cases) {
    std::mt19937_64 rng(100 + static_cast<std::uint64_t>(k++));
    fs::remove_all(dir.str());
    test::RandomDataset d = test::randomDataset(rng, 50, 0, 0, 0);
    test::addFramesAndImages(d, rng, 5, 200, 5, 20, 10);
    test::writeDataset(dir.str(), test::randomCalibration(rng), d);
    const std::string index_path = dir.file(c.index);
    auto lines = test::readLines(index_path);
    const std::size_t idx = 1 + rng() % (lines.size() - 1);
    std::vector<std::string> f;
    {
      std::stringstream ss(lines[idx]);
      std::string x;
      while (std::getline(ss, x, ',')) f.push_back(x);
    }
    REQUIRE(f.size() == 4);
    const std::string frame_path = dir.file(f[3]);
    if (c.column == 99) {
      fs::remove(frame_path);
    } else if (c.column == 98) {
      writeBytes(frame_path, "garbage\n");
    } else {
      f[c.column] = c.value == "<+1>" ? std::to_string(std::stoll(f[c.column]) + 1) : c.value;
      lines[idx] = f[0] + "," + f[1] + "," + f[2] + "," + f[3];
      test::writeLines(index_path, lines);
    }
    INFO(c.what << " at " << c.index << " line " << idx + 1);
    const io::DataError e = requireDataError([&] { readAll(dir.str()); });
    INFO(e.what());
    CHECK(contains(e.what(), c.phrase));
    if (c.error_in_index) {
      CHECK(e.file() == index_path);
      CHECK(e.line() == static_cast<long>(idx) + 1);
    } else {
      CHECK(e.file() == frame_path);
      CHECK(contains(e.what(), "listed at " + index_path + ":" + std::to_string(idx + 1)));
    }
  }
}
