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
//
// Method: primal-dual interior point (Mehrotra predictor-corrector, one step
// length) on the slack form of the box constraints. (Chosen over ADMM by
// measurement: an ADMM iteration costs about one Newton solve here, and
// OSQP needs 75-1175 of them on the standard problems for eps 1e-5 alone,
// where this method needs 8-13 factorisations for 1e-9; docs/solver.md, "Why an
// interior point and not ADMM".) Each Newton system is an
// equality-constrained LQ problem solved by a Riccati recursion, O(N (nx^3 +
// nu^3)) per iteration. The terminal equality is handled without enlarging
// the recursion: the factorisation does not depend on the terminal multiplier
// nu, so the same backward recursion carries the sensitivity W_k = (A_k +
// B_k K_k)' W_{k+1}, W_N = C', stored per stage with M_k = -Re_k^{-1} B_k'
// W_{k+1}, and the n_t x n_t Schur complement G = sum_k W_{k+1}' B_k Re_k^{-1}
// B_k' W_{k+1}. Each right-hand side then costs one backward pass (at the
// current multiplier nu0), one forward pass, a solve with G for the change
// dnu, and one forward pass with k_k + M_k dnu (plus one per refinement step
// when G is ill-conditioned); the costates are P_k dx_k + p_k + W_k dnu.
// Terminal fold (fold_terminal): the sensitivities are carried only over the
// shortest tail s..N whose G_tail is well conditioned (3 stages on the TBVPs:
// n_t / n_u). There dnu = G_tail^{-1} (W_s' dx_s + e_s - rterm) is a function
// of dx_s, and P_s + W_s G_tail^{-1} W_s' is the exact cost-to-go of the
// constrained tail, so stages 0..s-1 run the plain recursion and the
// multiplier's extra forward passes cover the tail only (tbvp-thesis-N150:
// 42.9 M -> 31.8 M instructions per cold solve). A tail that never becomes
// well conditioned (a short horizon, inputs missing near the end) keeps the
// whole-horizon form; Summary::terminal_fold_stage says which was used.
// Box rows are kept as a compact list of the finite bound sides (built per
// solve), so a bound at +-infinity costs nothing per iteration, and neither
// does a state bound side that the reachable box from x0 clears (presolve,
// MpcQpConfig::drop_redundant_rows). Such a row cannot change the solution,
// yet its complementarity product must be driven to ~1e-12 like any other,
// at most 200x per iteration (the fraction to the boundary): left in, the
// idle rows set the iteration count of every warm start. Products with
// a sparse A_k, B_k (at most half dense) run over their nonzeros.
//
// Unconstrained check: a cold solve first takes one Newton step with every
// bound row left out (the equality-constrained optimum). When that point
// meets every bound it is the optimum, with all bound multipliers 0, and the
// solve ends there (iterations 0, Summary::unconstrained_optimum):
// tbvp-tilt-N150, a smooth move inside its envelope, 11 iterations -> 0 and
// 875 -> 92 us. MpcQpConfig::unconstrained_check turns it off.
//
// Active-set phase: when that optimum violates a few hard rows, a dual
// active-set method (Goldfarb-Idnani) continues from it with the same
// factorisation. A box row fixes one component, so the response of the
// equality-constrained optimum to a row's multiplier is one Newton solve
// with a unit gradient (backward from the row's stage, then forward), and
// the matrix G_AA = E_A' K^{-1} E_A that couples the active rows is read off
// those responses. The most violated row enters; the multipliers of the
// active rows move to keep them on their bounds, a row whose multiplier
// would turn negative leaves, and the phase ends when no row is violated:
// the KKT conditions then hold to rounding, and the usual convergence test
// confirms them (iterations 0, Summary::active_set_rows). tbvp-thesis-N150
// (12 active rate rows at the two ends of the move): 15 interior-point
// iterations -> 12 solves and one factorisation. The phase hands over to
// the iteration (which starts cold, as below) when the active set would
// exceed MpcQpConfig::active_set_limit, when the first point violates more
// than half that many rows (tracking-thesis-N150 rides its rate bounds on
// 144 rows: a solve per row would cost more than the iteration), when an
// entering row depends on the active ones with no multiplier to limit it
// (infeasible or degenerate), or with soft rows.
//
// Crossover: near the end of the iteration (long steps, complementarity
// within 1e5 of its test) the rows that the iterate marks as active
// (multiplier above ten times the slack, slack at least halved by the last
// step: Tapia's indicator) are fixed on
// their bounds and that equality-constrained QP is solved with one
// factorisation (augmented Lagrangian, MpcQpConfig::polish). The point
// ends the solve when the convergence test accepts it (Summary::polished):
// the last iterations, which only shrink the complementarity products of an
// active set already found, are skipped, and the active rows sit exactly on
// their bounds. tracking-thesis-N150: 12 iterations -> 8.
//
// Starting points: a cold solve takes one affine Newton step from u = 0 in
// full (dynamics and terminal rows then hold exactly) and floors each bound
// row's slack and multiplier at projection_floor (Mehrotra's idea per row),
// then raises each row's multiplier so that its complementarity product is
// at least the median over the rows: tbvp-thesis-N150 17 -> 14 iterations,
// tracking-thesis-N150-P10 16 -> 7. When the projected point lies far
// outside its bounds (a waypoint hundreds of metres away violates the rate
// bounds by tens to hundreds of box widths, beyond projection_floor), the
// floors scale with it
// (MpcQpConfig::scaled_start): every slack is at least 1.5 times the
// largest violation (Mehrotra 1992, sec. 7), every multiplier at least 1.5
// times the most negative multiplier times (1 + the violation in box
// widths). tests/guidance/cold_start_sweep_test.cpp sweeps the range it
// must cover (steps of 0.1 m to 1 km, weights over three decades). A warm solve shifts the previous
// primal-dual iterate, takes the same projected step if the shifted point
// misses the dynamics or the terminal rows (floors warm_floor, no centring)
// and, if a step is blocked (< 1e-2) or the iteration fails (a collapsed
// step, a failed factorisation, a divergence test), restarts once from the
// cold point: only a cold iteration reports a failure.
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
#include <cstdint>
#include <string>
#include <vector>

namespace quadgnc::opt {

/// Outcome of a solve. Every value is a status, never an exception.
enum class SolveStatus {
  kNotRun,            ///< solve() has not been called since setup().
  kSolved,            ///< all three tolerances met (primal, dual, gap).
  kSolvedInaccurate,  ///< stopped (limit) with residuals within 1e3 x tolerance.
  kIterationLimit,    ///< Options::max_iterations reached, not accurate.
  kTimeLimit,         ///< Options::time_limit_us exceeded, not accurate.
  kPrimalInfeasible,  ///< bounds/dynamics/terminal are contradictory (presolve
                      ///< interval propagation, or diverging multipliers with a
                      ///< stalled primal residual). The iterate is not a solution.
  kDualInfeasible,    ///< objective unbounded below (primal iterate diverges).
  kNumericalFailure,  ///< a factorisation failed or the step collapsed.
};
[[nodiscard]] const char* ToString(SolveStatus status) noexcept;

/// Solver options; every field has a default. validate() names a bad field.
struct MpcQpConfig {
  int max_iterations = 50;     ///< IPM iteration limit (>= 1).
  double time_limit_us = 0.0;  ///< wall-clock budget per solve; 0 = none.
  double tol_primal = 1e-9;    ///< inf-norm of dynamics, bound and terminal residuals.
  double tol_dual = 1e-8;      ///< inf-norm of stationarity / (1 + |linear cost|_inf).
  // Gap test: t'lambda <= tol_gap_abs + min(tol_gap |f_qp|, tol_gap_objective
  // |f|), f_qp the objective without its constant (set_objective_constant), f
  // with it. With the primal and dual residuals met, the gap bounds the
  // objective error f - f*: |f - f*| <= 1e-7 |f| + 1e-11, inside the 1e-6
  // relative target for |f*| >= 1e-5 (tbvp-thesis-N150: J* = 1.1e-5; a
  // tracking run on its reference: J ~ 1e-6 against f_qp ~ -1e3).
  double tol_gap = 1e-10;               ///< relative to the QP part of the objective.
  double tol_gap_objective = 1e-7;      ///< relative to the objective with its constant.
  double tol_gap_abs = 1e-11;           ///< absolute part of the complementarity test.
  double fraction_to_boundary = 0.995;  ///< step stays this fraction inside the cone.
  double regularization = 1e-11;        ///< added to the diagonal of each Re_k (singular R).
  double initial_slack = 0.1;           ///< cold start: minimum slack and multiplier value.
  bool presolve_check = true;  ///< interval propagation for infeasibility before iterating.
  // The same propagation gives an outer box of the states reachable from x0
  // under the dynamics and the hard bounds: a state bound side outside it
  // (by 1e-6 (1 + |bound|)) can never be active, and its row is left out of
  // the iteration (its multiplier is 0). The standard problems have 81-100 %
  // of their state rows so (velocity bounds of the first seconds, position
  // bounds far away).
  bool drop_redundant_rows = true;
  // Cold solve: first one Newton step with every bound row left out (the
  // equality-constrained optimum, one factorisation). If that point meets
  // every bound, it is the optimum with all bound multipliers 0 (the KKT
  // conditions hold exactly), and the solve ends there with iterations 0 and
  // Summary::unconstrained_optimum; otherwise the active-set phase below
  // continues from it, and if that does not end the solve either, the
  // interior-point iteration starts as usual (cost: that factorisation,
  // ~1/15 of a cold solve, plus the phase's solves).
  bool unconstrained_check = true;
  // When the equality-constrained optimum violates some bounds, a dual
  // active-set phase (Goldfarb-Idnani on the box rows) continues from it with
  // the same factorisation: it adds the most violated row, moves the
  // multipliers of the active rows to keep them on their bounds (dropping a
  // row whose multiplier would turn negative), and repeats. Each row that
  // enters costs one Newton solve with a unit gradient (no factorisation), so
  // an optimum with few active rows (tbvp-thesis-N150: the rate limits at the
  // two ends) is found exactly at a fraction of an interior-point iteration
  // per row. The phase gives up (and the interior-point iteration runs as
  // usual) when more rows would be active than this limit, when the
  // unconstrained optimum already violates more than half of it, when a row
  // depends on the active ones, or on soft rows. 0 = off. The buffers are
  // sized at setup (a larger limit in set_options() allocates once).
  int active_set_limit = 48;
  // A warm request may also take the check (with its active-set phase)
  // instead of the warm-started iteration: the solver takes the path whose
  // last use cost less work (factorisations and Newton solves, counted, so
  // the choice is deterministic) and tries the other every 16th warm request
  // (every 64th after a check that failed). If the check fails, the
  // warm-started iteration runs from the kept iterate. false: a warm request
  // always takes the warm-started iteration.
  bool warm_check = true;
  // Crossover of the interior-point iteration: once its steps are long
  // (>= 0.9) and its complementarity is within 1e5 of the gap test, the rows
  // it takes as active (multiplier above 10x the slack, and a slack that the
  // last step at least halved) are fixed and the
  // equality-constrained QP with exactly those rows on their bounds is
  // solved (augmented Lagrangian: one factorisation with a penalty of 1e8
  // times the Hessian scale on the active components, up to four solves that
  // move the multipliers). The point is accepted only when the convergence
  // test passes on it (every idle row feasible, every active multiplier >= 0
  // to tolerance); otherwise the iteration continues from where it was. At
  // most two tries per solve, never twice on the same active set, and none
  // on problems with soft rows.
  bool polish = true;
  bool newton_initial_point = true;  ///< cold start from one projected Newton step.
  double projection_floor = 5.0;     ///< least slack / multiplier after that projection.
  /// Also raise them by the scale-aware shift of the projected point
  /// (Mehrotra's, scaled by the violation in box widths; see "Starting
  /// points"): a far waypoint converges within the iteration limit.
  bool scaled_start = true;
  bool center_projection = true;  ///< then raise t l of every hard row to the median.
  double warm_floor = 1e-12;      ///< warm start: least slack / multiplier of the shifted point.
  bool warm_restart = true;       ///< a blocked or failing warm start restarts cold.
  // Warm-start backoff: from the second blocked warm start in a row (each
  // restarted cold), the next 1, 2, 4, ... warm requests, at most
  // warm_backoff_limit, start cold; then a warm start is tried again, and one
  // that is not blocked resets the count. tracking-thesis-N150-P10 blocks on
  // its first ~120 samples (each block costs the projection and one iteration
  // over a cold start): mean warm iterations 7.89 -> 7.49 at limit 2, 7.42 at
  // 4; the figure-eight N10 run, which blocks for 20 samples and then warm
  // starts in 3 iterations, 3.68 -> 3.64 at 2 but 3.72 at 4. 0 = try every
  // warm start.
  int warm_backoff_limit = 2;
  bool warm_projection = true;  ///< a warm start also takes the projected Newton step.
  // Terminal rows: fold them into the Riccati recursion over the shortest tail
  // of stages that controls them (see the header comment), rather than carry
  // their sensitivity over the whole horizon.
  bool fold_terminal = true;
  double fold_condition_limit = 1e8;  ///< largest pivot-ratio^2 of the tail's Schur complement.
  // Iterative refinement of the Newton step: once the primal rows are met and
  // the stationarity is what still fails, the corrector step is refined with
  // its own factorisation (residual of the linearised KKT system, one more
  // solve each) up to this many times. Near the end the barrier terms reach
  // 1e12 and more, and the costates P_k dx_k lose digits in rounding: the
  // dual residual then stalls above tol_dual while the gap keeps falling.
  // 0 = never.
  int newton_refinement = 2;
  double divergence_threshold = 1e10;  ///< |multiplier| or |iterate| deemed divergent.

  /// Empty when valid, otherwise "field: reason".
  [[nodiscard]] std::string validate() const;
  /// Throws quadgnc::InputError naming the field if invalid.
  void check() const;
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

  MpcQpSolver() = default;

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
  [[nodiscard]] const MpcQpSummary& summary() const noexcept { return summary_; }
  [[nodiscard]] const MpcQpDims& dims() const noexcept { return dims_; }
  [[nodiscard]] int horizon() const noexcept { return n_; }
  [[nodiscard]] StateVec state(int k) const { return xs(k); }
  [[nodiscard]] InputVec input(int k) const { return us(k); }
  /// Dynamics multiplier of x_k = A x_{k-1} + ... (costate), k = 1..N.
  [[nodiscard]] StateVec costate(int k) const { return pis(k); }
  /// Multipliers of the lower / upper state bound rows at stage k (>= 0).
  [[nodiscard]] StateVec state_lower_multiplier(int k) const;
  [[nodiscard]] StateVec state_upper_multiplier(int k) const;
  [[nodiscard]] InputVec input_lower_multiplier(int k) const;
  [[nodiscard]] InputVec input_upper_multiplier(int k) const;
  [[nodiscard]] VecT terminal_multiplier() const { return tnu_.head(nt_); }
  /// Objective of the header's convention at the current iterate, plus the
  /// objective constant.
  [[nodiscard]] double objective() const;
  /// Number of decision variables (N nu + N nx) and of finite bound rows plus
  /// terminal rows of the active horizon.
  [[nodiscard]] int num_variables() const noexcept;
  [[nodiscard]] int num_constraints() const;

  // Raw data accessors (for KKT checks in tests).
  [[nodiscard]] const MatXX& A(int k) const { return A_[k]; }
  [[nodiscard]] const MatXU& B(int k) const { return B_[k]; }

 private:
  using XBlock = Eigen::Block<Eigen::VectorXd, NX, 1>;
  using UBlock = Eigen::Block<Eigen::VectorXd, NU, 1>;
  using XCBlock = Eigen::Block<const Eigen::VectorXd, NX, 1>;
  using UCBlock = Eigen::Block<const Eigen::VectorXd, NU, 1>;
  XBlock seg_x(Eigen::VectorXd& v, int k) { return XBlock(v, k * nx_, 0, nx_, 1); }
  UBlock seg_u(Eigen::VectorXd& v, int k) { return UBlock(v, k * nu_, 0, nu_, 1); }
  XCBlock seg_x(const Eigen::VectorXd& v, int k) const { return XCBlock(v, k * nx_, 0, nx_, 1); }
  UCBlock seg_u(const Eigen::VectorXd& v, int k) const { return UCBlock(v, k * nu_, 0, nu_, 1); }
  XCBlock xs(int k) const { return seg_x(x_, k); }
  UCBlock us(int k) const { return seg_u(u_, k); }
  XCBlock pis(int k) const { return seg_x(pi_, k); }

  // One group of box rows (all states or all inputs). Data and results are
  // flat (the layout of the variable); the iteration works on a compact list
  // of the finite bound sides of the active horizon, built at the start of
  // each solve (hard rows first, then soft), so every per-iteration loop is
  // branch-free over rows that exist. Row j: sg (y - b) + s - t = 0 with
  // sg = +1 (lower, b = lb) or -1 (upper, b = ub), t, l >= 0; soft rows add
  // s >= 0 with multiplier e >= 0 and w - l - e = 0 (hard rows keep s = 0).
  struct Boxes {
    Eigen::VectorXd lb, ub, w;        // flat bounds, soft weight (0 = hard)
    Eigen::VectorXd ll, lu;           // flat multipliers (results, warm start)
    Eigen::VectorXd D, g;             // flat diagonal / gradient of the Newton system
    int m = 0, nh = 0;                // active rows, hard rows [0, nh)
    std::vector<int> idx;             // variable index (flat) of each row
    std::vector<unsigned char> drop;  // per variable: bit 0 lower, bit 1 upper side redundant
    Eigen::VectorXd sg, b, cw, wd;    // sign, bound, weight, box width
    Eigen::VectorXd t, l, s, e;       // slacks and multipliers
    Eigen::VectorXd dt, dl, ds, de;   // steps
    Eigen::VectorXd r, rb, a, d;      // residuals rho_a, rho_b; Newton dl = a - sg d dy
    Eigen::VectorXd pt, ps;           // affine products (Mehrotra corrector)
    Eigen::VectorXd kt, kl;           // slacks and multipliers kept across a crossover try
    std::vector<unsigned char> act;   // per row: active in the crossover
    void resize(int n);
    void build(int begin, int end);  // compact rows of flat range [begin, end)
    void scatter_multipliers(int begin, int end);
    // sg (y_i - b) of row j at the flat point y (>= 0: the row is met).
    [[nodiscard]] double slack(const Eigen::VectorXd& y, int j) const {
      return sg(j) * (y(idx[j]) - b(j));
    }
  };

  void check_stage(int k, int last, const char* field) const;
  // y += A_k x, A_k' x, B_k x, B_k' x (over the nonzeros on a sparse stage).
  template <typename X, typename Y>
  void a_mul_add(int k, const X& x, Y& y) const;
  template <typename X, typename Y>
  void a_tmul_add(int k, const X& x, Y& y) const;
  template <typename X, typename Y>
  void b_mul_add(int k, const X& x, Y& y) const;
  template <typename X, typename Y>
  void b_tmul_add(int k, const X& x, Y& y) const;
  // y = Q_k x; y += S_k x (Transposed: S_k' x), over the nonzeros when below
  // half density.
  template <typename X, typename Y>
  void q_mul(int k, const X& x, Y& y) const;
  template <bool Transposed, typename X, typename Y>
  void s_mul_add(int k, const X& x, Y& y) const;
  void validate_data() const;
  // Reachable-box propagation: true if it proves infeasibility; with
  // drop_redundant_rows it also marks the rows that cannot bind (bx_.drop).
  bool presolve_infeasible();
  void initialize(int warm_shift);
  void newton_initial_point();
  struct StartShift {
    double slack = 0.0, multiplier = 0.0;  // least slack / multiplier of every hard row
  };
  [[nodiscard]] StartShift start_shift() const;
  void start_point(int warm_shift);  // initialize, then the projection on a cold start
  // The equality-constrained optimum from the zero point; true (and the rows
  // set to t = slack, l = 0) if it meets every bound. False leaves a point to
  // discard.
  bool unconstrained_optimum();
  // Dual active-set phase from the equality-constrained optimum in dx_, du_
  // (from the zero point x_, u_), with the factorisation of that optimum.
  // True when it found multipliers that make every hard row feasible; they
  // are then in the rows' l (others 0) and the gradient they add in bx_.g,
  // bu_.g. False: no conclusion (the iteration takes over).
  bool active_set_phase();
  // Response of (x, u) (flat, stacked) to a unit increase of the multiplier
  // of hard row r (x rows first, then u rows), with the homogeneous data.
  void row_response(int r, Eigen::Ref<Eigen::VectorXd> v);
  // After the phase: corrects the active rows' multipliers (l, and the
  // gradient in bx_.g, bu_.g) by G_AA dl = -t_A, t_A their slacks at x_ +
  // dx_, u_ + du_; returns max |t_A| (no correction below 1e-3 tol_primal).
  double active_set_correction();
  void size_active_set();  // the buffers of that phase, for options_.active_set_limit
  // Hard row r in the phase's numbering (the state rows, then the input
  // rows): its list, its index there, and whether it bounds a state.
  struct HardRow {
    Boxes& B;
    int j;
    bool is_x;
  };
  HardRow hard_row(int r) {
    const bool is_x = r < bx_.nh;
    return {is_x ? bx_ : bu_, is_x ? r : r - bx_.nh, is_x};
  }
  // The row's component at the point x_ + dx_, u_ + du_.
  [[nodiscard]] double value_after_step(const HardRow& h) const {
    const int i = h.B.idx[h.j];
    return h.is_x ? x_(i) + dx_(i) : u_(i) + du_(i);
  }
  // Crossover (MpcQpConfig::polish): the iterate is kept, then replaced by
  // the solution of the QP with the crossover_row()s on their bounds, with
  // its residuals computed (the caller's convergence test decides). alpha:
  // the length of the step just taken. False (iterate restored) when it
  // could not be formed.
  bool polish(double alpha);
  // A row that the crossover takes as active after a step of length alpha:
  // l > 10 t, and t at most half its value before the step. The ratio alone
  // (l > t) also takes idle rows whose multipliers decay slowly:
  // tracking-thesis-N150 after its seventh step has 28 of them, among them
  // z >= 0 at stage 1, which contradicts the active rate row of stage 0
  // (both fix a_z0). Their slacks have stopped shrinking; an active row's
  // falls by the step length each iteration.
  [[nodiscard]] static bool crossover_row(const Boxes& B, int j, double alpha) {
    return B.l(j) > 10.0 * B.t(j) && 2.0 * B.t(j) <= B.t(j) - alpha * B.dt(j);
  }
  // The iterate (x, u, costates, terminal multiplier; with rows, the hard
  // rows' slacks and multipliers too) kept aside and put back: a warm
  // request's check and a crossover try overwrite it.
  void keep_iterate(bool rows);
  void restore_iterate(bool rows);
  // Hash of the crossover rows (hard rows only), to tell active sets apart.
  std::uint64_t active_signature(double alpha) const;
  void compute_residuals();
  void barrier_terms(bool corrector, double sigma_mu);
  bool factorize(bool boosted);  // boosted: regularisation relative to the diagonal
  bool factorize_robust();
  // The equality-constrained factorisation (no barrier terms) of the cold
  // check, reused while the data it depends on stay the same: an LTI
  // receding-horizon loop factorises it once (as OSQP and TinyMPC keep
  // theirs from setup). kWorking: it is the one in P_, K_, ...; kKept: it
  // was moved aside (the eq_ members) before another factorisation.
  enum class EqFactor { kNone, kWorking, kKept };
  bool equality_factorization();  // false: not positive definite
  void keep_equality_factor();    // on entry of factorize()
  void swap_equality_factor();
  void data_changed() { eq_factor_ = EqFactor::kNone; }
  // What one Newton solve with the current factorisation has to produce.
  struct NewtonSolve {
    // With the terminal rows folded, refine their multiplier only to
    // tol_primal (the unconstrained check; see solve_newton).
    bool terminal_to_tol = false;
    // Form the new costates pip_; the predictor needs only dx, du (its step
    // length and the corrector's second-order term).
    bool costates = true;
    // The dynamics defects are those of the previous solve with this
    // factorisation (the corrector after its predictor): reuse prd_.
    bool same_defects = false;
    // Homogeneous data (no defects, terminal rows met, nu0 = 0) and a
    // gradient that is zero beyond this stage: the backward pass starts
    // there (a unit row of the active-set phase). -1: the whole horizon.
    int from_stage = -1;
  };
  void solve_newton(const NewtonSolve& mode);
  // One step of iterative refinement of the last Newton solve (same
  // factorisation, same barrier terms): residual of the linearised KKT
  // system in ex_, eu_, edyn_, eterm_, then the correction solve; returns the
  // inf-norm of the stationarity part of that residual.
  double refine_newton();
  // du = K dx + k (+ M dnu), dx+ = A dx + B du + c over stages [begin, end),
  // from the dx_begin in place.
  void forward_pass(int begin, int end, bool with_nu);
  bool try_fold(int k, bool boosted);  // fold the terminal rows at stage k
  // G_llt_ <- LLT of the Schur complement G_ + reg I (padded rows 1); returns
  // reg, or -1 when the factorisation fails.
  double factor_schur(bool boosted);
  double recover_bound_steps(bool corrector, double sigma_mu);
  void store_affine_products();
  void clear_affine_products();
  double trial_gap(double alpha) const;
  void take_primal_step(double alpha);  // x, u, costates, terminal multiplier
  void take_step(double alpha);
  double complementarity_sum() const;
  double soft_penalty() const;  // sum of w x violation over the soft state rows
  // objective() from the cost gradient of the last compute_residuals(), which
  // must belong to the current point.
  double objective_from_gradient() const;
  int complementarity_count() const;

  MpcQpDims dims_;
  MpcQpConfig options_;
  MpcQpSummary summary_;
  int nx_ = 0, nu_ = 0, nt_ = 0, n_ = 0;
  bool has_solution_ = false;
  int prev_n_ = 0;
  int blocks_ = 0;          // blocked warm starts in a row (probes included)
  int warm_skip_left_ = 0;  // cold starts still imposed by the backoff
  // warm_check: whether the last solve ended in the check, the path of this
  // one, the work (Newton solves, a factorisation counted kFactorizeWork) of
  // this solve and of the last use of each path (-1: none yet).
  bool check_solved_ = false;
  bool check_ok_ = true;  // the last solve that took the check ended there
  bool path_check_ = false, path_warm_ = false;
  int warm_requests_ = 0;
  double work_ = 0.0, cost_check_ = -1.0, cost_warm_ = -1.0;
  double deadline_us_ = 0.0;  // steady clock of this solve's time limit (0: none)

  // data
  std::vector<MatXX> A_, Q_;
  std::vector<MatXU> B_;
  // Nonzeros of A_k, B_k (stage-major, capacity nx*nx / nx*nu per stage) for
  // the sparse products of the Riccati step when A_k is sparse.
  struct Nz {
    int i, j;
    double v;
  };
  std::vector<Nz> a_nz_, b_nz_;
  std::vector<int> a_cnt_, b_cnt_;
  std::vector<char> sparse_;
  // The same A_k split for its products with a vector: the diagonal as a
  // vector (one vectorised multiply-add; a double integrator's is all ones)
  // and the off-diagonal nonzeros.
  std::vector<StateVec> a_diag_;
  std::vector<Nz> a_off_;
  std::vector<int> a_off_cnt_;
  // Nonzeros of Q_k and S_k (k = 0..N), for the cost gradient of the
  // residuals: the formulation's stage cost weighs a few states (the
  // accelerations of a TBVP), so a dense Q_k x_k is mostly zeros.
  std::vector<Nz> q_nz_, s_nz_;
  std::vector<int> q_cnt_, s_cnt_;
  MatXX PA_, Yt_;
  MatXU PB_, WtB_;
  std::vector<MatUU> R_;
  std::vector<MatUX> S_;
  std::vector<StateVec> c_, q_;
  std::vector<InputVec> r_;
  StateVec x0_;
  // Terminal rows padded with zero rows to nx (fixed-size arithmetic; the
  // padded multipliers stay 0).
  MatXX C_;
  StateVec d_;
  Boxes bx_, bu_;

  // iterates (flat: stage-major)
  Eigen::VectorXd x_, u_, pi_;
  StateVec tnu_;

  // residuals and Newton workspace
  Eigen::VectorXd rdyn_, rx_, ru_;  // dynamics defect, stationarity (x, u)
  StateVec rterm_;
  Eigen::VectorXd dx_, du_, pip_;  // steps and new costates
  Eigen::VectorXd prd_;            // P_{k+1} rdyn_k of the last solve (flat, k = 0..N-1)
  // Iterative refinement: KKT residual of the step, and the step it corrects.
  Eigen::VectorXd ex_, eu_, edyn_, sdx_, sdu_, spip_;
  StateVec eterm_, snup_, znu_;
  StateVec nup_, dnu_;
  std::vector<MatXX> P_;
  std::vector<MatUX> K_;
  std::vector<MatUU> Re_L_;      // Cholesky factors of Re_k (lower triangles)
  Eigen::VectorXd pvec_, kvec_;  // linear Riccati terms (flat)
  Eigen::VectorXd gx_, gu_;      // Newton gradient (flat)
  Eigen::VectorXd hx_, hu_;      // cost gradient H z + q_lin (flat, compute_residuals)
  // Terminal sensitivities stored by the factorisation: d p_k / d nu = W_k
  // (k = 1..N, stored transposed: Wk_[k] = W_k') and d k_k / d nu = M_k =
  // -Re_k^{-1} B_k' W_{k+1}, so the multiplier enters each Newton solve by
  // forward passes only (one backward pass per right-hand side).
  std::vector<MatXX> Wk_;
  std::vector<MatUX> Mk_;
  MatXX G_, Gf_;  // Schur complement (accumulated) and its regularised copy
  Eigen::LLT<MatXX> G_llt_;
  // Fold stage s (0: none): the terminal rows live on stages s..N only, and
  // P_s, p_s hold the folded cost-to-go; fold_dnu0_ = G^{-1} (C dx_N - rterm)
  // of the tail from dx_s = 0.
  int fold_ = 0;
  StateVec fold_dnu0_;
  // The kept equality-constrained factorisation (EqFactor).
  EqFactor eq_factor_ = EqFactor::kNone;
  std::vector<MatXX> eq_P_, eq_Wk_;
  std::vector<MatUX> eq_K_, eq_Mk_;
  std::vector<MatUU> eq_Re_L_;
  MatXX eq_G_, eq_Gf_;
  Eigen::LLT<MatXX> eq_G_llt_;
  int eq_fold_ = 0;
  StateVec nu_rhs_;
  // temporaries
  MatXX AtP_;
  MatUX BtP_, Ge_;
  MatXU GeT_, KT_, RBWT_;  // Ge', K', (Re^{-1} B'W)': the triangular solves by columns
  MatUU Re_;
  StateVec tx_, tx2_;
  InputVec tu_;
  Eigen::VectorXd products_;  // complementarity products (the centring median)
  // Active-set phase: responses of the active rows and of the entering one
  // (columns, on the components that carry rows), the Cholesky factor of
  // G_AA = E_A' K^{-1} E_A, the rows and their multipliers, the current
  // primal point (same components).
  int as_cap_ = 0, as_m_ = 0;  // capacity, rows of the last phase
  Eigen::MatrixXd as_v_, as_l_;
  std::vector<int> as_row_;
  std::vector<int> as_comp_;      // per hard row: index of its component among as_cidx_
  std::vector<int> as_cidx_;      // components that carry rows (stacked (x, u) index)
  int as_nc_ = 0;                 // how many
  int as_ncx_ = 0;                // of which states (they come first)
  Eigen::VectorXd as_sg_, as_b_;  // per hard row: sign and bound
  // Per component: the tightest lower and upper bound of its rows (-inf,
  // +inf: none) and the row that carries each (read only where that bound
  // is finite), so that the scan for the most violated row runs over
  // contiguous vectors.
  Eigen::VectorXd as_lo_, as_hi_;
  std::vector<int> as_lo_row_, as_hi_row_;
  Eigen::VectorXd as_lam_, as_y_, as_w_, as_z_, as_dz_;
  Eigen::VectorXd as_zero_dyn_, as_zero_prd_;  // the homogeneous data of row_response
  // The iterate that a warm request's check overwrites (put back if it fails).
  Eigen::VectorXd keep_x_, keep_u_, keep_pi_;
  StateVec keep_nu_;
  double lin_scale_ = 1.0;
  double objective_constant_ = 0.0;
  double hessian_scale_ = 1.0;  // largest diagonal of Q_k, R_k, at least 1 (per solve)
};

extern template class MpcQpSolver<3, 1>;
extern template class MpcQpSolver<9, 3>;
extern template class MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic>;

using MpcQpSolverX = MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic>;

}  // namespace quadgnc::opt
