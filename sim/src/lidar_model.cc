// The Livox-Horizon-like LiDAR model (issue 5): scan pattern, noise, reflectivity-limited range,
// per-point poses of the moving sensor, multi-threaded ray casting into a SceneView.
#include "raillomer/sim/lidar_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "raillomer/sim/config_error.h"
#include "raillomer/sim/random.h"

namespace raillomer::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
// Reflectivity at which LidarModelConfig::max_range_10pct_m is specified (the "10 %" in its name).
constexpr double kReferenceReflectivity = 0.1;
// A time within this fraction of a slot period from a slot time counts as that slot (absorbs the
// rounding of t_start = i * frame_length, ~1e-12 slot, without ever merging two slots).
constexpr double kSlotSnap = 1e-6;
// Emitter phase offsets: emitter e starts prism 1 at e * golden angle and prism 2 at e * 2 *
// golden angle, so no two emitters trace the same curve of their band at the same time.
constexpr double kGoldenAngleRad = 2.399963229728653;
// Stream id of the per-slot noise (independent of any other user of the seed).
constexpr std::uint64_t kNoiseStream = 0x4C69444152ULL;  // "LiDAR"

constexpr std::uint64_t kGolden64 = 0x9E3779B97F4A7C15ULL;

// SplitMix64 output for counter n: a counter-based generator, so the draws of slot k are a pure
// function of (seed, k) whatever the order or thread that evaluates them.
inline std::uint64_t splitMix(std::uint64_t seed, std::uint64_t n) {
  std::uint64_t z = seed + kGolden64 * (n + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
// Uniform in (0, 1] from 53 bits (never 0, so log() is finite).
inline double unitOpenLow(std::uint64_t h) {
  return static_cast<double>((h >> 11) + 1) * (1.0 / 9007199254740992.0);
}
// Two independent standard normals (Box-Muller) from two hashes.
inline void normalPair(std::uint64_t h1, std::uint64_t h2, double* n1, double* n2) {
  const double r = std::sqrt(-2.0 * std::log(unitOpenLow(h1)));
  const double a = 2.0 * kPi * unitOpenLow(h2);
  *n1 = r * std::cos(a);
  *n2 = r * std::sin(a);
}

// The elliptical-grid mapping from the unit disk onto the square [-1, 1]^2 (inverse of
// x sqrt(1 - y^2 / 2), y sqrt(1 - x^2 / 2)): smooth, the disk boundary goes to the square's
// boundary, so a rosette filling the disk fills the whole rectangular band.
inline void diskToSquare(double u, double v, double* x, double* y) {
  const double two_sqrt2 = 2.0 * std::sqrt(2.0);
  const double a = 2.0 + u * u - v * v;
  const double b = 2.0 - u * u + v * v;
  *x = 0.5 * std::sqrt(std::max(0.0, a + two_sqrt2 * u)) - 0.5 * std::sqrt(std::max(0.0, a - two_sqrt2 * u));
  *y = 0.5 * std::sqrt(std::max(0.0, b + two_sqrt2 * v)) - 0.5 * std::sqrt(std::max(0.0, b - two_sqrt2 * v));
  *x = std::clamp(*x, -1.0, 1.0);
  *y = std::clamp(*y, -1.0, 1.0);
}

// Fractional part of a number of cycles, as a phase in [0, 2 pi): keeps sin/cos arguments small
// on long runs.
inline double cyclePhase(double cycles) { return 2.0 * kPi * (cycles - std::floor(cycles)); }

template <typename T>
std::string str(const T& v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void require(bool ok, const char* key, const std::string& expected, double got) {
  if (!ok) {
    throw ConfigError(std::string("LidarModelConfig.") + key + ": expected " + expected + ", got " + str(got));
  }
}

void validate(const LidarModelConfig& c) {
  require(c.rate_hz > 0.0 && std::isfinite(c.rate_hz), "rate_hz", "a frame rate > 0 Hz", c.rate_hz);
  require(c.points_per_second > 0.0 && std::isfinite(c.points_per_second), "points_per_second",
          "a slot rate > 0 per second", c.points_per_second);
  require(c.points_per_second / c.rate_hz >= 1.0, "points_per_second", "at least rate_hz (one slot per frame)",
          c.points_per_second);
  require(c.fov_horizontal_deg > 0.0 && c.fov_horizontal_deg < 180.0, "fov_horizontal_deg",
          "an angle in (0, 180) deg", c.fov_horizontal_deg);
  require(c.fov_vertical_deg > 0.0 && c.fov_vertical_deg < 180.0, "fov_vertical_deg", "an angle in (0, 180) deg",
          c.fov_vertical_deg);
  require(c.range_noise_m >= 0.0, "range_noise_m", "a 1-sigma >= 0 m", c.range_noise_m);
  require(c.angular_noise_deg >= 0.0, "angular_noise_deg", "a 1-sigma >= 0 deg", c.angular_noise_deg);
  require(c.min_range_m >= 0.0, "min_range_m", "a range >= 0 m", c.min_range_m);
  require(c.max_range_10pct_m > 0.0, "max_range_10pct_m", "a range > 0 m", c.max_range_10pct_m);
  require(c.max_range_cap_m > c.min_range_m, "max_range_cap_m", "a range > min_range_m", c.max_range_cap_m);
  require(c.threads >= 1, "threads", "at least 1 thread", c.threads);
  require(c.emitters >= 1, "emitters", "at least 1 emitter", c.emitters);
  require(c.prism_rate1_hz != 0.0 && c.prism_rate2_hz != 0.0 && c.prism_rate1_hz != c.prism_rate2_hz,
          "prism_rate1_hz", "two different non-zero prism rates", c.prism_rate1_hz);
  require(c.prism_amplitude1 > 0.0 && c.prism_amplitude1 < 1.0, "prism_amplitude1", "a share in (0, 1)",
          c.prism_amplitude1);
  require(c.pose_sample_interval_s >= 0.0, "pose_sample_interval_s", "an interval >= 0 s (0 = every slot)",
          c.pose_sample_interval_s);
}

// Largest rotation between two pose samples interpolated by normalized lerp instead of slerp:
// nlerp's rotation deviates from slerp's by at most 0.004 theta^3 (4e-9 rad at theta = 0.01 rad,
// evaluated numerically), while slerp costs an acos and three sines per point. At 1 ms sampling
// 0.01 rad is a rotation rate of 10 rad/s.
constexpr double kNlerpMaxStepRad = 0.01;

struct PoseSample {
  Eigen::Quaterniond q_w_l;
  Eigen::Vector3d p_w_l;
  bool nlerp_ok = false;  // interpolation towards the next sample may use nlerp
};

}  // namespace

LidarModel::LidarModel(const LidarModelConfig& config, std::uint64_t seed)
    : config_(config), seed_(seed), noise_seed_(streamSeed(seed, kNoiseStream)) {
  validate(config_);
  slots_per_frame_ = static_cast<std::uint64_t>(std::llround(config_.points_per_second / config_.rate_hz));
}

std::uint64_t LidarModel::firstSlotAtOrAfter(double t) const {
  const double x = t * config_.points_per_second;
  if (!(x > 0.0)) return 0;
  return static_cast<std::uint64_t>(std::ceil(x - kSlotSnap));
}

double LidarModel::maxRange(double rho_eff) const {
  if (!(rho_eff > 0.0)) return 0.0;
  return std::min(config_.max_range_cap_m, config_.max_range_10pct_m * std::sqrt(rho_eff / kReferenceReflectivity));
}

Eigen::Vector3d LidarModel::patternDirection(std::uint64_t k) const {
  // Emitter e scans with two counter-rotating prisms: the deflection is the sum of two rotating
  // vectors a1 [cos p1, sin p1] + a2 [cos p2, sin p2] (a Risley pair: a rosette filling the unit
  // disk for a1 + a2 = 1), mapped onto the square, then onto emitter e's band of the FoV.
  const std::uint64_t n_emitters = static_cast<std::uint64_t>(config_.emitters);
  const std::uint64_t e = k % n_emitters;
  const double t = slotTime(k);
  const double ed = static_cast<double>(e);
  const double p1 = cyclePhase(config_.prism_rate1_hz * t) + ed * kGoldenAngleRad;
  const double p2 = cyclePhase(config_.prism_rate2_hz * t) + 2.0 * ed * kGoldenAngleRad;
  const double a1 = config_.prism_amplitude1, a2 = 1.0 - config_.prism_amplitude1;
  const double u = a1 * std::cos(p1) + a2 * std::cos(p2);
  const double v = a1 * std::sin(p1) + a2 * std::sin(p2);
  double x = 0.0, y = 0.0;
  diskToSquare(u, v, &x, &y);
  // Band of emitter e: [-1 + 2e/E, -1 + 2(e+1)/E] of the normalized vertical FoV.
  const double w = std::clamp((2.0 * ed + 1.0 + y) / static_cast<double>(n_emitters) - 1.0, -1.0, 1.0);
  const double az = x * 0.5 * config_.fov_horizontal_deg * kDegToRad;
  const double el = w * 0.5 * config_.fov_vertical_deg * kDegToRad;
  const double ce = std::cos(el);
  return Eigen::Vector3d(ce * std::cos(az), ce * std::sin(az), std::sin(el));
}

io::LidarFrame LidarModel::frame(double t_start, const SceneView& view,
                                 const std::function<Eigen::Isometry3d(double)>& T_w_l) const {
  const double duration = 1.0 / config_.rate_hz;
  const std::uint64_t k0 = firstSlotAtOrAfter(t_start);
  const std::uint64_t k_end = std::max(k0, firstSlotAtOrAfter(t_start + duration));
  const std::size_t n = static_cast<std::size_t>(k_end - k0);

  io::LidarFrame out;
  out.t = slotTime(k0);
  out.duration_s = duration;
  if (n == 0) return out;

  // Sparse poses, every `stride` slots from k0 (evaluated here, in the calling thread, so T_w_l
  // need not be thread-safe), then interpolated per slot.
  const std::size_t stride = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::llround(config_.pose_sample_interval_s * config_.points_per_second)));
  const std::size_t n_samples = (n - 1) / stride + 2;  // one past the last slot, for interpolation
  std::vector<PoseSample> poses(n_samples);
  for (std::size_t j = 0; j < n_samples; ++j) {
    const Eigen::Isometry3d T = T_w_l(slotTime(k0 + j * stride));
    poses[j].q_w_l = Eigen::Quaterniond(T.rotation()).normalized();
    poses[j].p_w_l = T.translation();
  }
  for (std::size_t j = 0; j + 1 < n_samples; ++j) {
    // Same hemisphere (q and -q are the same rotation), then the cheap normalized lerp where the
    // step is small enough for it to equal the slerp.
    if (poses[j].q_w_l.coeffs().dot(poses[j + 1].q_w_l.coeffs()) < 0.0) {
      poses[j + 1].q_w_l.coeffs() = -poses[j + 1].q_w_l.coeffs();
    }
    poses[j].nlerp_ok = poses[j].q_w_l.angularDistance(poses[j + 1].q_w_l) < kNlerpMaxStepRad;
  }

  const double sigma_ang = config_.angular_noise_deg * kDegToRad;
  const double sigma_range = config_.range_noise_m;
  const double cast_max = config_.max_range_cap_m;
  std::vector<io::LidarPoint> slot_points(n);
  std::vector<unsigned char> slot_valid(n, 0);

  auto work = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint64_t k = k0 + i;
      const Eigen::Vector3d d_l = patternDirection(k);

      // Noise of slot k: four hashed uniforms -> four normals (two angular, one range, one spare).
      double n_az = 0.0, n_el = 0.0, n_range = 0.0, n_spare = 0.0;
      normalPair(splitMix(noise_seed_, 4 * k), splitMix(noise_seed_, 4 * k + 1), &n_az, &n_el);
      normalPair(splitMix(noise_seed_, 4 * k + 2), splitMix(noise_seed_, 4 * k + 3), &n_range, &n_spare);

      // True beam: the nominal direction tilted by the angular noise along its azimuth and
      // elevation tangents (small-angle, exact to O(sigma^2) ~ 1e-6 rad).
      const double horiz = std::hypot(d_l.x(), d_l.y());
      const Eigen::Vector3d e_az(-d_l.y() / horiz, d_l.x() / horiz, 0.0);
      const Eigen::Vector3d e_el = d_l.cross(e_az);
      const Eigen::Vector3d d_true_l = (d_l + sigma_ang * (n_az * e_az + n_el * e_el)).normalized();

      // Pose at the slot's time.
      const std::size_t j = i / stride, r = i % stride;
      Eigen::Quaterniond q_w_l;
      Eigen::Vector3d p_w_l;
      if (r == 0) {
        q_w_l = poses[j].q_w_l;
        p_w_l = poses[j].p_w_l;
      } else {
        const double alpha = static_cast<double>(r) / static_cast<double>(stride);
        if (poses[j].nlerp_ok) {
          q_w_l.coeffs() = (1.0 - alpha) * poses[j].q_w_l.coeffs() + alpha * poses[j + 1].q_w_l.coeffs();
          q_w_l.normalize();
        } else {
          q_w_l = poses[j].q_w_l.slerp(alpha, poses[j + 1].q_w_l);
        }
        p_w_l = (1.0 - alpha) * poses[j].p_w_l + alpha * poses[j + 1].p_w_l;
      }
      const Eigen::Vector3d dir_w = (q_w_l * d_true_l).normalized();

      RayHit hit;
      if (!view.castRay(p_w_l, dir_w, cast_max, &hit)) continue;
      const double cos_incidence = std::max(0.0, -hit.normal_w.dot(dir_w));
      const double rho_eff = static_cast<double>(surfaceProperties(hit.surface).reflectivity) * cos_incidence;
      if (hit.range_m > maxRange(rho_eff)) continue;  // echo too weak
      const double range_meas = hit.range_m + sigma_range * n_range;
      if (range_meas < config_.min_range_m) continue;  // receiver blanking (near blind zone)

      io::LidarPoint& p = slot_points[i];
      const Eigen::Vector3d p_l = range_meas * d_l;
      p.x = static_cast<float>(p_l.x());
      p.y = static_cast<float>(p_l.y());
      p.z = static_cast<float>(p_l.z());
      p.intensity = static_cast<float>(std::clamp(255.0 * rho_eff, 0.0, 255.0));
      p.time_offset_s = static_cast<float>(static_cast<double>(i) / config_.points_per_second);
      slot_valid[i] = 1;
    }
  };

  const std::size_t n_threads = std::min<std::size_t>(static_cast<std::size_t>(config_.threads), n);
  if (n_threads <= 1) {
    work(0, n);
  } else {
    std::vector<std::thread> pool;
    pool.reserve(n_threads - 1);
    const std::size_t chunk = (n + n_threads - 1) / n_threads;
    for (std::size_t t = 1; t < n_threads; ++t) {
      const std::size_t b = std::min(n, t * chunk), e = std::min(n, (t + 1) * chunk);
      pool.emplace_back(work, b, e);
    }
    work(0, std::min(n, chunk));
    for (std::thread& th : pool) th.join();
  }

  std::size_t n_valid = 0;
  for (unsigned char v : slot_valid) n_valid += v;
  out.points.reserve(n_valid);
  for (std::size_t i = 0; i < n; ++i) {
    if (slot_valid[i]) out.points.push_back(slot_points[i]);
  }
  return out;
}

}  // namespace raillomer::sim
