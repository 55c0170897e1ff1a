#pragma once
// Railway track geometry for the simulator (issue 4): a horizontal alignment of straights,
// clothoid transitions and circular curves; cant (superelevation) ramped linearly along each
// transition; a vertical profile of constant grades joined by parabolic vertical curves;
// stations, tunnels and bridges as chainage intervals; small seeded track irregularities and
// rail-joint dips. Chainage s (m) is arc length of the horizontal projection from the start.
//
// Frames: W is local ENU. The track frame at chainage s has x along increasing chainage
// (horizontal heading psi, measured counter-clockwise from east), y to the left, z up, pitched by
// the grade and rolled by the cant: R_w_track = Rz(psi) * Ry(-atan(grade)) * Rx(roll), with
// roll = -asin(cant / rail_head_distance) (cant > 0 in a left-hand curve raises the right rail, so
// the track leans left). The design centreline is the mid-point between the two rail heads.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::sim {

struct HorizontalElement {
  enum class Kind { kStraight, kCurve };
  Kind kind = Kind::kStraight;
  double length_m = 0.0;          // straight length, or the circular arc length of a curve
  double radius_m = 0.0;          // curve only
  int direction = 1;              // curve only: +1 left-hand, -1 right-hand
  double cant_m = 0.0;            // curve only: full cant on the circular arc
  double transition_in_m = 0.0;   // clothoid from zero curvature/cant up to the arc (0: abrupt)
  double transition_out_m = 0.0;  // clothoid from the arc back down to zero
};

struct GradeChange {
  double at_m = 0.0;            // chainage of the point of vertical intersection
  double grade = 0.0;           // new grade, m/m (rise per horizontal metre)
  double curve_length_m = 0.0;  // parabolic vertical curve centred on at_m
};

struct ChainageInterval {
  std::string name;
  double from_m = 0.0;
  double to_m = 0.0;
};

struct Station {
  std::string name;
  double at_m = 0.0;
};

struct IrregularityConfig {
  double vertical_rms_m = 0.0;     // vertical profile irregularity of the rails
  double lateral_rms_m = 0.0;      // alignment irregularity
  double cross_level_rms_m = 0.0;  // height difference between the rails
  double wavelength_min_m = 5.0;
  double wavelength_max_m = 50.0;
  int components = 4;              // sinusoids per channel
};

struct RailJointConfig {
  bool enabled = false;   // jointed rail (general-speed lines); false: continuous welded rail
  double spacing_m = 25.0;
  double dip_m = 0.0;     // depth of the dip at each joint
  double width_m = 0.3;   // Gaussian half-width of the dip (short: sharp accelerometer spike)
};

struct TrackConfig {
  Eigen::Vector3d start_w = Eigen::Vector3d::Zero();  // top of rail, centre, at chainage 0
  double start_heading_rad = 0.0;                     // from east, counter-clockwise
  double gauge_m = 1.435;
  double rail_head_distance_m = 1.5;  // between rail-head centre lines (gauge + head width)
  std::vector<HorizontalElement> horizontal;
  double start_grade = 0.0;
  std::vector<GradeChange> grade_changes;
  std::vector<Station> stations;
  std::vector<ChainageInterval> tunnels;
  std::vector<ChainageInterval> bridges;
  IrregularityConfig irregularity;
  RailJointConfig joints;
};

enum class RailSide { kLeft, kRight };

class Track {
 public:
  // Validates geometric consistency (throws std::invalid_argument with the reason); the seed draws
  // the irregularity phases and wavelengths.
  Track(const TrackConfig& config, unsigned long long seed);

  const TrackConfig& config() const { return config_; }
  double length() const { return length_; }

  // Horizontal alignment. Outside [0, length()] the first/last element is extended.
  Eigen::Vector2d planPosition(double s) const;  // east, north
  double heading(double s) const;                // rad
  double curvature(double s) const;              // 1/m, > 0 turning left
  double cant(double s) const;                   // m, signed like the curvature
  double cantRoll(double s) const;               // rad, roll of the track frame from cant
  // Mean cant over [s - half_length, s + half_length] (m): what a car body resting on two bogies
  // half_length either side of s feels. C1 in s (the linear ramp's kinks are rounded).
  double meanCant(double s, double half_length) const;

  // Vertical profile.
  double elevation(double s) const;  // up, m (W frame)
  double grade(double s) const;      // m/m
  double verticalCurvature(double s) const;  // d(grade)/ds, 1/m
  // Slope of the chord from s - half_length to s + half_length (the pitch of a car body on two
  // bogies). Equal to grade(s) on constant grades and inside parabolic vertical curves; C1 in s.
  double chordGrade(double s, double half_length) const;

  // Design geometry (no irregularities).
  Eigen::Vector3d centreline(double s) const;  // W, top of rail, mid-way between the rail heads
  Eigen::Matrix3d frame(double s) const;       // R_w_track
  Eigen::Vector3d railHead(double s, RailSide side) const;  // W, design rail-head centre

  // Irregularities at chainage s, in the track frame: [lateral (m, +left), vertical (m, +up,
  // including the rail-joint dip), roll (rad, from cross level)].
  Eigen::Vector3d irregularity(double s) const;
  double jointDip(double s) const;  // m (<= 0), included in irregularity()[1]

  // Actual rail-head centre including the irregularities.
  Eigen::Vector3d railHeadActual(double s, RailSide side) const;

  bool inTunnel(double s) const;
  // Distance from s to the nearest tunnel portal (m); +inf when there are no tunnels.
  double distanceToPortal(double s) const;
  bool onBridge(double s) const;
  const Station* findStation(const std::string& name) const;

 private:
  struct PlanSegment {  // curvature and cant linear in chainage
    double s0 = 0.0, length = 0.0;
    double kappa0 = 0.0, dkappa = 0.0;  // 1/m, 1/m^2
    double cant0 = 0.0, dcant = 0.0;    // m, m/m
    double psi0 = 0.0;
    double cant_integral0 = 0.0;        // integral of cant from chainage 0 to s0, m^2
    Eigen::Vector2d xy0 = Eigen::Vector2d::Zero();
  };
  struct VerticalPiece {  // z = z0 + g0 u + 0.5 c u^2, u = s - s0
    double s0 = 0.0, z0 = 0.0, g0 = 0.0, c = 0.0;
  };
  struct Wave {
    double k = 0.0;  // rad/m
    double phase = 0.0;
    double amplitude = 0.0;
  };
  const PlanSegment& segmentAt(double s) const;
  const VerticalPiece& pieceAt(double s) const;
  static Eigen::Vector2d integrateSegment(const PlanSegment& seg, double u);
  double cantIntegral(double s) const;
  static double sumWaves(const std::vector<Wave>& waves, double s);

  TrackConfig config_;
  double length_ = 0.0;
  std::vector<PlanSegment> segments_;
  std::vector<VerticalPiece> vertical_;
  std::vector<Wave> vertical_waves_, lateral_waves_, cross_level_waves_;
};

}  // namespace raillomer::sim
