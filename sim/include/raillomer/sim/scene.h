#pragma once
// The 3-D railway scene along a Track (issue 5): ballast bed, sleepers, rails on the alignment
// with its cant, turnouts and platforms at stations, catenary masts with cantilevers and the
// contact wire, tunnels (arch, cable brackets, lamps), and seeded trackside clutter (buildings,
// trees, fences, noise barriers, signal posts), denser near stations ("towns").
//
// Everything is triangles in W. The scene is cut into tiles of `tile_length_m` of chainage; a
// tile holds every triangle generated for its chainage interval (including clutter beside it)
// and a BVH over them. Tiles are generated lazily and deterministically from (seed, tile index),
// so any tile can be rebuilt identically and the cost of a ray or of a rendered frame does not
// grow with the line length; the Scene keeps at most `cache_tiles` tiles alive.
//
// Vertex coordinates are float relative to the tile's origin (double), so a 25 km line keeps
// sub-0.1 mm geometry. Thread safety: Scene::view() may be called from several threads; a
// SceneView is immutable and may be shared by threads.
//
// Geometry conventions of the generated scene (sim/src/scene_generate.cc; all heights relative to
// the top of rail on the design centreline unless said otherwise):
//  - Rails: 60 kg/m profile (head 73 mm, height 176 mm, web 16.5 mm, foot 150 mm) swept along
//    Track::railHeadActual in 1 m steps, in the track frame rolled by the cross-level
//    irregularity; the running surface (kRailHead) is flat and contains railHeadActual(s, side).
//  - Sleepers at chainages k * sleeper_spacing_m (box, top at -0.176 m, with the cant); ballast top
//    0.05 m below the sleeper top with seeded +-2.5 cm bumps; shoulders at ballast_slope down to the
//    formation (sleeper top - ballast_depth_m); level ground outward from the shoulder toes to 150 m.
//  - Contact wire: 12 mm square, bottom at contact_wire_height_m above the centreline (W z),
//    messenger 1.2 m higher; masts on the left at chainages (k + 1/2) * mast_spacing_m.
//  - Stations: platform on the left (edge platform_offset_m, 4 m wide, top platform_height_m)
//    within +-station_half_length_m; a siding on the right (4.5 m centre distance) between turnouts
//    at station -+ turnout_offset_m, with long common sleepers where the tracks are close.
//  - Tunnels: level cross-section, vertical walls to 1.5 m above top of rail then a semicircular
//    vault; the radius gives tunnel_clear_area_m2 above top of rail; portal collars 3 m wide.
//  - Clutter at lateral distances in [clutter_min_offset_m (>= 4 m), clutter_max_offset_m], none
//    in tunnels or within 30 m of a portal.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/sim/track.h"

namespace raillomer::sim {

// Surface classes; each has a LiDAR reflectivity and a camera texture (surfaceProperties()).
enum class Surface : std::uint8_t {
  kGround = 0,     // soil / grass beyond the ballast shoulders
  kBallast,        // ballast bed and shoulders
  kSleeper,        // concrete sleepers
  kRailHead,       // running surface (polished: high reflectivity)
  kRailSide,       // rail web and foot
  kPlatform,
  kMast,           // catenary mast
  kCantilever,
  kContactWire,
  kTunnelWall,
  kTunnelLamp,
  kCableBracket,
  kBuilding,
  kTreeTrunk,
  kTreeCrown,
  kFence,
  kNoiseBarrier,
  kSignalPost,
  kCount
};
const char* surfaceName(Surface s);

struct SurfaceProperties {
  float reflectivity = 0.1f;  // diffuse LiDAR reflectivity in [0, 1] (905 nm)
  float albedo = 0.3f;        // mean camera albedo in [0, 1]
  float texture_contrast = 0.3f;  // relative amplitude of the procedural texture
  float texture_scale_m = 0.05f;  // feature size of the procedural texture
};
const SurfaceProperties& surfaceProperties(Surface s);

struct SceneConfig {
  enum class LineClass { kHighSpeed, kGeneral };
  LineClass line_class = LineClass::kGeneral;
  double tile_length_m = 50.0;        // chainage per tile
  std::size_t cache_tiles = 64;       // tiles kept alive by the Scene
  // Track bed.
  double sleeper_spacing_m = 0.6;
  double sleeper_length_m = 2.6, sleeper_width_m = 0.3, sleeper_height_m = 0.2;
  double ballast_top_width_m = 3.6;   // at sleeper top
  double ballast_depth_m = 0.5;       // sleeper top to formation
  double ballast_slope = 1.5;         // horizontal per vertical on the shoulders
  // Catenary.
  double mast_spacing_m = 50.0;
  double mast_offset_m = 3.2;         // lateral distance of the masts from the centreline
  double mast_height_m = 7.5;
  double contact_wire_height_m = 5.5; // above top of rail, in [5.3, 6.0]
  // Tunnels (high-speed: ~90 m^2 clear area; general: ~45 m^2).
  double tunnel_clear_area_m2 = 90.0;
  double tunnel_bracket_spacing_m = 1.5;
  double tunnel_lamp_spacing_m = 25.0;
  // Stations: platforms and turnouts within +-station_half_length_m of a Station.
  double station_half_length_m = 200.0;
  double platform_height_m = 0.76, platform_offset_m = 1.75;  // edge from the centreline
  double turnout_offset_m = 60.0;     // turnout toe at station +- this
  // Clutter: objects per 100 m of line (each side), in towns and in open country.
  double town_radius_m = 600.0;       // chainage distance from a station that counts as town
  double clutter_town_per_100m = 6.0;
  double clutter_country_per_100m = 1.0;
  double clutter_min_offset_m = 6.0, clutter_max_offset_m = 60.0;
};

// One triangle of a tile; vertices relative to the tile origin (W axes).
struct SceneTriangle {
  Eigen::Vector3f v0, v1, v2;
  Surface surface = Surface::kGround;
};

struct RayHit {
  double range_m = 0.0;                                // distance along the unit ray
  Eigen::Vector3d point_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_w = Eigen::Vector3d::Zero();  // unit, facing the ray origin
  Surface surface = Surface::kGround;
};

class SceneTile;  // triangles + BVH of one chainage interval (scene.cc)

// An immutable snapshot of the tiles around one place; cheap to copy (shared pointers).
class SceneView {
 public:
  // Nearest hit of the ray origin + r * dir, 0 < r <= max_range_m (dir must be unit length).
  bool castRay(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& dir_w, double max_range_m,
               RayHit* hit) const;
  // Every triangle of the view's tiles; origin_w is the tile origin to add to the vertices.
  void forEachTriangle(const std::function<void(const SceneTriangle&, const Eigen::Vector3d& origin_w)>& fn) const;
  std::size_t triangleCount() const;
  std::size_t tileCount() const { return tiles_.size(); }

  // A view of explicit triangles (one tile with its BVH): simple test scenes with analytic
  // answers, and custom scenes. Vertices are relative to origin_w.
  static SceneView fromTriangles(std::vector<SceneTriangle> triangles,
                                 const Eigen::Vector3d& origin_w = Eigen::Vector3d::Zero());

 private:
  friend class Scene;
  std::vector<std::shared_ptr<const SceneTile>> tiles_;
};

class Scene {
 public:
  // Keeps a reference to the track (it must outlive the scene).
  Scene(const Track& track, const SceneConfig& config, std::uint64_t seed);
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // The tiles whose chainage interval intersects [s_from, s_to] (clamped to the line).
  SceneView view(double s_from, double s_to) const;

  const Track& track() const { return track_; }
  const SceneConfig& config() const { return config_; }
  std::size_t tilesBuilt() const;  // generation count so far (diagnostics / benchmarks)

 private:
  struct Cache;
  const Track& track_;
  SceneConfig config_;
  std::uint64_t seed_;
  std::unique_ptr<Cache> cache_;
};

}  // namespace raillomer::sim
