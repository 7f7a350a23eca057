#include "quadgnc/guidance/polynomial.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {
namespace {

constexpr double kFactorial[9] = {1, 1, 2, 6, 24, 120, 720, 5040, 40320};

void require_finite(double v, const char* field) {
  if (!std::isfinite(v)) throw InputError(field, "must be finite (got " + std::to_string(v) + ")");
}
void require_finite(const Eigen::Vector3d& v, const char* field) {
  if (!v.allFinite()) throw InputError(field, "must be finite in every component");
}

// K = S(1)^-1 A(1)^T (A(1) S(1)^-1 A(1)^T)^-1: eq. 6.7 in normalised time.
const Matrix5d& normalised_gain() {
  static const Matrix5d k = [] {
    const Matrix5d a1 = polynomial_A(1.0);
    const Eigen::LDLT<Matrix5d> s1(polynomial_S(1.0));
    const Matrix5d s_inv_at = s1.solve(a1.transpose());
    const Matrix5d m = a1 * s_inv_at;
    return Matrix5d(s_inv_at * m.fullPivLu().inverse());
  }();
  return k;
}

const Matrix5d& s_one() {
  static const Matrix5d s = polynomial_S(1.0);
  return s;
}

Vector5d powers(double t) {
  Vector5d d;
  d(0) = 1.0;
  for (int i = 1; i < 5; ++i) d(i) = d(i - 1) * t;
  return d;
}

double axis_cost_at(const AxisInitial& x0, const AxisFinal& xf, double t) {
  return solve_axis(x0, xf, t).cost;
}

// Golden-section minimisation of f on [a, b]; returns (t, f(t)).
template <class F>
std::pair<double, double> golden(F&& f, double a, double b, double tol) {
  const double r = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - r * (b - a);
  double d = a + r * (b - a);
  double fc = f(c);
  double fd = f(d);
  for (int it = 0; it < 200 && (b - a) > tol; ++it) {
    if (fc <= fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - r * (b - a);
      fc = f(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + r * (b - a);
      fd = f(d);
    }
  }
  return fc <= fd ? std::make_pair(c, fc) : std::make_pair(d, fd);
}

// Coarse grid then golden section on the interval(s) next to the best grid
// point, then the better of (refined, grid end points).
template <class F>
std::pair<double, TimeSearchResult> search_time(F&& f, const PolynomialConfig& o) {
  const int n = o.grid_points;
  const double lo = o.t_min_s;
  const double hi = o.t_max_s;
  if (hi - lo <= 0.0) return {lo, TimeSearchResult::kAtMin};
  const double h = (hi - lo) / (n - 1);
  int best = 0;
  double fbest = f(lo);
  for (int i = 1; i < n; ++i) {
    const double fi = f(lo + h * i);
    if (fi < fbest) {
      fbest = fi;
      best = i;
    }
  }
  const double a = lo + h * std::max(0, best - 1);
  const double b = std::min(hi, lo + h * std::min(n - 1, best + 1));
  auto [t, ft] = golden(f, a, b, o.time_tolerance_s);
  if (fbest < ft) {  // a multimodal bracket: keep the grid point
    t = lo + h * best;
    ft = fbest;
  }
  // End points are candidates in their own right (golden never evaluates
  // them); on a tie (e.g. a flat cost) the shortest time wins.
  const double f_lo = f(lo);
  const double f_hi = f(hi);
  if (f_lo <= ft && f_lo <= f_hi) return {lo, TimeSearchResult::kAtMin};
  if (f_hi <= ft) return {hi, TimeSearchResult::kAtMax};
  if (t - lo <= o.time_tolerance_s) return {lo, TimeSearchResult::kAtMin};
  if (hi - t <= o.time_tolerance_s) return {hi, TimeSearchResult::kAtMax};
  return {t, TimeSearchResult::kInterior};
}

void validate(const PolynomialProblem& p, const PolynomialConfig& o) {
  require_finite(o.t_min_s, "options.t_min_s");
  require_finite(o.t_max_s, "options.t_max_s");
  if (!(o.t_min_s > 0.0))
    throw InputError("options.t_min_s", "must be > 0 (got " + std::to_string(o.t_min_s) + ")");
  if (o.t_min_s > o.t_max_s)
    throw InputError("options.t_max_s", "must be >= t_min_s (got " + std::to_string(o.t_max_s) +
                                            " < " + std::to_string(o.t_min_s) + ")");
  if (o.grid_points < 3) throw InputError("options.grid_points", "must be >= 3");
  if (!(o.time_tolerance_s > 0.0) || !std::isfinite(o.time_tolerance_s))
    throw InputError("options.time_tolerance_s", "must be positive and finite");
  require_finite(p.position_m, "problem.position_m");
  require_finite(p.velocity_mps, "problem.velocity_mps");
  require_finite(p.acceleration_mps2, "problem.acceleration_mps2");
  require_finite(p.jerk_mps3, "problem.jerk_mps3");
  require_finite(p.target_position_m, "problem.target_position_m");
  require_finite(p.target_velocity_mps, "problem.target_velocity_mps");
  require_finite(p.target_acceleration_mps2, "problem.target_acceleration_mps2");
}

AxisInitial initial_of(const PolynomialProblem& p, int i) {
  return {p.position_m(i), p.velocity_mps(i), p.acceleration_mps2(i), p.jerk_mps3(i)};
}
AxisFinal final_of(const PolynomialProblem& p, int i) {
  return {p.target_position_m(i), p.target_velocity_mps(i), p.target_acceleration_mps2(i)};
}

}  // namespace

Matrix5d polynomial_A(double t) noexcept {
  Matrix5d a;
  for (int r = 0; r < 5; ++r)
    for (int i = 0; i < 5; ++i) a(r, i) = std::pow(t, i + r) * kFactorial[i] / kFactorial[i + r];
  return a;
}

Matrix5d polynomial_S(double t) noexcept {
  Matrix5d s;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) s(i, j) = std::pow(t, i + j + 1) / (i + j + 1);
  return s;
}

Vector5d free_evolution(const AxisInitial& x, double t) noexcept {
  Vector5d s;
  s << 0.0, x.jerk_mps3, x.acceleration_mps2 + x.jerk_mps3 * t,
      x.velocity_mps + x.acceleration_mps2 * t + x.jerk_mps3 * t * t / 2.0,
      x.position_m + x.velocity_mps * t + x.acceleration_mps2 * t * t / 2.0 +
          x.jerk_mps3 * t * t * t / 6.0;
  return s;
}

Vector5d final_state(const AxisFinal& xf) noexcept {
  Vector5d s;
  s << 0.0, 0.0, xf.acceleration_mps2, xf.velocity_mps, xf.position_m;
  return s;
}

AxisSolution solve_axis(const AxisInitial& x0, const AxisFinal& xf, double t_f) {
  if (!(t_f > 0.0) || !std::isfinite(t_f))
    throw InputError("t_f_s", "must be positive and finite (got " + std::to_string(t_f) + ")");
  const Vector5d b = final_state(xf) - free_evolution(x0, t_f);
  const Vector5d d = powers(t_f);  // D_r = D_c = diag(1, t, .., t^4)
  const Vector5d scaled_c = normalised_gain() * b.cwiseQuotient(d);  // D_c C
  AxisSolution sol;
  sol.t_f_s = t_f;
  sol.coefficients = scaled_c.cwiseQuotient(d);
  sol.cost = t_f * scaled_c.dot(s_one() * scaled_c);
  return sol;
}

Vector5d evaluate_axis(const AxisInitial& x0, const AxisFinal& xf, const AxisSolution& sol,
                       double t) noexcept {
  if (t < 0.0) t = 0.0;
  if (t >= sol.t_f_s) {
    const double dt = t - sol.t_f_s;
    Vector5d s;
    s << 0.0, 0.0, xf.acceleration_mps2, xf.velocity_mps + xf.acceleration_mps2 * dt,
        xf.position_m + xf.velocity_mps * dt + 0.5 * xf.acceleration_mps2 * dt * dt;
    return s;
  }
  return free_evolution(x0, t) + polynomial_A(t) * sol.coefficients;
}

PolynomialPlan::PolynomialPlan(const PolynomialProblem& problem,
                               const std::array<AxisSolution, 3>& axes,
                               const std::array<TimeSearchResult, 3>& where)
    : problem_(problem), axes_(axes), where_(where) {
  for (int i = 0; i < 3; ++i) {
    init_[i] = initial_of(problem, i);
    fin_[i] = final_of(problem, i);
  }
}

double PolynomialPlan::total_cost() const noexcept {
  return axes_[0].cost + axes_[1].cost + axes_[2].cost;
}

double PolynomialPlan::duration_s() const noexcept {
  return std::max({axes_[0].t_f_s, axes_[1].t_f_s, axes_[2].t_f_s});
}

model::ReferenceSample PolynomialPlan::sample(double t) const noexcept {
  model::ReferenceSample s;
  for (int i = 0; i < 3; ++i) {
    const Vector5d x = evaluate_axis(init_[i], fin_[i], axes_[i], t);
    s.snap_local(i) = x(0);
    s.jerk_local(i) = x(1);
    s.a_local(i) = x(2);
    s.v_local(i) = x(3);
    s.p_local(i) = x(4);
  }
  return s;
}

std::vector<model::ReferenceSample> PolynomialPlan::sample_profile(double ts) const {
  if (!(ts > 0.0) || !std::isfinite(ts))
    throw InputError("sample_time_s",
                     "must be positive and finite (got " + std::to_string(ts) + ")");
  const auto n = static_cast<std::size_t>(std::ceil(duration_s() / ts - 1e-9));
  std::vector<model::ReferenceSample> out;
  out.reserve(n + 1);
  for (std::size_t k = 0; k <= n; ++k) out.push_back(sample(static_cast<double>(k) * ts));
  return out;
}

PolynomialPlan plan_polynomial(const PolynomialProblem& problem, const PolynomialConfig& o) {
  validate(problem, o);
  std::array<AxisInitial, 3> x0;
  std::array<AxisFinal, 3> xf;
  for (int i = 0; i < 3; ++i) {
    x0[i] = initial_of(problem, i);
    xf[i] = final_of(problem, i);
  }
  std::array<AxisSolution, 3> sol;
  std::array<TimeSearchResult, 3> where{};
  if (o.per_axis_time) {
    for (int i = 0; i < 3; ++i) {
      auto [t, w] = search_time([&](double t_f) { return axis_cost_at(x0[i], xf[i], t_f); }, o);
      sol[i] = solve_axis(x0[i], xf[i], t);
      where[i] = w;
    }
  } else {
    auto total = [&](double t_f) {
      return axis_cost_at(x0[0], xf[0], t_f) + axis_cost_at(x0[1], xf[1], t_f) +
             axis_cost_at(x0[2], xf[2], t_f);
    };
    auto [t, w] = search_time(total, o);
    for (int i = 0; i < 3; ++i) {
      sol[i] = solve_axis(x0[i], xf[i], t);
      where[i] = w;
    }
  }
  return PolynomialPlan(problem, sol, where);
}

PolynomialEnvelope check_envelope(const PolynomialPlan& plan, const PolynomialBounds& bd,
                                  double fine_step_s) {
  if (!(fine_step_s > 0.0) || !std::isfinite(fine_step_s))
    throw InputError("fine_step_s", "must be positive and finite");
  if (!(bd.sample_time_s > 0.0) || !std::isfinite(bd.sample_time_s))
    throw InputError("bounds.sample_time_s", "must be positive and finite");
  if (!(bd.mass_kg > 0.0) || !std::isfinite(bd.mass_kg))
    throw InputError("bounds.mass_kg", "must be positive and finite");
  if (!(bd.gravity_mps2 > 0.0) || !std::isfinite(bd.gravity_mps2))
    throw InputError("bounds.gravity_mps2", "must be positive and finite");
  if (bd.accel_min_mps2.hasNaN() || bd.accel_max_mps2.hasNaN() ||
      std::isnan(bd.accel_step_max_mps2) || std::isnan(bd.velocity_max_mps) ||
      std::isnan(bd.z_min_m) || std::isnan(bd.tilt_max_rad) || std::isnan(bd.thrust_max_N))
    throw InputError("bounds", "NaN bound");

  PolynomialEnvelope e;
  const double g = bd.gravity_mps2;
  const double t_end = plan.duration_s();
  const auto n = static_cast<long>(std::ceil(t_end / fine_step_s));
  e.accel_min_mps2.setConstant(std::numeric_limits<double>::infinity());
  e.accel_max_mps2.setConstant(-std::numeric_limits<double>::infinity());
  e.min_z_m = std::numeric_limits<double>::infinity();
  e.min_vertical_specific_force_mps2 = std::numeric_limits<double>::infinity();
  double accel_excess = 0.0;
  double max_tilt = 0.0;
  for (long k = 0; k <= n; ++k) {
    const double t = std::min(t_end, static_cast<double>(k) * fine_step_s);
    const model::ReferenceSample s = plan.sample(t);
    const Eigen::Vector3d& a = s.a_local;
    e.peak_accel_norm_mps2 = std::max(e.peak_accel_norm_mps2, a.norm());
    e.peak_accel_abs_mps2 = e.peak_accel_abs_mps2.cwiseMax(a.cwiseAbs());
    e.accel_min_mps2 = e.accel_min_mps2.cwiseMin(a);
    e.accel_max_mps2 = e.accel_max_mps2.cwiseMax(a);
    for (int i = 0; i < 3; ++i)
      accel_excess =
          std::max({accel_excess, a(i) - bd.accel_max_mps2(i), bd.accel_min_mps2(i) - a(i)});
    e.peak_velocity_abs_mps = std::max(e.peak_velocity_abs_mps, s.v_local.cwiseAbs().maxCoeff());
    e.min_z_m = std::min(e.min_z_m, s.p_local.z());
    const Eigen::Vector3d u = a + Eigen::Vector3d(0.0, 0.0, g);
    const double un = u.norm();
    e.min_vertical_specific_force_mps2 = std::min(e.min_vertical_specific_force_mps2, u.z());
    const double tilt = un > 0.0 ? std::acos(std::clamp(u.z() / un, -1.0, 1.0)) : M_PI;
    max_tilt = std::max(max_tilt, tilt);
    e.peak_thrust_N = std::max(e.peak_thrust_N, bd.mass_kg * un);
  }
  e.peak_tilt_deg = max_tilt * 180.0 / M_PI;
  // Per-sample acceleration change at the guidance samples.
  const auto ns = static_cast<long>(std::ceil(t_end / bd.sample_time_s)) + 1;
  Eigen::Vector3d prev = plan.sample(0.0).a_local;
  for (long k = 1; k <= ns; ++k) {
    const Eigen::Vector3d a = plan.sample(static_cast<double>(k) * bd.sample_time_s).a_local;
    e.peak_accel_step_mps2 = std::max(e.peak_accel_step_mps2, (a - prev).cwiseAbs().maxCoeff());
    prev = a;
  }
  auto check = [](BoundCheck& c, double worst, double limit, double excess) {
    c.worst = worst;
    c.limit = limit;
    c.excess = std::max(0.0, excess);
    c.ok = c.excess <= 0.0;
  };
  const double acc_limit =
      std::max(bd.accel_max_mps2.cwiseAbs().maxCoeff(), bd.accel_min_mps2.cwiseAbs().maxCoeff());
  check(e.accel, e.peak_accel_abs_mps2.maxCoeff(), acc_limit, accel_excess);
  check(e.accel_step, e.peak_accel_step_mps2, bd.accel_step_max_mps2,
        e.peak_accel_step_mps2 - bd.accel_step_max_mps2);
  check(e.velocity, e.peak_velocity_abs_mps, bd.velocity_max_mps,
        e.peak_velocity_abs_mps - bd.velocity_max_mps);
  check(e.z_min, e.min_z_m, bd.z_min_m, bd.z_min_m - e.min_z_m);
  const double tilt_limit_deg = bd.tilt_max_rad * 180.0 / M_PI;
  check(e.tilt, e.peak_tilt_deg, tilt_limit_deg, e.peak_tilt_deg - tilt_limit_deg);
  check(e.thrust, e.peak_thrust_N, bd.thrust_max_N, e.peak_thrust_N - bd.thrust_max_N);
  e.thrust_direction_ok = e.min_vertical_specific_force_mps2 > 0.0;
  e.within_bounds = e.accel.ok && e.accel_step.ok && e.velocity.ok && e.z_min.ok && e.tilt.ok &&
                    e.thrust.ok && e.thrust_direction_ok;
  e.max_guidance_violation =
      std::max({e.accel.excess, e.accel_step.excess, e.velocity.excess, e.z_min.excess});
  return e;
}

}  // namespace quadgnc::guidance
