// The cold check of the MPC QP solver and its dual active-set phase.
//
// Unconstrained check: one Newton step with every bound row left out gives
// the equality-constrained optimum. When it meets every bound it is the
// optimum, with all bound multipliers 0, and the solve ends there. A QP whose
// optimum has no active bound (a smooth move well inside its envelope) is so
// solved by one factorisation, where the interior point would still have to
// drive the complementarity of every close but idle row to the tolerance.
//
// Active-set phase: when that optimum violates a few hard rows, Goldfarb and
// Idnani's dual method (Goldfarb, Idnani 1983, "A numerically stable dual
// method for solving strictly convex quadratic programs", Math. Prog. 27)
// continues from it with the same factorisation. A box row fixes one
// component, so the response of the optimum to a row's multiplier is one
// Newton solve with a unit gradient (backward from the row's stage, then
// forward), and the matrix G_AA = E_A' K^{-1} E_A that couples the active
// rows is read off those responses.
#include <algorithm>
#include <cmath>

#include "engine.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
void MpcQpEngine<NX, NU>::load_zero_point() {
  // The zero point (x_k = 0 for k >= 1, u = 0), where the Newton right-hand
  // side is the linear cost and the constant terms: cheaper than the
  // residuals at the simulated cold point.
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  x_.head(ex).setZero();
  seg_x(x_, 0) = x0_;
  u_.head(eu).setZero();
  pi_.setZero();
  tnu_.setZero();
  bx_.build(nx_, ex);
  bu_.build(0, eu);
  for (int k = 0; k < n_; ++k) {
    seg_x(rdyn_, k) = c_[k];
    seg_x(hx_, k + 1) = q_[k + 1];
    seg_u(hu_, k) = r_[k];
  }
  auto r0 = seg_x(rdyn_, 0);
  a_mul_add(0, xs(0), r0);
  auto h0 = seg_u(hu_, 0);
  s_mul_add<false>(0, xs(0), h0);
  if (nt_ > 0) rterm_ = d_;
  bx_.D.head(ex).setZero();
  bu_.D.head(eu).setZero();
  if (ngm_ > 0) bg_.build(0, general_size());
  hg_on_ = false;  // the equality-constrained system carries no row terms
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::unconstrained_optimum() {
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  load_zero_point();
  if (!equality_factorization()) return false;
  // y + dy inside every finite side of the flat range [begin, end), the rows
  // that the presolve would leave out included (a NaN fails too).
  // (With rows fixed by the active-set phase, to tol: they sit on a bound.)
  double tol = 0.0;
  auto within = [&tol](const Boxes& B, const Eigen::VectorXd& y, const Eigen::VectorXd& dy,
                       int begin, int end) {
    for (int i = begin; i < end; ++i) {
      const double v = y(i) + dy(i);
      if (!(v >= B.lb(i) - tol && v <= B.ub(i) + tol)) return false;
    }
    return true;
  };
  // Bound multipliers as found (0, or those of the active-set phase; soft
  // rows: no violation, e = w), slacks exact but for an active row's
  // rounding: the rows' residuals and complementarity are 0 to rounding.
  auto rows = [](Boxes& B, const Eigen::VectorXd& y) {
    for (int j = 0; j < B.m; ++j) {
      B.t(j) = std::max(0.0, B.slack(y, j));
      B.s(j) = 0.0;
      B.e(j) = j >= B.nh ? B.cw(j) : 0.0;
    }
  };
  for (Boxes* B : {&bx_, &bu_, &bg_}) B->l.head(B->m).setZero();
  bx_.g.head(ex).setZero();
  bu_.g.head(eu).setZero();
  bool active = false;
  // One Newton step over a long horizon meets the terminal rows only to
  // rounding in their Schur complement, usually inside the tolerances. When
  // a step falls short of them, up to kCheckRefinements more solves with the
  // same factorisation from the new point (iterative refinement of the whole
  // KKT system) follow, only then since each costs a large share of the
  // check. Ends with the residuals of the returned point computed; the
  // caller's convergence test has the last word.
  // The gradient of each solve carries the rows' multipliers (-sg l per row).
  auto gradient = [&] {
    gx_.segment(nx_, ex - nx_) = hx_.segment(nx_, ex - nx_) - bx_.g.segment(nx_, ex - nx_);
    gu_.head(eu) = hu_.head(eu) - bu_.g.head(eu);
  };
  for (int pass = 0; pass <= kCheckRefinements; ++pass) {
    gradient();
    solve_newton({.terminal_to_tol = true});
    if (!within(bx_, x_, dx_, nx_, ex) || !within(bu_, u_, du_, 0, eu) || !general_within(tol)) {
      if (pass > 0 || active || !active_set_phase()) return false;
      active = true;
      tol = kActiveRowTolShare * options_.tol_primal;
      // The multipliers carry the rounding of the phase's updates (G_AA can
      // be ill-conditioned: terminal rows on every state): up to two
      // corrections G_AA dl = -t_A from the active rows' slacks t_A at the
      // solved point, one solve each.
      for (int fix = 0;; ++fix) {
        gradient();
        solve_newton({.terminal_to_tol = true, .same_defects = true});
        if (fix == kActiveCorrections ||
            active_set_correction() <= kActiveCorrectionTol * options_.tol_primal)
          break;
      }
      if (!within(bx_, x_, dx_, nx_, ex) || !within(bu_, u_, du_, 0, eu)) return false;
    }
    take_primal_step(1.0);
    rows(bx_, x_);
    rows(bu_, u_);
    if (bg_.m > 0) {
      general_values(x_, u_, gv_);
      rows(bg_, gv_);
    }
    compute_residuals();
    if (summary_.primal_residual <= options_.tol_primal &&
        summary_.dual_residual <= options_.tol_dual)
      break;
  }
  return true;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::row_response(int r, Eigen::Ref<Eigen::VectorXd> v) {
  // A unit of the multiplier l_r adds -sg_r e_i to the gradient (the row is
  // sg_r (z_i - b_r) >= 0), so z moves by sg_r K^{-1} e_i: minus sg_r times
  // the Newton step for the gradient e_i with no defects and the terminal
  // rows met.
  // gx_, gu_ are 0 but for this row's entry (set and cleared here).
  const int ex = (n_ + 1) * nx_;
  const auto [B, j, is_x] = hard_row(r);
  const int i = B.idx[j];
  Eigen::VectorXd& g = is_x ? gx_ : gu_;
  g(i) = 1.0;
  rdyn_.swap(as_zero_dyn_);
  prd_.swap(as_zero_prd_);
  tx2_ = rterm_;
  rterm_.setZero();
  solve_newton({.costates = false, .same_defects = true, .from_stage = i / (is_x ? nx_ : nu_)});
  rdyn_.swap(as_zero_dyn_);
  prd_.swap(as_zero_prd_);
  rterm_ = tx2_;
  g(i) = 0.0;
  // Only the components that carry rows (as_cidx_: the states first) are kept.
  const double sg = -B.sg(j);
  const int* c = as_cidx_.data();
  const double* dx = dx_.data();
  const double* du = du_.data() - ex;
  for (int t = 0; t < as_ncx_; ++t) v(t) = sg * dx[c[t]];
  for (int t = as_ncx_; t < as_nc_; ++t) v(t) = sg * du[c[t]];
}

template <int NX, int NU>
int MpcQpEngine<NX, NU>::gather_active_set_rows(double tol) {
  // The point and the responses are kept on the components that carry rows
  // only (the stacked (x, u) index of each in as_cidx_; the rows of one
  // component are adjacent in the compact lists). The rows that the
  // equality-constrained optimum violates are counted on the way.
  const int ex = (n_ + 1) * nx_;
  const int nr = bx_.nh + bu_.nh;
  int nc = 0, ncx = 0, violated = 0;
  for (int r = 0; r < nr; ++r) {
    const HardRow h = hard_row(r);
    const int c = h.B.idx[h.j] + (h.is_x ? 0 : ex);
    if (nc == 0 || as_cidx_[nc - 1] != c) {
      as_cidx_[nc] = c;
      as_z_(nc) = value_after_step(h);
      ++nc;
      if (h.is_x) ncx = nc;
    }
    as_comp_[r] = nc - 1;
    as_sg_(r) = h.B.sg(h.j);
    as_b_(r) = h.B.b(h.j);
    violated += as_slack(r) < -tol ? 1 : 0;
  }
  as_nc_ = nc;
  as_ncx_ = ncx;
  return violated;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::tightest_bounds() {
  // Per component the tightest bound on each side and its row: the first of
  // equally tight rows, as a scan over the rows would find.
  const int nc = as_nc_, nr = bx_.nh + bu_.nh;
  as_lo_.head(nc).setConstant(-kInf);
  as_hi_.head(nc).setConstant(kInf);
  for (int r = 0; r < nr; ++r) {
    const int c = as_comp_[r];
    const double b = as_b_(r);
    if (as_sg_(r) > 0.0 ? b > as_lo_(c) : b < as_hi_(c)) {
      (as_sg_(r) > 0.0 ? as_lo_(c) : as_hi_(c)) = b;
      (as_sg_(r) > 0.0 ? as_lo_row_ : as_hi_row_)[c] = r;
    }
  }
}

template <int NX, int NU>
int MpcQpEngine<NX, NU>::most_violated(double tol) const {
  // Most violated row beyond tol (-1: none). The point stays finite (checked
  // at the start and on every response), so the scan needs no NaN test. A
  // component's violation is the larger of lo - z and z - hi (the rows'
  // slacks negated, exactly); the largest is found by a vectorised max and
  // its first component by a second pass over contiguous vectors.
  const int nc = as_nc_;
  const auto zc = as_z_.head(nc);
  const double worst = (as_lo_.head(nc) - zc).cwiseMax(zc - as_hi_.head(nc)).maxCoeff();
  if (!(worst > tol)) return -1;
  const double* lo = as_lo_.data();
  const double* hi = as_hi_.data();
  const double* zp = as_z_.data();
  for (int c = 0; c < nc; ++c) {
    const double below = lo[c] - zp[c], above = zp[c] - hi[c];
    if (std::max(below, above) >= worst) return below >= above ? as_lo_row_[c] : as_hi_row_[c];
  }
  return -1;  // not reached (max is exact); the caller's bound check would catch it
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::active_set_phase() {
  // Goldfarb-Idnani's dual method on the box rows, with every row a single
  // component: the rows' slacks are t = t0 + G l, G_ab = sg_a e_a' K^{-1}
  // e_b sg_b (K: the equality-constrained KKT matrix, already factorised),
  // and the optimum is the complementary pair t, l >= 0. Starting from l = 0
  // (the equality-constrained optimum), the most violated row enters: its
  // multiplier grows while the active rows stay on their bounds (their
  // multipliers move along -G_AA^{-1} G_Ap), until the row is met (it joins
  // the active set) or an active multiplier reaches 0 (that row leaves, and
  // the same row continues). Dual feasibility holds throughout, and every
  // step raises the dual objective, so no active set repeats. G_AA is read
  // from the stored responses (a unit row picks one component) and its
  // Cholesky factor grows by one row per entering row.
  const int limit = std::min(options_.active_set_limit, as_cap_);
  // Soft rows and general rows are the iteration's.
  if (limit == 0 || bx_.m != bx_.nh || bu_.m != bu_.nh || bg_.m > 0) return false;
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  const double tol = kViolationTolShare * options_.tol_primal;
  const int violated = gather_active_set_rows(tol);
  const int nc = as_nc_;
  auto z = as_z_.head(nc);
  gx_.head(ex).setZero();
  gu_.head(eu).setZero();
  if (!z.allFinite()) return false;
  // An optimum that violates many rows has many active ones: the iteration
  // is then cheaper than one solve per row.
  if (2 * violated > limit) return false;
  tightest_bounds();
  int m = 0, pending = most_violated(tol);
  double lam_p = 0.0;
  bool entering = pending >= 0;  // the pending row's response is still to be formed
  const int max_steps = kActiveStepsPerRow * limit;
  auto& L = as_l_;
  for (int step = 0;; ++step) {
    if (pending < 0) {
      pending = most_violated(tol);
      if (pending < 0) break;
      if (m >= limit) return false;
      lam_p = 0.0;
      entering = true;
    }
    if (step >= max_steps) return false;
    // The time budget (MpcQpConfig::time_limit_us): the iteration that takes
    // over then reports the time limit.
    if (deadline_us_ > 0.0 && step % kActiveClockStride == kActiveClockStride - 1 &&
        steady_us() > deadline_us_)
      return false;
    summary_.active_set_steps = step + 1;
    if (entering) {
      row_response(pending, as_v_.col(m));
      // One vectorised sum instead of allFinite: a NaN or an infinity
      // survives it.
      if (!std::isfinite(as_v_.col(m).head(nc).sum())) return false;
    }
    entering = false;
    const auto vp = as_v_.col(m);
    // w = G_Ap, y = L^{-1} w, delta = G_pp - y'y (the entering row's pivot),
    // w <- G_AA^{-1} G_Ap = L^{-T} y: the active multipliers fall by s w.
    const double gpp = as_sign(pending) * vp(as_comp(pending));
    for (int a = 0; a < m; ++a) as_y_(a) = as_sign(as_row_[a]) * vp(as_comp(as_row_[a]));
    lower_solve(L, m, as_y_);
    double delta = gpp;
    for (int a = 0; a < m; ++a) delta -= as_y_(a) * as_y_(a);
    as_w_.head(m) = as_y_.head(m);
    lower_tsolve(L, m, as_w_);
    const double t_p = as_slack(pending);
    const double s_full = delta > kDependentPivot * gpp ? -t_p / delta : kInf;
    double s_part = kInf;
    int block = -1;
    for (int a = 0; a < m; ++a) {
      if (as_w_(a) > 0.0 && as_lam_(a) < s_part * as_w_(a)) {
        s_part = as_lam_(a) / as_w_(a);
        block = a;
      }
    }
    const double s = std::min(s_full, s_part);
    // No finite step: the row depends on the active ones and no multiplier
    // limits it (an infeasible problem, or a degenerate one): no conclusion.
    if (!(s < kInf)) return false;
    as_lam_.head(m) -= s * as_w_.head(m);
    lam_p += s;
    as_dz_.head(nc).noalias() = as_v_.topLeftCorner(nc, m) * as_w_.head(m);
    z += s * vp.head(nc);
    z -= s * as_dz_.head(nc);
    if (s_full <= s_part) {
      as_row_[m] = pending;
      as_lam_(m) = lam_p;
      for (int b = 0; b < m; ++b) L(m, b) = as_y_(b);
      L(m, m) = std::sqrt(delta);
      ++m;
      pending = -1;
      continue;
    }
    if (!drop_active_row(m, block)) return false;
  }
  // Multipliers that overflowed would pass the residual tests unseen.
  if (!as_lam_.head(m).allFinite()) return false;
  store_active_multipliers(m);
  return true;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::drop_active_row(int& m, int block) {
  // The blocking row leaves (its multiplier is 0): the last active slot
  // takes its place, the entering row's response moves down one column,
  // and the factor of the smaller G_AA is formed anew.
  auto& L = as_l_;
  --m;
  if (block != m) {
    as_row_[block] = as_row_[m];
    as_lam_(block) = as_lam_(m);
    as_v_.col(block) = as_v_.col(m);
  }
  as_v_.col(m) = as_v_.col(m + 1);
  for (int a = 0; a < m; ++a) {
    for (int b = 0; b <= a; ++b) {
      double g = as_sign(as_row_[a]) * as_v_(as_comp(as_row_[a]), b);
      for (int c = 0; c < b; ++c) g -= L(a, c) * L(b, c);
      if (a == b) {
        if (!(g > 0.0)) return false;
        L(a, a) = std::sqrt(g);
      } else {
        L(a, b) = g / L(b, b);
      }
    }
  }
  return true;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::store_active_multipliers(int m) {
  for (int a = 0; a < m; ++a) {
    auto [B, j, is_x] = hard_row(as_row_[a]);
    B.l(j) = as_lam_(a);
    B.g(B.idx[j]) += B.sg(j) * as_lam_(a);
  }
  summary_.active_set_rows = m;
  as_m_ = m;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::active_set_correction() {
  // Slacks of the active rows at x_ + dx_, u_ + du_ (0 in exact arithmetic).
  const int m = as_m_;
  double err = 0.0;
  for (int a = 0; a < m; ++a) {
    const HardRow h = hard_row(as_row_[a]);
    as_y_(a) = -h.B.sg(h.j) * (value_after_step(h) - h.B.b(h.j));
    err = std::max(err, std::abs(as_y_(a)));
  }
  if (err <= kActiveCorrectionTol * options_.tol_primal) return err;
  // dl = G_AA^{-1} (-t_A) by the phase's Cholesky factor.
  lower_solve(as_l_, m, as_y_);
  lower_tsolve(as_l_, m, as_y_);
  if (!as_y_.head(m).allFinite()) return err;
  for (int a = 0; a < m; ++a) {
    auto [B, j, is_x] = hard_row(as_row_[a]);
    B.l(j) += as_y_(a);
    B.g(B.idx[j]) += B.sg(j) * as_y_(a);
  }
  return err;
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                  \
  template void MpcQpEngine<NX, NU>::load_zero_point();                                  \
  template bool MpcQpEngine<NX, NU>::unconstrained_optimum();                            \
  template void MpcQpEngine<NX, NU>::row_response(int r, Eigen::Ref<Eigen::VectorXd> v); \
  template int MpcQpEngine<NX, NU>::gather_active_set_rows(double tol);                  \
  template void MpcQpEngine<NX, NU>::tightest_bounds();                                  \
  template int MpcQpEngine<NX, NU>::most_violated(double tol) const;                     \
  template bool MpcQpEngine<NX, NU>::active_set_phase();                                 \
  template bool MpcQpEngine<NX, NU>::drop_active_row(int& m, int block);                 \
  template void MpcQpEngine<NX, NU>::store_active_multipliers(int m);                    \
  template double MpcQpEngine<NX, NU>::active_set_correction();
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
