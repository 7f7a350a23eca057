#pragma once
// WGS-84 geodesy and the local <-> ECEF transformation (thesis 4.1, 4.2).
//
// ECEF (_ecef): origin at the Earth's centre, x towards (lat 0, lon 0),
// z towards the north pole, y = z cross x.
// local (_local): origin at a geodetic point (lat, lon, h) on the WGS-84
// ellipsoid, x north, y west, z up along the ellipsoid normal (geodetic
// vertical). Its axes in ECEF are the columns of R_ecef_local:
//   north = [-sin(lat) cos(lon), -sin(lat) sin(lon), cos(lat)]
//   west  = [ sin(lon),          -cos(lon),          0       ]
//   up    = [ cos(lat) cos(lon),  cos(lat) sin(lon), sin(lat)]
// so that p_ecef = origin_ecef + R_ecef_local * p_local, and equivalently
//   R_ecef_local = Rz(lon) * Ry(-lat) * P,  P = [0 0 1; 0 -1 0; 1 0 0]
// (P takes local (N, W, U) at lat = lon = 0 to ECEF (+z, -y, +x)).
//
// DEPARTURE FROM THE TEXT: the printed eq. 4.2,
//   x_ecef = [c(lon) s(lon) 0; -s(lon) c(lon) 0; 0 0 1][c(lat) 0 s(lat); 0 1 0; -s(lat) 0 c(lat)]
//   x_l,
// is t3(lon) t2(-lat): at lat = lon = 0 it is the identity and would send
// local up (z) to the ECEF pole axis instead of ECEF +x, it has the wrong
// turning sense for both angles and it omits the origin offset. We use the
// derived matrix above (checked in tests/math/geodesy_test.cpp).
#include <Eigen/Core>

namespace quadgnc::math {

/// WGS-84 defining constants.
inline constexpr double kWgs84SemiMajorAxis_m = 6378137.0;
inline constexpr double kWgs84Flattening = 1.0 / 298.257223563;
inline constexpr double kWgs84EccentricitySquared = kWgs84Flattening * (2.0 - kWgs84Flattening);

/// Geodetic coordinates on WGS-84.
struct Geodetic {
  double latitude_rad = 0.0;   ///< geodetic latitude, [-pi/2, pi/2]
  double longitude_rad = 0.0;  ///< (-pi, pi]
  double altitude_m = 0.0;     ///< height above the ellipsoid
};

/// ECEF position of a geodetic point:
///   N = a / sqrt(1 - e^2 sin^2 lat),
///   x = (N + h) cos lat cos lon, y = (N + h) cos lat sin lon,
///   z = (N (1 - e^2) + h) sin lat.
[[nodiscard]] Eigen::Vector3d ecef_from_geodetic(const Geodetic& g);
/// Inverse of ecef_from_geodetic (iterative, converged to < 1e-12 rad;
/// not valid within ~50 km of the Earth's centre).
[[nodiscard]] Geodetic geodetic_from_ecef(const Eigen::Vector3d& p_ecef);

/// R_ecef_local for a local frame at (lat, lon): see header comment.
[[nodiscard]] Eigen::Matrix3d rotation_ecef_local(double latitude_rad, double longitude_rad);

/// A local frame anchored at a geodetic origin. Throws InputError if the
/// latitude is outside [-pi/2, pi/2] or any field is not finite.
class LocalFrame {
 public:
  explicit LocalFrame(const Geodetic& origin);

  [[nodiscard]] const Geodetic& origin() const noexcept { return origin_; }
  [[nodiscard]] const Eigen::Vector3d& origin_ecef() const noexcept { return origin_ecef_; }
  [[nodiscard]] const Eigen::Matrix3d& R_ecef_local() const noexcept { return R_ecef_local_; }

  /// p_ecef = origin_ecef + R_ecef_local p_local.
  [[nodiscard]] Eigen::Vector3d ecef_from_local(const Eigen::Vector3d& p_local) const;
  /// p_local = R_ecef_local^T (p_ecef - origin_ecef).
  [[nodiscard]] Eigen::Vector3d local_from_ecef(const Eigen::Vector3d& p_ecef) const;

 private:
  Geodetic origin_;
  Eigen::Vector3d origin_ecef_;
  Eigen::Matrix3d R_ecef_local_;
};

}  // namespace quadgnc::math
