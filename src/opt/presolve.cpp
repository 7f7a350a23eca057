// Presolve of the MPC QP solver: interval propagation of the states reachable
// from x0 under the dynamics and the hard bounds. An empty box proves the
// problem infeasible before any iteration; a state bound side that the box
// clears can never bind, and its row is left out of the iteration
// (MpcQpConfig::drop_redundant_rows): such a row cannot change the solution,
// yet its complementarity product would have to be driven to the tolerance
// like any other.
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "engine.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
void MpcQpEngine<NX, NU>::propagate_stage(int k, const StateVec& lo, const StateVec& hi) {
  const auto ulb = seg_u(bu_.lb, k);
  const auto uub = seg_u(bu_.ub, k);
  for (int i = 0; i < nx_; ++i) {
    double l = c_[k](i), h = c_[k](i);
    for (int j = 0; j < nx_; ++j) {
      const double a = A_[k](i, j);
      if (a > 0.0) {
        l += a * lo(j);
        h += a * hi(j);
      } else if (a < 0.0) {
        l += a * hi(j);
        h += a * lo(j);
      }
    }
    for (int j = 0; j < nu_; ++j) {
      const double b = B_[k](i, j);
      if (b > 0.0) {
        l += b * ulb(j);
        h += b * uub(j);
      } else if (b < 0.0) {
        l += b * uub(j);
        h += b * ulb(j);
      }
    }
    tx_(i) = l;
    tx2_(i) = h;
  }
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::presolve_infeasible() {
  // tx_ / tx2_ hold the lower / upper corner of an outer box of the reachable
  // set of x_k; an empty intersection with a hard state box, or a terminal
  // row whose interval misses d, proves infeasibility.
  // With drop_redundant_rows, a state bound side that the box (before its
  // intersection with the bounds) clears by the margin is marked in
  // bx_.drop (cleared by solve()); an infeasible problem keeps every row.
  const bool mark = options_.drop_redundant_rows;
  auto prove_infeasible = [&] {
    std::fill(bx_.drop.begin(), bx_.drop.end(), 0);
    summary_.dropped_rows = 0;
    return true;
  };
  StateVec lo = x0_, hi = x0_;
  for (int k = 0; k < n_; ++k) {
    propagate_stage(k, lo, hi);
    const int base = (k + 1) * nx_;
    for (int i = 0; i < nx_; ++i) {
      if (mark) {
        const double lb = bx_.lb(base + i), ub = bx_.ub(base + i);
        unsigned char& dr = bx_.drop[static_cast<std::size_t>(base) + static_cast<std::size_t>(i)];
        if (std::isfinite(lb) && tx_(i) > lb + kRedundantRowMargin * (1.0 + std::abs(lb))) dr |= 1U;
        if (std::isfinite(ub) && tx2_(i) < ub - kRedundantRowMargin * (1.0 + std::abs(ub)))
          dr |= 2U;
        summary_.dropped_rows += (dr & 1U) + (dr >> 1U);
      }
      if (bx_.w(base + i) == 0.0) {
        tx_(i) = std::max(tx_(i), bx_.lb(base + i));
        tx2_(i) = std::min(tx2_(i), bx_.ub(base + i));
      }
      const double scale = 1.0 + std::max(std::abs(tx_(i)), std::abs(tx2_(i)));
      if (std::isfinite(scale) && tx_(i) > tx2_(i) + kPresolveInfeasibleTol * scale)
        return prove_infeasible();
      if (tx_(i) > tx2_(i)) tx_(i) = tx2_(i) = 0.5 * (tx_(i) + tx2_(i));
    }
    lo = tx_;
    hi = tx2_;
  }
  for (int r = 0; r < nt_; ++r) {
    double l = 0.0, h = 0.0;
    for (int j = 0; j < nx_; ++j) {
      const double cc = C_(r, j);
      if (cc > 0.0) {
        l += cc * lo(j);
        h += cc * hi(j);
      } else if (cc < 0.0) {
        l += cc * hi(j);
        h += cc * lo(j);
      }
    }
    const double scale = 1.0 + std::abs(d_(r));
    if (d_(r) < l - kPresolveInfeasibleTol * scale || d_(r) > h + kPresolveInfeasibleTol * scale)
      return prove_infeasible();
  }
  return false;
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::presolve_and_start() {
  const bool propagate = options_.presolve_check || options_.drop_redundant_rows;
  if (propagate && presolve_infeasible() && options_.presolve_check) return false;
  start_point(warm_shift_);
  return true;
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                         \
  template void MpcQpEngine<NX, NU>::propagate_stage(                                           \
      int k, const MpcQpEngine<NX, NU>::StateVec& lo, const MpcQpEngine<NX, NU>::StateVec& hi); \
  template bool MpcQpEngine<NX, NU>::presolve_infeasible();                                     \
  template bool MpcQpEngine<NX, NU>::presolve_and_start();
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
