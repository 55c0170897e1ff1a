#include "raillomer/io/geodesy.h"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/LocalCartesian.hpp>

namespace raillomer::io {

struct LocalEnu::Impl {
  GeographicLib::LocalCartesian cartesian;
};

LocalEnu::LocalEnu(const Geodetic& origin)
    : origin_(origin),
      impl_(std::make_unique<Impl>(Impl{GeographicLib::LocalCartesian(
          origin.lat_deg, origin.lon_deg, origin.height_m, GeographicLib::Geocentric::WGS84())})) {}

LocalEnu::~LocalEnu() = default;
LocalEnu::LocalEnu(const LocalEnu& other)
    : origin_(other.origin_), impl_(std::make_unique<Impl>(*other.impl_)) {}
LocalEnu& LocalEnu::operator=(const LocalEnu& other) {
  origin_ = other.origin_;
  impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}

Eigen::Vector3d LocalEnu::toEnu(const Geodetic& g) const {
  Eigen::Vector3d enu;
  impl_->cartesian.Forward(g.lat_deg, g.lon_deg, g.height_m, enu.x(), enu.y(), enu.z());
  return enu;
}

Geodetic LocalEnu::toGeodetic(const Eigen::Vector3d& enu) const {
  Geodetic g;
  impl_->cartesian.Reverse(enu.x(), enu.y(), enu.z(), g.lat_deg, g.lon_deg, g.height_m);
  return g;
}

Eigen::Vector3d geodeticToEcef(const Geodetic& g) {
  Eigen::Vector3d p;
  GeographicLib::Geocentric::WGS84().Forward(g.lat_deg, g.lon_deg, g.height_m, p.x(), p.y(), p.z());
  return p;
}

Geodetic ecefToGeodetic(const Eigen::Vector3d& p_ecef_m) {
  Geodetic g;
  GeographicLib::Geocentric::WGS84().Reverse(p_ecef_m.x(), p_ecef_m.y(), p_ecef_m.z(), g.lat_deg, g.lon_deg,
                                             g.height_m);
  return g;
}

}  // namespace raillomer::io
