#pragma once
// Attitude loop on the quaternion error (geometric PD with feed-forward),
// run at the simulator's inner rate (1 kHz).
//
//   q_e   = q_des^-1 (x) q              (desired body -> actual body)
//   R_e   = R(q_e);  w_d = R_e^T w_des,  w_dot_d = R_e^T w_dot_des  (in the current body)
//   tau   = -Kq sign(q_e,w) q_e,vec - Kw (w - w_d)
//           + w x I w - I (w x w_d - w_dot_d)                      (feed-forward)
//
// The last term is Lee's exact feed-forward: with it, and on the reference,
// the closed loop reproduces the flatness torque I w_dot_des + w x I w.
// sign(q_e,w) picks the shorter rotation (no unwinding).
//
// GAIN DESIGN. For a small error rotation vector theta, q_e,vec = theta/2, so
// each axis is I theta'' = -(Kq/2) theta - Kw theta'. Choosing
//     Kq = 2 I diag(wn^2),   Kw = 2 I diag(zeta wn)
// gives theta'' + 2 zeta wn theta' + wn^2 theta = 0 on every axis (also for a
// non-diagonal I). Numbers for Borea (I = diag(17.2, 18.5, 26.75) g m^2) with
// the 0.03 s motor lag and a 1.5 ms computation/ZOH delay in the open loop
//     L(s) = (2 zeta wn s + wn^2) / (s^2 (0.03 s + 1)) e^{-0.0015 s}:
//   wn = 18, zeta = 0.9: crossover 27 rad/s, phase margin 28 deg  (too little)
//   wn = 15, zeta = 0.9: crossover 23 rad/s, phase margin 33 deg
//   wn = 12, zeta = 0.9: crossover 20 rad/s, phase margin 39 deg
//   wn = 10, zeta = 0.9: crossover 17 rad/s, phase margin 43.5 deg, GM ~30 dB  <- default
// The motor lag (corner 33 rad/s) caps the useful bandwidth, so the default
// roll/pitch loop is wn = 10 rad/s, zeta = 0.9: predicted step response
// without lag: overshoot 0.15%, 2% settling 0.47 s; with the 0.03 s lag
// (third-order closed loop 0.03 s^3 + s^2 + 18 s + 100): no overshoot,
// 2% settling ~0.51 s. Yaw has ~8x less torque authority (b = 0.016 m vs
// r = 0.25 m) and needs no bandwidth: wn = 4 rad/s, zeta = 1 (settling ~1.5 s).
// Resulting gains: Kq = diag(3.44, 3.70, 0.856) N m, Kw = diag(0.310, 0.333, 0.214) N m s.
// Measured (tests/control/controller_test.cpp, nonlinear rigid body, RK4):
// 0.2 rad roll/pitch step 0.14% overshoot, 0.469 s settling (0.511 s with the
// 0.03 s lag), yaw 1.459 s.
//
// A non-finite input gives a zero torque (and no exception).
//
// Usage (1 kHz):
//   AttitudeController att({.inertia_kgm2 = vp.inertia_kgm2});
//   AttitudeCommand a = att.update(c.q_local_body_des, c.w_body_des, c.w_dot_body_des,
//                                  q_local_body, w_body);   // a.torque_body_Nm
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>

namespace quadgnc::control {

struct AttitudeGains {
  Eigen::Vector3d natural_frequency_radps{10.0, 10.0, 4.0};
  Eigen::Vector3d damping{0.9, 0.9, 1.0};
};

struct AttitudeControllerConfig {
  Eigen::Matrix3d inertia_kgm2 = Eigen::Vector3d(17.2e-3, 18.5e-3, 26.75e-3).asDiagonal();
  AttitudeGains gains;
  /// Per-axis |tau| clamp (infinite = none; the allocation saturates rotors).
  Eigen::Vector3d torque_max_Nm =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  bool feedforward = true;
};

struct AttitudeCommand {
  Eigen::Vector3d torque_body_Nm = Eigen::Vector3d::Zero();
  Eigen::Vector3d error_rotation_body = Eigen::Vector3d::Zero();  ///< 2 sign(w) q_e,vec, rad
  Eigen::Vector3d rate_error_body = Eigen::Vector3d::Zero();      ///< w - w_d, rad/s
  bool torque_limited = false;
};

class AttitudeController {
 public:
  /// Throws InputError naming the field (inertia not symmetric positive
  /// definite, non-positive frequencies/damping, negative torque limits).
  explicit AttitudeController(const AttitudeControllerConfig& params = {});

  /// noexcept and allocation-free. Quaternions are normalised internally.
  AttitudeCommand update(const Eigen::Quaterniond& q_local_body_des,
                         const Eigen::Vector3d& w_body_des, const Eigen::Vector3d& w_dot_body_des,
                         const Eigen::Quaterniond& q_local_body,
                         const Eigen::Vector3d& w_body) const noexcept;

  [[nodiscard]] const Eigen::Matrix3d& kq() const noexcept { return kq_; }  ///< N m
  [[nodiscard]] const Eigen::Matrix3d& kw() const noexcept { return kw_; }  ///< N m s
  [[nodiscard]] const AttitudeControllerConfig& params() const noexcept { return params_; }

 private:
  AttitudeControllerConfig params_;
  Eigen::Matrix3d kq_;
  Eigen::Matrix3d kw_;
};

}  // namespace quadgnc::control
