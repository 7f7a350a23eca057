#include "quadgnc/guidance/polynomial_guidance.hpp"

#include <chrono>
#include <cmath>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {

const char* to_string(GuidanceStatus s) noexcept {
  switch (s) {
    case GuidanceStatus::kHolding:
      return "holding";
    case GuidanceStatus::kPlanned:
      return "planned";
    case GuidanceStatus::kPlannedInaccurate:
      return "planned_inaccurate";
    case GuidanceStatus::kFollowing:
      return "following";
    case GuidanceStatus::kHorizonGrown:
      return "horizon_grown";
    case GuidanceStatus::kFallback:
      return "fallback";
  }
  return "unknown";
}

PolynomialGuidance::PolynomialGuidance(const PolynomialGuidanceConfig& config) : config_(config) {
  if (config_.arrival_time_s) {
    const double tf = *config_.arrival_time_s - config_.departure_time_s;
    if (!(tf > 0.0)) {
      throw InputError("target.arrival_time_s", "must be later than target.departure_time_s");
    }
    config_.options.t_min_s = tf;
    config_.options.t_max_s = tf;
  }
}

const PolynomialPlan& PolynomialGuidance::make_plan(const GuidanceInput& in) {
  PolynomialProblem problem;
  problem.position_m = in.p_local;
  problem.velocity_mps = in.v_local;
  problem.acceleration_mps2 = in.a_prev_local;
  problem.target_position_m = config_.target_m;
  plan_ = plan_polynomial(problem, config_.options);
  plan_start_s_ = in.t_s;
  return *plan_;
}

GuidanceStep PolynomialGuidance::update(const GuidanceInput& in) {
  GuidanceStep step;
  if (!holding_initialised_) {
    hold_m_ = in.p_local;
    holding_initialised_ = true;
  }
  if (!plan_ && in.t_s + 1e-9 >= config_.departure_time_s) {
    const auto t0 = std::chrono::steady_clock::now();
    make_plan(in);
    const auto t1 = std::chrono::steady_clock::now();
    step.solve_time_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
    step.solved = true;
    step.status = GuidanceStatus::kPlanned;
    step.solver_status = opt::SolveStatus::kSolved;
  } else if (plan_) {
    step.status = in.t_s - plan_start_s_ < plan_->duration_s() ? GuidanceStatus::kFollowing
                                                               : GuidanceStatus::kHolding;
  }
  step.a_cmd_local = reference_at(in.t_s).a_local;
  return step;
}

model::ReferenceSample PolynomialGuidance::reference_at(double t_s) const noexcept {
  model::ReferenceSample out;
  if (plan_) {
    out = plan_->sample(t_s - plan_start_s_);
  } else {
    out.p_local = hold_m_;
  }
  out.yaw_rad = config_.yaw_rad;
  return out;
}

}  // namespace quadgnc::guidance
