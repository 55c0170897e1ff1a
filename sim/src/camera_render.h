#pragma once
// Internals of the camera model (camera_model*.cc): the z-buffer rasterizer of the internal
// undistorted pinhole image, the per-output-pixel surface lookup and the deferred shading
// (procedural texture + lights). Not part of the public API.
//
// Pipeline of one rendered image (CameraModel::render):
//  1. rasterize(): every view triangle goes into C (double precision, tile origin first), is culled
//     against the internal frustum and the render range, clipped at the near plane and
//     rasterized into the internal pinhole image with a z-buffer on 1/z (affine in screen space,
//     so the interpolated depth is perspective-correct). Each internal pixel keeps the id of the
//     nearest triangle.
//  2. For every output (distorted) pixel the precomputed map gives its undistorted ray and the
//     2 x 2 internal pixels around it; the ray is intersected exactly with their triangles and the
//     nearest triangle that contains the intersection wins, so depth and surface point are exact
//     along the output pixel's own ray, also at creases and silhouettes (resolvePixel()). Two
//     cases are ambiguous: no candidate contains the ray although all four pixels are covered (a
//     triangle too small to be sampled, e.g. a distant sleeper's front face: the 12 pixels around
//     the block are tried next), or the winner lies behind all four sampled depths (the visible
//     triangle was not sampled and the ray found a hidden one behind it); the rays still
//     ambiguous (~2 % of a railway frame) are cast exactly into the view (SceneView::castRay, the
//     LiDAR's ray caster) when the sampled depth is below CameraModelConfig::exact_fallback_range_m
//     (or a sample is empty), else they take the bilinear z-buffer 1/z and the nearest sample's
//     triangle (fallbackPixel()). A block of four samples of one triangle takes that triangle's
//     plane directly (fast path, the same answer). A ray that misses all candidates while some of
//     the four pixels are empty sees the background.
//  3. shadePixel(): procedural albedo at the world point (lattice values memoized per thread in a
//     TextureCache), lights, exposure -> gray level (float).
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/sim/camera_model.h"
#include "raillomer/sim/scene.h"

namespace raillomer::sim {


namespace camera_detail {

// One triangle that survived culling, in C.
struct FrameTriangle {
  Eigen::Vector3d v_c[3];      // vertices (unclipped)
  Eigen::Vector3d n_c;         // unit normal, (v1 - v0) x (v2 - v0) normalized
  double plane_d = 0.0;        // n_c . v_c[0]: a ray r (z = 1) meets the plane at depth plane_d / (n_c . r)
  Surface surface = Surface::kGround;
};

// The rasterized geometry of one pose.
struct GeometryFrame {
  Eigen::Isometry3d T_w_c = Eigen::Isometry3d::Identity();
  const SceneView* view = nullptr;     // the rendered view (exact ray casts of ambiguous pixels)
  double near_m = 0.0, far_m = 0.0;    // depth range rendered
  double exact_fallback_range_m = 0.0; // CameraModelConfig::exact_fallback_range_m
  std::vector<FrameTriangle> triangles;
  std::vector<float> inv_depth;        // internal image, 1 / z (0: nothing)
  std::vector<std::int32_t> triangle;  // internal image, index into triangles (-1: nothing)
  std::vector<Eigen::Vector3d> lamps_c;  // tunnel lamp centres in C, sorted by z (only when collected)
};

}  // namespace camera_detail

struct CameraModel::Precomputed {
  InternalCamera internal;
  // Normalized internal image bounds (x / z, y / z) for frustum culling.
  double x_min = 0.0, x_max = 0.0, y_min = 0.0, y_max = 0.0;
  // Per output pixel (row-major): undistorted normalized ray (x / z, y / z), the index of the
  // nearest internal pixel and of the top-left one of the 2 x 2 internal pixels around the ray.
  std::vector<Eigen::Vector2f> ray_xy;
  std::vector<float> ray_norm, ray_inv_norm;  // |(x, y, 1)| and its inverse (shading)
  std::vector<std::int32_t> internal_index;
  std::vector<std::int32_t> internal_block;
  // Standard normal draws for the sensor noise, indexed by a hash of (seed, t, pixel).
  std::vector<float> gaussian_table;

  // Reusable per-render buffers (fresh multi-megabyte buffers per image would cost more in page
  // faults than the rasterization itself); render() may run concurrently, hence a locked pool.
  struct Buffers {
    camera_detail::GeometryFrame frame;
    std::vector<float> gray;
  };
  std::unique_ptr<Buffers> acquire() const;
  void release(std::unique_ptr<Buffers> b) const;
  mutable std::mutex pool_mutex;
  mutable std::vector<std::unique_ptr<Buffers>> pool;
};


namespace camera_detail {

// Rasterizes `view` seen from T_w_c into frame (sizes from pre). collect_lamps: also cluster the
// kTunnelLamp triangles into lamp positions (for night / tunnel lighting).
void rasterize(const SceneView& view, const Eigen::Isometry3d& T_w_c, const CameraModel::Precomputed& pre,
               const CameraModelConfig& config, bool collect_lamps, GeometryFrame* frame);

// Surface seen by one output pixel.
struct PixelSample {
  bool hit = false;
  double depth_m = 0.0;       // along the optical axis
  Eigen::Vector3d p_c = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_c = Eigen::Vector3d::Zero();  // unit, facing the camera
  Surface surface = Surface::kGround;
};
PixelSample resolvePixel(const GeometryFrame& frame, const CameraModel::Precomputed& pre, std::size_t pixel);

// Relative depth slack of the "behind all four samples" test: the exact depth of a plane between
// pixel centres lies inside the range of the sampled depths (1/z is affine on a plane), so 1e-4
// only absorbs float rounding of the stored 1/z.
constexpr double kBehindSamplesSlack = 1e-4;

// Upper bound of CameraTextureConfig::octaves (validated).
constexpr int kMaxTextureOctaves = 8;

// Per-thread memo of the last lattice cell of each texture octave (camera_model_shading.cc):
// consecutive pixels of a row mostly share cells, and the cached values are the same numbers.
struct TextureCache {
  struct Cell {
    bool valid = false;
    std::int64_t ix = 0, iy = 0, iz = 0;
    std::uint64_t seed = 0;
    double value[2][2][2] = {};  // [dz][dy][dx]
  };
  Cell cell[kMaxTextureOctaves];  // one per octave
};

// Lighting of one image: the conditions turned into vectors in C and gains.
struct LightingFrame {
  // Per surface and octave texture seeds (surface-major, kMaxTextureOctaves per surface).
  std::array<std::uint64_t, static_cast<std::size_t>(Surface::kCount) * kMaxTextureOctaves> octave_seeds{};
  bool dark = false;               // night or tunnel: ambient + headlights + lamps, else sun + sky
  bool night = false;              // background: night sky (else day sky, e.g. through a portal)
  double exposure_s = 0.0;
  double focal_px = 0.0;           // output focal length (texture footprint)
  double inv_focal_px = 0.0;       // 1 / focal_px
  double headlight_cos_inner = 1.0, headlight_cos_outer = 1.0;
  Eigen::Vector3d sun_c = Eigen::Vector3d::Zero();  // unit, towards the sun
  Eigen::Vector3d up_c = Eigen::Vector3d::Zero();   // unit, W's up axis in C
};
LightingFrame makeLighting(const RenderConditions& conditions, const CameraModelConfig& config,
                           const Eigen::Isometry3d& T_w_c, std::uint64_t texture_seed);

// Gray level (float, before noise and quantization) of one output pixel.
// ray_c: the pixel's ray with z = 1, ray_norm its length, ray_inv_norm = 1 / ray_norm.
float shadePixel(const PixelSample& sample, const Eigen::Vector3d& ray_c, double ray_norm, double ray_inv_norm,
                 const GeometryFrame& frame, const LightingFrame& light, const CameraModelConfig& config,
                 TextureCache* cache);

// Procedural texture value in [-max_excursion, max_excursion] sigma units scaled by 1 / sigma:
// zero-mean, ~unit standard deviation; footprint_m is the pixel size on the surface (LOD).
double textureNoise(const Eigen::Vector3d& p_w, double scale_m, double footprint_m,
                    const CameraTextureConfig& config, std::uint64_t seed);
// The same with the per-octave seeds mix64(seed + k) precomputed (LightingFrame::octave_seeds).
double textureNoiseSeeded(const Eigen::Vector3d& p_w, double scale_m, double footprint_m,
                          const CameraTextureConfig& config, const std::uint64_t* octave_seeds,
                          TextureCache* cache);

// Runs fn(begin, end) over [0, n) split into `threads` contiguous chunks (threads >= 1).
void parallelFor(int threads, std::size_t n, const std::function<void(std::size_t, std::size_t)>& fn);

}  // namespace camera_detail
}  // namespace raillomer::sim
