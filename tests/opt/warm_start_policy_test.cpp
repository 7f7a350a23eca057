// Unit tests of the warm-start policy (src/opt/warm_start_policy.hpp): the
// backoff after blocked warm starts and the choice between the check and the
// warm-started iteration, independent of any problem.
#include "warm_start_policy.hpp"

#include <gtest/gtest.h>

#include "constants.hpp"

namespace {
using quadgnc::opt::detail::kFactorizeWork;
using quadgnc::opt::detail::kFailedCheckProbe;
using quadgnc::opt::detail::kPathProbe;
using quadgnc::opt::detail::WarmStartPolicy;

// One warm solve that took the iteration and ended blocked or not.
void warm_solve(WarmStartPolicy& p, bool blocked, int limit = 2) {
  p.begin_solve();
  (void)p.choose_check(false, true, false);
  p.end_solve(true, blocked, limit);
}

TEST(WarmStartPolicy, BackoffDoublesFromTheSecondBlockAndIsCapped) {
  WarmStartPolicy p;
  p.reset();
  warm_solve(p, true);  // first block: no cold start imposed
  EXPECT_EQ(p.blocked_in_a_row(), 1);
  EXPECT_FALSE(p.skip_warm_start());
  warm_solve(p, true);  // second: one cold start
  EXPECT_EQ(p.cold_starts_left(), 1);
  EXPECT_TRUE(p.skip_warm_start());
  EXPECT_FALSE(p.skip_warm_start());
  warm_solve(p, true);  // third: two
  EXPECT_EQ(p.cold_starts_left(), 2);
  warm_solve(p, true);  // fourth: four, capped at the limit 2
  EXPECT_EQ(p.cold_starts_left(), 2);
  warm_solve(p, true, 3);  // fifth at limit 3: eight, capped at 3
  EXPECT_EQ(p.cold_starts_left(), 3);
}

TEST(WarmStartPolicy, AnUnblockedWarmStartResetsTheCount) {
  WarmStartPolicy p;
  p.reset();
  warm_solve(p, true);
  warm_solve(p, true);
  ASSERT_EQ(p.blocked_in_a_row(), 2);
  warm_solve(p, false);
  EXPECT_EQ(p.blocked_in_a_row(), 0);
  // A cold solve (not warm started) leaves the count as it is.
  warm_solve(p, true);
  p.begin_solve();
  (void)p.choose_check(true, true, true);
  p.end_solve(false, false, 2);
  EXPECT_EQ(p.blocked_in_a_row(), 1);
}

TEST(WarmStartPolicy, LimitZeroNeverSkips) {
  WarmStartPolicy p;
  p.reset();
  for (int i = 0; i < 5; ++i) warm_solve(p, true, 0);
  EXPECT_EQ(p.cold_starts_left(), 0);
  EXPECT_FALSE(p.skip_warm_start());
}

TEST(WarmStartPolicy, ColdSolvesTakeTheCheckWhenItIsOn) {
  WarmStartPolicy p;
  p.reset();
  EXPECT_TRUE(p.choose_check(true, true, true));
  EXPECT_TRUE(p.choose_check(true, true, false));
  EXPECT_FALSE(p.choose_check(true, false, true));
  // A warm request without warm_check never takes it.
  EXPECT_FALSE(p.choose_check(false, true, false));
}

// Records one solve of the given path with the given work.
void solve_path(WarmStartPolicy& p, bool cold, bool check_solved, double work) {
  p.begin_solve();
  (void)p.choose_check(cold, true, true);
  p.add_work(work);
  if (check_solved) p.check_solved();
  p.end_solve(!cold, false, 2);
}

TEST(WarmStartPolicy, AWarmRequestTakesTheCheaperPathAndProbesTheOther) {
  WarmStartPolicy p;
  p.reset();
  // Before any use of the check, a warm request takes the iteration.
  EXPECT_FALSE(p.choose_check(false, true, true));
  p.reset();
  // A cold solve ended in the check (work 10); no warm path used yet: the
  // check is taken because it solved the problem.
  solve_path(p, true, true, 10.0);
  p.begin_solve();
  EXPECT_TRUE(p.choose_check(false, true, true));  // request 1
  p.add_work(10.0);
  p.check_solved();
  p.end_solve(true, false, 2);
  // The iteration is tried every kPathProbe-th request: requests 2..15 take
  // the check, request 16 the iteration.
  int iteration_probes = 0;
  for (int r = 2; r <= kPathProbe; ++r) {
    p.begin_solve();
    const bool check = p.choose_check(false, true, true);
    if (!check) ++iteration_probes;
    EXPECT_EQ(check, r != kPathProbe) << "request " << r;
    p.add_work(check ? 10.0 : 30.0);  // the iteration costs more here
    if (check) p.check_solved();
    p.end_solve(true, false, 2);
  }
  EXPECT_EQ(iteration_probes, 1);
  // The iteration's last use cost more: the check stays the path.
  p.begin_solve();
  EXPECT_TRUE(p.choose_check(false, true, true));
  p.end_solve(true, false, 2);
}

TEST(WarmStartPolicy, AFailedCheckIsProbedLessOften) {
  WarmStartPolicy p;
  p.reset();
  // The warm iteration is cheap; the check was used once and failed.
  solve_path(p, true, false, 5.0 * kFactorizeWork);
  int check_probes = 0, requests = 0;
  for (int r = 1; r <= kFailedCheckProbe; ++r) {
    p.begin_solve();
    const bool check = p.choose_check(false, true, true);
    ++requests;
    if (check) ++check_probes;
    p.add_work(check ? 100.0 : 1.0);  // a failed check costs its work and the iteration
    p.end_solve(true, false, 2);
  }
  // Cheaper iteration, failed check: only the kFailedCheckProbe-th request
  // probes it (not every kPathProbe-th).
  EXPECT_EQ(requests, kFailedCheckProbe);
  EXPECT_EQ(check_probes, 1);
}

TEST(WarmStartPolicy, WorkIsCountedPerSolve) {
  WarmStartPolicy p;
  p.reset();
  p.begin_solve();
  p.add_work(kFactorizeWork);
  p.add_work(1.0);
  EXPECT_DOUBLE_EQ(p.work(), kFactorizeWork + 1.0);
  p.begin_solve();
  EXPECT_DOUBLE_EQ(p.work(), 0.0);
}

}  // namespace
