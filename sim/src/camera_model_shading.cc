// Camera model: deferred shading of one output pixel: procedural texture (hashed value noise in
// world coordinates), sun + sky by day, ambient + headlights + tunnel lamps at night and in
// tunnels, exposure (camera_render.h).
#include <algorithm>
#include <cmath>

#include "camera_render.h"

namespace raillomer::sim::camera_detail {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
// Elevation range (sin of the ray's elevation) over which the sky blends from horizon haze to the
// zenith colour, and below the horizon from haze into the far ground.
constexpr double kSkyGradientElevation = 0.5;
constexpr double kGroundHazeElevation = 0.05;

std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Branch-free clamp to [lo, hi] (minsd / maxsd): the LOD weights and texture clamps sit on
// unpredictable branches otherwise. Same value as std::clamp for non-NaN x.
inline double clampFast(double x, double lo, double hi) { return std::min(hi, std::max(lo, x)); }

inline double smoothstep01(double x) {
  x = clampFast(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Lattice fractions are already in [0, 1): no clamp.
inline double smoothstepUnit(double x) { return x * x * (3.0 - 2.0 * x); }

// floor() as an integer without the libm call (the default x86-64 target has no SSE4.1 round).
inline std::int64_t floorToInt(double x) {
  const auto i = static_cast<std::int64_t>(x);
  return x < static_cast<double>(i) ? i - 1 : i;
}

// Hash of a lattice point to [0, 1): the coordinates are spread by odd 64-bit constants and
// combined, then one xor-shift-multiply round mixes the high bits (which are the ones used).
inline double latticeValue(std::uint64_t hx, std::uint64_t hy, std::uint64_t hz) {
  std::uint64_t h = hx ^ hy ^ hz;
  h ^= h >> 32;
  h *= 0xD6E8FEB86659FD93ULL;
  h ^= h >> 29;
  return static_cast<double>(h >> 40) * (1.0 / 16777216.0);
}

// Value noise in [0, 1): trilinear interpolation (smoothstep weights) of hashed lattice values;
// continuous everywhere, C1 across lattice cells.
inline double valueNoise(const Eigen::Vector3d& p, std::uint64_t seed) {
  constexpr std::uint64_t kX = 0x9E3779B97F4A7C15ULL, kY = 0xC2B2AE3D27D4EB4FULL, kZ = 0x165667B19E3779F9ULL;
  const std::int64_t ix = floorToInt(p.x()), iy = floorToInt(p.y()), iz = floorToInt(p.z());
  const double ux = smoothstepUnit(p.x() - static_cast<double>(ix));
  const double uy = smoothstepUnit(p.y() - static_cast<double>(iy));
  const double uz = smoothstepUnit(p.z() - static_cast<double>(iz));
  const std::uint64_t hx0 = (static_cast<std::uint64_t>(ix) * kX) ^ seed;
  const std::uint64_t hx1 = (static_cast<std::uint64_t>(ix + 1) * kX) ^ seed;
  const std::uint64_t hy[2] = {static_cast<std::uint64_t>(iy) * kY, static_cast<std::uint64_t>(iy + 1) * kY};
  const std::uint64_t hz[2] = {static_cast<std::uint64_t>(iz) * kZ, static_cast<std::uint64_t>(iz + 1) * kZ};
  double c[2][2];
  for (int dz = 0; dz < 2; ++dz) {
    for (int dy = 0; dy < 2; ++dy) {
      const double a = latticeValue(hx0, hy[dy], hz[dz]), b = latticeValue(hx1, hy[dy], hz[dz]);
      c[dz][dy] = a + ux * (b - a);
    }
  }
  const double z0 = c[0][0] + uy * (c[0][1] - c[0][0]);
  const double z1 = c[1][0] + uy * (c[1][1] - c[1][0]);
  return z0 + uz * (z1 - z0);
}

// valueNoise() remembering the 8 lattice values of the last cell (per octave): neighbouring
// pixels mostly fall into the same cell (a cell spans several pixels wherever the octave is
// visible), so most evaluations skip the 8 hashes. Bit-identical to valueNoise().
inline double valueNoiseCached(const Eigen::Vector3d& p, std::uint64_t seed, TextureCache::Cell* cell) {
  constexpr std::uint64_t kX = 0x9E3779B97F4A7C15ULL, kY = 0xC2B2AE3D27D4EB4FULL, kZ = 0x165667B19E3779F9ULL;
  const std::int64_t ix = floorToInt(p.x()), iy = floorToInt(p.y()), iz = floorToInt(p.z());
  const double ux = smoothstepUnit(p.x() - static_cast<double>(ix));
  const double uy = smoothstepUnit(p.y() - static_cast<double>(iy));
  const double uz = smoothstepUnit(p.z() - static_cast<double>(iz));
  if (!(cell->valid && cell->ix == ix && cell->iy == iy && cell->iz == iz && cell->seed == seed)) {
    const std::uint64_t hx0 = (static_cast<std::uint64_t>(ix) * kX) ^ seed;
    const std::uint64_t hx1 = (static_cast<std::uint64_t>(ix + 1) * kX) ^ seed;
    const std::uint64_t hy[2] = {static_cast<std::uint64_t>(iy) * kY, static_cast<std::uint64_t>(iy + 1) * kY};
    const std::uint64_t hz[2] = {static_cast<std::uint64_t>(iz) * kZ, static_cast<std::uint64_t>(iz + 1) * kZ};
    for (int dz = 0; dz < 2; ++dz) {
      for (int dy = 0; dy < 2; ++dy) {
        cell->value[dz][dy][0] = latticeValue(hx0, hy[dy], hz[dz]);
        cell->value[dz][dy][1] = latticeValue(hx1, hy[dy], hz[dz]);
      }
    }
    cell->valid = true, cell->ix = ix, cell->iy = iy, cell->iz = iz, cell->seed = seed;
  }
  double c[2][2];
  for (int dz = 0; dz < 2; ++dz) {
    for (int dy = 0; dy < 2; ++dy) {
      const double a = cell->value[dz][dy][0], b = cell->value[dz][dy][1];
      c[dz][dy] = a + ux * (b - a);
    }
  }
  const double z0 = c[0][0] + uy * (c[0][1] - c[0][0]);
  const double z1 = c[1][0] + uy * (c[1][1] - c[1][0]);
  return z0 + uz * (z1 - z0);
}

// 1/d^2 with a floor on d, faded smoothly to zero at `range`.
double pointLightFalloff(double d2, double min_d, double range) {
  const double x2 = d2 / (range * range);
  if (x2 >= 1.0) return 0.0;
  const double fade = (1.0 - x2) * (1.0 - x2);
  return fade / std::max(d2, min_d * min_d);
}
}  // namespace

double textureNoise(const Eigen::Vector3d& p_w, double scale_m, double footprint_m, const CameraTextureConfig& config,
                    std::uint64_t seed) {
  std::uint64_t octave_seeds[kMaxTextureOctaves];
  for (int k = 0; k < config.octaves && k < kMaxTextureOctaves; ++k)
    octave_seeds[k] = mix64(seed + static_cast<std::uint64_t>(k));
  return textureNoiseSeeded(p_w, scale_m, footprint_m, config, octave_seeds, nullptr);
}

double textureNoiseSeeded(const Eigen::Vector3d& p_w, double scale_m, double footprint_m,
                          const CameraTextureConfig& config, const std::uint64_t* octave_seeds, TextureCache* cache) {
  double sum = 0.0;
  double wavelength = scale_m;
  // Octave k is visible when wavelength_k / footprint_m > lod_min_px: the finest ones are skipped
  // without evaluating their weight.
  const double inv_lod_span = 1.0 / (config.lod_full_px - config.lod_min_px);
  const double inv_footprint = 1.0 / footprint_m;
  double inv_wavelength = 1.0 / scale_m;  // halving is exact: the same as 1 / wavelength
  for (int k = 0; k < config.octaves; ++k, wavelength *= 2.0, inv_wavelength *= 0.5) {
    const double px = wavelength * inv_footprint;  // octave wavelength in pixels
    if (!(px > config.lod_min_px)) continue;       // weight 0
    const double w = smoothstep01((px - config.lod_min_px) * inv_lod_span);
    const Eigen::Vector3d q = p_w * inv_wavelength;
    const double noise = cache ? valueNoiseCached(q, octave_seeds[k], &cache->cell[k]) : valueNoise(q, octave_seeds[k]);
    sum += w * (noise - 0.5);
  }
  const double v = sum / (config.octaves * config.noise_sigma);
  return clampFast(v, -config.max_excursion_sigma, config.max_excursion_sigma);
}

LightingFrame makeLighting(const RenderConditions& conditions, const CameraModelConfig& config,
                           const Eigen::Isometry3d& T_w_c, std::uint64_t texture_seed) {
  const CameraLightingConfig& l = config.lighting;
  LightingFrame f;
  // Texture seed of octave k of surface s: mix64(texture_seed + 0x100 s + k).
  for (std::size_t sf = 0; sf < static_cast<std::size_t>(Surface::kCount); ++sf)
    for (int k = 0; k < kMaxTextureOctaves; ++k)
      f.octave_seeds[sf * kMaxTextureOctaves + static_cast<std::size_t>(k)] =
          mix64(texture_seed + 0x100ULL * sf + static_cast<std::uint64_t>(k));
  f.dark = conditions.night || conditions.in_tunnel;
  f.night = conditions.night;
  f.exposure_s = f.dark ? config.night_exposure_s : config.exposure_s;
  f.focal_px = std::max(config.intrinsics.fx, config.intrinsics.fy);
  f.inv_focal_px = 1.0 / f.focal_px;
  const double az = l.sun_azimuth_deg * kDegToRad, el = l.sun_elevation_deg * kDegToRad;
  const Eigen::Matrix3d R_c_w = T_w_c.linear().transpose();
  f.sun_c = R_c_w * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  f.up_c = R_c_w * Eigen::Vector3d::UnitZ();
  f.headlight_cos_inner = std::cos(l.headlight_half_angle_deg * kDegToRad);
  f.headlight_cos_outer = std::cos(std::min(180.0, l.headlight_half_angle_deg + l.headlight_edge_deg) * kDegToRad);
  return f;
}

namespace {
// Background radiance (gray/s) of a ray that hits nothing: sky above the horizon, far ground
// (beyond the rendered tiles) below it.
double backgroundRadiance(const Eigen::Vector3d& ray_unit_c, const LightingFrame& light, const CameraModelConfig& config) {
  const CameraLightingConfig& l = config.lighting;
  const double elevation = ray_unit_c.dot(light.up_c);  // sin of the elevation
  const double haze = light.night ? l.night_sky_radiance : l.sky_radiance_horizon;
  if (elevation >= 0.0) {
    if (light.night) return l.night_sky_radiance;
    const double s = smoothstep01(elevation / kSkyGradientElevation);
    return l.sky_radiance_horizon + s * (l.sky_radiance_zenith - l.sky_radiance_horizon);
  }
  const double ground_albedo = surfaceProperties(Surface::kGround).albedo;
  const double ground =
      ground_albedo * (light.night ? l.night_ambient : l.sun_irradiance * std::max(0.0, light.sun_c.dot(light.up_c)) +
                                                           l.sky_irradiance);
  const double s = smoothstep01(-elevation / kGroundHazeElevation);
  return haze + s * (ground - haze);
}
}  // namespace

float shadePixel(const PixelSample& sample, const Eigen::Vector3d& ray_c, double ray_norm, double ray_inv_norm,
                 const GeometryFrame& frame, const LightingFrame& light, const CameraModelConfig& config,
                 TextureCache* cache) {
  const Eigen::Vector3d ray_unit = ray_c * ray_inv_norm;
  if (!sample.hit) return static_cast<float>(light.exposure_s * backgroundRadiance(ray_unit, light, config));
  const CameraLightingConfig& l = config.lighting;
  const SurfaceProperties& props = surfaceProperties(sample.surface);
  const Eigen::Vector3d& n = sample.n_c;

  // Pixel footprint on the surface (m): range / focal, stretched on slanted surfaces.
  const double cos_incidence = std::abs(n.dot(ray_unit));
  const double slant = std::min(1.0 / std::max(cos_incidence, 1e-9), config.texture.max_slant_factor);
  const double footprint = sample.depth_m * ray_norm * light.inv_focal_px * slant;
  const Eigen::Vector3d p_w = frame.T_w_c * sample.p_c;
  const double tex = textureNoiseSeeded(p_w, props.texture_scale_m, footprint, config.texture,
                                        &light.octave_seeds[static_cast<std::size_t>(sample.surface) * kMaxTextureOctaves],
                                        cache);
  const double albedo = clampFast(props.albedo * (1.0 + props.texture_contrast * tex), 0.0, 1.0);

  double irradiance = 0.0;
  if (!light.dark) {
    irradiance = l.sun_irradiance * std::max(0.0, n.dot(light.sun_c)) + l.sky_irradiance * (0.5 + 0.5 * n.dot(light.up_c));
  } else {
    irradiance = l.night_ambient;
    // Headlights: cone along the optical axis.
    const Eigen::Vector3d d = sample.p_c - l.p_c_headlight;
    const double d2 = d.squaredNorm();
    const double dist = std::sqrt(d2);
    if (dist > 0.0) {
      const double cone = smoothstep01((d.z() / dist - light.headlight_cos_outer) /
                                       (light.headlight_cos_inner - light.headlight_cos_outer));
      const double lambert = std::max(0.0, -n.dot(d) / dist);
      irradiance += l.headlight_intensity * cone * lambert *
                    pointLightFalloff(d2, l.headlight_min_distance_m, config.headlight_range_m);
    }
    // Only lamps within lamp_range_m in depth can reach the point (lamps are sorted by z).
    const auto first = std::lower_bound(
        frame.lamps_c.begin(), frame.lamps_c.end(), sample.p_c.z() - l.lamp_range_m,
        [](const Eigen::Vector3d& lamp, double z) { return lamp.z() < z; });
    for (auto it = first; it != frame.lamps_c.end() && it->z() < sample.p_c.z() + l.lamp_range_m; ++it) {
      const Eigen::Vector3d to_lamp = *it - sample.p_c;
      const double q2 = to_lamp.squaredNorm();
      if (q2 >= l.lamp_range_m * l.lamp_range_m || q2 <= 0.0) continue;
      const double lambert = std::max(0.0, n.dot(to_lamp) / std::sqrt(q2));
      irradiance += l.lamp_intensity * lambert * pointLightFalloff(q2, l.lamp_min_distance_m, l.lamp_range_m);
    }
  }
  double radiance = albedo * irradiance;
  if (sample.surface == Surface::kTunnelLamp) radiance += l.lamp_radiance;
  return static_cast<float>(light.exposure_s * radiance);
}

}  // namespace raillomer::sim::camera_detail
