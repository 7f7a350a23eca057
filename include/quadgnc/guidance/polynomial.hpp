#pragma once
// Polynomial guidance with free final time (thesis section 6.1).
//
// Per axis the highest state is the SNAP (4th derivative of position),
// a polynomial of degree 4 in time (eq. 6.1-6.2):
//
//     alpha(t) = C0 + C1 t + C2 t^2 + C3 t^3 + C4 t^4 = Phi(t)^T C
//
// The state vector, in this order, is x = [alpha (snap), jerk, acceleration,
// velocity, position] and evolves as (eq. 6.3)
//
//     x(t) = x0(t) + A(t) C,   A(t)_{r,i} = t^{i+r} i! / (i+r)!,  r, i = 0..4
//
// (row 0 is Phi^T = [1 t t^2 t^3 t^4], row r its r-fold integral).
// x0(t) is the free evolution of the initial jerk j0, acceleration a0,
// velocity v0 and position p0 with the initial snap taken as 0:
//
//     x0(t) = [0, j0, a0 + j0 t, v0 + a0 t + j0 t^2/2, p0 + v0 t + a0 t^2/2 + j0 t^3/6].
//
// Boundary conditions at t_f: alpha = 0, jerk = 0, a = a_f, v = v_f, p = p_f,
// so b(t_f) = x_f - x0(t_f). The cost is the snap energy (eq. 6.4, 6.6)
//
//     J_E = int_0^tf alpha^2 dt = C^T S(t_f) C,   S_{ij} = t_f^{i+j+1} / (i+j+1),
//
// and the minimum-weighted-norm solution (eq. 6.7) is
//
//     C(t_f) = S^-1 A^T (A S^-1 A^T)^-1 b.
//
// NOTE: A(t_f) is square (5 conditions, 5 coefficients) and invertible for
// t_f > 0, so eq. 6.7 collapses to C = A^-1 b: the "minimum norm" has nothing
// to choose, J_E only ranks the final times. We implement eq. 6.7 as written
// (tests check it equals A^-1 b). For conditioning it is evaluated in
// normalised time: with D_c = diag(1, t, .., t^4), D_r = diag(1, t, .., t^4),
//     A(t) = D_r A(1) D_c,   S(t) = t D_c S(1) D_c
// and substituting in 6.7 gives exactly C(t) = D_c^-1 K D_r^-1 b with the
// constant K = S(1)^-1 A(1)^T (A(1) S(1)^-1 A(1)^T)^-1, and
// J_E = t (D_c C)^T S(1) (D_c C).
//
// Free final time: t_f is searched in [t_min, t_max] for the least J_E: a
// uniform coarse grid, then golden-section refinement on the grid interval(s)
// around the best grid point (end points included, so a minimum at t_min or
// t_max is found as such). Either one common t_f for the three axes
// (minimising the sum of their J_E) or one t_f per axis.
//
// Polynomials satisfy the boundary conditions a priori but guarantee no bound
// along the way (thesis end of 6.1.1): check_envelope() reports peak
// acceleration, tilt and thrust along the profile and every bound it breaks.
//
// Frames: all vectors in the local frame (x north, y west, z up), SI units.
//
// Usage:
//   PolynomialProblem pb;  pb.target_position_m = {10, 10, 10};
//   PolynomialPlan plan = plan_polynomial(pb, {.t_min_s = 1, .t_max_s = 10});
//   plan.axis(0).t_f_s, plan.axis(0).coefficients, plan.axis(0).cost;   // 10, C*, J_E
//   model::ReferenceSample s = plan.sample(t);          // p, v, a, jerk, snap at t (no allocation)
//   PolynomialBounds b;  b.mass_kg = 1.49;  b.tilt_max_rad = 0.6;  ...
//   PolynomialEnvelope e = check_envelope(plan, b);  // e.peak_tilt_deg, e.within_bounds
#include <Eigen/Core>
#include <array>
#include <limits>
#include <vector>

#include "quadgnc/model/reference_sample.hpp"

namespace quadgnc::guidance {

using Vector5d = Eigen::Matrix<double, 5, 1>;
using Matrix5d = Eigen::Matrix<double, 5, 5>;

/// A(t) of eq. 6.3: A_{r,i} = t^{i+r} i!/(i+r)! (rows: snap, jerk, acc, vel, pos).
[[nodiscard]] Matrix5d polynomial_A(double t_s) noexcept;
/// S(t_f) = int_0^tf Phi Phi^T dt, S_{ij} = t_f^{i+j+1}/(i+j+1).
[[nodiscard]] Matrix5d polynomial_S(double t_f_s) noexcept;

/// Initial state of one axis (the initial snap is taken as 0).
struct AxisInitial {
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double acceleration_mps2 = 0.0;
  double jerk_mps3 = 0.0;
};

/// Final state of one axis (the final snap and jerk are 0).
struct AxisFinal {
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double acceleration_mps2 = 0.0;
};

/// x0(t): free evolution [0, jerk, acc, vel, pos] of the initial state.
[[nodiscard]] Vector5d free_evolution(const AxisInitial& x0, double t_s) noexcept;
/// x_f as the 5-state [0, 0, a_f, v_f, p_f].
[[nodiscard]] Vector5d final_state(const AxisFinal& xf) noexcept;

/// One axis solved for one final time.
struct AxisSolution {
  double t_f_s = 0.0;
  Vector5d coefficients = Vector5d::Zero();  ///< C0..C4 of the snap polynomial
  double cost = 0.0;                         ///< J_E = C^T S C (m^2/s^7)
};

/// Eq. 6.7 for a fixed t_f > 0 (throws InputError "t_f_s" otherwise).
[[nodiscard]] AxisSolution solve_axis(const AxisInitial& x0, const AxisFinal& xf, double t_f_s);

/// State [snap, jerk, acc, vel, pos] at time t of a solved axis; for t >= t_f
/// the final state is held (snap = jerk = 0, a = a_f, v = v_f, p = p_f +
/// v_f (t - t_f) + a_f (t - t_f)^2/2; with the default a_f = v_f = 0 it is p_f).
[[nodiscard]] Vector5d evaluate_axis(const AxisInitial& x0, const AxisFinal& xf,
                                     const AxisSolution& sol, double t_s) noexcept;

struct PolynomialConfig {
  double t_min_s = 1.0;
  double t_max_s = 10.0;
  bool per_axis_time = false;  ///< false: one common t_f minimising sum of J_E
  int grid_points = 46;        ///< coarse grid size (>= 3)
  double time_tolerance_s = 1e-9;
};

/// Initial and final states of the three axes (local frame).
struct PolynomialProblem {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d jerk_mps3 = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_acceleration_mps2 = Eigen::Vector3d::Zero();
};

/// Where the time search found its minimum.
enum class TimeSearchResult { kInterior, kAtMin, kAtMax };

/// The solved three-axis plan. Sampling allocates nothing.
class PolynomialPlan {
 public:
  PolynomialPlan() = default;
  PolynomialPlan(const PolynomialProblem& problem, const std::array<AxisSolution, 3>& axes,
                 const std::array<TimeSearchResult, 3>& where);

  [[nodiscard]] const std::array<AxisSolution, 3>& axes() const noexcept { return axes_; }
  [[nodiscard]] const AxisSolution& axis(int i) const { return axes_.at(i); }
  [[nodiscard]] TimeSearchResult time_search(int i) const { return where_.at(i); }
  /// Sum of J_E over the axes.
  [[nodiscard]] double total_cost() const noexcept;
  /// Largest t_f of the three axes.
  [[nodiscard]] double duration_s() const noexcept;
  [[nodiscard]] const PolynomialProblem& problem() const noexcept { return problem_; }
  /// The flat outputs p, v, a, jerk, snap at time t (t measured from the
  /// plan's start; t < 0 is clamped to 0); the yaw is left zero.
  [[nodiscard]] model::ReferenceSample sample(double t_s) const noexcept;
  /// Samples at k*Ts, k = 0 .. ceil(duration/Ts) (allocates; setup only).
  [[nodiscard]] std::vector<model::ReferenceSample> sample_profile(double sample_time_s) const;

 private:
  PolynomialProblem problem_{};
  std::array<AxisInitial, 3> init_{};
  std::array<AxisFinal, 3> fin_{};
  std::array<AxisSolution, 3> axes_{};
  std::array<TimeSearchResult, 3> where_{};
};

/// Solves the free-final-time problem. Throws InputError naming the field
/// (options.t_min_s, options.t_max_s, options.grid_points, problem.*) for
/// non-positive or inverted time bounds and non-finite values.
[[nodiscard]] PolynomialPlan plan_polynomial(const PolynomialProblem& problem,
                                             const PolynomialConfig& options = {});

/// Bounds a polynomial plan cannot guarantee. Infinite = not checked.
struct PolynomialBounds {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  Eigen::Vector3d accel_min_mps2 = Eigen::Vector3d::Constant(-kInf);  ///< per axis
  Eigen::Vector3d accel_max_mps2 = Eigen::Vector3d::Constant(kInf);   ///< per axis
  double accel_step_max_mps2 = kInf;  ///< per axis |a(t_k) - a(t_{k-1})|, t_k = k Ts
  double sample_time_s = 0.1;         ///< Ts of the step check
  double velocity_max_mps = kInf;     ///< per axis |v|
  double z_min_m = -kInf;             ///< altitude floor
  double tilt_max_rad = kInf;         ///< acos(b3 . e_z)
  double thrust_max_N = kInf;         ///< m |a + g e_z|
  double mass_kg = 1.0;
  double gravity_mps2 = 9.81;
};

/// One check: the worst value seen, its limit, and by how much it is exceeded.
struct BoundCheck {
  double worst = 0.0;   ///< peak (or minimum for z) along the profile
  double limit = 0.0;   ///< the bound it is compared with
  double excess = 0.0;  ///< max(0, violation), in the unit of the bound
  bool ok = true;
};

struct PolynomialEnvelope {
  double peak_accel_norm_mps2 = 0.0;                              ///< max |a|
  Eigen::Vector3d peak_accel_abs_mps2 = Eigen::Vector3d::Zero();  ///< max |a_i| per axis
  Eigen::Vector3d accel_min_mps2 = Eigen::Vector3d::Zero();       ///< min a_i seen
  Eigen::Vector3d accel_max_mps2 = Eigen::Vector3d::Zero();       ///< max a_i seen
  double peak_accel_step_mps2 = 0.0;   ///< max per-sample change, any axis
  double peak_velocity_abs_mps = 0.0;  ///< max |v_i|, any axis
  double min_z_m = 0.0;
  double peak_tilt_deg = 0.0;
  double peak_thrust_N = 0.0;
  double min_vertical_specific_force_mps2 = 0.0;  ///< min (a_z + g); <= 0: thrust cannot point
  BoundCheck accel;                               ///< m/s^2, worst excess over the per-axis min/max
  BoundCheck accel_step;                          ///< m/s^2 per sample
  BoundCheck velocity;                            ///< m/s
  BoundCheck z_min;                               ///< m (worst = lowest z)
  BoundCheck tilt;                                ///< deg
  BoundCheck thrust;                              ///< N
  bool thrust_direction_ok = true;                ///< a_z + g > 0 everywhere
  bool within_bounds = true;                      ///< every check ok
  /// Largest excess over the GUIDANCE bounds (accel, accel_step, velocity,
  /// z_min; mixed units as in the scenario's max_bound_violation). Tilt and
  /// thrust excesses are in their own checks.
  double max_guidance_violation = 0.0;
};

/// Scans the plan every fine_step_s (default 1 ms) from 0 to its duration,
/// plus the guidance samples k*Ts for the step check.
[[nodiscard]] PolynomialEnvelope check_envelope(const PolynomialPlan& plan,
                                                const PolynomialBounds& bounds,
                                                double fine_step_s = 1e-3);

}  // namespace quadgnc::guidance
