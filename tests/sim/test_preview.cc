// Preview plots: gnuplot writes non-empty PNGs; without gnuplot the error says how to get it.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "raillomer/sim/preview.h"
#include "sim_test_util.h"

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
