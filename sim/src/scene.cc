// Scene surfaces, SceneView ray casting over tiles, and the Scene's thread-safe tile cache.
#include "raillomer/sim/scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <list>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include "scene_generate.h"
#include "scene_tile.h"

namespace raillomer::sim {

const char* surfaceName(Surface s) {
  switch (s) {
    case Surface::kGround: return "ground";
    case Surface::kBallast: return "ballast";
    case Surface::kSleeper: return "sleeper";
    case Surface::kRailHead: return "rail_head";
    case Surface::kRailSide: return "rail_side";
    case Surface::kPlatform: return "platform";
    case Surface::kMast: return "mast";
    case Surface::kCantilever: return "cantilever";
    case Surface::kContactWire: return "contact_wire";
    case Surface::kTunnelWall: return "tunnel_wall";
    case Surface::kTunnelLamp: return "tunnel_lamp";
    case Surface::kCableBracket: return "cable_bracket";
    case Surface::kBuilding: return "building";
    case Surface::kTreeTrunk: return "tree_trunk";
    case Surface::kTreeCrown: return "tree_crown";
    case Surface::kFence: return "fence";
    case Surface::kNoiseBarrier: return "noise_barrier";
    case Surface::kSignalPost: return "signal_post";
    case Surface::kCount: break;
  }
  return "unknown";
}

const SurfaceProperties& surfaceProperties(Surface s) {
  // Diffuse reflectivity at 905 nm (typical published values for the materials: polished rail
  // steel ~0.6, grey granite ballast ~0.1-0.15, concrete ~0.3-0.35, grass/soil ~0.2, galvanised
  // steel ~0.3, lamp glass/reflector ~0.8), camera albedo, texture contrast and feature size
  // (ballast stones ~4 cm, sleeper/wall concrete grain and stains, foliage, brick).
  //                                       reflectivity albedo contrast scale_m
  static const std::array<SurfaceProperties, static_cast<std::size_t>(Surface::kCount)> kTable = {{
      {0.20f, 0.25f, 0.35f, 0.20f},  // ground
      {0.12f, 0.35f, 0.60f, 0.04f},  // ballast
      {0.30f, 0.55f, 0.25f, 0.06f},  // sleeper
      {0.60f, 0.80f, 0.10f, 0.02f},  // rail head
      {0.25f, 0.30f, 0.20f, 0.03f},  // rail side (rusty web and foot)
      {0.30f, 0.50f, 0.30f, 0.10f},  // platform
      {0.30f, 0.45f, 0.20f, 0.10f},  // mast
      {0.30f, 0.45f, 0.15f, 0.05f},  // cantilever
      {0.40f, 0.30f, 0.05f, 0.01f},  // contact wire (copper)
      {0.35f, 0.55f, 0.30f, 0.25f},  // tunnel wall
      {0.80f, 0.95f, 0.05f, 0.05f},  // tunnel lamp
      {0.30f, 0.40f, 0.20f, 0.03f},  // cable bracket
      {0.30f, 0.50f, 0.45f, 0.30f},  // building
      {0.15f, 0.20f, 0.50f, 0.03f},  // tree trunk
      {0.40f, 0.25f, 0.60f, 0.08f},  // tree crown (foliage is bright in the near infrared)
      {0.25f, 0.40f, 0.50f, 0.05f},  // fence
      {0.30f, 0.45f, 0.35f, 0.15f},  // noise barrier
      {0.35f, 0.40f, 0.25f, 0.05f},  // signal post
  }};
  const std::size_t i = static_cast<std::size_t>(s);
  if (i >= kTable.size()) throw std::invalid_argument("surfaceProperties: surface out of range");
  return kTable[i];
}

// ------------------------------------------------------------------------------------------------
// SceneView

SceneView SceneView::fromTriangles(std::vector<SceneTriangle> triangles, const Eigen::Vector3d& origin_w) {
  SceneView view;
  view.tiles_.push_back(std::make_shared<const SceneTile>(std::move(triangles), origin_w));
  return view;
}

bool SceneView::castRay(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& dir_w, double max_range_m,
                        RayHit* hit) const {
  if (!(max_range_m > 0.0)) return false;
  Eigen::Vector3d inv;
  for (int a = 0; a < 3; ++a) {
    double d = dir_w[a];
    if (std::abs(d) < 1e-300) d = 1e-300;  // no 0 * inf NaNs in the slab test
    inv[a] = 1.0 / d;
  }
  // Tiles sorted by the entry range into their boxes (small fixed buffer, no allocation in the
  // common case of a view of up to kInline tiles).
  struct Candidate {
    double entry_m;
    const SceneTile* tile;
  };
  constexpr std::size_t kInline = 64;
  std::array<Candidate, kInline> inline_buf;
  std::vector<Candidate> heap_buf;
  Candidate* cand = inline_buf.data();
  if (tiles_.size() > kInline) {
    heap_buf.resize(tiles_.size());
    cand = heap_buf.data();
  }
  std::size_t n = 0;
  for (const auto& tile : tiles_) {
    double entry = 0.0;
    if (tile->boxEntry(origin_w, inv, max_range_m, &entry)) cand[n++] = {entry, tile.get()};
  }
  if (n == 0) return false;
  std::sort(cand, cand + n, [](const Candidate& a, const Candidate& b) { return a.entry_m < b.entry_m; });

  double best_range = max_range_m;
  const SceneTile* best_tile = nullptr;
  std::uint32_t best_tri = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (cand[i].entry_m > best_range) break;  // every later tile starts beyond the hit
    TileHit th;
    if (cand[i].tile->intersect(origin_w, dir_w, best_range, &th) && th.range_m <= best_range) {
      best_range = th.range_m;
      best_tile = cand[i].tile;
      best_tri = th.triangle;
    }
  }
  if (best_tile == nullptr) return false;
  if (hit != nullptr) {
    const SceneTriangle& tri = best_tile->triangles()[best_tri];
    Eigen::Vector3d normal = (tri.v1 - tri.v0).cast<double>().cross((tri.v2 - tri.v0).cast<double>());
    const double len = normal.norm();
    normal = len > 0.0 ? Eigen::Vector3d(normal / len) : Eigen::Vector3d(-dir_w);
    if (normal.dot(dir_w) > 0.0) normal = -normal;
    hit->range_m = best_range;
    hit->point_w = origin_w + best_range * dir_w;
    hit->normal_w = normal;
    hit->surface = tri.surface;
  }
  return true;
}

void SceneView::forEachTriangle(
    const std::function<void(const SceneTriangle&, const Eigen::Vector3d& origin_w)>& fn) const {
  for (const auto& tile : tiles_) {
    for (const SceneTriangle& t : tile->triangles()) fn(t, tile->origin());
  }
}

std::size_t SceneView::triangleCount() const {
  std::size_t n = 0;
  for (const auto& tile : tiles_) n += tile->triangles().size();
  return n;
}

// ------------------------------------------------------------------------------------------------
// Scene: lazy tiles with an LRU cache.

struct Scene::Cache {
  std::mutex mutex;
  std::list<long> lru;  // most recently used first
  struct Entry {
    std::shared_ptr<const SceneTile> tile;
    std::list<long>::iterator lru_pos;
  };
  std::unordered_map<long, Entry> tiles;
  std::size_t built = 0;
};

Scene::Scene(const Track& track, const SceneConfig& config, std::uint64_t seed)
    : track_(track), config_(config), seed_(seed), cache_(std::make_unique<Cache>()) {
  if (!(config.tile_length_m > 0.0)) throw std::invalid_argument("SceneConfig.tile_length_m must be > 0");
  if (config.cache_tiles == 0) throw std::invalid_argument("SceneConfig.cache_tiles must be >= 1");
}

Scene::~Scene() = default;

std::size_t Scene::tilesBuilt() const {
  std::lock_guard<std::mutex> lock(cache_->mutex);
  return cache_->built;
}

SceneView Scene::view(double s_from, double s_to) const {
  SceneView view;
  if (s_to < s_from) std::swap(s_from, s_to);
  const long n_tiles = sceneTileCount(track_, config_);
  const long first = std::clamp(static_cast<long>(std::floor(s_from / config_.tile_length_m)), 0L, n_tiles - 1);
  const long last = std::clamp(static_cast<long>(std::floor(s_to / config_.tile_length_m)), 0L, n_tiles - 1);
  for (long i = first; i <= last; ++i) {
    std::shared_ptr<const SceneTile> tile;
    {
      std::lock_guard<std::mutex> lock(cache_->mutex);
      auto it = cache_->tiles.find(i);
      if (it != cache_->tiles.end()) {
        cache_->lru.splice(cache_->lru.begin(), cache_->lru, it->second.lru_pos);
        tile = it->second.tile;
      }
    }
    if (!tile) {
      // Generated outside the lock so another thread is not blocked; a tile generated twice by
      // two threads at once is identical, and the first one inserted wins.
      std::shared_ptr<const SceneTile> fresh = generateSceneTile(track_, config_, seed_, i);
      std::lock_guard<std::mutex> lock(cache_->mutex);
      ++cache_->built;
      auto it = cache_->tiles.find(i);
      if (it != cache_->tiles.end()) {
        tile = it->second.tile;
      } else {
        cache_->lru.push_front(i);
        cache_->tiles.emplace(i, Cache::Entry{fresh, cache_->lru.begin()});
        tile = fresh;
        while (cache_->tiles.size() > config_.cache_tiles) {
          const long victim = cache_->lru.back();
          cache_->lru.pop_back();
          cache_->tiles.erase(victim);
        }
      }
    }
    view.tiles_.push_back(std::move(tile));
  }
  return view;
}

}  // namespace raillomer::sim
