#pragma once
// Plants and references shared by the controller tests: a rigid-body attitude
// integrator (RK4), a first-order actuator lag, a point mass with ideal
// attitude, and a flat reference with analytic derivatives. Header only.
#include <Eigen/Dense>
#include <cmath>

#include "quadgnc/model/reference_sample.hpp"

namespace quadgnc::test_support {
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kG = 9.81;
constexpr double kDt = 1e-3;  // inner rate 1 kHz
inline const Matrix3d kInertia = Vector3d(17.2e-3, 18.5e-3, 26.75e-3).asDiagonal();

// Tiny rigid-body attitude integrator (RK4, torque held over the step):
// q_dot = 0.5 q (x) (0, w),  I w_dot = tau - w x I w.
struct Attitude {
  Quaterniond q = Quaterniond::Identity();
  Vector3d w = Vector3d::Zero();
};
inline Attitude deriv(const Attitude& s, const Vector3d& tau) {
  Attitude d;
  const Quaterniond wq(0.0, s.w.x(), s.w.y(), s.w.z());
  d.q.coeffs() = 0.5 * (s.q * wq).coeffs();
  d.w = kInertia.inverse() * (tau - s.w.cross(kInertia * s.w));
  return d;
}
inline Attitude add(const Attitude& s, const Attitude& d, double h) {
  Attitude r;
  r.q.coeffs() = s.q.coeffs() + h * d.q.coeffs();
  r.w = s.w + h * d.w;
  return r;
}
inline void rk4(Attitude& s, const Vector3d& tau, double h) {
  const Attitude k1 = deriv(s, tau);
  const Attitude k2 = deriv(add(s, k1, h / 2), tau);
  const Attitude k3 = deriv(add(s, k2, h / 2), tau);
  const Attitude k4 = deriv(add(s, k3, h), tau);
  s.q.coeffs() += h / 6 * (k1.q.coeffs() + 2 * k2.q.coeffs() + 2 * k3.q.coeffs() + k4.q.coeffs());
  s.w += h / 6 * (k1.w + 2 * k2.w + 2 * k3.w + k4.w);
  s.q.normalize();
}
// First-order actuator lag, exact over one step.
inline void lag(Vector3d& actual, const Vector3d& cmd, double tau_m, double h) {
  if (tau_m <= 0.0) {
    actual = cmd;
    return;
  }
  actual += (cmd - actual) * (1.0 - std::exp(-h / tau_m));
}

// A flat reference with analytic derivatives (for attitude tracking).
inline quadgnc::model::ReferenceSample flat_ref(double t) {
  quadgnc::model::ReferenceSample r;
  const Vector3d amp(2.0, -1.5, 1.0), w(1.3, 0.9, 1.7), ph(0.2, 1.1, -0.4);
  for (int i = 0; i < 3; ++i) {
    const double x = w(i) * t + ph(i);
    r.a_local(i) = amp(i) * std::sin(x);
    r.jerk_local(i) = amp(i) * w(i) * std::cos(x);
    r.snap_local(i) = -amp(i) * w(i) * w(i) * std::sin(x);
  }
  r.yaw_rad = 0.3 + 0.5 * std::sin(0.7 * t);
  r.yaw_rate_radps = 0.35 * std::cos(0.7 * t);
  r.yaw_accel_radps2 = -0.245 * std::sin(0.7 * t);
  return r;
}

struct PointMass {
  Vector3d p = Vector3d::Zero(), v = Vector3d::Zero();
  void step(const Vector3d& a, double h) {
    p += v * h + 0.5 * a * h * h;
    v += a * h;
  }
};

}  // namespace quadgnc::test_support
