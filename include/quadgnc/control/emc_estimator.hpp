#pragma once
// Embedded Model Control disturbance estimation for the whole vehicle
// (thesis 3.1.1 and 5.3): four noise estimators (control/noise_estimator.hpp)
// beside the plant, one per channel, and the disturbances they estimate.
//
//   x, y:  [p, v, D] of model::make_vertical_model(Ts, g = 0)   D in m/s^2
//   z:     [z, v_z, D] of model::make_vertical_model(Ts, g)     D in m/s^2
//   yaw:   [psi, Gamma, D_psi] of model::make_spin_model(Ts)    D_psi in rad/s^2
//
// INPUTS. The translational models are driven by the specific force the
// controller actually commanded, u = f_cmd / m_nominal * b3 (local; b3 = the
// estimated body z axis when the command is issued; gravity is the models'
// known input c), so D = a_true - (u - g e_z) absorbs everything the nominal
// model does not know: wind force / m, the mass error (f/m_true - f/m_nom),
// thrust errors, motor lag. The spin model is driven by tau_z,cmd / I_zz,nominal,
// so D_psi absorbs yaw torque disturbances, inertia error and the gyroscopic
// coupling (I_xx - I_yy) w_x w_y / I_zz the model leaves out.
//
// WHY PER-AXIS [p, v, D] FOR x AND y AND NOT THE 7-STATE HORIZONTAL MODEL.
// The horizontal model (5.3.2) is commanded in u = dOmega/dt (1/s^2) through
// the attitude chain q -> Omega; our cascade instead commands an acceleration
// and realises it with flatness and a quaternion attitude loop at 10 rad/s
// (attitude_controller.hpp). Feeding the model the specific force computed
// from the ESTIMATED attitude (alpha q of the horizontal model, taken as a
// measured known input) reduces the horizontal model to its translational
// part [x, v, D3]: exactly the chain used here, with our D = the thesis's D3.
// The attitude part (q, Omega, D1, D2) would duplicate the attitude loop, and
// a roll/pitch torque disturbance shows up as an attitude offset that the
// input already contains; its effect on position is removed by the position
// loop. CORRECTION (measured, tests/flight/fault_flight_test.cpp): the last
// step does not hold. The PD position loop balances a torque-induced
// attitude offset with a steady position error that no estimator here sees
// (a rotor at 70 % thrust: 1.6 m). Roll/pitch torque disturbances are
// therefore estimated on the body rates by torque_disturbance_estimator.hpp
// (the D1 of the horizontal model); yaw torque disturbances by the spin model.
//
// BANDWIDTH (pole placement, noise_estimator.hpp: s_i = -w {0.8, 1, 1.25}).
// With measurements that are the true state the estimator and the position
// loop separate: the closed loop has the PD poles (wn = 1.2 rad/s) and the
// estimator poles, and the estimate error eps_D drives the position error
// as a disturbance. The estimator bandwidth w is bounded
//   - from above by the dynamics the embedded model leaves out: the attitude
//     loop that realises the commanded tilt (10 rad/s, attitude_controller.hpp)
//     and the motor lag (1/0.03 s = 33 rad/s): an estimator near them would
//     read their transients as disturbance and feed them back (the
//     separation argument no longer holds there); w well below the 10 rad/s
//     inner control bandwidth keeps that interaction small and filters
//     navigation noise once the output comes from sensors;
//   - from below by the disturbance bandwidth: constant wind and mass errors
//     are DC, but 1-cosine gusts of 0.5-2 s have their energy up to
//     ~2 pi / 2 s = 3 rad/s; the estimate should follow them, and it should
//     settle faster than the position loop it assists (1.2 rad/s) so the
//     position error a step disturbance causes is short-lived.
// Default translation w = 3 rad/s (poles 2.4, 3, 3.75 rad/s: below the inner
// loop by a factor > 3, above the position loop by 2.5); yaw w = 2 rad/s
// (the yaw loop is wn = 4 rad/s).
// MEASURED (scenarios/hover-wind.toml: 0.5 N wind + 10 % mass error applied
// as a step at t = 0, true-state measurements; `quadgnc run`):
//   w [rad/s]            1      2      3      5      8      12     30
//   peak |p - p_t| [m]   0.49   0.36   0.28   0.19   0.13   0.094  0.047
//   steady state [m]     4e-3   2e-4   6e-5   2e-5   1e-5   6e-6   3e-6
// (PD alone: 0.72 m steady.) On true states the loop stays stable far above
// the 10 rad/s bound (w = 30 tested; the thesis TBVP is unchanged to 0.1 mm
// in final error for w = 1..30), so the bound above is a robustness margin,
// not a stability limit: the estimate is essentially the second derivative
// of the measured position low-passed at w, so navigation noise of sigma m
// near w shows up as ~w^2 sigma m/s^2 in D_hat and in the tilt command; with
// estimated states lower w first (key control.emc_bandwidth_radps).
// Price of disturbance rejection: a 1-cosine gust (1.5 N, 2 s, hover) peaks
// at 0.26 m with EMC against 0.33 m without, but the lagging estimate leaves
// a tail after the gust (2.6 cm at 4 s after it against 1.1 cm).
//
// Allocation-free per step; run at the rate it was designed for (Ts).
#include <Eigen/Core>
#include <array>

#include "quadgnc/control/noise_estimator.hpp"

namespace quadgnc::control {

struct EmcConfig {
  bool enabled = true;                       ///< false: plain PD + FF cascade
  double translation_bandwidth_radps = 3.0;  ///< w of the x, y, z estimators
  double yaw_bandwidth_radps = 2.0;          ///< w of the spin estimator
  /// w of the roll/pitch torque-disturbance estimator
  /// (torque_disturbance_estimator.hpp).
  double attitude_bandwidth_radps = 5.0;
  /// Estimator period; the flight layer sets it to the physics step.
  double sample_time_s = 1e-3;
  model::Discretisation discretisation = model::Discretisation::kZeroOrderHold;
};

class EmcEstimator {
 public:
  static constexpr int kYaw = 3;  ///< channel index of the spin estimator

  EmcEstimator() = default;
  /// Throws InputError naming "emc.translation_bandwidth_radps",
  /// "emc.yaw_bandwidth_radps" or "emc.sample_time_s".
  EmcEstimator(const EmcConfig& params, double gravity_mps2);

  void reset(const Eigen::Vector3d& p_local, const Eigen::Vector3d& v_local, double yaw_rad,
             double yaw_rate_radps) noexcept;
  [[nodiscard]] bool initialised() const noexcept { return initialised_; }
  /// Not started: the next caller resets from a measured state.
  void restart() noexcept { initialised_ = false; }
  /// Model errors from the measured position and yaw at step k.
  void correct(const Eigen::Vector3d& p_local, double yaw_rad) noexcept;
  /// Advances the models with the commands issued at step k:
  /// specific force f/m_nom b3 (local, m/s^2) and tau_z / I_zz (rad/s^2).
  void predict(const Eigen::Vector3d& specific_force_local_mps2, double yaw_accel_radps2) noexcept;

  [[nodiscard]] Eigen::Vector3d acceleration_disturbance_local_mps2() const noexcept;
  [[nodiscard]] double yaw_disturbance_radps2() const noexcept { return ch_[kYaw].disturbance(); }
  [[nodiscard]] const ChainNoiseEstimator& channel(int i) const {
    return ch_.at(static_cast<std::size_t>(i));
  }

 private:
  std::array<ChainNoiseEstimator, 4> ch_{};
  bool initialised_ = false;
};

}  // namespace quadgnc::control
