#include "quadgnc/math/geodesy.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::math {

Eigen::Vector3d ecef_from_geodetic(const Geodetic& g) {
  const double sl = std::sin(g.latitude_rad), cl = std::cos(g.latitude_rad);
  const double so = std::sin(g.longitude_rad), co = std::cos(g.longitude_rad);
  const double N = kWgs84SemiMajorAxis_m / std::sqrt(1.0 - kWgs84EccentricitySquared * sl * sl);
  return {(N + g.altitude_m) * cl * co, (N + g.altitude_m) * cl * so,
          (N * (1.0 - kWgs84EccentricitySquared) + g.altitude_m) * sl};
}

Geodetic geodetic_from_ecef(const Eigen::Vector3d& p) {
  const double a = kWgs84SemiMajorAxis_m, e2 = kWgs84EccentricitySquared;
  const double rho = std::hypot(p.x(), p.y());
  Geodetic g;
  g.longitude_rad = std::atan2(p.y(), p.x());
  // Fixed point on lat: tan(lat) = (z + e^2 N sin(lat)) / rho.
  double lat = std::atan2(p.z(), rho * (1.0 - e2));
  for (int i = 0; i < 20; ++i) {
    const double s = std::sin(lat);
    const double N = a / std::sqrt(1.0 - e2 * s * s);
    const double next = std::atan2(p.z() + e2 * N * s, rho);
    const bool done = std::abs(next - lat) < 1e-15;
    lat = next;
    if (done) break;
  }
  const double s = std::sin(lat), c = std::cos(lat);
  g.latitude_rad = lat;
  // Height: projection on the normal, well conditioned at all latitudes.
  g.altitude_m = rho * c + p.z() * s - a * std::sqrt(1.0 - e2 * s * s);
  return g;
}

Eigen::Matrix3d rotation_ecef_local(double lat, double lon) {
  const double sl = std::sin(lat), cl = std::cos(lat);
  const double so = std::sin(lon), co = std::cos(lon);
  Eigen::Matrix3d R;
  // columns: north, west, up
  R << -sl * co, so, cl * co,  //
      -sl * so, -co, cl * so,  //
      cl, 0.0, sl;
  return R;
}

LocalFrame::LocalFrame(const Geodetic& origin) : origin_(origin) {
  if (!std::isfinite(origin.latitude_rad) ||
      std::abs(origin.latitude_rad) > std::numbers::pi / 2 + 1e-12) {
    throw InputError("origin.latitude_rad", "must be finite and within [-pi/2, pi/2] (got " +
                                                std::to_string(origin.latitude_rad) + ")");
  }
  if (!std::isfinite(origin.longitude_rad)) {
    throw InputError("origin.longitude_rad", "must be finite");
  }
  if (!std::isfinite(origin.altitude_m)) {
    throw InputError("origin.altitude_m", "must be finite");
  }
  origin_ecef_ = ecef_from_geodetic(origin);
  R_ecef_local_ = rotation_ecef_local(origin.latitude_rad, origin.longitude_rad);
}

Eigen::Vector3d LocalFrame::ecef_from_local(const Eigen::Vector3d& p_local) const {
  return origin_ecef_ + R_ecef_local_ * p_local;
}

Eigen::Vector3d LocalFrame::local_from_ecef(const Eigen::Vector3d& p_ecef) const {
  return R_ecef_local_.transpose() * (p_ecef - origin_ecef_);
}

}  // namespace quadgnc::math
