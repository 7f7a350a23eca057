#include "quadgnc/control/flatness.hpp"

#include <algorithm>
#include <cmath>

#include "quadgnc/error.hpp"

namespace quadgnc::control {
namespace {
// |n x b3| below this: the yaw cannot fix the attitude (tilt ~ 90 deg).
constexpr double kYawSingular = 1e-6;
}  // namespace

const char* to_string(FlatnessStatus s) noexcept {
  switch (s) {
    case FlatnessStatus::kOk:
      return "ok";
    case FlatnessStatus::kThrustNotUpward:
      return "thrust_not_upward";
    case FlatnessStatus::kYawSingular:
      return "yaw_singular";
    case FlatnessStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

FlatnessStatus attitude_from_acceleration(const FlatnessConfig& p, const Eigen::Vector3d& a,
                                          double yaw, FlatState& out) noexcept {
  if (!a.allFinite() || !std::isfinite(yaw)) return FlatnessStatus::kInvalidInput;
  const Eigen::Vector3d u = a + Eigen::Vector3d(0.0, 0.0, p.gravity_mps2);
  if (!(u.z() > 0.0)) return FlatnessStatus::kThrustNotUpward;
  const double un = u.norm();
  const Eigen::Vector3d b3 = u / un;
  const Eigen::Vector3d n(-std::sin(yaw), std::cos(yaw), 0.0);
  const Eigen::Vector3d b1u = n.cross(b3);
  const double b1n = b1u.norm();
  if (b1n < kYawSingular) return FlatnessStatus::kYawSingular;
  const Eigen::Vector3d b1 = b1u / b1n;
  const Eigen::Vector3d b2 = b3.cross(b1);
  out.thrust_N = p.mass_kg * un;
  out.b3_local = b3;
  out.R_local_body.col(0) = b1;
  out.R_local_body.col(1) = b2;
  out.R_local_body.col(2) = b3;
  out.q_local_body = Eigen::Quaterniond(out.R_local_body);
  out.q_local_body.normalize();
  out.tilt_rad = std::acos(std::clamp(b3.z(), -1.0, 1.0));
  out.roll_rad = std::atan2(a.x(), u.z());
  out.pitch_rad = std::asin(std::clamp(a.y() / un, -1.0, 1.0));
  return FlatnessStatus::kOk;
}

FlatnessStatus flat_state(const FlatnessConfig& p, const model::ReferenceSample& r,
                          FlatState& out) noexcept {
  if (!r.jerk_local.allFinite() || !r.snap_local.allFinite() || !std::isfinite(r.yaw_rate_radps) ||
      !std::isfinite(r.yaw_accel_radps2))
    return FlatnessStatus::kInvalidInput;
  const FlatnessStatus st = attitude_from_acceleration(p, r.a_local, r.yaw_rad, out);
  if (st != FlatnessStatus::kOk) return st;
  const Eigen::Vector3d b1 = out.R_local_body.col(0);
  const Eigen::Vector3d b2 = out.R_local_body.col(1);
  const Eigen::Vector3d b3 = out.R_local_body.col(2);
  const double cy = std::cos(r.yaw_rad);
  const double sy = std::sin(r.yaw_rad);
  const Eigen::Vector3d c1(cy, sy, 0.0);
  const Eigen::Vector3d n(-sy, cy, 0.0);
  const double b2n = b2.dot(n);
  const double b3n = b3.dot(n);
  const double b1c = b1.dot(c1);
  const double sigma = out.thrust_N / p.mass_kg;
  const Eigen::Vector3d& j = r.jerk_local;
  const Eigen::Vector3d& s = r.snap_local;
  const double psi_d = r.yaw_rate_radps;
  const double psi_dd = r.yaw_accel_radps2;

  // Rates.
  const double sigma_d = b3.dot(j);
  const Eigen::Vector3d h = (j - sigma_d * b3) / sigma;  // b3_dot
  const double wx = -b2.dot(h);
  const double wy = b1.dot(h);
  const double wz = (psi_d * b1c + wy * b3n) / b2n;
  out.w_body = Eigen::Vector3d(wx, wy, wz);

  // Angular accelerations.
  const double sigma_dd = h.dot(j) + b3.dot(s);
  const Eigen::Vector3d b3_dd = (s - sigma_dd * b3 - 2.0 * sigma_d * h) / sigma;
  const double wdx = -b2.dot(b3_dd) + wy * wz;
  const double wdy = b1.dot(b3_dd) - wx * wz;
  const Eigen::Vector3d b1_d = wz * b2 - wy * b3;
  const double wdz =
      -((wz * wx - wdy) * b3n + wx * wy * b2n - 2.0 * psi_d * b1_d.dot(c1) - psi_dd * b1c) / b2n;
  out.w_dot_body = Eigen::Vector3d(wdx, wdy, wdz);

  const Eigen::Matrix3d& I = p.inertia_kgm2;
  out.torque_body_Nm = I * out.w_dot_body + out.w_body.cross(I * out.w_body);
  return FlatnessStatus::kOk;
}

FlatState flat_state_or_throw(const FlatnessConfig& p, const model::ReferenceSample& r) {
  FlatState out;
  switch (flat_state(p, r, out)) {
    case FlatnessStatus::kOk:
      return out;
    case FlatnessStatus::kThrustNotUpward:
      throw InputError("a_local", "a_z + g must be > 0: the thrust cannot point downwards (a_z = " +
                                      std::to_string(r.a_local.z()) + ")");
    case FlatnessStatus::kYawSingular:
      throw InputError("yaw_rad", "attitude singular: thrust horizontal along the yaw normal");
    case FlatnessStatus::kInvalidInput:
      break;
  }
  throw InputError("flat_reference", "acceleration, jerk, snap and yaw terms must be finite");
}

Eigen::Vector3d acceleration_from_attitude(const FlatnessConfig& p, const Eigen::Quaterniond& q,
                                           double thrust_N) noexcept {
  return q.toRotationMatrix() * Eigen::Vector3d(0.0, 0.0, thrust_N / p.mass_kg) -
         Eigen::Vector3d(0.0, 0.0, p.gravity_mps2);
}

Eigen::Vector3d acceleration_from_thesis_angles(const FlatnessConfig& p, double phi, double theta,
                                                double thrust_N) noexcept {
  const double k = thrust_N / p.mass_kg;
  return Eigen::Vector3d(std::sin(phi) * std::cos(theta) * k, std::sin(theta) * k,
                         std::cos(phi) * std::cos(theta) * k - p.gravity_mps2);
}

double yaw_of(const Eigen::Matrix3d& R) noexcept { return std::atan2(R(1, 0), R(0, 0)); }

}  // namespace quadgnc::control
