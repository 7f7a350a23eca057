// Tests of the presolve (infeasibility before iterating, redundant rows left
// out) and of the infeasibility statuses of the iteration.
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

TEST(MpcQp, ContradictoryBoundsArePrimalInfeasibleBeforeIterating) {
  Mpc p = random_mpc(10, 3, 1, 0, 3, true);
  p.x0 = VectorXd::Constant(3, 0.0);
  // x_1 = A x0 + B u0 + c with |u0| <= 0.1 cannot reach x_1(0) >= 100.
  p.ulb[0] = VectorXd::Constant(1, -0.1);
  p.uub[0] = VectorXd::Constant(1, 0.1);
  p.xlb[1](0) = 100.0;
  p.xub[1](0) = 101.0;
  MpcQpSolverX s;
  load(p, s);
  const auto& sum = s.solve();
  EXPECT_EQ(sum.status, SolveStatus::kPrimalInfeasible);
  EXPECT_EQ(sum.iterations, 0);
  EXPECT_FALSE(sum.IsSolutionUsable());
}

Mpc unreachable_terminal() {
  // Triple integrator, |u| <= 1, N = 10: the target p = 100 is out of reach.
  Mpc p = random_mpc(10, 3, 1, 1, 11, false);
  for (int k = 0; k <= p.N; ++k) {
    p.A[k] << 1, 0.1, 0.005, 0, 1, 0.1, 0, 0, 1;
    p.B[k] << 0.005, 0.1, 1;
    p.c[k].setZero();
    p.ulb[k] = VectorXd::Constant(1, -1.0);
    p.uub[k] = VectorXd::Constant(1, 1.0);
  }
  // C couples the states so that the interval presolve is not the only test.
  p.C = (MatrixXd(1, 3) << 1.0, 0.3, -0.2).finished();
  p.d = VectorXd::Constant(1, 100.0);
  p.x0.setZero();
  return p;
}

TEST(MpcQp, UnreachableTerminalStateIsPrimalInfeasible) {
  const Mpc p = unreachable_terminal();
  {
    MpcQpSolverX s;
    load(p, s);
    EXPECT_EQ(s.solve().status, SolveStatus::kPrimalInfeasible);  // presolve
  }
  MpcQpSolverX s;
  MpcQpConfig opt;
  opt.presolve_check = false;  // detection during the iterations
  load(p, s, opt);
  const auto& sum = s.solve();
  EXPECT_EQ(sum.status, SolveStatus::kPrimalInfeasible) << sum.BriefReport();
  EXPECT_LT(sum.iterations, opt.max_iterations);
}

TEST(MpcQp, UnboundedIsDualInfeasible) {
  Mpc p = random_mpc(5, 2, 1, 0, 9, false);
  for (int k = 0; k <= p.N; ++k) {
    p.Q[k].setZero();
    p.R[k].setZero();
    p.S[k].setZero();
  }
  MpcQpSolverX s;
  MpcQpConfig opt;
  opt.regularization = 0.0;
  load(p, s, opt);
  const auto status = s.solve().status;
  EXPECT_TRUE(status == SolveStatus::kDualInfeasible || status == SolveStatus::kNumericalFailure)
      << quadgnc::opt::ToString(status);
  EXPECT_FALSE(s.summary().IsSolutionUsable());
}

TEST(MpcQp, RedundantStateRowsAreLeftOutWithoutChangingTheSolution) {
  // Double integrator (T = 0.1 s, |u| <= 1, from rest at 0) that tracks
  // p = 1: |v| <= 0.5 binds from stage 6 on, |p| <= 1e3 never. The reachable
  // box has |v_k| <= 0.1 k and |p_k| <= 0.005 k^2, so the rows left out are
  // both position sides at all 30 stages and both velocity sides at stages
  // 1-4 (|v_5| <= 0.5 touches its bound and stays): 68 rows.
  Mpc p;
  p.N = 30, p.nx = 2, p.nu = 1, p.nt = 0;
  const double T = 0.1;
  for (int k = 0; k <= p.N; ++k) {
    p.A.push_back((MatrixXd(2, 2) << 1, T, 0, 1).finished());
    p.B.push_back((MatrixXd(2, 1) << 0.5 * T * T, T).finished());
    p.c.push_back(VectorXd::Zero(2));
    p.Q.push_back((MatrixXd(2, 2) << 10, 0, 0, 0.1).finished());
    p.R.push_back(MatrixXd::Constant(1, 1, 0.01));
    p.S.push_back(MatrixXd::Zero(1, 2));
    p.q.push_back((VectorXd(2) << -10, 0).finished());
    p.r.push_back(VectorXd::Zero(1));
    p.xlb.push_back((VectorXd(2) << -1e3, -0.5).finished());
    p.xub.push_back((VectorXd(2) << 1e3, 0.5).finished());
    p.ulb.push_back(VectorXd::Constant(1, -1.0));
    p.uub.push_back(VectorXd::Constant(1, 1.0));
    p.w.push_back(VectorXd::Zero(2));
  }
  p.x0 = VectorXd::Zero(2);
  // The presolve that drops the rows runs only for the interior-point
  // iteration: the active-set phase (which would solve this) is off.
  MpcQpConfig with, without;
  with.active_set_limit = without.active_set_limit = 0;
  without.drop_redundant_rows = false;
  MpcQpSolverX a, b;
  load(p, a, with);
  load(p, b, without);
  const auto& sa = a.solve();
  const auto& sb = b.solve();
  ASSERT_EQ(sa.status, SolveStatus::kSolved) << sa.BriefReport();
  ASSERT_EQ(sb.status, SolveStatus::kSolved) << sb.BriefReport();
  EXPECT_EQ(sa.dropped_rows, 68);
  EXPECT_EQ(sb.dropped_rows, 0);
  EXPECT_EQ(a.num_constraints(), b.num_constraints());  // the problem's rows
  EXPECT_NEAR(sa.objective, sb.objective, 1e-9 * (1.0 + std::abs(sb.objective)));
  double vmax = 0.0;
  for (int k = 0; k < p.N; ++k) {
    EXPECT_NEAR(a.input(k)(0), b.input(k)(0), 1e-5) << "k " << k;
    vmax = std::max(vmax, a.state(k + 1)(1));
  }
  EXPECT_NEAR(vmax, 0.5, 1e-9);  // the kept velocity rows do bind
  // Multipliers of the rows left out are zero, and the KKT conditions of the
  // whole problem (every row) hold.
  for (int k = 1; k <= 4; ++k) {
    EXPECT_EQ(a.state_upper_multiplier(k)(1), 0.0);
    EXPECT_EQ(a.state_lower_multiplier(k)(0), 0.0);
  }
  expect_kkt(p, a, 1e-7);
  // A warm start recomputes the set from the new x0: from v0 = 0.45 the
  // upper velocity rows can all be reached, the lower ones (v_k >= 0.45 -
  // 0.1 k) from stage 10 on: 60 + 9 rows out.
  p.x0 << 0.0, 0.45;
  a.set_initial_state(p.x0);
  const auto& w = a.solve(1);
  ASSERT_EQ(w.status, SolveStatus::kSolved) << w.BriefReport();
  EXPECT_EQ(w.dropped_rows, 69);
  expect_kkt(p, a, 1e-7);
}

}  // namespace
