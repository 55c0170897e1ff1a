#include "raillomer/sim/speed_profile.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace raillomer::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;
// Speeds below this are "stopped" when a phase requires the vehicle to stand still (m/s).
constexpr double kStandstillSpeedMps = 1e-9;
}  // namespace

SpeedProfile::SpeedProfile(const RunConfig& run) : run_(run) {
  double t = 0.0, s = run.start_m, v = run.start_speed_mps;
  auto add = [&](double duration, double dv, bool dwell, const std::string& label) {
    if (duration <= 0.0) return;
    Segment seg;
    seg.t0 = t;
    seg.duration = duration;
    seg.s0 = s;
    seg.v0 = v;
    seg.dv = dv;
    seg.dwell = dwell;
    seg.label = label;
    segments_.push_back(seg);
    t += duration;
    s += (v + 0.5 * dv) * duration;  // mean speed of a half-cosine blend is v0 + dv / 2
    v += dv;
  };
  auto blendDuration = [](double dv, double rate) { return kPi * std::abs(dv) / (2.0 * rate); };
  for (std::size_t i = 0; i < run.phases.size(); ++i) {
    const SpeedPhase& p = run.phases[i];
    switch (p.kind) {
      case SpeedPhase::Kind::kChangeSpeed: {
        if (p.rate_mps2 <= 0.0) throw SpeedProfileError(i, "the rate must be > 0 m/s^2");
        max_rate_ = std::max(max_rate_, p.rate_mps2);
        const double dv = p.speed_mps - v;
        add(blendDuration(dv, p.rate_mps2), dv, false, p.label);
        v = p.speed_mps;  // exact target (no accumulated rounding)
        break;
      }
      case SpeedPhase::Kind::kCruiseDistance:
        if (v <= kStandstillSpeedMps) {
          throw SpeedProfileError(i, "cannot cruise a distance while stopped (accelerate first)");
        }
        add(p.distance_m / v, 0.0, false, p.label);
        break;
      case SpeedPhase::Kind::kCruiseDuration:
        add(p.duration_s, 0.0, v <= kStandstillSpeedMps, p.label);
        break;
      case SpeedPhase::Kind::kDwell:
        if (v > kStandstillSpeedMps) {
          std::ostringstream m;
          m << "a dwell needs the vehicle stopped, but its speed is " << v << " m/s (brake to 0 first)";
          throw SpeedProfileError(i, m.str());
        }
        add(p.duration_s, 0.0, true, p.label);
        break;
      case SpeedPhase::Kind::kStopAt: {
        if (p.rate_mps2 <= 0.0) throw SpeedProfileError(i, "the rate must be > 0 m/s^2");
        if (v <= kStandstillSpeedMps) throw SpeedProfileError(i, "cannot run to a stop while stopped");
        max_rate_ = std::max(max_rate_, p.rate_mps2);
        const double brake_t = blendDuration(v, p.rate_mps2);
        const double brake_d = 0.5 * v * brake_t;
        const double cruise_d = p.stop_at_m - s - brake_d;
        if (cruise_d < 0.0) {
          std::ostringstream m;
          m << "cannot stop at " << p.label << " (chainage " << p.stop_at_m << " m): the vehicle is at "
            << s << " m at " << v << " m/s and needs " << brake_d << " m to brake at " << p.rate_mps2
            << " m/s^2";
          throw SpeedProfileError(i, m.str());
        }
        add(cruise_d / v, 0.0, false, p.label);
        add(brake_t, -v, false, p.label);
        s = p.stop_at_m;  // exact stop chainage
        v = 0.0;
        break;
      }
    }
  }
  duration_ = t;
  if (segments_.empty()) throw SpeedProfileError(0, "the run has no phase of positive duration");
}

const SpeedProfile::Segment& SpeedProfile::segmentAt(double t) const {
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                             [](double v, const Segment& seg) { return v < seg.t0; });
  if (it == segments_.begin()) return segments_.front();
  return *(it - 1);
}

double SpeedProfile::endChainage() const {
  const Segment& last = segments_.back();
  return last.s0 + (last.v0 + 0.5 * last.dv) * last.duration;
}

double SpeedProfile::chainage(double t) const {
  if (t <= 0.0) return run_.start_m + run_.start_speed_mps * t;
  if (t >= duration_) {
    const Segment& last = segments_.back();
    return endChainage() + (last.v0 + last.dv) * (t - duration_);
  }
  const Segment& seg = segmentAt(t);
  const double tau = t - seg.t0;
  if (seg.dv == 0.0) return seg.s0 + seg.v0 * tau;
  const double w = kPi / seg.duration;
  return seg.s0 + seg.v0 * tau + 0.5 * seg.dv * (tau - std::sin(w * tau) / w);
}

double SpeedProfile::speed(double t) const {
  if (t <= 0.0) return run_.start_speed_mps;
  if (t >= duration_) return segments_.back().v0 + segments_.back().dv;
  const Segment& seg = segmentAt(t);
  if (seg.dv == 0.0) return seg.v0;
  const double tau = t - seg.t0;
  return seg.v0 + 0.5 * seg.dv * (1.0 - std::cos(kPi * tau / seg.duration));
}

double SpeedProfile::acceleration(double t) const {
  if (t <= 0.0 || t >= duration_) return 0.0;
  const Segment& seg = segmentAt(t);
  if (seg.dv == 0.0) return 0.0;
  const double w = kPi / seg.duration;
  return 0.5 * seg.dv * w * std::sin(w * (t - seg.t0));
}

std::vector<SpeedProfile::Stop> SpeedProfile::stops() const {
  std::vector<Stop> out;
  for (const Segment& seg : segments_) {
    if (!seg.dwell) continue;
    Stop st;
    st.t_begin = seg.t0;
    st.t_end = seg.t0 + seg.duration;
    st.at_m = seg.s0;
    st.label = seg.label;
    out.push_back(st);
  }
  return out;
}

}  // namespace raillomer::sim
