#pragma once
// Voxel-grid down-sampling (issue 7: "voxel down-sampling of what is kept"), our own hash grid
// (no PCL in the front end's public surface). Space is cut into cubes of side leaf_m; each
// occupied cube yields one point, the centroid of its points (as PCL's VoxelGrid), so the
// output density is at most one point per leaf_m^3 whatever the input pattern.
// Deterministic: output voxels are in the order of their first point in the input.
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace raillomer::lidar {

struct VoxelGridConfig {
  double leaf_m = 0.4;  // m, cube side; must be > 0 (see FeatureConfig for per-set defaults)
  void validate(const std::string& source = "<lidar voxel config>",
                const std::string& key = "lidar.voxel.leaf_m") const;
};

// Centroid per occupied voxel of the absolute grid floor(p / leaf_m) (the same grid for every
// call). A non-finite point, or one farther than 2e9 leaves from the origin, throws
// std::invalid_argument (preprocess() removes non-finite points).
std::vector<Eigen::Vector3f> voxelDownsample(const std::vector<Eigen::Vector3f>& points, double leaf_m);

// Number of distinct occupied voxels (for tests and statistics).
std::size_t countOccupiedVoxels(const std::vector<Eigen::Vector3f>& points, double leaf_m);

}  // namespace raillomer::lidar
