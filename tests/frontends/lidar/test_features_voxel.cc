// Voxel-grid down-sampling: one centroid per occupied voxel, exact on known data, deterministic.
#include <random>

#include "raillomer/lidar/voxel.h"
#include "raillomer_catch.h"

using namespace raillomer::lidar;

TEST_CASE("voxel grid returns one centroid per occupied voxel", "[lidar][voxel]") {
  // 4 points in each of 3 cells of a 1 m grid, symmetric about the cell centres: the centroid
  // is the centre exactly (float sums of small halves are exact).
  std::vector<Eigen::Vector3f> pts;
  const std::vector<Eigen::Vector3f> centres = {{0.5f, 0.5f, 0.5f}, {3.5f, 0.5f, 0.5f}, {0.5f, -1.5f, 2.5f}};
  for (const auto& c : centres)
    for (float s : {-0.25f, 0.25f}) {
      pts.push_back(c + Eigen::Vector3f(s, s, 0));
      pts.push_back(c + Eigen::Vector3f(-s, s, s));
    }
  const auto out = voxelDownsample(pts, 1.0);
  REQUIRE(out.size() == 3);
  REQUIRE(countOccupiedVoxels(pts, 1.0) == 3);
  for (std::size_t i = 0; i < 3; ++i) CHECK((out[i] - centres[i]).norm() < 1e-6f);  // first-seen order
}

TEST_CASE("voxel grid bounds the density and keeps points inside their voxel", "[lidar][voxel]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-20.f, 20.f);
  std::vector<Eigen::Vector3f> pts(20000);
  for (auto& p : pts) p = Eigen::Vector3f(u(rng), u(rng), 0.1f * u(rng));
  const double leaf = 0.5;
  const auto out = voxelDownsample(pts, leaf);
  CHECK(out.size() == countOccupiedVoxels(pts, leaf));
  CHECK(out.size() < pts.size());
  // A centroid of points in one voxel lies in that voxel (voxels are convex) and the grid is
  // absolute, so the outputs fall in distinct voxels.
  CHECK(countOccupiedVoxels(out, leaf) == out.size());
  const auto again = voxelDownsample(pts, leaf);
  REQUIRE(again.size() == out.size());
  for (std::size_t i = 0; i < out.size(); ++i) CHECK(again[i] == out[i]);
}

TEST_CASE("voxel grid rejects a non-positive leaf", "[lidar][voxel]") {
  std::vector<Eigen::Vector3f> pts = {{0, 0, 0}};
  CHECK_THROWS_AS(voxelDownsample(pts, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(voxelDownsample(pts, -1.0), std::invalid_argument);
  CHECK(voxelDownsample({}, 1.0).empty());
}
