// Problem data of the MPC QP solver: setup (every buffer sized once), the
// set_*() updates with their checks, and the results and objective.
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "engine.hpp"
#include "quadgnc/error.hpp"

namespace quadgnc::opt::detail {

template <int NX, int NU>
void MpcQpEngine<NX, NU>::setup(const MpcQpDims& dims, const MpcQpConfig& options) {
  options.validate();
  if (dims.horizon < 1) throw InputError("MpcQpDims.horizon", "must be >= 1");
  if (dims.nx < 1 || (NX != Eigen::Dynamic && dims.nx != NX))
    throw InputError("MpcQpDims.nx", "must be >= 1 and equal the template size");
  if (dims.nu < 1 || (NU != Eigen::Dynamic && dims.nu != NU))
    throw InputError("MpcQpDims.nu", "must be >= 1 and equal the template size");
  if (dims.n_terminal < 0 || dims.n_terminal > dims.nx)
    throw InputError("MpcQpDims.n_terminal", "must be in [0, nx]");
  if (dims.ng_max < 0) throw InputError("MpcQpDims.ng_max", "must be >= 0");
  dims_ = dims;
  options_ = options;
  nx_ = dims.nx;
  nu_ = dims.nu;
  nt_ = dims.n_terminal;
  ngm_ = dims.ng_max;
  n_ = dims.horizon;
  size_data(dims.horizon);
  size_workspace(dims.horizon);
  size_active_set();
  size_general_rows(dims.horizon);
  objective_constant_ = 0.0;
  has_solution_ = false;
  prev_n_ = n_;
  policy_.reset();
  summary_ = MpcQpSummary{};
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::size_data(int N) {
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
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::size_workspace(int N) {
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
  products_.setZero(2 * (Eigen::Index{N + 1} * (nx_ + ngm_) + Eigen::Index{N} * nu_));
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::size_general_rows(int N) {
  // After every other buffer (setup): the rounding of the fixed-size
  // reductions over the stage matrices depends on their addresses modulo
  // 16, and a problem without general rows keeps the layout it had.
  ng_.assign(N + 1, 0);
  bg_.resize((N + 1) * ngm_);
  gv_.setZero(Eigen::Index{N + 1} * ngm_);
  dgv_.setZero(Eigen::Index{N + 1} * ngm_);
  const int stages = ngm_ > 0 ? N + 1 : 0;
  Dg_.assign(stages, Eigen::Matrix<double, Eigen::Dynamic, NX>::Zero(ngm_, nx_));
  Eg_.assign(stages, Eigen::Matrix<double, Eigen::Dynamic, NU>::Zero(ngm_, nu_));
  hg_q_.assign(stages, MatXX::Zero(nx_, nx_));
  hg_r_.assign(stages, MatUU::Zero(nu_, nu_));
  hg_s_.assign(stages, MatUX::Zero(nu_, nx_));
  hg_on_ = false;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::check_stage(int k, int last, const char* field) const {
  if (nx_ == 0) throw InputError(field, "setup() has not been called");
  if (k < 0 || k > last) throw InputError(stage_field(field, k), "stage index out of range");
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_options(const MpcQpConfig& options) {
  options.validate();
  options_ = options;
  data_changed();
  if (options_.active_set_limit > as_cap_) size_active_set();
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::size_active_set() {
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
void MpcQpEngine<NX, NU>::set_horizon(int n_active) {
  if (n_active < 1 || n_active > dims_.horizon)
    throw InputError("horizon", "must be in [1, setup horizon]");
  if (n_active != n_) data_changed();
  n_ = n_active;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_initial_state(const StateVec& x0) {
  if (x0.size() != nx_ || !all_finite(x0)) throw InputError("x0", "must be finite, size nx");
  x0_ = x0;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_dynamics(int k, const MatXX& A, const MatXU& B, const StateVec& c) {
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
void MpcQpEngine<NX, NU>::set_dynamics_all(const MatXX& A, const MatXU& B, const StateVec& c) {
  for (int k = 0; k < dims_.horizon; ++k) set_dynamics(k, A, B, c);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_cost(int k, const MatXX& Q, const MatUU& R, const MatUX& S,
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
void MpcQpEngine<NX, NU>::set_cost_all(const MatXX& Q, const MatUU& R, const MatUX& S,
                                       const StateVec& q, const InputVec& r) {
  for (int k = 0; k <= dims_.horizon; ++k) set_cost(k, Q, R, S, q, r);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_linear_cost(int k, const StateVec& q, const InputVec& r) {
  check_stage(k, dims_.horizon, "cost");
  if (q.size() != nx_ || !all_finite(q)) throw InputError(stage_field("q", k), "must be finite");
  if (r.size() != nu_ || !all_finite(r)) throw InputError(stage_field("r", k), "must be finite");
  q_[k] = q;
  r_[k] = r;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_state_bounds(int k, const StateVec& lb, const StateVec& ub) {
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
void MpcQpEngine<NX, NU>::set_state_bounds_all(const StateVec& lb, const StateVec& ub) {
  for (int k = 0; k <= dims_.horizon; ++k) set_state_bounds(k, lb, ub);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_input_bounds(int k, const InputVec& lb, const InputVec& ub) {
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
void MpcQpEngine<NX, NU>::set_input_bounds_all(const InputVec& lb, const InputVec& ub) {
  for (int k = 0; k < dims_.horizon; ++k) set_input_bounds(k, lb, ub);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_soft_state_weights(int k, const StateVec& weight) {
  check_stage(k, dims_.horizon, "soft_state_weights");
  if (weight.size() != nx_ || !all_finite(weight) || (weight.array() < 0.0).any())
    throw InputError(stage_field("soft_state_weights", k), "must be finite and >= 0, size nx");
  seg_x(bx_.w, k) = weight;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_terminal_constraint(const MatTX& C, const VecT& d) {
  if (C.rows() != nt_ || C.cols() != nx_ || !all_finite(C))
    throw InputError("terminal.C", "must be finite, n_terminal x nx");
  if (eq_factor_ != EqFactor::kNone && C_.topRows(nt_) != C) data_changed();
  C_.topRows(nt_) = C;
  set_terminal_target(d);
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_terminal_target(const VecT& d) {
  if (d.size() != nt_ || !all_finite(d))
    throw InputError("terminal.d", "must be finite, size n_terminal");
  d_.head(nt_) = d;
}

template <int NX, int NU>
void MpcQpEngine<NX, NU>::set_objective_constant(double c) {
  if (!std::isfinite(c)) throw InputError("objective_constant", "must be finite");
  objective_constant_ = c;
}

template <int NX, int NU>
int MpcQpEngine<NX, NU>::num_constraints() const {
  int m = nt_;
  for (int i = nx_; i < (n_ + 1) * nx_; ++i) {
    m += std::isfinite(bx_.lb(i)) ? 1 : 0;
    m += std::isfinite(bx_.ub(i)) ? 1 : 0;
  }
  for (int i = 0; i < n_ * nu_; ++i) {
    m += std::isfinite(bu_.lb(i)) ? 1 : 0;
    m += std::isfinite(bu_.ub(i)) ? 1 : 0;
  }
  for (int k = 0; k <= n_; ++k) {
    for (int i = k * ngm_; i < k * ngm_ + ng_[k]; ++i) {
      m += std::isfinite(bg_.lb(i)) ? 1 : 0;
      m += std::isfinite(bg_.ub(i)) ? 1 : 0;
    }
  }
  return m;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::objective() const {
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
double MpcQpEngine<NX, NU>::soft_penalty() const {
  double f = 0.0;
  for (int i = nx_; i < (n_ + 1) * nx_; ++i) {
    if (bx_.w(i) > 0.0) {
      f += bx_.w(i) * (std::max(0.0, bx_.lb(i) - x_(i)) + std::max(0.0, x_(i) - bx_.ub(i)));
    }
  }
  return ngm_ > 0 ? f + general_soft_penalty() : f;
}

template <int NX, int NU>
double MpcQpEngine<NX, NU>::objective_from_gradient() const {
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

// The members defined here, for the sizes the library ships.
#define QUADGNC_OPT_INSTANTIATE(NX, NU)                                                           \
  template void MpcQpEngine<NX, NU>::setup(const MpcQpDims& dims, const MpcQpConfig& options);    \
  template void MpcQpEngine<NX, NU>::size_data(int N);                                            \
  template void MpcQpEngine<NX, NU>::size_workspace(int N);                                       \
  template void MpcQpEngine<NX, NU>::size_general_rows(int N);                                    \
  template void MpcQpEngine<NX, NU>::check_stage(int k, int last, const char* field) const;       \
  template void MpcQpEngine<NX, NU>::set_options(const MpcQpConfig& options);                     \
  template void MpcQpEngine<NX, NU>::size_active_set();                                           \
  template void MpcQpEngine<NX, NU>::set_horizon(int n_active);                                   \
  template void MpcQpEngine<NX, NU>::set_initial_state(const MpcQpEngine<NX, NU>::StateVec& x0);  \
  template void MpcQpEngine<NX, NU>::set_dynamics(int k, const MpcQpEngine<NX, NU>::MatXX& A,     \
                                                  const MpcQpEngine<NX, NU>::MatXU& B,            \
                                                  const MpcQpEngine<NX, NU>::StateVec& c);        \
  template void MpcQpEngine<NX, NU>::set_dynamics_all(const MpcQpEngine<NX, NU>::MatXX& A,        \
                                                      const MpcQpEngine<NX, NU>::MatXU& B,        \
                                                      const MpcQpEngine<NX, NU>::StateVec& c);    \
  template void MpcQpEngine<NX, NU>::set_cost(                                                    \
      int k, const MpcQpEngine<NX, NU>::MatXX& Q, const MpcQpEngine<NX, NU>::MatUU& R,            \
      const MpcQpEngine<NX, NU>::MatUX& S, const MpcQpEngine<NX, NU>::StateVec& q,                \
      const MpcQpEngine<NX, NU>::InputVec& r);                                                    \
  template void MpcQpEngine<NX, NU>::set_cost_all(                                                \
      const MpcQpEngine<NX, NU>::MatXX& Q, const MpcQpEngine<NX, NU>::MatUU& R,                   \
      const MpcQpEngine<NX, NU>::MatUX& S, const MpcQpEngine<NX, NU>::StateVec& q,                \
      const MpcQpEngine<NX, NU>::InputVec& r);                                                    \
  template void MpcQpEngine<NX, NU>::set_linear_cost(                                             \
      int k, const MpcQpEngine<NX, NU>::StateVec& q, const MpcQpEngine<NX, NU>::InputVec& r);     \
  template void MpcQpEngine<NX, NU>::set_state_bounds(                                            \
      int k, const MpcQpEngine<NX, NU>::StateVec& lb, const MpcQpEngine<NX, NU>::StateVec& ub);   \
  template void MpcQpEngine<NX, NU>::set_state_bounds_all(                                        \
      const MpcQpEngine<NX, NU>::StateVec& lb, const MpcQpEngine<NX, NU>::StateVec& ub);          \
  template void MpcQpEngine<NX, NU>::set_input_bounds(                                            \
      int k, const MpcQpEngine<NX, NU>::InputVec& lb, const MpcQpEngine<NX, NU>::InputVec& ub);   \
  template void MpcQpEngine<NX, NU>::set_input_bounds_all(                                        \
      const MpcQpEngine<NX, NU>::InputVec& lb, const MpcQpEngine<NX, NU>::InputVec& ub);          \
  template void MpcQpEngine<NX, NU>::set_soft_state_weights(                                      \
      int k, const MpcQpEngine<NX, NU>::StateVec& weight);                                        \
  template void MpcQpEngine<NX, NU>::set_terminal_constraint(const MpcQpEngine<NX, NU>::MatTX& C, \
                                                             const MpcQpEngine<NX, NU>::VecT& d); \
  template void MpcQpEngine<NX, NU>::set_terminal_target(const MpcQpEngine<NX, NU>::VecT& d);     \
  template void MpcQpEngine<NX, NU>::set_objective_constant(double c);                            \
  template int MpcQpEngine<NX, NU>::num_constraints() const;                                      \
  template double MpcQpEngine<NX, NU>::objective() const;                                         \
  template double MpcQpEngine<NX, NU>::soft_penalty() const;                                      \
  template double MpcQpEngine<NX, NU>::objective_from_gradient() const;
QUADGNC_OPT_FOR_EACH_SIZE(QUADGNC_OPT_INSTANTIATE)
#undef QUADGNC_OPT_INSTANTIATE

}  // namespace quadgnc::opt::detail
