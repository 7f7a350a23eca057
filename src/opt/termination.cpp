// Termination of the MPC QP solver (as OSQP's check_termination): the
// convergence tests at the current point and the tests that stop the
// iteration, in one order, and the one mapping from what stopped it to the
// reported status.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "engine.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
double MpcQpEngine<NX, NU>::elapsed_us() const {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0_).count();
}

template <int NX, int NU>
typename MpcQpEngine<NX, NU>::Tests MpcQpEngine<NX, NU>::measure(int it) {
  Tests t;
  t.gap = complementarity_sum();
  summary_.gap = t.gap;
  summary_.iterations = it;
  t.ok_p = summary_.primal_residual <= options_.tol_primal;
  t.ok_d = summary_.dual_residual <= options_.tol_dual;
  return t;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::abs_objective(Tests& t) const {
  if (std::isnan(t.objective)) t.objective = objective_from_gradient();
  return std::abs(t.objective);
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::gap_bound(Tests& t) const {
  // The gap bounds the objective error (MpcQpConfig::tol_gap and
  // tol_gap_objective); both bounds are enforced.
  const double f = abs_objective(t);
  const double f_qp = std::abs(t.objective - objective_constant_);
  return options_.tol_gap_abs + std::min(options_.tol_gap * f_qp, options_.tol_gap_objective * f);
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::near(Tests& t) const {
  return summary_.primal_residual <= kNearFactor * options_.tol_primal &&
         summary_.dual_residual <= kNearFactor * options_.tol_dual &&
         t.gap <= kNearFactor * gap_bound(t);
}

template <int NX, int NU>
typename MpcQpEngine<NX, NU>::Stop MpcQpEngine<NX, NU>::check_termination(int it, Tests& t) {
  // Divergence: an unbounded primal iterate (dual infeasible).
  const double zmax = std::max(x_.head((n_ + 1) * nx_).template lpNorm<Eigen::Infinity>(),
                               u_.head(n_ * nu_).template lpNorm<Eigen::Infinity>());
  if (!std::isfinite(zmax) || !std::isfinite(t.gap)) return Stop::kNonFinite;
  if (zmax > options_.divergence_threshold) return Stop::kUnbounded;
  double ymax = pi_.segment(nx_, n_ * nx_).template lpNorm<Eigen::Infinity>();
  if (nt_ > 0) ymax = std::max(ymax, tnu_.template lpNorm<Eigen::Infinity>());
  if (bx_.m > 0) ymax = std::max(ymax, bx_.l.head(bx_.m).template lpNorm<Eigen::Infinity>());
  if (bu_.m > 0) ymax = std::max(ymax, bu_.l.head(bu_.m).template lpNorm<Eigen::Infinity>());
  if (bg_.m > 0) ymax = std::max(ymax, bg_.l.head(bg_.m).template lpNorm<Eigen::Infinity>());
  auto& rp_hist = loop_.rp_hist;
  auto& rd_hist = loop_.rd_hist;
  rp_hist[it % kResidualHistory] = summary_.primal_residual;
  rd_hist[it % kResidualHistory] = summary_.dual_residual;
  // The rounding floor: complementarity far below its test while the failing
  // residual no longer moves. Nothing is left to gain (at very tight
  // tolerances the gap would otherwise be driven to underflow and NaN).
  if (it >= kFloorMinIterations && t.gap <= kFloorGapShare * gap_bound(t)) {
    const int past = (it - kFloorLookBack) % kResidualHistory;
    const bool moving = (!t.ok_p && summary_.primal_residual < kProgressRatio * rp_hist[past]) ||
                        (!t.ok_d && summary_.dual_residual < kProgressRatio * rd_hist[past]);
    if (!moving) return Stop::kRoundingFloor;
  }
  // Primal infeasibility: multipliers that grow without bound, or large
  // ones while the primal residual stalls and the gap is closed.
  if (!t.ok_p) {
    const bool diverging = ymax > options_.divergence_threshold * lin_scale_;
    const bool stalled = it >= kStallMinIterations &&
                         summary_.primal_residual >
                             kProgressRatio * rp_hist[(it - kStallLookBack) % kResidualHistory] &&
                         ymax > kStallMultiplier * lin_scale_ &&
                         t.gap < kStallGap * (1.0 + abs_objective(t));
    if (diverging || stalled) return Stop::kInfeasible;
  }
  if (it >= options_.max_iterations) return Stop::kIterationLimit;
  if (options_.time_limit_us > 0.0 && elapsed_us() > options_.time_limit_us)
    return Stop::kTimeLimit;
  return Stop::kNone;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::restartable(Stop s) {
  switch (s) {
    case Stop::kNonFinite:
    case Stop::kUnbounded:
    case Stop::kInfeasible:
    case Stop::kFactorizationFailed:
    case Stop::kStepCollapsed:
      return true;
    default:
      return false;
  }
}

template <int NX, int NU>
SolveStatus MpcQpEngine<NX, NU>::status_of(Stop s, Tests& t) const {
  switch (s) {
    case Stop::kConverged:
      return SolveStatus::kSolved;
    case Stop::kNonFinite:
      return SolveStatus::kNumericalFailure;
    case Stop::kUnbounded:
      return SolveStatus::kDualInfeasible;
    case Stop::kInfeasible:
      return SolveStatus::kPrimalInfeasible;
    case Stop::kIterationLimit:
      return near(t) ? SolveStatus::kSolvedInaccurate : SolveStatus::kIterationLimit;
    case Stop::kTimeLimit:
      return near(t) ? SolveStatus::kSolvedInaccurate : SolveStatus::kTimeLimit;
    case Stop::kStepCollapsed: {
      // Blocked short of feasibility: the residual that the Newton step
      // would reduce in proportion to its length stays where it was while
      // the length goes to zero. Rows that contradict each other (two
      // general rows on one value with disjoint intervals) end so: the
      // presolve's interval propagation does not see them.
      const int it = summary_.iterations;
      const double rp = summary_.primal_residual;
      if (it >= kBlockedLookBack && rp > kBlockedResidual * options_.tol_primal &&
          loop_.rp_hist[(it - kBlockedLookBack) % kResidualHistory] <=
              rp * (1.0 + kBlockedProgress))
        return SolveStatus::kPrimalInfeasible;
      break;
    }
    case Stop::kNone:
    case Stop::kRoundingFloor:
    case Stop::kNoCentringTarget:
    case Stop::kFactorizationFailed:
      break;
  }
  return near(t) ? SolveStatus::kSolvedInaccurate : SolveStatus::kNumericalFailure;
}

template <int NX, int NU>
SolveStatus MpcQpEngine<NX, NU>::checked_status(SolveStatus s) const {
  if ((s == SolveStatus::kSolved || s == SolveStatus::kSolvedInaccurate) &&
      !std::isfinite(summary_.objective))
    return SolveStatus::kNumericalFailure;
  return s;
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                     \
  template double MpcQpEngine<NX, NU>::elapsed_us() const;                                  \
  template MpcQpEngine<NX, NU>::Tests MpcQpEngine<NX, NU>::measure(int it);                 \
  template double MpcQpEngine<NX, NU>::abs_objective(MpcQpEngine<NX, NU>::Tests& t) const;  \
  template double MpcQpEngine<NX, NU>::gap_bound(MpcQpEngine<NX, NU>::Tests& t) const;      \
  template bool MpcQpEngine<NX, NU>::near(MpcQpEngine<NX, NU>::Tests& t) const;             \
  template MpcQpEngine<NX, NU>::Stop MpcQpEngine<NX, NU>::check_termination(                \
      int it, MpcQpEngine<NX, NU>::Tests& t);                                               \
  template bool MpcQpEngine<NX, NU>::restartable(MpcQpEngine<NX, NU>::Stop s);              \
  template SolveStatus MpcQpEngine<NX, NU>::status_of(MpcQpEngine<NX, NU>::Stop s,          \
                                                      MpcQpEngine<NX, NU>::Tests& t) const; \
  template SolveStatus MpcQpEngine<NX, NU>::checked_status(SolveStatus s) const;
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
