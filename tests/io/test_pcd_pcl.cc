// Our binary PCD files are PCL files: pcl::io::loadPCDFile reads them with the documented fields
// and the identical float bits, and a file PCL writes from that cloud reads back with our strict
// reader.
#include <cstring>
#include <random>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "io_test_util.h"
#include "raillomer/io/pcd.h"
#include "raillomer_catch.h"

using namespace raillomer;

TEST_CASE("PCL loads our PCD with fields x y z intensity t as float32 and identical values", "[io][lidar]") {
  std::mt19937_64 rng(21);
  test::ScratchDir dir("pcl");
  const io::LidarFrame f = test::randomLidarFrame(rng, 5.0, 0.1, 24000);
  const std::string path = dir.file("f.pcd");
  io::writePcd(path, f);

  pcl::PCLPointCloud2 blob;
  REQUIRE(pcl::io::loadPCDFile(path, blob) == 0);
  CHECK(blob.width == f.points.size());
  CHECK(blob.height == 1);
  CHECK(blob.point_step == 20);
  CHECK_FALSE(blob.is_bigendian);
  const std::vector<std::string> names = {"x", "y", "z", "intensity", "t"};
  REQUIRE(blob.fields.size() == names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    CHECK(blob.fields[i].name == names[i]);
    CHECK(blob.fields[i].offset == 4 * i);
    CHECK(blob.fields[i].datatype == pcl::PCLPointField::FLOAT32);
    CHECK(blob.fields[i].count == 1);
  }
  REQUIRE(blob.data.size() == 20 * f.points.size());
  CHECK(std::memcmp(blob.data.data(), f.points.data(), blob.data.size()) == 0);

  pcl::PointCloud<pcl::PointXYZI> cloud;
  REQUIRE(pcl::io::loadPCDFile(path, cloud) == 0);
  REQUIRE(cloud.size() == f.points.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    same += cloud[i].x == f.points[i].x && cloud[i].y == f.points[i].y && cloud[i].z == f.points[i].z &&
            cloud[i].intensity == f.points[i].intensity;
  CHECK(same == cloud.size());

  // PCL writes the cloud back (binary, identity viewpoint): our strict reader accepts its header
  // and returns the same points.
  const std::string pcl_path = dir.file("pcl.pcd");
  REQUIRE(pcl::io::savePCDFile(pcl_path, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), true) == 0);
  const io::LidarFrame r = io::readPcd(pcl_path, 5.0, 0.1);
  REQUIRE(r.points.size() == f.points.size());
  CHECK(std::memcmp(r.points.data(), f.points.data(), 20 * f.points.size()) == 0);
}
