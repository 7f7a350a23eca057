// Starting points of the MPC QP solver. A cold solve starts from u = 0 (clamped
// into its bounds) and the simulated states, then takes one affine Newton step
// in full (dynamics and terminal rows then hold exactly) and moves every bound
// row back inside the cone: each slack and multiplier floored per row
// (Mehrotra's starting-point idea, Mehrotra 1992, sec. 7), with a scale-aware
// shift when the projected point lies far outside its bounds, then centred
// (every product raised to the median). A warm solve shifts the previous
// primal-dual iterate by the requested stages and takes the same projection
// with the warm floor and no centring.
#include <algorithm>
#include <cmath>

#include "engine.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
void MpcQpEngine<NX, NU>::shift_iterate(int warm_shift) {
  // Shift the previous primal-dual iterate by warm_shift stages (repeat the
  // last stage), then move slacks and multipliers back into the interior.
  const int pn = prev_n_;
  for (int k = 0; k <= n_; ++k) {
    const int src = std::min(k + warm_shift, pn);
    if (src != k) {
      seg_x(x_, k) = seg_x(x_, src);
      seg_x(pi_, k) = seg_x(pi_, src);
      seg_x(bx_.ll, k) = seg_x(bx_.ll, src);
      seg_x(bx_.lu, k) = seg_x(bx_.lu, src);
      if (ngm_ > 0) {  // the general rows' multipliers by stage (their rows may differ)
        bg_.ll.segment(k * ngm_, ngm_) = bg_.ll.segment(src * ngm_, ngm_);
        bg_.lu.segment(k * ngm_, ngm_) = bg_.lu.segment(src * ngm_, ngm_);
      }
    }
    if (k < n_) {
      const int su = std::min(k + warm_shift, pn - 1);
      if (su != k) {
        seg_u(u_, k) = seg_u(u_, su);
        seg_u(bu_.ll, k) = seg_u(bu_.ll, su);
        seg_u(bu_.lu, k) = seg_u(bu_.lu, su);
      }
    }
  }
  if (nt_ > 0 && !tnu_.allFinite()) tnu_.setZero();
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::simulate_cold_point() {
  u_.setZero();
  for (int i = 0; i < n_ * nu_; ++i) u_(i) = std::clamp(0.0, bu_.lb(i), bu_.ub(i));
  seg_x(x_, 0) = x0_;
  for (int k = 0; k < n_; ++k) {
    seg_x(x_, k + 1).noalias() = A_[k].lazyProduct(seg_x(x_, k));
    seg_x(x_, k + 1).noalias() += B_[k].lazyProduct(seg_u(u_, k));
    seg_x(x_, k + 1) += c_[k];
  }
  pi_.setZero();
  tnu_.setZero();
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::init_rows(Boxes& B, const Eigen::VectorXd& y, bool warm, double floor) {
  const double s0 = options_.initial_slack;
  for (int j = 0; j < B.m; ++j) {
    const double tmin = slack_floor(floor, B.wd(j));
    const double slack = B.slack(y, j);
    if (j >= B.nh) {
      const double w = B.cw(j);
      B.s(j) = tmin + std::max(0.0, -slack);
      B.t(j) = slack + B.s(j);
      // The multiplier l of a soft row and its complement e = w - l keep
      // their shifted values, floored at the warm floor (relative to w, so
      // that e stays representable): a floor proportional to w would put
      // every idle soft row at a product t l ~ w x slack and block the warm
      // starts.
      const double fl = std::min(std::max(floor, kSoftFloorRelative * w), kSoftFloorMaxShare * w);
      B.l(j) = warm ? std::clamp(B.l(j), fl, w - fl) : kSoftColdShare * w;
      B.e(j) = w - B.l(j);
    } else {
      B.t(j) = std::max(slack, tmin);
      B.l(j) = warm ? std::max(B.l(j), floor) : s0;
      B.s(j) = 0.0;
      B.e(j) = 0.0;
    }
  }
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::initialize(int warm_shift) {
  const bool warm = warm_shift >= 0 && has_solution_;
  if (warm) {
    shift_iterate(warm_shift);
  } else {
    simulate_cold_point();
  }
  seg_x(x_, 0) = x0_;
  bx_.build(nx_, (n_ + 1) * nx_);
  bu_.build(0, n_ * nu_);
  // Warm: the shifted point keeps its small slacks and multipliers, floored
  // at warm_floor. With the redundant rows left out, the floor can sit near
  // the final complementarity; where the active set is unchanged the warm
  // projection then lands on the solution. (Idle rows left in, a small floor
  // would block the warm starts: a tiny multiplier on a row with a large
  // slack.)
  const double floor = warm ? options_.warm_floor : options_.initial_slack;
  init_rows(bx_, x_, warm, floor);
  init_rows(bu_, u_, warm, floor);
  if (ngm_ > 0) {
    bg_.build(0, general_size());
    general_values(x_, u_, gv_);
    init_rows(bg_, gv_, warm, floor);
  }
  summary_.warm_started = warm;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::newton_initial_point() {
  // The default point (u clamped to 0, x simulated, slacks and multipliers
  // s0) is far from the terminal rows and from the multipliers' scale, and
  // the first interior-point steps from it are short. One affine Newton step
  // from it, taken in full, satisfies the dynamics and the terminal rows
  // exactly; the bound rows are then moved back inside the cone (Mehrotra's
  // starting-point idea, applied per row). Soft rows keep their default start.
  compute_residuals();
  // A shifted point that already meets the dynamics and the terminal rows
  // (a shrinking TBVP on the planner's own model) gains nothing from the
  // step (the floored bound rows are the next iteration's business).
  if (summary_.warm_started) {
    double eq = rdyn_.head(n_ * nx_).template lpNorm<Eigen::Infinity>();
    if (nt_ > 0) eq = std::max(eq, rterm_.head(nt_).template lpNorm<Eigen::Infinity>());
    if (eq <= options_.tol_primal) return;
  }
  barrier_terms(false, 0.0);
  if (!factorize_robust()) return;  // keeps the default point (the loop then reports)
  solve_newton({});
  recover_bound_steps(false, 0.0);
  take_primal_step(1.0);
  // Each hard row keeps its new slack and multiplier, floored per row at
  // the fixed floor, and on a cold start also at the scale-aware shift of
  // the whole point (start_shift: Mehrotra's, for a first point far outside
  // its bounds).
  const bool warm = summary_.warm_started;
  const double fl = warm ? options_.warm_floor : options_.projection_floor;
  const StartShift shift = warm || !options_.scaled_start ? StartShift{} : start_shift();
  for (Boxes* B : {&bx_, &bu_, &bg_}) {
    for (int j = 0; j < B->nh; ++j) {
      B->t(j) = std::max({B->t(j) + B->dt(j), slack_floor(fl, B->wd(j)), shift.slack});
      B->l(j) = std::max({B->l(j) + B->dl(j), fl, shift.multiplier});
    }
  }
  if (summary_.warm_started || !options_.center_projection) return;
  center_rows();
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::center_rows() {
  // Centring: a row whose complementarity product t l lies below the median
  // of all hard rows gets the multiplier mu_med / t. The floored rows sit at
  // t l ~ 1 while most rows carry products of 10-100, and the first steps
  // would be cut short by them. A median rather than a mean: the mean is
  // dominated by the widest rows.
  const int nrows = bx_.nh + bu_.nh + bg_.nh;
  if (nrows == 0) return;
  double* pr = products_.data();
  int c = 0;
  for (const Boxes* B : {&bx_, &bu_, &bg_})
    for (int j = 0; j < B->nh; ++j) pr[c++] = B->t(j) * B->l(j);
  std::nth_element(pr, pr + nrows / 2, pr + nrows);
  const double mu_med = pr[nrows / 2];
  for (Boxes* B : {&bx_, &bu_, &bg_})
    for (int j = 0; j < B->nh; ++j)
      if (B->t(j) * B->l(j) < mu_med) B->l(j) = mu_med / B->t(j);
}

// Scale-aware shift of the projected cold start (Mehrotra 1992, "On the
// implementation of a primal-dual interior point method", SIAM J. Optim.
// 2(4), sec. 7: every slack and multiplier raised by 1.5 times the most
// negative one of the least-squares point). A fixed floor is right only for
// a first point near its bounds: a far waypoint puts the full Newton step
// tens of box widths outside the rate bounds, the residuals of the floored
// rows then dominate and every step is cut short. The slacks take
// Mehrotra's shift as it is. The multipliers of the full step are about D
// (the violation) with the unit barrier weight D = l / t of the default
// point, while the multipliers of the solution must pull each violated
// component back across the box: they exceed that estimate by about the
// violation counted in box widths, so their shift is scaled by it (1 +
// violation / width of the most violated two-sided row). A first point
// whose violations stay within projection_floor keeps the fixed floors alone
// (the standard problems' cold starts, which the floors were chosen for).
template <int NX, int NU>
typename MpcQpEngine<NX, NU>::StartShift MpcQpEngine<NX, NU>::start_shift() const {
  double slack_violation = 0.0, multiplier_violation = 0.0, widths = 0.0;
  for (const Boxes* B : {&bx_, &bu_, &bg_}) {
    for (int j = 0; j < B->nh; ++j) {
      const double v = -(B->t(j) + B->dt(j));
      slack_violation = std::max(slack_violation, v);
      multiplier_violation = std::max(multiplier_violation, -(B->l(j) + B->dl(j)));
      const double w = B->wd(j);
      if (v > 0.0 && w > 0.0 && std::isfinite(w)) widths = std::max(widths, v / w);
    }
  }
  // Violations within the fixed floor are what it is made for: no shift.
  if (slack_violation <= options_.projection_floor) return {};
  return {.slack = kMehrotraShift * slack_violation,
          .multiplier = kMehrotraShift * multiplier_violation * (1.0 + widths)};
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::start_point(int warm_shift) {
  initialize(warm_shift);
  // A warm start takes the same projected Newton step (the shifted point
  // misses the dynamics at the new x0 and at the repeated last stage), with
  // the warm floor and no centring (which would move its products away from
  // the final complementarity).
  if (summary_.warm_started ? options_.warm_projection : options_.newton_initial_point)
    newton_initial_point();
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                       \
  template void MpcQpEngine<NX, NU>::shift_iterate(int warm_shift);                           \
  template void MpcQpEngine<NX, NU>::simulate_cold_point();                                   \
  template void MpcQpEngine<NX, NU>::init_rows(Boxes& B, const Eigen::VectorXd& y, bool warm, \
                                               double floor);                                 \
  template void MpcQpEngine<NX, NU>::initialize(int warm_shift);                              \
  template void MpcQpEngine<NX, NU>::newton_initial_point();                                  \
  template void MpcQpEngine<NX, NU>::center_rows();                                           \
  template MpcQpEngine<NX, NU>::StartShift MpcQpEngine<NX, NU>::start_shift() const;          \
  template void MpcQpEngine<NX, NU>::start_point(int warm_shift);
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
