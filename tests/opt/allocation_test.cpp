// Zero-allocation tests: after setup, the set_*() updates and solve() (cold,
// warm, the check, the active-set phase, refinement) allocate nothing.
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

// Allocations made by `resolves` on s, loaded with p (no presolve) and
// solved once before.
template <class Resolves>
std::size_t allocations_of(const Mpc& p, MpcQpSolverX& s, Resolves&& resolves,
                           int active_set_limit = MpcQpConfig{}.active_set_limit) {
  MpcQpConfig opt;
  opt.presolve_check = false;
  opt.active_set_limit = active_set_limit;
  load(p, s, opt);
  s.solve();
  quadgnc::test::AllocationScope scope;
  resolves();
  return scope.count();
}

TEST(MpcQp, ActiveSetSolvesAllocateNothing) {
  // Cold, warm (warm_check may take the check) and with a shorter horizon,
  // on a problem that the active-set phase solves.
  const Mpc p = random_mpc(20, 4, 2, 2, 5101u, true, false);
  MpcQpSolverX s;
  int rows = 0;
  const std::size_t allocations = allocations_of(p, s, [&] {
    rows = s.solve().active_set_rows;
    s.solve(0);
    s.set_horizon(15);
    s.solve(1);
  });
  EXPECT_EQ(allocations, 0u);
  EXPECT_GE(rows, 2);
}

template <int NX, int NU>
void zero_allocations(int nx, int nu, int nt) {
  Mpc p = random_mpc(15, nx, nu, nt, 99, true, true);
  MpcQpSolver<NX, NU> s;
  MpcQpConfig opt;
  opt.presolve_check = true;
  load(p, s, opt);
  s.solve();  // first solve outside the scope (nothing lazy should remain)
  using Vx = typename MpcQpSolver<NX, NU>::StateVec;
  const Vx x0 = p.x0 * 0.5;
  quadgnc::test::AllocationScope scope;
  s.set_initial_state(x0);
  s.set_linear_cost(3, Vx(p.q[3]), typename MpcQpSolver<NX, NU>::InputVec(p.r[3]));
  s.solve();
  s.solve(1);
  s.set_horizon(10);
  s.solve(1);
  EXPECT_EQ(scope.count(), 0u);
}

TEST(MpcQp, SolveAllocatesNothing) {
  zero_allocations<3, 1>(3, 1, 3);
  zero_allocations<9, 3>(9, 3, 9);
  zero_allocations<Eigen::Dynamic, Eigen::Dynamic>(4, 2, 0);
}

TEST(MpcQp, UnconstrainedCheckAllocatesNothing) {
  Mpc p = boxed_around_unconstrained(12, 4, 2, 2, 17, 0.05);
  MpcQpSolverX s;
  load(p, s);
  s.solve();
  ASSERT_TRUE(s.summary().unconstrained_optimum);
  quadgnc::test::AllocationScope scope;
  s.solve();
  VectorXd ub = p.xub[6];
  ub(3) -= 0.08;  // 0.03 inside the unconstrained optimum: the check now fails
  s.set_state_bounds(6, p.xlb[6], ub);
  s.solve();
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_FALSE(s.summary().unconstrained_optimum);
  EXPECT_EQ(s.summary().status, SolveStatus::kSolved);
}

TEST(MpcQp, RefinedSolveAllocatesNothing) {
  // A terminal problem whose unrefined iteration ends solved_inaccurate on
  // the Release build (dual residual 2.2e-8 > tol_dual 1e-8): the refined
  // corrector steps solve it (9e-11), with no allocation.
  const Mpc p = random_mpc(16, 4, 2, 2, 1049u, true, false);
  MpcQpSolverX s;
  // (The active-set phase, which solves it without iterating, is off.)
  EXPECT_EQ(allocations_of(
                p, s, [&] { s.solve(); }, 0),
            0u);
  EXPECT_GE(s.summary().iterations, 1);
  ASSERT_EQ(s.summary().status, SolveStatus::kSolved) << s.summary().BriefReport();
  expect_kkt(p, s, 1e-7);
}

TEST(MpcQp, ZeroAllocationsDynamicWithTerminal) {
  Mpc p = random_mpc(10, 5, 2, 3, 5, true);
  MpcQpSolverX s;
  load(p, s);
  s.solve();
  quadgnc::test::AllocationScope scope;
  s.solve();
  s.solve(1);
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
