// General rows lg <= D x_k + E u_k <= ug of the MPC QP solver, checked
// against the dense reference (a plain primal-dual method on the whole KKT
// matrix) and by the KKT conditions at the solver's own point, with hard and
// soft rows, row counts that change between solves, warm starts, the fixed
// sizes, and the statuses.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "quadgnc/error.hpp"
#include "support/allocation_counter.hpp"
#include "support/mpc_reference.hpp"

namespace {
using namespace quadgnc::test_support;

struct Case {
  Size size;
  int rows;
  double soft_share;
};

void expect_matches_reference(const Mpc& p, MpcQpSolverX& s, double kkt_tol) {
  const auto& sum = s.solve();
  ASSERT_EQ(sum.status, SolveStatus::kSolved) << sum.BriefReport();
  expect_kkt(p, s, kkt_tol);
  VectorXd z;
  const double f_ref = dense_solve(dense(p), z);
  EXPECT_NEAR(sum.objective, f_ref, 1e-6 * (1.0 + std::abs(f_ref)));
  EXPECT_NEAR(objective_of(p, s), sum.objective, 1e-9 * (1.0 + std::abs(f_ref)));
}

class GeneralRowsRandom : public ::testing::TestWithParam<Case> {};

TEST_P(GeneralRowsRandom, MatchesDenseReferenceAndMeetsKkt) {
  const Case c = GetParam();
  for (unsigned seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    Mpc p = random_mpc(c.size.N, c.size.nx, c.size.nu, c.size.nt, seed, true);
    add_general_rows(p, c.rows, 100 + seed, c.soft_share);
    MpcQpSolverX s;
    load(p, s);
    expect_matches_reference(p, s, 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, GeneralRowsRandom,
                         ::testing::Values(Case{{6, 2, 1, 0}, 2, 0.0}, Case{{10, 3, 2, 2}, 3, 0.0},
                                           Case{{12, 4, 2, 0}, 4, 0.0}, Case{{8, 3, 1, 3}, 2, 0.0},
                                           Case{{10, 3, 2, 0}, 3, 0.5},
                                           Case{{9, 4, 2, 2}, 4, 0.3}));

// Rows that some stages cannot meet (lg above what the row reaches, and
// soft): the exact penalty leaves them violated at the reference's optimum.
TEST(GeneralRows, ViolatedSoftRowsMatchTheExactPenalty) {
  Mpc p = random_mpc(8, 3, 2, 0, 7, true);
  add_general_rows(p, 2, 17, 1.0);
  for (int k = 1; k <= p.N; k += 2) {
    if (p.rows_at(k) == 0) continue;
    p.lg[k](0) = 50.0;  // far out of reach of the state box
    p.ug[k](0) = kInf;
  }
  MpcQpSolverX s;
  load(p, s);
  expect_matches_reference(p, s, 1e-6);
  // The violated rows carry their whole weight as multiplier.
  for (int k = 1; k <= p.N; k += 2) {
    if (p.rows_at(k) == 0) continue;
    EXPECT_NEAR(s.general_lower_multiplier(k)(0), p.wg[k](0), 1e-6);
  }
}

// A general row equal to a box row (D a unit row) gives the box's solution:
// two formulations of one problem.
TEST(GeneralRows, UnitRowsReproduceTheStateBox) {
  Mpc boxed = random_mpc(10, 3, 1, 0, 3, true);
  Mpc rows = boxed;
  rows.Dg.assign(rows.N + 1, MatrixXd::Zero(0, rows.nx));
  rows.Eg.assign(rows.N + 1, MatrixXd());
  rows.lg.assign(rows.N + 1, VectorXd());
  rows.ug.assign(rows.N + 1, VectorXd());
  rows.wg.assign(rows.N + 1, VectorXd());
  for (int k = 1; k <= rows.N; ++k) {
    rows.Dg[k] = MatrixXd::Identity(rows.nx, rows.nx);
    rows.lg[k] = rows.xlb[k];
    rows.ug[k] = rows.xub[k];
    rows.wg[k] = VectorXd::Zero(rows.nx);
    rows.xlb[k].setConstant(-kInf);
    rows.xub[k].setConstant(kInf);
  }
  MpcQpSolverX a, b;
  load(boxed, a);
  load(rows, b);
  ASSERT_EQ(a.solve().status, SolveStatus::kSolved);
  ASSERT_EQ(b.solve().status, SolveStatus::kSolved);
  expect_kkt(rows, b, 1e-6);
  EXPECT_NEAR(a.summary().objective, b.summary().objective,
              1e-7 * (1.0 + std::abs(a.summary().objective)));
  for (int k = 1; k <= rows.N; ++k) {
    EXPECT_LE((a.state(k) - b.state(k)).lpNorm<Eigen::Infinity>(), 1e-5);
    EXPECT_LE((VectorXd(a.state_lower_multiplier(k)) - b.general_lower_multiplier(k))
                  .lpNorm<Eigen::Infinity>(),
              1e-4);
  }
}

// The row count may change between solves without a new setup; each solve
// matches a fresh solver set up for exactly that problem.
TEST(GeneralRows, RowCountsChangeBetweenSolves) {
  const Mpc base = random_mpc(10, 3, 2, 2, 11, true);
  Mpc p3 = base, p1 = base;
  const Mpc* seq[] = {&p3, &base, &p1, &p3};
  add_general_rows(p3, 3, 5);
  add_general_rows(p1, 1, 6);
  MpcQpSolverX s;
  s.setup({.horizon = base.N, .nx = base.nx, .nu = base.nu, .n_terminal = base.nt, .ng_max = 3});
  set_data(base, s);
  for (int k = 0; k < base.N; ++k) s.set_input_bounds(k, base.ulb[k], base.uub[k]);
  for (int k = 0; k <= base.N; ++k) s.set_state_bounds(k, base.xlb[k], base.xub[k]);
  s.set_initial_state(base.x0);
  for (const Mpc* p : seq) {
    for (int k = 0; k <= base.N; ++k) {
      if (p->Dg.empty()) {
        s.set_general_rows(k, MatrixXd::Zero(0, base.nx), MatrixXd(), VectorXd(), VectorXd());
      } else {
        s.set_general_rows(k, p->Dg[k], p->Eg[k], p->lg[k], p->ug[k]);
      }
    }
    const auto& sum = s.solve();
    ASSERT_EQ(sum.status, SolveStatus::kSolved);
    expect_kkt(*p, s, 1e-6);
    MpcQpSolverX fresh;
    load(*p, fresh);
    ASSERT_EQ(fresh.solve().status, SolveStatus::kSolved);
    EXPECT_NEAR(sum.objective, fresh.summary().objective, 1e-7 * (1.0 + std::abs(sum.objective)));
    EXPECT_EQ(s.general_rows(4), p->rows_at(4));
  }
}

// Receding horizon with rows: warm starts shifted by one stage solve to the
// same optimum as cold solves, and solve() allocates nothing.
TEST(GeneralRows, WarmStartsAndNoAllocation) {
  Mpc p = random_mpc(12, 4, 2, 0, 21, true);
  add_general_rows(p, 3, 31);
  MpcQpSolverX warm, cold;
  load(p, warm);
  load(p, cold);
  ASSERT_EQ(warm.solve().status, SolveStatus::kSolved);
  for (int step = 0; step < 5; ++step) {
    // The next problem: the first state moved along the plan.
    const VectorXd x1 = warm.state(1);
    Mpc q = p_with_x0(p, x1);
    warm.set_initial_state(x1);
    cold.set_initial_state(x1);
    quadgnc::test::AllocationScope counter;
    const auto& sw = warm.solve(1);
    const std::size_t allocations = counter.count();
    EXPECT_EQ(allocations, 0U);
    const auto& sc = cold.solve();
    if (sc.status != SolveStatus::kSolved) continue;  // x1 may leave the rows' reach
    ASSERT_EQ(sw.status, SolveStatus::kSolved);
    EXPECT_TRUE(sw.warm_started);
    expect_kkt(q, warm, 1e-6);
    EXPECT_NEAR(sw.objective, sc.objective, 1e-6 * (1.0 + std::abs(sc.objective)));
  }
}

// The fixed-size engines give the dynamic engine's solution.
TEST(GeneralRows, FixedSizesAgreeWithDynamic) {
  Mpc p = random_mpc(10, 3, 1, 3, 41, true);
  add_general_rows(p, 2, 43);
  MpcQpSolverX dyn;
  MpcQpSolver<3, 1> fixed;
  load(p, dyn);
  load(p, fixed);
  ASSERT_EQ(dyn.solve().status, SolveStatus::kSolved);
  ASSERT_EQ(fixed.solve().status, SolveStatus::kSolved);
  expect_kkt(p, fixed, 1e-6);
  EXPECT_NEAR(dyn.summary().objective, fixed.summary().objective,
              1e-8 * (1.0 + std::abs(dyn.summary().objective)));
}

// Two hard rows on the same combination with disjoint intervals cannot both
// hold: the solver says so instead of returning a point.
TEST(GeneralRows, ContradictoryRowsAreReportedInfeasible) {
  Mpc p = random_mpc(8, 3, 1, 0, 51, true);
  add_general_rows(p, 2, 53);
  const int k = 4;
  p.Dg[k] = MatrixXd::Zero(2, p.nx);
  p.Dg[k](0, 0) = p.Dg[k](1, 0) = 1.0;
  p.Dg[k](0, 1) = p.Dg[k](1, 1) = -0.5;
  p.Eg[k] = MatrixXd();
  p.lg[k] = VectorXd::Constant(2, -kInf);
  p.ug[k] = VectorXd::Constant(2, kInf);
  p.lg[k](0) = 0.3;  // row 0 >= 0.3
  p.ug[k](1) = 0.1;  // row 1 (the same value) <= 0.1
  p.wg[k] = VectorXd::Zero(2);
  MpcQpSolverX s;
  MpcQpConfig opt;
  opt.max_iterations = 200;
  load(p, s, opt);
  const auto status = s.solve().status;
  EXPECT_EQ(status, SolveStatus::kPrimalInfeasible) << s.summary().BriefReport();
  EXPECT_FALSE(s.summary().IsSolutionUsable());
}

TEST(GeneralRows, LimitsAreStatuses) {
  Mpc p = random_mpc(12, 4, 2, 2, 61, true);
  add_general_rows(p, 4, 63);
  MpcQpSolverX s;
  MpcQpConfig opt;
  opt.max_iterations = 2;
  opt.unconstrained_check = false;
  load(p, s, opt);
  EXPECT_EQ(s.solve().status, SolveStatus::kIterationLimit);
}

TEST(GeneralRows, BadInputNamesTheStage) {
  MpcQpSolverX s;
  s.setup({.horizon = 5, .nx = 3, .nu = 1, .n_terminal = 0, .ng_max = 2});
  const MatrixXd D3 = MatrixXd::Ones(3, 3), D2 = MatrixXd::Ones(2, 3);
  const VectorXd lo = VectorXd::Zero(2), hi = VectorXd::Ones(2);
  auto message = [&](auto&& call) {
    try {
      call();
    } catch (const quadgnc::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] {
              s.set_general_rows(2, D3, MatrixXd(), VectorXd::Zero(3), VectorXd::Ones(3));
            }).find("general_rows[2]"),
            std::string::npos);
  EXPECT_NE(message([&] { s.set_general_rows(1, D2, MatrixXd(), hi, lo); }).find("lg > ug"),
            std::string::npos);
  VectorXd nan_lo = lo;
  nan_lo(1) = std::nan("");
  EXPECT_NE(message([&] { s.set_general_rows(1, D2, MatrixXd(), nan_lo, hi); }).find("NaN"),
            std::string::npos);
  EXPECT_NE(
      message([&] { s.set_general_rows(1, D2, MatrixXd::Ones(2, 2), lo, hi); }).find("E must"),
      std::string::npos);
  EXPECT_NE(message([&] { s.set_general_rows(9, D2, MatrixXd(), lo, hi); }).find("out of range"),
            std::string::npos);
  EXPECT_THROW(s.setup({.horizon = 5, .nx = 3, .nu = 1, .n_terminal = 0, .ng_max = -1}),
               quadgnc::InputError);
}

}  // namespace
