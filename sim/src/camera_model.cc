// Camera model: intrinsics (radial-tangential distortion), the precomputed output-to-internal
// pixel map, and render() / depthMap() (camera_render.h describes the pipeline).
#include "raillomer/sim/camera_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <thread>

#include "camera_render.h"
#include "raillomer/sim/config_error.h"
#include "raillomer/sim/random.h"

namespace raillomer::sim {

// ------------------------------------------------------------------------------------------------
// Intrinsics

namespace {
// Distortion of normalized coordinates (OpenCV's radial-tangential model) and its Jacobian.
Eigen::Vector2d distort(const CameraIntrinsics& k, const Eigen::Vector2d& xy, Eigen::Matrix2d* J) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k.k1 * r2 + k.k2 * r2 * r2;
  const Eigen::Vector2d d(x * radial + 2.0 * k.p1 * x * y + k.p2 * (r2 + 2.0 * x * x),
                          y * radial + k.p1 * (r2 + 2.0 * y * y) + 2.0 * k.p2 * x * y);
  if (J) {
    const double dradial_dr2 = k.k1 + 2.0 * k.k2 * r2;  // d radial / d r2; d r2 / dx = 2x
    (*J)(0, 0) = radial + x * dradial_dr2 * 2.0 * x + 2.0 * k.p1 * y + k.p2 * 6.0 * x;
    (*J)(0, 1) = x * dradial_dr2 * 2.0 * y + 2.0 * k.p1 * x + k.p2 * 2.0 * y;
    (*J)(1, 0) = y * dradial_dr2 * 2.0 * x + k.p1 * 2.0 * x + 2.0 * k.p2 * y;
    (*J)(1, 1) = radial + y * dradial_dr2 * 2.0 * y + k.p1 * 6.0 * y + 2.0 * k.p2 * x;
  }
  return d;
}

// Newton iterations of the undistortion: quadratic convergence; the bound only matters for
// points far outside the domain where the model folds over (never inside a sane image).
constexpr int kUndistortMaxIterations = 20;
// Stop when the normalized residual is below this (~1e-9 px at f = 1000 px).
constexpr double kUndistortTolerance = 1e-12;
}  // namespace

Eigen::Vector2d CameraIntrinsics::project(const Eigen::Vector3d& p_c) const {
  const Eigen::Vector2d xy(p_c.x() / p_c.z(), p_c.y() / p_c.z());
  const Eigen::Vector2d d = distort(*this, xy, nullptr);
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector3d CameraIntrinsics::unproject(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d target((uv.x() - cx) / fx, (uv.y() - cy) / fy);
  Eigen::Vector2d xy = target;  // initial guess: no distortion
  for (int i = 0; i < kUndistortMaxIterations; ++i) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d r = distort(*this, xy, &J) - target;
    if (r.squaredNorm() < kUndistortTolerance * kUndistortTolerance) break;
    xy -= J.partialPivLu().solve(r);
  }
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
}

// ------------------------------------------------------------------------------------------------
// Construction

namespace {
std::string rangeError(const std::string& key, const std::string& expected, double got) {
  std::ostringstream os;
  os << "CameraModelConfig." << key << ": expected " << expected << ", got " << got;
  return os.str();
}
void require(bool ok, const std::string& key, const std::string& expected, double got) {
  if (!ok) throw ConfigError(rangeError(key, expected, got));
}

void validate(const CameraModelConfig& c) {
  const CameraIntrinsics& k = c.intrinsics;
  require(k.width > 0 && k.width <= 16384, "intrinsics.width", "1..16384 pixels", k.width);
  require(k.height > 0 && k.height <= 16384, "intrinsics.height", "1..16384 pixels", k.height);
  require(k.fx > 0.0 && std::isfinite(k.fx), "intrinsics.fx", "a positive focal length (pixels)", k.fx);
  require(k.fy > 0.0 && std::isfinite(k.fy), "intrinsics.fy", "a positive focal length (pixels)", k.fy);
  require(std::isfinite(k.cx) && std::isfinite(k.cy), "intrinsics.cx/cy", "finite pixels", k.cx + k.cy);
  require(c.rate_hz > 0.0, "rate_hz", "> 0 Hz", c.rate_hz);
  require(c.exposure_s > 0.0 && c.exposure_s < 1.0 / c.rate_hz, "exposure_s", "in (0, 1 / rate_hz) s",
          c.exposure_s);
  require(c.night_exposure_s > 0.0 && c.night_exposure_s < 1.0 / c.rate_hz, "night_exposure_s",
          "in (0, 1 / rate_hz) s", c.night_exposure_s);
  require(c.blur_samples >= 1 && c.blur_samples <= 64, "blur_samples", "1..64", c.blur_samples);
  require(c.noise_sigma_day >= 0.0, "noise_sigma_day", ">= 0 gray levels", c.noise_sigma_day);
  require(c.noise_sigma_night >= 0.0, "noise_sigma_night", ">= 0 gray levels", c.noise_sigma_night);
  require(c.headlight_range_m > 0.0, "headlight_range_m", "> 0 m", c.headlight_range_m);
  require(c.near_clip_m > 0.0, "near_clip_m", "> 0 m", c.near_clip_m);
  require(c.max_render_range_m > c.near_clip_m, "max_render_range_m", "> near_clip_m", c.max_render_range_m);
  require(c.threads >= 1 && c.threads <= 256, "threads", "1..256", c.threads);
  require(c.internal_margin_px >= 0.0, "internal_margin_px", ">= 0 pixels", c.internal_margin_px);
  require(c.exact_fallback_range_m >= 0.0, "exact_fallback_range_m", ">= 0 m", c.exact_fallback_range_m);
  require(c.max_internal_scale >= 1.0, "max_internal_scale", ">= 1", c.max_internal_scale);
  require(c.texture.octaves >= 1 && c.texture.octaves <= camera_detail::kMaxTextureOctaves, "texture.octaves", "1..8", c.texture.octaves);
  require(c.texture.noise_sigma > 0.0, "texture.noise_sigma", "> 0", c.texture.noise_sigma);
  require(c.texture.lod_full_px > c.texture.lod_min_px && c.texture.lod_min_px >= 0.0, "texture.lod_full_px",
          "> lod_min_px >= 0", c.texture.lod_full_px);
  require(c.texture.max_slant_factor >= 1.0, "texture.max_slant_factor", ">= 1", c.texture.max_slant_factor);
  require(c.lighting.lamp_range_m > 0.0, "lighting.lamp_range_m", "> 0 m", c.lighting.lamp_range_m);
  require(c.lighting.headlight_min_distance_m > 0.0, "lighting.headlight_min_distance_m", "> 0 m",
          c.lighting.headlight_min_distance_m);
  require(c.lighting.lamp_min_distance_m > 0.0, "lighting.lamp_min_distance_m", "> 0 m",
          c.lighting.lamp_min_distance_m);
}

std::shared_ptr<CameraModel::Precomputed> precompute(const CameraModelConfig& config) {
  const CameraIntrinsics& k = config.intrinsics;
  auto pre = std::make_shared<CameraModel::Precomputed>();
  const std::size_t n = static_cast<std::size_t>(k.width) * static_cast<std::size_t>(k.height);
  pre->ray_xy.resize(n);
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
  double y_min = x_min, y_max = -x_min;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d r = k.unproject(Eigen::Vector2d(u, v));
      const double x = r.x() / r.z(), y = r.y() / r.z();
      pre->ray_xy[static_cast<std::size_t>(v) * k.width + u] = Eigen::Vector2f(float(x), float(y));
      x_min = std::min(x_min, x), x_max = std::max(x_max, x);
      y_min = std::min(y_min, y), y_max = std::max(y_max, y);
    }
  }
  // Internal pinhole: the output's central pixel density, the output's ray bounds plus the margin.
  const double f_out = std::max(k.fx, k.fy);
  const double margin = config.internal_margin_px / f_out;
  x_min -= margin, x_max += margin, y_min -= margin, y_max += margin;
  double f = f_out;
  const double max_w = config.max_internal_scale * k.width, max_h = config.max_internal_scale * k.height;
  f = std::min({f, max_w / (x_max - x_min), max_h / (y_max - y_min)});
  CameraModel::InternalCamera& ic = pre->internal;
  ic.f = f;
  ic.width = static_cast<int>(std::ceil((x_max - x_min) * f)) + 1;
  ic.height = static_cast<int>(std::ceil((y_max - y_min) * f)) + 1;
  ic.cx = -x_min * f;
  ic.cy = -y_min * f;
  pre->x_min = -ic.cx / f;
  pre->x_max = (ic.width - 1 - ic.cx) / f;
  pre->y_min = -ic.cy / f;
  pre->y_max = (ic.height - 1 - ic.cy) / f;
  pre->internal_index.resize(n);
  pre->internal_block.resize(n);
  pre->ray_norm.resize(n);
  pre->ray_inv_norm.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double len = Eigen::Vector3d(pre->ray_xy[i].x(), pre->ray_xy[i].y(), 1.0).norm();
    pre->ray_norm[i] = static_cast<float>(len);
    pre->ray_inv_norm[i] = static_cast<float>(1.0 / len);
    const double xi = ic.f * pre->ray_xy[i].x() + ic.cx, yi = ic.f * pre->ray_xy[i].y() + ic.cy;
    const int iu = std::clamp(static_cast<int>(std::lround(xi)), 0, ic.width - 1);
    const int iv = std::clamp(static_cast<int>(std::lround(yi)), 0, ic.height - 1);
    pre->internal_index[i] = iv * ic.width + iu;
    const int bu = std::clamp(static_cast<int>(std::floor(xi)), 0, std::max(0, ic.width - 2));
    const int bv = std::clamp(static_cast<int>(std::floor(yi)), 0, std::max(0, ic.height - 2));
    pre->internal_block[i] = bv * ic.width + bu;
  }
  return pre;
}

// Seed streams of the camera (random.h: one stream per random process).
constexpr std::uint64_t kNoiseStream = 0xCA3E0001ULL;
constexpr std::uint64_t kTextureStream = 0xCA3E0002ULL;
constexpr std::uint64_t kNoiseTableStream = 0xCA3E0003ULL;
// Size of the table of standard normal draws (a power of two): 65536 values, so the pixel noise
// (picked by a hash of seed, time and pixel) has no visible repetition and Box-Muller is not run
// per pixel.
constexpr std::size_t kGaussianTableSize = std::size_t{1} << 16;

// SplitMix64 finalizer: a well-mixed hash of a 64-bit value.
std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
}  // namespace

std::unique_ptr<CameraModel::Precomputed::Buffers> CameraModel::Precomputed::acquire() const {
  {
    std::lock_guard<std::mutex> lock(pool_mutex);
    if (!pool.empty()) {
      std::unique_ptr<Buffers> b = std::move(pool.back());
      pool.pop_back();
      return b;
    }
  }
  return std::make_unique<Buffers>();
}

void CameraModel::Precomputed::release(std::unique_ptr<Buffers> b) const {
  std::lock_guard<std::mutex> lock(pool_mutex);
  pool.push_back(std::move(b));
}

CameraModel::CameraModel(const CameraModelConfig& config, std::uint64_t seed) : config_(config), seed_(seed) {
  validate(config_);
  auto pre = precompute(config_);
  Random rng(streamSeed(seed_, kNoiseTableStream));
  pre->gaussian_table.resize(kGaussianTableSize);
  for (float& g : pre->gaussian_table) g = static_cast<float>(rng.normal());
  pre_ = std::move(pre);
}

const CameraModel::InternalCamera& CameraModel::internalCamera() const { return pre_->internal; }

// ------------------------------------------------------------------------------------------------
// Rendering

namespace camera_detail {
void parallelFor(int threads, std::size_t n, const std::function<void(std::size_t, std::size_t)>& fn) {
  const std::size_t t = std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), std::max<std::size_t>(n, 1));
  if (t <= 1) {
    fn(0, n);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(t - 1);
  for (std::size_t i = 1; i < t; ++i) pool.emplace_back([&, i] { fn(n * i / t, n * (i + 1) / t); });
  fn(0, n / t);
  for (auto& th : pool) th.join();
}
}  // namespace camera_detail

io::CameraImage CameraModel::render(double t, const RenderConditions& conditions, const SceneView& view,
                                    const std::function<Eigen::Isometry3d(double)>& T_w_c) const {
  using namespace camera_detail;
  const CameraIntrinsics& k = config_.intrinsics;
  const std::size_t n = static_cast<std::size_t>(k.width) * static_cast<std::size_t>(k.height);
  const bool dark = conditions.night || conditions.in_tunnel;
  const double exposure_s = dark ? config_.night_exposure_s : config_.exposure_s;
  const int samples = config_.motion_blur ? config_.blur_samples : 1;
  const std::uint64_t texture_seed = streamSeed(seed_, kTextureStream);

  std::unique_ptr<Precomputed::Buffers> buffers = pre_->acquire();
  std::vector<float>& gray = buffers->gray;
  gray.assign(n, 0.0f);
  GeometryFrame& frame = buffers->frame;
  for (int s = 0; s < samples; ++s) {
    // Sample times evenly spread over the exposure (centres of `samples` equal sub-intervals).
    const double ts = samples == 1 ? t : t + exposure_s * ((s + 0.5) / samples - 0.5);
    rasterize(view, T_w_c(ts), *pre_, config_, dark, &frame);
    const LightingFrame light = makeLighting(conditions, config_, frame.T_w_c, texture_seed);
    const float weight = 1.0f / static_cast<float>(samples);
    parallelFor(config_.threads, n, [&](std::size_t begin, std::size_t end) {
      TextureCache cache;  // per thread; holds exact lattice values, so the thread count does not matter
      for (std::size_t i = begin; i < end; ++i) {
        const PixelSample ps = resolvePixel(frame, *pre_, i);
        const Eigen::Vector3d ray_c(pre_->ray_xy[i].x(), pre_->ray_xy[i].y(), 1.0);
        gray[i] += weight * shadePixel(ps, ray_c, pre_->ray_norm[i], pre_->ray_inv_norm[i], frame, light, config_, &cache);
      }
    });
  }

  // Sensor noise (a table draw picked by a hash of (seed, t, pixel): independent of the thread
  // count) and 8-bit quantization.
  const float sigma = static_cast<float>(dark ? config_.noise_sigma_night : config_.noise_sigma_day);
  const std::uint64_t frame_seed =
      streamSeed(streamSeed(seed_, kNoiseStream), static_cast<std::uint64_t>(std::llround(t * 1e9)));
  io::CameraImage image;
  image.t = t;
  image.width = k.width;
  image.height = k.height;
  image.pixels.resize(n);
  const std::vector<float>& table = pre_->gaussian_table;
  const std::uint64_t mask = table.size() - 1;
  parallelFor(config_.threads, n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const float g = gray[i] + sigma * table[mix64(frame_seed + i) & mask];
      image.pixels[i] = static_cast<std::uint8_t>(std::clamp(std::floor(g + 0.5f), 0.0f, 255.0f));
    }
  });
  pre_->release(std::move(buffers));
  return image;
}

std::vector<float> CameraModel::depthMap(double t, const SceneView& view,
                                         const std::function<Eigen::Isometry3d(double)>& T_w_c) const {
  using namespace camera_detail;
  const CameraIntrinsics& k = config_.intrinsics;
  const std::size_t n = static_cast<std::size_t>(k.width) * static_cast<std::size_t>(k.height);
  std::unique_ptr<Precomputed::Buffers> buffers = pre_->acquire();
  GeometryFrame& frame = buffers->frame;
  rasterize(view, T_w_c(t), *pre_, config_, false, &frame);
  std::vector<float> depth(n, 0.0f);
  parallelFor(config_.threads, n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const PixelSample ps = resolvePixel(frame, *pre_, i);
      if (ps.hit) depth[i] = static_cast<float>(ps.depth_m);
    }
  });
  pre_->release(std::move(buffers));
  return depth;
}

}  // namespace raillomer::sim
