// Scan-to-scan and scan-to-map registration on real scans nobody here made (../shared/data):
//   KITTI odometry seq 00 frames 0-5 (Velodyne HDL-64E), against poses.txt (the KITTI GT) and the
//   stereo VO estimates of ORB-SLAM2 and S-PTAM shipped with it;
//   fast_gicp's Velodyne HDL-32E scan pair, against its relative.txt.
// How far each reference can be trusted is in the folders' SOURCE.md; the tolerances below
// follow it (see each TEST_CASE).
//
// Feature extraction here is TEST CODE, not the library's: the front end's extractor
// (features.h) is written for Livox-style non-repetitive scans (regions over an 82 deg FoV),
// and these are 360 deg spinning scans whose files carry no ring index. So a spatial split by
// local PCA is used: voxel centroids (0.3 m), their 10 nearest neighbours (through LocalMap,
// the library's k-NN), the scatter's sqrt-eigenvalues s1 >= s2 >= s3 -> linearity (s1-s2)/s1 and
// planarity (s2-s3)/s1 (Demantke et al. 2011). Planes: planarity >= 0.6. Edges: linearity
// >= 0.7 AND a near-vertical direction: on a spinning LiDAR's far ground the 10 neighbours lie
// along one ring and look linear and horizontal, an artefact of the scan pattern rather than an
// edge; vertical lines (poles, trunks, facade corners) span several rings and are real.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Eigenvalues>

#include "data_path.h"
#include "raillomer/lidar/registration.h"
#include "raillomer_catch.h"

using namespace raillomer::lidar;

namespace {

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// KITTI velodyne .bin: little-endian float32 records (x, y, z, reflectance).
std::vector<Eigen::Vector3d> readKittiBin(const std::string& path) {
  const std::string bytes = readAll(path);
  if (bytes.size() % 16 != 0 || bytes.empty()) {
    throw std::runtime_error(path + ": size " + std::to_string(bytes.size()) +
                             " bytes, expected a non-zero multiple of 16 (float32 x y z reflectance)");
  }
  std::vector<Eigen::Vector3d> pts(bytes.size() / 16);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    float v[4];
    std::memcpy(v, bytes.data() + 16 * i, 16);
    pts[i] = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  return pts;
}

// PCD v0.7 with float32 x, y, z fields (any others skipped), DATA binary.
std::vector<Eigen::Vector3d> readPcdXyz(const std::string& path) {
  const std::string bytes = readAll(path);
  std::size_t pos = 0;
  int line_no = 0;
  std::vector<std::string> fields;
  std::vector<int> sizes;
  std::vector<char> types;
  std::size_t points = 0;
  for (;;) {
    const std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) throw std::runtime_error(path + ": header ends before DATA");
    const std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "FIELDS") {
      for (std::string f; ls >> f;) fields.push_back(f);
    } else if (key == "SIZE") {
      for (int s; ls >> s;) sizes.push_back(s);
    } else if (key == "TYPE") {
      for (char t; ls >> t;) types.push_back(t);
    } else if (key == "POINTS") {
      ls >> points;
    } else if (key == "DATA") {
      std::string kind;
      ls >> kind;
      if (kind != "binary") {
        throw std::runtime_error(path + ":" + std::to_string(line_no) + ": DATA " + kind + ", expected binary");
      }
      break;
    }
  }
  if (fields.size() != sizes.size() || fields.size() != types.size()) {
    throw std::runtime_error(path + ": FIELDS, SIZE and TYPE have different lengths");
  }
  std::size_t stride = 0;
  int offset[3] = {-1, -1, -1};
  for (std::size_t i = 0; i < fields.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (fields[i] == std::string(1, static_cast<char>('x' + a))) {
        if (sizes[i] != 4 || types[i] != 'F') throw std::runtime_error(path + ": field " + fields[i] + " is not float32");
        offset[a] = static_cast<int>(stride);
      }
    }
    stride += static_cast<std::size_t>(sizes[i]);
  }
  if (offset[0] < 0 || offset[1] < 0 || offset[2] < 0) throw std::runtime_error(path + ": no x y z fields");
  if (bytes.size() - pos < points * stride) {
    throw std::runtime_error(path + ": " + std::to_string(points) + " points of " + std::to_string(stride) +
                             " bytes announced, only " + std::to_string(bytes.size() - pos) + " bytes of data");
  }
  std::vector<Eigen::Vector3d> pts(points);
  for (std::size_t i = 0; i < points; ++i) {
    float v[3];
    for (int a = 0; a < 3; ++a) std::memcpy(&v[a], bytes.data() + pos + i * stride + offset[a], 4);
    pts[i] = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  return pts;
}

// KITTI 3x4 row-major matrices, one per line (poses), or "Tr: ..." in calib.txt.
Eigen::Isometry3d fromRow(const std::array<double, 12>& v) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = v[static_cast<std::size_t>(4 * r + c)];
  Eigen::Isometry3d T;
  T.matrix() = M;
  // Re-orthonormalize the rotation (text rounding at 1e-7 level).
  T.linear() = Eigen::Quaterniond(T.rotation()).normalized().toRotationMatrix();
  return T;
}

std::vector<Eigen::Isometry3d> readKittiPoses(const std::string& path, std::size_t count) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<Eigen::Isometry3d> poses;
  std::string line;
  while (poses.size() < count && std::getline(in, line)) {
    std::istringstream ls(line);
    std::array<double, 12> v{};
    for (double& x : v) {
      if (!(ls >> x)) {
        throw std::runtime_error(path + ":" + std::to_string(poses.size() + 1) + ": expected 12 numbers");
      }
    }
    poses.push_back(fromRow(v));
  }
  if (poses.size() < count) throw std::runtime_error(path + ": fewer than " + std::to_string(count) + " poses");
  return poses;
}

Eigen::Isometry3d readKittiTr(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("Tr:", 0) != 0) continue;
    std::istringstream ls(line.substr(3));
    std::array<double, 12> v{};
    for (double& x : v) {
      if (!(ls >> x)) throw std::runtime_error(path + ": Tr line: expected 12 numbers");
    }
    return fromRow(v);
  }
  throw std::runtime_error(path + ": no Tr: line");
}

Eigen::Isometry3d readMatrix4(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (!(in >> M(r, c))) throw std::runtime_error(path + ": expected 16 numbers (4x4 matrix)");
  Eigen::Isometry3d T;
  T.matrix() = M;
  T.linear() = Eigen::Quaterniond(T.rotation()).normalized().toRotationMatrix();
  return T;
}

// ---- test-only feature extraction (see the file comment) ----
struct ExtractConfig {
  double min_range_m = 3.0;   // KITTI: the car's roof and body return below ~2.5 m
  double max_range_m = 80.0;  // beyond, the HDL's points are too sparse for 10-NN within 1 m
  double leaf_m = 0.3;        // voxel of the map-side points (a LOAM-style map resolution)
  int k = 10;                 // neighbours of the local PCA
  double radius_m = 1.0;      // farthest neighbour allowed
  double min_planarity = 0.6;
  double min_linearity = 0.7;
  double min_vertical = 0.7;  // |u_z| of an edge direction (within 45 deg of vertical)
};

struct Scan {
  std::vector<Eigen::Vector3d> edges, planes;
};

struct VoxelKey {
  std::int64_t x, y, z;
  bool operator==(const VoxelKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct VoxelHash {
  std::size_t operator()(const VoxelKey& k) const {
    return static_cast<std::size_t>(k.x * 73856093LL ^ k.y * 19349663LL ^ k.z * 83492791LL);
  }
};

// Voxel centroids, in first-seen order (deterministic).
std::vector<Eigen::Vector3d> voxelCentroids(const std::vector<Eigen::Vector3d>& pts, double leaf_m) {
  std::unordered_map<VoxelKey, std::size_t, VoxelHash> index;
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> count;
  for (const auto& p : pts) {
    const VoxelKey key{static_cast<std::int64_t>(std::floor(p.x() / leaf_m)),
                       static_cast<std::int64_t>(std::floor(p.y() / leaf_m)),
                       static_cast<std::int64_t>(std::floor(p.z() / leaf_m))};
    const auto it = index.find(key);
    if (it == index.end()) {
      index.emplace(key, sum.size());
      sum.push_back(p);
      count.push_back(1);
    } else {
      sum[it->second] += p;
      ++count[it->second];
    }
  }
  for (std::size_t i = 0; i < sum.size(); ++i) sum[i] /= count[i];
  return sum;
}

Scan extractFeatures(const std::vector<Eigen::Vector3d>& raw, const ExtractConfig& cfg) {
  std::vector<Eigen::Vector3d> kept;
  kept.reserve(raw.size());
  for (const auto& p : raw) {
    const double r = p.norm();
    if (std::isfinite(r) && r >= cfg.min_range_m && r <= cfg.max_range_m) kept.push_back(p);
  }
  const std::vector<Eigen::Vector3d> voxels = voxelCentroids(kept, cfg.leaf_m);
  LocalMap nn;
  nn.insertKeyframe(0, {}, voxels);
  Scan scan;
  MapNeighbor nb[LocalMap::kMaxNeighbors];
  for (const auto& p : voxels) {
    const int n = nn.kNearest(FeatureKind::Plane, p, cfg.k, nb);
    if (n < cfg.k || nb[n - 1].sq_dist_m2 > cfg.radius_m * cfg.radius_m) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) c += nb[i].p_w;
    c /= n;
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int i = 0; i < n; ++i) C += (nb[i].p_w - c) * (nb[i].p_w - c).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(C / n);
    const Eigen::Vector3d s = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending
    if (!(s(2) > 0.0)) continue;
    const double linearity = (s(2) - s(1)) / s(2);
    const double planarity = (s(1) - s(0)) / s(2);
    if (planarity >= cfg.min_planarity) {
      scan.planes.push_back(p);
    } else if (linearity >= cfg.min_linearity && std::abs(es.eigenvectors().col(2).z()) >= cfg.min_vertical) {
      scan.edges.push_back(p);
    }
  }
  return scan;
}

// The scan side uses a sparser subset of its planar points (one per 0.9 m voxel: each
// correspondence is a 5-NN search and a residual; 3-5 k planes constrain a pose amply).
Scan sparser(const Scan& s, double plane_leaf_m) {
  Scan out = s;
  out.planes = voxelCentroids(s.planes, plane_leaf_m);
  return out;
}

struct PoseError {
  double translation_m, rotation_deg;
};
PoseError poseError(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& reference) {
  const Eigen::Isometry3d d = reference.inverse() * estimate;
  return {d.translation().norm(), Eigen::AngleAxisd(d.rotation()).angle() * 180.0 / M_PI};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// KITTI seq 00 frames 0-5. References, all as LiDAR-frame relative poses T_v0_vk = Tr^-1 P_k Tr
// (P_k = T_cam0_0_cam0_k from a poses file, Tr = T_cam0_velo from calib.txt):
//  - poses.txt (KITTI GT). SOURCE.md check 3 + addendum: for frames 0-13 the OXTS had no valid
//    solution and the GT positions are interpolated at a constant 0.86 m per frame, while ICP,
//    both stereo VOs and the OXTS velocity give 0.67-0.76 m. So the GT is off by up to ~0.19 m
//    per frame, accumulating: tolerance 0.2 m x k (SOURCE.md: "not better than about 0.2 m").
//    Its orientation comes from the same filled-in solution; tolerance 0.3 deg x k (the GT's
//    yaw rate is half the ICP/VO one: 0.12 vs 0.18-0.27 deg per frame).
//  - ORB-SLAM2 and S-PTAM stereo estimates (reference_estimates/): independent of each other,
//    and SOURCE.md finds them consistent with ICP. Their disagreement is a measure of their
//    error; tolerance vs their mean: half their disagreement + 5 cm + 1 cm x k in translation
//    (5 cm: a registration of noisy 2 cm points at 0.3 m voxels; 1 cm per frame for the VOs'
//    own drift, ~1 % of 0.7 m), and half their disagreement + 0.1 deg in rotation.
// ---------------------------------------------------------------------------------------------

namespace {

struct KittiRefs {
  std::vector<Eigen::Isometry3d> gt, orb, sptam;  // T_v0_vk, k = 0..5
};

KittiRefs kittiReferences(const std::string& dir) {
  const Eigen::Isometry3d Tr = readKittiTr(dir + "/calib.txt");
  auto toVelo = [&](const std::vector<Eigen::Isometry3d>& cam) {
    std::vector<Eigen::Isometry3d> v;
    for (const auto& P : cam) v.push_back(Tr.inverse() * (cam[0].inverse() * P) * Tr);
    return v;
  };
  KittiRefs r;
  r.gt = toVelo(readKittiPoses(dir + "/poses.txt", 6));
  r.orb = toVelo(readKittiPoses(dir + "/reference_estimates/KITTI_00_ORB.txt", 6));
  r.sptam = toVelo(readKittiPoses(dir + "/reference_estimates/KITTI_00_SPTAM.txt", 6));
  return r;
}

// Mean of two nearby poses (translation mean, rotation half-way along the geodesic).
Eigen::Isometry3d meanPose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.translation() = 0.5 * (a.translation() + b.translation());
  m.linear() = Eigen::Quaterniond(a.rotation()).slerp(0.5, Eigen::Quaterniond(b.rotation())).toRotationMatrix();
  return m;
}

void checkKittiEstimate(const std::string& label, int k, const Eigen::Isometry3d& est, const KittiRefs& refs) {
  const PoseError e_gt = poseError(est, refs.gt[static_cast<std::size_t>(k)]);
  const Eigen::Isometry3d vo = meanPose(refs.orb[static_cast<std::size_t>(k)], refs.sptam[static_cast<std::size_t>(k)]);
  const PoseError e_vo = poseError(est, vo);
  const PoseError vo_spread = poseError(refs.orb[static_cast<std::size_t>(k)], refs.sptam[static_cast<std::size_t>(k)]);
  const double tol_vo_t = 0.5 * vo_spread.translation_m + 0.05 + 0.01 * k;
  const double tol_vo_r = 0.5 * vo_spread.rotation_deg + 0.1;
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(2);
  os << "KITTI " << label << " 0->" << k << ": |t| " << est.translation().norm() << " m; vs GT " << 100 * e_gt.translation_m
     << " cm " << e_gt.rotation_deg << " deg (tol " << 20.0 * k << " cm, " << 0.3 * k << " deg); vs stereo-VO mean "
     << 100 * e_vo.translation_m << " cm " << e_vo.rotation_deg << " deg (tol " << 100 * tol_vo_t << " cm, "
     << tol_vo_r << " deg; ORB/S-PTAM spread " << 100 * vo_spread.translation_m << " cm " << vo_spread.rotation_deg
     << " deg)";
  WARN(os.str());
  CHECK(e_gt.translation_m < 0.2 * k);
  CHECK(e_gt.rotation_deg < 0.3 * k);
  CHECK(e_vo.translation_m < tol_vo_t);
  CHECK(e_vo.rotation_deg < tol_vo_r);
}

std::vector<Scan> kittiScans(const std::string& dir, const ExtractConfig& cfg) {
  std::vector<Scan> scans;
  for (int k = 0; k < 6; ++k) {
    scans.push_back(extractFeatures(readKittiBin(dir + "/velodyne/00000" + std::to_string(k) + ".bin"), cfg));
  }
  return scans;
}

// Constant-velocity guess from the last two estimates.
Eigen::Isometry3d constantVelocity(const std::vector<Eigen::Isometry3d>& est) {
  if (est.size() < 2) return est.back();
  return est.back() * (est[est.size() - 2].inverse() * est.back());
}

}  // namespace

TEST_CASE("KITTI frames 0-5: scan-to-scan registration agrees with the references", "[lidar][data]") {
  const std::string dir = raillomer::test::dataPath("kitti_odometry_seq00_frames000000-000005");
  const KittiRefs refs = kittiReferences(dir);
  const ExtractConfig cfg;
  const std::vector<Scan> scans = kittiScans(dir, cfg);
  // Enough structure for a 6-DoF pose: thousands of planar points; the vertical-line edges are
  // few (poles and trunks of this street: tens per scan) and only add to the planes.
  for (const Scan& s : scans) {
    REQUIRE(s.planes.size() > 3000);
    REQUIRE(s.edges.size() > 10);
  }
  WARN("KITTI frame 0 features: " << scans[0].edges.size() << " edges, " << scans[0].planes.size() << " planes");
  const RegistrationConfig reg;
  std::vector<Eigen::Isometry3d> est = {Eigen::Isometry3d::Identity()};
  for (int k = 1; k <= 5; ++k) {
    // Frame 0 is the target; the guess for frame k is the constant-velocity prediction from
    // the previous estimates (identity for frame 1: a 0.7 m initial error).
    const Scan source = sparser(scans[static_cast<std::size_t>(k)], 0.9);
    const RegistrationResult r = registerScanToScan(scans[0].edges, scans[0].planes, source.edges, source.planes,
                                                    constantVelocity(est), reg);
    INFO(r.message);
    REQUIRE(r.ok);
    WARN("  scan-to-scan 0->" << k << ": outer " << r.outer_iterations << " converged " << r.converged << ", "
                              << r.num_edges << " edges, " << r.num_planes << " planes, plane residual RMS "
                              << r.plane_residuals.rms_m << " m");
    est.push_back(r.T_w_b);
    checkKittiEstimate("scan-to-scan", k, r.T_w_b, refs);
  }
}

TEST_CASE("KITTI frames 0-5: scan-to-map registration agrees with the references", "[lidar][data]") {
  const std::string dir = raillomer::test::dataPath("kitti_odometry_seq00_frames000000-000005");
  const KittiRefs refs = kittiReferences(dir);
  const ExtractConfig cfg;
  const std::vector<Scan> scans = kittiScans(dir, cfg);
  LocalMapConfig map_cfg;
  map_cfg.max_keyframes = 5;
  LocalMap map(map_cfg);
  map.insertKeyframe(0, scans[0].edges, scans[0].planes);  // W = the LiDAR frame of scan 0
  const RegistrationConfig reg;
  std::vector<Eigen::Isometry3d> est = {Eigen::Isometry3d::Identity()};
  for (int k = 1; k <= 5; ++k) {
    const Scan source = sparser(scans[static_cast<std::size_t>(k)], 0.9);
    const RegistrationResult r =
        registerScanToMap(map, source.edges, source.planes, constantVelocity(est), Eigen::Isometry3d::Identity(), reg);
    INFO(r.message);
    REQUIRE(r.ok);
    WARN("  scan-to-map 0->" << k << ": outer " << r.outer_iterations << ", " << r.num_edges << " edges, "
                             << r.num_planes << " planes, map " << map.numPoints(FeatureKind::Plane) << " plane points");
    est.push_back(r.T_w_b);
    checkKittiEstimate("scan-to-map", k, r.T_w_b, refs);
    // The new keyframe's (full, map-resolution) features into the map at the estimate.
    std::vector<Eigen::Vector3d> e_w, p_w;
    for (const auto& p : scans[static_cast<std::size_t>(k)].edges) e_w.push_back(r.T_w_b * p);
    for (const auto& p : scans[static_cast<std::size_t>(k)].planes) p_w.push_back(r.T_w_b * p);
    map.insertKeyframe(static_cast<std::uint64_t>(k), std::move(e_w), std::move(p_w));
  }
}

// ---------------------------------------------------------------------------------------------
// fast_gicp's HDL-32E pair. relative.txt is T_target_source (target 251370668, source
// 251371071), from the authors' own registration: a reference, not ground truth (SOURCE.md).
// Tolerance 5 cm and 1 deg: the bounds the authors' own test (src/test/gicp_test.cpp) holds their
// GICP/VGICP results to against this reference, i.e. the agreement they claim for it.
// ---------------------------------------------------------------------------------------------
TEST_CASE("Velodyne HDL-32E pair: scan-to-scan registration agrees with relative.txt", "[lidar][data]") {
  const std::string dir = raillomer::test::dataPath("fast_gicp_velodyne_scan_pair");
  const Eigen::Isometry3d T_target_source = readMatrix4(dir + "/relative.txt");
  ExtractConfig cfg;
  cfg.min_range_m = 1.0;  // SOURCE.md: returns at range 0 are invalid; filter below ~0.5-1 m
  const Scan target = extractFeatures(readPcdXyz(dir + "/251370668.pcd"), cfg);
  const Scan source = sparser(extractFeatures(readPcdXyz(dir + "/251371071.pcd"), cfg), 0.9);
  WARN("HDL-32E features: target " << target.edges.size() << " edges " << target.planes.size() << " planes; source "
                                   << source.edges.size() << " edges " << source.planes.size() << " planes");
  REQUIRE(target.planes.size() > 1000);
  for (bool forward : {true, false}) {
    // Forward: source into target from identity (0.49 m, 0.7 deg away). Backward: the other way.
    const RegistrationResult r =
        forward ? registerScanToScan(target.edges, target.planes, source.edges, source.planes,
                                     Eigen::Isometry3d::Identity(), RegistrationConfig())
                : registerScanToScan(source.edges, source.planes, sparser(target, 0.9).edges,
                                     sparser(target, 0.9).planes, Eigen::Isometry3d::Identity(), RegistrationConfig());
    INFO(r.message);
    REQUIRE(r.ok);
    const Eigen::Isometry3d est = forward ? r.T_w_b : r.T_w_b.inverse();
    const PoseError e = poseError(est, T_target_source);
    std::ostringstream os;
    os.setf(std::ios::fixed);
    os.precision(3);
    os << "HDL-32E pair " << (forward ? "forward" : "backward") << ": error " << 100 * e.translation_m << " cm, "
       << e.rotation_deg << " deg (tol 5 cm, 1 deg); outer " << r.outer_iterations << ", " << r.num_edges
       << " edges, " << r.num_planes << " planes, plane residual RMS " << r.plane_residuals.rms_m << " m";
    WARN(os.str());
    CHECK(e.translation_m < 0.05);
    CHECK(e.rotation_deg < 1.0);
  }
}
