#pragma once
// A global-shutter grayscale camera rendering the Scene (issue 5): z-buffered projection of the
// same triangles the LiDAR sees, procedural textures per surface (rich enough for corner
// tracking), pinhole + radial-tangential distortion, day / night (dark, headlight-lit near
// field, more noise) and, as an option, motion blur over the exposure.
//
// Frame C: x right, y down, z forward (optical axis). Pixel (u, v): u to the right, v down, the
// centre of the top-left pixel is (0, 0).
//
// How an image is made (sim/src/camera_render.h has the details): the view's triangles are
// transformed into C, culled, clipped at near_clip_m and z-buffered (perspective-correct 1/z)
// into an internal undistorted pinhole image slightly wider than the output's field of view;
// each output (distorted) pixel's exact ray (unproject(), precomputed) is then intersected with
// the triangles sampled around it (ambiguous rays, ~2 %, are cast into the view with
// SceneView::castRay when nearer than exact_fallback_range_m, and beyond take the z-buffer's
// interpolated depth), so depthMap() is exact along every pixel's ray a sampled triangle contains
// (and every ray up to exact_fallback_range_m) and a LiDAR point lands on the surface it came from. Deferred shading per output pixel: procedural value-noise albedo
// continuous in world coordinates (CameraTextureConfig, SurfaceProperties), Lambert lighting
// (CameraLightingConfig), exposure, Gaussian noise, 8-bit quantization. Not modelled: shadows,
// specular highlights, lens vignetting, rolling shutter; in a tunnel the outside seen through
// the portal is lit like the tunnel (the conditions hold for the whole image). Sub-pixel
// geometry (the contact wire beyond ~50 m) aliases into dashes: there is no anti-aliasing.
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/io/messages.h"
#include "raillomer/sim/scene.h"

namespace raillomer::sim {

struct CameraIntrinsics {
  int width = 640, height = 512;
  double fx = 450.0, fy = 450.0, cx = 319.5, cy = 255.5;  // pixels
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0;          // radial-tangential (OpenCV order)

  // Pixel of a point in C (z > 0), with distortion.
  Eigen::Vector2d project(const Eigen::Vector3d& p_c) const;
  // Unit ray in C through pixel (u, v) (inverts the distortion iteratively).
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv) const;
};

// Light levels are in gray levels per second of exposure for an albedo-1 surface: before noise
// and quantization a pixel is exposure_s * albedo * (sum of the irradiance terms), and a
// background or emissive pixel is exposure_s * radiance. The defaults give a well-exposed day
// image for day exposures of 2-3 ms (sky ~180-255, ballast ~60-90, sleepers ~95-140) and a dark
// night image at 20 ms whose near field is lit by the headlights.
struct CameraLightingConfig {
  // Day.
  double sun_azimuth_deg = 135.0;     // direction towards the sun in W, from east counter-clockwise
  double sun_elevation_deg = 40.0;
  double sun_irradiance = 90000.0;    // gray/s on a surface facing the sun
  double sky_irradiance = 30000.0;    // gray/s on an up-facing surface (hemispherical sky light)
  double sky_radiance_zenith = 90000.0;   // gray/s of the sky background straight up
  double sky_radiance_horizon = 110000.0; // gray/s at the horizon (haze is brighter)
  // Night and tunnels.
  double night_ambient = 100.0;       // gray/s (2 gray at 20 ms: sky glow, moonlight)
  double night_sky_radiance = 150.0;  // gray/s of the night sky background
  // Headlights: a cone along the optical axis from p_c_headlight, irradiance
  // headlight_intensity / d^2 (d >= headlight_min_distance_m), smoothly cut off at
  // CameraModelConfig::headlight_range_m. Default: ballast (albedo 0.35) 4 m ahead of a lamp
  // 0.7 m above the rails is ~90 gray at 20 ms, ~10 gray at 8 m; a wall facing it at 10 m ~60.
  double headlight_intensity = 1.2e6;       // gray/s * m^2 on the cone axis
  double headlight_half_angle_deg = 22.0;   // full intensity inside
  double headlight_edge_deg = 10.0;         // smooth fall-off to zero beyond the half angle
  double headlight_min_distance_m = 1.0;    // 1/d^2 is capped below this distance
  Eigen::Vector3d p_c_headlight = Eigen::Vector3d(0.0, 1.0, 0.0);  // m, 1 m below the camera
  // Tunnel lamps (Surface::kTunnelLamp): emissive, and point lights with 1/d^2 up to lamp_range_m.
  double lamp_radiance = 20000.0;     // gray/s of a lamp surface (saturates at 20 ms)
  double lamp_intensity = 8.0e5;      // gray/s * m^2: albedo 0.55 facing it at 6 m is ~200 gray at 20 ms
  double lamp_range_m = 25.0;         // smooth cut-off distance of a lamp's light
  double lamp_min_distance_m = 0.5;   // 1/d^2 is capped below this distance
  double lamp_cluster_radius_m = 1.5; // lamp triangles closer than this to a lamp belong to it
};

// Procedural texture: value noise (hashed lattice, trilinear with smoothstep) in world
// coordinates, `octaves` octaves with wavelengths texture_scale_m * 2^k (k = 0 finest), equal
// amplitudes. Octaves whose wavelength is below lod_full_px pixels fade out (to zero at
// lod_min_px) so distant texture does not alias into flicker.
struct CameraTextureConfig {
  int octaves = 3;
  // The normalized octave sum has a standard deviation of 0.108 (3 octaves, measured over 2e5
  // samples at random points);
  // dividing by it makes SurfaceProperties::texture_contrast the relative 1-sigma albedo change.
  double noise_sigma = 0.108;
  double max_excursion_sigma = 2.5;  // texture clipped at this many sigma (no negative albedo)
  double lod_min_px = 1.0;
  double lod_full_px = 2.5;
  double max_slant_factor = 8.0;     // footprint growth on grazing surfaces is capped at this
};

struct CameraModelConfig {
  double rate_hz = 10.0;
  CameraIntrinsics intrinsics;
  double exposure_s = 0.004;       // day; night (and tunnels) use night_exposure_s
  double night_exposure_s = 0.02;
  bool motion_blur = false;        // average blur_samples renders over the exposure
  int blur_samples = 5;
  double noise_sigma_day = 2.0;    // gray levels, 1-sigma
  double noise_sigma_night = 6.0;
  double headlight_range_m = 60.0; // night: lit near field
  double max_render_range_m = 300.0;
  int threads = 2;
  // Rendering internals.
  double near_clip_m = 0.1;        // triangles are clipped at this depth in C
  // The internal undistorted pinhole image covers the output's field of view plus this margin
  // (output pixels), so every output pixel maps inside it.
  double internal_margin_px = 2.0;
  // Each side of the internal image is at most this multiple of the output's (strong barrel
  // distortion would otherwise need a huge pinhole image); its focal length shrinks to fit.
  double max_internal_scale = 3.0;
  // Rays that no sampled triangle contains although the z-buffer is covered all around them
  // (sub-pixel geometry: ~2 % of a railway frame) are ray-cast exactly into the view when the
  // sampled depth is below this range, and beyond it take the z-buffer's interpolated depth and
  // the nearest sample's surface (a BVH cast per such ray would be the costliest part of the
  // image; at 40 m a pixel covers ~9 cm, so the interpolation error is below the LiDAR range
  // noise seen there in pixels). 0 never casts, a huge value always does.
  double exact_fallback_range_m = 15.0;
  CameraLightingConfig lighting;
  CameraTextureConfig texture;
};

struct RenderConditions {
  bool night = false;
  bool in_tunnel = false;
};

class CameraModel {
 public:
  // Throws ConfigError when the configuration is unusable (sizes, focal lengths, exposure,
  // threads, blur samples), naming the field and the expected range. Precomputes the
  // output-to-internal pixel map (one unproject() per pixel). Thread safety: render() and
  // depthMap() may be called concurrently (each call uses its own pooled buffers) and use
  // config().threads threads each.
  CameraModel(const CameraModelConfig& config, std::uint64_t seed);

  // Image at mid-exposure time t of the triangles in `view` (which must cover everything up to
  // max_render_range_m ahead). T_w_c(t) is the camera pose at time t. Day: sun + sky light;
  // night: dark, lit by the headlights (near field) and lamps; in a tunnel: lamps + headlights
  // whatever the time of day. Deterministic: the noise depends only on (seed, t).
  io::CameraImage render(double t, const RenderConditions& conditions, const SceneView& view,
                         const std::function<Eigen::Isometry3d(double)>& T_w_c) const;

  // Depth (m along the optical axis) of each pixel of the output (distorted) image at time t,
  // row-major: the z-buffer behind render(); 0 where nothing is hit.
  std::vector<float> depthMap(double t, const SceneView& view,
                              const std::function<Eigen::Isometry3d(double)>& T_w_c) const;

  const CameraModelConfig& config() const { return config_; }

  // Pinhole camera of the internal (undistorted) image: width, height, focal length (pixels) and
  // principal point; diagnostics and tests.
  struct InternalCamera {
    int width = 0, height = 0;
    double f = 0.0, cx = 0.0, cy = 0.0;
  };
  const InternalCamera& internalCamera() const;

  struct Precomputed;  // internal camera and the output-to-internal pixel map (camera_model.cc)

 private:
  CameraModelConfig config_;
  std::uint64_t seed_;
  std::shared_ptr<const Precomputed> pre_;
};

}  // namespace raillomer::sim
