// Procedural generation of one scene tile: rails, sleepers, ballast, ground, catenary, stations
// (platforms, turnouts with a siding), tunnels (arch, portals, cable brackets, lamps) and seeded
// trackside clutter. Everything depends only on (track, config, seed, tile index), so a tile is
// rebuilt identically after eviction. Geometry is built in W (double) and stored as float
// relative to the tile origin.
#include "scene_generate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include <Eigen/Geometry>

#include "raillomer/sim/random.h"

namespace raillomer::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// --- Rail (60 kg/m profile, CHN60/UIC60-like; relative to the running-surface centre) ---------
constexpr double kRailHeadHalfWidthM = 0.0365;  // 73 mm head
constexpr double kRailHeightM = 0.176;
constexpr double kRailHeadDepthM = 0.048;       // running surface to the head's underside edge
constexpr double kRailHeadNeckDepthM = 0.060;   // where the head's underside meets the web
constexpr double kRailWebHalfWidthM = 0.00825;  // 16.5 mm web
constexpr double kRailFootTopDepthM = 0.146;    // web meets the foot's upper slope
constexpr double kRailFootEdgeDepthM = 0.164;   // foot edge (12 mm thick at the tip)
constexpr double kRailFootHalfWidthM = 0.075;   // 150 mm foot
// Sweep step along the rails: chord error on R = 300 m is L^2 / (8 R) = 0.4 mm.
constexpr double kRailStepM = 1.0;
// Ballast grid step along the track: resolves the seeded ballast bumps.
constexpr double kBallastStepM = 0.3;
constexpr int kBallastTopCells = 12;             // lateral cells across the ballast top
constexpr double kBallastBelowSleeperTopM = 0.05;  // ballast top between sleepers, below their top
constexpr double kBallastBumpM = 0.025;          // +- amplitude of the seeded ballast bumps
// Ground beyond the shoulders: lateral node distances from the centreline (m), the last one
// limited to half the curve radius so the strips never fold on the inside of a curve.
constexpr double kGroundNearM = 10.0, kGroundMidM = 40.0, kGroundFarM = 150.0;
// Ground cells grow with the lateral distance: the near strip has a ring every kGroundRatioNear
// ballast rings, mid and far strips every kGroundRatioNear * kGroundRatioMid (~7 m): no long
// slivers (their bounding boxes would overlap and slow the BVH), watertight fans between strips.
constexpr long kGroundRatioNear = 6, kGroundRatioMid = 4;
// Catenary.
constexpr double kWireSizeM = 0.012;            // contact wire / messenger cross-section
constexpr double kMessengerAboveWireM = 1.2;    // system height of the catenary
constexpr double kMastSizeM = 0.3;              // square mast section
constexpr double kMastBuriedM = 1.0;            // mast foot below top of rail (in the ground)
constexpr double kCantileverSizeM = 0.08;
constexpr double kCantileverReachPastCentreM = 0.4;
constexpr double kDropperSizeM = 0.03;
constexpr double kPortalMastClearanceM = 5.0;   // no masts this close to a portal
// Stations.
constexpr double kPlatformWidthM = 4.0;
constexpr double kSidingOffsetM = 4.5;          // siding track centre distance from the main line
constexpr double kTurnoutDivergeLengthM = 40.0; // cosine reverse curve from the toe to the siding
constexpr double kSidingRailGapM = 0.1;         // siding rail omitted closer than this to a main rail
constexpr double kLongSleeperMaxOffsetM = 2.6;  // common long sleepers while the tracks are this close
// Tunnels.
constexpr double kTunnelWallHeightM = 1.5;      // vertical wall height above top of rail (spring line)
constexpr int kTunnelVaultSegments = 36;        // vault tessellation (sagitta R (1 - cos(2.5 deg)))
constexpr double kTunnelFloorBelowFormationM = 0.05;
constexpr double kPortalThicknessM = 3.0;       // portal collar width
constexpr double kBracketHeightM = 0.8;         // cable brackets above top of rail
constexpr double kBracketReachM = 0.35, kBracketSizeM = 0.05;
constexpr double kCableSizeM = 0.06;
constexpr double kLampAngleRad = 20.0 * kPi / 180.0;  // lamp position on the vault (from the spring line)
constexpr double kLampSizeM[3] = {0.4, 0.12, 0.12};
constexpr double kTunnelHangerSizeM = 0.05;
constexpr double kMinMessengerGapM = 0.3;       // messenger kept this far below the vault apex
// Clutter.
constexpr double kClearanceHalfWidthM = 4.0;    // nothing but railway equipment within |y| < 4 m
constexpr double kClutterSweepStepM = 5.0;      // fences and barriers follow the track in 5 m steps
constexpr double kPortalClutterClearanceM = 30.0;
// Random-stream ids (random.h) of the scene's draws, mixed with the tile index.
constexpr std::uint64_t kStreamScene = 500;
constexpr std::uint64_t kStreamBallast = 1, kStreamClutterLeft = 2, kStreamClutterRight = 3;

// Uniform in [-1, 1] from a hash of (seed, a, b): lattice noise that is identical in every tile.
double hashSigned(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  const std::uint64_t h = streamSeed(streamSeed(seed, a), b);
  return static_cast<double>(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

// Collects triangles in W and stores them relative to the tile origin.
class MeshBuilder {
 public:
  explicit MeshBuilder(const Eigen::Vector3d& origin_w) : origin_w_(origin_w) {}
  void tri(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, Surface s) {
    tris_.push_back({(a - origin_w_).cast<float>(), (b - origin_w_).cast<float>(), (c - origin_w_).cast<float>(), s});
  }
  void quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Eigen::Vector3d& d,
            Surface s) {
    tri(a, b, c, s);
    tri(a, c, d, s);
  }
  // Box centred at c with unit axes ax (columns) and half sizes h; the bottom face is optional.
  void box(const Eigen::Vector3d& c, const Eigen::Matrix3d& ax, const Eigen::Vector3d& h, Surface s,
           bool bottom = false) {
    auto p = [&](int i, int j, int k) {
      return Eigen::Vector3d(c + ax.col(0) * (i ? h.x() : -h.x()) + ax.col(1) * (j ? h.y() : -h.y()) +
                             ax.col(2) * (k ? h.z() : -h.z()));
    };
    quad(p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1), s);  // top
    if (bottom) quad(p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0), s);
    quad(p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1), s);
    quad(p(0, 1, 0), p(0, 1, 1), p(1, 1, 1), p(1, 1, 0), s);
    quad(p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0), s);
    quad(p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1), s);
  }
  std::vector<SceneTriangle> take() { return std::move(tris_); }
  std::size_t size() const { return tris_.size(); }

 private:
  Eigen::Vector3d origin_w_;
  std::vector<SceneTriangle> tris_;
};

// A cross-section frame: ring point = p + y * ey + z * ez.
struct Ring {
  Eigen::Vector3d p, ey, ez;
  Eigen::Vector3d at(double y, double z) const { return p + y * ey + z * ez; }
};

struct ProfileEdge {
  double y0, z0, y1, z1;
  Surface surface;
};

// Quads of each profile edge between consecutive rings; segment j is skipped when !keep[j].
void sweep(MeshBuilder& mesh, const std::vector<Ring>& rings, const std::vector<ProfileEdge>& profile,
           const std::vector<bool>* keep = nullptr) {
  for (std::size_t j = 0; j + 1 < rings.size(); ++j) {
    if (keep != nullptr && !(*keep)[j]) continue;
    const Ring& a = rings[j];
    const Ring& b = rings[j + 1];
    for (const ProfileEdge& e : profile) {
      mesh.quad(a.at(e.y0, e.z0), b.at(e.y0, e.z0), b.at(e.y1, e.z1), a.at(e.y1, e.z1), e.surface);
    }
  }
}

// The closed 60 kg/m rail outline (bottom omitted: it rests on the sleepers).
const std::vector<ProfileEdge>& railProfile() {
  static const std::vector<ProfileEdge> kProfile = [] {
    const double hw = kRailHeadHalfWidthM, ww = kRailWebHalfWidthM, fw = kRailFootHalfWidthM;
    const std::vector<std::pair<double, double>> pts = {
        {fw, -kRailHeightM},          {fw, -kRailFootEdgeDepthM}, {ww, -kRailFootTopDepthM},
        {ww, -kRailHeadNeckDepthM},   {hw, -kRailHeadDepthM},     {hw, 0.0},
        {-hw, 0.0},                   {-hw, -kRailHeadDepthM},    {-ww, -kRailHeadNeckDepthM},
        {-ww, -kRailFootTopDepthM},   {-fw, -kRailFootEdgeDepthM}, {-fw, -kRailHeightM}};
    std::vector<ProfileEdge> edges;
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
      const bool head = pts[i].second == 0.0 && pts[i + 1].second == 0.0;
      edges.push_back({pts[i].first, pts[i].second, pts[i + 1].first, pts[i + 1].second,
                       head ? Surface::kRailHead : Surface::kRailSide});
    }
    return edges;
  }();
  return kProfile;
}

// Square tube profile (wire, cable) of side a, centred laterally on y, with its bottom at z_bottom.
std::vector<ProfileEdge> squareProfile(double y, double z_bottom, double a, Surface s) {
  const double h = 0.5 * a;
  return {{y - h, z_bottom, y + h, z_bottom, s},
          {y + h, z_bottom, y + h, z_bottom + a, s},
          {y + h, z_bottom + a, y - h, z_bottom + a, s},
          {y - h, z_bottom + a, y - h, z_bottom, s}};
}

// Ring chainages from a to b (a < b): n equal steps of at most `step`; the same (a, b, step)
// always gives the same chainages, so shared tile borders match.
std::vector<double> ringChainages(double a, double b, double step) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a) / step - 1e-9)));
  std::vector<double> s(n + 1);
  for (int i = 0; i <= n; ++i) s[i] = i == n ? b : a + (b - a) * i / n;
  return s;
}

class TileGenerator {
 public:
  TileGenerator(const Track& track, const SceneConfig& cfg, std::uint64_t seed, long index)
      : track_(track), cfg_(cfg), seed_(streamSeed(seed, kStreamScene)), index_(index) {
    s0_ = index * cfg.tile_length_m;
    s1_ = std::min((index + 1) * cfg.tile_length_m, track.length());
    if (s1_ <= s0_) s1_ = s0_ + 1e-3;  // degenerate last tile
    origin_w_ = track.centreline(0.5 * (s0_ + s1_));
  }

  std::shared_ptr<const SceneTile> build() {
    MeshBuilder mesh(origin_w_);
    rails(mesh);
    sleepers(mesh);
    ballastAndGround(mesh);
    catenary(mesh);
    stations(mesh);
    tunnels(mesh);
    clutter(mesh, +1);
    clutter(mesh, -1);
    return std::make_shared<const SceneTile>(mesh.take(), origin_w_);
  }

 private:
  // Geometry levels relative to the top of rail, in the track frame.
  double sleeperTopZ() const { return -kRailHeightM; }
  double ballastTopZ() const { return sleeperTopZ() - kBallastBelowSleeperTopM; }
  double formationZ() const { return sleeperTopZ() - cfg_.ballast_depth_m; }

  // Level frame at s: x along the heading, y left (horizontal), z up; p on the design centreline.
  Ring levelRing(double s) const {
    const double psi = track_.heading(s);
    return {track_.centreline(s), Eigen::Vector3d(-std::sin(psi), std::cos(psi), 0.0), Eigen::Vector3d::UnitZ()};
  }
  Eigen::Matrix3d levelAxes(double s) const {
    const double psi = track_.heading(s);
    Eigen::Matrix3d ax;
    ax.col(0) = Eigen::Vector3d(std::cos(psi), std::sin(psi), 0.0);
    ax.col(1) = Eigen::Vector3d(-std::sin(psi), std::cos(psi), 0.0);
    ax.col(2) = Eigen::Vector3d::UnitZ();
    return ax;
  }
  // Track frame (with cant) at s on the design centreline.
  Ring trackRing(double s) const {
    const Eigen::Matrix3d r = track_.frame(s);
    return {track_.centreline(s), r.col(1), r.col(2)};
  }

  bool tunnelOrNearPortal(double s, double clearance) const {
    return track_.inTunnel(s) || track_.distanceToPortal(s) < clearance;
  }

  // Siding offset (m, >= 0, to the right) of the station loops at chainage s.
  double sidingOffset(double s) const {
    double off = 0.0;
    const double t = cfg_.turnout_offset_m;
    const double dl = std::min(kTurnoutDivergeLengthM, t);
    for (const Station& st : track_.config().stations) {
      const double a = st.at_m - t, b = st.at_m + t;
      if (s <= a || s >= b) continue;
      double f = 1.0;
      if (s < a + dl) f = 0.5 * (1.0 - std::cos(kPi * (s - a) / dl));
      if (s > b - dl) f = std::min(f, 0.5 * (1.0 - std::cos(kPi * (b - s) / dl)));
      off = std::max(off, kSidingOffsetM * f);
    }
    return off;
  }

  void rails(MeshBuilder& mesh) const {
    const std::vector<double> ss = ringChainages(s0_, s1_, kRailStepM);
    for (const RailSide side : {RailSide::kLeft, RailSide::kRight}) {
      std::vector<Ring> rings;
      for (const double s : ss) {
        const Eigen::Matrix3d r =
            track_.frame(s) * Eigen::AngleAxisd(track_.irregularity(s).z(), Eigen::Vector3d::UnitX()).toRotationMatrix();
        rings.push_back({track_.railHeadActual(s, side), r.col(1), r.col(2)});
      }
      sweep(mesh, rings, railProfile());
    }
    // Siding rails of the station loops (design geometry, no irregularities).
    const double half = 0.5 * track_.config().rail_head_distance_m;
    std::vector<double> off(ss.size());
    bool any = false;
    for (std::size_t i = 0; i < ss.size(); ++i) any |= (off[i] = sidingOffset(ss[i])) > 0.0;
    if (!any) return;
    for (const double rail_y : {half, -half}) {  // siding's left and right rail relative to its centre
      std::vector<Ring> rings;
      std::vector<bool> keep(ss.size() - 1);
      for (std::size_t i = 0; i < ss.size(); ++i) {
        const Ring tr = trackRing(ss[i]);
        rings.push_back({tr.at(-off[i] + rail_y, 0.0), tr.ey, tr.ez});
      }
      auto clear = [&](std::size_t i) {
        if (off[i] <= 0.0) return false;
        const double y = -off[i] + rail_y;
        return std::abs(y - half) >= kSidingRailGapM && std::abs(y + half) >= kSidingRailGapM;
      };
      for (std::size_t j = 0; j + 1 < ss.size(); ++j) keep[j] = clear(j) && clear(j + 1);
      sweep(mesh, rings, railProfile(), &keep);
    }
  }

  void sleeperBox(MeshBuilder& mesh, double s, double y_centre, double length) const {
    const Ring r = trackRing(s);
    Eigen::Matrix3d ax = track_.frame(s);
    const double hz = 0.5 * cfg_.sleeper_height_m;
    mesh.box(r.at(y_centre, sleeperTopZ() - hz), ax,
             Eigen::Vector3d(0.5 * cfg_.sleeper_width_m, 0.5 * length, hz), Surface::kSleeper);
  }

  void sleepers(MeshBuilder& mesh) const {
    const double sp = cfg_.sleeper_spacing_m;
    const long k0 = static_cast<long>(std::ceil(s0_ / sp - 1e-9));
    for (long k = k0;; ++k) {
      const double s = k * sp;
      if (s >= s1_ || s > track_.length()) break;
      const double off = sidingOffset(s);
      if (off > 0.0 && off < kLongSleeperMaxOffsetM) {  // turnout: long common sleepers
        sleeperBox(mesh, s, -0.5 * off, cfg_.sleeper_length_m + off);
        continue;
      }
      sleeperBox(mesh, s, 0.0, cfg_.sleeper_length_m);
      if (off > 0.0) sleeperBox(mesh, s, -off, cfg_.sleeper_length_m);
    }
  }

  // Ballast ring count of a tile of length len: a multiple of kGroundRatioMid * kGroundRatioFar so
  // the coarser ground rings are every few ballast rings.
  static long ballastRings(double len) {
    const long m = kGroundRatioNear * kGroundRatioMid;
    return m * std::max(1L, static_cast<long>(std::ceil(len / (m * kBallastStepM) - 1e-9)));
  }

  // Triangles between an inner polyline (fine, n + 1 points) and an outer one (n / ratio + 1
  // points), watertight along both (a fan per coarse segment). Segments whose mid chainage is in
  // a tunnel are left out (no ground inside tunnels).
  void joinStrips(MeshBuilder& mesh, const std::vector<Eigen::Vector3d>& in, const std::vector<Eigen::Vector3d>& out,
                  const std::vector<double>& s_in, long ratio) const {
    const long n_out = static_cast<long>(out.size()) - 1;
    auto open = [&](double s) { return !track_.inTunnel(s); };
    for (long c = 0; c < n_out; ++c) {
      const long j0 = c * ratio, j1 = j0 + ratio, jm = j0 + ratio / 2;
      for (long j = j0; j < j1; ++j) {
        if (!open(0.5 * (s_in[j] + s_in[j + 1]))) continue;
        mesh.tri(in[j], in[j + 1], j < jm ? out[c] : out[c + 1], Surface::kGround);
      }
      if (open(0.5 * (s_in[j0] + s_in[j1]))) mesh.tri(in[jm], out[c + 1], out[c], Surface::kGround);
    }
  }

  void ballastAndGround(MeshBuilder& mesh) const {
    const long n_rings = ballastRings(s1_ - s0_);
    std::vector<double> ss(n_rings + 1);
    for (long i = 0; i <= n_rings; ++i) ss[i] = i == n_rings ? s1_ : s0_ + (s1_ - s0_) * i / n_rings;
    const long k_base = index_ * ballastRings(cfg_.tile_length_m);
    const double top = ballastTopZ(), form = formationZ();
    const double shoulder = cfg_.ballast_slope * (top - form);
    const double w_left = 0.5 * cfg_.ballast_top_width_m;
    // Lateral nodes per ring (W points): toe R, mid-shoulder R, top (kBallastTopCells + 1), mid L, toe L.
    const int n_nodes = kBallastTopCells + 5;
    std::vector<std::vector<Eigen::Vector3d>> nodes(ss.size());
    // Ground polylines per side (0 right, 1 left): toe (every ring), near (every kGroundRatioNear
    // rings), mid and far (every kGroundRatioNear * kGroundRatioMid rings).
    std::array<std::vector<Eigen::Vector3d>, 2> toe, near, mid, far;
    std::vector<double> s_near, s_mid;
    for (std::size_t i = 0; i < ss.size(); ++i) {
      const double s = ss[i];
      const Ring r = trackRing(s);
      const double w_right = w_left + sidingOffset(s);
      const std::uint64_t k = static_cast<std::uint64_t>(k_base + static_cast<long>(i));
      auto bump = [&](int j) { return kBallastBumpM * hashSigned(seed_ + kStreamBallast, k, static_cast<std::uint64_t>(j)); };
      std::vector<Eigen::Vector3d>& n = nodes[i];
      n.resize(n_nodes);
      n[0] = r.at(-(w_right + shoulder), form);
      n[1] = r.at(-(w_right + 0.5 * shoulder), 0.5 * (top + form) + bump(1));
      for (int j = 0; j <= kBallastTopCells; ++j) {
        const double y = -w_right + (w_left + w_right) * j / kBallastTopCells;
        n[2 + j] = r.at(y, top + bump(2 + j));
      }
      n[n_nodes - 2] = r.at(w_left + 0.5 * shoulder, 0.5 * (top + form) + bump(n_nodes - 2));
      n[n_nodes - 1] = r.at(w_left + shoulder, form);
      // Ground: level outward from each toe.
      toe[0].push_back(n[0]);
      toe[1].push_back(n[n_nodes - 1]);
      const long ii = static_cast<long>(i);
      if (ii % kGroundRatioNear != 0) continue;
      const Ring lv = levelRing(s);
      const std::array<double, 2> toe_dist = {w_right + shoulder, w_left + shoulder};
      auto outward = [&](int side, double dist) {
        const double d = std::max(dist - toe_dist[side], 0.1);
        if (side == 0) return Eigen::Vector3d(toe[0].back() - d * lv.ey);
        return Eigen::Vector3d(toe[1].back() + d * lv.ey);
      };
      s_near.push_back(s);
      for (int side = 0; side < 2; ++side) near[side].push_back(outward(side, std::max(kGroundNearM, toe_dist[side] + 0.5)));
      if (ii % (kGroundRatioNear * kGroundRatioMid) != 0) continue;
      s_mid.push_back(s);
      const double kappa = std::abs(track_.curvature(s));
      const double far_dist = kappa > 0.0 ? std::min(kGroundFarM, 0.5 / kappa) : kGroundFarM;
      for (int side = 0; side < 2; ++side) {
        mid[side].push_back(outward(side, std::max(kGroundMidM, toe_dist[side] + 1.0)));
        far[side].push_back(outward(side, std::max(far_dist, toe_dist[side] + 2.0)));
      }
    }
    for (std::size_t i = 0; i + 1 < ss.size(); ++i) {
      const std::vector<Eigen::Vector3d>& a = nodes[i];
      const std::vector<Eigen::Vector3d>& b = nodes[i + 1];
      for (int j = 0; j + 1 < n_nodes; ++j) mesh.quad(a[j], b[j], b[j + 1], a[j + 1], Surface::kBallast);
    }
    for (int side = 0; side < 2; ++side) {
      joinStrips(mesh, toe[side], near[side], ss, kGroundRatioNear);
      joinStrips(mesh, near[side], mid[side], s_near, kGroundRatioMid);
      joinStrips(mesh, mid[side], far[side], s_mid, 1);
    }
  }

  // Tunnel arch geometry (relative to top of rail on the level frame).
  double tunnelRadius() const {
    // Clear area above top of rail: 2 R h + pi R^2 / 2 = A  ->  R = (-2h + sqrt(4h^2 + 2 pi A)) / pi.
    const double h = kTunnelWallHeightM, a = cfg_.tunnel_clear_area_m2;
    return (-2.0 * h + std::sqrt(4.0 * h * h + 2.0 * kPi * a)) / kPi;
  }
  double tunnelApex() const { return kTunnelWallHeightM + tunnelRadius(); }

  void catenary(MeshBuilder& mesh) const {
    const double hw = cfg_.contact_wire_height_m;
    const std::vector<double> ss = ringChainages(s0_, s1_, kRailStepM);
    std::vector<Ring> rings;
    std::vector<bool> open(ss.size() - 1), tunnel(ss.size() - 1);
    for (const double s : ss) rings.push_back(levelRing(s));
    for (std::size_t j = 0; j + 1 < ss.size(); ++j) {
      tunnel[j] = track_.inTunnel(0.5 * (ss[j] + ss[j + 1]));
      open[j] = !tunnel[j];
    }
    sweep(mesh, rings, squareProfile(0.0, hw, kWireSizeM, Surface::kContactWire));
    const double messenger_open = hw + kMessengerAboveWireM;
    const double messenger_tunnel = std::min(messenger_open, tunnelApex() - kMinMessengerGapM);
    sweep(mesh, rings, squareProfile(0.0, messenger_open, kWireSizeM, Surface::kContactWire), &open);
    if (messenger_tunnel > hw + kWireSizeM + kDropperSizeM) {
      sweep(mesh, rings, squareProfile(0.0, messenger_tunnel, kWireSizeM, Surface::kContactWire), &tunnel);
    }
    // Masts (left side) with cantilevers; in tunnels a hanger from the vault instead.
    const double sp = cfg_.mast_spacing_m;
    const long k0 = static_cast<long>(std::ceil(s0_ / sp - 0.5 - 1e-9));
    for (long k = k0;; ++k) {
      const double s = (k + 0.5) * sp;
      if (s >= s1_ || s > track_.length()) break;
      const Ring lv = levelRing(s);
      const Eigen::Matrix3d ax = levelAxes(s);
      if (track_.inTunnel(s)) {
        if (messenger_tunnel <= hw) continue;
        const double z0 = messenger_tunnel + kWireSizeM, z1 = tunnelApex() + 0.1;
        mesh.box(lv.at(kTunnelHangerSizeM, 0.5 * (z0 + z1)), ax,
                 Eigen::Vector3d(0.5 * kTunnelHangerSizeM, 0.5 * kTunnelHangerSizeM, 0.5 * (z1 - z0)), Surface::kCantilever);
        continue;
      }
      if (track_.distanceToPortal(s) < kPortalMastClearanceM) continue;
      const double y = cfg_.mast_offset_m;
      const double zb = -kMastBuriedM, zt = cfg_.mast_height_m;
      mesh.box(lv.at(y, 0.5 * (zb + zt)), ax, Eigen::Vector3d(0.5 * kMastSizeM, 0.5 * kMastSizeM, 0.5 * (zt - zb)),
               Surface::kMast);
      const double zc = messenger_open + kWireSizeM + 0.5 * kCantileverSizeM;
      const double y0 = -kCantileverReachPastCentreM, y1 = y - 0.5 * kMastSizeM;
      mesh.box(lv.at(0.5 * (y0 + y1), zc), ax,
               Eigen::Vector3d(0.5 * kCantileverSizeM, 0.5 * (y1 - y0), 0.5 * kCantileverSizeM), Surface::kCantilever,
               true);
      // Dropper from the contact wire to the cantilever, beside the wire centre line.
      const double zd0 = hw + kWireSizeM, zd1 = zc - 0.5 * kCantileverSizeM;
      mesh.box(lv.at(0.5 * (kWireSizeM + kDropperSizeM), 0.5 * (zd0 + zd1)), ax,
               Eigen::Vector3d(0.5 * kDropperSizeM, 0.5 * kDropperSizeM, 0.5 * (zd1 - zd0)), Surface::kCantilever);
    }
  }

  void stations(MeshBuilder& mesh) const {
    for (const Station& st : track_.config().stations) {
      const double a = std::max(s0_, st.at_m - cfg_.station_half_length_m);
      const double b = std::min(s1_, st.at_m + cfg_.station_half_length_m);
      if (b <= a) continue;
      std::vector<Ring> rings;
      for (const double s : ringChainages(a, b, kRailStepM)) rings.push_back(levelRing(s));
      const double y0 = cfg_.platform_offset_m, y1 = y0 + kPlatformWidthM;
      const double zt = cfg_.platform_height_m, zb = formationZ();
      sweep(mesh, rings,
            {{y0, zb, y0, zt, Surface::kPlatform}, {y0, zt, y1, zt, Surface::kPlatform},
             {y1, zt, y1, zb, Surface::kPlatform}});
      for (const double s_end : {st.at_m - cfg_.station_half_length_m, st.at_m + cfg_.station_half_length_m}) {
        if (s_end < s0_ || s_end >= s1_) continue;
        const Ring r = levelRing(s_end);
        mesh.quad(r.at(y0, zb), r.at(y1, zb), r.at(y1, zt), r.at(y0, zt), Surface::kPlatform);
      }
    }
  }

  void tunnels(MeshBuilder& mesh) const {
    const double rad = tunnelRadius(), hw = kTunnelWallHeightM;
    const double zf = formationZ() - kTunnelFloorBelowFormationM;
    // Wall profile from the left floor corner over the vault to the right floor corner.
    std::vector<std::pair<double, double>> arch;
    arch.push_back({rad, zf});
    for (int i = 0; i <= kTunnelVaultSegments; ++i) {
      const double phi = kPi * i / kTunnelVaultSegments;
      arch.push_back({rad * std::cos(phi), hw + rad * std::sin(phi)});
    }
    arch.push_back({-rad, zf});
    std::vector<ProfileEdge> profile;
    for (std::size_t i = 0; i + 1 < arch.size(); ++i) {
      profile.push_back({arch[i].first, arch[i].second, arch[i + 1].first, arch[i + 1].second, Surface::kTunnelWall});
    }
    profile.push_back({-rad, zf, rad, zf, Surface::kTunnelWall});  // floor
    const double cable_y = rad - kBracketReachM + 0.5 * kCableSizeM;
    const std::vector<ProfileEdge> cable_l = squareProfile(cable_y, kBracketHeightM + kBracketSizeM, kCableSizeM,
                                                           Surface::kCableBracket);
    const std::vector<ProfileEdge> cable_r = squareProfile(-cable_y, kBracketHeightM + kBracketSizeM, kCableSizeM,
                                                           Surface::kCableBracket);
    for (const ChainageInterval& t : track_.config().tunnels) {
      const double a = std::max(s0_, t.from_m), b = std::min(s1_, t.to_m);
      if (b <= a) continue;
      std::vector<Ring> rings;
      for (const double s : ringChainages(a, b, kRailStepM)) rings.push_back(levelRing(s));
      sweep(mesh, rings, profile);
      sweep(mesh, rings, cable_l);
      sweep(mesh, rings, cable_r);
      // Portal collars.
      for (const double sp : {t.from_m, t.to_m}) {
        if (sp < s0_ || sp >= s1_) continue;
        const Ring r = levelRing(sp);
        const double out = kPortalThicknessM;
        for (std::size_t i = 0; i + 1 < arch.size(); ++i) {
          auto outer = [&](std::size_t k) {
            const double y = arch[k].first, z = arch[k].second;
            if (z <= hw) return Eigen::Vector3d(r.at(y > 0 ? y + out : y - out, z));
            const double phi = std::atan2(z - hw, y);
            return Eigen::Vector3d(r.at((rad + out) * std::cos(phi), hw + (rad + out) * std::sin(phi)));
          };
          mesh.quad(r.at(arch[i].first, arch[i].second), outer(i), outer(i + 1), r.at(arch[i + 1].first, arch[i + 1].second),
                    Surface::kTunnelWall);
        }
      }
      // Cable brackets on both walls and lamps on the left side of the vault.
      const double bs = cfg_.tunnel_bracket_spacing_m;
      for (long k = static_cast<long>(std::ceil(a / bs - 1e-9));; ++k) {
        const double s = k * bs;
        if (s >= b) break;
        const Ring lv = levelRing(s);
        const Eigen::Matrix3d ax = levelAxes(s);
        for (const double side : {1.0, -1.0}) {
          mesh.box(lv.at(side * (rad - 0.5 * kBracketReachM), kBracketHeightM + 0.5 * kBracketSizeM), ax,
                   Eigen::Vector3d(0.5 * kBracketSizeM, 0.5 * kBracketReachM, 0.5 * kBracketSizeM), Surface::kCableBracket,
                   true);
        }
      }
      const double ls = cfg_.tunnel_lamp_spacing_m;
      for (long k = static_cast<long>(std::ceil(a / ls - 1e-9));; ++k) {
        const double s = k * ls;
        if (s >= b) break;
        const Ring lv = levelRing(s);
        const Eigen::Matrix3d ax = levelAxes(s);
        const double rr = rad - 0.5 * kLampSizeM[1];
        mesh.box(lv.at(rr * std::cos(kLampAngleRad), hw + rr * std::sin(kLampAngleRad)), ax,
                 Eigen::Vector3d(0.5 * kLampSizeM[0], 0.5 * kLampSizeM[1], 0.5 * kLampSizeM[2]), Surface::kTunnelLamp, true);
      }
    }
  }

  bool inTown(double s) const {
    for (const Station& st : track_.config().stations) {
      if (std::abs(s - st.at_m) <= cfg_.town_radius_m) return true;
    }
    return false;
  }

  // Ground level (relative to top of rail) beside the track at chainage s on `side`.
  double groundZ(double s, double side) const {
    const Ring r = trackRing(s);
    const double w = 0.5 * cfg_.ballast_top_width_m + cfg_.ballast_slope * (ballastTopZ() - formationZ());
    return (r.at(side * w, formationZ()).z() - r.p.z());
  }

  // A box beside the track: along-track centre s, lateral centre y (signed), sizes, base at ground.
  void groundBox(MeshBuilder& mesh, double s, double y, double len, double depth, double height, double base_z,
                 Surface surf) const {
    const Ring lv = levelRing(s);
    mesh.box(lv.at(y, base_z + 0.5 * height), levelAxes(s), Eigen::Vector3d(0.5 * len, 0.5 * depth, 0.5 * height), surf);
  }

  // A wall (fence, noise barrier) following the track from s_a to s_b at lateral centre y.
  void trackWall(MeshBuilder& mesh, double s_a, double s_b, double y, double thick, double height, double base_z,
                 Surface surf) const {
    std::vector<Ring> rings;
    for (const double s : ringChainages(s_a, s_b, kClutterSweepStepM)) rings.push_back(levelRing(s));
    const double y0 = y - 0.5 * thick, y1 = y + 0.5 * thick, z1 = base_z + height;
    sweep(mesh, rings, {{y0, base_z, y0, z1, surf}, {y0, z1, y1, z1, surf}, {y1, z1, y1, base_z, surf}});
    for (const Ring& r : {rings.front(), rings.back()}) mesh.quad(r.at(y0, base_z), r.at(y1, base_z), r.at(y1, z1), r.at(y0, z1), surf);
  }

  void clutter(MeshBuilder& mesh, int side_sign) const {
    const double side = side_sign;
    Random rng(streamSeed(streamSeed(seed_, static_cast<std::uint64_t>(index_)),
                          side_sign > 0 ? kStreamClutterLeft : kStreamClutterRight));
    const double rate_max = std::max(cfg_.clutter_town_per_100m, cfg_.clutter_country_per_100m) / 100.0;  // 1/m
    if (!(rate_max > 0.0)) return;
    double s = s0_;
    for (;;) {
      s += rng.exponential(1.0 / rate_max);
      if (s >= s1_) break;
      // Every candidate draws the same number of values, accepted or not.
      const double u_accept = rng.uniform(), u_kind = rng.uniform();
      const double u[6] = {rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform()};
      const bool town = inTown(s);
      const double rate = (town ? cfg_.clutter_town_per_100m : cfg_.clutter_country_per_100m) / 100.0;
      if (u_accept >= rate / rate_max) continue;
      if (tunnelOrNearPortal(s, kPortalClutterClearanceM)) continue;
      // Nearest allowed lateral distance: past the siding's ballast on the right in stations.
      double min_off = std::max(cfg_.clutter_min_offset_m, kClearanceHalfWidthM);
      if (side_sign < 0) min_off += sidingOffset(s);
      const double max_off = std::max(cfg_.clutter_max_offset_m, min_off);
      const double z0 = groundZ(s, side);
      auto lerp = [](double lo, double hi, double t) { return lo + (hi - lo) * t; };
      // Kind weights: towns have buildings, fences, barriers; the country has trees.
      enum Kind { kBuilding, kTree, kFence, kBarrier, kSignal } kind;
      const std::array<double, 5> w_town = {0.40, 0.15, 0.20, 0.15, 0.10}, w_country = {0.15, 0.50, 0.15, 0.10, 0.10};
      const auto& w = town ? w_town : w_country;
      double acc = 0.0;
      int ki = 4;
      for (int i = 0; i < 5; ++i) {
        acc += w[i];
        if (u_kind < acc) {
          ki = i;
          break;
        }
      }
      kind = static_cast<Kind>(ki);
      switch (kind) {
        case kBuilding: {
          const double len = lerp(8.0, 25.0, u[0]), depth = lerp(6.0, 15.0, u[1]);
          const double height = town ? lerp(5.0, 20.0, u[2]) : lerp(3.5, 8.0, u[2]);
          const double near = lerp(min_off, std::max(min_off, max_off - depth), u[3]);
          groundBox(mesh, s, side * (near + 0.5 * depth), len, depth, height, z0, Surface::kBuilding);
          break;
        }
        case kTree: {
          const double crown_r = lerp(1.2, 3.0, u[0]), trunk_h = lerp(1.5, 4.0, u[1]);
          const double y = side * lerp(min_off + crown_r, std::max(min_off + crown_r, max_off - crown_r), u[2]);
          const double trunk = 0.3;
          groundBox(mesh, s, y, trunk, trunk, trunk_h + 0.5 * crown_r, z0, Surface::kTreeTrunk);
          // Crown: a hexagonal bipyramid (12 triangles), rotated by a seeded angle.
          const Ring lv = levelRing(s);
          const Eigen::Vector3d c = lv.at(y, z0 + trunk_h + crown_r);
          const Eigen::Vector3d ex = levelAxes(s).col(0), ey = lv.ey, ez = Eigen::Vector3d::UnitZ();
          const Eigen::Vector3d top = c + 1.2 * crown_r * ez, bot = c - 0.8 * crown_r * ez;
          std::array<Eigen::Vector3d, 6> ring;
          for (int i = 0; i < 6; ++i) {
            const double a = 2.0 * kPi * (i + u[3]) / 6.0;
            ring[i] = c + crown_r * (std::cos(a) * ex + std::sin(a) * ey);
          }
          for (int i = 0; i < 6; ++i) {
            mesh.tri(ring[i], ring[(i + 1) % 6], top, Surface::kTreeCrown);
            mesh.tri(ring[(i + 1) % 6], ring[i], bot, Surface::kTreeCrown);
          }
          break;
        }
        case kFence: {
          const double len = lerp(10.0, 40.0, u[0]), height = lerp(1.2, 2.0, u[1]);
          const double thick = 0.05;
          const double y = side * lerp(min_off + 0.5 * thick, std::max(min_off + 0.5 * thick, std::min(max_off, min_off + 10.0)), u[2]);
          trackWall(mesh, s, std::min(s + len, track_.length()), y, thick, height, z0, Surface::kFence);
          break;
        }
        case kBarrier: {
          const double len = lerp(20.0, 60.0, u[0]), height = lerp(2.0, 4.0, u[1]);
          const double thick = 0.2;
          const double y = side * lerp(min_off + 0.5 * thick, std::max(min_off + 0.5 * thick, std::min(max_off, min_off + 4.0)), u[2]);
          double s_end = std::min(s + len, track_.length());
          for (double x = s; x < s_end; x += kClutterSweepStepM) {  // barriers stop at portals
            if (track_.inTunnel(x)) {
              s_end = x;
              break;
            }
          }
          if (s_end > s + kClutterSweepStepM) trackWall(mesh, s, s_end, y, thick, height, z0, Surface::kNoiseBarrier);
          break;
        }
        case kSignal: {
          const double y = side * lerp(min_off + 0.2, std::max(min_off + 0.2, std::min(max_off, min_off + 1.0)), u[0]);
          const double pole_h = lerp(3.5, 5.0, u[1]);
          groundBox(mesh, s, y, 0.15, 0.15, pole_h, z0, Surface::kSignalPost);
          groundBox(mesh, s, y, 0.3, 0.4, 0.8, z0 + pole_h, Surface::kSignalPost);
          break;
        }
      }
    }
  }

  const Track& track_;
  const SceneConfig& cfg_;
  std::uint64_t seed_;
  long index_;
  double s0_ = 0.0, s1_ = 0.0;
  Eigen::Vector3d origin_w_;
};

}  // namespace

long sceneTileCount(const Track& track, const SceneConfig& config) {
  return std::max(1L, static_cast<long>(std::ceil(track.length() / config.tile_length_m - 1e-9)));
}

std::shared_ptr<const SceneTile> generateSceneTile(const Track& track, const SceneConfig& config,
                                                   std::uint64_t seed, long index) {
  return TileGenerator(track, config, seed, index).build();
}

}  // namespace raillomer::sim
