// `raillomer evaluate EST GT [options]`: trajectory accuracy of an estimate against a ground
// truth: timestamp association, Umeyama alignment (SE(3), Sim(3) or none), ATE statistics,
// KITTI-style RPE over distance, and optional gnuplot error plots.
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include "commands.h"
#include "raillomer/eval/metrics.h"
#include "raillomer/eval/plot.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"
#include "raillomer/io/tum.h"

namespace {

using raillomer::eval::AlignMode;

// Default RPE segment length, m: the shortest KITTI odometry segment.
constexpr double kDefaultRpeDeltaM = 100.0;

void usage(std::FILE* f) {
  const raillomer::eval::AssociationOptions defaults;
  std::fprintf(f,
               "usage: raillomer evaluate EST GT [options]\n"
               "  EST, GT            trajectories: TUM 't x y z qx qy qz qw' (seconds), or EuRoC CSV\n"
               "                     (ns, quaternion w x y z) for files ending in .csv\n"
               "  --align MODE       se3 (default), sim3 (also scale), yaw (4-DoF: yaw + translation, for\n"
               "                     estimators without absolute heading), or none\n"
               "  --max-dt S         largest |t_est - t_gt| of an associated pair, s (default %g)\n"
               "  --min-matches N    refuse to evaluate with fewer pairs (default %zu)\n"
               "  --rpe-delta M      RPE segment length, m (default %g; skipped with a note when the\n"
               "                     default is longer than the trajectory; 0 disables RPE)\n"
               "  --plot DIR         write trajectory_top_view.png and error_vs_distance.png (gnuplot)\n"
               "  --est-format F, --gt-format F   force tum or euroc\n"
               "  --drop-duplicate-times  in TUM files, drop (and list) a pose whose time equals the\n"
               "                     previous one instead of failing\n"
               "Exit status: 0 done, 1 data or evaluation error, 2 usage error.\n",
               defaults.max_time_difference_s, defaults.min_matches, kDefaultRpeDeltaM);
}

std::vector<raillomer::io::StampedPose> load(const std::string& path, const std::string& format, bool drop_duplicates) {
  const bool euroc = format == "euroc" || (format.empty() && path.size() > 4 && path.substr(path.size() - 4) == ".csv");
  if (euroc) return raillomer::io::readEurocPoses(path);
  raillomer::io::TumReadOptions options;
  options.drop_duplicate_times = drop_duplicates;
  std::vector<long> dropped;
  auto poses = raillomer::io::readTum(path, options, &dropped);
  for (long line : dropped)
    std::fprintf(stderr, "evaluate: note: %s:%ld: dropped, same time as the previous pose (--drop-duplicate-times)\n",
                 path.c_str(), line);
  return poses;
}

void row(const char* name, const raillomer::eval::ErrorStats& s) {
  std::printf("  %-26s %12.6f %12.6f %12.6f %12.6f\n", name, s.rmse, s.mean, s.median, s.max);
}

int runEvaluate(int argc, char** argv) {
  std::string est_path, gt_path, plot_dir, est_format, gt_format, align = "se3";
  raillomer::eval::AssociationOptions assoc;
  double rpe_delta = kDefaultRpeDeltaM;
  bool rpe_given = false;
  bool drop_duplicates = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "evaluate: %s needs a value\n", a.c_str());
        return nullptr;
      }
      return argv[++i];
    };
    auto number = [&](double& target, double min) {
      const char* v = value();
      if (!v) return false;
      const auto x = raillomer::io::parseDouble(v);
      if (!x || !std::isfinite(*x) || *x < min) {
        std::fprintf(stderr, "evaluate: %s '%s' is not a number >= %g\n", a.c_str(), v, min);
        return false;
      }
      target = *x;
      return true;
    };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--align") {
      const char* v = value();
      if (!v) return 2;
      align = v;
      if (align != "se3" && align != "sim3" && align != "yaw" && align != "none") {
        std::fprintf(stderr, "evaluate: --align '%s'; expected se3, sim3, yaw or none\n", v);
        return 2;
      }
    } else if (a == "--max-dt") {
      if (!number(assoc.max_time_difference_s, 0.0)) return 2;
    } else if (a == "--min-matches") {
      double n = 0;
      if (!number(n, 3.0) || n != std::floor(n)) {
        std::fprintf(stderr, "evaluate: --min-matches needs an integer >= 3 (Umeyama needs 3 points)\n");
        return 2;
      }
      assoc.min_matches = static_cast<std::size_t>(n);
    } else if (a == "--rpe-delta") {
      if (!number(rpe_delta, 0.0)) return 2;
      rpe_given = true;
    } else if (a == "--drop-duplicate-times") {
      drop_duplicates = true;
    } else if (a == "--plot") {
      const char* v = value();
      if (!v) return 2;
      plot_dir = v;
    } else if (a == "--est-format" || a == "--gt-format") {
      const char* v = value();
      if (!v) return 2;
      if (std::string(v) != "tum" && std::string(v) != "euroc") {
        std::fprintf(stderr, "evaluate: %s '%s'; expected tum or euroc\n", a.c_str(), v);
        return 2;
      }
      (a == "--est-format" ? est_format : gt_format) = v;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "evaluate: unknown option '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    } else if (est_path.empty()) {
      est_path = a;
    } else if (gt_path.empty()) {
      gt_path = a;
    } else {
      std::fprintf(stderr, "evaluate: unexpected argument '%s' (EST and GT already given)\n", a.c_str());
      return 2;
    }
  }
  if (est_path.empty() || gt_path.empty()) {
    std::fprintf(stderr, "evaluate: EST and GT trajectories are required\n");
    usage(stderr);
    return 2;
  }
  const AlignMode mode = align == "sim3"  ? AlignMode::kSim3
                         : align == "none" ? AlignMode::kNone
                         : align == "yaw"  ? AlignMode::kYaw
                                           : AlignMode::kSE3;
  try {
    const auto est = load(est_path, est_format, drop_duplicates);
    const auto gt = load(gt_path, gt_format, drop_duplicates);
    const auto ate = raillomer::eval::computeAte(est, gt, mode, assoc);
    const auto& al = ate.alignment;
    std::printf("estimate:      %s (%zu poses)\n", est_path.c_str(), est.size());
    std::printf("ground truth:  %s (%zu poses)\n", gt_path.c_str(), gt.size());
    std::printf("matched:       %zu pairs within %g s (largest |dt| %.6f s)\n", ate.association.pairs.size(),
                assoc.max_time_difference_s, ate.association.max_abs_dt_s);
    const double angle_deg = Eigen::AngleAxisd(al.R).angle() * 180.0 / M_PI;
    std::printf("alignment:     %s, scale %.9f, rotation %.6f deg, translation [%.6f %.6f %.6f] m%s\n", align.c_str(),
                al.scale, angle_deg, al.t.x(), al.t.y(), al.t.z(),
                al.degenerate ? "\n               WARNING: positions nearly collinear, rotation about their line undetermined" : "");
    std::printf("ground-truth path length: %.3f m\n\n", ate.distance_m.back());
    std::printf("  %-26s %12s %12s %12s %12s\n", "metric", "rmse", "mean", "median", "max");
    row("ATE translation [m]", ate.translation_m);
    row("  vertical (GT z) [m]", ate.vertical_m);
    row("  horizontal [m]", ate.horizontal_m);
    row("ATE rotation [deg]", ate.rotation_deg);
    if (rpe_delta > 0) {
      if (!rpe_given && ate.distance_m.back() < rpe_delta) {
        std::printf("  (RPE skipped: the matched ground truth is %.3f m long, shorter than the default %g m;"
                    " set --rpe-delta)\n", ate.distance_m.back(), rpe_delta);
      } else {
        const auto rpe = raillomer::eval::computeRpe(ate, rpe_delta);
        char name[64];
        std::snprintf(name, sizeof(name), "RPE %gm translation [%%]", rpe_delta);
        row(name, rpe.translation_percent);
        std::snprintf(name, sizeof(name), "RPE %gm rot. [deg/100m]", rpe_delta);
        row(name, rpe.rotation_deg_per_100m);
        std::snprintf(name, sizeof(name), "RPE %gm tilt [deg/100m]", rpe_delta);
        row(name, rpe.tilt_deg_per_100m);
        std::snprintf(name, sizeof(name), "RPE %gm vertical [%%]", rpe_delta);
        row(name, rpe.vertical_percent);
        std::printf("  (RPE over %zu segments)\n", rpe.segments);
      }
    }
    if (!plot_dir.empty()) {
      const auto files = raillomer::eval::writeErrorPlots(
          plot_dir, ate,
          std::filesystem::path(est_path).filename().string() + " vs " + std::filesystem::path(gt_path).filename().string() +
              " (align " + align + ")");
      std::printf("\nplots: %s\n       %s\n", files.trajectory_png.c_str(), files.error_png.c_str());
    }
  } catch (const raillomer::io::DataError& e) {
    std::fprintf(stderr, "evaluate: %s\n", e.what());
    return 1;
  } catch (const raillomer::eval::EvaluationError& e) {
    std::fprintf(stderr, "evaluate: %s\n", e.what());
    return 1;
  }
  return 0;
}

const raillomer::cli::CommandRegistration kRegistration(
    {"evaluate", "ATE/RPE of an estimated trajectory against a ground truth (TUM/EuRoC files)", &runEvaluate});

}  // namespace
