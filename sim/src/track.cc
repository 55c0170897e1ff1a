#include "raillomer/sim/track.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "raillomer/sim/random.h"

namespace raillomer::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;
// Largest heading change integrated by one 8-point Gauss-Legendre panel: the integrand
// cos/sin(quadratic phase) is then resolved to ~1e-16 relative (error ~ dpsi^16 / 16!).
constexpr double kMaxPanelHeadingChangeRad = 0.5;
// 8-point Gauss-Legendre nodes and weights on [-1, 1].
constexpr double kGlNodes[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                0.7966664774136267,  0.9602898564975363};
constexpr double kGlWeights[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                  0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                  0.2223810344533745, 0.1012285362903763};
// Random-stream ids (see random.h) of the track's own draws.
constexpr std::uint64_t kStreamIrregularity = 100;
}  // namespace

Track::Track(const TrackConfig& config, unsigned long long seed) : config_(config) {
  if (config.horizontal.empty()) throw std::invalid_argument("the horizontal alignment has no elements");
  // Horizontal alignment -> segments with linear curvature and cant.
  double s = 0.0;
  auto push = [&](double length, double k0, double k1, double c0, double c1) {
    if (length <= 0.0) return;
    PlanSegment seg;
    seg.s0 = s;
    seg.length = length;
    seg.kappa0 = k0;
    seg.dkappa = (k1 - k0) / length;
    seg.cant0 = c0;
    seg.dcant = (c1 - c0) / length;
    segments_.push_back(seg);
    s += length;
  };
  for (const HorizontalElement& e : config.horizontal) {
    if (e.kind == HorizontalElement::Kind::kStraight) {
      push(e.length_m, 0.0, 0.0, 0.0, 0.0);
    } else {
      const double k = e.direction / e.radius_m;
      const double c = e.direction * e.cant_m;
      push(e.transition_in_m, 0.0, k, 0.0, c);
      push(e.length_m, k, k, c, c);
      push(e.transition_out_m, k, 0.0, c, 0.0);
    }
  }
  length_ = s;
  // Chain the start position and heading of each segment.
  Eigen::Vector2d xy = config.start_w.head<2>();
  double psi = config.start_heading_rad;
  double cant_integral = 0.0;
  for (PlanSegment& seg : segments_) {
    seg.xy0 = xy;
    seg.psi0 = psi;
    seg.cant_integral0 = cant_integral;
    cant_integral += seg.cant0 * seg.length + 0.5 * seg.dcant * seg.length * seg.length;
    xy = integrateSegment(seg, seg.length);
    psi = seg.psi0 + seg.kappa0 * seg.length + 0.5 * seg.dkappa * seg.length * seg.length;
  }

  // Vertical profile.
  VerticalPiece first;
  first.s0 = 0.0;
  first.z0 = config.start_w.z();
  first.g0 = config.start_grade;
  vertical_.push_back(first);
  double last_end = -std::numeric_limits<double>::infinity();
  for (const GradeChange& g : config.grade_changes) {
    const double a = g.at_m - 0.5 * g.curve_length_m;
    const double b = g.at_m + 0.5 * g.curve_length_m;
    if (a < last_end) {
      throw std::invalid_argument("vertical curve at chainage " + std::to_string(g.at_m) +
                                  " m overlaps the previous one (grade changes must be in "
                                  "increasing chainage, vertical curves must not overlap)");
    }
    const VerticalPiece& prev = vertical_.back();
    const double u = a - prev.s0;
    VerticalPiece curve;
    curve.s0 = a;
    curve.z0 = prev.z0 + prev.g0 * u + 0.5 * prev.c * u * u;
    curve.g0 = prev.g0 + prev.c * u;
    curve.c = (g.grade - curve.g0) / g.curve_length_m;
    vertical_.push_back(curve);
    const double L = g.curve_length_m;
    VerticalPiece after;
    after.s0 = b;
    after.z0 = curve.z0 + curve.g0 * L + 0.5 * curve.c * L * L;
    after.g0 = g.grade;
    vertical_.push_back(after);
    last_end = b;
  }

  // Irregularities: sums of sinusoids with log-uniform wavelengths and uniform phases; equal
  // amplitudes a with RMS a * sqrt(n / 2) equal to the configured RMS.
  Random rng(streamSeed(seed, kStreamIrregularity));
  const IrregularityConfig& irr = config.irregularity;
  auto makeWaves = [&](double rms) {
    std::vector<Wave> waves;
    const int n = std::max(1, irr.components);
    const double amplitude = rms * std::sqrt(2.0 / n);
    for (int i = 0; i < n; ++i) {
      const double lambda = irr.wavelength_min_m *
                            std::pow(irr.wavelength_max_m / irr.wavelength_min_m, rng.uniform());
      Wave w;
      w.k = 2.0 * kPi / lambda;
      w.phase = rng.uniform(0.0, 2.0 * kPi);
      w.amplitude = amplitude;
      if (rms > 0.0) waves.push_back(w);
    }
    return waves;
  };
  vertical_waves_ = makeWaves(irr.vertical_rms_m);
  lateral_waves_ = makeWaves(irr.lateral_rms_m);
  cross_level_waves_ = makeWaves(irr.cross_level_rms_m);
}

const Track::PlanSegment& Track::segmentAt(double s) const {
  auto it = std::upper_bound(segments_.begin(), segments_.end(), s,
                             [](double v, const PlanSegment& seg) { return v < seg.s0; });
  if (it == segments_.begin()) return segments_.front();
  return *(it - 1);
}

const Track::VerticalPiece& Track::pieceAt(double s) const {
  auto it = std::upper_bound(vertical_.begin(), vertical_.end(), s,
                             [](double v, const VerticalPiece& p) { return v < p.s0; });
  if (it == vertical_.begin()) return vertical_.front();
  return *(it - 1);
}

Eigen::Vector2d Track::integrateSegment(const PlanSegment& seg, double u) {
  const double psi0 = seg.psi0;
  if (seg.dkappa == 0.0) {
    if (seg.kappa0 == 0.0) return seg.xy0 + u * Eigen::Vector2d(std::cos(psi0), std::sin(psi0));
    // Circular arc: chord 2 sin(k u / 2) / k along the mean heading (no cancellation for large R).
    const double half = 0.5 * seg.kappa0 * u;
    const double chord = (half == 0.0) ? u : 2.0 * std::sin(half) / seg.kappa0;
    return seg.xy0 + chord * Eigen::Vector2d(std::cos(psi0 + half), std::sin(psi0 + half));
  }
  // Clothoid: Gauss-Legendre panels over [0, u] of int (cos psi, sin psi).
  const double turn = std::abs(seg.kappa0 * u) + std::abs(0.5 * seg.dkappa * u * u);
  const int panels = 1 + static_cast<int>(turn / kMaxPanelHeadingChangeRad);
  const double h = u / panels;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int p = 0; p < panels; ++p) {
    const double mid = (p + 0.5) * h;
    for (int i = 0; i < 8; ++i) {
      const double x = mid + 0.5 * h * kGlNodes[i];
      const double psi = psi0 + seg.kappa0 * x + 0.5 * seg.dkappa * x * x;
      sum += kGlWeights[i] * Eigen::Vector2d(std::cos(psi), std::sin(psi));
    }
  }
  return seg.xy0 + 0.5 * h * sum;
}

Eigen::Vector2d Track::planPosition(double s) const {
  const PlanSegment& seg = segmentAt(s);
  return integrateSegment(seg, s - seg.s0);
}

double Track::heading(double s) const {
  const PlanSegment& seg = segmentAt(s);
  const double u = s - seg.s0;
  return seg.psi0 + seg.kappa0 * u + 0.5 * seg.dkappa * u * u;
}

double Track::curvature(double s) const {
  const PlanSegment& seg = segmentAt(s);
  const double u = std::clamp(s - seg.s0, 0.0, seg.length);
  return seg.kappa0 + seg.dkappa * u;
}

double Track::cant(double s) const {
  const PlanSegment& seg = segmentAt(s);
  const double u = std::clamp(s - seg.s0, 0.0, seg.length);
  return seg.cant0 + seg.dcant * u;
}

double Track::cantRoll(double s) const { return -std::asin(cant(s) / config_.rail_head_distance_m); }

double Track::cantIntegral(double s) const {
  const PlanSegment& seg = segmentAt(s);
  const double u = s - seg.s0;
  if (u < 0.0) return seg.cant_integral0 + seg.cant0 * u;  // before the start: constant cant
  if (u > seg.length) {                                   // after the end: constant cant
    const double end_cant = seg.cant0 + seg.dcant * seg.length;
    return seg.cant_integral0 + seg.cant0 * seg.length + 0.5 * seg.dcant * seg.length * seg.length +
           end_cant * (u - seg.length);
  }
  return seg.cant_integral0 + seg.cant0 * u + 0.5 * seg.dcant * u * u;
}

double Track::meanCant(double s, double half_length) const {
  if (half_length <= 0.0) return cant(s);
  return (cantIntegral(s + half_length) - cantIntegral(s - half_length)) / (2.0 * half_length);
}

double Track::chordGrade(double s, double half_length) const {
  if (half_length <= 0.0) return grade(s);
  return (elevation(s + half_length) - elevation(s - half_length)) / (2.0 * half_length);
}

double Track::elevation(double s) const {
  const VerticalPiece& p = pieceAt(s);
  const double u = s - p.s0;
  return p.z0 + p.g0 * u + 0.5 * p.c * u * u;
}

double Track::grade(double s) const {
  const VerticalPiece& p = pieceAt(s);
  return p.g0 + p.c * (s - p.s0);
}

double Track::verticalCurvature(double s) const { return pieceAt(s).c; }

Eigen::Vector3d Track::centreline(double s) const {
  const Eigen::Vector2d xy = planPosition(s);
  return Eigen::Vector3d(xy.x(), xy.y(), elevation(s));
}

Eigen::Matrix3d Track::frame(double s) const {
  return (Eigen::AngleAxisd(heading(s), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(-std::atan(grade(s)), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(cantRoll(s), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d Track::railHead(double s, RailSide side) const {
  const double y = (side == RailSide::kLeft ? 0.5 : -0.5) * config_.rail_head_distance_m;
  return centreline(s) + frame(s) * Eigen::Vector3d(0.0, y, 0.0);
}

double Track::sumWaves(const std::vector<Wave>& waves, double s) {
  double sum = 0.0;
  for (const Wave& w : waves) sum += w.amplitude * std::sin(w.k * s + w.phase);
  return sum;
}

double Track::jointDip(double s) const {
  const RailJointConfig& j = config_.joints;
  if (!j.enabled || j.dip_m == 0.0) return 0.0;
  // Nearest joint only: the next one is spacing / width (~80) half-widths away, exp(-6400) = 0.
  const double d = s - std::round(s / j.spacing_m) * j.spacing_m;
  const double x = d / j.width_m;
  return -j.dip_m * std::exp(-x * x);
}

Eigen::Vector3d Track::irregularity(double s) const {
  return Eigen::Vector3d(sumWaves(lateral_waves_, s), sumWaves(vertical_waves_, s) + jointDip(s),
                         sumWaves(cross_level_waves_, s) / config_.rail_head_distance_m);
}

Eigen::Vector3d Track::railHeadActual(double s, RailSide side) const {
  const Eigen::Vector3d irr = irregularity(s);
  const double y = (side == RailSide::kLeft ? 0.5 : -0.5) * config_.rail_head_distance_m;
  const Eigen::Vector3d local =
      Eigen::AngleAxisd(irr.z(), Eigen::Vector3d::UnitX()) * Eigen::Vector3d(0.0, y, 0.0) +
      Eigen::Vector3d(0.0, irr.x(), irr.y());
  return centreline(s) + frame(s) * local;
}

bool Track::inTunnel(double s) const {
  for (const ChainageInterval& t : config_.tunnels) {
    if (s >= t.from_m && s <= t.to_m) return true;
  }
  return false;
}

double Track::distanceToPortal(double s) const {
  double best = std::numeric_limits<double>::infinity();
  for (const ChainageInterval& t : config_.tunnels) {
    best = std::min({best, std::abs(s - t.from_m), std::abs(s - t.to_m)});
  }
  return best;
}

bool Track::onBridge(double s) const {
  for (const ChainageInterval& b : config_.bridges) {
    if (s >= b.from_m && s <= b.to_m) return true;
  }
  return false;
}

const Station* Track::findStation(const std::string& name) const {
  for (const Station& st : config_.stations) {
    if (st.name == name) return &st;
  }
  return nullptr;
}

}  // namespace raillomer::sim
