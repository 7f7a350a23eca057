#include "quadgnc/math/rotation.hpp"

#include <algorithm>
#include <cmath>

namespace quadgnc::math {

Matrix3d t1(double phi) { return rot_x(phi).transpose(); }
Matrix3d t2(double theta) { return rot_y(theta).transpose(); }
Matrix3d t3(double psi) { return rot_z(psi).transpose(); }

Matrix3d rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3d R;
  R << 1, 0, 0, 0, c, -s, 0, s, c;
  return R;
}

Matrix3d rot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3d R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

Matrix3d rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3d R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

Matrix3d t123(double phi, double theta, double psi) {
  const double cf = std::cos(phi), sf = std::sin(phi);
  const double ct = std::cos(theta), st = std::sin(theta);
  const double cp = std::cos(psi), sp = std::sin(psi);
  Matrix3d R;
  R << ct * cp, -ct * sp, st,                                     //
      sf * st * cp + cf * sp, -sf * st * sp + cf * cp, -sf * ct,  //
      -cf * st * cp + sf * sp, cf * st * sp + sf * cp, cf * ct;
  return R;
}

Matrix3d t123(const Vector3d& a) { return t123(a.x(), a.y(), a.z()); }

Matrix3d skew(const Vector3d& v) {
  Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Quaterniond hamilton(const Quaterniond& q, const Quaterniond& p) {
  const Vector3d qv = q.vec(), pv = p.vec();
  const double w = q.w() * p.w() - qv.dot(pv);
  const Vector3d v = q.w() * pv + p.w() * qv + qv.cross(pv);
  return Quaterniond(w, v.x(), v.y(), v.z());
}

Quaterniond pure(const Vector3d& v) { return Quaterniond(0.0, v.x(), v.y(), v.z()); }

Vector4d to_wxyz(const Quaterniond& q) { return Vector4d(q.w(), q.x(), q.y(), q.z()); }

Quaterniond from_wxyz(const Vector4d& v) { return Quaterniond(v(0), v(1), v(2), v(3)); }

Matrix3d rotation_from_quaternion(const Quaterniond& q) {
  const Vector3d v = q.vec();
  const double w = q.w();
  return (w * w - v.squaredNorm()) * Matrix3d::Identity() + 2.0 * v * v.transpose() +
         2.0 * w * skew(v);
}

Quaterniond quaternion_from_rotation(const Matrix3d& R) {
  // Shepperd: pick the largest of 4w^2, 4x^2, 4y^2, 4z^2 for conditioning.
  const double tr = R.trace();
  double w, x, y, z;
  if (tr >= R(0, 0) && tr >= R(1, 1) && tr >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 + tr));
    w = 0.25 * s;
    x = (R(2, 1) - R(1, 2)) / s;
    y = (R(0, 2) - R(2, 0)) / s;
    z = (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) >= R(1, 1) && R(0, 0) >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 + R(0, 0) - R(1, 1) - R(2, 2)));
    w = (R(2, 1) - R(1, 2)) / s;
    x = 0.25 * s;
    y = (R(0, 1) + R(1, 0)) / s;
    z = (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 - R(0, 0) + R(1, 1) - R(2, 2)));
    w = (R(0, 2) - R(2, 0)) / s;
    x = (R(0, 1) + R(1, 0)) / s;
    y = 0.25 * s;
    z = (R(1, 2) + R(2, 1)) / s;
  } else {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 - R(0, 0) - R(1, 1) + R(2, 2)));
    w = (R(1, 0) - R(0, 1)) / s;
    x = (R(0, 2) + R(2, 0)) / s;
    y = (R(1, 2) + R(2, 1)) / s;
    z = 0.25 * s;
  }
  Quaterniond q(w, x, y, z);
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  q.normalize();
  return q;
}

TaitBryan angles_from_rotation(const Matrix3d& R) {
  TaitBryan out;
  const double s_theta = std::clamp(R(0, 2), -1.0, 1.0);
  const double theta = std::asin(s_theta);
  const double c_theta = std::sqrt(std::max(0.0, 1.0 - s_theta * s_theta));
  if (c_theta < kGimbalLockCosThreshold) {
    // theta = +-pi/2: R depends only on phi + psi (theta > 0) or phi - psi
    // (theta < 0). With psi = 0: R(2,1) = sin(phi), R(1,1) = cos(phi).
    out.gimbal_lock = true;
    out.angles = Vector3d(std::atan2(R(2, 1), R(1, 1)), theta, 0.0);
    return out;
  }
  out.angles = Vector3d(std::atan2(-R(1, 2), R(2, 2)), theta, std::atan2(-R(0, 1), R(0, 0)));
  return out;
}

Quaterniond quaternion_from_angles(const Vector3d& a) {
  // q = qx(phi) (x) qy(theta) (x) qz(psi), matching Rx Ry Rz.
  const Quaterniond qx(std::cos(0.5 * a.x()), std::sin(0.5 * a.x()), 0.0, 0.0);
  const Quaterniond qy(std::cos(0.5 * a.y()), 0.0, std::sin(0.5 * a.y()), 0.0);
  const Quaterniond qz(std::cos(0.5 * a.z()), 0.0, 0.0, std::sin(0.5 * a.z()));
  return hamilton(hamilton(qx, qy), qz);
}

TaitBryan angles_from_quaternion(const Quaterniond& q) {
  return angles_from_rotation(rotation_from_quaternion(q.normalized()));
}

Matrix3d euler_rate_matrix(double theta, double psi) {
  const double ct = std::cos(theta), st = std::sin(theta);
  const double cp = std::cos(psi), sp = std::sin(psi);
  Matrix3d M;
  M << ct * cp, sp, 0, -ct * sp, cp, 0, st, 0, 1;
  return M;
}

Vector3d body_rates_from_euler_rates(const Vector3d& angles, const Vector3d& euler_rates) {
  return euler_rate_matrix(angles.y(), angles.z()) * euler_rates;
}

EulerRates euler_rates_from_body_rates(const Vector3d& angles, const Vector3d& w) {
  EulerRates out;
  const double ct = std::cos(angles.y()), st = std::sin(angles.y());
  const double cp = std::cos(angles.z()), sp = std::sin(angles.z());
  if (std::abs(ct) < kGimbalLockCosThreshold) {
    out.gimbal_lock = true;
    return out;
  }
  const double phi_dot = (cp * w.x() - sp * w.y()) / ct;
  out.rates = Vector3d(phi_dot, sp * w.x() + cp * w.y(), w.z() - st * phi_dot);
  return out;
}

Vector4d quaternion_derivative(const Quaterniond& q, const Vector3d& w_body) {
  const Quaterniond d = hamilton(q, pure(w_body));
  return 0.5 * to_wxyz(d);
}

}  // namespace quadgnc::math
