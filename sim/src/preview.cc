#include "raillomer/sim/preview.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "raillomer/sim/simulated_stream.h"

namespace raillomer::sim {
namespace {
namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDegPerHour = 180.0 / kPi * 3600.0;
constexpr double kMicroG = 9.80665e-6;
// Plot resolution: the track is sampled at most this many times, the speed every 0.5 s.
constexpr int kTrackSamples = 4000;
constexpr double kSpeedStepS = 0.5;
constexpr double kTruthStepS = 1.0;   // bias / scale sampling of the error plots
constexpr int kOdometerDecimation = 10;

std::ofstream openOut(const fs::path& p) {
  std::ofstream f(p);
  if (!f) throw std::runtime_error(p.string() + ": cannot create the file (is the folder writable?)");
  f.precision(10);
  return f;
}
}  // namespace

std::string findInPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::string all(path);
  std::size_t start = 0;
  while (start <= all.size()) {
    const std::size_t end = all.find(':', start);
    const std::string dir = all.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!dir.empty()) {
      const fs::path candidate = fs::path(dir) / program;
      std::error_code ec;
      if (fs::is_regular_file(candidate, ec)) return candidate.string();
    }
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return "";
}

std::string preparePreview(const std::string& dir_name) {
  const std::string gnuplot = findInPath("gnuplot");
  if (gnuplot.empty()) {
    throw std::runtime_error(
        "--preview needs gnuplot, which is not in PATH: install it (Debian: apt-get install gnuplot-nox) "
        "or leave out --preview");
  }
  std::error_code ec;
  fs::create_directories(dir_name, ec);
  if (ec) throw std::runtime_error(dir_name + ": cannot create the preview folder: " + ec.message());
  return gnuplot;
}

std::vector<std::string> writePreview(const Scenario& scenario, const std::string& dir_name) {
  const std::string gnuplot = preparePreview(dir_name);
  const fs::path dir(dir_name);

  // Sensor error series from one full run (ground truth, odometer and GNSS diagnostics).
  SimulatedStream stream(scenario);
  const World& world = stream.world();
  const Track& track = world.track();
  const SpeedProfile& profile = world.profile();
  {
    std::ofstream f = openOut(dir / "track.dat");
    f << "# s_m east_m north_m up_m curvature_1pkm cant_mm grade_permille in_tunnel on_bridge\n";
    const double s0 = profile.startChainage(), s1 = profile.endChainage();
    const double step = std::max(1.0, (s1 - s0) / kTrackSamples);
    for (double s = s0; s <= s1 + 1e-9; s += step) {
      const Eigen::Vector3d c = track.centreline(s);
      f << s << ' ' << c.x() << ' ' << c.y() << ' ' << c.z() << ' ' << track.curvature(s) * 1000.0 << ' '
        << track.cant(s) * 1000.0 << ' ' << track.grade(s) * 1000.0 << ' ' << (track.inTunnel(s) ? 1 : 0)
        << ' ' << (track.onBridge(s) ? 1 : 0) << '\n';
    }
    std::ofstream st = openOut(dir / "stations.dat");
    st << "# east_m north_m s_m name\n";
    for (const Station& station : track.config().stations) {
      const Eigen::Vector3d c = track.centreline(station.at_m);
      st << c.x() << ' ' << c.y() << ' ' << station.at_m << " \"" << station.name << "\"\n";
    }
  }
  {
    std::ofstream f = openOut(dir / "speed.dat");
    f << "# t_s speed_kmh accel_mps2 chainage_m\n";
    for (double t = 0.0; t <= profile.duration() + 1e-9; t += kSpeedStepS) {
      f << t << ' ' << profile.speed(t) * 3.6 << ' ' << profile.acceleration(t) << ' ' << profile.chainage(t) << '\n';
    }
  }
  {
    std::ofstream truth = openOut(dir / "truth.dat");
    std::ofstream odo = openOut(dir / "odometer.dat");
    std::ofstream gnss = openOut(dir / "gnss.dat");
    truth << "# t_s bg_x bg_y bg_z (deg/h) ba_x ba_y ba_z (ug) odom_scale\n";
    odo << "# t_s true_speed_mps odom_scale slip\n";
    gnss << "# t_s err_e err_n err_u (m) emitted outlier in_tunnel\n";
    const std::size_t truth_every = static_cast<std::size_t>(std::lround(kTruthStepS * scenario.rig.imu.rate_hz));
    std::size_t n_truth = 0, n_odo = 0;
    stream.setGroundTruthSink([&](const io::GroundTruthState& g) {
      if (n_truth++ % truth_every != 0) return;
      truth << g.t << ' ' << g.gyro_bias.x() * kRadToDegPerHour << ' ' << g.gyro_bias.y() * kRadToDegPerHour << ' '
            << g.gyro_bias.z() * kRadToDegPerHour << ' ' << g.accel_bias.x() / kMicroG << ' '
            << g.accel_bias.y() / kMicroG << ' ' << g.accel_bias.z() / kMicroG << ' ' << g.odom_scale << '\n';
    });
    stream.setOdometerDiagnosticsSink([&](const OdometerDiagnostics& d) {
      if (n_odo++ % kOdometerDecimation != 0 && d.slip == 0.0) return;
      odo << d.t << ' ' << d.true_speed << ' ' << d.odom_scale << ' ' << d.slip << '\n';
    });
    stream.setGnssDiagnosticsSink([&](const GnssDiagnostics& d) {
      gnss << d.t << ' ' << d.error_w.x() << ' ' << d.error_w.y() << ' ' << d.error_w.z() << ' ' << d.emitted << ' '
           << d.outlier << ' ' << d.in_tunnel << '\n';
    });
    while (stream.next()) {
    }
  }
  std::vector<std::string> pngs = {(dir / "track_plan.png").string(), (dir / "track_profile.png").string(),
                                   (dir / "speed.png").string(), (dir / "sensor_errors.png").string()};
  {
    std::ofstream gp = openOut(dir / "preview.gp");
    const std::string title = scenario.name + (scenario.run.backward ? " (backward)" : "") +
                              (scenario.night ? ", night" : ", day") + (scenario.winter ? ", winter" : ", summer");
    gp << "# Generated by raillomer simulate --preview; run: gnuplot preview.gp (in this folder)\n"
       << "set terminal pngcairo size 1200,900 font ',10'\n"
       << "set grid\n"
       << "set output 'track_plan.png'\n"
       << "set title '" << title << ": track plan (red: tunnels, blue: bridges)'\n"
       << "set xlabel 'east (m)'; set ylabel 'north (m)'; set size ratio -1; set key outside right top\n"
       << "plot 'track.dat' u 2:3 w l lc rgb 'gray30' lw 2 t 'centreline', "
       << "'' u ($8 > 0 ? $2 : 1/0):3 w p pt 7 ps 0.4 lc rgb 'red' t 'tunnel', "
       << "'' u ($9 > 0 ? $2 : 1/0):3 w p pt 7 ps 0.4 lc rgb 'blue' t 'bridge', "
       << "'stations.dat' u 1:2:4 w labels point pt 5 offset 1,1 t 'stations'\n"
       << "set size noratio; unset title; set key inside right top\n"
       << "set output 'track_profile.png'\n"
       << "set multiplot layout 4,1 title '" << title << ": track profile (red: tunnels)'\n"
       << "set xlabel ''\n"
       << "set ylabel 'curvature (1/km, > 0 left)'; plot 'track.dat' u 1:5 w l lw 2 t '', '' u 1:($8 > 0 ? $5 : 1/0) w p pt 7 ps 0.3 lc rgb 'red' t ''\n"
       << "set ylabel 'cant (mm, > 0 left curve)'; plot 'track.dat' u 1:6 w l lw 2 t ''\n"
       << "set ylabel 'grade (per mille)'; plot 'track.dat' u 1:7 w l lw 2 t ''\n"
       << "set xlabel 'chainage (m)'\n"
       << "set ylabel 'elevation (m)'; plot 'track.dat' u 1:4 w l lw 2 t '', '' u 1:($8 > 0 ? $4 : 1/0) w p pt 7 ps 0.4 lc rgb 'red' t 'tunnel'\n"
       << "unset multiplot\n"
       << "set output 'speed.png'\n"
       << "set multiplot layout 2,1 title '" << title << ": speed profile'\n"
       << "set xlabel ''; set ylabel 'speed (km/h)'; plot 'speed.dat' u 1:2 w l lw 2 t ''\n"
       << "set xlabel 'time (s)'; set ylabel 'acceleration (m/s^2)'; plot 'speed.dat' u 1:3 w l lw 2 t ''\n"
       << "unset multiplot\n"
       << "set output 'sensor_errors.png'\n"
       << "set multiplot layout 4,1 title '" << title << ": sensor errors'\n"
       << "set xlabel ''\n"
       << "set ylabel 'gyro bias (deg/h)'; plot 'truth.dat' u 1:2 w l t 'x', '' u 1:3 w l t 'y', '' u 1:4 w l t 'z'\n"
       << "set ylabel 'accel bias (ug)'; plot 'truth.dat' u 1:5 w l t 'x', '' u 1:6 w l t 'y', '' u 1:7 w l t 'z'\n"
       << "set ylabel 'odometer'; set y2tics; set y2label 'slip / slide'; "
       << "plot 'truth.dat' u 1:8 w l lw 2 t 'scale c', 'odometer.dat' u 1:4 axes x1y2 w l t 'slip'\n"
       << "unset y2tics; unset y2label\n"
       << "set xlabel 'time (s)'; set ylabel 'GNSS error (m)'\n"
       << "plot 'gnss.dat' u 1:($5 > 0 ? $2 : 1/0) w l t 'east', '' u 1:($5 > 0 ? $3 : 1/0) w l t 'north', "
       << "'' u 1:($5 > 0 ? $4 : 1/0) w l t 'up', "
       << "'' u 1:($5 > 0 && $6 > 0 ? sqrt($2**2 + $3**2) : 1/0) w p pt 7 lc rgb 'red' t 'outlier (horizontal)', "
       << "'' u 1:($7 > 0 ? 0 : 1/0) w p pt 7 ps 0.3 lc rgb 'black' t 'tunnel: no fix'\n"
       << "unset multiplot\n";
  }
  const std::string command = "cd \"" + dir.string() + "\" && \"" + gnuplot + "\" preview.gp 2> gnuplot.log";
  const int rc = std::system(command.c_str());
  if (rc != 0) {
    throw std::runtime_error("gnuplot failed (exit " + std::to_string(rc) + "); see " + (dir / "gnuplot.log").string());
  }
  for (const std::string& png : pngs) {
    if (!fs::exists(png) || fs::file_size(png) == 0) throw std::runtime_error(png + ": gnuplot wrote no image");
  }
  return pngs;
}

}  // namespace raillomer::sim
