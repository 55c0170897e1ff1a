#include "raillomer/pipeline/registration_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <variant>

#include <Eigen/Eigenvalues>

#include "raillomer/graph/so3.h"
#include "raillomer/graph/thread_pool.h"
#include "raillomer/lidar/correspondence.h"
#include "raillomer/lidar/deskew.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/local_map.h"
#include "raillomer/lidar/preprocess.h"
#include "raillomer/lidar/registration.h"
#include "raillomer/sim/simulated_stream.h"

namespace raillomer::pipeline {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Step of the true body motion given to the deskew (s): the simulator's own pose sampling
// (LidarModelConfig::pose_sample_interval_s), far finer than the 0.1 s frame.
constexpr double kMotionStepS = 1e-3;

// One registered frame.
struct FrameRecord {
  double t = 0.0;
  bool ok = false;
  double plane_features = 0.0, matched_planes = 0.0, matched_edges = 0.0, too_far = 0.0, grazing = 0.0;
  double translation_m = 0.0, tilt_deg = 0.0, yaw_deg = 0.0, predicted_tilt_deg = kNaN;
  double roll_deg = 0.0, pitch_deg = 0.0, vertical_m = 0.0;
  double signed_yaw_deg = 0.0, lateral_m = 0.0, along_m = 0.0;
};

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  const std::size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n), v.end());
  if (v.size() % 2 == 1) return v[n];
  const double hi = v[n];
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n)));
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

RegistrationCheckBand summarize(const std::vector<FrameRecord>& frames, double t0, double t1) {
  RegistrationCheckBand b;
  b.t_begin_s = t0;
  b.t_end_s = t1;
  std::vector<double> feats, planes, edges, far, grazing, trans, tilt, yaw, pred, roll, pitch, vert, syaw, lat, along;
  for (const FrameRecord& f : frames) {
    if (f.t < t0 || f.t >= t1) continue;
    ++b.frames;
    feats.push_back(f.plane_features);
    planes.push_back(f.matched_planes);
    edges.push_back(f.matched_edges);
    far.push_back(f.too_far);
    grazing.push_back(f.grazing);
    if (!f.ok) continue;
    ++b.succeeded;
    trans.push_back(f.translation_m);
    tilt.push_back(f.tilt_deg);
    yaw.push_back(f.yaw_deg);
    pred.push_back(f.predicted_tilt_deg);
    roll.push_back(f.roll_deg);
    pitch.push_back(f.pitch_deg);
    vert.push_back(f.vertical_m);
    syaw.push_back(f.signed_yaw_deg);
    lat.push_back(f.lateral_m);
    along.push_back(f.along_m);
  }
  b.median_plane_features = median(feats);
  b.median_matched_planes = median(planes);
  b.median_matched_edges = median(edges);
  b.median_planes_too_far = median(far);
  b.median_planes_grazing = median(grazing);
  b.median_translation_error_m = median(trans);
  b.median_tilt_error_deg = median(tilt);
  b.median_yaw_error_deg = median(yaw);
  b.median_predicted_tilt_sigma_deg = median(pred);
  b.mean_roll_error_deg = mean(roll);
  b.mean_pitch_error_deg = mean(pitch);
  b.mean_vertical_error_m = mean(vert);
  b.mean_yaw_error_deg = mean(syaw);
  b.mean_lateral_error_m = mean(lat);
  b.mean_along_error_m = mean(along);
  return b;
}

// sqrt(C_xx + C_yy) of R C_theta R^T, C = information^-1 (pseudo-inverse over the eigenvalues
// above 1e-12 of the largest: a direction the features do not see has no finite claim, NaN).
double predictedTiltSigmaDeg(const Eigen::Matrix<double, 6, 6>& information, const Eigen::Matrix3d& R_w_b) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(0.5 * (information + information.transpose()));
  const double top = es.eigenvalues().maxCoeff();
  if (!(top > 0.0)) return kNaN;
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < 6; ++i) {
    const double l = es.eigenvalues()[i];
    if (!(l > 1e-12 * top)) return kNaN;
    C += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose() / l;
  }
  const Eigen::Matrix3d Cw = R_w_b * C.bottomRightCorner<3, 3>() * R_w_b.transpose();
  return std::sqrt(std::max(0.0, Cw(0, 0) + Cw(1, 1))) * kRadToDeg;
}

}  // namespace

RegistrationCheckReport checkRegistrationAtTruth(const sim::Scenario& scenario, const OlisConfig& config,
                                                 const RegistrationCheckOptions& options,
                                                 const std::function<void(double)>& progress) {
  if (!(options.band_s > 0.0) || !std::isfinite(options.band_s))
    throw std::invalid_argument("checkRegistrationAtTruth: band_s must be > 0 s, got " + std::to_string(options.band_s));
  if (!(options.duration_s >= 0.0) || !std::isfinite(options.duration_s))
    throw std::invalid_argument("checkRegistrationAtTruth: duration_s must be >= 0 s (0 = all), got " +
                                std::to_string(options.duration_s));
  if (options.min_map_keyframes < 1)
    throw std::invalid_argument("checkRegistrationAtTruth: min_map_keyframes must be >= 1, got " +
                                std::to_string(options.min_map_keyframes));
  if (config.rail.railPointsOn())
    throw std::invalid_argument("checkRegistrationAtTruth: " + config.source_file +
                                " has rail.rail_points on; the rail-head line term is not part of this check "
                                "(set it to off in a copy)");

  sim::SimulatedStream stream(scenario, sim::SensorSelection{true, false});
  const sim::Trajectory& trajectory = stream.world().trajectory();
  const Eigen::Isometry3d T_b_l = scenario.rig.T_b_l;
  const Eigen::Vector3d forward_b = scenario.rig.T_b_o.rotation() * Eigen::Vector3d::UnitX();
  const double lidar_offset_s = scenario.lidar_timing.clock_offset_s;  // stamp minus true time
  const auto& registration = config.lidar.registration;
  const auto& correspondence = registration.correspondence;

  lidar::LocalMap map(config.map.local_map);
  lidar::FeatureWorkspace workspace;
  ThreadPool pool(config.lidar.threads);  // the front end's passes, as in the pipeline (same result)
  RegistrationCheckReport report;
  report.scenario = scenario.name;
  std::vector<FrameRecord> records;
  bool have_keyframe = false;
  Eigen::Isometry3d last_keyframe = Eigen::Isometry3d::Identity();
  std::uint64_t keyframe_id = 0;
  double t_last = 0.0;

  while (std::optional<io::SensorMessage> message = stream.next()) {
    const io::LidarFrame* frame = std::get_if<io::LidarFrame>(&*message);
    if (!frame) continue;
    const double t_begin = frame->t - lidar_offset_s, t_end = t_begin + frame->duration_s;  // true times
    if (options.duration_s > 0.0 && t_end > options.duration_s + 1e-9) break;
    ++report.lidar_frames;
    t_last = t_end;

    // The true body motion over the frame, on the frame's clock, a little past both ends (the
    // deskew model must cover the span).
    std::vector<lidar::BodyMotionSample> body;
    const double margin = config.lidar.deskew.max_extrapolation_s + kMotionStepS;
    const int steps = static_cast<int>(std::ceil((frame->duration_s + 2.0 * margin) / kMotionStepS));
    body.reserve(static_cast<std::size_t>(steps) + 1);
    for (int i = 0; i <= steps; ++i) {
      const double t = t_begin - margin + i * kMotionStepS;
      const sim::KinematicState st = trajectory.state(t);
      body.push_back({t + lidar_offset_s, st.omega_b, st.q_w_b.conjugate() * st.v_w});
    }
    const lidar::MotionModel model(body, frame->t, frame->t + frame->duration_s, T_b_l, config.lidar.deskew);
    const lidar::PreprocessedFrame deskewed =
        lidar::deskew(lidar::preprocess(*frame, config.lidar.preprocess), model, &pool);
    const lidar::FeatureSet fs = lidar::extractFeatures(deskewed, config.lidar.features, &workspace, &pool);
    std::vector<Eigen::Vector3d> edges_l, planes_l;
    edges_l.reserve(fs.edges_l.size());
    planes_l.reserve(fs.planes_l.size());
    for (const auto& p : fs.edges_l) edges_l.push_back(p.cast<double>());
    for (const auto& p : fs.planes_l) planes_l.push_back(p.cast<double>());
    const Eigen::Isometry3d T_true = trajectory.imuPose(t_end);  // the deskew's reference: the frame end

    bool corridor = false;  // the registration's information is a corridor's (OLIS's keyframe spacing)
    if (static_cast<int>(map.numKeyframes()) >= options.min_map_keyframes) {
      FrameRecord r;
      r.t = t_end;
      r.plane_features = static_cast<double>(planes_l.size());
      const lidar::Correspondences at_truth =
          lidar::findCorrespondences(map, edges_l, planes_l, T_true, T_b_l, correspondence, nullptr, &pool);
      r.matched_planes = static_cast<double>(at_truth.planes.size());
      r.matched_edges = static_cast<double>(at_truth.edges.size());
      r.too_far = at_truth.stats.plane_rejected[static_cast<int>(lidar::FitStatus::TooFar)];
      r.grazing = at_truth.stats.plane_grazing;
      const lidar::RegistrationResult reg =
          lidar::registerScanToMap(map, edges_l, planes_l, T_true, T_b_l, registration, nullptr, nullptr, &pool);
      r.ok = reg.ok;
      corridor = reg.ok && lidar::isCorridor(reg.information, reg.T_w_b.rotation() * forward_b,
                                             config.lidar.along_track_corridor_ratio);
      if (reg.ok) {
        const Eigen::Matrix3d R = T_true.rotation();
        const Eigen::Vector3d dtheta_b =
            so3::log<double>(Eigen::Matrix3d(R.transpose() * reg.T_w_b.rotation()));  // right error, in B
        const Eigen::Vector3d dtheta_w = R * dtheta_b;
        const Eigen::Vector3d dp_w = reg.T_w_b.translation() - T_true.translation();
        r.translation_m = dp_w.norm();
        r.tilt_deg = std::hypot(dtheta_w.x(), dtheta_w.y()) * kRadToDeg;
        r.yaw_deg = std::abs(dtheta_w.z()) * kRadToDeg;
        r.roll_deg = dtheta_b.x() * kRadToDeg;
        r.pitch_deg = dtheta_b.y() * kRadToDeg;
        r.vertical_m = dp_w.z();
        r.signed_yaw_deg = dtheta_w.z() * kRadToDeg;
        // Left of the track's forward axis (O's x), horizontal; and along that axis, horizontal.
        const Eigen::Vector3d fwd_w = R * forward_b;
        const Eigen::Vector3d left_w = Eigen::Vector3d(-fwd_w.y(), fwd_w.x(), 0.0).normalized();
        r.lateral_m = dp_w.dot(left_w);
        r.along_m = dp_w.dot(Eigen::Vector3d(fwd_w.x(), fwd_w.y(), 0.0).normalized());
        r.predicted_tilt_deg = predictedTiltSigmaDeg(reg.information, R);
      }
      records.push_back(r);
    }

    // Keyframes as OLIS takes them: the first frame, then after min_translation_m of travel
    // (dense_min_translation_m in a corridor or while the map fills) or min_rotation_deg of turn
    // since the last one (no keyframes while standing).
    bool keyframe = !have_keyframe;
    if (have_keyframe) {
      const Eigen::Isometry3d d = last_keyframe.inverse() * T_true;
      keyframe = d.translation().norm() > config.keyframes.minTranslation(corridor, static_cast<int>(map.numKeyframes()),
                                                                          config.map.local_map.max_keyframes) ||
                 Eigen::AngleAxisd(d.rotation()).angle() * kRadToDeg > config.keyframes.min_rotation_deg;
    }
    if (keyframe) {
      const Eigen::Isometry3d T_w_l = T_true * T_b_l;
      std::vector<Eigen::Vector3d> edges_w, planes_w;
      edges_w.reserve(edges_l.size());
      planes_w.reserve(planes_l.size());
      for (const auto& p : edges_l) edges_w.push_back(T_w_l * p);
      for (const auto& p : planes_l) planes_w.push_back(T_w_l * p);
      map.insertKeyframe(keyframe_id++, std::move(edges_w), std::move(planes_w));
      last_keyframe = T_true;
      have_keyframe = true;
      ++report.keyframes;
    }
    if (progress) progress(t_end);
  }

  for (double t0 = 0.0; t0 < t_last; t0 += options.band_s) {
    RegistrationCheckBand b = summarize(records, t0, t0 + options.band_s);
    if (b.frames > 0) report.bands.push_back(b);
  }
  report.total = summarize(records, -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  report.total.t_begin_s = report.bands.empty() ? 0.0 : report.bands.front().t_begin_s;
  report.total.t_end_s = t_last;
  return report;
}

std::string formatRegistrationCheck(const RegistrationCheckReport& report) {
  std::ostringstream os;
  os << "Registration at the true pose against a map at the true poses: " << report.scenario << " ("
     << report.lidar_frames << " LiDAR frames, " << report.keyframes << " keyframes)\n";
  os << "medians per frame; error of the succeeded registrations against the truth; "
        "predicted = RMS tilt the information claims\n";
  char line[512];
  std::snprintf(line, sizeof line, "%-15s %6s %6s %7s %7s %6s %7s %7s %9s %8s %8s %9s %8s %8s %9s %8s %8s %9s\n",
                "band [s]", "frames", "ok [%]", "planes", "matched", "edges", "too_far", "grazing", "transl[m]",
                "tilt[d]", "pred[d]", "yaw[deg]", "roll_mu", "pitch_mu", "z_mu [m]", "yaw_mu", "lat_mu", "along_mu");
  os << line;
  auto row = [&](const RegistrationCheckBand& b, const std::string& label) {
    std::snprintf(line, sizeof line,
                  "%-15s %6d %6.1f %7.0f %7.0f %6.0f %7.0f %7.0f %9.4f %8.4f %8.4f %9.4f %+8.4f %+8.4f %+9.4f %+8.4f "
                  "%+8.4f %+9.4f\n",
                  label.c_str(), b.frames, b.frames > 0 ? 100.0 * b.succeeded / b.frames : 0.0,
                  b.median_plane_features, b.median_matched_planes, b.median_matched_edges, b.median_planes_too_far,
                  b.median_planes_grazing, b.median_translation_error_m, b.median_tilt_error_deg,
                  b.median_predicted_tilt_sigma_deg, b.median_yaw_error_deg, b.mean_roll_error_deg,
                  b.mean_pitch_error_deg, b.mean_vertical_error_m, b.mean_yaw_error_deg, b.mean_lateral_error_m,
                  b.mean_along_error_m);
    os << line;
  };
  for (const RegistrationCheckBand& b : report.bands) {
    char label[64];
    std::snprintf(label, sizeof label, "%.0f-%.0f", b.t_begin_s, b.t_end_s);
    row(b, label);
  }
  row(report.total, "all");
  os << "(roll_mu, pitch_mu [deg]: signed mean rotation error about B's x and y axes; z_mu: signed mean W z error;\n"
        " yaw_mu [deg]: signed mean rotation error about W's z; lat_mu [m]: signed mean error to the track's left;\n"
        " along_mu [m]: signed mean horizontal error along the track's forward axis)\n";
  return os.str();
}

}  // namespace raillomer::pipeline
