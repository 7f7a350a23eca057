// General rows of the MPC QP solver: lg_k <= D_k x_k + E_k u_k <= ug_k (as
// HPIPM's general constraints C, D, lg, ug). Each row is a box row on its
// value v = D x + E u, so the slack form, the Mehrotra steps and the tests
// are those of the box rows (box_rows.hpp, newton_step.cpp), in the group
// bg_ over the flat values. What is theirs is the map between v and the
// variables. Eliminating a row's slack and multiplier leaves the barrier
// weight s_j and gradient g_j on its value; through v = D x + E u they add
//   D' S D,  E' S E,  E' S D       to the stage Hessian (Q, R, S blocks)
//   D' g,    E' g                  to the stage gradient
// of the Newton system, so the Riccati recursion sees a denser stage cost
// and nothing else changes (Rao, Wright, Rawlings 1998, "Application of
// interior-point methods to model predictive control", JOTA 99, sec. 3).
#include <algorithm>
#include <cmath>

#include "engine.hpp"
#include "quadgnc/error.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_general_rows(int k, const Eigen::Ref<const Eigen::MatrixXd>& D,
                                           const Eigen::Ref<const Eigen::MatrixXd>& E,
                                           const Eigen::Ref<const Eigen::VectorXd>& lg,
                                           const Eigen::Ref<const Eigen::VectorXd>& ug,
                                           const Eigen::Ref<const Eigen::VectorXd>* weight) {
  check_stage(k, dims_.horizon, "general_rows");
  const int m = static_cast<int>(D.rows());
  const auto field = [k] { return stage_field("general_rows", k); };
  if (m > ngm_) throw InputError(field(), "more rows than MpcQpDims.ng_max");
  if (D.cols() != nx_) throw InputError(field(), "D must have nx columns");
  const bool has_e = E.size() > 0;
  if (has_e && (E.rows() != m || E.cols() != nu_))
    throw InputError(field(), "E must be rows x nu (or empty)");
  if (lg.size() != m || ug.size() != m)
    throw InputError(field(), "lg, ug must have one entry per row");
  if (weight != nullptr && weight->size() != m)
    throw InputError(field(), "weight must have one entry per row");
  if (!all_finite(D) || (has_e && !all_finite(E))) throw InputError(field(), "D, E must be finite");
  for (int i = 0; i < m; ++i) {
    if (std::isnan(lg(i)) || std::isnan(ug(i)) || lg(i) == kInf || ug(i) == -kInf)
      throw InputError(field(), "NaN or wrong-signed infinite bound");
    if (lg(i) > ug(i)) throw InputError(field(), "lg > ug");
    if (weight != nullptr && !(std::isfinite((*weight)(i)) && (*weight)(i) >= 0.0))
      throw InputError(field(), "weight must be finite and >= 0");
  }
  ng_[k] = m;
  const int base = k * ngm_;
  Dg_[k].topRows(m) = D;
  if (has_e) {
    Eg_[k].topRows(m) = E;
  } else {
    Eg_[k].topRows(m).setZero();
  }
  // Rows beyond m stay in the flat layout with infinite bounds: the compact
  // row list of each solve leaves them out.
  bg_.lb.segment(base, ngm_).setConstant(-kInf);
  bg_.ub.segment(base, ngm_).setConstant(kInf);
  bg_.w.segment(base, ngm_).setZero();
  bg_.lb.segment(base, m) = lg;
  bg_.ub.segment(base, m) = ug;
  if (weight != nullptr) bg_.w.segment(base, m) = *weight;
}

template <int NX, int NU>
int MpcQpEngine<NX, NU>::general_rows(int k) const {
  check_stage(k, dims_.horizon, "general_rows");
  return ng_[k];
}

template <int NX, int NU>
Eigen::VectorXd MpcQpEngine<NX, NU>::general_multiplier(int k, bool lower) const {
  check_stage(k, dims_.horizon, "general_multiplier");
  return (lower ? bg_.ll : bg_.lu).segment(Eigen::Index{k} * ngm_, ng_[k]);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::general_values(const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                                         Eigen::VectorXd& v) const {
  for (int k = 0; k <= n_; ++k) {
    const int m = ng_[k];
    if (m == 0) continue;
    auto vk = v.segment(Eigen::Index{k} * ngm_, m);
    vk.noalias() = Dg_[k].topRows(m).lazyProduct(seg_x(x, k));
    if (k < n_) vk.noalias() += Eg_[k].topRows(m).lazyProduct(seg_u(u, k));
  }
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::general_newton_terms() {
  hg_on_ = bg_.m > 0;
  if (!hg_on_) return;
  for (int k = 0; k <= n_; ++k) {
    const int m = ng_[k];
    if (m == 0) continue;
    const int base = k * ngm_;
    const auto g = bg_.g.segment(base, m);
    const auto D = Dg_[k].topRows(m);
    const auto E = Eg_[k].topRows(m);
    MatXX& hq = hg_q_[k];
    MatUU& hr = hg_r_[k];
    MatUX& hs = hg_s_[k];
    hq.setZero();
    hr.setZero();
    hs.setZero();
    for (int i = 0; i < m; ++i) {
      const double s = bg_.D(base + i);
      if (s == 0.0) continue;
      const auto d = D.row(i);
      hq.noalias() += (s * d.transpose()).lazyProduct(d);
      if (k < n_) {
        const auto e = E.row(i);
        hr.noalias() += (s * e.transpose()).lazyProduct(e);
        hs.noalias() += (s * e.transpose()).lazyProduct(d);
      }
    }
    if (k >= 1) seg_x(gx_, k).noalias() += D.transpose().lazyProduct(g);
    if (k < n_) seg_u(gu_, k).noalias() += E.transpose().lazyProduct(g);
  }
}

template <int NX, int NU>
bool MpcQpEngine<NX, NU>::general_within(double tol) {
  if (bg_.m == 0) return true;
  // The values at the point x + dx, u + du (in dgv_, free at this time).
  sdx_.head((n_ + 1) * nx_) = x_.head((n_ + 1) * nx_) + dx_.head((n_ + 1) * nx_);
  sdu_.head(n_ * nu_) = u_.head(n_ * nu_) + du_.head(n_ * nu_);
  general_values(sdx_, sdu_, dgv_);
  for (int k = 0; k <= n_; ++k) {
    for (int i = k * ngm_; i < k * ngm_ + ng_[k]; ++i) {
      const double v = dgv_(i);
      if (!(v >= bg_.lb(i) - tol && v <= bg_.ub(i) + tol)) return false;
    }
  }
  return true;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::general_soft_penalty() const {
  double f = 0.0;
  for (int k = 0; k <= n_; ++k) {
    for (int i = 0; i < ng_[k]; ++i) {
      const int r = k * ngm_ + i;
      if (!(bg_.w(r) > 0.0)) continue;
      double v = Dg_[k].row(i).dot(xs(k));
      if (k < n_) v += Eg_[k].row(i).dot(us(k));
      f += bg_.w(r) * (std::max(0.0, bg_.lb(r) - v) + std::max(0.0, v - bg_.ub(r)));
    }
  }
  return f;
}

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                         \
  template void MpcQpEngine<NX, NU>::set_general_rows(                                          \
      int k, const Eigen::Ref<const Eigen::MatrixXd>& D,                                        \
      const Eigen::Ref<const Eigen::MatrixXd>& E, const Eigen::Ref<const Eigen::VectorXd>& lg,  \
      const Eigen::Ref<const Eigen::VectorXd>& ug, const Eigen::Ref<const Eigen::VectorXd>* w); \
  template int MpcQpEngine<NX, NU>::general_rows(int k) const;                                  \
  template Eigen::VectorXd MpcQpEngine<NX, NU>::general_multiplier(int k, bool lower) const;    \
  template void MpcQpEngine<NX, NU>::general_values(                                            \
      const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::VectorXd& v) const;            \
  template void MpcQpEngine<NX, NU>::general_newton_terms();                                    \
  template bool MpcQpEngine<NX, NU>::general_within(double tol);                                \
  template double MpcQpEngine<NX, NU>::general_soft_penalty() const;
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
