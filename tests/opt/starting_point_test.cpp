// Tests of the starting points: every cold start reaches the same optimum;
// warm starts (shifted, restarted when blocked, backed off, or replaced by the
// check) give the cold solution.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "quadgnc/error.hpp"
#include "quadgnc/opt/mpc_qp.hpp"
#include "support/allocation_counter.hpp"
#include "support/mpc_reference.hpp"

namespace {
// Mpc, load, dense, expect_kkt, the solver types and kInf:
using namespace quadgnc::test_support;

TEST(MpcQp, EveryColdStartReachesTheSameOptimum) {
  // The projected and centred Newton start (default), the projection without
  // centring, and the plain start (u = 0, x simulated) are three independent
  // paths to one strictly convex optimum.
  for (unsigned seed = 1; seed <= 6; ++seed) {
    Mpc p = random_mpc(15, 4, 2, seed % 2 == 0 ? 2 : 0, 313u * seed, true, seed % 3 == 0);
    MpcQpConfig opt;
    opt.presolve_check = false;
    MpcQpSolverX a, b, c;
    load(p, a, opt);
    opt.center_projection = false;
    load(p, c, opt);
    opt.newton_initial_point = false;
    load(p, b, opt);
    for (MpcQpSolverX* s : {&a, &b, &c}) {
      const auto& sum = s->solve();
      ASSERT_EQ(sum.status, SolveStatus::kSolved) << "seed " << seed << ": " << sum.BriefReport();
    }
    const double f_plain = b.summary().objective;
    for (const MpcQpSolverX* other : {&b, &c}) {
      EXPECT_NEAR(a.summary().objective, other->summary().objective,
                  1e-7 * (1.0 + std::abs(f_plain)));
      for (int k = 0; k < p.N; ++k)
        EXPECT_LE((VectorXd(a.input(k)) - VectorXd(other->input(k))).lpNorm<Eigen::Infinity>(),
                  1e-5)
            << "seed " << seed << " stage " << k;
    }
    expect_kkt(p, a, 1e-7);
  }
}

class WarmStart : public ::testing::TestWithParam<bool> {};

TEST_P(WarmStart, GivesTheColdSolution) {
  // Parameter: the warm start's projected Newton step on or off.
  Mpc p = random_mpc(20, 4, 2, 2, 77, true);
  MpcQpSolverX s;
  MpcQpConfig opt;
  opt.presolve_check = false;
  opt.warm_projection = GetParam();
  load(p, s, opt);
  ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
  std::vector<VectorXd> u_cold;
  for (int k = 0; k < p.N; ++k) u_cold.push_back(s.input(k));
  const double f_cold = s.summary().objective;
  // Re-solve warm (shift 0) and after a small change of x0 compare with cold.
  const auto& w = s.solve(0);
  ASSERT_EQ(w.status, SolveStatus::kSolved);
  EXPECT_TRUE(w.warm_started);
  EXPECT_NEAR(w.objective, f_cold, 1e-8 * (1 + std::abs(f_cold)));
  for (int k = 0; k < p.N; ++k)
    EXPECT_LE((VectorXd(s.input(k)) - u_cold[k]).lpNorm<Eigen::Infinity>(), 1e-6);
  VectorXd x0 = p.x0 * 0.9;
  s.set_initial_state(x0);
  ASSERT_EQ(s.solve(1).status, SolveStatus::kSolved);
  const double f_warm = s.summary().objective;
  std::vector<VectorXd> u_warm;
  for (int k = 0; k < p.N; ++k) u_warm.push_back(s.input(k));
  ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
  EXPECT_NEAR(s.summary().objective, f_warm, 1e-8 * (1 + std::abs(f_warm)));
  for (int k = 0; k < p.N; ++k)
    EXPECT_LE((VectorXd(s.input(k)) - u_warm[k]).lpNorm<Eigen::Infinity>(), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(MpcQp, WarmStart, ::testing::Bool());

TEST(MpcQp, WarmCheckTakesBothPathsAndAlwaysTheColdAnswer) {
  // warm_check: a warm request takes the check or the warm-started
  // iteration, whichever cost less work at its last use, and the other one
  // every 16th request. Over 40 re-solves with a moving x0 both paths must
  // be taken, and every answer is the cold optimum.
  Mpc p = random_mpc(20, 4, 2, 2, 5101u, true, false);
  MpcQpConfig opt;
  opt.presolve_check = false;
  MpcQpSolverX s, cold;
  load(p, s, opt);
  load(p, cold, opt);
  ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
  int by_check = 0, by_iteration = 0;
  for (int i = 1; i <= 40; ++i) {
    const VectorXd x0 = p.x0 * (1.0 + 0.01 * std::sin(0.7 * i));
    s.set_initial_state(x0);
    cold.set_initial_state(x0);
    const auto& w = s.solve(0);
    ASSERT_EQ(w.status, SolveStatus::kSolved) << "solve " << i << ": " << w.BriefReport();
    const auto& c = cold.solve();
    ASSERT_EQ(c.status, SolveStatus::kSolved);
    EXPECT_NEAR(w.objective, c.objective, 1e-7 * (1.0 + std::abs(c.objective))) << "solve " << i;
    expect_kkt(p_with_x0(p, x0), s, 1e-7);
    if (w.warm_started) {
      ++by_iteration;
    } else if (w.active_set_rows > 0 || w.unconstrained_optimum) {
      ++by_check;
    }
  }
  EXPECT_GE(by_check, 2);
  EXPECT_GE(by_iteration, 2);
}

TEST(MpcQp, AFailedWarmCheckStillWarmStarts) {
  // After a solve that the active-set phase ended, a warm request takes the
  // check again; with the limit lowered below that active set the check
  // fails, and the warm-started iteration runs from the kept iterate (not a
  // cold start) to the same optimum, allocating nothing.
  const Mpc p = random_mpc(20, 4, 2, 2, 5101u, true, false);
  MpcQpConfig opt;
  opt.presolve_check = false;
  MpcQpSolverX s;
  load(p, s, opt);
  const double f = s.solve().objective;
  ASSERT_GE(s.summary().active_set_rows, 2);
  opt.active_set_limit = 1;
  s.set_options(opt);
  std::size_t allocations = 0;
  {
    quadgnc::test::AllocationScope scope;
    s.solve(0);
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  const auto& w = s.summary();
  ASSERT_EQ(w.status, SolveStatus::kSolved) << w.BriefReport();
  EXPECT_TRUE(w.warm_started);
  EXPECT_EQ(w.active_set_rows, 0);
  EXPECT_NEAR(w.objective, f, 1e-7 * (1.0 + std::abs(f)));
  expect_kkt(p, s, 1e-7);
}

TEST(MpcQp, BlockedWarmStartRestartsAndSolves) {
  // A warm start from a solution shifted onto a very different problem (x0
  // moved far, every slack of the old point near zero) must still end at the
  // cold optimum, with or without the restart rule.
  Mpc p = random_mpc(20, 4, 2, 0, 4242, true);
  MpcQpConfig opt;
  opt.presolve_check = false;
  int solved = 0;
  for (bool restart : {true, false}) {
    opt.warm_restart = restart;
    MpcQpSolverX s;
    load(p, s, opt);
    ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
    s.set_initial_state(-p.x0);
    const auto& w = s.solve(1);
    ASSERT_TRUE(w.status == SolveStatus::kSolved || w.status == SolveStatus::kPrimalInfeasible)
        << w.BriefReport();
    if (w.status != SolveStatus::kSolved) continue;
    ++solved;
    const double f_warm = w.objective;
    ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
    EXPECT_NEAR(s.summary().objective, f_warm, 1e-7 * (1.0 + std::abs(f_warm)))
        << "restart " << restart;
  }
  EXPECT_EQ(solved, 2);
}

TEST(MpcQp, RepeatedlyBlockedWarmStartsBackOffToColdStarts) {
  // x0 flips sign before a re-solve, so that the previous solution sits far
  // from the next optimum and its warm start is blocked (restarted cold).
  // From the second block in a row the backoff starts the next 1, then 2
  // (warm_backoff_limit) warm requests cold. A warm start that is not blocked
  // (the same x0 again) resets the count. Every answer equals a cold solve of
  // the same problem, and limit 0 tries every warm start.
  Mpc p = random_mpc(20, 4, 2, 0, 4242, true);
  MpcQpConfig opt;
  opt.presolve_check = false;
  opt.drop_redundant_rows = false;
  // Floors at which this problem's flips block every time (at the default
  // 1e-12 the flip back to -x0 warm starts well).
  opt.warm_floor = 1e-6;
  opt.projection_floor = 1.0;
  opt.warm_check = false;  // every warm request takes the warm-started iteration
  for (int limit : {2, 0}) {
    opt.warm_backoff_limit = limit;
    MpcQpSolverX s, cold;
    load(p, s, opt);
    load(p, cold, opt);
    ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
    std::string pattern;                        // R restarted, S skipped (cold by backoff), W warm
    const std::string signs = "-+-+-+-+--+-+";  // x0 = sign p.x0 per solve
    for (std::size_t i = 0; i < signs.size(); ++i) {
      const VectorXd x0 = (signs[i] == '-' ? -1.0 : 1.0) * p.x0;
      s.set_initial_state(x0);
      cold.set_initial_state(x0);
      const auto& w = s.solve(0);
      ASSERT_EQ(w.status, SolveStatus::kSolved) << "limit " << limit << " solve " << i;
      const auto& c = cold.solve();
      ASSERT_EQ(c.status, SolveStatus::kSolved);
      EXPECT_NEAR(w.objective, c.objective, 1e-7 * (1.0 + std::abs(c.objective)));
      EXPECT_FALSE(w.warm_skipped && (w.warm_started || w.warm_restarted));
      pattern += w.warm_skipped ? 'S' : (w.warm_restarted ? 'R' : 'W');
    }
    EXPECT_EQ(pattern, limit == 2 ? "RRSRSSRSSWRRS" : "RRRRRRRRRWRRR");
  }
}

}  // namespace
