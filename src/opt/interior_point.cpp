// The solve of the MPC QP solver (as HPIPM's ocp_qp_ipm): the choice of start,
// the cold check, the presolve and starting point, then the primal-dual
// interior-point iteration (Mehrotra 1992 predictor-corrector, one step
// length for primal and dual variables) until the termination tests decide.
#include <algorithm>
#include <chrono>
#include <cmath>
#ifdef QUADGNC_OPT_TRACE
#include <cstdio>
#endif

#include "engine.hpp"
#include "quadgnc/error.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
const MpcQpSummary& MpcQpEngine<NX, NU>::solve(int warm_shift) {
  t0_ = Clock::now();
  summary_ = MpcQpSummary{};
  if (nx_ == 0) throw InputError("MpcQpSolver", "setup() has not been called");
  policy_.begin_solve();
  deadline_us_ = options_.time_limit_us > 0.0 ? steady_us() + options_.time_limit_us : 0.0;
  loop_.trial = loop_.polishing = false;
  loop_.signature = loop_.failed_signature = 0;

  // 1. The warm-start backoff may impose a cold start.
  if (warm_shift >= 0 && has_solution_ && policy_.skip_warm_start()) {
    warm_shift = -1;
    summary_.warm_skipped = true;
  }
  // 2. The scales of the dual test and of the terminal penalty.
  compute_scales();
  // 3. The check: a cold solve first tries the equality-constrained optimum
  // and the active-set phase (with every row in: a point that meets every
  // bound needs no presolve); a warm request may take it too (the policy).
  // On a warm request the iterate is kept aside and put back if the check
  // fails, so that the warm start still runs.
  std::fill(bx_.drop.begin(), bx_.drop.end(), 0);
  const bool cold = !(warm_shift >= 0 && has_solution_);
  const bool check = policy_.choose_check(cold, options_.unconstrained_check, options_.warm_check);
  keep_for_check_ = check && !cold;
  if (keep_for_check_) keep_iterate(false);
  if (check) {
    loop_.trial = unconstrained_optimum();
    if (!loop_.trial) abandon_check();
    if (!keep_for_check_) warm_shift = -1;
  }
  warm_shift_ = warm_shift;
  // 4. The presolve and the starting point, unless the check's point is
  // under test (the loop's first test decides on it).
  if (!loop_.trial && !presolve_and_start()) return infeasible();
  // 5. The iteration.
  return iterate();
}

template <int NX, int NU>
const MpcQpSummary& MpcQpEngine<NX, NU>::iterate() {
  loop_.m = std::max(1, complementarity_count());
  for (int it = 0;;) {
    if (!loop_.trial) compute_residuals();  // a trial point comes with its residuals
    Tests t = measure(it);
    if (converged(t)) return finish_converged();
    if (loop_.polishing) {  // the iteration goes on from the kept iterate
      reject_crossover();
      continue;
    }
    if (loop_.trial) {  // the check failed: the iteration starts
      if (!leave_check()) return infeasible();
      it = 0;
      continue;
    }
    Stop stop = check_termination(it, t);
    double alpha = 0.0;
    if (stop == Stop::kNone) stop = newton_iteration(t, alpha);
    if (stop != Stop::kNone) {
      // Only a cold iteration reports a failure: a warm start restarts cold.
      if (restartable(stop) && try_restart()) {
        ++it;
        continue;
      }
      return finish(status_of(stop, t));
    }
    if (alpha < kBlockedStep) {
      try_restart();
    } else {
      try_crossover(alpha, t);
    }
    ++it;
  }
}

template <int NX, int NU>
typename MpcQpEngine<NX, NU>::Stop MpcQpEngine<NX, NU>::newton_iteration(Tests& t, double& alpha) {
  // Predictor (affine scaling) step.
  const double mu = t.gap / loop_.m;
  if (!(mu > 0.0)) return Stop::kNoCentringTarget;  // underflowed
  barrier_terms(false, 0.0);
  if (!factorize_robust()) return Stop::kFactorizationFailed;
  solve_newton({.costates = false});
  const double a_aff = std::min(1.0, recover_bound_steps(false, 0.0));
  const double mu_aff = trial_gap(a_aff) / loop_.m;
  const double ratio = mu > 0.0 ? mu_aff / mu : 0.0;
  // Mehrotra's centring heuristic: sigma = (mu_aff / mu)^3.
  const double sigma = std::clamp(ratio * ratio * ratio, 0.0, 1.0);
  // Corrector (Mehrotra) step with the same factorisation, refined while
  // the stationarity is the test that fails (MpcQpConfig::newton_refinement).
  const bool refine = t.ok_p && !t.ok_d;
  const double tau = options_.fraction_to_boundary;
  store_affine_products();
  barrier_terms(true, sigma * mu);
  solve_newton({.same_defects = true});
  refine_step(refine);
  alpha = std::min(1.0, tau * recover_bound_steps(true, sigma * mu));
  // Safeguard: when the second-order (Mehrotra) term makes the step increase
  // the complementarity or stall, fall back to a pure centring step.
  if (trial_gap(alpha) > t.gap * (1.0 - kSafeguardDecrease * alpha) ||
      alpha < kSafeguardAffineShare * a_aff) {
    clear_affine_products();
    const double sigma_c = std::max(sigma, kSafeguardSigma);
    barrier_terms(true, sigma_c * mu);
    solve_newton({.same_defects = true});
    refine_step(refine);
    alpha = std::min(1.0, tau * recover_bound_steps(true, sigma_c * mu));
  }
  if (!(alpha > kCollapsedStep)) return Stop::kStepCollapsed;
#ifdef QUADGNC_OPT_TRACE
  std::fprintf(stderr, "it %d rp %.3e rd %.3e gap %.3e a_aff %.3e sigma %.3e alpha %.3e\n",
               summary_.iterations, summary_.primal_residual, summary_.dual_residual, t.gap, a_aff,
               sigma, alpha);
#endif
  take_step(alpha);
  return Stop::kNone;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::refine_step(bool refine) {
  if (!refine) return;
  for (int r = 0; r < options_.newton_refinement; ++r)
    if (refine_newton() <= kNewtonRefineTol * options_.tol_dual * lin_scale_) break;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::try_restart() {
  // A warm start that is blocked (the shifted point sits on the boundary far
  // from the new solution: a short step, a collapsed step, a failed
  // factorisation, or multipliers the divergence tests would take for
  // infeasibility) restarts once from the cold point rather than creeping
  // along the boundary or failing.
  const bool can_restart =
      summary_.warm_started && options_.warm_restart && !summary_.warm_restarted;
  if (!can_restart) return false;
  start_point(-1);
  summary_.warm_started = true;
  summary_.warm_restarted = true;
  return true;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::abandon_check() {
  summary_.active_set_rows = 0;
  if (keep_for_check_) restore_iterate(false);
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::leave_check() {
  loop_.trial = false;
  abandon_check();
  if (!presolve_and_start()) return false;
  loop_.m = std::max(1, complementarity_count());
  return true;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::reject_crossover() {
#ifdef QUADGNC_OPT_TRACE
  std::fprintf(stderr, "polished point rejected: rp %.3e rd %.3e\n", summary_.primal_residual,
               summary_.dual_residual);
#endif
  loop_.polishing = loop_.trial = false;
  loop_.failed_signature = loop_.signature;
  restore_iterate(true);
}

template <int NX, int NU>
const MpcQpSummary& MpcQpEngine<NX, NU>::finish_converged() {
  const bool from_check = loop_.trial && !loop_.polishing;
  summary_.unconstrained_optimum = from_check && summary_.active_set_rows == 0;
  summary_.polished = loop_.polishing;
  if (from_check) policy_.check_solved();
  return finish(SolveStatus::kSolved);
}

template <int NX, int NU>
const MpcQpSummary& MpcQpEngine<NX, NU>::finish(SolveStatus s) {
  // The residuals (and so hx_, hu_) belong to this point on every exit.
  summary_.objective = objective_from_gradient();
  summary_.status = checked_status(s);
  summary_.terminal_fold_stage = fold_;
  summary_.solve_time_us = elapsed_us();
  bx_.scatter_multipliers(0, (n_ + 1) * nx_);
  bu_.scatter_multipliers(0, n_ * nu_);
  if (ngm_ > 0) bg_.scatter_multipliers(0, general_size());
  const SolveStatus st = summary_.status;
  has_solution_ = summary_.IsSolutionUsable() || st == SolveStatus::kIterationLimit ||
                  st == SolveStatus::kTimeLimit;
  prev_n_ = n_;
  policy_.end_solve(summary_.warm_started, summary_.warm_restarted, options_.warm_backoff_limit);
  return summary_;
}

template <int NX, int NU>
const MpcQpSummary& MpcQpEngine<NX, NU>::infeasible() {
  seg_x(x_, 0) = x0_;
  has_solution_ = false;
  summary_.primal_residual = summary_.dual_residual = summary_.gap = -1.0;
  summary_.status = SolveStatus::kPrimalInfeasible;
  summary_.solve_time_us = elapsed_us();
  return summary_;
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                     \
  template const MpcQpSummary& MpcQpEngine<NX, NU>::solve(int warm_shift);  \
  template const MpcQpSummary& MpcQpEngine<NX, NU>::iterate();              \
  template MpcQpEngine<NX, NU>::Stop MpcQpEngine<NX, NU>::newton_iteration( \
      MpcQpEngine<NX, NU>::Tests& t, double& alpha);                        \
  template void MpcQpEngine<NX, NU>::refine_step(bool refine);              \
  template bool MpcQpEngine<NX, NU>::try_restart();                         \
  template void MpcQpEngine<NX, NU>::abandon_check();                       \
  template bool MpcQpEngine<NX, NU>::leave_check();                         \
  template void MpcQpEngine<NX, NU>::reject_crossover();                    \
  template const MpcQpSummary& MpcQpEngine<NX, NU>::finish_converged();     \
  template const MpcQpSummary& MpcQpEngine<NX, NU>::finish(SolveStatus s);  \
  template const MpcQpSummary& MpcQpEngine<NX, NU>::infeasible();
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
