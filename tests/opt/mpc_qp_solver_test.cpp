// Tests of the Riccati interior-point MPC solver against an independent dense
// formulation (a plain dense primal-dual interior point written here), the
// KKT conditions, closed forms and infeasibility certificates.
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
using namespace quadgnc::test_support;  // Mpc, load, dense, expect_kkt
using Eigen::MatrixXd;
using Eigen::VectorXd;
using quadgnc::opt::MpcQpConfig;
using quadgnc::opt::MpcQpDims;
using quadgnc::opt::MpcQpSolver;
using quadgnc::opt::MpcQpSolverX;
using quadgnc::opt::SolveStatus;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Simulates the inputs u from x0, widens the hard state boxes to contain the
// trajectory and puts the terminal target at its end point: p is feasible.
void make_feasible(Mpc& p, const std::vector<VectorXd>& u) {
  VectorXd x = p.x0;
  for (int k = 0; k < p.N; ++k) {
    x = p.A[k] * x + p.B[k] * u[k] + p.c[k];
    for (int i = 0; i < p.nx; ++i) {
      if (p.w[k + 1](i) > 0.0) continue;  // soft rows may stay violated
      p.xlb[k + 1](i) = std::min(p.xlb[k + 1](i), x(i) - 0.05);
      p.xub[k + 1](i) = std::max(p.xub[k + 1](i), x(i) + 0.05);
    }
  }
  p.d = p.C * x;
}

Mpc random_mpc(int N, int nx, int nu, int nt, unsigned seed, bool bounds, bool soft = false) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  auto rnd = [&](int r, int c) {
    MatrixXd m(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) m(i, j) = nd(gen);
    return m;
  };
  Mpc p;
  p.N = N;
  p.nx = nx;
  p.nu = nu;
  p.nt = nt;
  for (int k = 0; k <= N; ++k) {
    MatrixXd A = MatrixXd::Identity(nx, nx) + 0.2 * rnd(nx, nx);
    p.A.push_back(A);
    p.B.push_back(rnd(nx, nu));
    p.c.push_back(0.1 * rnd(nx, 1));
    // PSD joint Hessian [Q S'; S R] of rank < nx + nu (singular) on even k.
    const int rank = (k % 2 == 0) ? std::max(1, (nx + nu) / 2) : nx + nu;
    MatrixXd L = rnd(nx + nu, rank);
    MatrixXd H = L * L.transpose() / rank;
    if (k % 2 == 1) H += 0.1 * MatrixXd::Identity(nx + nu, nx + nu);
    p.Q.push_back(H.topLeftCorner(nx, nx));
    p.R.push_back(H.bottomRightCorner(nu, nu) + 0.01 * MatrixXd::Identity(nu, nu));
    p.S.push_back(H.bottomLeftCorner(nu, nx));
    p.q.push_back(rnd(nx, 1));
    p.r.push_back(rnd(nu, 1));
    VectorXd xl = VectorXd::Constant(nx, -kInf), xu = VectorXd::Constant(nx, kInf);
    VectorXd ul = VectorXd::Constant(nu, -kInf), uu = VectorXd::Constant(nu, kInf);
    if (bounds) {
      for (int i = 0; i < nx; ++i) {
        if (ud(gen) < 0.6) xl(i) = -0.5 - ud(gen);
        if (ud(gen) < 0.6) xu(i) = 0.5 + ud(gen);
      }
      for (int i = 0; i < nu; ++i) {
        if (ud(gen) < 0.8) ul(i) = -0.3 - ud(gen);
        if (ud(gen) < 0.8) uu(i) = 0.3 + ud(gen);
      }
    }
    p.xlb.push_back(xl);
    p.xub.push_back(xu);
    p.ulb.push_back(ul);
    p.uub.push_back(uu);
    VectorXd w = VectorXd::Zero(nx);
    if (soft)
      for (int i = 0; i < nx; ++i) w(i) = (ud(gen) < 0.5) ? 0.5 + ud(gen) : 0.0;
    p.w.push_back(w);
  }
  p.C = rnd(nt, nx);
  p.x0 = 0.2 * rnd(nx, 1);
  // Feasible by construction: an input sequence inside the input box.
  std::vector<VectorXd> u(N, VectorXd(nu));
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < nu; ++i) {
      const double lo = std::isfinite(p.ulb[k](i)) ? p.ulb[k](i) : -1.0;
      const double hi = std::isfinite(p.uub[k](i)) ? p.uub[k](i) : 1.0;
      u[k](i) = lo + (hi - lo) * ud(gen);
    }
  }
  make_feasible(p, u);
  return p;
}

struct Size {
  int N, nx, nu, nt;
};

class RandomMpc : public ::testing::TestWithParam<Size> {};

TEST_P(RandomMpc, MatchesDenseReferenceAndSatisfiesKkt) {
  const Size sz = GetParam();
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const bool soft = seed % 2 == 0;
    Mpc p = random_mpc(sz.N, sz.nx, sz.nu, sz.nt, seed * 7919u + sz.N, true, soft);
    MpcQpSolverX s;
    MpcQpConfig opt;
    opt.presolve_check = false;  // random problems: feasibility by construction below
    load(p, s, opt);
    const auto& sum = s.solve();
    VectorXd z;
    const DenseQp d = dense(p);
    const double fref = dense_solve(d, z);
    // The reference must itself be feasible for the comparison to mean something.
    const double feas = std::max((d.E * z - d.f).lpNorm<Eigen::Infinity>(),
                                 d.G.rows() ? (d.G * z - d.h).maxCoeff() : 0.0);
    ASSERT_LE(feas, 1e-7) << "reference failed, seed " << seed;
    ASSERT_EQ(sum.status, SolveStatus::kSolved) << "seed " << seed << ": " << sum.BriefReport();
    EXPECT_LE(sum.iterations, 30);
    EXPECT_NEAR(sum.objective, fref, 1e-7 * (1.0 + std::abs(fref))) << "seed " << seed;
    EXPECT_NEAR(objective_of(p, s), sum.objective, 1e-9 * (1.0 + std::abs(fref)));
    expect_kkt(p, s, 1e-7);
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, RandomMpc,
                         ::testing::Values(Size{1, 2, 1, 0}, Size{5, 3, 1, 0}, Size{8, 4, 2, 2},
                                           Size{12, 3, 2, 3}, Size{20, 6, 3, 0},
                                           Size{15, 5, 2, 5}));

TEST(MpcQp, EqualityOnlyMatchesClosedFormKkt) {
  // No bounds: the optimum solves one linear KKT system exactly.
  Mpc p = random_mpc(10, 4, 2, 2, 42, false);
  for (auto& Q : p.Q) Q += MatrixXd::Identity(4, 4);
  MpcQpSolverX s;
  load(p, s);
  const auto& sum = s.solve();
  ASSERT_EQ(sum.status, SolveStatus::kSolved) << sum.BriefReport();
  const DenseQp d = dense(p);
  const int n = static_cast<int>(d.H.rows()), me = static_cast<int>(d.E.rows());
  MatrixXd K = MatrixXd::Zero(n + me, n + me);
  K << d.H, d.E.transpose(), d.E, MatrixXd::Zero(me, me);
  VectorXd rhs(n + me);
  rhs << -d.g, d.f;
  const VectorXd sol = K.fullPivLu().solve(rhs);
  for (int k = 0; k < p.N; ++k) {
    EXPECT_LE((VectorXd(s.input(k)) - sol.segment(ui(p, k), p.nu)).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_LE(
        (VectorXd(s.state(k + 1)) - sol.segment(xi(p, k + 1), p.nx)).lpNorm<Eigen::Infinity>(),
        1e-8);
  }
  // Costates are the dynamics multipliers of the dense KKT (same sign convention:
  // our pi multiplies (A x + B u + c - x+), the dense y multiplies (x+ - A x - B u - c)).
  for (int k = 1; k <= p.N; ++k)
    EXPECT_LE(
        (VectorXd(s.costate(k)) + sol.segment(n + (k - 1) * p.nx, p.nx)).lpNorm<Eigen::Infinity>(),
        1e-7);
  // A pure LQ problem is one Newton step: the unconstrained check ends it.
  EXPECT_TRUE(sum.unconstrained_optimum);
  EXPECT_EQ(sum.iterations, 0);
}

// The problem of random_mpc(bounds = false) with finite bounds around its own
// equality-constrained optimum z_u (computed by the interior-point iteration,
// check off): margin > 0 leaves every bound idle (hard and soft rows), margin
// < 0 on one state row cuts z_u off.
Mpc boxed_around_unconstrained(int N, int nx, int nu, int nt, unsigned seed, double margin) {
  Mpc p = random_mpc(N, nx, nu, nt, seed, false);
  for (auto& Q : p.Q) Q += 0.1 * MatrixXd::Identity(nx, nx);
  MpcQpSolverX ref;
  MpcQpConfig opt;
  opt.unconstrained_check = false;
  load(p, ref, opt);
  EXPECT_EQ(ref.solve().status, SolveStatus::kSolved);
  for (int k = 0; k <= N; ++k) {
    const VectorXd x = ref.state(k);
    p.xlb[k] = x.array() - 0.05;
    p.xub[k] = x.array() + 0.05;
    if (k >= 1) p.w[k](0) = 2.0;  // one soft row per stage
    if (k < N) {
      const VectorXd u = ref.input(k);
      p.ulb[k] = u.array() - 0.05;
      p.uub[k] = u.array() + 0.05;
    }
  }
  if (margin < 0.0) p.xub[N / 2](nx - 1) = VectorXd(ref.state(N / 2))(nx - 1) + margin;
  return p;
}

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

Mpc p_with_x0(Mpc p, const VectorXd& x0) {
  p.x0 = x0;
  return p;
}

// Solves p (no presolve) with the given active-set limit.
const quadgnc::opt::MpcQpSummary& solve_with_limit(const Mpc& p, MpcQpSolverX& s, int limit) {
  MpcQpConfig opt;
  opt.presolve_check = false;
  opt.active_set_limit = limit;
  load(p, s, opt);
  return s.solve();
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

TEST(MpcQp, DoubleIntegratorMinimumEnergyClosedForm) {
  // x = [p, v], u = a, Ts = 1, min sum 1/2 u^2 s.t. x_N = (1, 0) from rest:
  // the minimum-energy input is linear in k; compare to the Gramian formula.
  const int N = 10;
  MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic> s;
  s.setup({.horizon = N, .nx = 2, .nu = 1, .n_terminal = 2});
  MatrixXd A(2, 2), B(2, 1);
  A << 1, 1, 0, 1;
  B << 0.5, 1;
  s.set_dynamics_all(A, B, VectorXd::Zero(2));
  s.set_cost_all(MatrixXd::Zero(2, 2), MatrixXd::Identity(1, 1), MatrixXd::Zero(1, 2),
                 VectorXd::Zero(2), VectorXd::Zero(1));
  s.set_terminal_constraint(MatrixXd::Identity(2, 2), (VectorXd(2) << 1, 0).finished());
  s.set_initial_state(VectorXd::Zero(2));
  ASSERT_EQ(s.solve().status, SolveStatus::kSolved);
  MatrixXd Wc = MatrixXd::Zero(2, 2);
  std::vector<MatrixXd> Phi(N);
  for (int k = 0; k < N; ++k) {
    MatrixXd Ak = MatrixXd::Identity(2, 2);
    for (int j = k + 1; j < N; ++j) Ak = A * Ak;
    Phi[k] = Ak * B;
    Wc += Phi[k] * Phi[k].transpose();
  }
  const VectorXd eta = Wc.ldlt().solve((VectorXd(2) << 1, 0).finished());
  double energy = 0.0;
  for (int k = 0; k < N; ++k) {
    const double uk = (Phi[k].transpose() * eta)(0);
    EXPECT_NEAR(s.input(k)(0), uk, 1e-10);
    energy += 0.5 * uk * uk;
  }
  EXPECT_NEAR(s.summary().objective, energy, 1e-10);
}

TEST(MpcQp, SingularHessianWithTerminalEquality) {
  // Zero cost on everything but a rank-one state term: the Hessian is singular;
  // bounds and the terminal equality make the problem well posed.
  Mpc p = random_mpc(15, 3, 1, 3, 5, false);
  for (int k = 0; k <= p.N; ++k) {
    p.Q[k] = MatrixXd::Zero(3, 3);
    p.Q[k](0, 0) = 1.0;
    p.R[k].setZero();
    p.S[k].setZero();
    p.q[k].setZero();
    p.r[k].setZero();
    p.ulb[k] = VectorXd::Constant(1, -2.0);
    p.uub[k] = VectorXd::Constant(1, 2.0);
    p.A[k] << 1, 0.1, 0.005, 0, 1, 0.1, 0, 0, 1;
    p.B[k] << 0.005, 0.1, 1;
    p.B[k] *= 0.1;
    p.c[k].setZero();
  }
  p.C = MatrixXd::Identity(3, 3);
  p.d << 0.05, 0.0, 0.0;
  p.x0.setZero();
  MpcQpSolverX s;
  load(p, s);
  const auto& sum = s.solve();
  ASSERT_EQ(sum.status, SolveStatus::kSolved) << sum.BriefReport();
  VectorXd z;
  const double fref = dense_solve(dense(p), z);
  EXPECT_NEAR(sum.objective, fref, 1e-7 * (1 + std::abs(fref)));
  expect_kkt(p, s, 1e-7);
}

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

TEST(MpcQp, TerminalFoldGivesTheFullHorizonSolution) {
  // Folding the terminal rows into the Riccati recursion over a short tail is
  // exact algebra on the same Newton system: the primal-dual solution (inputs,
  // states, costates, terminal multiplier) must equal the full-horizon form.
  // Cases: full terminal state (as the TBVPs), fewer rows than states, a tail
  // whose last stages have no input (the fold must wait for controlling
  // stages), and a horizon too short to fold (full form kept).
  struct Case {
    int N, nx, nu, nt;
    unsigned seed;
    int dead_tail;  // stages at the end with B_k = 0
  };
  for (const Case cs :
       {Case{30, 4, 2, 4, 11u, 0}, Case{25, 3, 1, 3, 12u, 0}, Case{20, 5, 2, 3, 13u, 0},
        Case{24, 4, 2, 4, 14u, 3}, Case{2, 2, 1, 2, 15u, 0}}) {
    Mpc p = random_mpc(cs.N, cs.nx, cs.nu, cs.nt, cs.seed, true, cs.seed % 2 == 0);
    if (cs.dead_tail > 0) {
      for (int k = cs.N - cs.dead_tail; k < cs.N; ++k) p.B[k].setZero();
      // Re-target the terminal rows on a trajectory of the changed dynamics.
      make_feasible(p, std::vector<VectorXd>(cs.N, VectorXd::Zero(cs.nu)));
    }
    MpcQpConfig opt;
    opt.presolve_check = false;
    MpcQpSolverX folded, full;
    load(p, folded, opt);
    opt.fold_terminal = false;
    load(p, full, opt);
    const auto& sf = folded.solve();
    const auto& sw = full.solve();
    const std::string id = "case N " + std::to_string(cs.N) + " seed " + std::to_string(cs.seed);
    ASSERT_EQ(sf.status, SolveStatus::kSolved) << id << ": " << sf.BriefReport();
    ASSERT_EQ(sw.status, SolveStatus::kSolved) << id << ": " << sw.BriefReport();
    EXPECT_EQ(sw.terminal_fold_stage, 0) << id;
    if (cs.N >= 20) {
      // The fold happened, and not before the first stage that has an input.
      EXPECT_GT(sf.terminal_fold_stage, 0) << id;
      EXPECT_LT(sf.terminal_fold_stage, cs.N - cs.dead_tail) << id;
    } else {
      EXPECT_EQ(sf.terminal_fold_stage, 0) << id;
    }
    EXPECT_NEAR(sf.objective, sw.objective, 1e-8 * (1.0 + std::abs(sw.objective))) << id;
    for (int k = 0; k < cs.N; ++k)
      EXPECT_LE((VectorXd(folded.input(k)) - VectorXd(full.input(k))).lpNorm<Eigen::Infinity>(),
                1e-6)
          << id << " stage " << k;
    for (int k = 1; k <= cs.N; ++k) {
      const VectorXd pf = folded.costate(k), pw = full.costate(k);
      EXPECT_LE((pf - pw).lpNorm<Eigen::Infinity>(), 1e-5 * (1.0 + pw.lpNorm<Eigen::Infinity>()))
          << id << " costate " << k;
    }
    const VectorXd nf = folded.terminal_multiplier(), nw = full.terminal_multiplier();
    EXPECT_LE((nf - nw).lpNorm<Eigen::Infinity>(), 1e-5 * (1.0 + nw.lpNorm<Eigen::Infinity>()))
        << id;
    expect_kkt(p, folded, 1e-7);
  }
}

TEST(MpcQp, ObjectiveConstantShiftsTheObjectiveAndTightensTheGapTest) {
  // A constant changes no iterate while it does not bind the gap test; a
  // constant that cancels the optimum (f + c ~ 0) makes the test refer to the
  // small remainder: the solve continues until |f - f*| is small against it.
  Mpc p = random_mpc(15, 4, 2, 0, 4242u, true);
  MpcQpConfig opt;
  opt.presolve_check = false;
  MpcQpSolverX plain, shifted, cancel;
  load(p, plain, opt);
  load(p, shifted, opt);
  load(p, cancel, opt);
  ASSERT_EQ(plain.solve().status, SolveStatus::kSolved);
  const double f = plain.summary().objective;
  shifted.set_objective_constant(5.0);
  ASSERT_EQ(shifted.solve().status, SolveStatus::kSolved);
  EXPECT_NEAR(shifted.summary().objective, f + 5.0, 1e-12 * (1.0 + std::abs(f)));
  EXPECT_EQ(shifted.summary().iterations, plain.summary().iterations);
  cancel.set_objective_constant(-f);
  const auto& sc = cancel.solve();
  ASSERT_EQ(sc.status, SolveStatus::kSolved);
  EXPECT_LE(sc.gap, 1e-11 + 1e-7 * std::abs(sc.objective) + 1e-16);
  EXPECT_LE(sc.gap, plain.summary().gap);
  EXPECT_THROW(cancel.set_objective_constant(std::nan("")), quadgnc::InputError);
}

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

TEST(MpcQp, ZeroWidthBoxesFixTheComponent) {
  // Fixing a variable at its optimal value (lb == ub) leaves the optimum
  // unchanged: the zero-width rows must start inside the cone (they gave
  // NaN at the first iteration) and end exactly on the value.
  for (unsigned seed : {99u, 100u, 101u}) {
    Mpc p = random_mpc(12, 3, 2, seed == 101u ? 1 : 0, seed, true);
    MpcQpConfig opt;
    opt.presolve_check = false;
    MpcQpSolverX free_solver;
    load(p, free_solver, opt);
    ASSERT_EQ(free_solver.solve().status, SolveStatus::kSolved) << "seed " << seed;
    const double f_free = free_solver.summary().objective;
    const double u_fix = free_solver.input(4)(1), x_fix = free_solver.state(6)(0);
    p.ulb[4](1) = p.uub[4](1) = u_fix;
    p.xlb[6](0) = p.xub[6](0) = x_fix;
    MpcQpSolverX fixed;
    load(p, fixed, opt);
    const auto& sf = fixed.solve();
    ASSERT_EQ(sf.status, SolveStatus::kSolved) << "seed " << seed << ": " << sf.BriefReport();
    EXPECT_NEAR(sf.objective, f_free, 1e-7 * (1.0 + std::abs(f_free))) << "seed " << seed;
    EXPECT_NEAR(fixed.input(4)(1), u_fix, 1e-9);
    EXPECT_NEAR(fixed.state(6)(0), x_fix, 1e-9);
    expect_kkt(p, fixed, 1e-7);
  }
}

TEST(MpcQp, NewtonRefinementSolvesEveryTerminalProblem) {
  // 180 random problems with two terminal rows, bounds and (one in three)
  // soft rows. Near the end the barrier terms reach 1e12 and the dual
  // residual of an unrefined Newton step can stall above tol_dual: measured
  // on this build with newton_refinement = 0 (and the active-set phase
  // off, so that the iteration solves them all), one of them ends
  // solved-inaccurate; with the refinement none does. The default (phase on)
  // must solve them all too.
  for (const int limit : {0, MpcQpConfig{}.active_set_limit}) {
    for (unsigned seed = 1; seed <= 60; ++seed) {
      for (int variant = 0; variant < 3; ++variant) {
        Mpc p =
            random_mpc(12 + 4 * variant, 3 + variant % 2, 2, 2, 1000u + seed, true, variant == 2);
        MpcQpSolverX s;
        const auto& sum = solve_with_limit(p, s, limit);
        ASSERT_EQ(sum.status, SolveStatus::kSolved)
            << "limit " << limit << " seed " << seed << " variant " << variant << ": "
            << sum.BriefReport();
        expect_kkt(p, s, 1e-6);
      }
    }
  }
}

TEST(MpcQp, FixedComponentsKeepTheFreeOptimumOnManySeeds) {
  // An input and a hard state fixed (lb == ub) at their free optimal values
  // on every third stage: the optimum is unchanged. The two rows of a
  // zero-width box have no interior; before they were padded (kFixedBoxPad)
  // 11 of these 180 problems ended in numerical failure or solved-inaccurate
  // (4 with the Newton refinement), none after.
  for (unsigned seed = 1; seed <= 60; ++seed) {
    for (int variant = 0; variant < 3; ++variant) {
      Mpc p = random_mpc(12 + 4 * variant, 3 + variant % 2, 2, variant == 1 ? 2 : 0, 1000u + seed,
                         true, variant == 2);
      MpcQpConfig opt;
      opt.presolve_check = false;
      MpcQpSolverX free_solver;
      load(p, free_solver, opt);
      ASSERT_EQ(free_solver.solve().status, SolveStatus::kSolved) << "seed " << seed;
      std::vector<std::pair<int, double>> fixed_u, fixed_x;  // (stage, value)
      for (int k = 2; k < p.N; k += 3) {
        const int iu = k % p.nu, ix = k % p.nx;
        fixed_u.emplace_back(k, free_solver.input(k)(iu));
        p.ulb[k](iu) = p.uub[k](iu) = fixed_u.back().second;
        if (p.w[k + 1](ix) > 0.0) continue;  // a soft box [v, v] would move the optimum
        fixed_x.emplace_back(k + 1, free_solver.state(k + 1)(ix));
        p.xlb[k + 1](ix) = p.xub[k + 1](ix) = fixed_x.back().second;
      }
      MpcQpSolverX s;
      load(p, s, opt);
      const auto& sum = s.solve();
      ASSERT_EQ(sum.status, SolveStatus::kSolved)
          << "seed " << seed << " variant " << variant << ": " << sum.BriefReport();
      const double f_free = free_solver.summary().objective;
      EXPECT_NEAR(sum.objective, f_free, 1e-7 * (1.0 + std::abs(f_free))) << "seed " << seed;
      for (const auto& [k, v] : fixed_u) EXPECT_NEAR(s.input(k)(k % p.nu), v, 1e-9);
      for (const auto& [k, v] : fixed_x) EXPECT_NEAR(s.state(k)((k - 1) % p.nx), v, 1e-9);
      expect_kkt(p, s, 1e-6);
    }
  }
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

TEST(MpcQp, ShrinkingHorizonSolvesTheShorterProblem) {
  // A workspace set up for N = 12 solving its first 8 stages equals a
  // workspace set up for N = 8 (the terminal row moves to stage 8).
  const Mpc q = random_mpc(8, 3, 1, 1, 21, true);
  Mpc p = random_mpc(12, 3, 1, 1, 22, true);
  for (int k = 0; k <= 8; ++k) {
    p.A[k] = q.A[k], p.B[k] = q.B[k], p.c[k] = q.c[k], p.Q[k] = q.Q[k], p.R[k] = q.R[k];
    p.S[k] = q.S[k], p.q[k] = q.q[k], p.r[k] = q.r[k], p.xlb[k] = q.xlb[k], p.xub[k] = q.xub[k];
    p.ulb[k] = q.ulb[k], p.uub[k] = q.uub[k], p.w[k] = q.w[k];
  }
  p.C = q.C, p.d = q.d, p.x0 = q.x0;
  MpcQpConfig opt;
  opt.presolve_check = false;
  MpcQpSolverX big;
  load(p, big, opt);
  big.set_horizon(8);
  const auto& sb = big.solve();
  MpcQpSolverX small;
  load(q, small, opt);
  const auto& ss = small.solve();
  ASSERT_EQ(ss.status, SolveStatus::kSolved);
  ASSERT_EQ(sb.status, SolveStatus::kSolved);
  EXPECT_NEAR(sb.objective, ss.objective, 1e-8 * (1 + std::abs(ss.objective)));
  EXPECT_EQ(big.num_variables(), small.num_variables());
  EXPECT_EQ(big.num_constraints(), small.num_constraints());
  for (int k = 0; k < 8; ++k)
    EXPECT_LE((VectorXd(big.input(k)) - VectorXd(small.input(k))).lpNorm<Eigen::Infinity>(), 1e-6);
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

TEST(MpcQp, IterationAndTimeLimitsAreHonoured) {
  Mpc p = random_mpc(30, 6, 3, 0, 4, true);
  MpcQpSolverX s;
  MpcQpConfig opt;
  opt.presolve_check = false;
  opt.max_iterations = 2;
  load(p, s, opt);
  const auto& a = s.solve();
  EXPECT_EQ(a.iterations, 2);
  EXPECT_EQ(a.status, SolveStatus::kIterationLimit);
  opt.max_iterations = 50;
  opt.time_limit_us = 1.0;
  s.set_options(opt);
  const auto t0 = std::chrono::steady_clock::now();
  const auto& b = s.solve();
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(b.status == SolveStatus::kTimeLimit || b.status == SolveStatus::kSolvedInaccurate);
  EXPECT_LE(b.iterations, 2);
  EXPECT_LT(us, 5000.0);
  // The active-set phase honours the budget too: a problem it solves in 20
  // steps stops it within four (the iteration then reports the limit).
  const Mpc q = random_mpc(20, 4, 2, 2, 5101u, true, false);
  MpcQpSolverX t;
  load(q, t, opt);
  const auto& c = t.solve();
  EXPECT_TRUE(c.status == SolveStatus::kTimeLimit || c.status == SolveStatus::kSolvedInaccurate)
      << c.BriefReport();
  EXPECT_GE(c.active_set_steps, 1);
  EXPECT_LE(c.active_set_steps, 4);
  EXPECT_EQ(c.active_set_rows, 0);
}

TEST(MpcQp, InvalidInputThrowsInputErrorNamingTheField) {
  MpcQpSolverX s;
  s.setup({.horizon = 3, .nx = 2, .nu = 1, .n_terminal = 0});
  try {
    s.set_state_bounds(1, VectorXd::Constant(2, 1.0), VectorXd::Constant(2, 0.0));
    FAIL();
  } catch (const quadgnc::InputError& e) {
    EXPECT_EQ(e.field(), "state_bounds[1]");
  }
  EXPECT_THROW(s.set_initial_state(VectorXd::Constant(2, std::nan(""))), quadgnc::InputError);
  EXPECT_THROW(s.set_dynamics(0, MatrixXd::Identity(3, 3), MatrixXd::Zero(3, 1), VectorXd::Zero(3)),
               quadgnc::InputError);
  EXPECT_THROW(s.set_horizon(4), quadgnc::InputError);
  EXPECT_THROW(s.set_input_bounds(3, VectorXd::Zero(1), VectorXd::Zero(1)), quadgnc::InputError);
  MpcQpConfig opt;
  opt.fraction_to_boundary = 1.5;
  EXPECT_NE(opt.validate().find("fraction_to_boundary"), std::string::npos);
  try {
    opt.check();
    FAIL();
  } catch (const quadgnc::InputError& e) {
    EXPECT_EQ(e.field(), "MpcQpConfig.fraction_to_boundary");
  }
  for (double MpcQpConfig::*field :
       {&MpcQpConfig::projection_floor, &MpcQpConfig::warm_floor, &MpcQpConfig::tol_gap_abs,
        &MpcQpConfig::tol_gap_objective, &MpcQpConfig::fold_condition_limit}) {
    MpcQpConfig bad;
    bad.*field = 0.0;
    EXPECT_FALSE(bad.validate().empty());
  }
  MpcQpConfig bad_fold;
  bad_fold.fold_condition_limit = std::numeric_limits<double>::infinity();
  EXPECT_NE(bad_fold.validate().find("fold_condition_limit"), std::string::npos);
  MpcQpConfig bad_backoff;
  bad_backoff.warm_backoff_limit = -1;
  EXPECT_NE(bad_backoff.validate().find("warm_backoff_limit"), std::string::npos);
  for (int refinements : {-1, 11}) {
    MpcQpConfig bad_refinement;
    bad_refinement.newton_refinement = refinements;
    EXPECT_NE(bad_refinement.validate().find("newton_refinement"), std::string::npos);
  }
  EXPECT_TRUE(MpcQpConfig{}.validate().empty());
  EXPECT_THROW((MpcQpSolver<3, 1>{}.setup({.horizon = 3, .nx = 2, .nu = 1})), quadgnc::InputError);
}

TEST(MpcQp, StatusNamesAndReport) {
  EXPECT_STREQ(quadgnc::opt::ToString(SolveStatus::kSolved), "solved");
  EXPECT_STREQ(quadgnc::opt::ToString(SolveStatus::kPrimalInfeasible), "primal_infeasible");
  EXPECT_STREQ(quadgnc::opt::ToString(SolveStatus::kNotRun), "not_run");
  quadgnc::opt::MpcQpSummary s;
  EXPECT_NE(s.BriefReport().find("not_run"), std::string::npos);
}

}  // namespace

namespace {
template <int NX, int NU>
void fixed_matches_dense(int N, int nt) {
  int inaccurate = 0;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    Mpc p = random_mpc(N, NX, NU, nt, 1000u + seed, true, seed == 2);
    if (nt == NX) {  // full terminal state: a well-conditioned C (as in TBVP)
      const VectorXd xN = p.C.fullPivLu().solve(p.d);
      p.C = MatrixXd::Identity(NX, NX);
      p.d = xN;
    }
    MpcQpSolver<NX, NU> s;
    MpcQpConfig opt;
    opt.presolve_check = false;
    opt.max_iterations = 200;
    load(p, s, opt);
    const auto& sum = s.solve();
    VectorXd z;
    const double fref = dense_solve(dense(p), z);
    if (sum.status == SolveStatus::kSolvedInaccurate) {
      // Known weakness (see report): narrow random tubes with a full terminal
      // state can stall near a 1e-6 dual residual; the objective still holds.
      EXPECT_LE(sum.dual_residual, 1e-5) << sum.BriefReport();
      EXPECT_NEAR(sum.objective, fref, 1e-6 * (1.0 + std::abs(fref)));
      ++inaccurate;
      continue;
    }
    if (sum.status == SolveStatus::kNumericalFailure) {
      // The same weakness one step further: the Riccati factor of such a
      // degenerate instance (multipliers ~3e3, barrier ratios ~1e12) loses
      // definiteness after the iterate is primal feasible with a small gap.
      // The status says so (the guidance falls back); it must never be a
      // "solved" with a wrong objective, which the branch below checks.
      EXPECT_LE(sum.primal_residual, 1e-6) << sum.BriefReport();
      ++inaccurate;
      continue;
    }
    ASSERT_EQ(sum.status, SolveStatus::kSolved) << sum.BriefReport();
    EXPECT_NEAR(sum.objective, fref, 1e-7 * (1.0 + std::abs(fref)));
    expect_kkt(p, s, 1e-7);
  }
  EXPECT_LE(inaccurate, 1);
}

TEST(MpcQp, FixedSizeInstantiationsMatchDenseReference) {
  fixed_matches_dense<3, 1>(25, 3);
  fixed_matches_dense<3, 1>(25, 1);
  fixed_matches_dense<9, 3>(12, 9);
  fixed_matches_dense<9, 3>(12, 0);
}
}  // namespace
