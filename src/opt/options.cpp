// Options and summary of the MPC QP solver: status names, validation and the
// one-line report.
#include <cmath>
#include <sstream>
#include <string>

#include "quadgnc/error.hpp"
#include "quadgnc/opt/mpc_qp.hpp"

namespace quadgnc::opt {

const char* ToString(SolveStatus status) noexcept {
  switch (status) {
    case SolveStatus::kNotRun:
      return "not_run";
    case SolveStatus::kSolved:
      return "solved";
    case SolveStatus::kSolvedInaccurate:
      return "solved_inaccurate";
    case SolveStatus::kIterationLimit:
      return "iteration_limit";
    case SolveStatus::kTimeLimit:
      return "time_limit";
    case SolveStatus::kPrimalInfeasible:
      return "primal_infeasible";
    case SolveStatus::kDualInfeasible:
      return "dual_infeasible";
    case SolveStatus::kNumericalFailure:
      return "numerical_failure";
  }
  return "unknown";
}

std::string MpcQpConfig::invalid_reason() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (max_iterations < 1) return "max_iterations: must be >= 1";
  if (!std::isfinite(time_limit_us) || time_limit_us < 0.0)
    return "time_limit_us: must be finite and >= 0 (0 = no limit)";
  if (!positive(tol_primal)) return "tol_primal: must be positive and finite";
  if (!positive(tol_dual)) return "tol_dual: must be positive and finite";
  if (!positive(tol_gap)) return "tol_gap: must be positive and finite";
  if (!positive(tol_gap_abs)) return "tol_gap_abs: must be positive and finite";
  if (!positive(tol_gap_objective)) return "tol_gap_objective: must be positive and finite";
  if (!(fraction_to_boundary > 0.0 && fraction_to_boundary < 1.0))
    return "fraction_to_boundary: must be in (0, 1)";
  if (!std::isfinite(regularization) || regularization < 0.0)
    return "regularization: must be finite and >= 0";
  if (!positive(initial_slack)) return "initial_slack: must be positive and finite";
  if (!positive(projection_floor)) return "projection_floor: must be positive and finite";
  if (!positive(warm_floor)) return "warm_floor: must be positive and finite";
  if (warm_backoff_limit < 0) return "warm_backoff_limit: must be >= 0";
  if (!positive(divergence_threshold)) return "divergence_threshold: must be positive and finite";
  if (!std::isfinite(fold_condition_limit) || fold_condition_limit < 1.0)
    return "fold_condition_limit: must be finite and >= 1";
  if (newton_refinement < 0 || newton_refinement > 10)
    return "newton_refinement: must be in [0, 10]";
  if (active_set_limit < 0 || active_set_limit > 1000)
    return "active_set_limit: must be in [0, 1000]";
  return {};
}

void MpcQpConfig::validate() const {
  const std::string reason = invalid_reason();
  if (!reason.empty()) {
    const auto colon = reason.find(':');
    throw InputError("MpcQpConfig." + reason.substr(0, colon), reason.substr(colon + 2));
  }
}

std::string MpcQpSummary::BriefReport() const {
  std::ostringstream os;
  os << "status " << ToString(status) << ", iterations " << iterations << ", objective "
     << objective << ", primal residual " << primal_residual << ", dual residual " << dual_residual
     << ", gap " << gap << ", time " << solve_time_us << " us"
     << (warm_started ? " (warm)" : " (cold)");
  if (active_set_rows > 0) os << ", active-set phase: " << active_set_rows << " rows";
  if (polished) os << ", crossover";
  if (reused_factorization) os << ", reused factorisation";
  return os.str();
}

}  // namespace quadgnc::opt
