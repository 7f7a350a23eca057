// The crossover of the MPC QP solver (as OSQP's polish.c): near the end of
// the interior-point iteration, the rows that the iterate marks as active
// (Tapia's indicators: El-Bakry, Tapia, Zhang 1994, "A study of indicators
// for identifying zero variables in interior-point methods", SIAM Review 36)
// are fixed on their bounds and that equality-constrained QP is solved with
// one factorisation. The point ends the solve only when the convergence test
// accepts it; the iteration's last steps, which only shrink the
// complementarity products of an active set already found, are skipped, and
// the active rows sit exactly on their bounds.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#ifdef QUADGNC_OPT_TRACE
#include <cstdio>
#endif

#include "engine.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
void MpcQpEngine<NX, NU>::try_crossover(double alpha, Tests& t) {
  // Worth its factorisation only near the end, once the active rows stand
  // apart: after a long step, within kCrossoverGapWindow of the gap test
  // (earlier tries misjudge rows whose multipliers still decay), and not
  // when the step has already met the gap test (the next test ends the
  // solve anyway). Never twice on the same active set.
  if (!options_.polish || alpha < kCrossoverMinStep ||
      summary_.polish_tries >= kCrossoverMaxTries || bg_.m > 0)
    return;
  const double gap_next = complementarity_sum();
  if (gap_next <= gap_bound(t) || gap_next > kCrossoverGapWindow * gap_bound(t)) return;
  loop_.signature = active_signature(alpha);
  if (loop_.signature == loop_.failed_signature) return;
  ++summary_.polish_tries;
  if (polish(alpha)) {
    loop_.polishing = loop_.trial = true;
  } else {
    loop_.failed_signature = loop_.signature;
  }
}

template <int NX, int NU>
std::uint64_t MpcQpEngine<NX, NU>::active_signature(double alpha) const {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a over the active rows' numbers
  std::uint64_t base = 0;
  for (const Boxes* B : {&bx_, &bu_}) {
    for (int j = 0; j < B->nh; ++j) {
      if (crossover_row(*B, j, alpha)) {
        h ^= base + static_cast<std::uint64_t>(j) + 1;
        h *= 1099511628211ULL;
      }
    }
    base += static_cast<std::uint64_t>(B->m);
  }
  return h;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::keep_iterate(bool rows) {
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  keep_x_.head(ex) = x_.head(ex);
  keep_u_.head(eu) = u_.head(eu);
  keep_pi_.head(ex) = pi_.head(ex);
  keep_nu_ = tnu_;
  if (!rows) return;
  for (Boxes* B : {&bx_, &bu_}) {
    B->kt.head(B->m) = B->t.head(B->m);
    B->kl.head(B->m) = B->l.head(B->m);
  }
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::restore_iterate(bool rows) {
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  x_.head(ex) = keep_x_.head(ex);
  u_.head(eu) = keep_u_.head(eu);
  pi_.head(ex) = keep_pi_.head(ex);
  tnu_ = keep_nu_;
  if (!rows) return;
  for (Boxes* B : {&bx_, &bu_}) {
    B->t.head(B->m) = B->kt.head(B->m);
    B->l.head(B->m) = B->kl.head(B->m);
  }
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::polish(double alpha) {
  // Near its end the iteration knows the active set long before the
  // complementarity products reach the tolerances: its last iterations only
  // shrink them, at a factorisation each. With the set fixed (crossover_row()s on their bounds, the
  // others left out) the QP is equality constrained. Its solution comes from the augmented
  // Lagrangian with penalty rho on the active rows: each solve minimises J - l' c_A + rho/2 |c_A|^2
  // under the dynamics (c_A the active rows' slacks), then l <- l - rho c_A. The Newton matrix is
  // the iteration's with D = rho on the active components, one factorisation; the error in c_A
  // shrinks by ~ 1 / (1 + rho sigma) per solve (sigma the smallest curvature of J along the active
  // rows), so a penalty of kCrossoverPenalty times the Hessian scale meets tol_primal in one or two
  // solves.
  // Soft rows and general rows: not handled.
  if (bx_.nh != bx_.m || bu_.nh != bu_.m || bg_.m > 0) return false;
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  keep_iterate(true);
  const double rho = kCrossoverPenalty * hessian_scale_;
  bx_.D.head(ex).setZero();
  bu_.D.head(eu).setZero();
  for (Boxes* B : {&bx_, &bu_}) {
    for (int j = 0; j < B->m; ++j) {
      const bool on = crossover_row(*B, j, alpha);
      B->act[j] = on ? 1 : 0;
      if (on) {
        B->D(B->idx[j]) += rho;
      } else {
        B->l(j) = 0.0;
      }
    }
  }
  if (!factorize_robust()) {
    restore_iterate(true);
    return false;
  }
  double cprev = kInf;
  for (int pass = 0; pass < kCrossoverSolves; ++pass) {
    compute_residuals();  // H z + q, defects; B.g = sum of sg l
    for (auto [B, y] : {std::pair{&bx_, &x_}, std::pair{&bu_, &u_}})
      for (int j = 0; j < B->m; ++j)
        if (B->act[j] != 0) B->g(B->idx[j]) -= B->sg(j) * rho * B->slack(*y, j);
    gx_.segment(nx_, ex - nx_) = hx_.segment(nx_, ex - nx_) - bx_.g.segment(nx_, ex - nx_);
    gu_.head(eu) = hu_.head(eu) - bu_.g.head(eu);
    solve_newton({});
    take_primal_step(1.0);
    double cmax = 0.0;
    for (auto [B, y] : {std::pair{&bx_, &x_}, std::pair{&bu_, &u_}}) {
      for (int j = 0; j < B->m; ++j) {
        if (B->act[j] == 0) continue;
        const double c = B->slack(*y, j);
        B->l(j) -= rho * c;
        cmax = std::max(cmax, std::abs(c));
      }
    }
#ifdef QUADGNC_OPT_TRACE
    std::fprintf(stderr, "polish solve %d: max |c_A| %.3e\n", pass, cmax);
#endif
    if (!(cmax <=
          (pass == 0 ? kCrossoverFirstTol * options_.tol_primal : kCrossoverShrink * cprev))) {
      // Not converging: the rows taken as active contradict each other, or
      // the penalty is too weak along them.
      restore_iterate(true);
      return false;
    }
    if (cmax <= kCrossoverDoneTol * options_.tol_primal) break;
    cprev = cmax;
  }
  // The rows as the convergence test reads them: slack max(0, c) (an idle
  // row that the point violates fails the primal test), multiplier >= 0 (a
  // negative one, clamped, fails stationarity).
  for (auto [B, y] : {std::pair{&bx_, &x_}, std::pair{&bu_, &u_}}) {
    for (int j = 0; j < B->m; ++j) {
      B->t(j) = std::max(0.0, B->slack(*y, j));
      B->l(j) = std::max(0.0, B->l(j));
    }
  }
  compute_residuals();
  return true;
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                          \
  template void MpcQpEngine<NX, NU>::try_crossover(double alpha, MpcQpEngine<NX, NU>::Tests& t); \
  template std::uint64_t MpcQpEngine<NX, NU>::active_signature(double alpha) const;              \
  template void MpcQpEngine<NX, NU>::keep_iterate(bool rows);                                    \
  template void MpcQpEngine<NX, NU>::restore_iterate(bool rows);                                 \
  template bool MpcQpEngine<NX, NU>::polish(double alpha);
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
