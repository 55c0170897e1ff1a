#pragma once
// The output point-cloud map of OLIS: a voxel grid in W (one point per occupied voxel of side
// leaf_m: the centroid of its points, with their mean intensity), with bounded memory on long
// runs. Bounded scheme (stated): a voxel whose centre is farther than flush_distance_m from the
// newest insertion position is written out to a temporary binary file and dropped from memory
// (the check runs once every flush_every insertions, so its cost is amortized); write() copies the
// flushed points and the points still in memory into one binary PCD. Memory is therefore bounded
// by the voxels within flush_distance_m of the vehicle, whatever the run length. A place revisited
// after its voxels were flushed (a long backward run over the same track) gets new voxels next to
// the flushed ones: the map then holds up to two points per voxel there (accepted: no re-merge).
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::pipeline {

class VoxelMapWriter {
 public:
  // temp_path: where flushed voxels are spooled (created on the first flush, removed by write()
  // and the destructor). Throws std::invalid_argument for leaf_m <= 0 or flush_distance_m <= 0.
  VoxelMapWriter(double leaf_m, double flush_distance_m, std::string temp_path, int flush_every = 20);
  ~VoxelMapWriter();
  VoxelMapWriter(const VoxelMapWriter&) = delete;
  VoxelMapWriter& operator=(const VoxelMapWriter&) = delete;

  // Adds points (W) seen from position p_w_sensor (the flush distance is measured from it).
  void add(const std::vector<Eigen::Vector3f>& points_w, const std::vector<float>& intensity,
           const Eigen::Vector3d& p_w_sensor);
  // Binary PCD v0.7, FIELDS x y z intensity (float32). Returns the number of points. Throws
  // std::runtime_error naming the path when a file cannot be written.
  std::size_t write(const std::string& path);

  std::size_t voxelsInMemory() const { return voxels_.size(); }
  std::size_t voxelsFlushed() const { return flushed_; }

 private:
  struct Cell {
    double sx = 0, sy = 0, sz = 0, si = 0;
    std::uint32_t n = 0;
  };
  void flushFar(const Eigen::Vector3d& p_w);
  void spool(const Cell& c);

  double leaf_m_, flush_distance_m_;
  std::string temp_path_;
  int flush_every_;
  int adds_since_flush_ = 0;
  std::unordered_map<std::uint64_t, Cell> voxels_;
  std::FILE* temp_ = nullptr;
  std::size_t flushed_ = 0;
};

// Feeds a VoxelMapWriter keyframe by keyframe, on a worker thread when `background` (else inline),
// so that the transform to W, the voxel insertion and the spooling of far voxels (up to ~15 ms on
// a flush) leave the estimator's thread. Keyframes are inserted in the order they were given, by
// one thread, so the map is identical either way. At most max_pending keyframes wait: add()
// blocks beyond that, so memory stays bounded if the worker falls behind. An error on the worker
// (e.g. a spool file that cannot be written) is rethrown by the next add(), drain() or write().
class KeyframeMapSink {
 public:
  KeyframeMapSink(std::unique_ptr<VoxelMapWriter> writer, bool background, std::size_t max_pending = 8);
  ~KeyframeMapSink();  // finishes the queued keyframes, then stops the worker (errors are dropped)
  KeyframeMapSink(const KeyframeMapSink&) = delete;
  KeyframeMapSink& operator=(const KeyframeMapSink&) = delete;

  // points_l in the sensor frame; the writer gets T_w_l * p, seen from p_w_sensor.
  void add(std::vector<Eigen::Vector3f> points_l, const Eigen::Isometry3f& T_w_l, std::vector<float> intensity,
           const Eigen::Vector3d& p_w_sensor);
  void drain();                                 // waits until every queued keyframe is in the writer
  std::size_t write(const std::string& path);   // drain(), then VoxelMapWriter::write
  std::size_t voxelsInMemory();                 // drain(), then the writer's count
  bool background() const { return background_; }

 private:
  struct Job {
    std::vector<Eigen::Vector3f> points;
    Eigen::Isometry3f T_w_l;
    std::vector<float> intensity;
    Eigen::Vector3d p_w_sensor;
  };
  void insert(Job& job);
  void run();
  void rethrowLocked();

  std::unique_ptr<VoxelMapWriter> writer_;
  bool background_;
  std::size_t max_pending_;
  std::mutex mutex_;
  std::condition_variable work_, space_, idle_;
  std::deque<Job> queue_;
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread worker_;
};

}  // namespace raillomer::pipeline
