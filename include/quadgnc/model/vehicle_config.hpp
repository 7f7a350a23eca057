#pragma once
// Vehicle parameters: the Borea quadrotor (thesis table 3.1) plus what the
// thesis leaves open and a real vehicle needs.
//
// Body frame (_body): origin at the centre of mass, x towards rotor 1, y in
// the rotor plane, z along the thrust. (The thesis's printed B_zm puts rotor 1
// on +x: its torque column is r [sin 0, -cos 0] = [0, -r]; its text defines
// x_b along A1->A3. We follow B_zm.) Rotor i (1-based) sits at angle
//   a_i = first_rotor_angle_rad + alpha (i - 1),   alpha = 2 pi / n,
// from body x, at radius arm_length_m: r_i = r [cos a_i, sin a_i, 0].
// Spin directions alternate; rotor 1 turns counter-clockwise seen from above
// (angular velocity along +z_body), as in the thesis (rotors 1 and 3 CCW,
// 2 and 4 CW for n = 4).
//
// Defaults that are NOT in the thesis (documented choices):
//   thrust_coefficient_N_s2 = 1.0e-5 N/(rad/s)^2  (f = k_f w^2; 10" propeller
//       class: 9 N at ~950 rad/s, ~9000 rpm). Used only to report rotor speed.
//   yaw_torque_coefficient_m = 0.016 m  (reactive yaw torque = b f, typical
//       of 10" propellers: b = k_m / k_f).
//   rotor_force_min_N = 0.1 N (idle: motors are not stopped in flight),
//   rotor_force_max_N = 9.0 N, so that the maximum total thrust is 36 N,
//       thrust/weight ~2.5 at 1.49 kg. The thesis's guidance examples use a
//       thrust bound of 100 N, which this vehicle cannot deliver: guidance
//       bounds must be consistent with n * rotor_force_max_N.
//   motor_time_constant_s = 0.03 s (first-order lag of the rotor force).
//   gravity_mps2 = 9.81 (thesis table 3.2).
#include <Eigen/Core>

namespace quadgnc::model {

/// Largest rotor count supported; rotor vectors are fixed-capacity Eigen
/// vectors (no heap) of at most this size.
inline constexpr int kMaxRotors = 8;
using RotorVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxRotors, 1>;

struct VehicleConfig {
  double mass_kg = 1.49;
  /// Inertia about the centre of mass in the body frame (kg m^2).
  Eigen::Matrix3d inertia_kgm2 = Eigen::Vector3d(17.2e-3, 18.5e-3, 26.75e-3).asDiagonal();
  double arm_length_m = 0.25;           ///< rotor radius r (frame diameter 0.5 m)
  double propeller_diameter_m = 0.254;  ///< informative (not used by the dynamics)
  /// Radius of the sphere about the centre of mass that holds the whole
  /// vehicle (clearance to obstacles); 0 = arm_length_m plus half a propeller.
  double radius_m = 0.0;
  double height_m = 0.05;                   ///< informative
  int rotor_count = 4;                      ///< n, even, 4 <= n <= kMaxRotors
  double first_rotor_angle_rad = 0.0;       ///< angle of rotor 1 from body x
  double thrust_coefficient_N_s2 = 1.0e-5;  ///< k_f, N/(rad/s)^2
  double yaw_torque_coefficient_m = 0.016;  ///< b, m
  double rotor_force_min_N = 0.1;
  double rotor_force_max_N = 9.0;
  double motor_time_constant_s = 0.03;  ///< 0 means instantaneous rotors
  double gravity_mps2 = 9.81;

  /// Throws quadgnc::InputError naming the field ("vehicle.<field>") when:
  /// mass, arm, b, k_f, gravity not positive and finite; inertia not
  /// symmetric positive definite or its principal moments violate the
  /// triangle inequality (I1 + I2 >= I3 for every permutation); rotor_count
  /// odd, < 4 or > kMaxRotors (alternating spins cancel the yaw reaction at
  /// hover only for even n, and n = 3 cannot command yaw independently);
  /// not 0 <= f_min < f_max; n f_max <= m g (cannot hover); motor time
  /// constant negative.
  void validate() const;

  /// m g / n: the rotor force at hover.
  [[nodiscard]] double hover_rotor_force_N() const { return mass_kg * gravity_mps2 / rotor_count; }
  /// radius_m, or arm_length_m + propeller_diameter_m / 2 when it is 0.
  [[nodiscard]] double collision_radius_m() const {
    return radius_m > 0.0 ? radius_m : arm_length_m + 0.5 * propeller_diameter_m;
  }
};

/// The Borea defaults (same as a default-constructed VehicleConfig).
[[nodiscard]] inline VehicleConfig borea() { return VehicleConfig{}; }

}  // namespace quadgnc::model
