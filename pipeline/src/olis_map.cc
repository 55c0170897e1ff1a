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

KeyframeMapSink::KeyframeMapSink(std::unique_ptr<VoxelMapWriter> writer, bool background, std::size_t max_pending)
    : writer_(std::move(writer)), background_(background), max_pending_(std::max<std::size_t>(1, max_pending)) {
  if (!writer_) throw std::invalid_argument("KeyframeMapSink: null writer");
  if (background_) worker_ = std::thread([this] { run(); });
}

KeyframeMapSink::~KeyframeMapSink() {
  if (!background_) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  work_.notify_all();
  worker_.join();
}

void KeyframeMapSink::insert(Job& job) {
  for (Eigen::Vector3f& p : job.points) p = job.T_w_l * p;
  writer_->add(job.points, job.intensity, job.p_w_sensor);
}

void KeyframeMapSink::rethrowLocked() {
  if (error_) {
    std::exception_ptr e = error_;
    error_ = nullptr;
    std::rethrow_exception(e);
  }
}

void KeyframeMapSink::add(std::vector<Eigen::Vector3f> points_l, const Eigen::Isometry3f& T_w_l,
                          std::vector<float> intensity, const Eigen::Vector3d& p_w_sensor) {
  Job job{std::move(points_l), T_w_l, std::move(intensity), p_w_sensor};
  if (!background_) {
    insert(job);
    return;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  rethrowLocked();
  space_.wait(lock, [&] { return queue_.size() < max_pending_ || error_; });
  rethrowLocked();
  queue_.push_back(std::move(job));
  lock.unlock();
  work_.notify_one();
}

void KeyframeMapSink::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    work_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stop_ and nothing left
    Job job = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    const bool failed_before = error_ != nullptr;  // after a failure the rest is dropped until
    lock.unlock();                                   // the caller has been given the error
    space_.notify_one();
    std::exception_ptr failure;
    try {
      if (!failed_before) insert(job);
    } catch (...) {
      failure = std::current_exception();
    }
    lock.lock();
    if (failure && !error_) error_ = failure;
    busy_ = false;
    if (queue_.empty()) idle_.notify_all();
    space_.notify_all();
  }
}

void KeyframeMapSink::drain() {
  if (!background_) return;
  std::unique_lock<std::mutex> lock(mutex_);
  idle_.wait(lock, [&] { return (queue_.empty() && !busy_) || error_; });
  rethrowLocked();
}

std::size_t KeyframeMapSink::write(const std::string& path) {
  drain();
  return writer_->write(path);
}

std::size_t KeyframeMapSink::voxelsInMemory() {
  drain();
  return writer_->voxelsInMemory();
}

}  // namespace raillomer::pipeline
