// The bound rows' part of a Newton step (the slack form of the box rows,
// Mehrotra predictor-corrector): elimination of (t, l, s, e) into the
// diagonal and gradient of the LQ system, recovery of their steps after it,
// the step to the boundary and the step itself.
//
// Notation (one row per finite bound side, flat over stages):
//   lower: y - lb + s - t = 0 (rho_a),  t, l >= 0,  t l = mu
//   upper: ub - y + s - t = 0 (rho_a),  t, l >= 0,  t l = mu
//   soft rows only: w - l - e = 0 (rho_b),  s, e >= 0,  s e = mu
// Newton elimination of (t, l, s, e) for one row gives
//   dl = a - d dy (lower),  dl = a + d dy (upper)
//   hard: d = l / t,              a = rc1 / t - d rho_a
//   soft: den = t + l s / e,  d = l / den,
//         a = (rc1 - l rho_a - l (rc2 - s rho_b) / e) / den
// with rc1 = sigma mu - t l - [dt_aff dl_aff], rc2 = sigma mu - s e - [ds_aff de_aff].
// The remaining system in (dx, du) is the LQ problem
//   min 1/2 dz' (H + D) dz + g' dz  s.t. linearised dynamics and terminal rows,
// with g = H z + q_lin - sum_lower (l + a) + sum_upper (l + a); its
// multipliers are the new costates pi+ and terminal multiplier nu+
// (riccati.cpp).
#include <algorithm>

#include "engine.hpp"

namespace quadgnc::opt::detail {

// ---- barrier terms of the Newton system ---------------------------------------
template <int NX, int NU>
void MpcQpEngine<NX, NU>::barrier_terms(bool corrector, double sigma_mu) {
  auto rows = [&](Boxes& B, int end) {
    B.D.head(end).setZero();
    B.g.head(end).setZero();
    for (int j = 0; j < B.nh; ++j) {
      const double t = B.t(j), l = B.l(j);
      double rc1 = -t * l;
      if (corrector) rc1 += sigma_mu - B.pt(j);
      const double dj = l / t;
      const double aj = rc1 / t - dj * B.r(j);
      B.d(j) = dj;
      B.a(j) = aj;
      const int i = B.idx[j];
      B.D(i) += dj;
      B.g(i) -= B.sg(j) * (l + aj);
    }
    for (int j = B.nh; j < B.m; ++j) {
      const double t = B.t(j), l = B.l(j), s = B.s(j), e = B.e(j);
      double rc1 = -t * l, rc2 = -s * e;
      if (corrector) {
        rc1 += sigma_mu - B.pt(j);
        rc2 += sigma_mu - B.ps(j);
      }
      const double den = t + l * s / e;
      const double dj = l / den;
      const double aj = (rc1 - l * B.r(j) - l * (rc2 - s * B.rb(j)) / e) / den;
      B.d(j) = dj;
      B.a(j) = aj;
      const int i = B.idx[j];
      B.D(i) += dj;
      B.g(i) -= B.sg(j) * (l + aj);
    }
  };
  rows(bx_, (n_ + 1) * nx_);
  rows(bu_, n_ * nu_);
  if (ngm_ > 0) rows(bg_, general_size());
  // Newton gradient g = H z + q_lin (of compute_residuals) + barrier part.
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  gx_.segment(nx_, ex - nx_) = hx_.segment(nx_, ex - nx_) + bx_.g.segment(nx_, ex - nx_);
  gu_.head(eu) = hu_.head(eu) + bu_.g.head(eu);
  if (ngm_ > 0) general_newton_terms();
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::recover_bound_steps(bool corrector, double sigma_mu) {
  // Step of every row and the largest step to the boundary (unclipped: the
  // caller applies min(1, tau alpha)).
  double alpha = 1e300;
  auto ratio = [&](double v, double dv) {
    if (dv < 0.0) alpha = std::min(alpha, -v / dv);
  };
  auto rows = [&](Boxes& B, const Eigen::VectorXd& dy) {
    for (int j = 0; j < B.nh; ++j) {
      const double sdy = B.sg(j) * dy(B.idx[j]);
      B.dl(j) = B.a(j) - B.d(j) * sdy;
      B.dt(j) = sdy + B.r(j);
      ratio(B.t(j), B.dt(j));
      ratio(B.l(j), B.dl(j));
    }
    for (int j = B.nh; j < B.m; ++j) {
      const double sdy = B.sg(j) * dy(B.idx[j]);
      B.dl(j) = B.a(j) - B.d(j) * sdy;
      const double s = B.s(j), e = B.e(j);
      double rc2 = -s * e;
      if (corrector) rc2 += sigma_mu - B.ps(j);
      B.ds(j) = (rc2 - s * B.rb(j)) / e + (s / e) * B.dl(j);
      B.de(j) = B.rb(j) - B.dl(j);
      B.dt(j) = sdy + B.ds(j) + B.r(j);
      ratio(B.t(j), B.dt(j));
      ratio(B.l(j), B.dl(j));
      ratio(s, B.ds(j));
      ratio(e, B.de(j));
    }
  };
  rows(bx_, dx_);
  rows(bu_, du_);
  if (bg_.m > 0) {
    general_values(dx_, du_, dgv_);
    rows(bg_, dgv_);
  }
  return alpha;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::trial_gap(double a) const {
  double s = 0.0;
  for (const Boxes* B : {&bx_, &bu_, &bg_}) {
    for (int j = 0; j < B->m; ++j) s += (B->t(j) + a * B->dt(j)) * (B->l(j) + a * B->dl(j));
    for (int j = B->nh; j < B->m; ++j) s += (B->s(j) + a * B->ds(j)) * (B->e(j) + a * B->de(j));
  }
  return s;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::store_affine_products() {
  for (Boxes* B : {&bx_, &bu_, &bg_}) {
    const int m = B->m, nh = B->nh;
    B->pt.head(m) = B->dt.head(m).cwiseProduct(B->dl.head(m));
    B->ps.segment(nh, m - nh) = B->ds.segment(nh, m - nh).cwiseProduct(B->de.segment(nh, m - nh));
  }
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::clear_affine_products() {
  for (Boxes* B : {&bx_, &bu_, &bg_}) {
    B->pt.setZero();
    B->ps.setZero();
  }
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::take_primal_step(double a) {
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  x_.head(ex) += a * dx_.head(ex);
  u_.head(eu) += a * du_.head(eu);
  pi_.segment(nx_, n_ * nx_) += a * (pip_.segment(nx_, n_ * nx_) - pi_.segment(nx_, n_ * nx_));
  if (nt_ > 0) tnu_ += a * (nup_ - tnu_);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::take_step(double a) {
  take_primal_step(a);
  for (Boxes* B : {&bx_, &bu_, &bg_}) {
    const int m = B->m, nh = B->nh;
    B->t.head(m) += a * B->dt.head(m);
    B->l.head(m) += a * B->dl.head(m);
    B->s.segment(nh, m - nh) += a * B->ds.segment(nh, m - nh);
    B->e.segment(nh, m - nh) += a * B->de.segment(nh, m - nh);
  }
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                      \
  template void MpcQpEngine<NX, NU>::barrier_terms(bool corrector, double sigma_mu);         \
  template double MpcQpEngine<NX, NU>::recover_bound_steps(bool corrector, double sigma_mu); \
  template double MpcQpEngine<NX, NU>::trial_gap(double alpha) const;                        \
  template void MpcQpEngine<NX, NU>::store_affine_products();                                \
  template void MpcQpEngine<NX, NU>::clear_affine_products();                                \
  template void MpcQpEngine<NX, NU>::take_primal_step(double alpha);                         \
  template void MpcQpEngine<NX, NU>::take_step(double alpha);
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
