// Preview plots: gnuplot writes non-empty PNGs; without gnuplot the error says how to get it.

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "raillomer/io/image_file.h"
#include "raillomer/sim/preview.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {
namespace fs = std::filesystem;

TEST_CASE("the preview writes four non-empty PNGs or explains that gnuplot is missing", "[sim]") {
  const fs::path dir = fs::temp_directory_path() / ("raillomer_sim_preview_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const Scenario sc = test::loadPreset("sim-test-tunnel");
  if (findInPath("gnuplot").empty()) {
    CHECK_THROWS_WITH(writePreview(sc, dir.string()), Catch::Contains("gnuplot"));
  } else {
    const std::vector<std::string> pngs = writePreview(sc, dir.string());
    REQUIRE(pngs.size() == 4);
    for (const std::string& p : pngs) {
      INFO(p);
      CHECK(fs::file_size(p) > 1000);  // an empty 1200x900 PNG frame alone is larger than this
    }
  }
  fs::remove_all(dir);
}

TEST_CASE("the sensor preview draws a LiDAR frame and day, night and tunnel camera frames", "[sim]") {
  const fs::path dir = fs::temp_directory_path() / ("raillomer_sim_sensor_preview_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const Scenario sc = test::loadPreset("sim-test-tunnel");  // has a tunnel on the run
  if (findInPath("gnuplot").empty()) {
    CHECK_THROWS_WITH(writeSensorPreview(sc, dir.string()), Catch::Contains("gnuplot"));
    return;
  }
  std::vector<std::string> notes;
  const std::vector<std::string> pngs = writeSensorPreview(sc, dir.string(), &notes);
  CHECK(notes.empty());
  REQUIRE(pngs.size() == 5);
  for (const char* name : {"lidar_top.png", "lidar_side.png", "camera_day.png", "camera_night.png", "camera_tunnel.png"})
    CHECK(std::find(pngs.begin(), pngs.end(), (dir / name).string()) != pngs.end());
  for (const std::string& p : pngs) {
    INFO(p);
    CHECK(fs::file_size(p) > 1000);
  }
  // Night is darker than day at the same instant (the headlights light only the near field).
  auto mean = [](const io::CameraImage& img) {
    double sum = 0.0;
    for (std::uint8_t v : img.pixels) sum += v;
    return sum / static_cast<double>(img.pixels.size());
  };
  const double day = mean(io::readPng((dir / "camera_day.png").string(), 0.0));
  const double night = mean(io::readPng((dir / "camera_night.png").string(), 0.0));
  INFO("mean gray day " << day << ", night " << night);
  CHECK(night < 0.7 * day);
  // A run without a tunnel says so instead of drawing one.
  const fs::path dir2 = dir / "straight";
  notes.clear();
  const std::vector<std::string> pngs2 = writeSensorPreview(test::loadPreset("sim-test-straight"), dir2.string(), &notes);
  CHECK(pngs2.size() == 4);
  REQUIRE(notes.size() == 1);
  CHECK(notes[0].find("no tunnel") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("without gnuplot in PATH the preview fails with an actionable message", "[sim]") {
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", "/nonexistent-raillomer-path", 1);
  const Scenario sc = test::loadPreset("sim-test-straight");
  std::string message;
  try {
    writePreview(sc, (fs::temp_directory_path() / "raillomer_sim_no_gnuplot").string());
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  ::setenv("PATH", saved.c_str(), 1);
  CHECK(message.find("gnuplot") != std::string::npos);
  CHECK(message.find("apt-get install gnuplot-nox") != std::string::npos);
}

}  // namespace
}  // namespace raillomer::sim
