#pragma once
// The constrained guidance problem of docs/guidance-formulation.md as data,
// its exact objective J, and a solver front end that maps it onto the
// structure-exploiting QP solver of quadgnc::opt.
//
// Planner model (local frame, per axis, zero-order hold on a_k):
//   p_{k+1} = p_k + Ts v_k + Ts^2/2 a_k,   v_{k+1} = v_k + Ts a_k.
// QP split: state x_k = [p_k, v_k, a_{k-1}] (9, or 3 per axis), input
// u_k = da_k = a_k - a_{k-1}, so that
//   a_k = a_{k-1} + da_k,   |da_k| <= da_max      (input box, k < P)
//   a_min <= a_{k-1} <= a_max                      (state box at stage k = 1..N)
//   p_N = target, v_N = 0, a_{N-1} = 0             (x_N = [target, 0, 0], TBVP)
// and every term of J is a stage cost: the cost on a_k sits on stage k+1.
// The control horizon P < N fixes da_k = 0 for k >= P (implemented exactly
// as B_k = 0 for those stages).
//
// Objective, exactly as in docs/guidance-formulation.md (gamma_da included):
//   J = sum_{k=0}^{N-1} [ rho sum_{(i,j) in pairs} (a_{i,k} - a_{j,k})^2
//                         + gamma_a |a_k - aref_k|^2 + gamma_da |a_k - a_{k-1}|^2 ]
//     + sum_{k=1}^{N} gamma (|p_k - pref_k|^2 + |v_k - vref_k|^2)
// gamma_da (acceleration change) is 0 in the thesis presets; the `tilt`
// preset uses it. No factor 1/2: objective() reports exactly J (plus the
// soft-bound penalty soft_weight * violation when soft bounds are violated).
//
// Usage:
//   auto f = quadgnc::guidance::make_formulation(MpcPreset::kThesisTbvp, 150);
//   f.p_target = {10, 10, 10};
//   quadgnc::guidance::MpcGuidanceSolver s;
//   s.setup(f);                        // allocates
//   const auto& sum = s.solve(f);      // no allocation
//   Eigen::Vector3d a0 = s.acceleration(0);
//   double J = s.objective();          // == formulation_objective(f, accelerations)
#include <Eigen/Core>
#include <array>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "quadgnc/opt/mpc_qp.hpp"

namespace quadgnc::guidance {

/// One constrained-guidance problem (all vectors in the local frame).
struct MpcFormulation {
  double Ts_s = 0.1;        ///< sample time (s)
  int horizon = 150;        ///< N (>= 1)
  int control_horizon = 0;  ///< P; 0 (or >= N) means da is free at every stage
  double t0_s = 0.0;        ///< time of stage 0 (only for reference generators)

  Eigen::Vector3d p0_m = Eigen::Vector3d::Zero();         ///< p_0
  Eigen::Vector3d v0_mps = Eigen::Vector3d::Zero();       ///< v_0
  Eigen::Vector3d a_prev_mps2 = Eigen::Vector3d::Zero();  ///< a_{-1}

  // Bounds per axis (any may be infinite); thesis chapter-7 defaults.
  Eigen::Vector3d a_min_mps2{-33.33, -33.33, -9.81};
  Eigen::Vector3d a_max_mps2{33.33, 33.33, 33.33};
  Eigen::Vector3d da_max_mps2{0.1, 0.1, 0.1};  ///< per sample
  Eigen::Vector3d v_min_mps = Eigen::Vector3d::Constant(-kInf);
  Eigen::Vector3d v_max_mps = Eigen::Vector3d::Constant(kInf);
  Eigen::Vector3d p_min_m{-kInf, -kInf, 0.0};
  Eigen::Vector3d p_max_m = Eigen::Vector3d::Constant(kInf);

  // Cost.
  std::vector<std::pair<int, int>> pairs;  ///< axis index pairs (0 = x, 1 = y, 2 = z)
  double rho = 0.0;
  double gamma = 0.0;
  double gamma_a = 0.0;
  double gamma_da = 0.0;
  /// pref_mps[k], vref[k] for the state at stage k = 1..N (index 0 unused);
  /// aref[k] for a_k, k = 0..N-1. Sizes >= N+1, N+1, N (empty = zero).
  std::vector<Eigen::Vector3d> pref_m, vref_mps, aref_mps2;

  // TBVP terminal equality p_N = p_target, v_N = 0, a_{N-1} = 0.
  bool terminal = false;
  Eigen::Vector3d p_target_m = Eigen::Vector3d::Zero();

  /// Soft (exact L1 penalty) position and velocity bounds; acceleration and
  /// its rate stay hard.
  bool soft_bounds = false;
  double soft_weight = 1e4;  ///< per unit of violation (must exceed the multipliers)

  /// Linear position rows n' p_k >= b (the keep-out half-spaces of the
  /// obstacle guidance, guidance/obstacle_rows.hpp), general rows of the QP.
  /// Stage k (1..N) holds position_row_count[k] rows, stored at
  /// position_rows[k * max_position_rows + i]. max_position_rows is fixed at
  /// setup (a problem with rows is never separable); the counts may change
  /// from solve to solve.
  struct PositionRow {
    Eigen::Vector3d n_local = Eigen::Vector3d::UnitX();  ///< unit normal
    double b_m = 0.0;
  };
  int max_position_rows = 0;
  std::vector<int> position_row_count;     ///< size N+1 (empty: no rows)
  std::vector<PositionRow> position_rows;  ///< size (N+1) * max_position_rows
  /// 0: the rows are hard. > 0: exact L1 penalty per metre of violation.
  double position_row_weight = 0.0;
  /// Rows at stage k (0 when there are none).
  [[nodiscard]] int rows_at(int k) const noexcept {
    return k < static_cast<int>(position_row_count.size()) ? position_row_count[k] : 0;
  }

  static constexpr double kInf = std::numeric_limits<double>::infinity();

  /// Throws quadgnc::InputError naming the field ("mpc.<field>").
  void validate() const;
  /// The position rows' part of validate().
  void validate_position_rows() const;
  /// True when cost and constraints decouple per axis (no pair term).
  [[nodiscard]] bool separable() const noexcept {
    return (rho == 0.0 || pairs.empty()) && max_position_rows == 0;
  }
  /// Effective control horizon (P, or N when P == 0 or P > N).
  [[nodiscard]] int effective_control_horizon() const noexcept {
    return (control_horizon <= 0 || control_horizon > horizon) ? horizon : control_horizon;
  }
};

enum class MpcPreset {
  kThesisTbvp,      ///< pairs (x,z),(y,x), rho 1, gamma 0, gamma_a 1e-6, terminal equality
  kThesisTracking,  ///< pairs (x,z),(y,z), rho 1, gamma 1, gamma_a 1, no terminal
  /// Separable TBVP cost: gamma_a = 1 (horizontal acceleration and a_z away
  /// from 0, i.e. thrust tilt and thrust change), gamma_da = 10 (acceleration
  /// change, i.e. attitude rate), no pairs, terminal equality.
  kTilt,
};
[[nodiscard]] const char* ToString(MpcPreset preset) noexcept;

/// Sets pairs, rho, gamma, gamma_a, gamma_da and terminal of the preset.
void apply_preset(MpcFormulation& f, MpcPreset preset);
/// A formulation with the thesis bounds, the preset, horizon N, zero
/// references (sized N+1 / N) and the vehicle at rest at the origin.
[[nodiscard]] MpcFormulation make_formulation(MpcPreset preset, int horizon);

/// Positions and velocities p_k, v_k (k = 0..N) of the planner model driven
/// by a_0..a_{N-1} (exact zero-order hold).
void simulate_plan(const MpcFormulation& f, const std::vector<Eigen::Vector3d>& a_mps2,
                   std::vector<Eigen::Vector3d>& p_m, std::vector<Eigen::Vector3d>& v_mps);
/// J of the header exactly, from the accelerations alone (independent of any
/// solver). a_mps2.size() must be f.horizon.
[[nodiscard]] double formulation_objective(const MpcFormulation& f,
                                           const std::vector<Eigen::Vector3d>& a_mps2);
/// Largest violation of the hard bounds and terminal equalities of f by the
/// plan a_mps2 (0 when feasible); mixed units, for tests and reports.
[[nodiscard]] double formulation_violation(const MpcFormulation& f,
                                           const std::vector<Eigen::Vector3d>& a_mps2);

/// Maps an MpcFormulation onto opt::MpcQpSolver: one coupled 9-state solver,
/// or three independent 3-state solvers when f.separable().
class MpcGuidanceSolver {
 public:
  MpcGuidanceSolver();
  ~MpcGuidanceSolver();
  MpcGuidanceSolver(MpcGuidanceSolver&&) noexcept;
  MpcGuidanceSolver& operator=(MpcGuidanceSolver&&) noexcept;

  /// Sizes the solver for f.horizon stages and f's structure (separable or
  /// not, terminal or not). Allocates. Throws InputError for invalid f.
  void setup(const MpcFormulation& f, const opt::MpcQpConfig& options = {});
  /// Loads f (horizon <= setup horizon, same structure as at setup) and
  /// solves it; warm: start from the previous solution shifted by one stage.
  /// Allocates nothing. The status of a separable problem is the worst axis'.
  /// warm_shift: the stages the warm start shifts by (1 in receding
  /// horizon, 0 to re-solve the same sample with new rows).
  const opt::MpcQpSummary& solve(const MpcFormulation& f, bool warm = false, int warm_shift = 1);

  [[nodiscard]] const opt::MpcQpSummary& summary() const noexcept { return summary_; }
  /// a_k, k = 0..N-1 of the last solve.
  [[nodiscard]] Eigen::Vector3d acceleration(int k) const;
  [[nodiscard]] Eigen::Vector3d position(int k) const;  ///< k = 0..N
  [[nodiscard]] Eigen::Vector3d velocity(int k) const;  ///< k = 0..N
  /// Copies a_0..a_{N-1} into out (resizes out: allocates if it grows).
  void accelerations(std::vector<Eigen::Vector3d>& out) const;
  /// J of the last solve: the QP objective with the reference terms that no
  /// variable touches (the solver's objective constant), soft penalty included.
  [[nodiscard]] double objective() const noexcept { return summary_.objective; }
  [[nodiscard]] int horizon() const noexcept { return horizon_; }
  [[nodiscard]] bool separable() const noexcept { return separable_; }
  /// QP size of the last loaded problem: decision variables (N*(nx+nu) summed
  /// over axes) and constraint rows (finite bound sides + terminal rows).
  [[nodiscard]] int num_variables() const;
  [[nodiscard]] int num_constraints() const;

  /// The underlying QP solvers, read only (their iterate, costates, bound
  /// multipliers and summary: e.g. for an independent KKT check). The
  /// coupled one is in use when !separable(), axis i = 0, 1, 2 otherwise.
  [[nodiscard]] const opt::MpcQpSolver<9, 3>& coupled_qp() const noexcept;
  [[nodiscard]] const opt::MpcQpSolver<3, 1>& axis_qp(int i) const noexcept;

 private:
  void load(const MpcFormulation& f);
  void load_position_rows(const MpcFormulation& f);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  opt::MpcQpSummary summary_;
  int horizon_ = 0;
  bool separable_ = false;
};

}  // namespace quadgnc::guidance
