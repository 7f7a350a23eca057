// Box rows: sizing, the compact row list of each solve, and the flat
// multipliers of the results.
#include "box_rows.hpp"

#include <cmath>

#include "dense_kernels.hpp"

namespace quadgnc::opt::detail {

void Boxes::resize(int n) {
  for (Eigen::VectorXd* v : {&lb, &ub, &w, &ll, &lu, &D, &g}) v->setZero(n);
  lb.setConstant(-kInf);
  ub.setConstant(kInf);
  // Each variable gives at most two rows.
  idx.assign(2 * static_cast<std::size_t>(n), 0);
  drop.assign(static_cast<std::size_t>(n), 0);
  act.assign(2 * static_cast<std::size_t>(n), 0);
  for (Eigen::VectorXd* v :
       {&sg, &b, &cw, &wd, &t, &l, &s, &e, &dt, &dl, &ds, &de, &r, &rb, &a, &d, &pt, &ps, &kt, &kl})
    v->setZero(2 * Eigen::Index{n});
  m = nh = 0;
}

void Boxes::build(int begin, int end) {
  m = 0;
  bool any_soft = false;
  for (int pass = 0; pass < 2; ++pass) {  // hard rows, then soft rows
    if (pass == 1 && !any_soft) break;
    for (int i = begin; i < end; ++i) {
      const bool soft = w(i) > 0.0;
      any_soft = any_soft || soft;
      if (soft != (pass == 1)) continue;
      const bool fl = std::isfinite(lb(i)), fu = std::isfinite(ub(i));
      const double width = (fl && fu) ? ub(i) - lb(i) : kInf;
      const double pad = width == 0.0 && !soft ? kFixedBoxPad * (1.0 + std::abs(lb(i))) : 0.0;
      if (fl && (drop[i] & 1U) == 0) {
        idx[m] = i, sg(m) = 1.0, b(m) = lb(i) - pad, cw(m) = w(i), wd(m) = width;
        l(m) = ll(i);
        ++m;
      }
      if (fu && (drop[i] & 2U) == 0) {
        idx[m] = i, sg(m) = -1.0, b(m) = ub(i) + pad, cw(m) = w(i), wd(m) = width;
        l(m) = lu(i);
        ++m;
      }
    }
    if (pass == 0) nh = m;
  }
}

void Boxes::scatter_multipliers(int begin, int end) {
  ll.segment(begin, end - begin).setZero();
  lu.segment(begin, end - begin).setZero();
  for (int j = 0; j < m; ++j) (sg(j) > 0.0 ? ll : lu)(idx[j]) = l(j);
}

}  // namespace quadgnc::opt::detail
