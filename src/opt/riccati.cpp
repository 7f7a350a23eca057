// The Riccati factorisation and Newton solve of the MPC QP solver (as HPIPM's
// ocp_qp_kkt). Every Newton system of the method is an equality-constrained
// LQ problem in the step, the bound rows entering only as a diagonal D and a
// gradient; a backward recursion factorises it in O(N (nx^3 + nu^3)).
//
// Terminal rows C x_N = d without enlarging the recursion: the factorisation
// does not depend on the terminal multiplier nu, so the same backward pass
// carries the sensitivity W_k = (A_k + B_k K_k)' W_{k+1}, W_N = C', stored per
// stage with M_k = -Re_k^{-1} B_k' W_{k+1}, and the n_t x n_t Schur complement
// G = sum_k W_{k+1}' B_k Re_k^{-1} B_k' W_{k+1}. Each right-hand side then
// costs one backward pass (at the current multiplier nu0), one forward pass,
// a solve with G for the change dnu, and one forward pass with k_k + M_k dnu
// (plus one per refinement step when G is ill-conditioned). With the fold
// (MpcQpConfig::fold_terminal) the sensitivities are carried only over the
// shortest tail s..N whose G_tail is well conditioned: there dnu is a function
// of dx_s and P_s + W_s G_tail^{-1} W_s' is the exact cost-to-go of the
// constrained tail, so stages 0..s-1 run the plain recursion.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <tuple>

#include "engine.hpp"

namespace quadgnc::opt::detail {

// ---- Riccati factorisation ------------------------------------------------------
template <int NX, int NU>
void MpcQpEngine<NX, NU>::swap_equality_factor() {
  // The per-stage factors change places (the vectors' buffers: no copy);
  // the Schur complement is copied, since the kept one must stay whole.
  P_.swap(eq_P_);
  Wk_.swap(eq_Wk_);
  K_.swap(eq_K_);
  Mk_.swap(eq_Mk_);
  Re_L_.swap(eq_Re_L_);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::keep_equality_factor() {
  if (eq_factor_ != EqFactor::kWorking) return;
  swap_equality_factor();
  std::tie(eq_G_, eq_Gf_, eq_G_llt_, eq_fold_) = std::tie(G_, Gf_, G_llt_, fold_);
  eq_factor_ = EqFactor::kKept;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::equality_factorization() {
  // The caller has set D = 0 on every row (bx_.D, bu_.D).
  if (eq_factor_ == EqFactor::kKept) {
    swap_equality_factor();
    std::tie(G_, Gf_, G_llt_, fold_) = std::tie(eq_G_, eq_Gf_, eq_G_llt_, eq_fold_);
    eq_factor_ = EqFactor::kWorking;
  }
  if (eq_factor_ == EqFactor::kWorking) {
    summary_.reused_factorization = true;
    return true;
  }
  if (!factorize_robust()) return false;
  eq_factor_ = EqFactor::kWorking;
  return true;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::factorize(bool boosted) {
  keep_equality_factor();
  policy_.add_work(kFactorizeWork);
  P_[n_] = Q_[n_];
  P_[n_].diagonal() += seg_x(bx_.D, n_);
  // General rows add D' S D, E' S E, E' S D to the stage Hessian
  // (general_rows.cpp) on the stages that carry them.
  const bool hg = hg_on_;
  if (hg && ng_[n_] > 0) P_[n_] += hg_q_[n_];
  fold_ = 0;
  if (nt_ > 0) {
    P_[n_].noalias() += hessian_scale_ * C_.transpose().lazyProduct(C_);
    Wk_[n_] = C_;  // transposed storage: Wt_N = W_N' = C
    G_.setZero();
  }
  for (int k = n_ - 1; k >= 0; --k) {
    const MatXX& P = P_[k + 1];
    const bool sp = sparse_[k] != 0;
    const Nz* bn = b_nz_.data() + static_cast<std::size_t>(k) * nx_ * nu_;
    const int nb = b_cnt_[k];
    const Nz* ao = a_off_.data() + static_cast<std::size_t>(k) * nx_ * nx_;
    const int no = a_off_cnt_[k];
    const StateVec& ad = a_diag_[k];
    Re_ = R_[k];
    if (sp) {
      // Column operations only: PB = P B, B'P = (PB)' (P symmetric), then
      // Re += (B'P) B and Ge += (B'P) A over the nonzeros of B and A.
      nz_col_product(bn, nb, P, PB_);
      BtP_ = PB_.transpose();
      nz_col_add(bn, nb, BtP_, Re_);
      diag_nz_col_product_plus(S_[k], ad, ao, no, BtP_, Ge_);
    } else {
      BtP_.noalias() = B_[k].transpose().lazyProduct(P);
      Re_.noalias() += BtP_.lazyProduct(B_[k]);
      Ge_ = S_[k];
      Ge_.noalias() += BtP_.lazyProduct(A_[k]);
    }
    Re_.diagonal() += seg_u(bu_.D, k);
    if (hg && ng_[k] > 0) {
      Re_ += hg_r_[k];
      Ge_ += hg_s_[k];
    }
    Re_.diagonal().array() +=
        boosted ? std::max(options_.regularization,
                           kBoostedInputReg * (1.0 + Re_.diagonal().cwiseAbs().maxCoeff()))
                : options_.regularization;
    MatUU& L = Re_L_[k];
    L = Re_;
    if (!chol_factor(L)) return false;
    // Y = L^{-1} Ge gives both the gain K = -Re^{-1} Ge = -L^{-T} Y and the
    // cost-to-go term Ge' K = -Y' Y (below).
    GeT_ = Ge_.transpose();
    chol_forward<true>(L, GeT_);
    KT_ = -GeT_;
    chol_backward<true>(L, KT_);
    K_[k] = KT_.transpose();
    if (nt_ > 0 && fold_ == 0) {
      // M_k = -Re^{-1} B'W_{k+1};  G += (B'W)' Re^{-1} (B'W);  W_k = A'W + K'(B'W).
      // Stored transposed (Wt_k = W_k'), so that Wt_k = Wt_{k+1} A + (Wt_{k+1} B) K
      // is column operations with no 9 x 9 transposes per stage.
      const MatXX& Wt1 = Wk_[k + 1];
      if (sp) {
        nz_col_product(bn, nb, Wt1, WtB_);
      } else {
        WtB_.noalias() = Wt1.lazyProduct(B_[k]);
      }
      // (Re^{-1} B'W)' by columns; G += (B'W)' (Re^{-1} B'W) as column updates.
      RBWT_ = WtB_;
      chol_solve<true>(L, RBWT_);
      Mk_[k] = -RBWT_.transpose();
      add_prod(G_, WtB_, RBWT_.transpose());
      if (k >= 1) {
        MatXX& Wt = Wk_[k];
        if (sp) {
          diag_nz_col_product(ad, ao, no, Wt1, Wt);
        } else {
          Wt.noalias() = Wt1.lazyProduct(A_[k]);
        }
        add_prod(Wt, WtB_, K_[k]);
      }
    }
    if (k >= 1) {
      MatXX& Pk = P_[k];
      if (sp) {
        // A'PA = (PA)' A by column operations on PA and on Yt = (PA)'.
        diag_nz_col_product(ad, ao, no, P, PA_);
        Yt_ = PA_.transpose();
        diag_nz_col_product_plus_lower(Q_[k], ad, ao, no, Yt_, Pk);
      } else {
        Pk = Q_[k];
        AtP_.noalias() = A_[k].transpose().lazyProduct(P);
        Pk.noalias() += AtP_.lazyProduct(A_[k]);
      }
      sub_prod_self_lower(Pk, GeT_);
      Pk.diagonal() += seg_x(bx_.D, k);
      if (hg && ng_[k] > 0) Pk += hg_q_[k];
      // P_k is formed on its lower triangle (the one every Cholesky factor
      // reads; at a fixed size the block above the right half columns is
      // stale) and mirrored up. Rounding would leave a full A'PA + Ge'K a
      // few ulps from symmetric anyway; the mirror costs a third of
      // averaging with the transpose.
      for (Eigen::Index j = 1; j < Pk.cols(); ++j)
        for (Eigen::Index i = 0; i < j; ++i) Pk(i, j) = Pk(j, i);
      if (nt_ > 0 && fold_ == 0 && options_.fold_terminal && (n_ - k) * nu_ >= nt_ &&
          try_fold(k, boosted)) {
        fold_ = k;
      }
    }
  }
  if (nt_ > 0 && fold_ == 0 && factor_schur(boosted) < 0.0) return false;
  return true;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::factor_schur(bool boosted) {
  Gf_ = G_;
  const double reg =
      (boosted ? kBoostedSchurReg : kSchurReg) * (1.0 + Gf_.diagonal().cwiseAbs().maxCoeff());
  Gf_.diagonal().array() += reg;
  for (int i = nt_; i < nx_; ++i) Gf_(i, i) = 1.0;  // padded rows: nu_i = 0
  G_llt_.compute(Gf_);
  return G_llt_.info() == Eigen::Success ? reg : -1.0;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::try_fold(int k, bool boosted) {
  // The tail k..N alone meets the terminal rows from any x_k when its Schur
  // complement G_tail is positive definite. Then C dx_N = W_k' dx_k + e_k -
  // G_tail dnu, so dnu = G_tail^{-1} (W_k' dx_k + e_k - rterm) is a function
  // of dx_k and the costate pi_k = P_k dx_k + p_k + W_k dnu is the gradient of
  // the folded cost-to-go P_k + W_k G_tail^{-1} W_k' (and p_k + W_k
  // G_tail^{-1} (e_k - rterm), added in solve_newton). Stages 0..k-1 then run
  // the plain recursion: W, M, G and the multiplier's forward passes cost the
  // tail only (a few stages) instead of the horizon. The fold waits until the
  // tail's G is well conditioned (pivot ratio^2 <= fold_condition_limit); a
  // tail that never is (a short horizon, active bounds near the end) keeps
  // the full-horizon form.
  const double reg = factor_schur(boosted);
  if (reg < 0.0) return false;
  const auto piv = G_llt_.matrixLLT().diagonal().head(nt_);
  // The pivots must come from the tail's inputs, not from the regularisation
  // (a tail without inputs has G = reg I, perfectly conditioned).
  const double lo = piv.minCoeff(), hi = piv.maxCoeff();
  if (!(lo * lo > kFoldPivotOverReg * reg) || hi * hi > options_.fold_condition_limit * lo * lo)
    return false;
  // P_k += X' X with X = L^{-1} W_k' (Wk_[k] stores W_k').
  Yt_ = Wk_[k];
  chol_forward(G_llt_.matrixLLT(), Yt_);
  P_[k].noalias() += Yt_.transpose().lazyProduct(Yt_);
  return true;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::factorize_robust() {
  // Near the end of a degenerate problem (more active rows than degrees of
  // freedom, barrier ratios beyond 1e12) Re_k or G can lose definiteness in
  // rounding; one retry with a regularisation relative to the largest
  // diagonal (kBoostedInputReg of it for Re_k, kBoostedSchurReg for G) keeps the iteration going at
  // a small cost in accuracy of that Newton step.
  return factorize(false) || factorize(true);
}

// ---- Newton step for the current right-hand side ----------------------------
template <int NX, int NU>
void MpcQpEngine<NX, NU>::forward_pass(int begin, int end, bool with_nu) {
  for (int k = begin; k < end; ++k) {
    auto du = seg_u(du_, k);
    du = seg_u(kvec_, k);
    du.noalias() += K_[k].lazyProduct(seg_x(dx_, k));
    if (with_nu) du.noalias() += Mk_[k].lazyProduct(dnu_);
    auto dxn = seg_x(dx_, k + 1);
    dxn = seg_x(rdyn_, k);
    a_mul_add(k, seg_x(dx_, k), dxn);
    b_mul_add(k, du, dxn);
  }
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::solve_newton(const NewtonSolve& mode) {
  policy_.add_work(1.0);
  // One backward pass with the current terminal multiplier nu0:
  // p_N = g_N + C' (nu0 - rho_t rterm) (rho_t: the terminal penalty),
  // p_k = g_x + A' (P c + p) + K' g_u. The new multiplier nu = nu0 + dnu
  // enters linearly through the stored sensitivity (k_k += M_k dnu), so it
  // costs forward passes only. Starting from nu0 rather than 0 keeps the
  // correction M_k dnu small near convergence (no cancellation of large terms).
  int top = n_ - 1;
  if (mode.from_stage >= 0 && mode.from_stage < top) {
    // Stages beyond from_stage see no gradient, no defect and no terminal
    // offset: their p and k are 0 (the fold's tail offset too).
    top = mode.from_stage;
    seg_x(pvec_, top + 1).setZero();
    kvec_.segment(Eigen::Index{top + 1} * nu_, Eigen::Index{n_ - top - 1} * nu_).setZero();
    if (fold_ > top) fold_dnu0_.setZero();
  } else {
    seg_x(pvec_, n_) = seg_x(gx_, n_);
    if (nt_ > 0) {
      nu_rhs_ = tnu_ - hessian_scale_ * rterm_;
      seg_x(pvec_, n_).noalias() += C_.transpose().lazyProduct(nu_rhs_);
    }
  }
  for (int k = top; k >= 0; --k) {
    // P_{k+1} rdyn_k is the same for every right-hand side of one iteration
    // (only the barrier part of the gradient changes): the corrector reuses
    // the predictor's.
    auto prd = seg_x(prd_, k);
    if (!mode.same_defects) prd.noalias() = P_[k + 1].lazyProduct(seg_x(rdyn_, k));
    tx_ = seg_x(pvec_, k + 1) + prd;
    tu_ = seg_u(gu_, k);
    b_tmul_add(k, tx_, tu_);
    auto kk = seg_u(kvec_, k);
    kk = -tu_;
    chol_solve(Re_L_[k], kk);
    if (k >= 1) {
      auto p = seg_x(pvec_, k);
      p = seg_x(gx_, k);
      a_tmul_add(k, tx_, p);
      p.noalias() += K_[k].transpose().lazyProduct(tu_);
      if (k == fold_) {
        // Folded tail (see try_fold): e_k = C dx_N of the tail from dx_k = 0,
        // then p_k += W_k G_tail^{-1} (e_k - rterm).
        seg_x(dx_, k).setZero();
        forward_pass(k, n_, false);
        nu_rhs_.noalias() = C_.lazyProduct(seg_x(dx_, n_));
        nu_rhs_ -= rterm_;
        fold_dnu0_ = G_llt_.solve(nu_rhs_);
        p.noalias() += Wk_[k].transpose().lazyProduct(fold_dnu0_);
      }
    }
  }
  nup_ = tnu_;
  dnu_.setZero();
  // With a fold at s: the head 0..s-1 sees the folded cost-to-go, and dnu =
  // G_tail^{-1} (W_s' dx_s + e_s - rterm) follows from its dx_s; the tail then
  // runs with that dnu. Without: one pass at dnu = 0 gives C dx_N^0 - rterm.
  const int tail = fold_;
  seg_x(dx_, 0).setZero();
  forward_pass(0, tail > 0 ? tail : n_, false);
  if (tail > 0) {
    dnu_.noalias() = Wk_[tail].lazyProduct(seg_x(dx_, tail));
    dnu_ = G_llt_.solve(dnu_);
    dnu_ += fold_dnu0_;
    forward_pass(tail, n_, true);
  }
  if (nt_ > 0) {
    // C (dx_N^0 - G nu) = rterm  ->  nu = G^{-1} (C dx_N^0 - rterm). When G is
    // ill-conditioned (bounds nearly active, singular input cost) the computed
    // nu misses C dx_N = rterm; iterative refinement nu += G^{-1} (C dx_N -
    // rterm), one forward pass each, while it helps.
    // With the rows folded (tail > 0) a refinement changes nu on the tail
    // only, not the head's folded solution, so it moves error from the
    // terminal rows into the stationarity of the fold stage. The iteration
    // corrects that in its next steps; the unconstrained check, which takes
    // no further step, refines there only to tol_primal (terminal_to_tol).
    const double target =
        (tail > 0 && mode.terminal_to_tol ? 1.0 : kTerminalRefineTarget) * options_.tol_primal +
        kTerminalRefineRounding * (1.0 + rterm_.template lpNorm<Eigen::Infinity>());
    double err_prev = kInf;
    for (int refine = tail > 0 ? 1 : 0; refine <= kTerminalRefinements; ++refine) {
      nu_rhs_.noalias() = C_.lazyProduct(seg_x(dx_, n_));
      nu_rhs_ -= rterm_;
      if (refine >= 1) {
        const double err = nu_rhs_.template lpNorm<Eigen::Infinity>();
        if (err <= target || err > kRefineProgress * err_prev) break;
        err_prev = err;
      }
      dnu_ += G_llt_.solve(nu_rhs_);
      forward_pass(tail, n_, true);
    }
  }
  nup_ = tnu_ + dnu_;
  // Costates pi_k = P_k dx_k + p_k + W_k dnu on the tail; at the fold stage
  // and before it, P_k and p_k already hold the folded cost-to-go.
  if (!mode.costates) return;
  for (int k = 1; k <= n_; ++k) {
    auto pn = seg_x(pip_, k);
    pn = seg_x(pvec_, k);
    pn.noalias() += P_[k].lazyProduct(seg_x(dx_, k));
    if (nt_ > 0 && k > tail) pn.noalias() += Wk_[k].transpose().lazyProduct(dnu_);
  }
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::refine_newton() {
  // The Newton system that solve_newton solved, in the new costates pi+ and
  // terminal multiplier nu+ (D: barrier diagonal, g: Newton gradient):
  //   (Q_k + D_k) dx_k + S_k' du_k + g_k - pi+_k + A_k' pi+_{k+1} = 0  k = 1..N-1
  //   (Q_N + D_N) dx_N + g_N - pi+_N + C' nu+ = 0
  //   (R_k + D_k) du_k + S_k dx_k + g_k + B_k' pi+_{k+1} = 0           k = 0..N-1
  //   A_k dx_k + B_k du_k + rdyn_k - dx_{k+1} = 0,  C dx_N - rterm = 0
  // Its residual e at the computed step is the right-hand side of the same
  // system for the correction (with nu0 = 0): the regularisation of Re_k is
  // left out of e, so the refinement also removes its bias.
  const int ex = (n_ + 1) * nx_;
  double err = 0.0;
  for (int k = 1; k <= n_; ++k) {
    auto e = seg_x(ex_, k);
    q_mul(k, seg_x(dx_, k), e);
    e += seg_x(bx_.D, k).cwiseProduct(seg_x(dx_, k)) + seg_x(gx_, k) - seg_x(pip_, k);
    if (hg_on_ && ng_[k] > 0) {
      e.noalias() += hg_q_[k].lazyProduct(seg_x(dx_, k));
      if (k < n_) e.noalias() += hg_s_[k].transpose().lazyProduct(seg_u(du_, k));
    }
    if (k < n_) {
      s_mul_add<true>(k, seg_u(du_, k), e);
      a_tmul_add(k, seg_x(pip_, k + 1), e);
    } else if (nt_ > 0) {
      e.noalias() += C_.transpose().lazyProduct(nup_);
    }
    err = std::max(err, e.template lpNorm<Eigen::Infinity>());
  }
  for (int k = 0; k < n_; ++k) {
    auto e = seg_u(eu_, k);
    e.noalias() = R_[k].lazyProduct(seg_u(du_, k));
    e += seg_u(bu_.D, k).cwiseProduct(seg_u(du_, k)) + seg_u(gu_, k);
    if (hg_on_ && ng_[k] > 0) {
      e.noalias() += hg_r_[k].lazyProduct(seg_u(du_, k));
      e.noalias() += hg_s_[k].lazyProduct(seg_x(dx_, k));
    }
    s_mul_add<false>(k, seg_x(dx_, k), e);
    b_tmul_add(k, seg_x(pip_, k + 1), e);
    err = std::max(err, e.template lpNorm<Eigen::Infinity>());
    auto d = seg_x(edyn_, k);
    d = seg_x(rdyn_, k) - seg_x(dx_, k + 1);
    a_mul_add(k, seg_x(dx_, k), d);
    b_mul_add(k, seg_u(du_, k), d);
  }
  if (nt_ > 0) {
    eterm_ = rterm_;
    eterm_.noalias() -= C_.lazyProduct(seg_x(dx_, n_));  // C dx + dC = rterm: dC = rterm - C dx
  }
  // Solve for the correction with the residual as data (buffers swapped, no
  // copies), then add the step it corrects.
  gx_.swap(ex_);
  gu_.swap(eu_);
  rdyn_.swap(edyn_);
  rterm_.swap(eterm_);
  tnu_.swap(znu_);
  dx_.swap(sdx_);
  du_.swap(sdu_);
  pip_.swap(spip_);
  snup_ = nup_;
  solve_newton({});
  dx_.head(ex) += sdx_.head(ex);
  du_.head(n_ * nu_) += sdu_.head(n_ * nu_);
  pip_.head(ex) += spip_.head(ex);
  nup_ += snup_;
  gx_.swap(ex_);
  gu_.swap(eu_);
  rdyn_.swap(edyn_);
  rterm_.swap(eterm_);
  tnu_.swap(znu_);
  return err;
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                          \
  template void MpcQpEngine<NX, NU>::swap_equality_factor();                                     \
  template void MpcQpEngine<NX, NU>::keep_equality_factor();                                     \
  template bool MpcQpEngine<NX, NU>::equality_factorization();                                   \
  template bool MpcQpEngine<NX, NU>::factorize(bool boosted);                                    \
  template double MpcQpEngine<NX, NU>::factor_schur(bool boosted);                               \
  template bool MpcQpEngine<NX, NU>::try_fold(int k, bool boosted);                              \
  template bool MpcQpEngine<NX, NU>::factorize_robust();                                         \
  template void MpcQpEngine<NX, NU>::forward_pass(int begin, int end, bool with_nu);             \
  template void MpcQpEngine<NX, NU>::solve_newton(const MpcQpEngine<NX, NU>::NewtonSolve& mode); \
  template double MpcQpEngine<NX, NU>::refine_newton();
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
