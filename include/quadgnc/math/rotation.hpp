#pragma once
// Rotations, quaternions and attitude kinematics (thesis ch. 4 and 5.2).
//
// Conventions (docs/conventions.md):
//   * R_local_body maps body components to local components,
//     v_local = R_local_body * v_body  (thesis: f_l = T123 f_b).
//   * Quaternions are Hamilton, scalar first (w, x, y, z), unit norm; we store
//     them in Eigen::Quaterniond, whose constructor takes (w, x, y, z).
//     q_local_body is the same rotation as R_local_body.
//   * Tait-Bryan 1-2-3 angles (phi, theta, psi): intrinsic x-y'-z'' rotation
//     taking the local axes onto the body axes:
//       R_local_body = Rx(phi) * Ry(theta) * Rz(psi)      (active matrices)
//
// Elementary matrices. The thesis prints (eq. 4.1) the *frame* (passive)
// rotations
//   T1(phi) = [1 0 0; 0 c s; 0 -s c],  T2(theta) = [c 0 -s; 0 1 0; s 0 c],
//   T3(psi) = [c s 0; -s c 0; 0 0 1],
// i.e. Ti(a) = Ri(a)^T with Ri the active rotation about axis i. The closed
// form printed in (4.1)/(4.3) for T123,
//   [ ct*cp             -ct*sp              st     ]
//   [ sf*st*cp + cf*sp  -sf*st*sp + cf*cp   -sf*ct ]
//   [-cf*st*cp + sf*sp   cf*st*sp + sf*cp    cf*ct ]
// is Rx(phi) Ry(theta) Rz(psi) = T1(phi)^T T2(theta)^T T3(psi)^T, NOT the
// product T1 T2 T3 written beside it. DEPARTURE FROM THE TEXT: t123() returns
// the printed closed form (the one the thesis uses in f_l = T123 f_b and in
// eq. 5.12), and t1/t2/t3 return the printed passive matrices; the tests
// check both statements.
//
// The thesis's quaternion-to-matrix formula (5.2.3),
//   R(q) = (q0^2 - q.q) I + 2 q q^T - 2 q0 S(q),
// is the passive matrix (transpose of the rotation by q). We use the active
// one, R(q) = (q0^2 - q.q) I + 2 q q^T + 2 q0 S(q), so that
// R_local_body = rotation_from_quaternion(q_local_body) and
// dq/dt = 0.5 q (x) (0, w_body) hold together (dR/dt = R S(w_body)).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace quadgnc::math {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::Vector4d;

/// |cos(theta)| below this value is treated as gimbal lock by the angle
/// extraction and the Euler-rate inverse, i.e. |theta -+ pi/2| < ~1e-6 rad.
/// (Near the threshold the Euler rates scale as 1/cos(theta) ~ 1e6 |w|.)
inline constexpr double kGimbalLockCosThreshold = 1e-6;

/// Printed thesis eq. 4.1: frame rotation about x by phi (= Rx(phi)^T).
[[nodiscard]] Matrix3d t1(double phi);
/// Printed thesis eq. 4.1: frame rotation about y by theta (= Ry(theta)^T).
[[nodiscard]] Matrix3d t2(double theta);
/// Printed thesis eq. 4.1: frame rotation about z by psi (= Rz(psi)^T).
[[nodiscard]] Matrix3d t3(double psi);
/// Active rotation matrices about x, y, z (v' = R v rotates v by +angle).
[[nodiscard]] Matrix3d rot_x(double angle);
[[nodiscard]] Matrix3d rot_y(double angle);
[[nodiscard]] Matrix3d rot_z(double angle);

/// The closed form printed in thesis (4.3): R_local_body for Tait-Bryan 1-2-3
/// angles = Rx(phi) Ry(theta) Rz(psi) = t1(phi)^T t2(theta)^T t3(psi)^T.
[[nodiscard]] Matrix3d t123(double phi, double theta, double psi);
[[nodiscard]] Matrix3d t123(const Vector3d& angles);

/// S(v) with S(v) u = v x u (thesis 5.2.1).
[[nodiscard]] Matrix3d skew(const Vector3d& v);

/// Hamilton product q (x) p, scalar first.
[[nodiscard]] Quaterniond hamilton(const Quaterniond& q, const Quaterniond& p);
/// Pure quaternion (0, v).
[[nodiscard]] Quaterniond pure(const Vector3d& v);
/// (w, x, y, z) as a 4-vector, and back.
[[nodiscard]] Vector4d to_wxyz(const Quaterniond& q);
[[nodiscard]] Quaterniond from_wxyz(const Vector4d& wxyz);

/// Active rotation matrix of a unit quaternion (see header note).
[[nodiscard]] Matrix3d rotation_from_quaternion(const Quaterniond& q);
/// Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method).
[[nodiscard]] Quaterniond quaternion_from_rotation(const Matrix3d& R);

/// Tait-Bryan 1-2-3 angles extracted from R_local_body.
struct TaitBryan {
  Vector3d angles = Vector3d::Zero();  ///< (phi, theta, psi), rad.
  /// True when |cos(theta)| < kGimbalLockCosThreshold: phi and psi are then
  /// not separable; we return psi = 0 and the phi that reproduces R (a valid
  /// decomposition, but not a continuous one).
  bool gimbal_lock = false;
};

/// theta = asin(R(0,2)) in [-pi/2, pi/2], phi = atan2(-R(1,2), R(2,2)),
/// psi = atan2(-R(0,1), R(0,0)), both in (-pi, pi].
[[nodiscard]] TaitBryan angles_from_rotation(const Matrix3d& R_local_body);
[[nodiscard]] Quaterniond quaternion_from_angles(const Vector3d& angles);
[[nodiscard]] TaitBryan angles_from_quaternion(const Quaterniond& q_local_body);

/// Thesis eq. 5.15, w_body = M(theta, psi) [phi_dot, theta_dot, psi_dot]:
///   M = [ ct*cp  sp  0 ]
///       [-ct*sp  cp  0 ]
///       [ st     0   1 ]
/// (derived: w_body = Rz^T Ry^T e_x phi_dot + Rz^T e_y theta_dot + e_z psi_dot;
/// agrees with the printed matrix). det M = cos(theta).
[[nodiscard]] Matrix3d euler_rate_matrix(double theta, double psi);
[[nodiscard]] Vector3d body_rates_from_euler_rates(const Vector3d& angles,
                                                   const Vector3d& euler_rates);

/// Thesis eq. 5.16, [phi_dot, theta_dot, psi_dot] = M^-1 w_body:
///   M^-1 = 1/ct [ cp      -sp     0  ]
///               [ ct*sp   ct*cp   0  ]
///               [-st*cp   st*sp   ct ]
/// (agrees with the printed matrix).
struct EulerRates {
  Vector3d rates = Vector3d::Zero();  ///< (phi_dot, theta_dot, psi_dot), rad/s.
  /// True when |cos(theta)| < kGimbalLockCosThreshold; rates are then zero.
  bool gimbal_lock = false;
};
[[nodiscard]] EulerRates euler_rates_from_body_rates(const Vector3d& angles,
                                                     const Vector3d& w_body);

/// Quaternion kinematics dq/dt = 0.5 q (x) (0, w_body) (thesis 5.2.3), as
/// (w, x, y, z) components (not normalised: a derivative).
[[nodiscard]] Vector4d quaternion_derivative(const Quaterniond& q_local_body,
                                             const Vector3d& w_body);

}  // namespace quadgnc::math
