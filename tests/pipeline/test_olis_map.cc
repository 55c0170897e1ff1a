// The output map of OLIS (pipeline/olis_map.h): one centroid per occupied voxel, bounded memory
// by spooling voxels far behind the vehicle, and the keyframe sink that voxelises on a worker
// thread giving the same file as the inline one.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "raillomer/pipeline/olis_map.h"
#include "raillomer_catch.h"

namespace {

using raillomer::pipeline::KeyframeMapSink;
using raillomer::pipeline::VoxelMapWriter;
namespace fs = std::filesystem;

struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name) : dir(fs::temp_directory_path() / ("raillomer_test_olis_map_" + name)) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
  std::string file(const std::string& n) const { return (dir / n).string(); }
};

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A keyframe: points along a 60 m stretch of track ahead of x0 (sensor frame = W shifted by x0).
struct Keyframe {
  std::vector<Eigen::Vector3f> points_l;
  std::vector<float> intensity;
  Eigen::Isometry3f T_w_l = Eigen::Isometry3f::Identity();
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
};

std::vector<Keyframe> keyframes(int count, double spacing_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> ux(0.f, 60.f), uy(-5.f, 5.f), uz(0.f, 4.f), ui(0.f, 255.f);
  std::vector<Keyframe> out;
  for (int k = 0; k < count; ++k) {
    Keyframe f;
    f.T_w_l.translation() = Eigen::Vector3f(float(k * spacing_m), 0.f, 0.f);
    f.p_w = f.T_w_l.translation().cast<double>();
    for (int i = 0; i < 3000; ++i) {
      f.points_l.emplace_back(ux(rng), uy(rng), uz(rng));
      f.intensity.push_back(ui(rng));
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace

TEST_CASE("voxel map: one centroid per occupied voxel, with the mean intensity", "[pipeline][map]") {
  Scratch s("centroid");
  VoxelMapWriter w(0.5, 1000.0, s.file("spool.bin"));
  // Two points in voxel [0, 0.5)^3 and one in the next voxel along x.
  w.add({Eigen::Vector3f(0.1f, 0.1f, 0.1f), Eigen::Vector3f(0.3f, 0.2f, 0.4f), Eigen::Vector3f(0.7f, 0.1f, 0.1f)},
        {10.f, 30.f, 50.f}, Eigen::Vector3d::Zero());
  REQUIRE(w.voxelsInMemory() == 2);
  REQUIRE(w.write(s.file("map.pcd")) == 2);
  const std::string pcd = readFile(s.file("map.pcd"));
  const std::size_t data = pcd.find("DATA binary\n");
  REQUIRE(data != std::string::npos);
  REQUIRE(pcd.size() == data + 12 + 2 * 4 * sizeof(float));
  std::vector<float> rec(8);
  std::memcpy(rec.data(), pcd.data() + data + 12, 8 * sizeof(float));
  // The order of the two voxels is the hash map's: find the two-point one by its intensity.
  const int a = rec[3] == 20.f ? 0 : 4;
  CHECK(rec[a + 0] == Approx(0.2f));
  CHECK(rec[a + 1] == Approx(0.15f));
  CHECK(rec[a + 2] == Approx(0.25f));
  CHECK(rec[a + 3] == 20.f);
  CHECK(rec[4 - a + 0] == 0.7f);
  CHECK(rec[4 - a + 3] == 50.f);
}

TEST_CASE("voxel map: voxels far behind the newest keyframe are spooled, so memory stays bounded", "[pipeline][map]") {
  Scratch s("bounded");
  VoxelMapWriter w(0.5, 100.0, s.file("spool.bin"), /*flush_every=*/1);
  std::size_t peak = 0, total_added_voxels_bound = 0;
  const auto kfs = keyframes(40, 20.0, 7);  // 800 m of track, keyframes 20 m apart
  for (const Keyframe& f : kfs) {
    std::vector<Eigen::Vector3f> pw;
    for (const auto& p : f.points_l) pw.push_back(f.T_w_l * p);
    w.add(pw, f.intensity, f.p_w);
    peak = std::max(peak, w.voxelsInMemory());
    total_added_voxels_bound += pw.size();
  }
  // Within 100 m of the newest keyframe lie at most ~8 keyframes' worth of points (60 m each,
  // 20 m apart, plus the 100 m behind): far less than all 40.
  CHECK(w.voxelsFlushed() > 0);
  CHECK(peak < total_added_voxels_bound / 3);
  const std::size_t in_memory = w.voxelsInMemory(), flushed = w.voxelsFlushed();
  CHECK(w.write(s.file("map.pcd")) == in_memory + flushed);
  CHECK_FALSE(fs::exists(s.file("spool.bin")));  // the spool file is removed once copied
}

TEST_CASE("keyframe map sink: the worker thread writes the same map file as the inline sink", "[pipeline][map]") {
  Scratch s("sink");
  const auto kfs = keyframes(30, 15.0, 11);
  std::string files[2];
  for (int background = 0; background < 2; ++background) {
    KeyframeMapSink sink(std::make_unique<VoxelMapWriter>(0.3, 120.0, s.file("spool" + std::to_string(background)), 3),
                         background == 1, /*max_pending=*/2);
    REQUIRE(sink.background() == (background == 1));
    for (const Keyframe& f : kfs) sink.add(f.points_l, f.T_w_l, f.intensity, f.p_w);
    const std::size_t n = sink.write(s.file("map" + std::to_string(background) + ".pcd"));
    CHECK(n > 10000);
    files[background] = readFile(s.file("map" + std::to_string(background) + ".pcd"));
  }
  REQUIRE(files[0].size() > 1000);
  CHECK(files[0] == files[1]);  // byte for byte: same insertions in the same order
}

TEST_CASE("keyframe map sink: an error on the worker reaches the caller", "[pipeline][map]") {
  Scratch s("error");
  // The spool file cannot be created (its folder does not exist): the first flush fails on the
  // worker; the caller must see it, not lose the map silently.
  KeyframeMapSink sink(std::make_unique<VoxelMapWriter>(0.3, 10.0, s.file("missing/dir/spool.bin"), 1), true);
  const auto kfs = keyframes(5, 50.0, 3);
  bool thrown = false;
  try {
    for (const Keyframe& f : kfs) sink.add(f.points_l, f.T_w_l, f.intensity, f.p_w);
    sink.drain();
  } catch (const std::runtime_error& e) {
    thrown = true;
    CHECK(std::string(e.what()).find("spool") != std::string::npos);
  }
  CHECK(thrown);
}
