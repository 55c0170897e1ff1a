// TUM trajectory files: exact round trip and precise errors.

#include "io_test_util.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"
#include "raillomer/io/tum.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

std::vector<io::StampedPose> randomPoses(std::mt19937_64& rng, int n) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<io::StampedPose> poses;
  double t = 100.0;
  for (int i = 0; i < n; ++i) {
    io::StampedPose p;
    t += 0.01 + 0.001 * std::fabs(g(rng));
    p.t = t;
    p.p = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 50.0;
    p.q = Eigen::Quaterniond(Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)).normalized());
    poses.push_back(p);
  }
  return poses;
}

}  // namespace

TEST_CASE("TUM write then read returns the same poses, times to 9 decimals", "[io]") {
  std::mt19937_64 rng(21);
  test::ScratchDir dir("tum_roundtrip");
  const auto poses = randomPoses(rng, 500);
  io::writeTum(dir.file("a.tum"), poses);
  const auto back = io::readTum(dir.file("a.tum"));
  REQUIRE(back.size() == poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    // 9-decimal seconds: within 0.5 ns plus the parse rounding (ulp(100 s) = 1.4e-14 s).
    CHECK(std::fabs(back[i].t - poses[i].t) <= 0.5e-9 + 1e-13);
    CHECK(back[i].p == poses[i].p);
    // The reader normalizes the quaternion: already unit to 1e-16, so it moves by < 1e-15.
    CHECK((back[i].q.coeffs() - poses[i].q.coeffs()).cwiseAbs().maxCoeff() <= 1e-15);
  }
}

TEST_CASE("TUM reader errors name file and line", "[io]") {
  std::mt19937_64 rng(22);
  test::ScratchDir dir("tum_errors");
  const std::string path = dir.file("b.tum");
  const std::vector<std::pair<std::string, std::string>> edits = {
      {"1.0 2 3 4 0 0 0 1 9", "wrong column count"}, {"1.0 2 3", "wrong column count"},
      {"x 2 3 4 0 0 0 1", "not a number"},          {"1.0 2 nan 4 0 0 0 1", "not finite"},
      {"1.0 2 3 4 0 0 0 2", "unit quaternion"},      {"1.0 2 3 4 0 0 0 1", "strictly increasing"},
      {"", "empty line"}};
  for (const auto& [text, phrase] : edits) {
    io::writeTum(path, randomPoses(rng, 20));
    auto lines = test::readLines(path);
    const std::size_t idx = 2 + rng() % (lines.size() - 2);
    lines[idx] = text;
    test::writeLines(path, lines);
    INFO(text);
    try {
      io::readTum(path);
      FAIL("accepted");
    } catch (const io::DataError& e) {
      INFO(e.what());
      CHECK(e.file() == path);
      CHECK(e.line() == static_cast<long>(idx) + 1);
      CHECK(std::string(e.what()).find(phrase) != std::string::npos);
    }
  }
  io::writeTum(path, randomPoses(rng, 5));
  auto lines = test::readLines(path);
  test::writeLines(path, lines, /*final_newline=*/false);
  CHECK_THROWS_WITH(io::readTum(path), Catch::Contains(path + ":6:") && Catch::Contains("truncated"));
  CHECK_THROWS_WITH(io::readTum(dir.file("none.tum")), Catch::Contains("missing"));
  test::writeLines(path, {"# only a comment"});
  CHECK_THROWS_WITH(io::readTum(path), Catch::Contains("no poses"));
}

TEST_CASE("number formatting is exact and parsing is strict", "[io]") {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  for (int i = 0; i < 10000; ++i) {
    const double x = u(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20);
    REQUIRE(io::parseDouble(io::formatDouble(x)) == x);
  }
  CHECK_FALSE(io::parseDouble(" 1.0"));
  CHECK_FALSE(io::parseDouble("1.0 "));
  CHECK_FALSE(io::parseDouble("1,0"));
  CHECK_FALSE(io::parseDouble(""));
  CHECK_FALSE(io::parseInt64("12.0"));
  CHECK(io::parseInt64("-42") == -42);
  CHECK(io::formatSeconds9(-1.5) == "-1.500000000");
  CHECK(io::formatSeconds9(12.0000000004) == "12.000000000");
  CHECK(io::parseSecondsToNs("12.000000001") == 12000000001LL);
  CHECK(io::parseSecondsToNs("3.5") == 3500000000LL);
  CHECK_FALSE(io::parseSecondsToNs("3.5000000001"));  // 10 decimals
}
