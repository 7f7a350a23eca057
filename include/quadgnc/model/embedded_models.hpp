#pragma once
// Discrete embedded models (thesis 5.3.1-5.3.3) with their disturbance
// states, as small fixed-size state-space objects:
//
//   x(k+1) = A x(k) + B u(k) + G w(k) + c,     y(k) = C x(k)
//
// u is the (feedback-linearised) command, w the unpredictable noise input of
// the disturbance dynamics, c a known constant input (gravity).
//
// The thesis writes the models with the sample time normalised to 1 and
// obtains them by forward Euler, x(k+1) = x(k) + Ts xdot(k) (eq. 5.19; the
// text calls it backward Euler). We build them from dimensional continuous
// models xdot = Ac x + Bc u + Gc w + cc with Ts in seconds and two choices:
//   kForwardEuler:   A = I + Ac Ts, B = Bc Ts, G = Gc Ts, c = cc Ts.
//                    With Ts = 1 this is exactly the printed structure.
//   kZeroOrderHold:  A = exp(Ac Ts), [B G c] = int_0^Ts exp(Ac s) ds [Bc Gc cc]
//                    (u, w held over the sample). All three Ac are nilpotent
//                    (chains of integrators), so the series is finite and the
//                    discretisation exact: samples of the continuous response.
// Noise w is in the continuous units of the derivative it drives (e.g. m/s^3
// for an acceleration random walk), held over the sample.
//
// Vertical (5.3.1), state [z (m), v_z (m/s), D (m/s^2)]:
//   zdot = v_z,  v_zdot = u_z - g + D + w2,  Ddot = w1,
//   u_z = cos(phi) cos(theta) f_bz / m  (m/s^2);  C = [1 0 0] (altitude).
// Spin (5.3.3), state [psi (rad), Gamma = psi rate (rad/s), D_psi (rad/s^2)]:
//   psidot = Gamma,  Gammadot = u_psi + D_psi + w1,  D_psidot = w2,
//   u_psi = tau_z / I_zz (rad/s^2);  C = [1 0 0].
// Horizontal (5.3.2), one axis, state
//   [x (m), v (m/s), q (-), Omega (1/s), D1 (1/s^2), D2 (1/s^3), D3 (m/s^2)]:
//   xdot = v,  vdot = alpha q + D3 + w5,  qdot = Omega,  Omegadot = u + D1 + w2,
//   D1dot = D2 + w1,  D2dot = w3,  D3dot = w4,
// with q = s_phi c_theta (x axis) or s_theta (y axis) of thesis eq. 5.12,
// Omega = dq/dt, u = d(Omega)/dt the command (1/s^2) and the time-varying
// parameter alpha = f_bz / m (m/s^2; the thesis writes alpha = f_bz(k) with
// the mass and Ts normalised away). C = [e_x; e_q] (position and q).
// DEPARTURES: the printed horizontal matrices are garbled (an 8-row A, a
// 6-row G, the command entering the velocity row, D3 coupled to nothing).
// We read them as above: the command drives Omega (attitude is commanded by
// torque), D1-D2 is the second-order torque-disturbance drift the text
// describes ("disturbance as torque"), D3 the acceleration disturbance, and
// the five noise inputs keep the printed pairing as far as it is legible.
#include <Eigen/Core>

namespace quadgnc::model {

enum class Discretisation {
  kForwardEuler,   ///< thesis (5.19) with dimensional Ts
  kZeroOrderHold,  ///< exact for inputs held over the sample
};

template <int NX, int NU, int NW, int NY>
struct DiscreteModel {
  static constexpr int kStates = NX;
  using State = Eigen::Matrix<double, NX, 1>;
  using Input = Eigen::Matrix<double, NU, 1>;
  using Noise = Eigen::Matrix<double, NW, 1>;
  using Output = Eigen::Matrix<double, NY, 1>;

  Eigen::Matrix<double, NX, NX> A = Eigen::Matrix<double, NX, NX>::Identity();
  Eigen::Matrix<double, NX, NU> B = Eigen::Matrix<double, NX, NU>::Zero();
  Eigen::Matrix<double, NX, NW> G = Eigen::Matrix<double, NX, NW>::Zero();
  Eigen::Matrix<double, NY, NX> C = Eigen::Matrix<double, NY, NX>::Zero();
  State c = State::Zero();  ///< known constant input (gravity)
  double Ts_s = 0.0;

  [[nodiscard]] State step(const State& x, const Input& u, const Noise& w) const {
    return A * x + B * u + G * w + c;
  }
  [[nodiscard]] State step(const State& x, const Input& u) const { return A * x + B * u + c; }
  [[nodiscard]] Output output(const State& x) const { return C * x; }
};

using VerticalModel = DiscreteModel<3, 1, 2, 1>;
using SpinModel = DiscreteModel<3, 1, 2, 1>;
using HorizontalModel = DiscreteModel<7, 1, 5, 2>;

/// Throws InputError if Ts_s is not positive and finite (field "Ts_s") or g
/// not finite. Allocation-free.
[[nodiscard]] VerticalModel make_vertical_model(
    double Ts_s, double gravity_mps2 = 9.81,
    Discretisation method = Discretisation::kZeroOrderHold);
[[nodiscard]] SpinModel make_spin_model(double Ts_s,
                                        Discretisation method = Discretisation::kZeroOrderHold);
/// alpha_mps2 = f_bz / m at this sample (re-make the model each sample when it
/// changes; this is cheap and allocation-free).
[[nodiscard]] HorizontalModel make_horizontal_model(
    double Ts_s, double alpha_mps2, Discretisation method = Discretisation::kZeroOrderHold);

}  // namespace quadgnc::model
