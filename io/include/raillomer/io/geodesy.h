#pragma once
// WGS84 geodetic coordinates <-> local east-north-up (the W frame), through GeographicLib's
// LocalCartesian (exact ellipsoidal transformation, not a flat-earth approximation).
#include <memory>

#include <Eigen/Core>

namespace raillomer::io {

struct Geodetic {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double height_m = 0.0;  // ellipsoidal
};

// WGS84 geodetic <-> Earth-centred Earth-fixed (ECEF) Cartesian coordinates, metres (exact).
Eigen::Vector3d geodeticToEcef(const Geodetic& g);
Geodetic ecefToGeodetic(const Eigen::Vector3d& p_ecef_m);

class LocalEnu {
 public:
  explicit LocalEnu(const Geodetic& origin);
  ~LocalEnu();
  LocalEnu(const LocalEnu& other);
  LocalEnu& operator=(const LocalEnu& other);

  const Geodetic& origin() const { return origin_; }
  Eigen::Vector3d toEnu(const Geodetic& g) const;
  Geodetic toGeodetic(const Eigen::Vector3d& enu) const;

 private:
  struct Impl;
  Geodetic origin_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace raillomer::io
