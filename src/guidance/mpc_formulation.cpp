#include "quadgnc/guidance/mpc_formulation.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {

namespace {
using Eigen::Matrix3d;
using Eigen::Vector3d;
using S9 = opt::MpcQpSolver<9, 3>;
using S3 = opt::MpcQpSolver<3, 1>;

void check_vec(const Vector3d& v, const char* field) {
  if (!v.allFinite()) throw InputError(std::string("mpc.") + field, "must be finite");
}
void check_range(const Vector3d& lo, const Vector3d& hi, const char* field) {
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(lo(i)) || std::isnan(hi(i)))
      throw InputError(std::string("mpc.") + field, "NaN bound");
    if (lo(i) > hi(i)) throw InputError(std::string("mpc.") + field, "min > max");
  }
}
void check_weight(double w, const char* field) {
  if (!std::isfinite(w) || w < 0.0)
    throw InputError(std::string("mpc.") + field, "must be finite and >= 0");
}
Vector3d ref_or_zero(const std::vector<Vector3d>& v, int k) {
  return v.empty() ? Vector3d::Zero() : v[k];
}
Matrix3d pair_matrix(const MpcFormulation& f) {
  Matrix3d R = Matrix3d::Zero();
  for (const auto& [i, j] : f.pairs) {
    Vector3d e = Vector3d::Zero();
    e(i) += 1.0;
    e(j) -= 1.0;
    R += f.rho * e * e.transpose();
  }
  return R;
}
}  // namespace

void MpcFormulation::validate() const {
  if (!(std::isfinite(Ts_s) && Ts_s > 0.0)) throw InputError("mpc.Ts_s", "must be positive");
  if (horizon < 1) throw InputError("mpc.horizon", "must be >= 1");
  if (control_horizon < 0) throw InputError("mpc.control_horizon", "must be >= 0");
  check_vec(p0_m, "p0_m");
  check_vec(v0_mps, "v0_mps");
  check_vec(a_prev_mps2, "a_prev_mps2");
  check_vec(p_target_m, "p_target_m");
  check_range(a_min_mps2, a_max_mps2, "a_min_mps2/a_max_mps2");
  check_range(v_min_mps, v_max_mps, "v_min_mps/v_max_mps");
  check_range(p_min_m, p_max_m, "p_min_m/p_max_m");
  if (da_max_mps2.hasNaN() || (da_max_mps2.array() < 0.0).any())
    throw InputError("mpc.da_max_mps2", "must be >= 0 (may be infinite)");
  for (const auto& [i, j] : pairs)
    if (i < 0 || i > 2 || j < 0 || j > 2) throw InputError("mpc.pairs", "axis index not in 0..2");
  check_weight(rho, "rho");
  check_weight(gamma, "gamma");
  check_weight(gamma_a, "gamma_a");
  check_weight(gamma_da, "gamma_da");
  if (!(std::isfinite(soft_weight) && soft_weight > 0.0))
    throw InputError("mpc.soft_weight", "must be positive and finite");
  auto check_refs = [&](const std::vector<Vector3d>& v, int need, const char* field) {
    if (!v.empty() && static_cast<int>(v.size()) < need)
      throw InputError(std::string("mpc.") + field, "needs " + std::to_string(need) + " entries");
    for (int k = 0; k < std::min<int>(need, static_cast<int>(v.size())); ++k)
      if (!v[k].allFinite()) throw InputError(std::string("mpc.") + field, "must be finite");
  };
  check_refs(pref_m, horizon + 1, "pref_m");
  check_refs(vref_mps, horizon + 1, "vref_mps");
  check_refs(aref_mps2, horizon, "aref_mps2");
  validate_position_rows();
}

void MpcFormulation::validate_position_rows() const {
  if (max_position_rows < 0) throw InputError("mpc.max_position_rows", "must be >= 0");
  if (!(std::isfinite(position_row_weight) && position_row_weight >= 0.0))
    throw InputError("mpc.position_row_weight", "must be finite and >= 0");
  if (position_row_count.empty()) return;
  if (static_cast<int>(position_row_count.size()) < horizon + 1)
    throw InputError("mpc.position_row_count", "needs horizon + 1 entries");
  if (static_cast<int>(position_rows.size()) < (horizon + 1) * max_position_rows)
    throw InputError("mpc.position_rows", "needs (horizon + 1) * max_position_rows entries");
  for (int k = 0; k <= horizon; ++k) {
    const int m = position_row_count[k];
    if (m < 0 || m > max_position_rows)
      throw InputError("mpc.position_row_count", "must be in [0, max_position_rows]");
    for (int i = 0; i < m; ++i) {
      const PositionRow& r = position_rows[k * max_position_rows + i];
      if (!r.n_local.allFinite() || !std::isfinite(r.b_m) ||
          std::abs(r.n_local.norm() - 1.0) > 1e-6)
        throw InputError("mpc.position_rows", "normals must be finite unit vectors, b finite");
    }
  }
}

const char* ToString(MpcPreset preset) noexcept {
  switch (preset) {
    case MpcPreset::kThesisTbvp:
      return "thesis-tbvp";
    case MpcPreset::kThesisTracking:
      return "thesis-tracking";
    case MpcPreset::kTilt:
      return "tilt";
  }
  return "unknown";
}

void apply_preset(MpcFormulation& f, MpcPreset preset) {
  switch (preset) {
    case MpcPreset::kThesisTbvp:
      f.pairs = {{0, 2}, {1, 0}};
      f.rho = 1.0, f.gamma = 0.0, f.gamma_a = 1e-6, f.gamma_da = 0.0, f.terminal = true;
      break;
    case MpcPreset::kThesisTracking:
      f.pairs = {{0, 2}, {1, 2}};
      f.rho = 1.0, f.gamma = 1.0, f.gamma_a = 1.0, f.gamma_da = 0.0, f.terminal = false;
      break;
    case MpcPreset::kTilt:
      f.pairs.clear();
      f.rho = 0.0, f.gamma = 0.0, f.gamma_a = 1.0, f.gamma_da = 10.0, f.terminal = true;
      break;
  }
}

MpcFormulation make_formulation(MpcPreset preset, int horizon) {
  MpcFormulation f;
  f.horizon = horizon;
  apply_preset(f, preset);
  f.pref_m.assign(horizon + 1, Vector3d::Zero());
  f.vref_mps.assign(horizon + 1, Vector3d::Zero());
  f.aref_mps2.assign(horizon, Vector3d::Zero());
  return f;
}

void simulate_plan(const MpcFormulation& f, const std::vector<Vector3d>& a,
                   std::vector<Vector3d>& p, std::vector<Vector3d>& v) {
  const int N = f.horizon;
  if (static_cast<int>(a.size()) < N) throw InputError("accelerations", "needs N entries");
  p.resize(N + 1);
  v.resize(N + 1);
  p[0] = f.p0_m;
  v[0] = f.v0_mps;
  const double T = f.Ts_s;
  for (int k = 0; k < N; ++k) {
    p[k + 1] = p[k] + T * v[k] + 0.5 * T * T * a[k];
    v[k + 1] = v[k] + T * a[k];
  }
}

double formulation_objective(const MpcFormulation& f, const std::vector<Vector3d>& a) {
  std::vector<Vector3d> p, v;
  simulate_plan(f, a, p, v);
  double J = 0.0;
  for (int k = 0; k < f.horizon; ++k) {
    for (const auto& [i, j] : f.pairs) J += f.rho * std::pow(a[k](i) - a[k](j), 2);
    J += f.gamma_a * (a[k] - ref_or_zero(f.aref_mps2, k)).squaredNorm();
    const Vector3d a_before = k == 0 ? f.a_prev_mps2 : a[k - 1];
    J += f.gamma_da * (a[k] - a_before).squaredNorm();
  }
  for (int k = 1; k <= f.horizon; ++k) {
    J += f.gamma * ((p[k] - ref_or_zero(f.pref_m, k)).squaredNorm() +
                    (v[k] - ref_or_zero(f.vref_mps, k)).squaredNorm());
  }
  return J;
}

double formulation_violation(const MpcFormulation& f, const std::vector<Vector3d>& a) {
  std::vector<Vector3d> p, v;
  simulate_plan(f, a, p, v);
  double viol = 0.0;
  auto box = [&](const Vector3d& x, const Vector3d& lo, const Vector3d& hi) {
    for (int i = 0; i < 3; ++i) viol = std::max({viol, lo(i) - x(i), x(i) - hi(i)});
  };
  const int P = f.effective_control_horizon();
  for (int k = 0; k < f.horizon; ++k) {
    box(a[k], f.a_min_mps2, f.a_max_mps2);
    const Vector3d da = a[k] - (k == 0 ? f.a_prev_mps2 : a[k - 1]);
    if (k < P) {
      box(da, -f.da_max_mps2, f.da_max_mps2);
    } else {
      viol = std::max(viol, da.cwiseAbs().maxCoeff());
    }
  }
  if (!f.soft_bounds) {
    for (int k = 1; k <= f.horizon; ++k) {
      box(p[k], f.p_min_m, f.p_max_m);
      box(v[k], f.v_min_mps, f.v_max_mps);
    }
  }
  if (f.position_row_weight == 0.0) {
    for (int k = 1; k <= f.horizon; ++k)
      for (int i = 0; i < f.rows_at(k); ++i) {
        const auto& r = f.position_rows[k * f.max_position_rows + i];
        viol = std::max(viol, r.b_m - r.n_local.dot(p[k]));
      }
  }
  if (f.terminal) {
    viol = std::max({viol, (p[f.horizon] - f.p_target_m).cwiseAbs().maxCoeff(),
                     v[f.horizon].cwiseAbs().maxCoeff(), a[f.horizon - 1].cwiseAbs().maxCoeff()});
  }
  return viol;
}

// ---- solver front end ---------------------------------------------------------

struct MpcGuidanceSolver::Impl {
  S9 coupled;
  std::array<S3, 3> axis;
  bool terminal = false;
  // cached structure of the last load (to skip rewriting unchanged data)
  double Ts = -1.0;
  int P = -1, N = -1;
  double rho = -1, gamma = -1, gamma_a = -1, gamma_da = -1;
  bool soft = false;
  std::vector<std::pair<int, int>> pairs;
  // General rows of the position rows (coupled solver): one row per
  // half-space, D = [n' 0 0], no input term.
  Eigen::Matrix<double, Eigen::Dynamic, 9> row_D;
  Eigen::VectorXd row_lo, row_hi, row_w;
  Eigen::MatrixXd no_E;
};

MpcGuidanceSolver::MpcGuidanceSolver() : impl_(std::make_unique<Impl>()) {}
MpcGuidanceSolver::~MpcGuidanceSolver() = default;
MpcGuidanceSolver::MpcGuidanceSolver(MpcGuidanceSolver&&) noexcept = default;
MpcGuidanceSolver& MpcGuidanceSolver::operator=(MpcGuidanceSolver&&) noexcept = default;

void MpcGuidanceSolver::setup(const MpcFormulation& f, const opt::MpcQpConfig& options) {
  f.validate();
  separable_ = f.separable();
  horizon_ = f.horizon;
  impl_ = std::make_unique<Impl>();
  impl_->terminal = f.terminal;
  impl_->pairs.reserve(8);
  if (separable_) {
    for (auto& s : impl_->axis)
      s.setup({.horizon = f.horizon, .nx = 3, .nu = 1, .n_terminal = f.terminal ? 3 : 0}, options);
  } else {
    const int ng = f.max_position_rows;
    impl_->coupled.setup(
        {.horizon = f.horizon, .nx = 9, .nu = 3, .n_terminal = f.terminal ? 9 : 0, .ng_max = ng},
        options);
    impl_->row_D.setZero(ng, 9);
    impl_->row_lo.setZero(ng);
    impl_->row_hi.setConstant(ng, MpcFormulation::kInf);
    impl_->row_w.setZero(ng);
  }
  summary_ = opt::MpcQpSummary{};
}

void MpcGuidanceSolver::load(const MpcFormulation& f) {
  Impl& m = *impl_;
  const int N = f.horizon;
  const int P = f.effective_control_horizon();
  const double T = f.Ts_s;
  const bool dyn_changed = m.Ts != T || m.P != P || m.N != N;
  const bool cost_changed = dyn_changed || m.rho != f.rho || m.gamma != f.gamma ||
                            m.gamma_a != f.gamma_a || m.gamma_da != f.gamma_da ||
                            m.pairs != f.pairs;
  const bool bounds_soft_changed = dyn_changed || m.soft != f.soft_bounds;
  constexpr double kInf = MpcFormulation::kInf;
  const double g = f.gamma, ga = f.gamma_a;
  // The reference terms of J that no variable touches. The solver adds them
  // to its objective, so that its relative gap test refers to J itself (J
  // ~ 1e-6 near the end of a tracking run, against ~ -1e3 for the QP part).
  Vector3d constant_axis = Vector3d::Zero();
  for (int k = 1; k <= N; ++k) {
    constant_axis +=
        g * (ref_or_zero(f.pref_m, k).cwiseAbs2() + ref_or_zero(f.vref_mps, k).cwiseAbs2());
    constant_axis += ga * ref_or_zero(f.aref_mps2, k - 1).cwiseAbs2();
  }
  const double constant = constant_axis.sum();
  if (separable_) {
    for (int i = 0; i < 3; ++i) {
      S3& s = m.axis[i];
      s.set_horizon(N);
      s.set_objective_constant(constant_axis(i));
      if (dyn_changed || cost_changed) {
        const Eigen::Matrix3d A =
            (Eigen::Matrix3d() << 1, T, 0.5 * T * T, 0, 1, T, 0, 0, 1).finished();
        const Eigen::Vector3d B(0.5 * T * T, T, 1.0);
        const Eigen::Matrix3d Q = Eigen::Vector3d(2 * g, 2 * g, 2 * ga).asDiagonal();
        for (int k = 0; k < N; ++k) {
          const bool free = k < P;
          s.set_dynamics(k, A, free ? B : Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
          s.set_cost(k, k == 0 ? Eigen::Matrix3d::Zero() : Q,
                     Eigen::Matrix<double, 1, 1>(free ? 2 * f.gamma_da : 1.0),
                     Eigen::Matrix<double, 1, 3>::Zero(), Eigen::Vector3d::Zero(),
                     Eigen::Matrix<double, 1, 1>::Zero());
        }
        s.set_cost(N, Q, Eigen::Matrix<double, 1, 1>::Zero(), Eigen::Matrix<double, 1, 3>::Zero(),
                   Eigen::Vector3d::Zero(), Eigen::Matrix<double, 1, 1>::Zero());
      }
      for (int k = 0; k < N; ++k) {
        // No rate bound after the control horizon (an if, not ?: with the
        // infinite constant, which clang-tidy 14 takes for a narrowing).
        double d = kInf;
        if (k < P) d = f.da_max_mps2(i);
        s.set_input_bounds(k, Eigen::Matrix<double, 1, 1>(-d), Eigen::Matrix<double, 1, 1>(d));
      }
      for (int k = 1; k <= N; ++k) {
        s.set_linear_cost(k,
                          Eigen::Vector3d(-2 * g * ref_or_zero(f.pref_m, k)(i),
                                          -2 * g * ref_or_zero(f.vref_mps, k)(i),
                                          -2 * ga * ref_or_zero(f.aref_mps2, k - 1)(i)),
                          Eigen::Matrix<double, 1, 1>::Zero());
        s.set_state_bounds(k, Eigen::Vector3d(f.p_min_m(i), f.v_min_mps(i), f.a_min_mps2(i)),
                           Eigen::Vector3d(f.p_max_m(i), f.v_max_mps(i), f.a_max_mps2(i)));
        if (bounds_soft_changed) {
          const double w = f.soft_bounds ? f.soft_weight : 0.0;
          s.set_soft_state_weights(k, Eigen::Vector3d(w, w, 0.0));
        }
      }
      if (m.terminal)
        s.set_terminal_constraint(Eigen::Matrix3d::Identity(),
                                  Eigen::Vector3d(f.p_target_m(i), 0.0, 0.0));
      s.set_initial_state(Eigen::Vector3d(f.p0_m(i), f.v0_mps(i), f.a_prev_mps2(i)));
    }
  } else {
    using M9 = S9::MatXX;
    using V9 = S9::StateVec;
    using M93 = S9::MatXU;
    S9& s = m.coupled;
    s.set_horizon(N);
    s.set_objective_constant(constant);
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    if (dyn_changed || cost_changed) {
      M9 A = M9::Identity();
      A.block<3, 3>(0, 3) = T * I;
      A.block<3, 3>(0, 6) = 0.5 * T * T * I;
      A.block<3, 3>(3, 6) = T * I;
      M93 B;
      B << 0.5 * T * T * I, T * I, I;
      M9 Q = M9::Zero();
      Q.block<3, 3>(0, 0) = 2 * g * I;
      Q.block<3, 3>(3, 3) = 2 * g * I;
      Q.block<3, 3>(6, 6) = 2 * (pair_matrix(f) + ga * I);
      for (int k = 0; k < N; ++k) {
        const bool free = k < P;
        s.set_dynamics(k, A, free ? B : M93::Zero(), V9::Zero());
        s.set_cost(k, k == 0 ? M9::Zero() : Q, (free ? 2 * f.gamma_da : 1.0) * I, S9::MatUX::Zero(),
                   V9::Zero(), Eigen::Vector3d::Zero());
      }
      s.set_cost(N, Q, I, S9::MatUX::Zero(), V9::Zero(), Eigen::Vector3d::Zero());
    }
    for (int k = 0; k < N; ++k) {
      const Eigen::Vector3d d =
          k < P ? Eigen::Vector3d(f.da_max_mps2) : Eigen::Vector3d::Constant(kInf);
      s.set_input_bounds(k, -d, d);
    }
    V9 lb, ub, q;
    for (int k = 1; k <= N; ++k) {
      q << -2 * g * ref_or_zero(f.pref_m, k), -2 * g * ref_or_zero(f.vref_mps, k),
          -2 * ga * ref_or_zero(f.aref_mps2, k - 1);
      s.set_linear_cost(k, q, Eigen::Vector3d::Zero());
      lb << f.p_min_m, f.v_min_mps, f.a_min_mps2;
      ub << f.p_max_m, f.v_max_mps, f.a_max_mps2;
      s.set_state_bounds(k, lb, ub);
      if (bounds_soft_changed) {
        const double w = f.soft_bounds ? f.soft_weight : 0.0;
        V9 wv;
        wv << Eigen::Vector3d::Constant(w), Eigen::Vector3d::Constant(w), Eigen::Vector3d::Zero();
        s.set_soft_state_weights(k, wv);
      }
    }
    if (m.terminal) {
      V9 d;
      d << f.p_target_m, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero();
      s.set_terminal_constraint(M9::Identity(), d);
    }
    V9 x0;
    x0 << f.p0_m, f.v0_mps, f.a_prev_mps2;
    s.set_initial_state(x0);
    if (f.max_position_rows > 0) load_position_rows(f);
  }
  m.Ts = T, m.P = P, m.N = N, m.rho = f.rho, m.gamma = f.gamma, m.gamma_a = f.gamma_a;
  m.gamma_da = f.gamma_da, m.soft = f.soft_bounds;
  if (cost_changed) m.pairs = f.pairs;  // capacity reserved at setup
}

void MpcGuidanceSolver::load_position_rows(const MpcFormulation& f) {
  // Row i of stage k: n_i' p_k >= b_i on the position block of x_k.
  Impl& m = *impl_;
  const int ng = f.max_position_rows;
  for (int k = 0; k <= horizon_; ++k) {
    const int rows = k <= f.horizon ? f.rows_at(k) : 0;
    for (int i = 0; i < rows; ++i) {
      const MpcFormulation::PositionRow& r = f.position_rows[k * ng + i];
      m.row_D.row(i).head<3>() = r.n_local.transpose();
      m.row_lo(i) = r.b_m;
      m.row_w(i) = f.position_row_weight;
    }
    m.coupled.set_general_rows(k, m.row_D.topRows(rows), m.no_E, m.row_lo.head(rows),
                               m.row_hi.head(rows), m.row_w.head(rows));
  }
}

const opt::MpcQpSummary& MpcGuidanceSolver::solve(const MpcFormulation& f, bool warm,
                                                  int warm_shift) {
  if (!impl_ || horizon_ == 0) throw InputError("MpcGuidanceSolver", "setup() has not been called");
  if (f.horizon < 1 || f.horizon > horizon_)
    throw InputError("mpc.horizon", "must be in [1, setup horizon]");
  if (f.separable() != separable_ || f.terminal != impl_->terminal)
    throw InputError("mpc", "structure (separable / terminal) differs from setup");
  if (f.max_position_rows != impl_->row_lo.size())
    throw InputError("mpc.max_position_rows", "differs from setup");
  load(f);
  const int shift = warm ? std::max(0, warm_shift) : -1;
  if (separable_) {
    summary_ = opt::MpcQpSummary{};
    summary_.status = opt::SolveStatus::kSolved;
    summary_.primal_residual = summary_.dual_residual = summary_.gap = 0.0;
    summary_.unconstrained_optimum = true;
    summary_.reused_factorization = true;
    for (auto& s : impl_->axis) {
      const auto& a = s.solve(shift);
      if (a.status != opt::SolveStatus::kSolved && summary_.status == opt::SolveStatus::kSolved)
        summary_.status = a.status;
      summary_.iterations = std::max(summary_.iterations, a.iterations);
      summary_.primal_residual = std::max(summary_.primal_residual, a.primal_residual);
      summary_.dual_residual = std::max(summary_.dual_residual, a.dual_residual);
      summary_.gap += a.gap;
      summary_.objective += a.objective;
      summary_.solve_time_us += a.solve_time_us;
      summary_.warm_started = a.warm_started;
      summary_.warm_restarted = summary_.warm_restarted || a.warm_restarted;
      summary_.warm_skipped = summary_.warm_skipped || a.warm_skipped;
      summary_.dropped_rows += a.dropped_rows;
      summary_.unconstrained_optimum = summary_.unconstrained_optimum && a.unconstrained_optimum;
      summary_.active_set_rows += a.active_set_rows;
      summary_.active_set_steps += a.active_set_steps;
      summary_.polished = summary_.polished || a.polished;
      summary_.polish_tries += a.polish_tries;
      summary_.reused_factorization = summary_.reused_factorization && a.reused_factorization;
    }
  } else {
    summary_ = impl_->coupled.solve(shift);
  }
  return summary_;
}

Eigen::Vector3d MpcGuidanceSolver::acceleration(int k) const {
  // a_k = a_{k-1} + da_k is the acceleration component of x_{k+1}.
  if (separable_) {
    return {impl_->axis[0].state(k + 1)(2), impl_->axis[1].state(k + 1)(2),
            impl_->axis[2].state(k + 1)(2)};
  }
  return impl_->coupled.state(k + 1).tail<3>();
}

Eigen::Vector3d MpcGuidanceSolver::position(int k) const {
  if (separable_)
    return {impl_->axis[0].state(k)(0), impl_->axis[1].state(k)(0), impl_->axis[2].state(k)(0)};
  return impl_->coupled.state(k).head<3>();
}

Eigen::Vector3d MpcGuidanceSolver::velocity(int k) const {
  if (separable_)
    return {impl_->axis[0].state(k)(1), impl_->axis[1].state(k)(1), impl_->axis[2].state(k)(1)};
  return impl_->coupled.state(k).segment<3>(3);
}

void MpcGuidanceSolver::accelerations(std::vector<Eigen::Vector3d>& out) const {
  const int N = separable_ ? impl_->axis[0].horizon() : impl_->coupled.horizon();
  out.resize(N);
  for (int k = 0; k < N; ++k) out[k] = acceleration(k);
}

int MpcGuidanceSolver::num_variables() const {
  if (separable_) {
    int n = 0;
    for (const auto& s : impl_->axis) n += s.num_variables();
    return n;
  }
  return impl_->coupled.num_variables();
}

const opt::MpcQpSolver<9, 3>& MpcGuidanceSolver::coupled_qp() const noexcept {
  return impl_->coupled;
}

const opt::MpcQpSolver<3, 1>& MpcGuidanceSolver::axis_qp(int i) const noexcept {
  return impl_->axis[static_cast<std::size_t>(i)];
}

int MpcGuidanceSolver::num_constraints() const {
  if (separable_) {
    int n = 0;
    for (const auto& s : impl_->axis) n += s.num_constraints();
    return n;
  }
  return impl_->coupled.num_constraints();
}

}  // namespace quadgnc::guidance
