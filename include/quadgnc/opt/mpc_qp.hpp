#pragma once
// Structure-exploiting interior-point solver for linear-quadratic MPC.
//
// The problem (stages k = 0..N, N the active horizon):
//
//   minimise   sum_{k=0}^{N-1} [ 1/2 x_k' Q_k x_k + 1/2 u_k' R_k u_k + u_k' S_k x_k
//                                + q_k' x_k + r_k' u_k ]
//              + 1/2 x_N' Q_N x_N + q_N' x_N
//              + sum_{k=1}^{N} w_k' (max(0, xlb_k - x_k) + max(0, x_k - xub_k))   (soft rows)
//   subject to x_0 = x0 (given)
//              x_{k+1} = A_k x_k + B_k u_k + c_k                  k = 0..N-1
//              ulb_k <= u_k <= uub_k                              k = 0..N-1
//              xlb_k <= x_k <= xub_k  (hard rows)                 k = 1..N
//              C x_N = d                                          (n_t rows, optional)
//              lg_k <= D_k x_k + E_k u_k <= ug_k  (general rows)  k = 0..N
//                (at most ng_max rows per stage, hard or soft; E_N unused)
//
// Convention: the objective carries the factor 1/2 on the quadratic terms
// (Summary::objective is exactly the expression above, soft penalties
// included). Q_k, R_k may be only positive semidefinite (a singular Hessian
// is accepted); [Q S'; S R] must be PSD. Bounds may be +-infinity and may
// differ per stage; bounds on x_0 are ignored (x_0 is fixed). A hard
// component with lb == ub is met to 1e-10 (1 + |lb|) (its two rows are set
// that far apart, since they have no interior) and converges more slowly
// than eliminating it.
// Soft rows replace the hard state box by the exact L1 penalty with weight
// w_k(i) >= 0 per unit of violation (exact when w exceeds the multiplier).
// General rows (HPIPM's C, D, lg, ug) may be soft the same way, with a
// weight per row; their number per stage may change from solve to solve up
// to MpcQpDims::ng_max, without a new setup. A problem with general rows in
// its active horizon skips the active-set phase and the crossover (both
// work on box rows): it is solved by the interior-point iteration, or by the
// unconstrained check when its optimum meets every row.
//
// Method (docs/solver.md gives the whole of it and the reasons): a
// primal-dual interior point (Mehrotra 1992 predictor-corrector) on the slack
// form of the box rows, each Newton system solved by a Riccati recursion in
// O(N (nx^3 + nu^3)), the terminal rows folded into its tail. A cold solve
// first tries the equality-constrained optimum and, when it violates a few
// rows, a dual active-set phase from it (Goldfarb-Idnani 1983) with the same
// factorisation; the iteration starts from a projected Newton point, may end
// in a crossover on its active set (Tapia's indicators), and a warm solve
// starts from the previous solution shifted. Bound sides that the reachable
// box from x0 clears are left out (presolve). One convergence test decides
// the status of every path.
//
// Real-time use: setup() sizes every buffer (allocates); the set_*() updates
// and solve() allocate nothing. The horizon can be shortened per solve
// (set_horizon, shrinking-horizon TBVP) without a new setup. solve() can warm
// start from the previous solution shifted by a given number of stages.
//
// Usage:
//   quadgnc::opt::MpcQpSolver<3, 1> s;
//   s.setup({.horizon = 50, .nx = 3, .nu = 1, .n_terminal = 3});
//   s.set_dynamics_all(A, B, c);  s.set_cost_all(Q, R, S, q, r);
//   s.set_input_bounds_all(ulb, uub);  s.set_terminal_constraint(C, d);
//   s.set_initial_state(x0);
//   const auto& summary = s.solve();
//   if (summary.status == quadgnc::opt::SolveStatus::kSolved) use(s.input(0));
#include <Eigen/Dense>
#include <memory>
#include <string>

namespace quadgnc::opt {

namespace detail {
template <int NX, int NU>
class MpcQpEngine;
}  // namespace detail

/// Outcome of a solve. Every value is a status, never an exception.
enum class SolveStatus {
  kNotRun,            ///< solve() has not been called since setup().
  kSolved,            ///< all three tolerances met (primal, dual, gap).
  kSolvedInaccurate,  ///< stopped (limit) with residuals within 1e3 x tolerance.
  kIterationLimit,    ///< Options::max_iterations reached, not accurate.
  kTimeLimit,         ///< Options::time_limit_us exceeded, not accurate.
  kPrimalInfeasible,  ///< bounds/dynamics/terminal/rows are contradictory (presolve
                      ///< interval propagation; diverging multipliers with a
                      ///< stalled primal residual; or a step blocked to zero
                      ///< with it). The iterate is not a solution.
  kDualInfeasible,    ///< objective unbounded below (primal iterate diverges).
  kNumericalFailure,  ///< a factorisation failed or the step collapsed.
};
[[nodiscard]] const char* ToString(SolveStatus status) noexcept;

/// Solver options; every field has a default. validate() throws InputError naming a bad field.
/// docs/solver.md ("Options") says what each part of the method does.
struct MpcQpConfig {
  int max_iterations = 50;     ///< IPM iteration limit (>= 1).
  double time_limit_us = 0.0;  ///< wall-clock budget per solve; 0 = none.
  double tol_primal = 1e-9;    ///< inf-norm of dynamics, bound and terminal residuals.
  double tol_dual = 1e-8;      ///< inf-norm of stationarity / (1 + |linear cost|_inf).
  // Gap test: t'lambda <= tol_gap_abs + min(tol_gap |f_qp|, tol_gap_objective
  // |f|), f_qp the objective without its constant (set_objective_constant), f
  // with it. With the primal and dual residuals met, the gap bounds the
  // objective error: |f - f*| <= 1e-7 |f| + 1e-11.
  double tol_gap = 1e-10;               ///< relative to the QP part of the objective.
  double tol_gap_objective = 1e-7;      ///< relative to the objective with its constant.
  double tol_gap_abs = 1e-11;           ///< absolute part of the complementarity test.
  double fraction_to_boundary = 0.995;  ///< step stays this fraction inside the cone.
  double regularization = 1e-11;        ///< added to the diagonal of each Re_k (singular R).
  double initial_slack = 0.1;           ///< cold start: minimum slack and multiplier value.
  bool presolve_check = true;  ///< interval propagation for infeasibility before iterating.
  /// Leave out the state bound sides that the reachable box from x0 clears
  /// (by 1e-6 (1 + |bound|)): they can never be active (multiplier 0).
  bool drop_redundant_rows = true;
  /// Cold solve: first the equality-constrained optimum (one Newton step, no
  /// bound rows); if it meets every bound it is the solution (iterations 0,
  /// Summary::unconstrained_optimum), else the active-set phase continues.
  bool unconstrained_check = true;
  /// Dual active-set phase (Goldfarb-Idnani on the box rows) after that
  /// check, one Newton solve per entering row. It hands over to the
  /// iteration when more rows would be active than this, when the first
  /// point violates more than half of it, when a row depends on the active
  /// ones, or with soft rows. 0 = off; a larger value in set_options()
  /// allocates once.
  int active_set_limit = 48;
  /// A warm request may take the check instead of the warm-started
  /// iteration: the path whose last use cost less work (counted, so the
  /// choice is deterministic), the other every 16th request (64th after a
  /// failed check). false: always the warm-started iteration.
  bool warm_check = true;
  /// Crossover near the end of the iteration: the rows it takes as active
  /// are fixed on their bounds and that equality-constrained QP is solved;
  /// the point is returned only if the convergence test accepts it.
  bool polish = true;
  bool newton_initial_point = true;  ///< cold start from one projected Newton step.
  double projection_floor = 5.0;     ///< least slack / multiplier after that projection.
  /// When the projected point violates its bounds by more than
  /// projection_floor, also raise them by its scale-aware shift (Mehrotra's,
  /// scaled by the violation in box widths; docs/solver.md): a far waypoint
  /// converges within the iteration limit.
  bool scaled_start = true;
  bool center_projection = true;  ///< then raise t l of every hard row to the median.
  double warm_floor = 1e-12;      ///< warm start: least slack / multiplier of the shifted point.
  bool warm_restart = true;       ///< a blocked or failing warm start restarts cold.
  /// From the second blocked warm start in a row, the next 1, 2, 4, ... warm
  /// requests (at most this many) start cold; a warm start that is not
  /// blocked resets the count. 0 = try every warm start.
  int warm_backoff_limit = 2;
  bool warm_projection = true;  ///< a warm start also takes the projected Newton step.
  /// Fold the terminal rows into the Riccati recursion over the shortest
  /// well-conditioned tail instead of the whole horizon.
  bool fold_terminal = true;
  double fold_condition_limit = 1e8;  ///< largest pivot-ratio^2 of the tail's Schur complement.
  /// Refinement steps of the corrector once only the stationarity fails (the
  /// costates lose digits when the barrier terms reach 1e12). 0 = never.
  int newton_refinement = 2;
  double divergence_threshold = 1e10;  ///< |multiplier| or |iterate| deemed divergent.

  /// Throws quadgnc::InputError naming the field ("MpcQpConfig.<field>")
  /// and the reason if invalid (the project's validate() contract).
  void validate() const;
  /// The same test without throwing: empty when valid, else "field: reason".
  [[nodiscard]] std::string invalid_reason() const;
};

/// Result of the last solve. Fields start at "not run" values.
struct MpcQpSummary {
  SolveStatus status = SolveStatus::kNotRun;
  /// Interior-point iterations after the starting point (its projected Newton
  /// step, one factorisation, is not counted): a warm start whose projection
  /// lands on the solution reports 0.
  int iterations = 0;
  double primal_residual = -1.0;  ///< inf-norm, absolute (see MpcQpConfig::tol_primal).
  double dual_residual = -1.0;    ///< inf-norm, scaled.
  double gap = -1.0;              ///< sum of complementarity products.
  double objective = 0.0;  ///< objective of the header's convention (with 1/2), plus its constant.
  double solve_time_us = 0.0;
  bool warm_started = false;
  bool warm_restarted = false;  ///< the warm start was blocked and restarted cold.
  int dropped_rows = 0;         ///< state bound rows left out (MpcQpConfig::drop_redundant_rows).
  /// The equality-constrained optimum met every bound (MpcQpConfig::
  /// unconstrained_check): solved by one Newton step, no bound active.
  bool unconstrained_optimum = false;
  /// Rows that the active-set phase of the cold check (MpcQpConfig::
  /// active_set_limit) fixed at their bounds when it solved the problem (then
  /// iterations 0); 0 otherwise.
  int active_set_rows = 0;
  /// Steps of that phase (rows added plus rows dropped), whether it solved
  /// the problem or handed over to the interior-point iteration.
  int active_set_steps = 0;
  /// The interior-point iteration ended in the crossover (MpcQpConfig::
  /// polish): the returned point solves the QP with the reported active rows
  /// on their bounds.
  bool polished = false;
  /// Crossover attempts of this solve (accepted or not).
  int polish_tries = 0;
  /// A warm start was asked for, but the backoff (MpcQpConfig::
  /// warm_backoff_limit) started cold.
  bool warm_skipped = false;
  /// Stage s from which the last Newton step carried the terminal rows (the
  /// tail s..N, MpcQpConfig::fold_terminal); 0 = the whole horizon.
  int terminal_fold_stage = 0;
  /// The cold check reused the equality-constrained factorisation of an
  /// earlier solve: it depends on A_k, B_k, Q_k, R_k, S_k, C, the horizon
  /// and the options only, and none of them changed since.
  bool reused_factorization = false;

  [[nodiscard]] bool IsSolutionUsable() const noexcept {
    return status == SolveStatus::kSolved || status == SolveStatus::kSolvedInaccurate;
  }
  [[nodiscard]] std::string BriefReport() const;
};

/// Sizes fixed at setup.
struct MpcQpDims {
  int horizon = 0;     ///< maximum number of stages N (>= 1).
  int nx = 0;          ///< state size (must equal the template NX if fixed).
  int nu = 0;          ///< input size (must equal the template NU if fixed).
  int n_terminal = 0;  ///< rows of the terminal equality C x_N = d (0..nx).
  int ng_max = 0;      ///< general rows lg <= D x + E u <= ug per stage, at most.
};

/// Riccati-based interior-point solver. NX, NU are compile-time sizes or
/// Eigen::Dynamic. Explicitly instantiated for (3,1), (9,3), (Dynamic,Dynamic).
template <int NX, int NU>
class MpcQpSolver {
 public:
  using StateVec = Eigen::Matrix<double, NX, 1>;
  using InputVec = Eigen::Matrix<double, NU, 1>;
  using MatXX = Eigen::Matrix<double, NX, NX>;
  using MatUU = Eigen::Matrix<double, NU, NU>;
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUX = Eigen::Matrix<double, NU, NX>;
  using MatTX = Eigen::Matrix<double, Eigen::Dynamic, NX, Eigen::ColMajor, NX, NX>;
  using VecT = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, NX, 1>;
  using MatXT = Eigen::Matrix<double, NX, Eigen::Dynamic,
                              (NX == 1 ? Eigen::RowMajor : Eigen::ColMajor), NX, NX>;
  using MatUT = Eigen::Matrix<double, NU, Eigen::Dynamic,
                              (NU == 1 ? Eigen::RowMajor : Eigen::ColMajor), NU, NX>;
  using MatTT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, NX, NX>;

  MpcQpSolver();
  ~MpcQpSolver();
  MpcQpSolver(const MpcQpSolver& other);
  MpcQpSolver& operator=(const MpcQpSolver& other);
  MpcQpSolver(MpcQpSolver&&) noexcept;
  MpcQpSolver& operator=(MpcQpSolver&&) noexcept;

  /// Sizes every buffer (allocates). Data are reset to: A = I, B = 0, c = 0,
  /// zero cost, infinite bounds, hard rows, C = 0, d = 0, x0 = 0.
  /// Throws InputError for inconsistent sizes or invalid options.
  void setup(const MpcQpDims& dims, const MpcQpConfig& options = {});

  // ---- data updates (no allocation; InputError names the field) ----------
  void set_options(const MpcQpConfig& options);
  void set_horizon(int n_active);  ///< 1 <= n_active <= dims().horizon.
  void set_initial_state(const StateVec& x0);
  void set_dynamics(int k, const MatXX& A, const MatXU& B, const StateVec& c);
  void set_dynamics_all(const MatXX& A, const MatXU& B, const StateVec& c);
  /// Stage cost of stage k (0..N). R, S, r are unused at the last active stage.
  void set_cost(int k, const MatXX& Q, const MatUU& R, const MatUX& S, const StateVec& q,
                const InputVec& r);
  void set_cost_all(const MatXX& Q, const MatUU& R, const MatUX& S, const StateVec& q,
                    const InputVec& r);
  void set_linear_cost(int k, const StateVec& q, const InputVec& r);
  void set_state_bounds(int k, const StateVec& lb, const StateVec& ub);
  void set_state_bounds_all(const StateVec& lb, const StateVec& ub);
  void set_input_bounds(int k, const InputVec& lb, const InputVec& ub);
  void set_input_bounds_all(const InputVec& lb, const InputVec& ub);
  /// Soft (L1) state rows at stage k: weight(i) > 0 makes row i soft, 0 hard.
  void set_soft_state_weights(int k, const StateVec& weight);
  /// General rows of stage k (0..N): lg <= D x_k + E u_k <= ug, D.rows()
  /// rows (0..ng_max; 0 removes them), bounds may be infinite (lg <= ug).
  /// E may be empty (0 x 0: no input term); it is unused at the last active
  /// stage. weight (optional, per row): > 0 makes the row soft (exact L1
  /// penalty per unit of violation), 0 hard. Column-major D, E (MatrixXd,
  /// or fixed columns) are read in place: no allocation.
  void set_general_rows(int k, const Eigen::Ref<const Eigen::MatrixXd>& D,
                        const Eigen::Ref<const Eigen::MatrixXd>& E,
                        const Eigen::Ref<const Eigen::VectorXd>& lg,
                        const Eigen::Ref<const Eigen::VectorXd>& ug);
  void set_general_rows(int k, const Eigen::Ref<const Eigen::MatrixXd>& D,
                        const Eigen::Ref<const Eigen::MatrixXd>& E,
                        const Eigen::Ref<const Eigen::VectorXd>& lg,
                        const Eigen::Ref<const Eigen::VectorXd>& ug,
                        const Eigen::Ref<const Eigen::VectorXd>& weight);
  void set_terminal_constraint(const MatTX& C, const VecT& d);
  void set_terminal_target(const VecT& d);
  /// Constant added to the objective (0 after setup): the terms of the
  /// caller's objective that no variable touches (|reference|^2 of a tracking
  /// cost). It changes no iterate, but the reported objective and the
  /// relative gap test then refer to the caller's value: a tracking run near
  /// its reference has J ~ 1e-6 while the QP part alone is ~ -1e3.
  void set_objective_constant(double c);

  /// Solve the current problem. warm_shift < 0: cold start; warm_shift >= 0:
  /// warm start from the previous solution shifted by that many stages (1 in
  /// receding horizon, 0 for a re-solve). Allocates nothing.
  const MpcQpSummary& solve(int warm_shift = -1);

  // ---- results ------------------------------------------------------------
  [[nodiscard]] const MpcQpSummary& summary() const noexcept;
  [[nodiscard]] const MpcQpDims& dims() const noexcept;
  [[nodiscard]] int horizon() const noexcept;
  [[nodiscard]] StateVec state(int k) const;
  [[nodiscard]] InputVec input(int k) const;
  /// Dynamics multiplier of x_k = A x_{k-1} + ... (costate), k = 1..N.
  [[nodiscard]] StateVec costate(int k) const;
  /// Multipliers of the lower / upper state bound rows at stage k (>= 0).
  [[nodiscard]] StateVec state_lower_multiplier(int k) const;
  [[nodiscard]] StateVec state_upper_multiplier(int k) const;
  [[nodiscard]] InputVec input_lower_multiplier(int k) const;
  [[nodiscard]] InputVec input_upper_multiplier(int k) const;
  [[nodiscard]] VecT terminal_multiplier() const;
  /// General rows at stage k and the multipliers of their lower / upper
  /// sides (>= 0, one per row; these accessors allocate).
  [[nodiscard]] int general_rows(int k) const;
  [[nodiscard]] Eigen::VectorXd general_lower_multiplier(int k) const;
  [[nodiscard]] Eigen::VectorXd general_upper_multiplier(int k) const;
  /// Objective of the header's convention at the current iterate, plus the
  /// objective constant.
  [[nodiscard]] double objective() const;
  /// Number of decision variables (N nu + N nx) and of finite bound rows,
  /// general row sides and terminal rows of the active horizon.
  [[nodiscard]] int num_variables() const noexcept;
  [[nodiscard]] int num_constraints() const;

  // Raw data accessors (for KKT checks in tests).
  [[nodiscard]] const MatXX& A(int k) const;
  [[nodiscard]] const MatXU& B(int k) const;

 private:
  // Data, iterate and workspace (src/opt/engine.hpp), sized at setup.
  std::unique_ptr<detail::MpcQpEngine<NX, NU>> impl_;
};

extern template class MpcQpSolver<3, 1>;
extern template class MpcQpSolver<9, 3>;
extern template class MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic>;

using MpcQpSolverX = MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic>;

}  // namespace quadgnc::opt
