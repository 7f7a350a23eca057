#pragma once
// Roll and pitch torque-disturbance estimation: the attitude part of the
// thesis's horizontal embedded model (5.3.2: Omega, with the torque
// disturbance D1 "disturbance as torque"), written on the body rates.
//
// WHY. A torque disturbance on roll or pitch (a rotor that lost thrust, an
// off-centre payload) is not visible to the translational estimators of
// emc_estimator.hpp: they are driven by the specific force along the ACTUAL
// attitude, so the model and the plant agree and D stays zero. The PD
// attitude loop then holds the disturbance with a steady attitude error,
// the position loop holds that with a steady position error, and nothing
// integrates it away (measured: a rotor at 70 % thrust in hover leaves a
// 1.6 m offset). Estimating the torque and subtracting it from the torque
// command removes the offset (tests/flight/fault_flight_test.cpp).
//
// MODEL per body axis i in {x, y}, sampled with period Ts (zero-order hold
// of the commanded angular acceleration, exact for a held input):
//   w_i(k+1) = w_i(k) + Ts (u_i(k) + D_i(k)),   D_i(k+1) = D_i(k) + noise,
//   u = I^-1 (tau_cmd - w x I w)   (rad/s^2; nominal inertia, measured w),
// output y = w_i (gyro / navigation body rate). D_i (rad/s^2) absorbs the
// torque disturbance / I_ii, inertia errors and the motor lag between the
// commanded and the delivered torque.
// NOISE ESTIMATOR (EMC): the model error e = y - w_hat drives both states,
// x_hat(k+1) = A x_hat + B u + L e, so the estimation error obeys
// eps(k+1) = (A - L C) eps with
//   A - L C = [1 - l1, Ts; -l2, 1],
//   det(z I - (A - L C)) = z^2 - (2 - l1) z + (1 - l1 + l2 Ts).
// POLE PLACEMENT: continuous poles s = -w {1, 1.25} mapped to z = exp(s Ts):
//   l1 = 2 - (z1 + z2),   l2 = (z1 z2 - 1 + l1) / Ts.
// BANDWIDTH: default w = 5 rad/s, half the attitude loop's 10 rad/s (so the
// estimate does not fight the loop it assists, and the 33 rad/s motor lag
// is seen as a short transient) and above the position loop's 1.2 rad/s.
// The control law subtracts tau_hat = I D_hat (body x, y) from the torque
// command. Yaw is left to the spin model of emc_estimator.hpp.
// Allocation-free.
#include <Eigen/Dense>

namespace quadgnc::control {

class TorqueDisturbanceEstimator {
 public:
  TorqueDisturbanceEstimator() = default;
  /// Throws InputError naming "emc.attitude_bandwidth_radps" (must be in
  /// (0, 50] and below the Nyquist rate) or "emc.sample_time_s".
  TorqueDisturbanceEstimator(double bandwidth_radps, double sample_time_s,
                             const Eigen::Matrix3d& inertia_kgm2);

  void reset(const Eigen::Vector3d& w_body) noexcept;
  /// Model error from the measured body rates at step k.
  void correct(const Eigen::Vector3d& w_body) noexcept;
  /// Advances the model with the torque commanded at step k (N m, body).
  void predict(const Eigen::Vector3d& torque_cmd_body_Nm, const Eigen::Vector3d& w_body) noexcept;

  /// Estimated disturbance torque (body, N m; z = 0: yaw is the spin model's).
  [[nodiscard]] Eigen::Vector3d torque_body_Nm() const noexcept;
  /// The gains [l1, l2] and the error-dynamics matrix of one axis (tests).
  [[nodiscard]] Eigen::Vector2d gains() const noexcept { return {l1_, l2_}; }
  [[nodiscard]] Eigen::Matrix2d error_dynamics() const noexcept;

 private:
  double Ts_ = 1e-3, l1_ = 0.0, l2_ = 0.0;
  Eigen::Matrix3d I_ = Eigen::Matrix3d::Identity(), I_inv_ = Eigen::Matrix3d::Identity();
  Eigen::Vector2d w_hat_ = Eigen::Vector2d::Zero();  ///< body x, y rates (rad/s)
  Eigen::Vector2d d_hat_ = Eigen::Vector2d::Zero();  ///< rad/s^2
  Eigen::Vector2d e_ = Eigen::Vector2d::Zero();      ///< last model error
};

}  // namespace quadgnc::control
