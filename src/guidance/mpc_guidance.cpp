#include "quadgnc/guidance/mpc_guidance.hpp"

#include <algorithm>
#include <cmath>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {
namespace {

constexpr double kTimeEps = 1e-9;

// A plan is flown when the solver solved it to its tolerances, or stopped
// at a limit with every residual within 1e3 times them (kSolvedInaccurate:
// bounds and dynamics met to 1e-6, the objective within 1e3 times the gap
// test): far closer to the optimum than any fallback, and flagged as such
// (GuidanceStatus::kPlannedInaccurate).
bool usable(const opt::MpcQpSummary& s) { return s.IsSolutionUsable(); }

bool infeasible(const opt::MpcQpSummary& s) {
  return s.status == opt::SolveStatus::kPrimalInfeasible;
}

}  // namespace

MpcGuidance::MpcGuidance(const MpcGuidanceConfig& config)
    : config_(config), f_(config.formulation) {
  config_.solver.validate();
  if (config_.mode == MpcGuidanceConfig::Mode::kTbvp) {
    if (!(config_.arrival_time_s > config_.departure_time_s)) {
      throw InputError("target.arrival_time_s", "must be later than target.departure_time_s");
    }
    if (config_.max_horizon < 1 || config_.max_horizon > 5000) {
      throw InputError("guidance.max_horizon", "must be in [1, 5000]");
    }
    const int n0 = static_cast<int>(
        std::lround((config_.arrival_time_s - config_.departure_time_s) / f_.Ts_s));
    if (n0 < 1) throw InputError("target.arrival_time_s", "leaves no sample to fly");
    if (n0 > config_.max_horizon) {
      throw InputError(
          "guidance.max_horizon",
          "is shorter than the departure-to-arrival horizon (" + std::to_string(n0) + " samples)");
    }
    f_.terminal = true;
    f_.p_target_m = config_.target_m;
    f_.horizon = config_.max_horizon;
    arrival_s_ = config_.arrival_time_s;
  } else {
    if (!config_.reference) throw InputError("reference.type", "tracking needs a reference");
    f_.terminal = false;
  }
  f_.pref_m.assign(static_cast<std::size_t>(f_.horizon) + 1, Eigen::Vector3d::Zero());
  f_.vref_mps.assign(static_cast<std::size_t>(f_.horizon) + 1, Eigen::Vector3d::Zero());
  f_.aref_mps2.assign(static_cast<std::size_t>(f_.horizon), Eigen::Vector3d::Zero());
  f_.validate();
  solver_.setup(f_, config_.solver);
  plan_a_.assign(static_cast<std::size_t>(f_.horizon), Eigen::Vector3d::Zero());
  plan_a_.clear();
}

std::string_view MpcGuidance::method() const noexcept {
  return config_.mode == MpcGuidanceConfig::Mode::kTbvp ? "tbvp" : "tracking";
}

bool MpcGuidance::solve_once(int horizon, bool warm, GuidanceStep& step) {
  f_.horizon = horizon;
  const opt::MpcQpSummary& s = solver_.solve(f_, warm && have_solution_);
  step.solved = true;
  step.horizon = horizon;
  step.iterations += s.iterations;
  step.solve_time_us += s.solve_time_us;
  step.solver_status = s.status;
  if (infeasible(s)) step.infeasible = true;
  have_solution_ = usable(s);
  if (!have_solution_ && !infeasible(s) && config_.retry_gamma_a > f_.gamma_a) {
    // The pair cost is singular; from an asymmetric state the interior point
    // can stall on the 1e-6 tie-break. Retry once, cold, with a stronger
    // tie-break: a slightly different optimum, never an unsolved one.
    const double gamma_a = f_.gamma_a;
    f_.gamma_a = config_.retry_gamma_a;
    const opt::MpcQpSummary& r = solver_.solve(f_, false);
    f_.gamma_a = gamma_a;
    step.iterations += r.iterations;
    step.solve_time_us += r.solve_time_us;
    step.solver_status = r.status;
    step.retried = true;
    if (infeasible(r)) step.infeasible = true;
    have_solution_ = usable(r);
  }
  return have_solution_;
}

void MpcGuidance::keep_plan() {
  solver_.accelerations(plan_a_);
  plan_index_ = 0;
}

bool MpcGuidance::solve_tbvp(const GuidanceInput& in, GuidanceStep& step) {
  const int n = static_cast<int>(std::lround((arrival_s_ - in.t_s) / f_.Ts_s));
  if (n < 1) return false;
  if (solve_once(n, config_.warm_start, step)) {
    step.status = GuidanceStatus::kPlanned;
    return true;
  }
  if (!step.infeasible) return false;  // solver trouble, not infeasibility: fall back
  // Fig. 6.6: grow the horizon until feasible or the documented limit.
  for (int grown = n + config_.horizon_growth; grown <= config_.max_horizon;
       grown += config_.horizon_growth) {
    if (config_.update_budget_us > 0.0 && step.solve_time_us > config_.update_budget_us) break;
    if (solve_once(grown, false, step)) {
      arrival_s_ = in.t_s + grown * f_.Ts_s;
      step.status = GuidanceStatus::kHorizonGrown;
      return true;
    }
  }
  return false;
}

bool MpcGuidance::solve_tracking(const GuidanceInput& in, GuidanceStep& step) {
  const int n = config_.formulation.horizon;
  for (int k = 0; k <= n; ++k) {
    const model::ReferenceSample r = config_.reference->evaluate(in.t_s + k * f_.Ts_s);
    if (k >= 1) {
      f_.pref_m[static_cast<std::size_t>(k)] = r.p_local;
      f_.vref_mps[static_cast<std::size_t>(k)] = r.v_local;
    }
    if (k < n) {
      f_.aref_mps2[static_cast<std::size_t>(k)] =
          config_.use_reference_acceleration ? r.a_local : Eigen::Vector3d::Zero();
    }
  }
  f_.t0_s = in.t_s;
  if (!solve_once(n, config_.warm_start, step)) return false;
  step.status = GuidanceStatus::kPlanned;
  return true;
}

void MpcGuidance::fall_back(const GuidanceInput& in, GuidanceStep& step) {
  step.status = GuidanceStatus::kFallback;
  if (plan_index_ + 1 < static_cast<int>(plan_a_.size())) {
    ++plan_index_;  // the previous plan, shifted by one sample
    a_k_ = plan_a_[static_cast<std::size_t>(plan_index_)];
    step.fallback_action = "shifted_plan";
    return;
  }
  // Brake to hover within the guidance's own envelope.
  const Eigen::Vector3d wanted = -config_.brake_gain_per_s * in.v_local;
  Eigen::Vector3d a = in.a_prev_local +
                      (wanted - in.a_prev_local).cwiseMax(-f_.da_max_mps2).cwiseMin(f_.da_max_mps2);
  a = a.cwiseMax(f_.a_min_mps2).cwiseMin(f_.a_max_mps2);
  a_k_ = a;
  step.fallback_action = "brake_to_hover";
  plan_a_.clear();
  plan_index_ = 0;
  braking_ = true;
}

GuidanceStep MpcGuidance::update(const GuidanceInput& in) {
  GuidanceStep step;
  if (!hold_set_) {
    hold_m_ = in.p_local;
    hold_set_ = true;
  }
  t_k_ = in.t_s;
  p_k_ = in.p_local;
  v_k_ = in.v_local;
  f_.p0_m = in.p_local;
  f_.v0_mps = in.v_local;
  f_.a_prev_mps2 = in.a_prev_local;

  const bool tbvp = config_.mode == MpcGuidanceConfig::Mode::kTbvp;
  if (tbvp && in.t_s + kTimeEps < config_.departure_time_s) {
    holding_ = true;  // hover at the start until departure
    a_k_.setZero();
    step.status = GuidanceStatus::kHolding;
    return step;
  }
  if (tbvp && in.t_s + 0.5 * f_.Ts_s >= arrival_s_) {
    // Arrived: hold the target, unless the plan to it was lost (braking in
    // fallback): then hold where the vehicle is rather than fly there
    // unconstrained.
    if (!holding_) hold_m_ = braking_ ? in.p_local : config_.target_m;
    holding_ = true;
    a_k_.setZero();
    step.status = GuidanceStatus::kHolding;
    return step;
  }
  holding_ = false;
  const int remaining = static_cast<int>(std::lround((arrival_s_ - in.t_s) / f_.Ts_s));
  if (tbvp && remaining <= config_.freeze_horizon &&
      plan_index_ + 1 < static_cast<int>(plan_a_.size())) {
    // Terminal phase: fly the last plan to its end (Bellman: its tail stays
    // optimal); the position loop absorbs the small deviations that would
    // make a re-planned terminal equality infeasible under the rate bound.
    ++plan_index_;
    a_k_ = plan_a_[static_cast<std::size_t>(plan_index_)];
    step.status = GuidanceStatus::kFollowing;
    step.a_cmd_local = a_k_;
    return step;
  }
  const bool ok = tbvp ? solve_tbvp(in, step) : solve_tracking(in, step);
  if (ok) {
    braking_ = false;
    keep_plan();
    a_k_ = plan_a_.front();
    if (step.status == GuidanceStatus::kPlanned &&
        solver_.summary().status == opt::SolveStatus::kSolvedInaccurate) {
      step.status = GuidanceStatus::kPlannedInaccurate;
    }
  } else {
    step.fallback_reason = step.infeasible ? std::string_view("infeasible")
                           : step.solved   ? std::string_view(opt::ToString(step.solver_status))
                                           : std::string_view("no_stage_left");
    fall_back(in, step);
  }
  step.a_cmd_local = a_k_;
  return step;
}

model::ReferenceSample MpcGuidance::reference_at(double t_s) const noexcept {
  model::ReferenceSample out;
  out.yaw_rad = config_.yaw_rad;
  if (holding_) {
    out.p_local = hold_m_;
    return out;
  }
  const double tau = std::max(0.0, t_s - t_k_);
  out.p_local = p_k_ + v_k_ * tau + 0.5 * a_k_ * tau * tau;
  out.v_local = v_k_ + a_k_ * tau;
  out.a_local = a_k_;
  return out;
}

}  // namespace quadgnc::guidance
