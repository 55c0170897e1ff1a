#include "raillomer/lidar/voxel.h"

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>

#include "raillomer/graph/errors.h"

namespace raillomer::lidar {

void VoxelGridConfig::validate(const std::string& source, const std::string& key) const {
  if (!(std::isfinite(leaf_m) && leaf_m > 0.0))
    throw ConfigError(source, 0, key, "a finite leaf size > 0 m", std::to_string(leaf_m));
}

namespace {

struct Accum {
  double x = 0.0, y = 0.0, z = 0.0;
  std::size_t n = 0;
};

// Voxel index on the absolute grid floor(p / leaf): the same point falls in the same voxel
// whatever else is in the cloud.
struct VoxelIndex {
  std::int32_t x, y, z;
  bool operator==(const VoxelIndex& o) const { return x == o.x && y == o.y && z == o.z; }
};

struct VoxelHash {
  std::size_t operator()(const VoxelIndex& v) const {
    // splitmix64 over the packed indices: neighbouring voxels land far apart in the table.
    std::uint64_t k = (std::uint64_t(std::uint32_t(v.x)) * 0x9E3779B97F4A7C15ULL) ^
                      (std::uint64_t(std::uint32_t(v.y)) << 21) ^ std::uint64_t(std::uint32_t(v.z));
    k ^= k >> 30;
    k *= 0xbf58476d1ce4e5b9ULL;
    k ^= k >> 27;
    k *= 0x94d049bb133111ebULL;
    k ^= k >> 31;
    return static_cast<std::size_t>(k);
  }
};

std::vector<VoxelIndex> voxelIndices(const std::vector<Eigen::Vector3f>& points, double leaf_m) {
  if (!(std::isfinite(leaf_m) && leaf_m > 0.0))
    throw std::invalid_argument("voxelDownsample: leaf size must be finite and > 0 m, got " + std::to_string(leaf_m));
  const double inv = 1.0 / leaf_m;
  const double lim = 2.0e9;  // |index| must fit an int32
  std::vector<VoxelIndex> idx;
  idx.reserve(points.size());
  for (const Eigen::Vector3f& p : points) {
    const double fx = std::floor(double(p.x()) * inv), fy = std::floor(double(p.y()) * inv),
                 fz = std::floor(double(p.z()) * inv);
    if (!(std::fabs(fx) < lim && std::fabs(fy) < lim && std::fabs(fz) < lim))
      throw std::invalid_argument("voxelDownsample: point (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) +
                                  ", " + std::to_string(p.z()) + ") is not finite or too far for a leaf of " +
                                  std::to_string(leaf_m) + " m");
    idx.push_back({std::int32_t(fx), std::int32_t(fy), std::int32_t(fz)});
  }
  return idx;
}

}  // namespace

std::vector<Eigen::Vector3f> voxelDownsample(const std::vector<Eigen::Vector3f>& points, double leaf_m) {
  const std::vector<VoxelIndex> keys = voxelIndices(points, leaf_m);
  std::unordered_map<VoxelIndex, std::size_t, VoxelHash> slot;  // voxel key -> index in acc
  slot.reserve(points.size());
  std::vector<Accum> acc;
  for (std::size_t i = 0; i < points.size(); ++i) {
    auto [it, inserted] = slot.try_emplace(keys[i], acc.size());
    if (inserted) acc.emplace_back();
    Accum& a = acc[it->second];
    a.x += points[i].x();
    a.y += points[i].y();
    a.z += points[i].z();
    ++a.n;
  }
  std::vector<Eigen::Vector3f> out;
  out.reserve(acc.size());
  for (const Accum& a : acc) {
    const double inv_n = 1.0 / double(a.n);
    out.emplace_back(float(a.x * inv_n), float(a.y * inv_n), float(a.z * inv_n));
  }
  return out;
}

std::size_t countOccupiedVoxels(const std::vector<Eigen::Vector3f>& points, double leaf_m) {
  const std::vector<VoxelIndex> keys = voxelIndices(points, leaf_m);
  std::unordered_map<VoxelIndex, char, VoxelHash> seen;
  seen.reserve(keys.size());
  for (const VoxelIndex& k : keys) seen.emplace(k, 0);
  return seen.size();
}

}  // namespace raillomer::lidar
