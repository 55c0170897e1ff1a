// Bounded-memory voxel map writer (olis_map.h).
#include "raillomer/pipeline/olis_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace raillomer::pipeline {
namespace {

// 21 bits per axis, offset so that negative indices pack: +-2^20 leaves (+-210 km at 0.2 m).
constexpr std::int64_t kAxisOffset = 1 << 20;
constexpr std::uint64_t kAxisMask = (1u << 21) - 1u;

std::uint64_t packKey(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
  return (static_cast<std::uint64_t>(ix + kAxisOffset) & kAxisMask) |
         ((static_cast<std::uint64_t>(iy + kAxisOffset) & kAxisMask) << 21) |
         ((static_cast<std::uint64_t>(iz + kAxisOffset) & kAxisMask) << 42);
}

}  // namespace

VoxelMapWriter::VoxelMapWriter(double leaf_m, double flush_distance_m, std::string temp_path, int flush_every)
    : leaf_m_(leaf_m), flush_distance_m_(flush_distance_m), temp_path_(std::move(temp_path)),
      flush_every_(std::max(1, flush_every)) {
  if (!(leaf_m_ > 0.0)) throw std::invalid_argument("VoxelMapWriter: leaf_m must be > 0");
  if (!(flush_distance_m_ > 0.0)) throw std::invalid_argument("VoxelMapWriter: flush_distance_m must be > 0");
}

VoxelMapWriter::~VoxelMapWriter() {
  if (temp_) {
    std::fclose(temp_);
    std::remove(temp_path_.c_str());
  }
}

void VoxelMapWriter::add(const std::vector<Eigen::Vector3f>& points_w, const std::vector<float>& intensity,
                         const Eigen::Vector3d& p_w_sensor) {
  const double inv = 1.0 / leaf_m_;
  for (size_t i = 0; i < points_w.size(); ++i) {
    const Eigen::Vector3f& p = points_w[i];
    const std::uint64_t key = packKey(static_cast<std::int64_t>(std::floor(p.x() * inv)),
                                      static_cast<std::int64_t>(std::floor(p.y() * inv)),
                                      static_cast<std::int64_t>(std::floor(p.z() * inv)));
    Cell& c = voxels_[key];
    c.sx += p.x();
    c.sy += p.y();
    c.sz += p.z();
    c.si += i < intensity.size() ? intensity[i] : 0.f;
    ++c.n;
  }
  if (++adds_since_flush_ >= flush_every_) {
    adds_since_flush_ = 0;
    flushFar(p_w_sensor);
  }
}

void VoxelMapWriter::spool(const Cell& c) {
  if (!temp_) {
    temp_ = std::fopen(temp_path_.c_str(), "wb+");
    if (!temp_) throw std::runtime_error(temp_path_ + ": cannot create the map spool file");
  }
  const float rec[4] = {static_cast<float>(c.sx / c.n), static_cast<float>(c.sy / c.n),
                        static_cast<float>(c.sz / c.n), static_cast<float>(c.si / c.n)};
  if (std::fwrite(rec, sizeof(float), 4, temp_) != 4) throw std::runtime_error(temp_path_ + ": write failed");
  ++flushed_;
}

void VoxelMapWriter::flushFar(const Eigen::Vector3d& p_w) {
  const double d2 = flush_distance_m_ * flush_distance_m_;
  for (auto it = voxels_.begin(); it != voxels_.end();) {
    const Cell& c = it->second;
    const Eigen::Vector3d centre(c.sx / c.n, c.sy / c.n, c.sz / c.n);
    if ((centre - p_w).squaredNorm() > d2) {
      spool(c);
      it = voxels_.erase(it);
    } else {
      ++it;
    }
  }
}

std::size_t VoxelMapWriter::write(const std::string& path) {
  std::FILE* out = std::fopen(path.c_str(), "wb");
  if (!out) throw std::runtime_error(path + ": cannot open the map file for writing");
  const std::size_t n = flushed_ + voxels_.size();
  std::fprintf(out,
               "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\n"
               "TYPE F F F F\nCOUNT 1 1 1 1\nWIDTH %zu\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS %zu\nDATA binary\n",
               n, n);
  bool ok = true;
  if (temp_) {
    std::fflush(temp_);
    std::rewind(temp_);
    float buf[4 * 1024];
    std::size_t got = 0;
    while ((got = std::fread(buf, sizeof(float), 4 * 1024, temp_)) > 0)
      ok = ok && std::fwrite(buf, sizeof(float), got, out) == got;
    std::fclose(temp_);
    std::remove(temp_path_.c_str());
    temp_ = nullptr;
  }
  for (const auto& kv : voxels_) {
    const Cell& c = kv.second;
    const float rec[4] = {static_cast<float>(c.sx / c.n), static_cast<float>(c.sy / c.n),
                          static_cast<float>(c.sz / c.n), static_cast<float>(c.si / c.n)};
    ok = ok && std::fwrite(rec, sizeof(float), 4, out) == 4;
  }
  ok = (std::fclose(out) == 0) && ok;
  if (!ok) throw std::runtime_error(path + ": write failed (disk full?)");
  voxels_.clear();
  flushed_ = 0;
  return n;
}

}  // namespace raillomer::pipeline
