#pragma once
// Differential flatness of the quadrotor (thesis 5.2, 6.2.1; formulation in
// docs/guidance-formulation.md): from the flat outputs (position
// derivatives and yaw) to thrust, attitude, body rates, angular
// accelerations and the feed-forward torque.
//
// Frames (docs/conventions.md): local x north, y west, z up; gravity -g e_z;
// body z along the thrust; R_local_body maps body to local; q_local_body the
// same rotation (Hamilton, w x y z).
//
// THRUST AND ATTITUDE. Newton in the local frame, m a = f R e_z - m g e_z, so
//     u  = a + g e_z,   f = m |u|,   b3 = R e_z = u / |u|          (needs u_z > 0)
//     tilt = acos(b3 . e_z).
// YAW DEFINITION (ours): psi is the heading of the body x axis projected on
// the horizontal plane, measured from north (local x) towards west (local y),
// i.e. counter-clockwise seen from above. This is exactly the yaw of a
// z-y-x (yaw-pitch-roll) decomposition R = Rz(psi) Ry(.) Rx(.), NOT the third
// angle of the thesis's T123. With c1 = [cos psi, sin psi, 0] and
// n = e_z x c1 = [-sin psi, cos psi, 0], the body x axis must be orthogonal
// to n and to b3:
//     b1 = (n x b3)/|n x b3|,   b2 = b3 x b1,   R_local_body = [b1 b2 b3].
// Singular only when b3 is parallel to n (thrust horizontal, 90 deg tilt).
//
// REPORTED ROLL/PITCH (thesis eq. 5.12 inverted, docs/guidance-formulation.md):
//     phi = atan2(a_x, a_z + g),   theta = asin(a_y / |u|)
// applied to the local acceleration components. They are reported values
// only; the attitude sent to the controller is R_local_body above.
//
// BODY RATES (from jerk j and yaw rate). With R_dot = R [w]x, b_k_dot =
// R (w x e_k):  b1_dot = w_z b2 - w_y b3,  b2_dot = -w_z b1 + w_x b3,
// b3_dot = w_y b1 - w_x b2. Differentiating b3 = u/|u| gives
//     h = b3_dot = (j - (b3.j) b3) / |u| = (m/f)(j - (b3.j) b3)
//     w_x = -b2 . h,   w_y = b1 . h.
// Differentiating the yaw constraint b1 . n = 0 with n_dot = -psi_dot c1:
//     w_z = (psi_dot (b1.c1) + w_y (b3.n)) / (b2.n).
// (For psi_dot = 0 and level flight this is w_z = 0; the Mellinger form
// r = psi_dot z_w.z_b belongs to a different yaw definition.)
//
// ANGULAR ACCELERATIONS (from snap s and yaw acceleration). With
// sigma = |u|, sigma_dot = b3.j, sigma_ddot = h.j + b3.s:
//     b3_ddot = (s - sigma_ddot b3 - 2 sigma_dot h) / sigma
//             = (w_dot_y + w_x w_z) b1 + (-w_dot_x + w_y w_z) b2 - (w_x^2 + w_y^2) b3
//     w_dot_x = -b2 . b3_ddot + w_y w_z,   w_dot_y = b1 . b3_ddot - w_x w_z
// and the second derivative of b1 . n = 0 (n_ddot = -psi_ddot c1 - psi_dot^2 n):
//     w_dot_z = -[(w_z w_x - w_dot_y)(b3.n) + w_x w_y (b2.n)
//                 - 2 psi_dot (w_z b2 - w_y b3).c1 - psi_ddot (b1.c1)] / (b2.n).
//
// FEED-FORWARD TORQUE (Euler, eq. 5.14): tau = I w_dot + w x I w (body).
//
// Usage:
//   FlatnessConfig fp{.mass_kg = 1.49};
//   model::ReferenceSample r{.a_local = a, .jerk_local = j, .snap_local = s, .yaw_rad = psi};
//   FlatState st;
//   if (flat_state(fp, r, st) == FlatnessStatus::kOk) { st.thrust_N; st.q_local_body; st.w_body; }
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "quadgnc/model/reference_sample.hpp"

namespace quadgnc::control {

/// Vehicle data the flatness map needs (the flight layer fills it from
/// VehicleConfig).
struct FlatnessConfig {
  double mass_kg = 1.49;
  double gravity_mps2 = 9.81;
  Eigen::Matrix3d inertia_kgm2 = Eigen::Vector3d(17.2e-3, 18.5e-3, 26.75e-3).asDiagonal();
};

enum class FlatnessStatus {
  kOk,
  kThrustNotUpward,  ///< a_z + g <= 0: the thrust cannot point there
  kYawSingular,      ///< thrust (nearly) horizontal along the yaw normal
  kInvalidInput,     ///< NaN / infinite input
};

[[nodiscard]] const char* to_string(FlatnessStatus s) noexcept;

struct FlatState {
  double thrust_N = 0.0;
  Eigen::Vector3d b3_local = Eigen::Vector3d::UnitZ();  ///< thrust direction
  Eigen::Matrix3d R_local_body = Eigen::Matrix3d::Identity();
  Eigen::Quaterniond q_local_body = Eigen::Quaterniond::Identity();
  double tilt_rad = 0.0;
  double roll_rad = 0.0;   ///< thesis convention phi = atan2(a_x, a_z + g)
  double pitch_rad = 0.0;  ///< thesis convention theta = asin(a_y / |a + g e_z|)
  Eigen::Vector3d w_body = Eigen::Vector3d::Zero();          ///< rad/s
  Eigen::Vector3d w_dot_body = Eigen::Vector3d::Zero();      ///< rad/s^2
  Eigen::Vector3d torque_body_Nm = Eigen::Vector3d::Zero();  ///< I w_dot + w x I w
};

/// Attitude and thrust only (acceleration and yaw). noexcept, no allocation.
[[nodiscard]] FlatnessStatus attitude_from_acceleration(const FlatnessConfig& p,
                                                        const Eigen::Vector3d& acceleration_mps2,
                                                        double yaw_rad, FlatState& out) noexcept;

/// Full map: thrust, attitude, rates, angular accelerations, torque.
/// noexcept, no allocation; on a non-Ok status `out` is left unspecified.
[[nodiscard]] FlatnessStatus flat_state(const FlatnessConfig& p, const model::ReferenceSample& ref,
                                        FlatState& out) noexcept;

/// Throwing convenience: InputError naming "acceleration_mps2" (a_z + g <= 0),
/// "yaw_rad" (singular) or the non-finite field.
[[nodiscard]] FlatState flat_state_or_throw(const FlatnessConfig& p,
                                            const model::ReferenceSample& ref);

/// Inverse map: the centre-of-mass acceleration produced by `thrust_N` along
/// the body z axis: a = R [0, 0, f]/m - g e_z.
[[nodiscard]] Eigen::Vector3d acceleration_from_attitude(const FlatnessConfig& p,
                                                         const Eigen::Quaterniond& q_local_body,
                                                         double thrust_N) noexcept;

/// Thesis eq. 5.12: a = [s_phi c_theta, s_theta, c_phi c_theta] f/m - g e_z.
[[nodiscard]] Eigen::Vector3d acceleration_from_thesis_angles(const FlatnessConfig& p,
                                                              double roll_rad, double pitch_rad,
                                                              double thrust_N) noexcept;

/// z-y-x yaw of an attitude (our yaw definition): atan2(R(1,0), R(0,0)).
[[nodiscard]] double yaw_of(const Eigen::Matrix3d& R_local_body) noexcept;

}  // namespace quadgnc::control
