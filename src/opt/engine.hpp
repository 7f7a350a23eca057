#pragma once
// The MPC QP solver's implementation (private): one engine per (NX, NU)
// holding the problem data, the iterate and every buffer, sized at setup so
// that solve() allocates nothing. quadgnc/opt/mpc_qp.hpp holds it behind a
// pointer. The member functions are defined by role:
//
//   problem_data.cpp      setup, the set_*() updates, results, the objective
//   box_rows.{hpp,cpp}    the compact list of bound rows (iterate and workspace)
//   presolve.cpp          interval propagation: infeasibility, redundant rows
//   starting_point.cpp    cold and warm starting points
//   warm_start_policy.*   backoff and the check / warm-iteration choice
//   residuals.cpp         KKT residuals and complementarity
//   termination.cpp       the convergence and stopping tests, the status
//   riccati.cpp           factorisation and Newton solve (terminal fold)
//   newton_step.cpp       barrier terms, bound-row steps, step lengths
//   general_rows.cpp      general rows lg <= D x + E u <= ug (a third row group)
//   active_set.cpp        the unconstrained check and its active-set phase
//   crossover.cpp         the crossover (polish) near the end of the iteration
//   interior_point.cpp    solve(): the interior-point loop
//
// docs/solver.md describes the method and the reasons for its parts.
#include <Eigen/Dense>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "box_rows.hpp"
#include "constants.hpp"
#include "dense_kernels.hpp"
#include "quadgnc/opt/mpc_qp.hpp"
#include "warm_start_policy.hpp"

namespace quadgnc::opt::detail {

// One nonzero of a stage matrix (A_k, B_k, Q_k, S_k).
struct Nz {
  int i, j;
  double v;
};

// Stage costs of small fixed size keep their dense products (they vectorise,
// and a few nonzeros save nothing there): no nonzero lists for Q_k, S_k.
template <int NX>
inline constexpr bool kDenseCost = NX != Eigen::Dynamic&& NX <= 4;

template <int NX, int NU>
class MpcQpEngine {
 public:
  using Api = MpcQpSolver<NX, NU>;
  using StateVec = typename Api::StateVec;
  using InputVec = typename Api::InputVec;
  using MatXX = typename Api::MatXX;
  using MatUU = typename Api::MatUU;
  using MatXU = typename Api::MatXU;
  using MatUX = typename Api::MatUX;
  using MatTX = typename Api::MatTX;
  using VecT = typename Api::VecT;

  // ---- problem data and results (problem_data.cpp) -------------------------
  void setup(const MpcQpDims& dims, const MpcQpConfig& options);
  void set_options(const MpcQpConfig& options);
  void set_horizon(int n_active);
  void set_initial_state(const StateVec& x0);
  void set_dynamics(int k, const MatXX& A, const MatXU& B, const StateVec& c);
  void set_dynamics_all(const MatXX& A, const MatXU& B, const StateVec& c);
  void set_cost(int k, const MatXX& Q, const MatUU& R, const MatUX& S, const StateVec& q,
                const InputVec& r);
  void set_cost_all(const MatXX& Q, const MatUU& R, const MatUX& S, const StateVec& q,
                    const InputVec& r);
  void set_linear_cost(int k, const StateVec& q, const InputVec& r);
  void set_state_bounds(int k, const StateVec& lb, const StateVec& ub);
  void set_state_bounds_all(const StateVec& lb, const StateVec& ub);
  void set_input_bounds(int k, const InputVec& lb, const InputVec& ub);
  void set_input_bounds_all(const InputVec& lb, const InputVec& ub);
  void set_soft_state_weights(int k, const StateVec& weight);
  void set_terminal_constraint(const MatTX& C, const VecT& d);
  void set_terminal_target(const VecT& d);
  void set_objective_constant(double c);
  // General rows (general_rows.cpp); weight == nullptr: hard rows.
  void set_general_rows(int k, const Eigen::Ref<const Eigen::MatrixXd>& D,
                        const Eigen::Ref<const Eigen::MatrixXd>& E,
                        const Eigen::Ref<const Eigen::VectorXd>& lg,
                        const Eigen::Ref<const Eigen::VectorXd>& ug,
                        const Eigen::Ref<const Eigen::VectorXd>* weight);
  [[nodiscard]] int general_rows(int k) const;
  [[nodiscard]] Eigen::VectorXd general_multiplier(int k, bool lower) const;

  [[nodiscard]] const MpcQpSummary& summary() const noexcept { return summary_; }
  [[nodiscard]] const MpcQpDims& dims() const noexcept { return dims_; }
  [[nodiscard]] int horizon() const noexcept { return n_; }
  [[nodiscard]] StateVec state(int k) const { return xs(k); }
  [[nodiscard]] InputVec input(int k) const { return us(k); }
  [[nodiscard]] StateVec costate(int k) const { return pis(k); }
  [[nodiscard]] StateVec state_lower_multiplier(int k) const { return seg_x(bx_.ll, k); }
  [[nodiscard]] StateVec state_upper_multiplier(int k) const { return seg_x(bx_.lu, k); }
  [[nodiscard]] InputVec input_lower_multiplier(int k) const { return seg_u(bu_.ll, k); }
  [[nodiscard]] InputVec input_upper_multiplier(int k) const { return seg_u(bu_.lu, k); }
  [[nodiscard]] VecT terminal_multiplier() const { return tnu_.head(nt_); }
  [[nodiscard]] double objective() const;
  [[nodiscard]] int num_variables() const noexcept { return n_ * (nx_ + nu_); }
  [[nodiscard]] int num_constraints() const;
  [[nodiscard]] const MatXX& A(int k) const { return A_[k]; }
  [[nodiscard]] const MatXU& B(int k) const { return B_[k]; }

  // ---- the solve (interior_point.cpp) ----------------------------------------
  const MpcQpSummary& solve(int warm_shift);

 private:
  using XBlock = Eigen::Block<Eigen::VectorXd, NX, 1>;
  using UBlock = Eigen::Block<Eigen::VectorXd, NU, 1>;
  using XCBlock = Eigen::Block<const Eigen::VectorXd, NX, 1>;
  using UCBlock = Eigen::Block<const Eigen::VectorXd, NU, 1>;
  using Clock = std::chrono::steady_clock;
  XBlock seg_x(Eigen::VectorXd& v, int k) { return XBlock(v, k * nx_, 0, nx_, 1); }
  UBlock seg_u(Eigen::VectorXd& v, int k) { return UBlock(v, k * nu_, 0, nu_, 1); }
  XCBlock seg_x(const Eigen::VectorXd& v, int k) const { return XCBlock(v, k * nx_, 0, nx_, 1); }
  UCBlock seg_u(const Eigen::VectorXd& v, int k) const { return UCBlock(v, k * nu_, 0, nu_, 1); }
  XCBlock xs(int k) const { return seg_x(x_, k); }
  UCBlock us(int k) const { return seg_u(u_, k); }
  XCBlock pis(int k) const { return seg_x(pi_, k); }

  // ---- problem data (problem_data.cpp) ---------------------------------------
  void size_data(int N);
  void size_workspace(int N);
  void size_general_rows(int N);
  void check_stage(int k, int last, const char* field) const;
  void size_active_set();       // the buffers of that phase, for options_.active_set_limit
  double soft_penalty() const;  // sum of w x violation over the soft state rows
  // objective() from the cost gradient of the last compute_residuals(), which
  // must belong to the current point.
  double objective_from_gradient() const;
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

  // ---- general rows (general_rows.cpp) -----------------------------------------
  // They are a third Boxes group, bg_, whose flat "variable" is the row value
  // v = D_k x_k + E_k u_k (index k * ngm_ + i): its slacks, multipliers,
  // residuals and steps are those of a box row on v, and only the map
  // between v and (x, u) is theirs: D' and E' carry the row gradient into
  // the stage gradient, D' S D, E' S E, E' S D (S the rows' barrier weights)
  // into the stage Hessian of the Newton system.
  [[nodiscard]] int general_size() const { return (n_ + 1) * ngm_; }
  // gv_ <- the row values at (x, u) (or dgv_ at (dx, du): steps).
  void general_values(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::VectorXd& v) const;
  // After the rows' barrier terms: gx_ += D' g, gu_ += E' g and the stage
  // Hessians HgQ_, HgR_, HgS_ of this Newton system (hg_on_ = true).
  void general_newton_terms();
  // Rows' values within their bounds at x + dx, u + du (the unconstrained
  // check), to tol.
  [[nodiscard]] bool general_within(double tol);
  [[nodiscard]] double general_soft_penalty() const;

  // ---- presolve (presolve.cpp) -----------------------------------------------
  // Reachable-box propagation: true if it proves infeasibility; with
  // drop_redundant_rows it also marks the rows that cannot bind (bx_.drop).
  bool presolve_infeasible();
  // One stage of the propagation: the box of x_{k+1} from that of x_k (lo,
  // hi) into tx_, tx2_.
  void propagate_stage(int k, const StateVec& lo, const StateVec& hi);
  // The propagation, then the starting point (false: proven infeasible).
  bool presolve_and_start();

  // ---- starting points (starting_point.cpp) -----------------------------------
  void initialize(int warm_shift);
  void shift_iterate(int warm_shift);
  void simulate_cold_point();
  void init_rows(Boxes& B, const Eigen::VectorXd& y, bool warm, double floor);
  void newton_initial_point();
  void center_rows();
  struct StartShift {
    double slack = 0.0, multiplier = 0.0;  // least slack / multiplier of every hard row
  };
  [[nodiscard]] StartShift start_shift() const;
  void start_point(int warm_shift);  // initialize, then the projection on a cold start

  // ---- residuals (residuals.cpp) ------------------------------------------------
  void compute_residuals();
  double complementarity_sum() const;
  int complementarity_count() const;
  void compute_scales();  // lin_scale_, hessian_scale_ of this solve

  // ---- termination (termination.cpp) ------------------------------------------
  // What stops the iteration; status_of() turns it into the status.
  enum class Stop {
    kNone,           // take the next step
    kConverged,      // every test met
    kNonFinite,      // iterate or gap not finite
    kUnbounded,      // primal iterate beyond divergence_threshold
    kRoundingFloor,  // gap far below its test, the failing residual stuck
    kInfeasible,     // multipliers diverge while the primal residual stalls
    kIterationLimit,
    kTimeLimit,
    kNoCentringTarget,  // mu underflowed
    kFactorizationFailed,
    kStepCollapsed,
  };
  // The convergence tests at the current point. The objective (one pass over
  // the horizon) is evaluated on first use only.
  struct Tests {
    double gap = 0.0;
    bool ok_p = false, ok_d = false;
    double objective = std::numeric_limits<double>::quiet_NaN();
  };
  Tests measure(int it);
  double abs_objective(Tests& t) const;
  // tol_gap relative to the QP part (the scale of the complementarity
  // products) and tol_gap_objective relative to the objective with its
  // constant (the caller's J), which binds only when the constant cancels
  // most of the QP part.
  double gap_bound(Tests& t) const;
  bool converged(Tests& t) const { return t.ok_p && t.ok_d && t.gap <= gap_bound(t); }
  bool near(Tests& t) const;  // within kNearFactor of every test
  // The tests before a step, in order (Stop::kNone: take the step).
  Stop check_termination(int it, Tests& t);
  // A failure a warm start may leave by restarting cold.
  static bool restartable(Stop s);
  SolveStatus status_of(Stop s, Tests& t) const;
  // A usable status with a non-finite objective (data near overflow can meet
  // the scaled tests) is a numerical failure.
  SolveStatus checked_status(SolveStatus s) const;
  double elapsed_us() const;

  // ---- Riccati factorisation and Newton solve (riccati.cpp) -----------------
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

  // ---- Newton step of the bound rows (newton_step.cpp) ------------------------
  void barrier_terms(bool corrector, double sigma_mu);
  double recover_bound_steps(bool corrector, double sigma_mu);
  void store_affine_products();
  void clear_affine_products();
  double trial_gap(double alpha) const;
  void take_primal_step(double alpha);  // x, u, costates, terminal multiplier
  void take_step(double alpha);

  // ---- unconstrained check and active-set phase (active_set.cpp) -------------
  // The equality-constrained optimum from the zero point; true (and the rows
  // set to t = slack, l = 0) if it meets every bound. False leaves a point to
  // discard.
  bool unconstrained_optimum();
  void load_zero_point();  // x_k = 0 (k >= 1), u = 0 and the data of its Newton step
  // Dual active-set phase from the equality-constrained optimum in dx_, du_
  // (from the zero point x_, u_), with the factorisation of that optimum.
  // True when it found multipliers that make every hard row feasible; they
  // are then in the rows' l (others 0) and the gradient they add in bx_.g,
  // bu_.g. False: no conclusion (the iteration takes over).
  bool active_set_phase();
  // The components that carry hard rows and the point on them; returns the
  // rows violated beyond tol.
  int gather_active_set_rows(double tol);
  void tightest_bounds();               // per component: the tightest bound on each side
  int most_violated(double tol) const;  // -1: none beyond tol
  // The factor of G_AA without active row `block` (the last one takes its
  // place); false when it is no longer positive definite.
  bool drop_active_row(int& m, int block);
  void store_active_multipliers(int m);
  // Response of (x, u) (flat, stacked) to a unit increase of the multiplier
  // of hard row r (x rows first, then u rows), with the homogeneous data.
  void row_response(int r, Eigen::Ref<Eigen::VectorXd> v);
  // After the phase: corrects the active rows' multipliers (l, and the
  // gradient in bx_.g, bu_.g) by G_AA dl = -t_A, t_A their slacks at x_ +
  // dx_, u_ + du_; returns max |t_A| (no correction below 1e-3 tol_primal).
  double active_set_correction();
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
  // Row r of the phase: its component, sign, and slack at the phase's point.
  [[nodiscard]] int as_comp(int r) const { return as_comp_[r]; }
  [[nodiscard]] double as_sign(int r) const { return as_sg_(r); }
  [[nodiscard]] double as_slack(int r) const { return as_sg_(r) * (as_z_(as_comp_[r]) - as_b_(r)); }

  // ---- crossover (crossover.cpp) ---------------------------------------------
  // After a long step near the end: fixes the rows the iterate takes as
  // active and tests the point of that equality-constrained QP.
  void try_crossover(double alpha, Tests& t);
  // The iterate is kept, then replaced by the solution of the QP with the
  // crossover_row()s on their bounds, with its residuals computed (the
  // caller's convergence test decides). alpha: the length of the step just
  // taken. False (iterate restored) when it could not be formed.
  bool polish(double alpha);
  // Tapia's indicators after a step of length alpha: l > 10 t, and t at most
  // half its value before the step. The ratio alone (l > t) also takes idle
  // rows whose multipliers decay slowly (among them rows that contradict an
  // active one); their slacks have stopped shrinking, while an active row's
  // falls by the step length each iteration.
  [[nodiscard]] static bool crossover_row(const Boxes& B, int j, double alpha) {
    return B.l(j) > kCrossoverRatio * B.t(j) &&
           kCrossoverSlackShrink * B.t(j) <= B.t(j) - alpha * B.dt(j);
  }
  // The iterate (x, u, costates, terminal multiplier; with rows, the hard
  // rows' slacks and multipliers too) kept aside and put back: a warm
  // request's check and a crossover try overwrite it.
  void keep_iterate(bool rows);
  void restore_iterate(bool rows);
  // Hash of the crossover rows (hard rows only), to tell active sets apart.
  std::uint64_t active_signature(double alpha) const;

  // ---- the interior-point loop (interior_point.cpp) ----------------------------
  // Status of the point: multipliers scattered, the warm-start policy updated.
  const MpcQpSummary& finish(SolveStatus s);
  const MpcQpSummary& finish_converged();
  const MpcQpSummary& infeasible();  // the presolve proved infeasibility
  bool try_restart();                // a blocked warm start restarts cold, once
  void abandon_check();              // the check failed: its iterate is discarded
  bool leave_check();                // ... and the iteration starts (false: infeasible)
  void reject_crossover();           // the crossover's point failed the test
  const MpcQpSummary& iterate();     // the loop
  // One predictor-corrector step (Mehrotra 1992); alpha its length.
  Stop newton_iteration(Tests& t, double& alpha);
  void refine_step(bool refine);

  MpcQpConfig options_;
  MpcQpSummary summary_;
  int nx_ = 0, nu_ = 0, nt_ = 0, n_ = 0;
  bool has_solution_ = false;
  int prev_n_ = 0;
  WarmStartPolicy policy_;    // same layout as the bookkeeping it replaces
  double deadline_us_ = 0.0;  // steady clock of this solve's time limit (0: none)

  std::vector<MatXX> A_, Q_;
  std::vector<MatXU> B_;
  // Nonzeros of A_k, B_k (stage-major, capacity nx*nx / nx*nu per stage) for
  // the sparse products of the Riccati step when A_k is sparse.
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

  // Members after the data of the original single class, so that every
  // member above keeps its offset (Eigen's reductions over dynamic blocks of
  // fixed-size members split at 16-byte boundaries: the rounding of, e.g.,
  // the LLT of the Schur complement depends on the member's address modulo
  // 16).
  Clock::time_point t0_;         // start of this solve
  int warm_shift_ = -1;          // the start this solve takes (after the policy)
  bool keep_for_check_ = false;  // a warm request's iterate kept aside during the check
  // The state of the interior-point loop.
  struct Loop {
    bool trial = false;      // the point under test comes with its residuals
    bool polishing = false;  // ... and is the crossover's
    int m = 1;               // rows in the iteration (the centring target's divisor)
    // Crossover: the active set of the last iterate and of the last failed try.
    std::uint64_t signature = 0, failed_signature = 0;
    std::array<double, kResidualHistory> rp_hist{}, rd_hist{};
  };
  Loop loop_;

  // General rows (general_rows.cpp), after the members above (see there).
  int ngm_ = 0;                                                // rows per stage at most
  std::vector<int> ng_;                                        // rows per stage k = 0..N
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, NX>> Dg_;  // ngm_ x nx per stage
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, NU>> Eg_;  // ngm_ x nu per stage
  Boxes bg_;                                                   // over the flat row values
  Eigen::VectorXd gv_, dgv_;                                   // row values and their steps
  std::vector<MatXX> hg_q_;                                    // D' S D per stage
  std::vector<MatUU> hg_r_;                                    // E' S E
  std::vector<MatUX> hg_s_;                                    // E' S D
  bool hg_on_ = false;  // the Newton system carries those stage Hessians
  // Last: MpcQpDims grew by ng_max, and kept first it would have moved every
  // member above by 8 bytes (see the note on the member order).
  MpcQpDims dims_;
};

// y += M x (or M' x) over the stage's nonzeros when it is sparse.
template <int NX, int NU>
template <typename X, typename Y>
void MpcQpEngine<NX, NU>::a_mul_add(int k, const X& x, Y& y) const {
  const bool sp = sparse_[k] != 0;
  if (sp) y += a_diag_[k].cwiseProduct(x);
  stage_mul_add<false>(sp, a_off_.data() + static_cast<std::size_t>(k) * nx_ * nx_, a_off_cnt_[k],
                       A_[k], x, y);
}
template <int NX, int NU>
template <typename X, typename Y>
void MpcQpEngine<NX, NU>::a_tmul_add(int k, const X& x, Y& y) const {
  const bool sp = sparse_[k] != 0;
  if (sp) y += a_diag_[k].cwiseProduct(x);
  stage_mul_add<true>(sp, a_off_.data() + static_cast<std::size_t>(k) * nx_ * nx_, a_off_cnt_[k],
                      A_[k], x, y);
}
template <int NX, int NU>
template <typename X, typename Y>
void MpcQpEngine<NX, NU>::b_mul_add(int k, const X& x, Y& y) const {
  stage_mul_add<false>(sparse_[k] != 0, b_nz_.data() + static_cast<std::size_t>(k) * nx_ * nu_,
                       b_cnt_[k], B_[k], x, y);
}
template <int NX, int NU>
template <typename X, typename Y>
void MpcQpEngine<NX, NU>::b_tmul_add(int k, const X& x, Y& y) const {
  stage_mul_add<true>(sparse_[k] != 0, b_nz_.data() + static_cast<std::size_t>(k) * nx_ * nu_,
                      b_cnt_[k], B_[k], x, y);
}

template <int NX, int NU>
template <typename X, typename Y>
[[gnu::always_inline]] inline void MpcQpEngine<NX, NU>::q_mul(int k, const X& x, Y& y) const {
  if (kDenseCost<NX> || 2 * q_cnt_[k] > nx_ * nx_) {
    y.noalias() = Q_[k].lazyProduct(x);
  } else {
    y.setZero();
    nz_mul_add(q_nz_.data() + static_cast<std::size_t>(k) * nx_ * nx_, q_cnt_[k], x, y);
  }
}
template <int NX, int NU>
template <bool Transposed, typename X, typename Y>
[[gnu::always_inline]] inline void MpcQpEngine<NX, NU>::s_mul_add(int k, const X& x, Y& y) const {
  if constexpr (kDenseCost<NX>) {
    if constexpr (Transposed) {
      y.noalias() += S_[k].transpose().lazyProduct(x);
    } else {
      y.noalias() += S_[k].lazyProduct(x);
    }
  } else {
    stage_mul_add<Transposed>(2 * s_cnt_[k] <= nu_ * nx_,
                              s_nz_.data() + static_cast<std::size_t>(k) * nu_ * nx_, s_cnt_[k],
                              S_[k], x, y);
  }
}

// Explicit instantiation of an engine member for the three sizes the library
// ships (each role file instantiates the members it defines).
#define QUADGNC_OPT_FOR_EACH_SIZE(M) \
  M(3, 1)                            \
  M(9, 3)                            \
  M(Eigen::Dynamic, Eigen::Dynamic)

}  // namespace quadgnc::opt::detail
