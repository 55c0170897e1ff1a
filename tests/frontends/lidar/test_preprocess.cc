// Preprocessing: every dropped return is counted under its reason; kept points keep their order
// and their slot in the input frame; bad configuration names its key.
#include <cmath>
#include <limits>

#include "raillomer/graph/errors.h"
#include "raillomer/lidar/preprocess.h"
#include "raillomer_catch.h"

using namespace raillomer;
using namespace raillomer::lidar;

namespace {
io::LidarPoint pt(float x, float y, float z, float intensity = 50.f, float t = 0.f) {
  io::LidarPoint p;
  p.x = x;
  p.y = y;
  p.z = z;
  p.intensity = intensity;
  p.time_offset_s = t;
  return p;
}
}  // namespace

TEST_CASE("preprocess counts near, far and non-finite returns and keeps slots in order", "[lidar][preprocess]") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  io::LidarFrame f;
  f.t = 12.5;
  f.duration_s = 0.1;
  f.points = {pt(5, 0, 0),      pt(0, 0, 0),        // kept, miss (zero point: too near)
              pt(0.5f, 0.3f, 0), pt(nan, 1, 1),     // too near (0.58 m), non-finite
              pt(300, 0, 0),    pt(10, 10, 10),     // too far, kept
              pt(1, inf, 0),    pt(3, 4, 0, nan),   // non-finite coordinate, non-finite intensity
              pt(0, 0, 2, 50.f, 0.05f)};            // kept
  PreprocessConfig c;  // 1 m .. 260 m
  const PreprocessedFrame out = preprocess(f, c);
  CHECK(out.stats.input == 9);
  CHECK(out.stats.non_finite == 3);
  CHECK(out.stats.too_near == 2);
  CHECK(out.stats.too_far == 1);
  CHECK(out.stats.intensity_out == 0);
  CHECK(out.stats.kept == 3);
  CHECK(out.stats.dropped() + out.stats.kept == out.stats.input);
  REQUIRE(out.points.size() == 3);
  REQUIRE(out.slot.size() == 3);
  CHECK(out.slot[0] == 0);
  CHECK(out.slot[1] == 5);
  CHECK(out.slot[2] == 8);
  CHECK(out.points[2].time_offset_s == 0.05f);
  CHECK(out.t == 12.5);
  CHECK(out.duration_s == 0.1);
}

TEST_CASE("preprocess range limits are inclusive and follow the config", "[lidar][preprocess]") {
  io::LidarFrame f;
  f.points = {pt(2, 0, 0), pt(2.5f, 0, 0), pt(49, 0, 0), pt(51, 0, 0)};
  PreprocessConfig c;
  c.min_range_m = 2.0;
  c.max_range_m = 50.0;
  const PreprocessedFrame out = preprocess(f, c);
  CHECK(out.stats.too_near == 0);  // 2.0 m is at the limit, kept
  CHECK(out.stats.too_far == 1);
  CHECK(out.stats.kept == 3);
}

TEST_CASE("preprocess intensity filter only acts when switched on", "[lidar][preprocess]") {
  io::LidarFrame f;
  f.points = {pt(5, 0, 0, 2.f), pt(5, 1, 0, 100.f), pt(5, 2, 0, 254.f)};
  PreprocessConfig c;
  CHECK(preprocess(f, c).stats.kept == 3);
  c.intensity_filter = true;
  c.min_intensity = 5.f;
  c.max_intensity = 250.f;
  const PreprocessedFrame out = preprocess(f, c);
  CHECK(out.stats.intensity_out == 2);
  REQUIRE(out.slot.size() == 1);
  CHECK(out.slot[0] == 1);
}

TEST_CASE("preprocess config errors name the key", "[lidar][preprocess]") {
  PreprocessConfig c;
  c.max_range_m = 0.5;  // below min_range_m
  try {
    c.validate("rig.yaml", "lidar.preprocess");
    FAIL("expected ConfigError");
  } catch (const ConfigError& e) {
    CHECK(e.key() == "lidar.preprocess.max_range_m");
    CHECK(e.file() == "rig.yaml");
  }
  c = PreprocessConfig{};
  c.min_range_m = -1.0;
  CHECK_THROWS_AS(c.validate(), ConfigError);
  CHECK_NOTHROW(PreprocessConfig{}.validate());
}
