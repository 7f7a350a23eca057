#include "quadgnc/guidance/polynomial.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>

#include "quadgnc/error.hpp"
#include "support/allocation_counter.hpp"

namespace qg = quadgnc::guidance;
using Eigen::Vector3d;

namespace {

qg::PolynomialProblem thesis_problem() {
  qg::PolynomialProblem p;
  p.target_position_m = Vector3d(10.0, 10.0, 10.0);
  return p;
}

// Acceleration of the profile from the coefficients alone (closed form,
// independent of A(t)): a(t) = a0 + j0 t + sum C_i t^{i+2} / ((i+1)(i+2)).
double accel_closed_form(const qg::AxisInitial& x0, const qg::Vector5d& c, double t) {
  double a = x0.acceleration_mps2 + x0.jerk_mps3 * t;
  for (int i = 0; i < 5; ++i) a += c(i) * std::pow(t, i + 2) / ((i + 1.0) * (i + 2.0));
  return a;
}

}  // namespace

TEST(PolynomialGuidance, ReproducesThesisOptimum) {
  const qg::PolynomialPlan plan = qg::plan_polynomial(thesis_problem(), {});
  qg::Vector5d expected;
  expected << 1.68, -2.688, 1.008, -0.1344, 0.00588;
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(plan.axis(i).t_f_s, 10.0);
    EXPECT_EQ(plan.time_search(i), qg::TimeSearchResult::kAtMax);
    for (int k = 0; k < 5; ++k)
      EXPECT_NEAR(plan.axis(i).coefficients(k), expected(k), 1e-12 * (1.0 + std::abs(expected(k))))
          << "axis " << i << " C" << k;
  }
  // Per-axis option gives the same answer here (all axes alike).
  qg::PolynomialConfig o;
  o.per_axis_time = true;
  const qg::PolynomialPlan per = qg::plan_polynomial(thesis_problem(), o);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(per.axis(i).t_f_s, 10.0);
}

TEST(PolynomialGuidance, Eq67EqualsInverseOfA) {
  const qg::AxisInitial x0{1.5, -0.7, 0.4, 0.2};
  const qg::AxisFinal xf{-3.0, 0.5, -0.1};
  for (double t : {0.3, 1.0, 2.5, 7.0, 10.0, 30.0}) {
    const qg::AxisSolution s = qg::solve_axis(x0, xf, t);
    const qg::Vector5d b = qg::final_state(xf) - qg::free_evolution(x0, t);
    const qg::Matrix5d a = qg::polynomial_A(t);
    const qg::Vector5d c_inv = a.fullPivLu().solve(b);
    for (int k = 0; k < 5; ++k)
      EXPECT_NEAR(s.coefficients(k), c_inv(k), 1e-8 * (1.0 + std::abs(c_inv(k)))) << "t=" << t;
    // Eq. 6.7 evaluated literally with the un-normalised matrices (well
    // conditioned enough at moderate t).
    if (t <= 10.0) {
      const qg::Matrix5d sm = qg::polynomial_S(t);
      const qg::Matrix5d si_at = sm.ldlt().solve(a.transpose());
      const qg::Vector5d c67 = si_at * (a * si_at).fullPivLu().solve(b);
      for (int k = 0; k < 5; ++k)
        EXPECT_NEAR(s.coefficients(k), c67(k), 1e-6 * (1.0 + std::abs(c67(k)))) << "t=" << t;
      EXPECT_NEAR(s.cost, s.coefficients.dot(sm * s.coefficients), 1e-9 * (1.0 + s.cost));
    }
  }
}

TEST(PolynomialGuidance, MatricesMatchThesisEntries) {
  const double t = 2.0;
  const qg::Matrix5d a = qg::polynomial_A(t);
  EXPECT_DOUBLE_EQ(a(0, 4), std::pow(t, 4));
  EXPECT_DOUBLE_EQ(a(1, 4), std::pow(t, 5) / 5.0);
  EXPECT_DOUBLE_EQ(a(2, 2), std::pow(t, 4) / 12.0);
  EXPECT_DOUBLE_EQ(a(3, 4), std::pow(t, 7) / 210.0);
  EXPECT_DOUBLE_EQ(a(4, 3), std::pow(t, 7) / 840.0);
  EXPECT_DOUBLE_EQ(a(4, 4), std::pow(t, 8) / 1680.0);
  const qg::Matrix5d s = qg::polynomial_S(t);
  EXPECT_DOUBLE_EQ(s(2, 3), std::pow(t, 6) / 6.0);
  EXPECT_DOUBLE_EQ(s(4, 4), std::pow(t, 9) / 9.0);
}

TEST(PolynomialGuidance, CostIsIntegralOfSnapSquared) {
  const qg::AxisInitial x0{0.0, 1.0, -0.5, 0.3};
  const qg::AxisFinal xf{4.0, 0.0, 0.0};
  const qg::AxisSolution s = qg::solve_axis(x0, xf, 3.7);
  // Composite Simpson, 2000 intervals (exact for polynomials up to degree 3
  // per panel; alpha^2 has degree 8, error ~ h^4).
  const int n = 2000;
  const double h = s.t_f_s / n;
  double sum = 0.0;
  for (int k = 0; k <= n; ++k) {
    const double t = k * h;
    double alpha = 0.0;
    for (int i = 4; i >= 0; --i) alpha = alpha * t + s.coefficients(i);
    const double w = (k == 0 || k == n) ? 1.0 : (k % 2 == 1 ? 4.0 : 2.0);
    sum += w * alpha * alpha;
  }
  sum *= h / 3.0;
  EXPECT_NEAR(s.cost, sum, 1e-8 * s.cost);
}

TEST(PolynomialGuidance, CostDecreasesOnThesisInterval) {
  const qg::AxisInitial x0{};
  const qg::AxisFinal xf{10.0, 0.0, 0.0};
  double prev = qg::solve_axis(x0, xf, 1.0).cost;
  for (double t = 1.01; t <= 10.0 + 1e-12; t += 0.01) {
    const double c = qg::solve_axis(x0, xf, t).cost;
    EXPECT_LT(c, prev) << "t=" << t;
    prev = c;
  }
  // Rest-to-rest scaling: J_E = c * dx^2 / t_f^7.
  const double j1 = qg::solve_axis(x0, xf, 2.0).cost;
  const double j2 = qg::solve_axis(x0, xf, 4.0).cost;
  EXPECT_NEAR(j1 / j2, std::pow(2.0, 7), 1e-9 * std::pow(2.0, 7));
}

TEST(PolynomialGuidance, MeetsAllFiveBoundaryConditions) {
  const qg::AxisInitial x0{-2.0, 1.2, 0.8, -0.4};
  const qg::AxisFinal xf{5.0, -0.3, 0.2};
  for (double tf : {0.8, 3.0, 9.5}) {
    const qg::AxisSolution s = qg::solve_axis(x0, xf, tf);
    const qg::Vector5d x = qg::free_evolution(x0, tf) + qg::polynomial_A(tf) * s.coefficients;
    const qg::Vector5d err = x - qg::final_state(xf);
    EXPECT_LT(err.cwiseAbs().maxCoeff(), 1e-9) << "t_f=" << tf << " err " << err.transpose();
    // Initial state reproduced (snap(0) = C0 is free, the rest must match).
    const qg::Vector5d x_start = qg::evaluate_axis(x0, xf, s, 0.0);
    EXPECT_NEAR(x_start(1), x0.jerk_mps3, 1e-15);
    EXPECT_NEAR(x_start(2), x0.acceleration_mps2, 1e-15);
    EXPECT_NEAR(x_start(3), x0.velocity_mps, 1e-15);
    EXPECT_NEAR(x_start(4), x0.position_m, 1e-15);
  }
}

TEST(PolynomialGuidance, ProfileStatesAreDerivativesOfEachOther) {
  qg::PolynomialProblem p;
  p.position_m = Vector3d(1.0, -2.0, 0.5);
  p.velocity_mps = Vector3d(0.5, 0.0, -0.2);
  p.acceleration_mps2 = Vector3d(0.1, 0.3, 0.0);
  p.target_position_m = Vector3d(8.0, 3.0, 6.0);
  const qg::PolynomialPlan plan = qg::plan_polynomial(p, {});
  const double h = 1e-4;
  for (double t = 0.2; t < plan.duration_s() - 0.2; t += 0.37) {
    const auto m = plan.sample(t - h);
    const auto c = plan.sample(t);
    const auto q = plan.sample(t + h);
    EXPECT_LT(((q.p_local - m.p_local) / (2 * h) - c.v_local).norm(), 1e-6);
    EXPECT_LT(((q.v_local - m.v_local) / (2 * h) - c.a_local).norm(), 1e-6);
    EXPECT_LT(((q.a_local - m.a_local) / (2 * h) - c.jerk_local).norm(), 1e-6);
    EXPECT_LT(((q.jerk_local - m.jerk_local) / (2 * h) - c.snap_local).norm(), 1e-6);
  }
}

TEST(PolynomialGuidance, HoldsFinalStateAfterArrival) {
  const qg::PolynomialPlan plan = qg::plan_polynomial(thesis_problem(), {});
  for (double t : {10.0, 10.5, 25.0}) {
    const auto s = plan.sample(t);
    EXPECT_EQ(s.p_local, Vector3d(10, 10, 10));
    EXPECT_EQ(s.v_local, Vector3d::Zero());
    EXPECT_EQ(s.a_local, Vector3d::Zero());
    EXPECT_EQ(s.jerk_local, Vector3d::Zero());
    EXPECT_EQ(s.snap_local, Vector3d::Zero());
  }
  // Continuity at t_f.
  const auto before = plan.sample(10.0 - 1e-9);
  EXPECT_LT((before.p_local - Vector3d(10, 10, 10)).norm(), 1e-9);
  EXPECT_LT(before.v_local.norm(), 1e-9);
  const auto prof = plan.sample_profile(0.1);
  ASSERT_EQ(prof.size(), 101u);
  EXPECT_EQ(prof[50].p_local, plan.sample(5.0).p_local);
  EXPECT_EQ(prof[50].v_local, plan.sample(5.0).v_local);
  EXPECT_EQ(prof.back().p_local, plan.sample(10.0).p_local);
}

namespace {
// Cases with an interior (local) minimum of J_E(t_f) on [1, 1.9] s: moving
// fast towards a close target (x: 3 m/s, 2 m away, minimum near 1.6 s;
// z: 2 m/s, 1.5 m away, minimum near 1.8 s). J_E has a local maximum near
// 1.8-2.0 s and decreases again after it.
qg::PolynomialProblem interior_problem() {
  qg::PolynomialProblem p;
  p.velocity_mps = Vector3d(3.0, 0.0, 2.0);
  p.target_position_m = Vector3d(2.0, 0.0, 1.5);
  return p;
}
double dense_argmin(const std::function<double(double)>& f, double lo, double hi, int n,
                    double* fmin) {
  double best_t = lo;
  double best = f(lo);
  for (int k = 1; k <= n; ++k) {
    const double t = lo + (hi - lo) * k / n;
    const double v = f(t);
    if (v < best) {
      best = v;
      best_t = t;
    }
  }
  *fmin = best;
  return best_t;
}
}  // namespace

TEST(PolynomialGuidance, RefinementFindsInteriorMinimum) {
  const qg::PolynomialProblem p = interior_problem();
  qg::PolynomialConfig o;
  o.t_min_s = 1.0;
  o.t_max_s = 1.9;
  o.per_axis_time = true;
  o.grid_points = 4;  // deliberately coarse (1.0, 1.3, 1.6, 1.9): the grid alone is off
  const qg::PolynomialPlan plan = qg::plan_polynomial(p, o);
  const qg::AxisInitial x0{0.0, 3.0, 0.0, 0.0};
  const qg::AxisFinal xf{2.0, 0.0, 0.0};
  auto f = [&](double t) { return qg::solve_axis(x0, xf, t).cost; };
  double fmin = 0.0;
  const double t_dense = dense_argmin(f, o.t_min_s, o.t_max_s, 200000, &fmin);
  ASSERT_GT(t_dense, o.t_min_s + 0.1);
  ASSERT_LT(t_dense, o.t_max_s - 0.1);
  EXPECT_EQ(plan.time_search(0), qg::TimeSearchResult::kInterior);
  EXPECT_NEAR(plan.axis(0).t_f_s, t_dense, 1e-3);
  EXPECT_LE(plan.axis(0).cost, fmin * (1.0 + 1e-12));
  // Stationarity: the refined point is a minimum to first order.
  const double t = plan.axis(0).t_f_s;
  EXPECT_GE(f(t + 1e-4), plan.axis(0).cost);
  EXPECT_GE(f(t - 1e-4), plan.axis(0).cost);
  // The zero-motion y axis costs nothing for any t_f.
  EXPECT_EQ(plan.axis(1).cost, 0.0);
}

TEST(PolynomialGuidance, CommonTimeMinimisesSumOfCosts) {
  const qg::PolynomialProblem p = interior_problem();
  qg::PolynomialConfig o;
  o.t_min_s = 1.0;
  o.t_max_s = 1.9;
  const qg::PolynomialPlan common = qg::plan_polynomial(p, o);
  o.per_axis_time = true;
  const qg::PolynomialPlan per = qg::plan_polynomial(p, o);
  const double t = common.axis(0).t_f_s;
  EXPECT_EQ(common.axis(1).t_f_s, t);
  EXPECT_EQ(common.axis(2).t_f_s, t);
  EXPECT_LE(per.total_cost(), common.total_cost());  // more freedom, never worse
  EXPECT_NE(per.axis(0).t_f_s, per.axis(2).t_f_s);
  auto sum = [&](double tf) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i)
      s += qg::solve_axis({p.position_m(i), p.velocity_mps(i), p.acceleration_mps2(i), 0.0},
                          {p.target_position_m(i), 0.0, 0.0}, tf)
               .cost;
    return s;
  };
  double fmin = 0.0;
  const double t_dense = dense_argmin(sum, o.t_min_s, o.t_max_s, 100000, &fmin);
  EXPECT_NEAR(t, t_dense, 2e-3);
  EXPECT_LE(common.total_cost(), fmin * (1.0 + 1e-12));
}

TEST(PolynomialGuidance, RejectsBadTimeBoundsAndNaN) {
  auto field_of = [](const qg::PolynomialProblem& p, const qg::PolynomialConfig& o) {
    try {
      (void)qg::plan_polynomial(p, o);
    } catch (const quadgnc::InputError& e) {
      return e.field();
    }
    return std::string("<none>");
  };
  qg::PolynomialConfig o;
  o.t_min_s = 0.0;
  EXPECT_EQ(field_of(thesis_problem(), o), "options.t_min_s");
  o.t_min_s = -1.0;
  EXPECT_EQ(field_of(thesis_problem(), o), "options.t_min_s");
  o.t_min_s = 5.0;
  o.t_max_s = 4.0;
  EXPECT_EQ(field_of(thesis_problem(), o), "options.t_max_s");
  o = {};
  o.t_max_s = std::nan("");
  EXPECT_EQ(field_of(thesis_problem(), o), "options.t_max_s");
  o = {};
  qg::PolynomialProblem p = thesis_problem();
  p.target_position_m.y() = std::nan("");
  EXPECT_EQ(field_of(p, o), "problem.target_position_m");
  p = thesis_problem();
  p.velocity_mps.x() = INFINITY;
  EXPECT_EQ(field_of(p, o), "problem.velocity_mps");
  EXPECT_THROW((void)qg::solve_axis({}, {}, 0.0), quadgnc::InputError);
  // t_min == t_max is a fixed final time, accepted.
  o.t_min_s = o.t_max_s = 4.0;
  EXPECT_DOUBLE_EQ(qg::plan_polynomial(thesis_problem(), o).axis(0).t_f_s, 4.0);
}

TEST(PolynomialEnvelope, ReportsPeaksOfThesisProfile) {
  const qg::PolynomialPlan plan = qg::plan_polynomial(thesis_problem(), {});
  qg::PolynomialBounds b;
  b.mass_kg = 1.49;
  const qg::PolynomialEnvelope e = qg::check_envelope(plan, b);
  // Independent peak from the closed-form acceleration on a 10 us grid.
  double amax = 0.0;
  double amin = 0.0;
  const qg::AxisInitial x0{};
  for (double t = 0.0; t <= 10.0; t += 1e-5) {
    const double a = accel_closed_form(x0, plan.axis(0).coefficients, t);
    amax = std::max(amax, a);
    amin = std::min(amin, a);
  }
  EXPECT_NEAR(e.accel_max_mps2.x(), amax, 1e-6);
  EXPECT_NEAR(e.accel_min_mps2.z(), amin, 1e-6);
  EXPECT_NEAR(e.peak_accel_norm_mps2, std::sqrt(3.0) * std::max(amax, -amin), 1e-5);
  // Equal axes: tilt = atan(sqrt(2) a / (a + g)), largest at the largest a.
  const double g = 9.81;
  const double tilt = std::max(std::atan2(std::sqrt(2.0) * amax, amax + g),
                               std::atan2(-std::sqrt(2.0) * amin, amin + g));
  EXPECT_NEAR(e.peak_tilt_deg, tilt * 180.0 / M_PI, 1e-4);
  EXPECT_NEAR(e.peak_thrust_N, 1.49 * std::sqrt(2 * amax * amax + (amax + g) * (amax + g)), 1e-5);
  EXPECT_TRUE(e.within_bounds);  // nothing bounded
  EXPECT_EQ(e.max_guidance_violation, 0.0);
  // Peak speed from the closed-form velocity sum C_i t^{i+3}/((i+1)(i+2)(i+3)).
  double vmax = 0.0;
  for (double t = 0.0; t <= 10.0; t += 1e-5) {
    double v = 0.0;
    for (int i = 0; i < 5; ++i)
      v += plan.axis(0).coefficients(i) * std::pow(t, i + 3) / ((i + 1.0) * (i + 2.0) * (i + 3.0));
    vmax = std::max(vmax, std::abs(v));
  }
  EXPECT_NEAR(e.peak_velocity_abs_mps, vmax, 1e-6);
  EXPECT_NEAR(e.min_z_m, 0.0, 1e-12);
}

TEST(PolynomialEnvelope, FlagsEachBrokenBound) {
  const qg::PolynomialPlan plan = qg::plan_polynomial(thesis_problem(), {});
  qg::PolynomialBounds loose;
  loose.mass_kg = 1.49;
  const qg::PolynomialEnvelope e0 = qg::check_envelope(plan, loose);

  qg::PolynomialBounds b = loose;
  b.accel_max_mps2 = Vector3d::Constant(0.9 * e0.accel_max_mps2.x());
  b.accel_min_mps2 = Vector3d::Constant(-10.0);
  b.accel_step_max_mps2 = 0.5 * e0.peak_accel_step_mps2;
  b.velocity_max_mps = e0.peak_velocity_abs_mps - 0.1;
  b.tilt_max_rad = 0.5 * e0.peak_tilt_deg * M_PI / 180.0;
  b.thrust_max_N = e0.peak_thrust_N - 0.2;
  b.z_min_m = 0.5;  // starts at z = 0
  const qg::PolynomialEnvelope e = qg::check_envelope(plan, b);
  EXPECT_FALSE(e.within_bounds);
  EXPECT_FALSE(e.accel.ok);
  EXPECT_NEAR(e.accel.excess, 0.1 * e0.accel_max_mps2.x(), 1e-9);
  EXPECT_FALSE(e.accel_step.ok);
  EXPECT_NEAR(e.accel_step.excess, 0.5 * e0.peak_accel_step_mps2, 1e-12);
  EXPECT_FALSE(e.velocity.ok);
  EXPECT_NEAR(e.velocity.excess, 0.1, 1e-9);
  EXPECT_FALSE(e.tilt.ok);
  EXPECT_NEAR(e.tilt.excess, 0.5 * e0.peak_tilt_deg, 1e-9);
  EXPECT_FALSE(e.thrust.ok);
  EXPECT_NEAR(e.thrust.excess, 0.2, 1e-9);
  EXPECT_FALSE(e.z_min.ok);
  EXPECT_NEAR(e.z_min.excess, 0.5, 1e-12);
  EXPECT_NEAR(e.max_guidance_violation, 0.5, 1e-12);  // the largest: z

  // Step check at Ts: per-sample change ~ max|jerk| Ts.
  double jmax = 0.0;
  for (double t = 0.0; t <= 10.0; t += 1e-3)
    jmax = std::max(jmax, plan.sample(t).jerk_local.cwiseAbs().maxCoeff());
  EXPECT_LE(e0.peak_accel_step_mps2, jmax * 0.1 + 1e-12);
  EXPECT_GE(e0.peak_accel_step_mps2, 0.9 * jmax * 0.1);
}

TEST(PolynomialEnvelope, DetectsUndershootBelowGround) {
  qg::PolynomialProblem p;
  p.position_m = Vector3d(0, 0, 1.0);
  p.velocity_mps = Vector3d(0, 0, -3.0);
  p.target_position_m = Vector3d(0, 0, 0.2);
  qg::PolynomialConfig o;
  o.t_min_s = o.t_max_s = 3.0;
  const qg::PolynomialPlan plan = qg::plan_polynomial(p, o);
  qg::PolynomialBounds b;
  b.z_min_m = 0.0;
  const qg::PolynomialEnvelope e = qg::check_envelope(plan, b);
  EXPECT_LT(e.min_z_m, 0.0);
  EXPECT_FALSE(e.z_min.ok);
  EXPECT_NEAR(e.z_min.excess, -e.min_z_m, 1e-12);
}

TEST(PolynomialGuidance, SamplingIsAllocationFree) {
  const qg::PolynomialPlan plan = qg::plan_polynomial(thesis_problem(), {});
  quadgnc::test::AllocationScope scope;
  double sum = 0.0;
  for (int k = 0; k < 2000; ++k) sum += plan.sample(0.01 * k).p_local.sum();
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(sum, 0.0);
}
