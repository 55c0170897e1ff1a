// Our PNG images are ordinary 8-bit gray PNGs for OpenCV, and our reader refuses PNGs of another
// pixel type instead of converting them.
#include <functional>
#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "io_test_util.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/image_file.h"
#include "raillomer_catch.h"

using namespace raillomer;

TEST_CASE("OpenCV reads our PNG as the same 8-bit gray pixels and we read OpenCV's", "[io][camera]") {
  std::mt19937_64 rng(22);
  test::ScratchDir dir("pngcv");
  const io::CameraImage im = test::randomImage(rng, 1.0, 64, 40);
  io::writePng(dir.file("a.png"), im);
  const cv::Mat m = cv::imread(dir.file("a.png"), cv::IMREAD_UNCHANGED);
  REQUIRE(m.type() == CV_8UC1);
  REQUIRE(m.cols == 64);
  REQUIRE(m.rows == 40);
  int same = 0;
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 64; ++c) same += m.at<std::uint8_t>(r, c) == im.pixels[static_cast<std::size_t>(r * 64 + c)];
  CHECK(same == 64 * 40);
  // A PNG written by OpenCV at maximum compression reads back identically.
  REQUIRE(cv::imwrite(dir.file("b.png"), m, {cv::IMWRITE_PNG_COMPRESSION, 9}));
  CHECK(io::readPng(dir.file("b.png"), 0.0).pixels == im.pixels);
}

TEST_CASE("PNGs that are not 8-bit grayscale are refused, not converted", "[io][camera]") {
  test::ScratchDir dir("pngtypes");
  const std::string path = dir.file("c.png");
  const std::vector<std::pair<cv::Mat, const char*>> cases = {
      {cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)), "8-bit RGB"},
      {cv::Mat(8, 8, CV_8UC4, cv::Scalar(1, 2, 3, 4)), "8-bit RGBA"},
      {cv::Mat(8, 8, CV_16UC1, cv::Scalar(1000)), "16-bit grayscale"},
  };
  for (const auto& [mat, phrase] : cases) {
    REQUIRE(cv::imwrite(path, mat));
    INFO(phrase);
    try {
      io::readPng(path, 0.0);
      FAIL("accepted");
    } catch (const io::DataError& e) {
      INFO(e.what());
      CHECK(e.file() == path);
      CHECK(std::string(e.what()).find(phrase) != std::string::npos);
      CHECK(std::string(e.what()).find("expected 8-bit grayscale") != std::string::npos);
    }
  }
}
