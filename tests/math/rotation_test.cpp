#include "quadgnc/math/rotation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace qm = quadgnc::math;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::Vector4d;

namespace {
constexpr double kPi = std::numbers::pi;

double angle_diff(double a, double b) { return std::remainder(a - b, 2.0 * kPi); }

// Random angles away from gimbal lock: |theta| <= pi/2 - margin.
Vector3d random_angles(std::mt19937& rng, double margin = 1e-3) {
  std::uniform_real_distribution<double> full(-kPi + 1e-9, kPi - 1e-9);
  std::uniform_real_distribution<double> half(-kPi / 2 + margin, kPi / 2 - margin);
  return {full(rng), half(rng), full(rng)};
}
}  // namespace

TEST(Rotation, PrintedElementaryMatricesArePassive) {
  const double a = 0.37;
  const double c = std::cos(a), s = std::sin(a);
  Matrix3d T1, T2, T3;
  T1 << 1, 0, 0, 0, c, s, 0, -s, c;  // thesis (4.1)
  T2 << c, 0, -s, 0, 1, 0, s, 0, c;
  T3 << c, s, 0, -s, c, 0, 0, 0, 1;
  EXPECT_LT((qm::t1(a) - T1).norm(), 1e-15);
  EXPECT_LT((qm::t2(a) - T2).norm(), 1e-15);
  EXPECT_LT((qm::t3(a) - T3).norm(), 1e-15);
  // Active matrices rotate e_y into e_z (x), e_z into e_x (y), e_x into e_y (z).
  EXPECT_LT((qm::rot_x(kPi / 2) * Vector3d::UnitY() - Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LT((qm::rot_y(kPi / 2) * Vector3d::UnitZ() - Vector3d::UnitX()).norm(), 1e-15);
  EXPECT_LT((qm::rot_z(kPi / 2) * Vector3d::UnitX() - Vector3d::UnitY()).norm(), 1e-15);
}

TEST(Rotation, T123IsTheTransposedProductNotTheWrittenOne) {
  std::mt19937 rng(1);
  for (int k = 0; k < 200; ++k) {
    const Vector3d a = random_angles(rng);
    const Matrix3d R = qm::t123(a);
    const Matrix3d active =
        qm::t1(a.x()).transpose() * qm::t2(a.y()).transpose() * qm::t3(a.z()).transpose();
    EXPECT_LT((R - active).norm(), 1e-14);
    EXPECT_LT((R - qm::rot_x(a.x()) * qm::rot_y(a.y()) * qm::rot_z(a.z())).norm(), 1e-14);
    // Orthonormal and proper.
    EXPECT_LT((R.transpose() * R - Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    // Thesis 5.12 column: R e_z = (s_theta, -s_phi c_theta, c_phi c_theta).
    const Vector3d col(std::sin(a.y()), -std::sin(a.x()) * std::cos(a.y()),
                       std::cos(a.x()) * std::cos(a.y()));
    EXPECT_LT((R.col(2) - col).norm(), 1e-14);
  }
  // The product as literally written differs for generic angles.
  const Matrix3d written = qm::t1(0.3) * qm::t2(0.2) * qm::t3(0.1);
  EXPECT_GT((written - qm::t123(0.3, 0.2, 0.1)).norm(), 0.1);
}

TEST(Rotation, QuaternionMatrixAndAnglesRoundTrip) {
  std::mt19937 rng(2);
  for (int k = 0; k < 2000; ++k) {
    const Vector3d a = random_angles(rng);
    const Quaterniond q = qm::quaternion_from_angles(a);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    const Matrix3d R = qm::rotation_from_quaternion(q);
    EXPECT_LT((R - qm::t123(a)).norm(), 1e-14);
    // Eigen's own (independent) conversion agrees.
    EXPECT_LT((R - q.toRotationMatrix()).norm(), 1e-14);
    const Quaterniond q2 = qm::quaternion_from_rotation(R);
    EXPECT_LT(std::min((q2.coeffs() - q.coeffs()).norm(), (q2.coeffs() + q.coeffs()).norm()),
              1e-14);
    const auto tb = qm::angles_from_quaternion(q);
    ASSERT_FALSE(tb.gimbal_lock);
    EXPECT_NEAR(angle_diff(tb.angles.x(), a.x()), 0.0, 1e-10);
    EXPECT_NEAR(tb.angles.y(), a.y(), 1e-10);
    EXPECT_NEAR(angle_diff(tb.angles.z(), a.z()), 0.0, 1e-10);
  }
}

TEST(Rotation, GimbalLockIsFlaggedAndStillReproducesTheMatrix) {
  for (double sign : {1.0, -1.0}) {
    const Vector3d a(0.4, sign * kPi / 2, -0.9);
    const Matrix3d R = qm::t123(a);
    const auto tb = qm::angles_from_rotation(R);
    EXPECT_TRUE(tb.gimbal_lock);
    EXPECT_EQ(tb.angles.z(), 0.0);
    EXPECT_LT((qm::t123(tb.angles) - R).norm(), 1e-12);
    const auto er = qm::euler_rates_from_body_rates(a, Vector3d(0.1, 0.2, 0.3));
    EXPECT_TRUE(er.gimbal_lock);
    EXPECT_EQ(er.rates, Vector3d::Zero());
  }
  // Just outside the threshold: no flag.
  const Vector3d a(0.4, kPi / 2 - 1e-3, -0.9);
  EXPECT_FALSE(qm::angles_from_rotation(qm::t123(a)).gimbal_lock);
  EXPECT_FALSE(qm::euler_rates_from_body_rates(a, Vector3d(0.1, 0.2, 0.3)).gimbal_lock);
}

TEST(Rotation, EulerRateMatrixMatchesPrintedFormsAndInverse) {
  std::mt19937 rng(3);
  for (int k = 0; k < 200; ++k) {
    const Vector3d a = random_angles(rng, 0.05);
    const double ct = std::cos(a.y()), st = std::sin(a.y());
    const double cp = std::cos(a.z()), sp = std::sin(a.z());
    Matrix3d M515, M516;
    M515 << ct * cp, sp, 0, -sp * ct, cp, 0, st, 0, 1;
    M516 << cp, -sp, 0, sp * ct, ct * cp, 0, -st * cp, st * sp, ct;
    M516 /= ct;
    EXPECT_LT((qm::euler_rate_matrix(a.y(), a.z()) - M515).norm(), 1e-14);
    EXPECT_LT((M515 * M516 - Matrix3d::Identity()).norm(), 1e-12);
    const Vector3d w(0.3, -1.1, 0.7);
    const auto er = qm::euler_rates_from_body_rates(a, w);
    EXPECT_LT((er.rates - M516 * w).norm(), 1e-12);
    EXPECT_LT((qm::body_rates_from_euler_rates(a, er.rates) - w).norm(), 1e-12);
    // Independent check of (5.15) against dR/dt = R S(w_body): finite difference.
    const double h = 1e-6;
    const Matrix3d dR = (qm::t123(a + h * er.rates) - qm::t123(a - h * er.rates)) / (2 * h);
    const Matrix3d S = qm::t123(a).transpose() * dR;
    EXPECT_NEAR(S(2, 1), w.x(), 1e-7);
    EXPECT_NEAR(S(0, 2), w.y(), 1e-7);
    EXPECT_NEAR(S(1, 0), w.z(), 1e-7);
  }
}

TEST(Rotation, HamiltonProductComposesRotations) {
  std::mt19937 rng(4);
  for (int k = 0; k < 100; ++k) {
    const Quaterniond q = qm::quaternion_from_angles(random_angles(rng));
    const Quaterniond p = qm::quaternion_from_angles(random_angles(rng));
    const Quaterniond qp = qm::hamilton(q, p);
    EXPECT_LT((qm::rotation_from_quaternion(qp) -
               qm::rotation_from_quaternion(q) * qm::rotation_from_quaternion(p))
                  .norm(),
              1e-14);
    EXPECT_LT((qp.coeffs() - (q * p).coeffs()).norm(), 1e-15);  // Eigen agrees
  }
  const Vector3d u(1, -2, 3), v(0.5, 4, -1);
  EXPECT_LT((qm::skew(u) * v - u.cross(v)).norm(), 1e-15);
  const Vector4d wxyz(0.1, 0.2, 0.3, 0.4);
  EXPECT_EQ(qm::to_wxyz(qm::from_wxyz(wxyz)), wxyz);
  EXPECT_EQ(qm::from_wxyz(wxyz).w(), 0.1);
}

// Integrate the Euler angles with (5.16) and the quaternion with
// dq/dt = 0.5 q (x) (0, w) (both RK4) under a time-varying body rate; the
// attitudes must agree.
TEST(Rotation, EulerRateIntegrationAgreesWithQuaternionIntegration) {
  auto w_of_t = [](double t) {
    return Vector3d(0.8 * std::sin(1.3 * t), 0.5 * std::cos(0.7 * t), 0.3 + 0.2 * t);
  };
  Vector3d a(0.2, -0.3, 0.5);
  Vector4d q = qm::to_wxyz(qm::quaternion_from_angles(a));
  const double dt = 1e-3;
  auto fa = [&](double t, const Vector3d& x) {
    const auto r = qm::euler_rates_from_body_rates(x, w_of_t(t));
    EXPECT_FALSE(r.gimbal_lock);
    return r.rates;
  };
  auto fq = [&](double t, const Vector4d& x) {
    return qm::quaternion_derivative(qm::from_wxyz(x), w_of_t(t));
  };
  for (int k = 0; k < 5000; ++k) {
    const double t = k * dt;
    const Vector3d a1 = fa(t, a), a2 = fa(t + dt / 2, a + dt / 2 * a1),
                   a3 = fa(t + dt / 2, a + dt / 2 * a2), a4 = fa(t + dt, a + dt * a3);
    a += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    const Vector4d q1 = fq(t, q), q2 = fq(t + dt / 2, q + dt / 2 * q1),
                   q3 = fq(t + dt / 2, q + dt / 2 * q2), q4 = fq(t + dt, q + dt * q3);
    q += dt / 6 * (q1 + 2 * q2 + 2 * q3 + q4);
    q.normalize();
  }
  const Matrix3d Ra = qm::t123(a);
  const Matrix3d Rq = qm::rotation_from_quaternion(qm::from_wxyz(q));
  EXPECT_LT((Ra - Rq).norm(), 1e-10);
  // And it actually moved.
  EXPECT_GT((Ra - qm::t123(0.2, -0.3, 0.5)).norm(), 0.5);
}
