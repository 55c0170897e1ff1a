#include "raillomer/io/gap_bridge.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

namespace raillomer::io {
namespace {

void validate(const GapBridgeOptions& o) {
  if (!(o.step_s > 0.0) || !std::isfinite(o.step_s))
    throw std::invalid_argument("gap bridge: step_s must be a finite time > 0 s, got " + std::to_string(o.step_s));
  if (o.slope_samples < 2)
    throw std::invalid_argument("gap bridge: slope_samples must be >= 2, got " + std::to_string(o.slope_samples));
  if (!(o.max_step_s >= o.step_s) || !std::isfinite(o.max_step_s))
    throw std::invalid_argument("gap bridge: max_step_s must be finite and >= step_s (" + std::to_string(o.step_s) +
                                " s), got " + std::to_string(o.max_step_s));
}

// Samples as (t, value vector) through get/set, so that IMU (6 channels) and odometer (1)
// share the bridge.
template <typename Sample, int N, typename Get, typename Make, typename Linear>
std::vector<Sample> bridge(const std::vector<Sample>& in, const GapBridgeOptions& o, GapBridgeReport* report, Get get,
                           Make make, Linear linear_channel) {
  using Vec = Eigen::Matrix<double, N, 1>;
  validate(o);
  for (std::size_t i = 1; i < in.size(); ++i) {
    if (!(in[i].t > in[i - 1].t))
      throw std::invalid_argument("gap bridge: sample " + std::to_string(i) + " at t = " + std::to_string(in[i].t) +
                                  " s does not follow sample " + std::to_string(i - 1) + " at t = " +
                                  std::to_string(in[i - 1].t) + " s");
  }
  GapBridgeReport rep;
  std::vector<Sample> out;
  out.reserve(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    out.push_back(in[i]);
    if (i + 1 == in.size()) break;
    const double t0 = in[i].t, t1 = in[i + 1].t, h = t1 - t0;
    if (h <= o.max_step_s) continue;
    const Vec y0 = get(in[i]), y1 = get(in[i + 1]);
    const Vec secant = (y1 - y0) / h;
    // End slopes: least-squares lines through the end sample and its measured neighbours on
    // that side (up to slope_samples, stopping at another gap); the secant where a side has only
    // the end sample.
    auto slope = [&](std::size_t end, int dir) -> Vec {
      std::vector<std::size_t> idx{end};
      for (int j = 1; j < o.slope_samples; ++j) {
        const long q = static_cast<long>(end) + dir * j;
        if (q < 0 || q >= static_cast<long>(in.size())) break;
        const std::size_t prev = idx.back();
        if (std::abs(in[static_cast<std::size_t>(q)].t - in[prev].t) > o.max_step_s) break;
        idx.push_back(static_cast<std::size_t>(q));
      }
      if (idx.size() < 2) return secant;
      double tm = 0.0;
      Vec ym = Vec::Zero();
      for (std::size_t q : idx) {
        tm += in[q].t;
        ym += get(in[q]);
      }
      tm /= static_cast<double>(idx.size());
      ym /= static_cast<double>(idx.size());
      double stt = 0.0;
      Vec sty = Vec::Zero();
      for (std::size_t q : idx) {
        stt += (in[q].t - tm) * (in[q].t - tm);
        sty += (in[q].t - tm) * (get(in[q]) - ym);
      }
      return sty / stt;
    };
    const Vec m0 = slope(i, -1);
    const Vec m1 = slope(i + 1, +1);
    const int pieces = static_cast<int>(std::ceil(h / o.step_s - 1e-9));
    for (int k = 1; k < pieces; ++k) {
      const double s = static_cast<double>(k) / pieces;
      const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s);
      const double h01 = s * s * (3 - 2 * s), h11 = s * s * (s - 1);
      Vec y = h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1;
      for (int c = 0; c < N; ++c)
        if (linear_channel(c)) y(c) = (1 - s) * y0(c) + s * y1(c);
      out.push_back(make(t0 + s * h, y));
      ++rep.samples_added;
    }
    ++rep.gaps;
    rep.bridged_s += h;
  }
  if (report) *report = rep;
  return out;
}

}  // namespace

std::vector<ImuSample> bridgeImuGaps(const std::vector<ImuSample>& samples, const GapBridgeOptions& options,
                                     GapBridgeReport* report) {
  return bridge<ImuSample, 6>(
      samples, options, report,
      [](const ImuSample& s) {
        Eigen::Matrix<double, 6, 1> v;
        v << s.gyro_b, s.accel_b;
        return v;
      },
      [](double t, const Eigen::Matrix<double, 6, 1>& v) {
        ImuSample s;
        s.t = t;
        s.gyro_b = v.head<3>();
        s.accel_b = v.tail<3>();
        return s;
      },
      [&](int c) { return c >= 3 && !options.hermite_accel; });
}

std::vector<OdometerSample> bridgeOdometerGaps(const std::vector<OdometerSample>& samples,
                                               const GapBridgeOptions& options, GapBridgeReport* report) {
  return bridge<OdometerSample, 1>(
      samples, options, report, [](const OdometerSample& s) { return Eigen::Matrix<double, 1, 1>(s.speed); },
      [](double t, const Eigen::Matrix<double, 1, 1>& v) {
        OdometerSample s;
        s.t = t;
        s.speed = v(0);
        return s;
      },
      [](int) { return false; });
}

}  // namespace raillomer::io
