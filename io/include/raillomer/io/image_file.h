#pragma once
// Camera images as 8-bit grayscale PNG files, one image per file (docs/DATASET.md "images/").
// PNG is lossless, so pixels round-trip exactly; the file holds no time (the dataset index
// images.csv has t_ns, width, height). OpenCV's imgcodecs does the encoding; it is a private
// dependency of raillomer_io (no OpenCV type in this header).
#include <string>

#include "raillomer/io/messages.h"

namespace raillomer::io {

// zlib level used for the dataset images. Level 1 (fastest) because camera images (texture and
// sensor noise) barely compress further: on a 640x512 textured test image level 1 gives 1.46:1
// in ~10 ms, level 6 1.51:1 in ~23 ms, level 9 the same in ~21 ms (bench_io BM_PngWrite); the
// 3 % smaller files are not worth twice the CPU while the simulator writes 10-20 images/s.
inline constexpr int kDefaultPngCompressionLevel = 1;

// Writes image.pixels (row-major, width x height) as an 8-bit single-channel PNG. Throws
// std::invalid_argument for width or height <= 0, pixels.size() != width * height, or a level
// outside [0, 9]; DataError(path, 0, ...) when the file cannot be written.
void writePng(const std::string& path, const CameraImage& image, int compression_level = kDefaultPngCompressionLevel);

// Reads an 8-bit single-channel PNG; the result has t = t_s. Strict: DataError(path, 0, ...)
// when the file is missing, is not a PNG (signature), cannot be decoded, is not 8-bit
// grayscale (colour, palette, alpha or 16-bit are refused, never converted).
CameraImage readPng(const std::string& path, double t_s);

}  // namespace raillomer::io
