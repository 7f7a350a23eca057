// Residuals of the MPC QP solver: the KKT residuals at the current point
// (dynamics, bound rows, terminal rows, stationarity), the complementarity,
// and the scales the tests use.
#include <algorithm>
#include <cmath>

#include "engine.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
void MpcQpEngine<NX, NU>::compute_residuals() {
  double rp = 0.0, rd = 0.0;
  // Box rows; g receives the net bound multiplier l_lower - l_upper per variable.
  auto rows = [&](Boxes& B, const Eigen::VectorXd& y, int end) {
    B.g.head(end).setZero();
    for (int j = 0; j < B.m; ++j) {
      const int i = B.idx[j];
      B.r(j) = B.sg(j) * (y(i) - B.b(j)) + B.s(j) - B.t(j);
      rp = std::max(rp, std::abs(B.r(j)));
      B.g(i) += B.sg(j) * B.l(j);
    }
    for (int j = B.nh; j < B.m; ++j) {
      B.rb(j) = B.cw(j) - B.l(j) - B.e(j);
      rd = std::max(rd, std::abs(B.rb(j)));
    }
  };
  rows(bx_, x_, (n_ + 1) * nx_);
  rows(bu_, u_, n_ * nu_);
  if (ngm_ > 0) {
    general_values(x_, u_, gv_);
    rows(bg_, gv_, general_size());
  }
  for (int k = 0; k < n_; ++k) {
    auto r = seg_x(rdyn_, k);
    r = c_[k] - xs(k + 1);
    a_mul_add(k, xs(k), r);
    b_mul_add(k, us(k), r);
    rp = std::max(rp, r.template lpNorm<Eigen::Infinity>());
  }
  if (nt_ > 0) {
    rterm_ = d_;
    rterm_.noalias() -= C_.lazyProduct(xs(n_));
    rp = std::max(rp, rterm_.template lpNorm<Eigen::Infinity>());
  }
  // Stationarity in x (stages 1..N) and u (0..N-1). The cost gradient
  // H z + q_lin is kept (hx_, hu_): both Newton right-hand sides of the
  // iteration start from it (barrier_terms).
  for (int k = 1; k <= n_; ++k) {
    auto h = seg_x(hx_, k);
    q_mul(k, xs(k), h);
    h += q_[k];
    if (k < n_) s_mul_add<true>(k, us(k), h);
    auto r = seg_x(rx_, k);
    r = h - pis(k);
    if (k < n_) {
      a_tmul_add(k, pis(k + 1), r);
    } else if (nt_ > 0) {
      r.noalias() += C_.transpose().lazyProduct(tnu_);
    }
    r -= seg_x(bx_.g, k);
    if (const int m = ng_[k]; m > 0)  // the general rows' net multipliers through D'
      r.noalias() -= Dg_[k].topRows(m).transpose().lazyProduct(bg_.g.segment(k * ngm_, m));
    rd = std::max(rd, r.template lpNorm<Eigen::Infinity>());
  }
  for (int k = 0; k < n_; ++k) {
    auto h = seg_u(hu_, k);
    h.noalias() = R_[k].lazyProduct(us(k));
    s_mul_add<false>(k, xs(k), h);
    h += r_[k];
    auto r = seg_u(ru_, k);
    r = h;
    b_tmul_add(k, pis(k + 1), r);
    r -= seg_u(bu_.g, k);
    if (const int m = ng_[k]; m > 0)
      r.noalias() -= Eg_[k].topRows(m).transpose().lazyProduct(bg_.g.segment(k * ngm_, m));
    rd = std::max(rd, r.template lpNorm<Eigen::Infinity>());
  }
  summary_.primal_residual = rp;
  summary_.dual_residual = rd / lin_scale_;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::complementarity_sum() const {
  double s = 0.0;
  for (const Boxes* B : {&bx_, &bu_, &bg_}) {
    for (int j = 0; j < B->m; ++j) s += B->t(j) * B->l(j);
    for (int j = B->nh; j < B->m; ++j) s += B->s(j) * B->e(j);
  }
  return s;
}

template <int NX, int NU>
int MpcQpEngine<NX, NU>::complementarity_count() const {
  return 2 * bx_.m - bx_.nh + 2 * bu_.m - bu_.nh + 2 * bg_.m - bg_.nh;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::compute_scales() {
  lin_scale_ = 1.0;
  for (int k = 0; k <= n_; ++k) {
    lin_scale_ = std::max(lin_scale_, 1.0 + q_[k].template lpNorm<Eigen::Infinity>());
    if (k < n_) lin_scale_ = std::max(lin_scale_, 1.0 + r_[k].template lpNorm<Eigen::Infinity>());
  }
  // Penalty rho_t/2 |C dx_N - rterm|^2 added to every Newton system: zero on
  // the constraint, so the step and nu are unchanged, but it gives the
  // Riccati recursion curvature along the terminal rows (a singular input
  // cost otherwise leaves Re ~ regularisation and G near singular).
  // rho_t is the Hessian scale (largest diagonal of Q_k, R_k), at least 1.
  // (The crossover's penalty is a multiple of the same scale.)
  hessian_scale_ = 1.0;
  for (int k = 0; k <= n_; ++k) {
    hessian_scale_ = std::max(hessian_scale_, Q_[k].diagonal().cwiseAbs().maxCoeff());
    if (k < n_) hessian_scale_ = std::max(hessian_scale_, R_[k].diagonal().cwiseAbs().maxCoeff());
  }
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                             \
  template void MpcQpEngine<NX, NU>::compute_residuals();           \
  template double MpcQpEngine<NX, NU>::complementarity_sum() const; \
  template int MpcQpEngine<NX, NU>::complementarity_count() const;  \
  template void MpcQpEngine<NX, NU>::compute_scales();
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
