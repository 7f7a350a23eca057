// Riccati-based primal-dual interior point for linear MPC (see mpc_qp.hpp).
//
// Notation of the box rows (one per finite bound side, flat over stages):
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
// multipliers are the new costates pi+ and terminal multiplier nu+.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <tuple>
#include <type_traits>
#ifdef QUADGNC_OPT_TRACE
#include <cstdio>
#endif

#include "quadgnc/error.hpp"
#include "quadgnc/opt/mpc_qp.hpp"

namespace quadgnc::opt {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Work of one factorisation in units of one Newton solve (warm_check's
// bookkeeping): measured 3-4 on the 9-state problems.
constexpr double kFactorizeWork = 3.0;
// y <- L^{-1} y and y <- L^{-T} y on the leading m x m block of a lower
// triangular L (the active-set phase's factor of G_AA), both over the
// contiguous columns of L: an axpy per column forward, a dot product per
// column backward. (Row by row, the inner loops read L with stride m and
// form each y(a) by a chain of dependent subtractions: 7 % of a
// tracking-figure8-N30 solve.)
template <typename MatL>
void lower_solve(const MatL& L, int m, Eigen::VectorXd& y) {
  for (int b = 0; b < m; ++b) {
    y(b) /= L(b, b);
    const int rest = m - b - 1;
    y.segment(b + 1, rest) -= y(b) * L.col(b).segment(b + 1, rest);
  }
}
template <typename MatL>
void lower_tsolve(const MatL& L, int m, Eigen::VectorXd& y) {
  for (int a = m - 1; a >= 0; --a) {
    const int rest = m - a - 1;
    y(a) = (y(a) - L.col(a).segment(a + 1, rest).dot(y.segment(a + 1, rest))) / L(a, a);
  }
}
// The same stored bytes (equal values; a -0.0 for a 0.0 counts as a change,
// which only costs a factorisation). Both are plain contiguous matrices.
template <typename M1, typename M2>
bool same_bytes(const M1& a, const M2& b) {
  static_assert(std::is_same_v<typename M1::Scalar, double> &&
                std::is_same_v<typename M2::Scalar, double>);
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}
// steady_clock now, in us (the active-set phase's time budget).
double steady_us() {
  return std::chrono::duration<double, std::micro>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
// Stage costs of small fixed size keep their dense products (they vectorise,
// and a few nonzeros save nothing there): no nonzero lists for Q_k, S_k.
template <int NX>
constexpr bool kDenseCost = NX != Eigen::Dynamic&& NX <= 4;
// A hard box with lb == ub has no interior: its two rows can only meet with
// both slacks 0, where the barrier terms are infinite and the dual residual
// is lost in rounding. Its rows are moved apart by this much (relative to
// the value) on each side, far inside the accuracy of hard bounds (1e-9);
// their slacks still start at the usual floor.
constexpr double kFixedBoxPad = 1e-10;

template <typename Derived>
bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

std::string stage_field(const char* field, int k) {
  return std::string(field) + "[" + std::to_string(k) + "]";
}

// Least slack of a bound row at a starting point: the floor, but at most half
// the box width so that both sides of a narrow box start inside it. A box of
// zero width (lb == ub) has no inside; its rows start at the floor (0 would
// divide the barrier terms by zero).
double slack_floor(double floor, double width) {
  return width > 0.0 ? std::min(floor, 0.5 * width) : floor;
}
}  // namespace

const char* ToString(SolveStatus status) noexcept {
  switch (status) {
    case SolveStatus::kNotRun:
      return "not_run";
    case SolveStatus::kSolved:
      return "solved";
    case SolveStatus::kSolvedInaccurate:
      return "solved_inaccurate";
    case SolveStatus::kIterationLimit:
      return "iteration_limit";
    case SolveStatus::kTimeLimit:
      return "time_limit";
    case SolveStatus::kPrimalInfeasible:
      return "primal_infeasible";
    case SolveStatus::kDualInfeasible:
      return "dual_infeasible";
    case SolveStatus::kNumericalFailure:
      return "numerical_failure";
  }
  return "unknown";
}

std::string MpcQpConfig::validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (max_iterations < 1) return "max_iterations: must be >= 1";
  if (!std::isfinite(time_limit_us) || time_limit_us < 0.0)
    return "time_limit_us: must be finite and >= 0 (0 = no limit)";
  if (!positive(tol_primal)) return "tol_primal: must be positive and finite";
  if (!positive(tol_dual)) return "tol_dual: must be positive and finite";
  if (!positive(tol_gap)) return "tol_gap: must be positive and finite";
  if (!positive(tol_gap_abs)) return "tol_gap_abs: must be positive and finite";
  if (!positive(tol_gap_objective)) return "tol_gap_objective: must be positive and finite";
  if (!(fraction_to_boundary > 0.0 && fraction_to_boundary < 1.0))
    return "fraction_to_boundary: must be in (0, 1)";
  if (!std::isfinite(regularization) || regularization < 0.0)
    return "regularization: must be finite and >= 0";
  if (!positive(initial_slack)) return "initial_slack: must be positive and finite";
  if (!positive(projection_floor)) return "projection_floor: must be positive and finite";
  if (!positive(warm_floor)) return "warm_floor: must be positive and finite";
  if (warm_backoff_limit < 0) return "warm_backoff_limit: must be >= 0";
  if (!positive(divergence_threshold)) return "divergence_threshold: must be positive and finite";
  if (!std::isfinite(fold_condition_limit) || fold_condition_limit < 1.0)
    return "fold_condition_limit: must be finite and >= 1";
  if (newton_refinement < 0 || newton_refinement > 10)
    return "newton_refinement: must be in [0, 10]";
  if (active_set_limit < 0 || active_set_limit > 1000)
    return "active_set_limit: must be in [0, 1000]";
  return {};
}

void MpcQpConfig::check() const {
  const std::string reason = validate();
  if (!reason.empty()) {
    const auto colon = reason.find(':');
    throw InputError("MpcQpConfig." + reason.substr(0, colon), reason.substr(colon + 2));
  }
}

std::string MpcQpSummary::BriefReport() const {
  std::ostringstream os;
  os << "status " << ToString(status) << ", iterations " << iterations << ", objective "
     << objective << ", primal residual " << primal_residual << ", dual residual " << dual_residual
     << ", gap " << gap << ", time " << solve_time_us << " us"
     << (warm_started ? " (warm)" : " (cold)");
  if (active_set_rows > 0) os << ", active-set phase: " << active_set_rows << " rows";
  if (polished) os << ", crossover";
  if (reused_factorization) os << ", reused factorisation";
  return os.str();
}

namespace {
// X <- L^{-1} X and X <- L^{-T} X in place, L the lower triangle of a
// Cholesky factor of small fixed size, by row operations on X (Eigen's
// triangular solves with a matrix right-hand side take a generic blocked path
// that costs more than the whole Riccati step at these sizes).
// ByColumns: X is given as its transpose Xt (Xt <- Xt L^{-T}, Xt <- Xt L^{-1}),
// so that each row operation is a contiguous column update (nu x nx gains and
// sensitivities of a Riccati stage: their strided rows cost twice the
// instructions); every entry sees the same operations in the same order.
template <bool ByColumns, typename MatX>
auto line(MatX& X, Eigen::Index i) {
  if constexpr (ByColumns) {
    return X.col(i);
  } else {
    return X.row(i);
  }
}
template <bool ByColumns = false, typename MatL, typename MatX>
void chol_forward(const MatL& L, MatX& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index l = 0; l < i; ++l) line<ByColumns>(X, i) -= L(i, l) * line<ByColumns>(X, l);
    line<ByColumns>(X, i) /= L(i, i);
  }
}
template <bool ByColumns = false, typename MatL, typename MatX>
void chol_backward(const MatL& L, MatX& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index i = n - 1; i >= 0; --i) {
    for (Eigen::Index l = i + 1; l < n; ++l)
      line<ByColumns>(X, i) -= L(l, i) * line<ByColumns>(X, l);
    line<ByColumns>(X, i) /= L(i, i);
  }
}
// y += M x and y += M' x over the nonzeros of M (A_k, B_k of a sparse stage).
template <typename NzT, typename X, typename Y>
void nz_mul_add(const NzT* nz, int cnt, const X& x, Y& y) {
  for (int t = 0; t < cnt; ++t) y(nz[t].i) += nz[t].v * x(nz[t].j);
}
template <typename NzT, typename X, typename Y>
void nz_tmul_add(const NzT* nz, int cnt, const X& x, Y& y) {
  for (int t = 0; t < cnt; ++t) y(nz[t].j) += nz[t].v * x(nz[t].i);
}
// Y = X M over the nonzeros of M (column-major order, as set_dynamics stores
// them): the first nonzero of a column assigns it, so Y needs no clearing
// (the memsets of the cleared products were 4 % of a tbvp-thesis-N150 solve).
template <typename NzT, typename MatX, typename MatY>
void nz_col_product(const NzT* nz, int cnt, const MatX& X, MatY& Y) {
  int t = 0;
  for (int j = 0; j < static_cast<int>(Y.cols()); ++j) {
    if (t < cnt && nz[t].j == j) {
      Y.col(j) = nz[t].v * X.col(nz[t].i);
      for (++t; t < cnt && nz[t].j == j; ++t) Y.col(j) += nz[t].v * X.col(nz[t].i);
    } else {
      Y.col(j).setZero();
    }
  }
}
// Y += X M over the nonzeros of M.
template <typename NzT, typename MatX, typename MatY>
void nz_col_add(const NzT* nz, int cnt, const MatX& X, MatY& Y) {
  for (int t = 0; t < cnt; ++t) Y.col(nz[t].j) += nz[t].v * X.col(nz[t].i);
}
// Y = X M for M = diag(d) + the off-diagonal nonzeros of a sparse A_k: the
// diagonal is one vectorised column scaling, not one column update per entry
// (A_k of an integrator chain has ones on it: half of its nonzeros).
template <typename Vec, typename NzT, typename MatX, typename MatY>
void diag_nz_col_product(const Vec& d, const NzT* off, int cnt, const MatX& X, MatY& Y) {
  Y.noalias() = X * d.asDiagonal();
  nz_col_add(off, cnt, X, Y);
}
// Y = C + X M for the same M (one pass over Y for C and the diagonal).
template <typename MatC, typename Vec, typename NzT, typename MatX, typename MatY>
void diag_nz_col_product_plus(const MatC& C, const Vec& d, const NzT* off, int cnt, const MatX& X,
                              MatY& Y) {
  Y.noalias() = C + X * d.asDiagonal();
  nz_col_add(off, cnt, X, Y);
}
// Symmetric n x n results formed on their lower triangle only (then mirrored
// up) split their columns at kLowerSplit: the columns from it on are updated
// on their last n - kLowerSplit rows, a fixed-size tail. 0: no split (a
// run-time size, or too small to gain), every column in full.
template <int kN>
constexpr int kLowerSplit = kN == Eigen::Dynamic || kN < 4 ? 0 : kN / 2;
// The same for a symmetric Y whose upper triangle is then mirrored from the
// lower one; the block above the right columns' tails is left as it was.
template <typename MatC, typename Vec, typename NzT, typename MatX, typename MatY>
void diag_nz_col_product_plus_lower(const MatC& C, const Vec& d, const NzT* off, int cnt,
                                    const MatX& X, MatY& Y) {
  constexpr int kN = MatY::RowsAtCompileTime;
  constexpr int kHalf = kLowerSplit<kN>;
  if constexpr (kHalf == 0) {
    diag_nz_col_product_plus(C, d, off, cnt, X, Y);
  } else {
    constexpr int kRest = kN - kHalf;
    Y.template leftCols<kHalf>().noalias() =
        C.template leftCols<kHalf>() +
        X.template leftCols<kHalf>() * d.template head<kHalf>().asDiagonal();
    Y.template bottomRightCorner<kRest, kRest>().noalias() =
        C.template bottomRightCorner<kRest, kRest>() +
        X.template bottomRightCorner<kRest, kRest>() * d.template tail<kRest>().asDiagonal();
    for (int t = 0; t < cnt; ++t) {
      const int j = off[t].j;
      if (j < kHalf) {
        Y.col(j) += off[t].v * X.col(off[t].i);
      } else {
        Y.col(j).template tail<kRest>() += off[t].v * X.col(off[t].i).template tail<kRest>();
      }
    }
  }
}
// A = L L' in place: L in the lower triangle (the strict upper one is left
// as it was and never read). False when a pivot is not positive (or NaN).
// At the input sizes of a Riccati step (1-4) this is a few dozen
// operations; Eigen's LLT also forms the matrix's l1 norm and takes its
// generic path (3 % of a tracking-thesis-N150 solve).
template <typename Mat>
bool chol_factor(Mat& A) {
  const Eigen::Index n = A.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = A(j, j);
    for (Eigen::Index l = 0; l < j; ++l) d -= A(j, l) * A(j, l);
    if (!(d > 0.0)) return false;
    d = std::sqrt(d);
    A(j, j) = d;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = A(i, j);
      for (Eigen::Index l = 0; l < j; ++l) v -= A(i, l) * A(j, l);
      A(i, j) = v / d;
    }
  }
  return true;
}
// X <- (L L')^{-1} X.
template <bool ByColumns = false, typename MatL, typename MatX>
void chol_solve(const MatL& L, MatX& X) {
  chol_forward<ByColumns>(L, X);
  chol_backward<ByColumns>(L, X);
}
// C += Xt Y for Xt of nx x nu (nu small) as nu column updates of length nx
// per column of C, which vectorise.
template <typename MatC, typename MatXt, typename MatY>
void add_prod(MatC& C, const MatXt& Xt, const MatY& Y) {
  for (Eigen::Index j = 0; j < C.cols(); ++j)
    for (Eigen::Index l = 0; l < Xt.cols(); ++l) C.col(j) += Xt.col(l) * Y(l, j);
}
// The lower triangle of C -= Yt Yt' (Yt of nx x nu), for a symmetric C
// whose upper triangle is then mirrored from it (split at kLowerSplit).
template <typename MatC, typename MatYt>
void sub_prod_self_lower(MatC& C, const MatYt& Yt) {
  constexpr int kN = MatC::RowsAtCompileTime;
  constexpr int kHalf = kLowerSplit<kN>;
  const Eigen::Index n = C.cols();
  const Eigen::Index split = kHalf == 0 ? n : kHalf;
  for (Eigen::Index j = 0; j < split; ++j)
    for (Eigen::Index l = 0; l < Yt.cols(); ++l) C.col(j) -= Yt.col(l) * Yt(j, l);
  if constexpr (kHalf != 0) {
    for (Eigen::Index j = split; j < n; ++j)
      for (Eigen::Index l = 0; l < Yt.cols(); ++l)
        C.col(j).template tail<kN - kHalf>() -= Yt.col(l).template tail<kN - kHalf>() * Yt(j, l);
  }
}
}  // namespace

template <int NX, int NU>
void MpcQpSolver<NX, NU>::Boxes::resize(int n) {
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

template <int NX, int NU>
void MpcQpSolver<NX, NU>::Boxes::build(int begin, int end) {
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

template <int NX, int NU>
void MpcQpSolver<NX, NU>::Boxes::scatter_multipliers(int begin, int end) {
  ll.segment(begin, end - begin).setZero();
  lu.segment(begin, end - begin).setZero();
  for (int j = 0; j < m; ++j) (sg(j) > 0.0 ? ll : lu)(idx[j]) = l(j);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::setup(const MpcQpDims& dims, const MpcQpConfig& options) {
  options.check();
  if (dims.horizon < 1) throw InputError("MpcQpDims.horizon", "must be >= 1");
  if (dims.nx < 1 || (NX != Eigen::Dynamic && dims.nx != NX))
    throw InputError("MpcQpDims.nx", "must be >= 1 and equal the template size");
  if (dims.nu < 1 || (NU != Eigen::Dynamic && dims.nu != NU))
    throw InputError("MpcQpDims.nu", "must be >= 1 and equal the template size");
  if (dims.n_terminal < 0 || dims.n_terminal > dims.nx)
    throw InputError("MpcQpDims.n_terminal", "must be in [0, nx]");
  dims_ = dims;
  options_ = options;
  nx_ = dims.nx;
  nu_ = dims.nu;
  nt_ = dims.n_terminal;
  n_ = dims.horizon;
  const int N = dims.horizon;
  const MatXX I = MatXX::Identity(nx_, nx_);
  A_.assign(N, I);
  B_.assign(N, MatXU::Zero(nx_, nu_));
  a_nz_.assign(static_cast<std::size_t>(N) * nx_ * nx_, Nz{0, 0, 0.0});
  b_nz_.assign(static_cast<std::size_t>(N) * nx_ * nu_, Nz{0, 0, 0.0});
  a_cnt_.assign(N, 0);
  b_cnt_.assign(N, 0);
  sparse_.assign(N, 0);
  a_diag_.assign(N, StateVec::Ones(nx_));
  a_off_.assign(static_cast<std::size_t>(N) * nx_ * nx_, Nz{0, 0, 0.0});
  a_off_cnt_.assign(N, 0);
  PA_ = MatXX::Zero(nx_, nx_);
  Yt_ = MatXX::Zero(nx_, nx_);
  PB_ = MatXU::Zero(nx_, nu_);
  WtB_ = MatXU::Zero(nx_, nu_);
  c_.assign(N, StateVec::Zero(nx_));
  Q_.assign(N + 1, MatXX::Zero(nx_, nx_));
  R_.assign(N + 1, MatUU::Zero(nu_, nu_));
  S_.assign(N + 1, MatUX::Zero(nu_, nx_));
  q_nz_.assign(static_cast<std::size_t>(N + 1) * nx_ * nx_, Nz{0, 0, 0.0});
  s_nz_.assign(static_cast<std::size_t>(N + 1) * nu_ * nx_, Nz{0, 0, 0.0});
  q_cnt_.assign(N + 1, 0);
  s_cnt_.assign(N + 1, 0);
  q_.assign(N + 1, StateVec::Zero(nx_));
  r_.assign(N + 1, InputVec::Zero(nu_));
  x0_ = StateVec::Zero(nx_);
  C_ = MatXX::Zero(nx_, nx_);
  d_ = StateVec::Zero(nx_);
  // Flat sizes in Eigen::Index (no int products widened on use).
  const Eigen::Index n_states = Eigen::Index{N + 1} * nx_, n_inputs = Eigen::Index{N} * nu_,
                     n_defects = Eigen::Index{N} * nx_;
  bx_.resize((N + 1) * nx_);
  bu_.resize(N * nu_);
  x_.setZero(n_states);
  u_.setZero(n_inputs);
  pi_.setZero(n_states);
  tnu_ = StateVec::Zero(nx_);
  rdyn_.setZero(n_defects);
  prd_.setZero(n_defects);
  rx_.setZero(n_states);
  ru_.setZero(n_inputs);
  rterm_ = StateVec::Zero(nx_);
  dx_.setZero(n_states);
  du_.setZero(n_inputs);
  pip_.setZero(n_states);
  nup_ = StateVec::Zero(nx_);
  for (Eigen::VectorXd* v : {&ex_, &sdx_, &spip_}) v->setZero(n_states);
  for (Eigen::VectorXd* v : {&eu_, &sdu_}) v->setZero(n_inputs);
  edyn_.setZero(n_defects);
  eterm_ = StateVec::Zero(nx_);
  snup_ = StateVec::Zero(nx_);
  znu_ = StateVec::Zero(nx_);
  dnu_ = StateVec::Zero(nx_);
  P_.assign(N + 1, MatXX::Zero(nx_, nx_));
  K_.assign(N, MatUX::Zero(nu_, nx_));
  Mk_.assign(N, MatUX::Zero(nu_, nx_));
  Wk_.assign(N + 1, MatXX::Zero(nx_, nx_));
  Re_L_.assign(static_cast<std::size_t>(N), MatUU::Identity(nu_, nu_));
  pvec_.setZero(n_states);
  kvec_.setZero(n_inputs);
  gx_.setZero(n_states);
  gu_.setZero(n_inputs);
  hx_.setZero(n_states);
  hu_.setZero(n_inputs);
  G_ = MatXX::Zero(nx_, nx_);
  Gf_ = MatXX::Zero(nx_, nx_);
  G_llt_.compute(MatXX::Identity(nx_, nx_));
  fold_ = 0;
  eq_factor_ = EqFactor::kNone;
  eq_P_ = P_;
  eq_Wk_ = Wk_;
  eq_K_ = K_;
  eq_Mk_ = Mk_;
  eq_Re_L_ = Re_L_;
  eq_G_ = G_;
  eq_Gf_ = Gf_;
  eq_G_llt_.compute(MatXX::Identity(nx_, nx_));
  eq_fold_ = 0;
  fold_dnu0_ = StateVec::Zero(nx_);
  nu_rhs_ = StateVec::Zero(nx_);
  AtP_ = MatXX::Zero(nx_, nx_);
  BtP_ = MatUX::Zero(nu_, nx_);
  Ge_ = MatUX::Zero(nu_, nx_);
  GeT_ = MatXU::Zero(nx_, nu_);
  KT_ = MatXU::Zero(nx_, nu_);
  RBWT_ = MatXU::Zero(nx_, nu_);
  Re_ = MatUU::Zero(nu_, nu_);
  tx_ = StateVec::Zero(nx_);
  tx2_ = StateVec::Zero(nx_);
  tu_ = InputVec::Zero(nu_);
  products_.setZero(2 * (Eigen::Index{N + 1} * nx_ + Eigen::Index{N} * nu_));
  size_active_set();
  objective_constant_ = 0.0;
  has_solution_ = false;
  prev_n_ = n_;
  blocks_ = warm_skip_left_ = 0;
  check_solved_ = false;
  check_ok_ = true;
  warm_requests_ = 0;
  cost_check_ = cost_warm_ = -1.0;
  summary_ = MpcQpSummary{};
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::check_stage(int k, int last, const char* field) const {
  if (nx_ == 0) throw InputError(field, "setup() has not been called");
  if (k < 0 || k > last) throw InputError(stage_field(field, k), "stage index out of range");
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_options(const MpcQpConfig& options) {
  options.check();
  options_ = options;
  data_changed();
  if (options_.active_set_limit > as_cap_) size_active_set();
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::size_active_set() {
  // One column more than the limit: the entering row's response.
  as_cap_ = options_.active_set_limit;
  const Eigen::Index nz = Eigen::Index{dims_.horizon + 1} * nx_ + Eigen::Index{dims_.horizon} * nu_;
  as_v_.setZero(nz, as_cap_ + 1);
  as_l_.setZero(as_cap_ + 1, as_cap_ + 1);
  as_row_.assign(static_cast<std::size_t>(as_cap_) + 1, 0);
  for (Eigen::VectorXd* v : {&as_lam_, &as_y_, &as_w_}) v->setZero(as_cap_ + 1);
  as_comp_.assign(2 * static_cast<std::size_t>(nz), 0);
  as_cidx_.assign(static_cast<std::size_t>(nz), 0);
  as_sg_.setZero(2 * nz);
  as_b_.setZero(2 * nz);
  as_z_.setZero(nz);
  as_dz_.setZero(nz);
  as_lo_.setZero(nz);
  as_hi_.setZero(nz);
  as_lo_row_.assign(static_cast<std::size_t>(nz), -1);
  as_hi_row_.assign(static_cast<std::size_t>(nz), -1);
  as_zero_dyn_.setZero(Eigen::Index{dims_.horizon} * nx_);
  as_zero_prd_.setZero(Eigen::Index{dims_.horizon} * nx_);
  keep_x_.setZero(Eigen::Index{dims_.horizon + 1} * nx_);
  keep_pi_.setZero(Eigen::Index{dims_.horizon + 1} * nx_);
  keep_u_.setZero(Eigen::Index{dims_.horizon} * nu_);
  keep_nu_ = StateVec::Zero(nx_);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_horizon(int n_active) {
  if (n_active < 1 || n_active > dims_.horizon)
    throw InputError("horizon", "must be in [1, setup horizon]");
  if (n_active != n_) data_changed();
  n_ = n_active;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_initial_state(const StateVec& x0) {
  if (x0.size() != nx_ || !all_finite(x0)) throw InputError("x0", "must be finite, size nx");
  x0_ = x0;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_dynamics(int k, const MatXX& A, const MatXU& B, const StateVec& c) {
  check_stage(k, dims_.horizon - 1, "dynamics");
  if (A.rows() != nx_ || A.cols() != nx_ || !all_finite(A))
    throw InputError(stage_field("A", k), "must be finite, nx x nx");
  if (B.rows() != nx_ || B.cols() != nu_ || !all_finite(B))
    throw InputError(stage_field("B", k), "must be finite, nx x nu");
  if (c.size() != nx_ || !all_finite(c)) throw InputError(stage_field("c", k), "must be finite");
  if (eq_factor_ != EqFactor::kNone && !(same_bytes(A_[k], A) && same_bytes(B_[k], B)))
    data_changed();
  A_[k] = A;
  B_[k] = B;
  // Record the nonzeros; the sparse products pay off below half density.
  int na = 0, nb = 0;
  Nz* an = a_nz_.data() + static_cast<std::size_t>(k) * nx_ * nx_;
  Nz* bn = b_nz_.data() + static_cast<std::size_t>(k) * nx_ * nu_;
  for (int j = 0; j < nx_; ++j)
    for (int i = 0; i < nx_; ++i)
      if (A(i, j) != 0.0) an[na++] = Nz{i, j, A(i, j)};
  for (int j = 0; j < nu_; ++j)
    for (int i = 0; i < nx_; ++i)
      if (B(i, j) != 0.0) bn[nb++] = Nz{i, j, B(i, j)};
  a_cnt_[k] = na;
  b_cnt_[k] = nb;
  a_diag_[k] = A.diagonal();
  Nz* ao = a_off_.data() + static_cast<std::size_t>(k) * nx_ * nx_;
  int no = 0;
  for (int t = 0; t < na; ++t)
    if (an[t].i != an[t].j) ao[no++] = an[t];
  a_off_cnt_[k] = no;
  sparse_[k] = 2 * na <= nx_ * nx_ ? 1 : 0;
  c_[k] = c;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_dynamics_all(const MatXX& A, const MatXU& B, const StateVec& c) {
  for (int k = 0; k < dims_.horizon; ++k) set_dynamics(k, A, B, c);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_cost(int k, const MatXX& Q, const MatUU& R, const MatUX& S,
                                   const StateVec& q, const InputVec& r) {
  check_stage(k, dims_.horizon, "cost");
  if (Q.rows() != nx_ || Q.cols() != nx_ || !all_finite(Q))
    throw InputError(stage_field("Q", k), "must be finite, nx x nx");
  if (R.rows() != nu_ || R.cols() != nu_ || !all_finite(R))
    throw InputError(stage_field("R", k), "must be finite, nu x nu");
  if (S.rows() != nu_ || S.cols() != nx_ || !all_finite(S))
    throw InputError(stage_field("S", k), "must be finite, nu x nx");
  // A symmetric Q or R is stored as given (0.5 (Q + Q') = Q exactly); an
  // asymmetric one never compares equal and always counts as changed.
  if (eq_factor_ != EqFactor::kNone &&
      !(same_bytes(Q_[k], Q) && same_bytes(R_[k], R) && same_bytes(S_[k], S)))
    data_changed();
  Q_[k] = 0.5 * (Q + Q.transpose());
  R_[k] = 0.5 * (R + R.transpose());
  S_[k] = S;
  set_linear_cost(k, q, r);
  if constexpr (kDenseCost<NX>) return;
  int nq = 0, ns = 0;
  Nz* qn = q_nz_.data() + static_cast<std::size_t>(k) * nx_ * nx_;
  Nz* sn = s_nz_.data() + static_cast<std::size_t>(k) * nu_ * nx_;
  for (int j = 0; j < nx_; ++j) {
    for (int i = 0; i < nx_; ++i)
      if (Q_[k](i, j) != 0.0) qn[nq++] = Nz{i, j, Q_[k](i, j)};
    for (int i = 0; i < nu_; ++i)
      if (S(i, j) != 0.0) sn[ns++] = Nz{i, j, S(i, j)};
  }
  q_cnt_[k] = nq;
  s_cnt_[k] = ns;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_cost_all(const MatXX& Q, const MatUU& R, const MatUX& S,
                                       const StateVec& q, const InputVec& r) {
  for (int k = 0; k <= dims_.horizon; ++k) set_cost(k, Q, R, S, q, r);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_linear_cost(int k, const StateVec& q, const InputVec& r) {
  check_stage(k, dims_.horizon, "cost");
  if (q.size() != nx_ || !all_finite(q)) throw InputError(stage_field("q", k), "must be finite");
  if (r.size() != nu_ || !all_finite(r)) throw InputError(stage_field("r", k), "must be finite");
  q_[k] = q;
  r_[k] = r;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_state_bounds(int k, const StateVec& lb, const StateVec& ub) {
  check_stage(k, dims_.horizon, "state_bounds");
  if (lb.size() != nx_ || ub.size() != nx_)
    throw InputError(stage_field("state_bounds", k), "size must be nx");
  for (int i = 0; i < nx_; ++i) {
    if (std::isnan(lb(i)) || std::isnan(ub(i)) || lb(i) == kInf || ub(i) == -kInf)
      throw InputError(stage_field("state_bounds", k), "NaN or wrong-signed infinite bound");
    if (lb(i) > ub(i)) throw InputError(stage_field("state_bounds", k), "lb > ub");
  }
  seg_x(bx_.lb, k) = lb;
  seg_x(bx_.ub, k) = ub;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_state_bounds_all(const StateVec& lb, const StateVec& ub) {
  for (int k = 0; k <= dims_.horizon; ++k) set_state_bounds(k, lb, ub);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_input_bounds(int k, const InputVec& lb, const InputVec& ub) {
  check_stage(k, dims_.horizon - 1, "input_bounds");
  if (lb.size() != nu_ || ub.size() != nu_)
    throw InputError(stage_field("input_bounds", k), "size must be nu");
  for (int i = 0; i < nu_; ++i) {
    if (std::isnan(lb(i)) || std::isnan(ub(i)) || lb(i) == kInf || ub(i) == -kInf)
      throw InputError(stage_field("input_bounds", k), "NaN or wrong-signed infinite bound");
    if (lb(i) > ub(i)) throw InputError(stage_field("input_bounds", k), "lb > ub");
  }
  seg_u(bu_.lb, k) = lb;
  seg_u(bu_.ub, k) = ub;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_input_bounds_all(const InputVec& lb, const InputVec& ub) {
  for (int k = 0; k < dims_.horizon; ++k) set_input_bounds(k, lb, ub);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_soft_state_weights(int k, const StateVec& weight) {
  check_stage(k, dims_.horizon, "soft_state_weights");
  if (weight.size() != nx_ || !all_finite(weight) || (weight.array() < 0.0).any())
    throw InputError(stage_field("soft_state_weights", k), "must be finite and >= 0, size nx");
  seg_x(bx_.w, k) = weight;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_terminal_constraint(const MatTX& C, const VecT& d) {
  if (C.rows() != nt_ || C.cols() != nx_ || !all_finite(C))
    throw InputError("terminal.C", "must be finite, n_terminal x nx");
  if (eq_factor_ != EqFactor::kNone && C_.topRows(nt_) != C) data_changed();
  C_.topRows(nt_) = C;
  set_terminal_target(d);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_terminal_target(const VecT& d) {
  if (d.size() != nt_ || !all_finite(d))
    throw InputError("terminal.d", "must be finite, size n_terminal");
  d_.head(nt_) = d;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_objective_constant(double c) {
  if (!std::isfinite(c)) throw InputError("objective_constant", "must be finite");
  objective_constant_ = c;
}

template <int NX, int NU>
typename MpcQpSolver<NX, NU>::StateVec MpcQpSolver<NX, NU>::state_lower_multiplier(int k) const {
  return seg_x(bx_.ll, k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::StateVec MpcQpSolver<NX, NU>::state_upper_multiplier(int k) const {
  return seg_x(bx_.lu, k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::InputVec MpcQpSolver<NX, NU>::input_lower_multiplier(int k) const {
  return seg_u(bu_.ll, k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::InputVec MpcQpSolver<NX, NU>::input_upper_multiplier(int k) const {
  return seg_u(bu_.lu, k);
}

template <int NX, int NU>
int MpcQpSolver<NX, NU>::num_variables() const noexcept {
  return n_ * (nx_ + nu_);
}

template <int NX, int NU>
int MpcQpSolver<NX, NU>::num_constraints() const {
  int m = nt_;
  for (int i = nx_; i < (n_ + 1) * nx_; ++i) {
    m += std::isfinite(bx_.lb(i)) ? 1 : 0;
    m += std::isfinite(bx_.ub(i)) ? 1 : 0;
  }
  for (int i = 0; i < n_ * nu_; ++i) {
    m += std::isfinite(bu_.lb(i)) ? 1 : 0;
    m += std::isfinite(bu_.ub(i)) ? 1 : 0;
  }
  return m;
}

template <int NX, int NU>
double MpcQpSolver<NX, NU>::objective() const {
  double f = objective_constant_;
  for (int k = 0; k <= n_; ++k) {
    const auto x = xs(k);
    f += 0.5 * x.dot(Q_[k] * x) + q_[k].dot(x);
    if (k < n_) {
      const auto u = us(k);
      f += 0.5 * u.dot(R_[k] * u) + u.dot(S_[k] * x) + r_[k].dot(u);
    }
  }
  return f + soft_penalty();
}

template <int NX, int NU>
double MpcQpSolver<NX, NU>::soft_penalty() const {
  double f = 0.0;
  for (int i = nx_; i < (n_ + 1) * nx_; ++i) {
    if (bx_.w(i) > 0.0) {
      f += bx_.w(i) * (std::max(0.0, bx_.lb(i) - x_(i)) + std::max(0.0, x_(i) - bx_.ub(i)));
    }
  }
  return f;
}

template <int NX, int NU>
double MpcQpSolver<NX, NU>::objective_from_gradient() const {
  // With h = H z + q_lin (hx_, hu_ of compute_residuals at this point),
  // 1/2 z'Hz + q_lin'z = 1/2 (z'h + q_lin'z): two dot products per stage
  // instead of the quadratic forms. x_0 is data, not a variable: its terms
  // (and the half of u_0'S_0 x_0 that hu_0 does not carry twice) are direct.
  const auto x0 = xs(0);
  double f = objective_constant_ + 0.5 * x0.dot(Q_[0] * x0) + q_[0].dot(x0);
  for (int k = 0; k < n_; ++k) {
    const auto u = us(k);
    f += 0.5 * (u.dot(seg_u(hu_, k)) + r_[k].dot(u));
    const auto x = xs(k + 1);
    f += 0.5 * (x.dot(seg_x(hx_, k + 1)) + q_[k + 1].dot(x));
  }
  f += 0.5 * us(0).dot(S_[0] * x0);
  return f + soft_penalty();
}

// ---- products with A_k, B_k (sparse stages use the nonzero lists) -----------
namespace {
// y += M x (or M' x): over the nonzeros when the stage is sparse, else dense.
template <bool Transposed, typename NzT, typename Mat, typename X, typename Y>
void stage_mul_add(bool sparse, const NzT* nz, int cnt, const Mat& M, const X& x, Y& y) {
  if (sparse) {
    if constexpr (Transposed) {
      nz_tmul_add(nz, cnt, x, y);
    } else {
      nz_mul_add(nz, cnt, x, y);
    }
  } else if constexpr (Transposed) {
    y.noalias() += M.transpose().lazyProduct(x);
  } else {
    y.noalias() += M.lazyProduct(x);
  }
}
}  // namespace

template <int NX, int NU>
template <typename X, typename Y>
void MpcQpSolver<NX, NU>::a_mul_add(int k, const X& x, Y& y) const {
  const bool sp = sparse_[k] != 0;
  if (sp) y += a_diag_[k].cwiseProduct(x);
  stage_mul_add<false>(sp, a_off_.data() + static_cast<std::size_t>(k) * nx_ * nx_, a_off_cnt_[k],
                       A_[k], x, y);
}
template <int NX, int NU>
template <typename X, typename Y>
void MpcQpSolver<NX, NU>::a_tmul_add(int k, const X& x, Y& y) const {
  const bool sp = sparse_[k] != 0;
  if (sp) y += a_diag_[k].cwiseProduct(x);
  stage_mul_add<true>(sp, a_off_.data() + static_cast<std::size_t>(k) * nx_ * nx_, a_off_cnt_[k],
                      A_[k], x, y);
}
template <int NX, int NU>
template <typename X, typename Y>
void MpcQpSolver<NX, NU>::b_mul_add(int k, const X& x, Y& y) const {
  stage_mul_add<false>(sparse_[k] != 0, b_nz_.data() + static_cast<std::size_t>(k) * nx_ * nu_,
                       b_cnt_[k], B_[k], x, y);
}
template <int NX, int NU>
template <typename X, typename Y>
void MpcQpSolver<NX, NU>::b_tmul_add(int k, const X& x, Y& y) const {
  stage_mul_add<true>(sparse_[k] != 0, b_nz_.data() + static_cast<std::size_t>(k) * nx_ * nu_,
                      b_cnt_[k], B_[k], x, y);
}

template <int NX, int NU>
template <typename X, typename Y>
[[gnu::always_inline]] inline void MpcQpSolver<NX, NU>::q_mul(int k, const X& x, Y& y) const {
  if (kDenseCost<NX> || 2 * q_cnt_[k] > nx_ * nx_) {
    y.noalias() = Q_[k].lazyProduct(x);
  } else {
    y.setZero();
    nz_mul_add(q_nz_.data() + static_cast<std::size_t>(k) * nx_ * nx_, q_cnt_[k], x, y);
  }
}
template <int NX, int NU>
template <bool Transposed, typename X, typename Y>
[[gnu::always_inline]] inline void MpcQpSolver<NX, NU>::s_mul_add(int k, const X& x, Y& y) const {
  if constexpr (kDenseCost<NX>) {
    if constexpr (Transposed) {
      y.noalias() += S_[k].transpose().lazyProduct(x);
    } else {
      y.noalias() += S_[k].lazyProduct(x);
    }
  } else {
    stage_mul_add<Transposed>(2 * s_cnt_[k] <= nu_ * nx_,
                              s_nz_.data() + static_cast<std::size_t>(k) * nu_ * nx_, s_cnt_[k],
                              S_[k], x, y);
  }
}

// ---- presolve: interval propagation of the reachable box --------------------
template <int NX, int NU>
bool MpcQpSolver<NX, NU>::presolve_infeasible() {
  // tx_ / tx2_ hold the lower / upper corner of an outer box of the reachable
  // set of x_k; an empty intersection with a hard state box, or a terminal
  // row whose interval misses d, proves infeasibility.
  // With drop_redundant_rows, a state bound side that the box (before its
  // intersection with the bounds) clears by the margin is marked in
  // bx_.drop (cleared by solve()); an infeasible problem keeps every row.
  const bool mark = options_.drop_redundant_rows;
  auto infeasible = [&] {
    std::fill(bx_.drop.begin(), bx_.drop.end(), 0);
    summary_.dropped_rows = 0;
    return true;
  };
  StateVec lo = x0_, hi = x0_;
  for (int k = 0; k < n_; ++k) {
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
    const int base = (k + 1) * nx_;
    for (int i = 0; i < nx_; ++i) {
      if (mark) {
        const double lb = bx_.lb(base + i), ub = bx_.ub(base + i);
        unsigned char& dr = bx_.drop[static_cast<std::size_t>(base) + static_cast<std::size_t>(i)];
        if (std::isfinite(lb) && tx_(i) > lb + 1e-6 * (1.0 + std::abs(lb))) dr |= 1U;
        if (std::isfinite(ub) && tx2_(i) < ub - 1e-6 * (1.0 + std::abs(ub))) dr |= 2U;
        summary_.dropped_rows += (dr & 1U) + (dr >> 1U);
      }
      if (bx_.w(base + i) == 0.0) {
        tx_(i) = std::max(tx_(i), bx_.lb(base + i));
        tx2_(i) = std::min(tx2_(i), bx_.ub(base + i));
      }
      const double scale = 1.0 + std::max(std::abs(tx_(i)), std::abs(tx2_(i)));
      if (std::isfinite(scale) && tx_(i) > tx2_(i) + 1e-9 * scale) return infeasible();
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
    if (d_(r) < l - 1e-9 * scale || d_(r) > h + 1e-9 * scale) return infeasible();
  }
  return false;
}

// ---- initial point -----------------------------------------------------------
template <int NX, int NU>
void MpcQpSolver<NX, NU>::initialize(int warm_shift) {
  const double s0 = options_.initial_slack;
  const bool warm = warm_shift >= 0 && has_solution_;
  if (warm) {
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
  } else {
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
  seg_x(x_, 0) = x0_;
  bx_.build(nx_, (n_ + 1) * nx_);
  bu_.build(0, n_ * nu_);
  // Warm: the shifted point keeps its small slacks and multipliers, floored
  // at warm_floor. With the redundant rows left out (which at floor 1e-8
  // blocked the tbvp warm starts: products 1e-8 x slack 33 on idle rows), the
  // floor can sit near the final complementarity; where the active set is
  // unchanged the warm projection then lands on the solution. Mean warm
  // iterations of the six standard runs (tbvp, tracking, P10, figure-eight
  // N30, N10, tilt): 4.46 3.13 7.49 3.15 3.64 3.99 with every row at 1e-6;
  // without the redundant rows 3.76 2.77 8.14 2.26 2.65 2.77 at 1e-6, 2.56
  // 1.39 7.73 0.64 0.99 1.72 at 1e-9, 0.90 0.34 7.46 0.36 0.82 0.62 at 1e-12.
  const double floor = warm ? options_.warm_floor : s0;
  auto init_rows = [&](Boxes& B, const Eigen::VectorXd& y) {
    for (int j = 0; j < B.m; ++j) {
      const double tmin = slack_floor(floor, B.wd(j));
      const double slack = B.slack(y, j);
      if (j >= B.nh) {
        const double w = B.cw(j);
        B.s(j) = tmin + std::max(0.0, -slack);
        B.t(j) = slack + B.s(j);
        // The multiplier l of a soft row and its complement e = w - l keep
        // their shifted values, floored at the warm floor (relative to w, so
        // that e stays representable) rather than at 0.1 w: a 0.1 w floor
        // put every idle soft row at product t l ~ 0.1 w x slack and blocked
        // the warm starts of a soft-bounded tracking run (19.4 iterations,
        // 49 restarts in 149 solves; 2.3 and none with the floor).
        const double fl = std::min(std::max(floor, 1e-12 * w), 0.25 * w);
        B.l(j) = warm ? std::clamp(B.l(j), fl, w - fl) : 0.5 * w;
        B.e(j) = w - B.l(j);
      } else {
        B.t(j) = std::max(slack, tmin);
        B.l(j) = warm ? std::max(B.l(j), floor) : s0;
        B.s(j) = 0.0;
        B.e(j) = 0.0;
      }
    }
  };
  init_rows(bx_, x_);
  init_rows(bu_, u_);
  summary_.warm_started = warm;
}

// ---- residuals -----------------------------------------------------------------
template <int NX, int NU>
void MpcQpSolver<NX, NU>::compute_residuals() {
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
    rd = std::max(rd, r.template lpNorm<Eigen::Infinity>());
  }
  summary_.primal_residual = rp;
  summary_.dual_residual = rd / lin_scale_;
}

template <int NX, int NU>
double MpcQpSolver<NX, NU>::complementarity_sum() const {
  double s = 0.0;
  for (const Boxes* B : {&bx_, &bu_}) {
    for (int j = 0; j < B->m; ++j) s += B->t(j) * B->l(j);
    for (int j = B->nh; j < B->m; ++j) s += B->s(j) * B->e(j);
  }
  return s;
}

template <int NX, int NU>
int MpcQpSolver<NX, NU>::complementarity_count() const {
  return 2 * bx_.m - bx_.nh + 2 * bu_.m - bu_.nh;
}

// ---- barrier terms of the Newton system ---------------------------------------
template <int NX, int NU>
void MpcQpSolver<NX, NU>::barrier_terms(bool corrector, double sigma_mu) {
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
  // Newton gradient g = H z + q_lin (of compute_residuals) + barrier part.
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  gx_.segment(nx_, ex - nx_) = hx_.segment(nx_, ex - nx_) + bx_.g.segment(nx_, ex - nx_);
  gu_.head(eu) = hu_.head(eu) + bu_.g.head(eu);
}

// ---- Riccati factorisation ------------------------------------------------------
template <int NX, int NU>
void MpcQpSolver<NX, NU>::swap_equality_factor() {
  // The per-stage factors change places (the vectors' buffers: no copy);
  // the Schur complement is copied, since the kept one must stay whole.
  P_.swap(eq_P_);
  Wk_.swap(eq_Wk_);
  K_.swap(eq_K_);
  Mk_.swap(eq_Mk_);
  Re_L_.swap(eq_Re_L_);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::keep_equality_factor() {
  if (eq_factor_ != EqFactor::kWorking) return;
  swap_equality_factor();
  std::tie(eq_G_, eq_Gf_, eq_G_llt_, eq_fold_) = std::tie(G_, Gf_, G_llt_, fold_);
  eq_factor_ = EqFactor::kKept;
}

template <int NX, int NU>
bool MpcQpSolver<NX, NU>::equality_factorization() {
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
bool MpcQpSolver<NX, NU>::factorize(bool boosted) {
  keep_equality_factor();
  work_ += kFactorizeWork;
  P_[n_] = Q_[n_];
  P_[n_].diagonal() += seg_x(bx_.D, n_);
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
    Re_.diagonal().array() += boosted
                                  ? std::max(options_.regularization,
                                             1e-12 * (1.0 + Re_.diagonal().cwiseAbs().maxCoeff()))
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
double MpcQpSolver<NX, NU>::factor_schur(bool boosted) {
  Gf_ = G_;
  const double reg = (boosted ? 1e-9 : 1e-13) * (1.0 + Gf_.diagonal().cwiseAbs().maxCoeff());
  Gf_.diagonal().array() += reg;
  for (int i = nt_; i < nx_; ++i) Gf_(i, i) = 1.0;  // padded rows: nu_i = 0
  G_llt_.compute(Gf_);
  return G_llt_.info() == Eigen::Success ? reg : -1.0;
}

template <int NX, int NU>
bool MpcQpSolver<NX, NU>::try_fold(int k, bool boosted) {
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
  if (!(lo * lo > 1e4 * reg) || hi * hi > options_.fold_condition_limit * lo * lo) return false;
  // P_k += X' X with X = L^{-1} W_k' (Wk_[k] stores W_k').
  Yt_ = Wk_[k];
  chol_forward(G_llt_.matrixLLT(), Yt_);
  P_[k].noalias() += Yt_.transpose().lazyProduct(Yt_);
  return true;
}

template <int NX, int NU>
bool MpcQpSolver<NX, NU>::factorize_robust() {
  // Near the end of a degenerate problem (more active rows than degrees of
  // freedom, barrier ratios beyond 1e12) Re_k or G can lose definiteness in
  // rounding; one retry with a regularisation relative to the largest
  // diagonal (1e-12 of it for Re_k, 1e-9 for G) keeps the iteration going at
  // a small cost in accuracy of that Newton step.
  return factorize(false) || factorize(true);
}

// ---- Newton step for the current right-hand side ----------------------------
template <int NX, int NU>
void MpcQpSolver<NX, NU>::forward_pass(int begin, int end, bool with_nu) {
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
void MpcQpSolver<NX, NU>::solve_newton(const NewtonSolve& mode) {
  work_ += 1.0;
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
    // terminal rows into the stationarity of the fold stage (tbvp-tilt-N150,
    // one Newton step: terminal 1.2e-12 -> 9e-16, stationarity 1.9e-9 ->
    // 2.7e-7). The iteration corrects that in its next steps; the
    // unconstrained check, which takes no further step, refines there only
    // to tol_primal (terminal_to_tol).
    constexpr int kMaxRefine = 4;
    const double target = (tail > 0 && mode.terminal_to_tol ? 1.0 : 1e-3) * options_.tol_primal +
                          1e-14 * (1.0 + rterm_.template lpNorm<Eigen::Infinity>());
    double err_prev = kInf;
    for (int refine = tail > 0 ? 1 : 0; refine <= kMaxRefine; ++refine) {
      nu_rhs_.noalias() = C_.lazyProduct(seg_x(dx_, n_));
      nu_rhs_ -= rterm_;
      if (refine >= 1) {
        const double err = nu_rhs_.template lpNorm<Eigen::Infinity>();
        if (err <= target || err > 0.5 * err_prev) break;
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
double MpcQpSolver<NX, NU>::refine_newton() {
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

template <int NX, int NU>
double MpcQpSolver<NX, NU>::recover_bound_steps(bool corrector, double sigma_mu) {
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
  return alpha;
}

template <int NX, int NU>
double MpcQpSolver<NX, NU>::trial_gap(double a) const {
  double s = 0.0;
  for (const Boxes* B : {&bx_, &bu_}) {
    for (int j = 0; j < B->m; ++j) s += (B->t(j) + a * B->dt(j)) * (B->l(j) + a * B->dl(j));
    for (int j = B->nh; j < B->m; ++j) s += (B->s(j) + a * B->ds(j)) * (B->e(j) + a * B->de(j));
  }
  return s;
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::store_affine_products() {
  for (Boxes* B : {&bx_, &bu_}) {
    const int m = B->m, nh = B->nh;
    B->pt.head(m) = B->dt.head(m).cwiseProduct(B->dl.head(m));
    B->ps.segment(nh, m - nh) = B->ds.segment(nh, m - nh).cwiseProduct(B->de.segment(nh, m - nh));
  }
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::clear_affine_products() {
  for (Boxes* B : {&bx_, &bu_}) {
    B->pt.setZero();
    B->ps.setZero();
  }
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::take_primal_step(double a) {
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  x_.head(ex) += a * dx_.head(ex);
  u_.head(eu) += a * du_.head(eu);
  pi_.segment(nx_, n_ * nx_) += a * (pip_.segment(nx_, n_ * nx_) - pi_.segment(nx_, n_ * nx_));
  if (nt_ > 0) tnu_ += a * (nup_ - tnu_);
}

template <int NX, int NU>
void MpcQpSolver<NX, NU>::take_step(double a) {
  take_primal_step(a);
  for (Boxes* B : {&bx_, &bu_}) {
    const int m = B->m, nh = B->nh;
    B->t.head(m) += a * B->dt.head(m);
    B->l.head(m) += a * B->dl.head(m);
    B->s.segment(nh, m - nh) += a * B->ds.segment(nh, m - nh);
    B->e.segment(nh, m - nh) += a * B->de.segment(nh, m - nh);
  }
}

// ---- cold start: one Newton projection ------------------------------------------
template <int NX, int NU>
void MpcQpSolver<NX, NU>::newton_initial_point() {
  // The default point (u clamped to 0, x simulated, slacks and multipliers
  // s0) is far from the terminal rows and from the multipliers' scale, and
  // the first IPM steps are short (tbvp-thesis-N150: five steps of 0.02-0.45).
  // One affine Newton step from it, taken in full, satisfies the dynamics and
  // the terminal rows exactly; the bound rows are then moved back inside the
  // cone (Mehrotra's starting-point idea, applied per row). Soft rows keep
  // their default start. Measured iterations of the six standard problems:
  // 17 16 16 12 13 11 without, 14 13 11 12 13 11 with.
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
  for (Boxes* B : {&bx_, &bu_}) {
    for (int j = 0; j < B->nh; ++j) {
      B->t(j) = std::max({B->t(j) + B->dt(j), slack_floor(fl, B->wd(j)), shift.slack});
      B->l(j) = std::max({B->l(j) + B->dl(j), fl, shift.multiplier});
    }
  }
  if (summary_.warm_started || !options_.center_projection) return;
  // Centring: a row whose complementarity product t l lies below the median
  // of all hard rows gets the multiplier mu_med / t. The floored rows sit at
  // t l ~ 1 while most rows carry products of 10-100, and the first steps
  // were cut short (alpha 0.04-0.06) by them. Measured cold iterations of
  // the six standard problems: 14 13 11 12 13 11 without, 14 11 7 10 11 10
  // with (a mean rather than a median, dominated by the widest rows, cost
  // tbvp-thesis-N150 three more iterations).
  const int nrows = bx_.nh + bu_.nh;
  if (nrows == 0) return;
  double* pr = products_.data();
  int c = 0;
  for (const Boxes* B : {&bx_, &bu_})
    for (int j = 0; j < B->nh; ++j) pr[c++] = B->t(j) * B->l(j);
  std::nth_element(pr, pr + nrows / 2, pr + nrows);
  const double mu_med = pr[nrows / 2];
  for (Boxes* B : {&bx_, &bu_})
    for (int j = 0; j < B->nh; ++j)
      if (B->t(j) * B->l(j) < mu_med) B->l(j) = mu_med / B->t(j);
}

// Scale-aware shift of the projected cold start (Mehrotra 1992, "On the
// implementation of a primal-dual interior point method", SIAM J. Optim.
// 2(4), sec. 7: every slack and multiplier raised by 1.5 times the most
// negative one of the least-squares point). A fixed floor is right only for
// a first point near its bounds: a far waypoint puts the full Newton step
// tens of box widths outside the rate bounds, the residuals of the floored
// rows then dominate and every step is cut short (1.5-4 % of the residual
// per iteration). The slacks take Mehrotra's shift as it is. The
// multipliers of the full step are about D (the violation) with the unit
// barrier weight D = l / t of the default point, while the multipliers of
// the solution must pull each violated component back across the box: they
// exceed that estimate by about the violation counted in box widths, so
// their shift is scaled by it (1 + violation / width of the most violated
// two-sided row). A first point whose violations stay within
// projection_floor keeps the fixed floors alone (the standard problems'
// cold starts, which the floors were chosen for).
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::StartShift MpcQpSolver<NX, NU>::start_shift() const {
  constexpr double kMehrotraShift = 1.5;  // Mehrotra's factor on the most negative component
  double slack_violation = 0.0, multiplier_violation = 0.0, widths = 0.0;
  for (const Boxes* B : {&bx_, &bu_}) {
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

// ---- cold start: the equality-constrained optimum, if it meets every bound -----
template <int NX, int NU>
bool MpcQpSolver<NX, NU>::unconstrained_optimum() {
  // A QP whose optimum has no active bound (a smooth move well inside its
  // envelope: tbvp-tilt-N150) is solved by the equality-constrained QP, one
  // Newton step from any point. The interior-point iteration needs 6-11
  // steps for it, because a bound that is close but idle (z >= 0 at the
  // first stages, slack 4e-4) must still have its complementarity product
  // driven to ~1e-12.
  // The step starts from the zero point (x_k = 0 for k >= 1, u = 0), where
  // the Newton right-hand side is the linear cost and the constant terms:
  // cheaper than the residuals at the simulated cold point.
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
  for (Boxes* B : {&bx_, &bu_}) B->l.head(B->m).setZero();
  bx_.g.head(ex).setZero();
  bu_.g.head(eu).setZero();
  bool active = false;
  // One Newton step over a long horizon meets the terminal rows only to
  // rounding in their Schur complement (tbvp-tilt-N150: a_{N-1} = 0 to
  // 1.2e-12, stationarity 1.9e-9), inside the tolerances. When a step falls
  // short of them, up to two more solves with the same factorisation from
  // the new point (iterative refinement of the whole KKT system) follow:
  // tbvp-tilt-N150 to 9e-16 in one, at 37 % of the check's time, so they
  // run only when needed. Ends with the residuals of the returned point
  // computed; the caller's convergence test has the last word.
  constexpr int kRefinements = 2;
  // The gradient of each solve carries the rows' multipliers (-sg l per row).
  auto gradient = [&] {
    gx_.segment(nx_, ex - nx_) = hx_.segment(nx_, ex - nx_) - bx_.g.segment(nx_, ex - nx_);
    gu_.head(eu) = hu_.head(eu) - bu_.g.head(eu);
  };
  for (int pass = 0; pass <= kRefinements; ++pass) {
    gradient();
    solve_newton({.terminal_to_tol = true});
    if (!within(bx_, x_, dx_, nx_, ex) || !within(bu_, u_, du_, 0, eu)) {
      if (pass > 0 || active || !active_set_phase()) return false;
      active = true;
      tol = 0.5 * options_.tol_primal;
      // The multipliers carry the rounding of the phase's updates (G_AA can
      // be ill-conditioned: terminal rows on every state): up to two
      // corrections G_AA dl = -t_A from the active rows' slacks t_A at the
      // solved point, one solve each.
      for (int fix = 0;; ++fix) {
        gradient();
        solve_newton({.terminal_to_tol = true, .same_defects = true});
        if (fix == 2 || active_set_correction() <= 1e-3 * options_.tol_primal) break;
      }
      if (!within(bx_, x_, dx_, nx_, ex) || !within(bu_, u_, du_, 0, eu)) return false;
    }
    take_primal_step(1.0);
    rows(bx_, x_);
    rows(bu_, u_);
    compute_residuals();
    if (summary_.primal_residual <= options_.tol_primal &&
        summary_.dual_residual <= options_.tol_dual)
      break;
  }
  return true;
}

// ---- cold start: dual active set from the equality-constrained optimum -----------
template <int NX, int NU>
void MpcQpSolver<NX, NU>::row_response(int r, Eigen::Ref<Eigen::VectorXd> v) {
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
bool MpcQpSolver<NX, NU>::active_set_phase() {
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
  if (limit == 0 || bx_.m != bx_.nh || bu_.m != bu_.nh) return false;
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  const int nr = bx_.nh + bu_.nh;
  // The point and the responses are kept on the components that carry rows
  // only (the stacked (x, u) index of each in as_cidx_; the rows of one
  // component are adjacent in the compact lists): tbvp-thesis-N150 has rows
  // on 7 of its 12 components per stage.
  // The rows that the equality-constrained optimum violates are counted on
  // the way (tol as below).
  const double tol = 0.1 * options_.tol_primal;
  const int* comp_of = as_comp_.data();
  const double* sg_of = as_sg_.data();
  const double* b_of = as_b_.data();
  const double* zp = as_z_.data();
  auto comp = [comp_of](int r) { return comp_of[r]; };
  auto sign = [sg_of](int r) { return sg_of[r]; };
  auto slack = [=](int r) { return sg_of[r] * (zp[comp_of[r]] - b_of[r]); };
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
    violated += slack(r) < -tol ? 1 : 0;
  }
  as_nc_ = nc;
  as_ncx_ = ncx;
  auto z = as_z_.head(nc);
  gx_.head(ex).setZero();
  gu_.head(eu).setZero();
  // Most violated row beyond tol (-1: none). The point stays finite (checked
  // at the start and on every response), so the scan needs no NaN test.
  // A component's violation is the larger of lo - z and z - hi (the rows'
  // slacks negated, exactly); the largest is found by a vectorised max and
  // its first component by a second pass (tracking-figure8-N30: the scan
  // over the rows, one gather each, was 9 % of the solve).
  const double* lo = as_lo_.data();
  const double* hi = as_hi_.data();
  auto most_violated = [&] {
    const auto zc = as_z_.head(nc);
    const double worst = (as_lo_.head(nc) - zc).cwiseMax(zc - as_hi_.head(nc)).maxCoeff();
    if (!(worst > tol)) return -1;
    for (int c = 0; c < nc; ++c) {
      const double below = lo[c] - zp[c], above = zp[c] - hi[c];
      if (std::max(below, above) >= worst) return below >= above ? as_lo_row_[c] : as_hi_row_[c];
    }
    return -1;  // not reached (max is exact); the caller's bound check would catch it
  };
  if (!z.allFinite()) return false;
  // An optimum that violates many rows has many active ones: the iteration
  // is then cheaper than one solve per row.
  if (2 * violated > limit) return false;
  // Per component the tightest bound on each side and its row: the first of
  // equally tight rows, as a scan over the rows would find.
  as_lo_.head(nc).setConstant(-kInf);
  as_hi_.head(nc).setConstant(kInf);
  for (int r = 0; r < nr; ++r) {
    const int c = comp_of[r];
    const double b = b_of[r];
    if (sg_of[r] > 0.0 ? b > as_lo_(c) : b < as_hi_(c)) {
      (sg_of[r] > 0.0 ? as_lo_(c) : as_hi_(c)) = b;
      (sg_of[r] > 0.0 ? as_lo_row_ : as_hi_row_)[c] = r;
    }
  }
  int m = 0, pending = most_violated();
  double lam_p = 0.0;
  bool entering = pending >= 0;  // the pending row's response is still to be formed
  const int max_steps = 3 * limit;
  auto& L = as_l_;
  for (int step = 0;; ++step) {
    if (pending < 0) {
      pending = most_violated();
      if (pending < 0) break;
      if (m >= limit) return false;
      lam_p = 0.0;
      entering = true;
    }
    if (step >= max_steps) return false;
    // The time budget (MpcQpConfig::time_limit_us): the iteration that takes
    // over then reports the time limit.
    if (deadline_us_ > 0.0 && step % 4 == 3 && steady_us() > deadline_us_) return false;
    summary_.active_set_steps = step + 1;
    if (entering) {
      row_response(pending, as_v_.col(m));
      // One vectorised sum instead of allFinite (3 % of a
      // tracking-figure8-N30 solve): a NaN or an infinity survives it.
      if (!std::isfinite(as_v_.col(m).head(nc).sum())) return false;
    }
    entering = false;
    const auto vp = as_v_.col(m);
    // w = G_Ap, y = L^{-1} w, delta = G_pp - y'y (the entering row's pivot),
    // w <- G_AA^{-1} G_Ap = L^{-T} y: the active multipliers fall by s w.
    const double gpp = sign(pending) * vp(comp(pending));
    for (int a = 0; a < m; ++a) as_y_(a) = sign(as_row_[a]) * vp(comp(as_row_[a]));
    lower_solve(L, m, as_y_);
    double delta = gpp;
    for (int a = 0; a < m; ++a) delta -= as_y_(a) * as_y_(a);
    as_w_.head(m) = as_y_.head(m);
    lower_tsolve(L, m, as_w_);
    const double t_p = slack(pending);
    const double s_full = delta > 1e-11 * gpp ? -t_p / delta : kInf;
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
    // The blocking row leaves (its multiplier is 0): the last active slot
    // takes its place, the entering row's response moves down one column,
    // and the factor of the smaller G_AA is formed anew.
    --m;
    if (block != m) {
      as_row_[block] = as_row_[m];
      as_lam_(block) = as_lam_(m);
      as_v_.col(block) = as_v_.col(m);
    }
    as_v_.col(m) = as_v_.col(m + 1);
    for (int a = 0; a < m; ++a) {
      for (int b = 0; b <= a; ++b) {
        double g = sign(as_row_[a]) * as_v_(comp(as_row_[a]), b);
        for (int c = 0; c < b; ++c) g -= L(a, c) * L(b, c);
        if (a == b) {
          if (!(g > 0.0)) return false;
          L(a, a) = std::sqrt(g);
        } else {
          L(a, b) = g / L(b, b);
        }
      }
    }
  }
  // Multipliers that overflowed would pass the residual tests unseen.
  if (!as_lam_.head(m).allFinite()) return false;
  for (int a = 0; a < m; ++a) {
    auto [B, j, is_x] = hard_row(as_row_[a]);
    B.l(j) = as_lam_(a);
    B.g(B.idx[j]) += B.sg(j) * as_lam_(a);
  }
  summary_.active_set_rows = m;
  as_m_ = m;
  return true;
}

template <int NX, int NU>
double MpcQpSolver<NX, NU>::active_set_correction() {
  // Slacks of the active rows at x_ + dx_, u_ + du_ (0 in exact arithmetic).
  const int m = as_m_;
  double err = 0.0;
  for (int a = 0; a < m; ++a) {
    const HardRow h = hard_row(as_row_[a]);
    as_y_(a) = -h.B.sg(h.j) * (value_after_step(h) - h.B.b(h.j));
    err = std::max(err, std::abs(as_y_(a)));
  }
  if (err <= 1e-3 * options_.tol_primal) return err;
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

// ---- crossover: the equality-constrained QP on the iteration's active set ----
template <int NX, int NU>
std::uint64_t MpcQpSolver<NX, NU>::active_signature(double alpha) const {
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
void MpcQpSolver<NX, NU>::keep_iterate(bool rows) {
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
void MpcQpSolver<NX, NU>::restore_iterate(bool rows) {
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
bool MpcQpSolver<NX, NU>::polish(double alpha) {
  // Near its end the iteration knows the active set long before the
  // complementarity products reach the tolerances: on tracking-thesis-N150
  // the last six of twelve iterations only shrink them, at a factorisation
  // each. With the set fixed (crossover_row()s on their bounds, the others
  // left out) the QP is equality constrained. Its solution comes from the
  // augmented Lagrangian with penalty rho on the active rows: each solve
  // minimises J - l' c_A + rho/2 |c_A|^2 under the dynamics (c_A the active
  // rows' slacks), then l <- l - rho c_A. The Newton matrix is the
  // iteration's with D = rho on the active components, one factorisation;
  // the error in c_A shrinks by ~ 1 / (1 + rho sigma) per solve (sigma the
  // smallest curvature of J along the active rows), so a penalty of 1e8 of
  // the Hessian scale meets tol_primal in one or two solves.
  if (bx_.nh != bx_.m || bu_.nh != bu_.m) return false;  // soft rows: not handled
  const int ex = (n_ + 1) * nx_, eu = n_ * nu_;
  keep_iterate(true);
  const double rho = 1e8 * hessian_scale_;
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
  constexpr int kSolves = 4;
  double cprev = kInf;
  for (int pass = 0; pass < kSolves; ++pass) {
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
    if (!(cmax <= (pass == 0 ? 1e3 * options_.tol_primal : 0.1 * cprev))) {
      // Not converging: the rows taken as active contradict each other, or
      // the penalty is too weak along them.
      restore_iterate(true);
      return false;
    }
    if (cmax <= 1e-3 * options_.tol_primal) break;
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

template <int NX, int NU>
void MpcQpSolver<NX, NU>::start_point(int warm_shift) {
  initialize(warm_shift);
  // A warm start takes the same projected Newton step (the shifted point
  // misses the dynamics at the new x0 and at the repeated last stage), with
  // the warm floor and no centring (which cost iterations): mean warm
  // iterations at floor 1e-5, figure-eight 4.15 -> 3.23 (N30) and 4.55 ->
  // 3.70 (N10), P10 8.46 -> 7.84, the others unchanged.
  if (summary_.warm_started ? options_.warm_projection : options_.newton_initial_point)
    newton_initial_point();
}

// ---- main loop -----------------------------------------------------------------
template <int NX, int NU>
const MpcQpSummary& MpcQpSolver<NX, NU>::solve(int warm_shift) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto elapsed_us = [&] {
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  };
  summary_ = MpcQpSummary{};
  if (nx_ == 0) throw InputError("MpcQpSolver", "setup() has not been called");
  work_ = 0.0;
  path_check_ = path_warm_ = false;
  deadline_us_ = options_.time_limit_us > 0.0 ? steady_us() + options_.time_limit_us : 0.0;
  auto finish = [&](SolveStatus s) -> const MpcQpSummary& {
    // The residuals (and so hx_, hu_) belong to this point on every exit.
    summary_.objective = objective_from_gradient();
    // Data near overflow can meet the scaled tests with an infinite objective
    // (found by fuzz_solver_input): that is never a usable solution.
    if ((s == SolveStatus::kSolved || s == SolveStatus::kSolvedInaccurate) &&
        !std::isfinite(summary_.objective)) {
      s = SolveStatus::kNumericalFailure;
    }
    summary_.status = s;
    summary_.terminal_fold_stage = fold_;
    summary_.solve_time_us = elapsed_us();
    bx_.scatter_multipliers(0, (n_ + 1) * nx_);
    bu_.scatter_multipliers(0, n_ * nu_);
    has_solution_ = summary_.IsSolutionUsable() || s == SolveStatus::kIterationLimit ||
                    s == SolveStatus::kTimeLimit;
    prev_n_ = n_;
    // Work of the path this solve took (MpcQpConfig::warm_check).
    if (path_check_) {
      cost_check_ = work_;
      check_ok_ = check_solved_;
    } else if (path_warm_) {
      cost_warm_ = work_;
    }
    if (summary_.warm_restarted) {
      // blocks_ in a row: 1 -> no skip, 2 -> 1, 3 -> 2, 4 -> 4, ... (capped)
      blocks_ = std::min(blocks_ + 1, 30);
      warm_skip_left_ = blocks_ < 2 ? 0 : std::min(1 << (blocks_ - 2), options_.warm_backoff_limit);
    } else if (summary_.warm_started) {
      blocks_ = 0;
    }
    return summary_;
  };
  if (warm_shift >= 0 && has_solution_ && warm_skip_left_ > 0) {
    --warm_skip_left_;
    warm_shift = -1;
    summary_.warm_skipped = true;
  }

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
  // A cold solve first tries the equality-constrained optimum (all rows in:
  // a point that meets every bound needs no presolve); when the convergence
  // test at the top of the loop rejects it, the presolve runs and the
  // iteration starts from the usual cold point. Every row is in until the
  // propagation marks the redundant ones.
  std::fill(bx_.drop.begin(), bx_.drop.end(), 0);
  const bool cold = !(warm_shift >= 0 && has_solution_);
  // A warm request may take the check too (MpcQpConfig::warm_check): the
  // cheaper of the two paths by the work of its last use, the other one
  // every 16th request (every 64th after a check that failed: its work is
  // then lost).
  bool check = options_.unconstrained_check && cold;
  if (!cold && options_.unconstrained_check && options_.warm_check) {
    check = cost_check_ >= 0.0 && (cost_warm_ < 0.0 ? check_solved_ : cost_check_ <= cost_warm_);
    if (++warm_requests_ % (check_ok_ ? 16 : 64) == 0) check = !check;
  }
  path_check_ = check;
  path_warm_ = !cold;
  check_solved_ = false;
  bool trial = false;
  // The check overwrites the iterate: on a warm request it is kept aside
  // (four copies) and put back if the check fails, so that the warm start
  // still runs.
  const bool keep = check && !cold;
  if (keep) keep_iterate(false);
  auto abandon_check = [&] {
    summary_.active_set_rows = 0;
    if (keep) restore_iterate(false);
  };
  if (check) {
    trial = unconstrained_optimum();
    if (!trial) abandon_check();
    if (!keep) warm_shift = -1;
  }
  auto presolve_and_start = [&] {
    const bool propagate = options_.presolve_check || options_.drop_redundant_rows;
    if (propagate && presolve_infeasible() && options_.presolve_check) return false;
    start_point(warm_shift);
    return true;
  };
  auto infeasible = [&]() -> const MpcQpSummary& {
    seg_x(x_, 0) = x0_;
    has_solution_ = false;
    summary_.primal_residual = summary_.dual_residual = summary_.gap = -1.0;
    summary_.status = SolveStatus::kPrimalInfeasible;
    summary_.solve_time_us = elapsed_us();
    return summary_;
  };
  if (!trial && !presolve_and_start()) return infeasible();
  // Rows in the iteration (the presolve may leave some out after a trial).
  int m = std::max(1, complementarity_count());
  const double tau = options_.fraction_to_boundary;
  double rp_hist[64], rd_hist[64];
  // Crossover (MpcQpConfig::polish): the active set of the last iterate,
  // that of the last failed try, and whether the point under test is one.
  std::uint64_t signature = 0, failed_signature = 0;
  bool polishing = false;
  for (int it = 0;; ++it) {
    if (!trial) compute_residuals();  // the trial point comes with its residuals
    const double gap = complementarity_sum();
    summary_.gap = gap;
    summary_.iterations = it;
    // The gap bounds the objective error (MpcQpConfig::tol_gap and
    // tol_gap_objective); the objective is evaluated only when the other
    // tests pass.
    double fobj_cache = std::numeric_limits<double>::quiet_NaN();
    auto abs_objective = [&] {
      if (std::isnan(fobj_cache)) fobj_cache = objective_from_gradient();
      return std::abs(fobj_cache);
    };
    // Two bounds, both enforced: tol_gap relative to the QP part (the scale
    // of the complementarity products), and tol_gap_objective relative to the
    // objective with its constant (the caller's J), which binds only when the
    // constant cancels most of the QP part.
    auto gap_bound = [&] {
      const double f = abs_objective();
      const double f_qp = std::abs(fobj_cache - objective_constant_);
      return options_.tol_gap_abs +
             std::min(options_.tol_gap * f_qp, options_.tol_gap_objective * f);
    };
    const bool ok_p = summary_.primal_residual <= options_.tol_primal;
    const bool ok_d = summary_.dual_residual <= options_.tol_dual;
    if (ok_p && ok_d && gap <= gap_bound()) {
      summary_.unconstrained_optimum = trial && !polishing && summary_.active_set_rows == 0;
      summary_.polished = polishing;
      check_solved_ = trial && !polishing;
      return finish(SolveStatus::kSolved);
    }
    if (polishing) {
#ifdef QUADGNC_OPT_TRACE
      std::fprintf(stderr, "polished point: rp %.3e rd %.3e gap %.3e (bound %.3e)\n",
                   summary_.primal_residual, summary_.dual_residual, gap, gap_bound());
#endif
      // The crossover's point failed the test: the iteration goes on from
      // the kept iterate (same iteration number, its residuals anew).
      polishing = trial = false;
      failed_signature = signature;
      restore_iterate(true);
      --it;
      continue;
    }
    if (trial) {
      trial = false;
      abandon_check();
      if (!presolve_and_start()) return infeasible();
      m = std::max(1, complementarity_count());
      it = -1;
      continue;
    }
    // A warm start that is blocked (the shifted point sits on the boundary
    // far from the new solution: a step below 1e-2, a collapsed step, a
    // failed factorisation, or multipliers the divergence tests would take
    // for infeasibility) restarts once from the cold point rather than
    // creeping along the boundary or failing (measured on the
    // tracking-thesis-N150-P10 run: median warm solve 1.97 ms without, 1.74
    // ms with; its shifted multipliers reach 5e3 and the first steps 1e-4).
    // Only the cold iteration reports a failure.
    const bool can_restart =
        summary_.warm_started && options_.warm_restart && !summary_.warm_restarted;
    auto try_restart = [&] {
      if (!can_restart) return false;
      start_point(-1);
      summary_.warm_started = true;
      summary_.warm_restarted = true;
      return true;
    };
    auto near = [&] {
      return summary_.primal_residual <= 1e3 * options_.tol_primal &&
             summary_.dual_residual <= 1e3 * options_.tol_dual && gap <= 1e3 * gap_bound();
    };
    // Divergence tests: unbounded primal (dual infeasible) or multipliers that
    // grow without bound while the primal residual stalls (primal infeasible).
    const double zmax = std::max(x_.head((n_ + 1) * nx_).template lpNorm<Eigen::Infinity>(),
                                 u_.head(n_ * nu_).template lpNorm<Eigen::Infinity>());
    if (!std::isfinite(zmax) || !std::isfinite(gap)) {
      if (try_restart()) continue;
      return finish(SolveStatus::kNumericalFailure);
    }
    if (zmax > options_.divergence_threshold) {
      if (try_restart()) continue;
      return finish(SolveStatus::kDualInfeasible);
    }
    double ymax = pi_.segment(nx_, n_ * nx_).template lpNorm<Eigen::Infinity>();
    if (nt_ > 0) ymax = std::max(ymax, tnu_.template lpNorm<Eigen::Infinity>());
    if (bx_.m > 0) ymax = std::max(ymax, bx_.l.head(bx_.m).template lpNorm<Eigen::Infinity>());
    if (bu_.m > 0) ymax = std::max(ymax, bu_.l.head(bu_.m).template lpNorm<Eigen::Infinity>());
    rp_hist[it % 64] = summary_.primal_residual;
    rd_hist[it % 64] = summary_.dual_residual;
    // The rounding floor: complementarity six decades below its test while
    // the failing residual no longer moves (a 4-stage TBVP at tolerances
    // 1e-12: its dual residual stayed at 1.4e-12 while 139 iterations drove
    // the gap to 1e-300 and then to NaN). Nothing is left to gain.
    if (it >= 8 && gap <= 1e-6 * gap_bound()) {
      const int past = (it - 5) % 64;
      const bool moving = (!ok_p && summary_.primal_residual < 0.5 * rp_hist[past]) ||
                          (!ok_d && summary_.dual_residual < 0.5 * rd_hist[past]);
      if (!moving)
        return finish(near() ? SolveStatus::kSolvedInaccurate : SolveStatus::kNumericalFailure);
    }
    if (!ok_p) {
      const bool diverging = ymax > options_.divergence_threshold * lin_scale_;
      const bool stalled = it >= 20 && summary_.primal_residual > 0.5 * rp_hist[(it - 10) % 64] &&
                           ymax > 1e4 * lin_scale_ && gap < 1e-6 * (1.0 + abs_objective());
      if (diverging || stalled) {
        if (try_restart()) continue;
        return finish(SolveStatus::kPrimalInfeasible);
      }
    }
    if (it >= options_.max_iterations)
      return finish(near() ? SolveStatus::kSolvedInaccurate : SolveStatus::kIterationLimit);
    if (options_.time_limit_us > 0.0 && elapsed_us() > options_.time_limit_us)
      return finish(near() ? SolveStatus::kSolvedInaccurate : SolveStatus::kTimeLimit);

    // Predictor (affine scaling) step.
    const double mu = gap / m;
    if (!(mu > 0.0))  // underflowed: no centring target is left
      return finish(near() ? SolveStatus::kSolvedInaccurate : SolveStatus::kNumericalFailure);
    barrier_terms(false, 0.0);
    if (!factorize_robust()) {
      if (try_restart()) continue;
      return finish(near() ? SolveStatus::kSolvedInaccurate : SolveStatus::kNumericalFailure);
    }
    solve_newton({.costates = false});
    const double a_aff = std::min(1.0, recover_bound_steps(false, 0.0));
    const double mu_aff = trial_gap(a_aff) / m;
    const double ratio = mu > 0.0 ? mu_aff / mu : 0.0;
    const double sigma = std::clamp(ratio * ratio * ratio, 0.0, 1.0);
    // Corrector (Mehrotra) step with the same factorisation, refined while
    // the stationarity is the test that fails (MpcQpConfig::newton_refinement).
    const bool refine = ok_p && !ok_d;
    auto refine_step = [&] {
      if (!refine) return;
      for (int r = 0; r < options_.newton_refinement; ++r)
        if (refine_newton() <= 1e-3 * options_.tol_dual * lin_scale_) break;
    };
    store_affine_products();
    barrier_terms(true, sigma * mu);
    solve_newton({.same_defects = true});
    refine_step();
    double alpha = std::min(1.0, tau * recover_bound_steps(true, sigma * mu));
    // Safeguard: when the second-order (Mehrotra) term makes the step increase
    // the complementarity or stall, fall back to a pure centring step.
    if (trial_gap(alpha) > gap * (1.0 - 0.05 * alpha) || alpha < 0.1 * a_aff) {
      clear_affine_products();
      const double sigma_c = std::max(sigma, 0.2);
      barrier_terms(true, sigma_c * mu);
      solve_newton({.same_defects = true});
      refine_step();
      alpha = std::min(1.0, tau * recover_bound_steps(true, sigma_c * mu));
    }
    if (!(alpha > 1e-12)) {
      if (try_restart()) continue;
      return finish(near() ? SolveStatus::kSolvedInaccurate : SolveStatus::kNumericalFailure);
    }
#ifdef QUADGNC_OPT_TRACE
    std::fprintf(stderr,
                 "it %d rp %.3e rd %.3e gap %.3e a_aff %.3e sigma %.3e alpha %.3e ymax %.3e\n", it,
                 summary_.primal_residual, summary_.dual_residual, gap, a_aff, sigma, alpha, ymax);
#endif
    take_step(alpha);
    if (alpha < 1e-2) {
      try_restart();
      continue;
    }
    // The crossover is worth its factorisation only near the end, once the
    // active rows stand apart (crossover_row): within five decades of the gap
    // test (three or four iterations before the end), after a long step.
    // tracking-thesis-N150: 12 iterations -> 8, 20.7 M -> 16.2 M
    // instructions. With the bare ratio l > t as the test, a try before the
    // last three decades failed on the misjudged rows (one at 1e3: 10
    // iterations, 19.1 M); at six decades a try after the sixth step fails
    // on tracking-thesis-N150 and costs what the others save.
    // Nor when the step has already met the gap test (the warm solves of a
    // shrinking TBVP, one iteration each: +26 % instructions over the run).
    if (!options_.polish || alpha < 0.9 || summary_.polish_tries >= 2) continue;
    const double gap_next = complementarity_sum();
    if (gap_next <= gap_bound() || gap_next > 1e5 * gap_bound()) continue;
    signature = active_signature(alpha);
    if (signature == failed_signature) continue;
    ++summary_.polish_tries;
    if (polish(alpha)) {
      polishing = trial = true;
    } else {
      failed_signature = signature;
    }
  }
}

template class MpcQpSolver<3, 1>;
template class MpcQpSolver<9, 3>;
template class MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic>;

}  // namespace quadgnc::opt
