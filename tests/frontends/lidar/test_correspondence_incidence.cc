// plane_min_incidence_deg (lidar/correspondence.h): plane matches seen at grazing incidence.
#include <cmath>
#include <vector>

#include "raillomer/graph/errors.h"
#include "raillomer/lidar/correspondence.h"
#include "raillomer/lidar/local_map.h"

#include "raillomer_catch.h"

using namespace raillomer::lidar;

TEST_CASE("plane_min_incidence_deg refuses grazing ground matches and keeps steep ones", "[lidar]") {
  // Ground z = -1.8 in W as a 0.3 m grid; the sensor at the origin (B = L = W).
  std::vector<Eigen::Vector3d> ground;
  for (int ix = -10; ix <= 200; ++ix)
    for (int iy = -10; iy <= 10; ++iy) ground.push_back(Eigen::Vector3d(0.3 * ix, 0.3 * iy, -1.8));
  LocalMap map;
  map.insertKeyframe(0, {}, ground);
  // Rays to the ground at 5 m (incidence atan(1.8 / 5) = 19.8 deg), 20 m (5.1 deg) and 50 m
  // (2.06 deg).
  const std::vector<Eigen::Vector3d> planes_l = {{5.0, 0.1, -1.8}, {20.0, 0.1, -1.8}, {50.0, 0.1, -1.8}};
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  CorrespondenceConfig cfg;
  REQUIRE(cfg.plane_min_incidence_deg == 0.0);  // off by default: all three match
  CHECK(findCorrespondences(map, {}, planes_l, I, I, cfg).planes.size() == 3);
  cfg.plane_min_incidence_deg = 4.0;  // between 2.06 and 5.1 deg: only the 50 m point goes
  Correspondences c = findCorrespondences(map, {}, planes_l, I, I, cfg);
  CHECK(c.planes.size() == 2);
  CHECK(c.stats.plane_grazing == 1);
  cfg.plane_min_incidence_deg = 8.0;  // between 5.1 and 19.8 deg: only the 5 m point stays
  c = findCorrespondences(map, {}, planes_l, I, I, cfg);
  REQUIRE(c.planes.size() == 1);
  CHECK(c.planes[0].p_l.x() == 5.0);
  CHECK(c.stats.plane_grazing == 2);
  cfg.plane_min_incidence_deg = 90.0;
  CHECK_THROWS_AS(validate(cfg), raillomer::ConfigError);
}
