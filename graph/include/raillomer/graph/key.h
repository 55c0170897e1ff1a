#pragma once
// Typed keys for states and landmarks, GTSAM-style: a character and an index packed into 64
// bits. They print as "x12", "v12", "b12", "c12", "l7". Marginalization and the sliding window
// identify blocks by key, never by memory address.
#include <cstdint>
#include <string>

namespace raillomer {

using Key = std::uint64_t;

constexpr Key symbol(char c, std::uint64_t index) {
  return (static_cast<Key>(static_cast<unsigned char>(c)) << 56) | (index & 0x00FFFFFFFFFFFFFFull);
}
constexpr char symbolChar(Key k) { return static_cast<char>(k >> 56); }
constexpr std::uint64_t symbolIndex(Key k) { return k & 0x00FFFFFFFFFFFFFFull; }
inline std::string keyString(Key k) {
  return std::string(1, symbolChar(k)) + std::to_string(symbolIndex(k));
}

// The blocks of keyframe state i (paper eq. 1) and landmarks.
inline namespace keys {
constexpr Key X(std::uint64_t i) { return symbol('x', i); }  // pose T_w_b, 7/6
constexpr Key V(std::uint64_t i) { return symbol('v', i); }  // velocity v_w, 3
constexpr Key B(std::uint64_t i) { return symbol('b', i); }  // biases [b_a, b_g], 6
constexpr Key C(std::uint64_t i) { return symbol('c', i); }  // odometer scale c, 1
constexpr Key L(std::uint64_t j) { return symbol('l', j); }  // landmark
constexpr Key E(std::uint64_t j) { return symbol('e', j); }  // extrinsic pose T_b_x (LiDAR, camera), 7/6
}  // namespace keys

}  // namespace raillomer
