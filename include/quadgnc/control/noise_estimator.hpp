#pragma once
// Embedded Model Control noise estimator (thesis 3.1.1, 5.3; Canuto's EMC):
// the discrete embedded model runs beside the plant, driven by the command
// the controller actually issued; the model error e = y - C x_hat is the
// only measure of the past uncertainty and is fed back to the noise inputs,
//     w(k) = L e(k),   x_hat(k+1) = A x_hat(k) + B u(k) + c + G_e w(k),
// so the disturbance state D absorbs whatever the model does not know.
//
// MODEL. One integrator chain [y, rate, D] of model/embedded_models.hpp:
// the vertical model [z, v_z, D] (D in m/s^2), the same model with g = 0 for
// a horizontal axis, or the spin model [psi, Gamma, D_psi] (D in rad/s^2).
// OUTPUT AND OBSERVABILITY. The output is the first state only (position,
// yaw angle). With noise entering only the rate and disturbance rows (the
// printed G) the continuous error polynomial is s^3 + l2 s + l1: the s^2
// term is missing, so no gain stabilises the error. We resolve it as
// Canuto's EMC does: a third noise input w_p drives the position row,
//     G_e = [G | Ts e_1]    (w = [w1, w2, w_p] in the model's w order),
// which makes every error-polynomial coefficient assignable from the single
// position output. (The other documented remedy, measuring velocity too,
// would feed a second navigation output into the estimator; we keep the
// position-only form so that the estimator is one scalar loop per axis
// whose gains have a closed form.)
//
// GAIN DESIGN (pole placement of the error dynamics, exact in discrete
// time). Error eps = x - x_hat obeys eps(k+1) = (A - K C) eps with
// K = G_e L. For a chain A = I + N, N strictly upper triangular, and
// C = e_1^T, the matrix determinant lemma in delta = z - 1 gives
//     det(delta I - N + K e_1^T) = delta^3 + K1 delta^2
//                                  + (N01 K2 + N02 K3) delta + N01 N12 K3,
// affine in K, so matching delta^3 + c2 delta^2 + c1 delta + c0 =
// prod(delta - (z_i - 1)), z_i = exp(s_i Ts), gives
//     K3 = c0 / (N01 N12),  K2 = (c1 - N02 K3) / N01,  K1 = c2,
// and L = G_e^-1 K. Working in delta instead of z keeps this well
// conditioned at Ts = 1 ms, where every z_i is within 1 % of 1.
// The continuous poles are real and distinct, s_i = -w {0.8, 1, 1.25} for a
// bandwidth w (split by 25 % around w so each eigenvalue is simple and can
// be checked exactly; the response is close to a triple pole at -w).
//
// Allocation-free after construction; deterministic.
//
// Usage (per control step):
//   ChainNoiseEstimator est(model::make_vertical_model(1e-3), 3.0);
//   est.reset(z, v_z);                   // once
//   est.correct(z_measured);              // e, w from the measurement at k
//   double d = est.disturbance();         // use in the control law at k
//   est.predict(u_z);                     // the command actually issued at k
#include <Eigen/Core>
#include <array>

#include "quadgnc/model/embedded_models.hpp"

namespace quadgnc::control {

class ChainNoiseEstimator {
 public:
  using Model = model::VerticalModel;  ///< same type as model::SpinModel
  using State = Model::State;

  ChainNoiseEstimator() = default;
  /// Throws InputError ("bandwidth_radps") for a non-positive bandwidth or
  /// one so high that a pole falls outside 0 < z < 1 with margin
  /// (1.25 w Ts must be below 0.5), and ("model") when the model is not a
  /// triple integrator chain with output e_1. `wrap_angle`: the output is an
  /// angle (yaw); the error is wrapped to (-pi, pi] and so is x_hat(0).
  ChainNoiseEstimator(const Model& model, double bandwidth_radps, bool wrap_angle = false);

  /// Continuous poles s_i = -w {0.8, 1, 1.25} (rad/s) of a bandwidth w.
  [[nodiscard]] static std::array<double, 3> poles_radps(double bandwidth_radps) noexcept;

  /// x_hat = [y, rate, 0].
  void reset(double y, double rate) noexcept;
  /// Model error e = y - C x_hat and the noise w = L e held until predict().
  /// Returns e.
  double correct(double y) noexcept;
  /// x_hat <- A x_hat + B u + c + G_e w.
  void predict(double u) noexcept;

  [[nodiscard]] double disturbance() const noexcept { return x_(2); }
  [[nodiscard]] const State& state() const noexcept { return x_; }
  [[nodiscard]] const Model& model() const noexcept { return model_; }
  [[nodiscard]] const Eigen::Vector3d& noise_gain() const noexcept { return L_; }    ///< L
  [[nodiscard]] const Eigen::Matrix3d& noise_input() const noexcept { return Ge_; }  ///< G_e
  /// A - G_e L C: its eigenvalues are exp(s_i Ts).
  [[nodiscard]] Eigen::Matrix3d error_dynamics() const noexcept;
  /// Designed discrete eigenvalues exp(s_i Ts).
  [[nodiscard]] const std::array<double, 3>& designed_eigenvalues() const noexcept { return z_; }

 private:
  Model model_;
  Eigen::Matrix3d Ge_ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d L_ = Eigen::Vector3d::Zero();
  std::array<double, 3> z_{};
  State x_ = State::Zero();
  Eigen::Vector3d w_ = Eigen::Vector3d::Zero();
  bool wrap_ = false;
};

}  // namespace quadgnc::control
