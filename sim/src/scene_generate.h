#pragma once
// Private to sim/src: deterministic generation of one scene tile (scene_generate.cc).
#include <cstdint>
#include <memory>

#include "raillomer/sim/scene.h"
#include "scene_tile.h"

namespace raillomer::sim {

// Number of tiles covering [0, track.length()].
long sceneTileCount(const Track& track, const SceneConfig& config);

// All triangles of tile `index` (chainage [index, index + 1) * tile_length_m), from the seed
// alone: the same (track, config, seed, index) always gives the identical tile.
std::shared_ptr<const SceneTile> generateSceneTile(const Track& track, const SceneConfig& config,
                                                   std::uint64_t seed, long index);

}  // namespace raillomer::sim
