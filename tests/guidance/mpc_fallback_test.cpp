// Solver trouble in the loop (MpcGuidance): each failure is forced (iteration
// limit, time budget, infeasible target) and checked against what the header
// promises: no output of an unsolved problem is flown, the guidance flies the
// previous plan shifted by one sample (bit-identical to that plan's a_1) or
// brakes to hover (the documented formula, recomputed here), the step says
// why, and the guidance plans again once the problem is feasible.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "quadgnc/guidance/mpc_guidance.hpp"

namespace {
using Eigen::Vector3d;
using quadgnc::guidance::GuidanceInput;
using quadgnc::guidance::GuidanceStatus;
using quadgnc::guidance::MpcGuidance;
using quadgnc::guidance::MpcGuidanceConfig;
using quadgnc::guidance::MpcPreset;

/// TBVP from rest at the origin to (2, 1, 1.5) in 4 s, tilt preset (moderate
/// bounds, separable), no horizon growth beyond the nominal horizon unless asked.
MpcGuidanceConfig tbvp_config(int max_horizon = 40) {
  MpcGuidanceConfig c;
  c.mode = MpcGuidanceConfig::Mode::kTbvp;
  c.formulation = quadgnc::guidance::make_formulation(MpcPreset::kTilt, 40);
  c.formulation.a_min_mps2 = Vector3d(-3, -3, -3);
  c.formulation.a_max_mps2 = Vector3d(3, 3, 3);
  c.formulation.da_max_mps2 = Vector3d::Constant(0.5);
  c.target_m = Vector3d(2, 1, 1.5);
  c.departure_time_s = 0.0;
  c.arrival_time_s = 4.0;
  c.max_horizon = max_horizon;
  c.horizon_growth = 10;
  c.freeze_horizon = 0;
  c.update_budget_us = 0.0;
  c.solver.max_iterations = 100;
  return c;
}

/// The brake-to-hover command of mpc_guidance.hpp, computed independently.
Vector3d brake(const MpcGuidanceConfig& c, const GuidanceInput& in) {
  const auto& f = c.formulation;
  Vector3d a = in.a_prev_local;
  for (int i = 0; i < 3; ++i) {
    const double wanted = -c.brake_gain_per_s * in.v_local[i];
    a[i] += std::clamp(wanted - in.a_prev_local[i], -f.da_max_mps2[i], f.da_max_mps2[i]);
    a[i] = std::clamp(a[i], f.a_min_mps2[i], f.a_max_mps2[i]);
  }
  return a;
}

GuidanceInput at_rest(double t, const Vector3d& p = Vector3d(0, 0, 0.5)) {
  GuidanceInput in;
  in.t_s = t;
  in.p_local = p;
  return in;
}

}  // namespace

TEST(MpcFallback, IterationLimitNeverFliesTheUnsolvedIterateAndBrakes) {
  MpcGuidanceConfig c = tbvp_config();
  c.solver.max_iterations = 1;
  // This smooth move has no active bound, so the unconstrained check would
  // solve it before the first iteration; the test is about the iteration.
  c.solver.unconstrained_check = false;
  MpcGuidance g(c);
  GuidanceInput in = at_rest(0.0);
  in.v_local = Vector3d(0.4, -0.2, 0.1);
  in.a_prev_local = Vector3d(0.1, 0.0, -0.1);
  const auto step = g.update(in);
  EXPECT_EQ(step.status, GuidanceStatus::kFallback);
  EXPECT_TRUE(step.solved);
  EXPECT_FALSE(step.infeasible);
  EXPECT_LE(step.iterations, 2);
  EXPECT_EQ(step.fallback_reason, "iteration_limit");
  EXPECT_EQ(step.fallback_action, "brake_to_hover");
  EXPECT_EQ(step.a_cmd_local, brake(c, in));
  // The reference flown is the zero-order hold of the brake command.
  const auto ref = g.reference_at(0.05);
  EXPECT_EQ(ref.a_local, brake(c, in));
}

TEST(MpcFallback, TimeBudgetIsHonouredAndFallsBack) {
  MpcGuidanceConfig c = tbvp_config();
  c.solver.time_limit_us = 1e-3;         // no interior-point iteration fits
  c.solver.unconstrained_check = false;  // as above: the test is about the iteration
  MpcGuidance g(c);
  const GuidanceInput in = at_rest(0.0);
  const auto step = g.update(in);
  EXPECT_EQ(step.status, GuidanceStatus::kFallback);
  EXPECT_EQ(step.fallback_reason, "time_limit");
  EXPECT_EQ(step.fallback_action, "brake_to_hover");
  EXPECT_EQ(step.a_cmd_local, brake(c, in));
  EXPECT_LE(step.iterations, 2);  // at most one iteration per solve before the check
}

TEST(MpcFallback, InfeasibleFliesThePreviousPlanShiftedThenRecovers) {
  const MpcGuidanceConfig c = tbvp_config();
  MpcGuidance g(c);
  // Sample 0: feasible, a plan is made.
  const auto s0 = g.update(at_rest(0.0));
  ASSERT_EQ(s0.status, GuidanceStatus::kPlanned);
  EXPECT_EQ(s0.fallback_reason, "");
  std::vector<Vector3d> plan;
  g.solver().accelerations(plan);
  ASSERT_GE(plan.size(), 3u);
  // Sample 1: thrown far off at 8 m/s away from the target: no plan within
  // 3.9 s and the bounds reaches the target in hover, and the horizon may not grow.
  GuidanceInput off = at_rest(0.1, Vector3d(0, 0, 1));
  off.v_local = Vector3d(-8, 0, 0);
  off.a_prev_local = plan[0];
  const auto s1 = g.update(off);
  EXPECT_EQ(s1.status, GuidanceStatus::kFallback);
  EXPECT_TRUE(s1.infeasible);
  EXPECT_EQ(s1.fallback_reason, "infeasible");
  EXPECT_EQ(s1.fallback_action, "shifted_plan");
  EXPECT_EQ(s1.a_cmd_local, plan[1]);  // bit-identical: the old plan, not a solver iterate
  // Sample 2: still off: the plan shifts once more.
  off.t_s = 0.2;
  off.a_prev_local = plan[1];
  const auto s2 = g.update(off);
  EXPECT_EQ(s2.status, GuidanceStatus::kFallback);
  EXPECT_EQ(s2.a_cmd_local, plan[2]);
  // Sample 3: back near the start at rest: feasible again, a new plan.
  GuidanceInput back = at_rest(0.3);
  back.a_prev_local = plan[2];
  const auto s3 = g.update(back);
  EXPECT_EQ(s3.status, GuidanceStatus::kPlanned);
  EXPECT_EQ(s3.fallback_reason, "");
  std::vector<Vector3d> replanned;
  g.solver().accelerations(replanned);
  EXPECT_EQ(s3.a_cmd_local, replanned[0]);
}

TEST(MpcFallback, ImpossibleTargetGrowsTheHorizonWithinItsLimitThenBrakes) {
  // 50 m in 1 s at 3 m/s^2: infeasible at every horizon up to max_horizon = 30.
  MpcGuidanceConfig c = tbvp_config(30);
  c.target_m = Vector3d(50, 0, 1);
  c.arrival_time_s = 1.0;
  MpcGuidance g(c);
  GuidanceInput in = at_rest(0.0);
  in.v_local = Vector3d(0.3, 0, 0);
  const auto step = g.update(in);
  EXPECT_EQ(step.status, GuidanceStatus::kFallback);
  EXPECT_TRUE(step.infeasible);
  EXPECT_LE(step.horizon, 30);
  EXPECT_EQ(step.fallback_reason, "infeasible");
  EXPECT_EQ(step.fallback_action, "brake_to_hover");
  EXPECT_EQ(step.a_cmd_local, brake(c, in));
}

TEST(MpcFallback, ImpossibleInTimeIsSolvedByGrowingTheHorizon) {
  // The same hop made feasible by a larger max_horizon: fig. 6.6 growth.
  MpcGuidanceConfig c = tbvp_config(400);
  c.target_m = Vector3d(8, 0, 1);
  c.arrival_time_s = 1.0;
  MpcGuidance g(c);
  const auto step = g.update(at_rest(0.0));
  EXPECT_EQ(step.status, GuidanceStatus::kHorizonGrown);
  EXPECT_GT(g.arrival_time_s(), 1.0);
  EXPECT_EQ(step.fallback_reason, "");
}

TEST(MpcFallback, InaccurateButUsablePlanIsFlownAndFlagged) {
  // A 100 m step, thesis tracking preset: the iteration runs (many active
  // rate rows). Find the iteration limit at which the solve stops just short
  // of its tolerances (kSolvedInaccurate: every residual within 1e3 of them).
  const Vector3d start(0, 0, 2), target(100, 0, 2);
  MpcGuidanceConfig c;
  c.mode = MpcGuidanceConfig::Mode::kTracking;
  c.formulation = quadgnc::guidance::make_formulation(MpcPreset::kThesisTracking, 150);
  c.reference = quadgnc::guidance::ReferenceTrajectory::step(start, 0.0, target);
  c.warm_start = false;
  c.solver.polish = false;  // the iteration ends by its own tests, one decade at a time
  quadgnc::guidance::MpcFormulation f = c.formulation;
  f.p0_m = start;
  for (int k = 1; k <= f.horizon; ++k) f.pref_m[static_cast<std::size_t>(k)] = target;
  quadgnc::guidance::MpcGuidanceSolver s;
  s.setup(f, c.solver);
  const auto& full = s.solve(f);
  ASSERT_EQ(full.status, quadgnc::opt::SolveStatus::kSolved);
  const int needed = full.iterations;
  const double objective = full.objective;
  int limit = 0;
  for (int m = needed - 1; m >= 1 && limit == 0; --m) {
    quadgnc::opt::MpcQpConfig o = c.solver;
    o.max_iterations = m;
    s.setup(f, o);
    if (s.solve(f).status == quadgnc::opt::SolveStatus::kSolvedInaccurate) limit = m;
  }
  ASSERT_GT(limit, 0) << "no iteration limit below " << needed << " gives solved_inaccurate";
  EXPECT_NEAR(s.objective(), objective, 1e-3 * (1.0 + std::abs(objective)));

  c.solver.max_iterations = limit;
  MpcGuidance g(c);
  GuidanceInput in;
  in.t_s = 0.0;
  in.p_local = start;
  const auto step = g.update(in);
  EXPECT_EQ(step.status, GuidanceStatus::kPlannedInaccurate);
  EXPECT_EQ(step.solver_status, quadgnc::opt::SolveStatus::kSolvedInaccurate);
  EXPECT_TRUE(step.fallback_reason.empty());
  EXPECT_EQ(step.a_cmd_local, g.solver().acceleration(0));  // the plan's first move, not a brake
  EXPECT_GT(step.a_cmd_local.x(), 0.0);                     // toward the reference
  EXPECT_STREQ(quadgnc::guidance::to_string(step.status), "planned_inaccurate");
}
