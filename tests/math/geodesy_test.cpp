#include "quadgnc/math/geodesy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "quadgnc/error.hpp"
#include "quadgnc/math/rotation.hpp"

namespace qm = quadgnc::math;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
}  // namespace

TEST(Geodesy, AxesAtLatLonZero) {
  const Matrix3d R = qm::rotation_ecef_local(0.0, 0.0);
  EXPECT_LT((R * Vector3d::UnitZ() - Vector3d::UnitX()).norm(), 1e-15);  // up -> +x
  EXPECT_LT((R * Vector3d::UnitX() - Vector3d::UnitZ()).norm(), 1e-15);  // north -> +z
  EXPECT_LT((R * Vector3d::UnitY() + Vector3d::UnitY()).norm(), 1e-15);  // west -> -y
  // The printed (4.2) would be the identity here: it is not what we use.
  EXPECT_GT((R - qm::t3(0.0) * qm::t2(0.0)).norm(), 1.0);
}

TEST(Geodesy, AxesAreNorthWestUpEverywhere) {
  for (double lat : {-89.9, -60.0, -12.5, 0.0, 30.0, 45.5, 80.0, 90.0}) {
    for (double lon : {-170.0, -45.0, 0.0, 13.0, 100.0, 180.0}) {
      const Matrix3d R = qm::rotation_ecef_local(lat * kDeg, lon * kDeg);
      EXPECT_LT((R.transpose() * R - Matrix3d::Identity()).norm(), 1e-14);
      EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
      // Closed form Rz(lon) Ry(-lat) P.
      Matrix3d P;
      P << 0, 0, 1, 0, -1, 0, 1, 0, 0;
      EXPECT_LT((R - qm::rot_z(lon * kDeg) * qm::rot_y(-lat * kDeg) * P).norm(), 1e-14);
      // Up is the ellipsoid normal: d(ecef)/d(h) at that point.
      const qm::Geodetic g{lat * kDeg, lon * kDeg, 100.0};
      qm::Geodetic g2 = g;
      g2.altitude_m += 1.0;
      EXPECT_LT(((qm::ecef_from_geodetic(g2) - qm::ecef_from_geodetic(g)) - R.col(2)).norm(), 1e-8);
      // North: increasing latitude moves along +x_local (away from the poles).
      if (std::abs(lat) < 89.0) {
        qm::Geodetic g3 = g;
        g3.latitude_rad += 1e-7;
        const Vector3d d = (qm::ecef_from_geodetic(g3) - qm::ecef_from_geodetic(g)).normalized();
        EXPECT_LT((d - R.col(0)).norm(), 1e-6);
        // East (increasing longitude) is -y_local.
        qm::Geodetic g4 = g;
        g4.longitude_rad += 1e-7;
        const Vector3d e = (qm::ecef_from_geodetic(g4) - qm::ecef_from_geodetic(g)).normalized();
        EXPECT_LT((e + R.col(1)).norm(), 1e-6);
      }
    }
  }
}

TEST(Geodesy, KnownEcefPoints) {
  const Vector3d eq = qm::ecef_from_geodetic({0.0, 0.0, 0.0});
  EXPECT_NEAR(eq.x(), qm::kWgs84SemiMajorAxis_m, 1e-9);
  const Vector3d pole = qm::ecef_from_geodetic({kPi / 2, 0.0, 0.0});
  EXPECT_NEAR(pole.z(), 6356752.314245, 1e-5);  // WGS-84 semi-minor axis
  EXPECT_NEAR(std::hypot(pole.x(), pole.y()), 0.0, 1e-6);
}

TEST(Geodesy, LocalEcefRoundTripAtSeveralLatitudes) {
  const Vector3d p_local(123.4, -56.7, 89.0);
  for (double lat : {-75.0, -33.9, 0.0, 41.9, 45.07, 68.0, 89.5}) {
    const qm::LocalFrame frame({lat * kDeg, 7.66 * kDeg, 240.0});
    const Vector3d p_ecef = frame.ecef_from_local(p_local);
    EXPECT_LT((frame.local_from_ecef(p_ecef) - p_local).norm(), 1e-8) << lat;
    EXPECT_NEAR((p_ecef - frame.origin_ecef()).norm(), p_local.norm(), 1e-8);
    EXPECT_LT(frame.local_from_ecef(frame.origin_ecef()).norm(), 1e-12);
    // Geodetic round trip of the moved point; its height ~ origin h + z
    // (plus a tiny curvature term).
    const qm::Geodetic g = qm::geodetic_from_ecef(p_ecef);
    EXPECT_LT((qm::ecef_from_geodetic(g) - p_ecef).norm(), 1e-6) << lat;
    EXPECT_NEAR(g.altitude_m, 240.0 + 89.0, 0.01);
  }
}

TEST(Geodesy, RejectsBadOrigin) {
  EXPECT_THROW(qm::LocalFrame({2.0, 0.0, 0.0}), quadgnc::InputError);
  EXPECT_THROW(qm::LocalFrame({0.0, std::nan(""), 0.0}), quadgnc::InputError);
}
