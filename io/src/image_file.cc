#include "raillomer/io/image_file.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "raillomer/io/errors.h"

namespace raillomer::io {

namespace {

// PNG file layout (ISO/IEC 15948): 8-byte signature, then the IHDR chunk: length (4), "IHDR"
// (4), width (4, big-endian), height (4), bit depth (1), colour type (1), ...
constexpr std::array<unsigned char, 8> kPngSignature = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr std::size_t kIhdrPrefixBytes = 8 + 4 + 4 + 4 + 4 + 1 + 1;
constexpr int kGrayColourType = 0;
constexpr int kExpectedBitDepth = 8;

const char* colourTypeName(int t) {
  switch (t) {
    case 0: return "grayscale";
    case 2: return "RGB";
    case 3: return "palette";
    case 4: return "grayscale + alpha";
    case 6: return "RGBA";
  }
  return "invalid";
}

}  // namespace

void writePng(const std::string& path, const CameraImage& image, int compression_level) {
  if (image.width <= 0 || image.height <= 0)
    throw std::invalid_argument("writePng: " + path + ": image size " + std::to_string(image.width) + "x" +
                                std::to_string(image.height) + " is not positive");
  if (image.pixels.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    throw std::invalid_argument("writePng: " + path + ": " + std::to_string(image.pixels.size()) +
                                " pixels for a " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                                " image; expected width * height");
  if (compression_level < 0 || compression_level > 9)
    throw std::invalid_argument("writePng: PNG compression level " + std::to_string(compression_level) +
                                " is outside [0, 9]");
  // cv::Mat only views the pixels here (imwrite does not modify its input).
  const cv::Mat view(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
  bool ok = false;
  std::string why;
  try {
    ok = cv::imwrite(path, view, {cv::IMWRITE_PNG_COMPRESSION, compression_level});
  } catch (const cv::Exception& e) {
    why = std::string(": ") + e.what();
  }
  if (!ok) throw DataError(path, 0, "cannot write PNG file" + why);
}

CameraImage readPng(const std::string& path, double t_s) {
  {
    std::ifstream in(path, std::ios::in | std::ios::binary);
    if (!in) throw DataError(path, 0, "cannot open PNG file (missing or unreadable)");
    std::array<unsigned char, kIhdrPrefixBytes> head{};
    in.read(reinterpret_cast<char*>(head.data()), head.size());
    if (static_cast<std::size_t>(in.gcount()) < kPngSignature.size() ||
        !std::equal(kPngSignature.begin(), kPngSignature.end(), head.begin()))
      throw DataError(path, 0, "not a PNG file (no PNG signature); expected an 8-bit grayscale PNG");
    if (static_cast<std::size_t>(in.gcount()) < head.size() || std::memcmp(head.data() + 12, "IHDR", 4) != 0)
      throw DataError(path, 0, "truncated or damaged PNG file: no IHDR chunk after the signature");
    const int depth = head[24], colour = head[25];
    if (colour != kGrayColourType || depth != kExpectedBitDepth)
      throw DataError(path, 0, "PNG is " + std::to_string(depth) + "-bit " + colourTypeName(colour) + " (colour type " +
                                   std::to_string(colour) + "); expected 8-bit grayscale (colour type 0)");
  }
  cv::Mat m;
  std::string why;
  try {
    m = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    why = std::string(": ") + e.what();
  }
  if (m.empty()) throw DataError(path, 0, "cannot decode PNG file (damaged or truncated?)" + why);
  if (m.type() != CV_8UC1)
    throw DataError(path, 0, "decoded image has " + std::to_string(m.channels()) + " channels of " +
                                 std::to_string(8 * m.elemSize1()) + " bits; expected 8-bit grayscale");
  CameraImage image;
  image.t = t_s;
  image.width = m.cols;
  image.height = m.rows;
  image.pixels.resize(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows));
  for (int r = 0; r < m.rows; ++r)
    std::memcpy(image.pixels.data() + static_cast<std::size_t>(r) * m.cols, m.ptr<std::uint8_t>(r),
                static_cast<std::size_t>(m.cols));
  return image;
}

}  // namespace raillomer::io
