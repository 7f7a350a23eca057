#pragma once
// Position loop: PD on the position and velocity error plus the reference
// acceleration (feed-forward), optional integral with anti-windup, then a
// clamp to the tilt and thrust envelope and differential flatness to the
// desired attitude, thrust, body rates and angular accelerations.
//
//     a_cmd = a_ref + Kp (p_ref - p) + Kd (v_ref - v) + Ki int (p_ref - p) dt - D_hat
//
// D_hat is the estimated acceleration disturbance of Embedded Model Control
// (emc_estimator.hpp; zero when disturbance estimation is off): subtracting
// it before the clamp is the thesis's disturbance rejection (3.1.1).
//
// GAIN DESIGN. With the inner loops fast, each axis is a double integrator
// e'' = -Kd e' - Kp e; we place it as a critically damped second order
// system, Kp = wn^2, Kd = 2 zeta wn, zeta = 1, wn = 1.2 rad/s:
//     Kp = 1.44 1/s^2, Kd = 2.4 1/s  (2% settling of a position step ~ 4.9 s,
// no overshoot; feed-forward of a_ref does the tracking, feedback only removes
// errors). Separation from the attitude loop (wn = 10 rad/s, see
// attitude_controller.hpp): with the attitude closed loop
// T(s) = wn^2/(tau_m s^3 + s^2 + 2 zeta wn s + wn^2), tau_m = 0.03 s, in series,
// the position loop keeps a phase margin of 52 deg at a 2.4 rad/s crossover
// (wn = 1.5 gives 46 deg, wn = 2 only 37 deg).
// The integral (Ki, default 0 = off) is clamped so |Ki int e| <= integral_limit
// per axis, and frozen while the command is saturated (conditional
// integration: no wind-up against the clamp).
//
// CLAMP (documented envelope), on the specific force u = a_cmd + g e_z:
//   1. u_z in [thrust_min/m, thrust_max/m]        (vertical has priority)
//   2. |u_h| <= u_z tan(tilt_max)                 (tilt limit)
//   3. |u_h| <= sqrt((thrust_max/m)^2 - u_z^2)    (total thrust <= thrust_max)
// The horizontal part is scaled (direction kept). Hence thrust in
// [thrust_min, thrust_max] and tilt <= tilt_max always hold.
//
// THRUST. f = m |u| along the desired b3; optionally (default) projected on the
// current body z axis, f = m u . (R e_z), clamped to [thrust_min, thrust_max],
// so an attitude lag does not turn into a lateral force error.
//
// Feed-forward rates and angular accelerations come from the REFERENCE jerk
// and snap through flatness at the clamped acceleration (feedback terms are
// not differentiated).
//
// Usage (1 kHz):
//   PositionControllerConfig pp;  pp.vehicle.mass_kg = vp.mass_kg;  ...
//   PositionController pos(pp);
//   PositionCommand c = pos.update(ref, p_local, v_local, q_local_body, 1e-3);
//   // c.q_local_body_des, c.w_body_des, c.w_dot_body_des -> AttitudeController
//   // c.thrust_N -> allocation
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <numbers>

#include "quadgnc/control/flatness.hpp"
#include "quadgnc/model/reference_sample.hpp"

namespace quadgnc::control {

struct PositionGains {
  Eigen::Vector3d kp_per_s2 = Eigen::Vector3d::Constant(1.44);  ///< wn^2, wn = 1.2 rad/s
  Eigen::Vector3d kd_per_s = Eigen::Vector3d::Constant(2.4);    ///< 2 zeta wn, zeta = 1
  Eigen::Vector3d ki_per_s3 = Eigen::Vector3d::Zero();          ///< 0 = no integral
  double integral_limit_mps2 = 2.0;                             ///< max |Ki int e| per axis
  /// Critically damped (or zeta-damped) PD from a natural frequency.
  [[nodiscard]] static PositionGains from_natural_frequency(double wn_radps, double zeta = 1.0);
};

struct PositionControllerConfig {
  FlatnessConfig vehicle;  ///< mass, gravity, inertia (fill from VehicleConfig)
  PositionGains gains;
  double tilt_max_rad = 35.0 * std::numbers::pi / 180.0;
  double thrust_min_N = 2.0;   ///< Borea: 4 x 0.1 N rotor minimum, with margin
  double thrust_max_N = 32.0;  ///< Borea: 4 x 9 N, ~10% left for torques
  bool project_thrust_on_attitude = true;
  bool rate_feedforward = true;  ///< false: w_des = w_dot_des = 0
};

struct PositionCommand {
  Eigen::Vector3d acceleration_raw_mps2 = Eigen::Vector3d::Zero();  ///< before clamping
  Eigen::Vector3d acceleration_mps2 = Eigen::Vector3d::Zero();      ///< after clamping
  double thrust_N = 0.0;
  Eigen::Quaterniond q_local_body_des = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_body_des = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_dot_body_des = Eigen::Vector3d::Zero();
  double tilt_des_rad = 0.0;
  bool tilt_limited = false;
  bool thrust_limited = false;
  FlatnessStatus status = FlatnessStatus::kOk;
};

class PositionController {
 public:
  /// Throws InputError naming the field for non-positive mass, gains < 0,
  /// tilt_max outside (0, 90 deg), thrust_min <= 0 or >= thrust_max.
  explicit PositionController(const PositionControllerConfig& params = {});

  /// One step. q_local_body: current (estimated) attitude, used for the
  /// thrust projection. dt_s > 0 advances the integral (0 leaves it alone).
  /// noexcept, allocation-free. A non-finite input gives status InvalidInput
  /// and a hover command. disturbance_local_mps2: D_hat, subtracted from the
  /// command (a non-finite value is ignored).
  PositionCommand update(
      const model::ReferenceSample& ref, const Eigen::Vector3d& p_local,
      const Eigen::Vector3d& v_local, const Eigen::Quaterniond& q_local_body, double dt_s,
      const Eigen::Vector3d& disturbance_local_mps2 = Eigen::Vector3d::Zero()) noexcept;

  void reset() noexcept { integral_.setZero(); }
  [[nodiscard]] const Eigen::Vector3d& integral() const noexcept { return integral_; }
  [[nodiscard]] const PositionControllerConfig& params() const noexcept { return params_; }

 private:
  PositionControllerConfig params_;
  Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();  ///< int (p_ref - p) dt, m s
};

}  // namespace quadgnc::control
