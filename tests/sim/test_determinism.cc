// Same seed, same bytes: a small preset generated twice gives identical dataset files; another
// seed gives different noise.

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "raillomer/io/dataset_writer.h"
#include "raillomer/sim/simulated_stream.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {
namespace fs = std::filesystem;

std::string readBytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void generate(const Scenario& sc, const fs::path& dir) {
  SimulatedStream stream(sc);
  io::DatasetWriter writer(dir.string(), stream.calibration());
  stream.setGroundTruthSink([&](const io::GroundTruthState& g) { writer.writeGroundTruth(g); });
  while (auto m = stream.next()) writer.write(*m);
  writer.close();
}

TEST_CASE("the same seed gives byte-identical datasets and another seed different noise", "[sim]") {
  const fs::path root = fs::temp_directory_path() / ("raillomer_sim_determinism_" + std::to_string(::getpid()));
  fs::remove_all(root);
  Scenario sc = test::loadPreset("sim-test-tunnel");  // every sensor incl. tunnel outage
  generate(sc, root / "a");
  generate(sc, root / "b");
  sc.seed += 1;
  generate(sc, root / "c");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(root / "a")) {
    INFO(entry.path().filename());
    const std::string a = readBytes(entry.path());
    CHECK(!a.empty());
    CHECK(a == readBytes(root / "b" / entry.path().filename()));
    ++files;
  }
  CHECK(files >= 5);
  CHECK(readBytes(root / "a" / "imu.csv") != readBytes(root / "c" / "imu.csv"));
  CHECK(readBytes(root / "a" / "gnss.csv") != readBytes(root / "c" / "gnss.csv"));
  CHECK(readBytes(root / "a" / "odometer.csv") != readBytes(root / "c" / "odometer.csv"));
  fs::remove_all(root);
}

TEST_CASE("the stand-alone ground-truth source equals the ground truth emitted with the stream", "[sim]") {
  const Scenario sc = test::loadPreset("sim-test-backward");
  SimulatedStream stream(sc);
  std::vector<io::GroundTruthState> from_stream;
  stream.setGroundTruthSink([&](const io::GroundTruthState& g) { from_stream.push_back(g); });
  while (stream.next()) {
  }
  SimulatedGroundTruth source(sc);
  std::size_t n = 0;
  while (auto g = source.next()) {
    REQUIRE(n < from_stream.size());
    const io::GroundTruthState& e = from_stream[n++];
    CHECK(g->t == e.t);
    CHECK(g->p_w_b == e.p_w_b);
    CHECK(g->q_w_b.coeffs() == e.q_w_b.coeffs());
    CHECK(g->v_w == e.v_w);
    CHECK(g->gyro_bias == e.gyro_bias);
    CHECK(g->accel_bias == e.accel_bias);
    CHECK(g->odom_scale == e.odom_scale);
  }
  CHECK(n == from_stream.size());
  CHECK(n == stream.imuTickCount());
  // Without clock offsets nothing waits longer than one tick (IMU + odometer + GNSS).
  CHECK(stream.maxPending() <= 3);
}

}  // namespace
}  // namespace raillomer::sim
