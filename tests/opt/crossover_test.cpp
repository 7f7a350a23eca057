// Tests of the crossover (polish) that ends the interior-point iteration on
// its active set.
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

TEST(MpcQp, CrossoverEndsTheIterationOnTheSameOptimum) {
  // Random problems with hard bounds, solved by the interior-point iteration
  // (the check's active-set phase off) with the crossover and without. Where
  // the crossover ends the solve, the point is the same optimum (objective,
  // KKT conditions, the dense reference on some), its active rows sit on
  // their bounds to rounding with multipliers >= 0, and it took no more
  // iterations than the iteration alone. It must end a fair share of the
  // solves and allocate nothing.
  const Size sizes[] = {{8, 3, 1, 0}, {12, 4, 2, 2}, {20, 6, 3, 0}, {10, 3, 2, 3}, {30, 2, 1, 2}};
  int polished = 0, total = 0;
  for (const Size& sz : sizes) {
    for (unsigned seed = 1; seed <= 16; ++seed) {
      Mpc p = random_mpc(sz.N, sz.nx, sz.nu, sz.nt, 7000u + 37u * seed + sz.N, true, false);
      MpcQpConfig on_opt, off_opt;
      on_opt.presolve_check = off_opt.presolve_check = false;
      on_opt.active_set_limit = off_opt.active_set_limit = 0;
      off_opt.polish = false;
      MpcQpSolverX on, off;
      load(p, on, on_opt);
      load(p, off, off_opt);
      const auto& b = off.solve();
      const std::string where = "N " + std::to_string(sz.N) + " nx " + std::to_string(sz.nx) +
                                " seed " + std::to_string(seed) + ": ";
      ASSERT_EQ(b.status, SolveStatus::kSolved) << where << b.BriefReport();
      EXPECT_FALSE(b.polished);
      EXPECT_EQ(b.polish_tries, 0);
      quadgnc::test::AllocationScope scope;
      const auto& a = on.solve();
      EXPECT_EQ(scope.count(), 0u) << where;
      ASSERT_EQ(a.status, SolveStatus::kSolved) << where << a.BriefReport();
      ++total;
      EXPECT_NEAR(a.objective, b.objective, 1e-7 * (1.0 + std::abs(b.objective))) << where;
      expect_kkt(p, on, 1e-7);
      EXPECT_LE(a.polish_tries, 2) << where;
      if (!a.polished) continue;
      ++polished;
      EXPECT_FALSE(a.unconstrained_optimum) << where;
      EXPECT_LE(a.iterations, b.iterations) << where;
      // Every row with a multiplier is on its bound (no interior-point
      // complementarity left), every multiplier >= 0.
      auto check_rows = [&](const VectorXd& y, const VectorXd& lb, const VectorXd& ub,
                            const VectorXd& ll, const VectorXd& lu) {
        for (Eigen::Index i = 0; i < y.size(); ++i) {
          EXPECT_GE(ll(i), 0.0) << where;
          EXPECT_GE(lu(i), 0.0) << where;
          if (ll(i) > 0.0) {
            EXPECT_LE(std::abs(y(i) - lb(i)), 1e-9) << where;
          }
          if (lu(i) > 0.0) {
            EXPECT_LE(std::abs(y(i) - ub(i)), 1e-9) << where;
          }
        }
      };
      for (int k = 0; k < p.N; ++k)
        check_rows(on.input(k), p.ulb[k], p.uub[k], on.input_lower_multiplier(k),
                   on.input_upper_multiplier(k));
      for (int k = 1; k <= p.N; ++k)
        check_rows(on.state(k), p.xlb[k], p.xub[k], on.state_lower_multiplier(k),
                   on.state_upper_multiplier(k));
      if (seed % 8 == 0) {
        VectorXd z;
        const double fref = dense_solve(dense(p), z);
        EXPECT_NEAR(a.objective, fref, 1e-7 * (1.0 + std::abs(fref))) << where;
      }
    }
  }
  EXPECT_GE(polished, total / 2) << polished << " of " << total;
}

}  // namespace
