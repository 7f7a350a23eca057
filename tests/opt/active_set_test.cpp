// Tests of the cold check (the equality-constrained optimum), its dual
// active-set phase and the reuse of its factorisation.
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

// Solves p with the unconstrained check on and off (off: the interior-point
// iteration from the cold point, an independent path); both must solve.
void solve_check_on_off(const Mpc& p, MpcQpSolverX& on, MpcQpSolverX& off) {
  MpcQpConfig opt;
  load(p, on, opt);
  opt.unconstrained_check = false;
  load(p, off, opt);
  const auto& a = on.solve();
  const auto& b = off.solve();
  ASSERT_EQ(a.status, SolveStatus::kSolved) << a.BriefReport();
  ASSERT_EQ(b.status, SolveStatus::kSolved) << b.BriefReport();
}

TEST(MpcQp, IdleBoundsAreSolvedByTheUnconstrainedCheck) {
  // Every bound 0.05 away from the equality-constrained optimum: that point
  // is the optimum with all bound multipliers 0. The check returns it after
  // one Newton step (iterations 0); the interior-point iteration (check off)
  // is the independent path to the same point, and the dense reference
  // confirms the objective.
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const int nt = seed % 2 == 0 ? 2 : 0;
    Mpc p = boxed_around_unconstrained(12, 4, 2, nt, 71u * seed, 0.05);
    MpcQpSolverX on, off;
    solve_check_on_off(p, on, off);
    if (::testing::Test::HasFatalFailure()) return;
    const auto& a = on.summary();
    const auto& b = off.summary();
    EXPECT_TRUE(a.unconstrained_optimum) << "seed " << seed;
    EXPECT_EQ(a.iterations, 0);
    EXPECT_FALSE(b.unconstrained_optimum);
    EXPECT_GE(b.iterations, 3);  // the iteration needs several steps for idle rows
    expect_kkt(p, on, 1e-8);
    VectorXd z;
    const double fref = dense_solve(dense(p), z);
    EXPECT_NEAR(a.objective, fref, 1e-7 * (1.0 + std::abs(fref)));
    EXPECT_NEAR(a.objective, b.objective, 1e-9 * (1.0 + std::abs(fref)));
    for (int k = 0; k < p.N; ++k) {
      EXPECT_LE((VectorXd(on.input(k)) - VectorXd(off.input(k))).lpNorm<Eigen::Infinity>(), 1e-6);
      EXPECT_EQ(VectorXd(on.input_lower_multiplier(k)).lpNorm<Eigen::Infinity>(), 0.0);
      EXPECT_EQ(VectorXd(on.input_upper_multiplier(k)).lpNorm<Eigen::Infinity>(), 0.0);
    }
  }
}

TEST(MpcQp, ACutOffUnconstrainedOptimumFallsBackToTheIteration) {
  // One hard state bound 0.05 inside the equality-constrained optimum: the
  // check must reject it, and the iteration finds the constrained optimum
  // (that bound active, its multiplier positive).
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const int nt = seed % 2 == 0 ? 2 : 0;
    Mpc p = boxed_around_unconstrained(12, 4, 2, nt, 71u * seed, -0.05);
    MpcQpSolverX on, off;
    solve_check_on_off(p, on, off);
    if (::testing::Test::HasFatalFailure()) return;
    const auto& a = on.summary();
    const auto& b = off.summary();
    EXPECT_FALSE(a.unconstrained_optimum) << "seed " << seed;
    EXPECT_GE(a.iterations, 1);
    expect_kkt(p, on, 1e-7);
    const int kc = p.N / 2, ic = p.nx - 1;
    EXPECT_NEAR(VectorXd(on.state(kc))(ic), p.xub[kc](ic), 1e-7);
    EXPECT_GT(VectorXd(on.state_upper_multiplier(kc))(ic), 1e-6);
    VectorXd z;
    const double fref = dense_solve(dense(p), z);
    EXPECT_NEAR(a.objective, fref, 1e-7 * (1.0 + std::abs(fref)));
    EXPECT_NEAR(a.objective, b.objective, 1e-8 * (1.0 + std::abs(fref)));
  }
}

TEST(MpcQp, ActiveSetPhaseFindsTheInteriorPointOptimum) {
  // Random problems with hard bounds (some with terminal rows, one with as
  // many terminal rows as states), each solved twice: with the active-set
  // phase of the cold check (default) and with it off (the interior-point
  // iteration, an independent path). Wherever the phase ends the solve, the
  // two optima agree, the KKT conditions hold, and the dense reference
  // confirms the objective. The phase must have solved a fair share of them,
  // dropped a row on some (a multiplier that reached 0), and handed the
  // others over to the iteration, which then solves them too.
  const Size sizes[] = {{8, 3, 1, 0}, {12, 4, 2, 2}, {20, 6, 3, 0}, {10, 3, 2, 3}, {30, 2, 1, 2}};
  int by_phase = 0, with_drops = 0, handed_over = 0, total = 0;
  for (const Size& sz : sizes) {
    for (unsigned seed = 1; seed <= 24; ++seed) {
      Mpc p = random_mpc(sz.N, sz.nx, sz.nu, sz.nt, 5000u + 31u * seed + sz.N, true, false);
      MpcQpConfig on_opt, off_opt;
      on_opt.presolve_check = off_opt.presolve_check = false;
      off_opt.active_set_limit = 0;
      MpcQpSolverX on, off;
      load(p, on, on_opt);
      load(p, off, off_opt);
      const auto& b = off.solve();
      const auto& a = on.solve();
      const std::string where = "N " + std::to_string(sz.N) + " nx " + std::to_string(sz.nx) +
                                " seed " + std::to_string(seed) + ": ";
      ASSERT_EQ(b.status, SolveStatus::kSolved) << where << b.BriefReport();
      ASSERT_EQ(a.status, SolveStatus::kSolved) << where << a.BriefReport();
      EXPECT_EQ(b.active_set_rows, 0);
      ++total;
      const double scale = 1.0 + std::abs(b.objective);
      EXPECT_NEAR(a.objective, b.objective, 1e-7 * scale) << where;
      expect_kkt(p, on, 1e-7);
      if (a.active_set_rows == 0) {
        if (!a.unconstrained_optimum) ++handed_over;
        continue;
      }
      ++by_phase;
      EXPECT_EQ(a.iterations, 0) << where;
      EXPECT_FALSE(a.unconstrained_optimum) << where;
      EXPECT_GE(a.active_set_steps, a.active_set_rows) << where;
      if (a.active_set_steps > a.active_set_rows) ++with_drops;
      // The rows it fixed are on their bounds with positive multipliers.
      int on_bound = 0;
      for (int k = 0; k < p.N; ++k) {
        const VectorXd u = on.input(k);
        const VectorXd ll = on.input_lower_multiplier(k), lu = on.input_upper_multiplier(k);
        for (int i = 0; i < p.nu; ++i) {
          if (ll(i) > 0.0 && std::abs(u(i) - p.ulb[k](i)) <= 1e-9) ++on_bound;
          if (lu(i) > 0.0 && std::abs(u(i) - p.uub[k](i)) <= 1e-9) ++on_bound;
        }
      }
      for (int k = 1; k <= p.N; ++k) {
        const VectorXd x = on.state(k);
        const VectorXd ll = on.state_lower_multiplier(k), lu = on.state_upper_multiplier(k);
        for (int i = 0; i < p.nx; ++i) {
          if (ll(i) > 0.0 && std::abs(x(i) - p.xlb[k](i)) <= 1e-9) ++on_bound;
          if (lu(i) > 0.0 && std::abs(x(i) - p.xub[k](i)) <= 1e-9) ++on_bound;
        }
      }
      EXPECT_EQ(on_bound, a.active_set_rows) << where;
      if (seed % 6 == 0) {
        VectorXd z;
        const double fref = dense_solve(dense(p), z);
        EXPECT_NEAR(a.objective, fref, 1e-7 * (1.0 + std::abs(fref))) << where;
      }
    }
  }
  EXPECT_GE(by_phase, total / 4) << by_phase << " of " << total;
  EXPECT_GE(with_drops, 3);
  EXPECT_GE(handed_over, 3);
}

TEST(MpcQp, ActiveSetPhaseOffOrLimitedHandsOverToTheIteration) {
  // The same problem with the phase off, with a limit below its active set,
  // and with the default: one optimum. Below the limit the phase gives up
  // (no rows reported) and the iteration solves.
  Mpc p = random_mpc(20, 4, 2, 2, 5101u, true, false);
  int rows = 0;
  double f = 0.0;
  for (const int limit : {48, 0, 1}) {
    MpcQpSolverX s;
    const auto& sum = solve_with_limit(p, s, limit);
    ASSERT_EQ(sum.status, SolveStatus::kSolved) << "limit " << limit << ": " << sum.BriefReport();
    expect_kkt(p, s, 1e-7);
    if (limit == 48) {
      rows = sum.active_set_rows;
      f = sum.objective;
      ASSERT_GE(rows, 2) << "the test needs a problem with several active rows";
    } else {
      EXPECT_EQ(sum.active_set_rows, 0);
      EXPECT_GE(sum.iterations, 1);
      EXPECT_NEAR(sum.objective, f, 1e-7 * (1.0 + std::abs(f)));
    }
  }
}

// The cold check's equality-constrained factorisation is reused while A_k,
// B_k, Q_k, R_k, S_k, C, the horizon and the options stay the same. Each
// change (one entry of one stage, set through the public setters) must make
// the next solve factorise anew and give exactly what a fresh solver gives
// on the changed data; setting the same data again must keep the reuse and
// the solution. Both paths after the check are covered: the check solves
// the problem (every bound idle) and the check fails into the iteration.
namespace {
// (Inputs of the active horizon: the stages beyond it hold what an earlier
// solve left there.)
void expect_same_solution(int horizon, const MpcQpSolverX& a, const MpcQpSolverX& b,
                          const char* what) {
  ASSERT_EQ(a.summary().status, b.summary().status) << what;
  EXPECT_EQ(a.summary().objective, b.summary().objective) << what;
  for (int k = 0; k < horizon; ++k)
    EXPECT_EQ((VectorXd(a.input(k)) - VectorXd(b.input(k))).lpNorm<Eigen::Infinity>(), 0.0)
        << what << " stage " << k;
}
}  // namespace

TEST(MpcQp, ReusedFactorizationFollowsTheData) {
  enum Change { kSame, kA, kB, kQ, kR, kS, kC, kHorizon, kOptions };
  const char* names[] = {"same data", "A", "B", "Q", "R", "S", "C", "horizon", "options"};
  for (const double margin : {0.05, -0.05}) {
    for (int change = kSame; change <= kOptions; ++change) {
      Mpc p = boxed_around_unconstrained(12, 4, 2, 2, 303, margin);
      MpcQpSolverX s;
      load(p, s);
      ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
      EXPECT_FALSE(s.summary().reused_factorization);
      ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
      EXPECT_TRUE(s.summary().reused_factorization);
      EXPECT_EQ(s.summary().unconstrained_optimum, margin > 0.0);
      MpcQpConfig opt;
      int horizon = p.N;
      switch (change) {
        case kA:
          p.A[5](1, 2) += 1e-3;
          break;
        case kB:
          p.B[7](0, 1) -= 1e-3;
          break;
        case kQ:
          p.Q[4](2, 2) += 1e-3;
          break;
        case kR:
          p.R[3](1, 1) += 1e-3;
          break;
        case kS:
          p.S[6](0, 3) += 1e-3;
          break;
        case kC:
          p.C(1, 0) += 1e-3;
          break;
        case kHorizon:
          horizon = p.N - 1;
          break;
        case kOptions:
          opt.regularization = 2e-11;
          break;
        default:
          break;
      }
      set_data(p, s);
      s.set_horizon(horizon);
      if (change == kOptions) s.set_options(opt);
      s.solve();
      EXPECT_EQ(s.summary().reused_factorization, change == kSame) << names[change];
      MpcQpSolverX fresh;
      load(p, fresh, opt);
      fresh.set_horizon(horizon);
      fresh.solve();
      expect_same_solution(horizon, s, fresh, names[change]);
      if (change != kHorizon && s.summary().IsSolutionUsable()) expect_kkt(p, s, 1e-7);
      // The same data again: reused (put back from where the iteration moved
      // it, when the check handed over), same answer, no allocation.
      {
        quadgnc::test::AllocationScope scope;
        set_data(p, s);
        s.solve();
        EXPECT_EQ(scope.count(), 0u) << names[change];
      }
      EXPECT_TRUE(s.summary().reused_factorization) << names[change];
      expect_same_solution(horizon, s, fresh, names[change]);
    }
  }
}

}  // namespace
