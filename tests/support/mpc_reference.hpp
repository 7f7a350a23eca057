#pragma once
// Test support for the MPC QP solver: problem data in plain dynamic matrices,
// a loader for MpcQpSolver, an independent dense reference (a plain dense
// primal-dual interior point on the full KKT matrix, no structure), the
// objective evaluated from the primal alone, and a KKT check from the
// solver's primal, costates and bound multipliers; random problems (feasible by
// construction) and boxes around their unconstrained optimum, shared by the
// solver's test files. Header only.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "quadgnc/opt/mpc_qp.hpp"

namespace quadgnc::test_support {
using Eigen::MatrixXd;
using Eigen::VectorXd;
using quadgnc::opt::MpcQpConfig;

// Problem data in plain dynamic matrices (time-varying).
struct Mpc {
  int N = 0, nx = 0, nu = 0, nt = 0;
  std::vector<MatrixXd> A, B, Q, R, S;
  std::vector<VectorXd> c, q, r, xlb, xub, ulb, uub, w;
  MatrixXd C;
  VectorXd d, x0;
  // General rows lg <= Dg x_k + Eg u_k <= ug per stage k = 0..N (all empty:
  // none; a stage without rows has Dg[k].rows() == 0), soft weight wg (0 hard).
  std::vector<MatrixXd> Dg, Eg;
  std::vector<VectorXd> lg, ug, wg;
  // The trajectory that make_feasible() made feasible.
  std::vector<VectorXd> xf, uf;
  [[nodiscard]] int ng_max() const {
    int m = 0;
    for (const MatrixXd& D : Dg) m = std::max(m, static_cast<int>(D.rows()));
    return m;
  }
  [[nodiscard]] int rows_at(int k) const { return Dg.empty() ? 0 : static_cast<int>(Dg[k].rows()); }
};

// The data that the equality-constrained factorisation depends on (the
// matrices, with their linear terms and the terminal target).
template <class Solver>
void set_data(const Mpc& p, Solver& s) {
  for (int k = 0; k < p.N; ++k) s.set_dynamics(k, p.A[k], p.B[k], p.c[k]);
  for (int k = 0; k <= p.N; ++k) s.set_cost(k, p.Q[k], p.R[k], p.S[k], p.q[k], p.r[k]);
  if (p.nt > 0) s.set_terminal_constraint(p.C, p.d);
}

template <class Solver>
void set_general(const Mpc& p, Solver& s) {
  if (p.Dg.empty()) return;
  for (int k = 0; k <= p.N; ++k) s.set_general_rows(k, p.Dg[k], p.Eg[k], p.lg[k], p.ug[k], p.wg[k]);
}

template <class Solver>
void load(const Mpc& p, Solver& s, const MpcQpConfig& opt = {}) {
  s.setup({.horizon = p.N, .nx = p.nx, .nu = p.nu, .n_terminal = p.nt, .ng_max = p.ng_max()}, opt);
  set_data(p, s);
  set_general(p, s);
  for (int k = 0; k < p.N; ++k) s.set_input_bounds(k, p.ulb[k], p.uub[k]);
  for (int k = 0; k <= p.N; ++k) {
    s.set_state_bounds(k, p.xlb[k], p.xub[k]);
    s.set_soft_state_weights(k, p.w[k]);
  }
  s.set_initial_state(p.x0);
}

// ---- independent dense reference -------------------------------------------
// Variables z = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N, sl, su] where sl, su
// are the soft violations of every state row (zero-weight rows fix them to 0
// through the bound sl, su >= 0 and a large cost is not needed: hard rows
// simply do not get the slack in their inequality).
struct DenseQp {
  MatrixXd H, E, G;
  VectorXd g, f, h;
  double constant = 0.0;
};

inline int ui(const Mpc& p, int k) { return k * (p.nx + p.nu); }
inline int xi(const Mpc& p, int k) { return k * (p.nx + p.nu) - p.nx; }  // k >= 1

inline DenseQp dense(const Mpc& p) {
  const int nz = p.N * (p.nx + p.nu);
  const int ns = p.N * p.nx;  // soft slack per state row and side
  // One more slack per finite side of a soft general row.
  int ngs = 0;
  for (int k = 0; k <= p.N; ++k)
    for (int i = 0; i < p.rows_at(k); ++i)
      if (p.wg[k](i) > 0.0)
        ngs += (std::isfinite(p.lg[k](i)) ? 1 : 0) + (std::isfinite(p.ug[k](i)) ? 1 : 0);
  const int n = nz + 2 * ns + ngs;
  DenseQp d;
  d.H = MatrixXd::Zero(n, n);
  d.g = VectorXd::Zero(n);
  for (int k = 0; k < p.N; ++k) {
    const int iu = ui(p, k);
    d.H.block(iu, iu, p.nu, p.nu) += p.R[k];
    d.g.segment(iu, p.nu) += p.r[k];
    if (k == 0) {
      d.g.segment(iu, p.nu) += p.S[0] * p.x0;
      d.constant += 0.5 * p.x0.dot(p.Q[0] * p.x0) + p.q[0].dot(p.x0);
    } else {
      const int ix = xi(p, k);
      d.H.block(iu, ix, p.nu, p.nx) += p.S[k];
      d.H.block(ix, iu, p.nx, p.nu) += p.S[k].transpose();
    }
  }
  for (int k = 1; k <= p.N; ++k) {
    const int ix = xi(p, k);
    d.H.block(ix, ix, p.nx, p.nx) += p.Q[k];
    d.g.segment(ix, p.nx) += p.q[k];
  }
  // equalities
  d.E = MatrixXd::Zero(p.N * p.nx + p.nt, n);
  d.f = VectorXd::Zero(p.N * p.nx + p.nt);
  for (int k = 0; k < p.N; ++k) {
    const int row = k * p.nx;
    d.E.block(row, xi(p, k + 1), p.nx, p.nx) = MatrixXd::Identity(p.nx, p.nx);
    d.E.block(row, ui(p, k), p.nx, p.nu) = -p.B[k];
    if (k == 0) {
      d.f.segment(row, p.nx) = p.A[0] * p.x0 + p.c[0];
    } else {
      d.E.block(row, xi(p, k), p.nx, p.nx) = -p.A[k];
      d.f.segment(row, p.nx) = p.c[k];
    }
  }
  if (p.nt > 0) {
    d.E.block(p.N * p.nx, xi(p, p.N), p.nt, p.nx) = p.C;
    d.f.tail(p.nt) = p.d;
  }
  // inequalities G z <= h
  std::vector<std::pair<VectorXd, double>> rows;
  auto add = [&](int idx, double sign, double bound, int slack) {
    VectorXd gr = VectorXd::Zero(n);
    gr(idx) = sign;
    if (slack >= 0) gr(slack) = -1.0;
    rows.emplace_back(gr, sign * bound);
  };
  for (int k = 0; k < p.N; ++k)
    for (int i = 0; i < p.nu; ++i) {
      if (std::isfinite(p.ulb[k](i))) add(ui(p, k) + i, -1.0, p.ulb[k](i), -1);
      if (std::isfinite(p.uub[k](i))) add(ui(p, k) + i, 1.0, p.uub[k](i), -1);
    }
  for (int k = 1; k <= p.N; ++k)
    for (int i = 0; i < p.nx; ++i) {
      const int s = (k - 1) * p.nx + i;
      const bool soft = p.w[k](i) > 0.0;
      if (std::isfinite(p.xlb[k](i))) add(xi(p, k) + i, -1.0, p.xlb[k](i), soft ? nz + s : -1);
      if (std::isfinite(p.xub[k](i))) add(xi(p, k) + i, 1.0, p.xub[k](i), soft ? nz + ns + s : -1);
      // slack variables: >= 0 and cost w (unused slacks fixed at 0 by a
      // tiny quadratic to keep the dense KKT matrix regular).
      for (int side = 0; side < 2; ++side) {
        const int sidx = nz + side * ns + s;
        const bool used =
            soft && (side == 0 ? std::isfinite(p.xlb[k](i)) : std::isfinite(p.xub[k](i)));
        if (used) {
          d.g(sidx) = p.w[k](i);
          VectorXd gr = VectorXd::Zero(n);
          gr(sidx) = -1.0;
          rows.emplace_back(gr, 0.0);
        } else {
          d.H(sidx, sidx) = 1.0;
        }
      }
    }
  // General rows: sign (D x_k + E u_k) <= sign bound (+ slack), x_0 data.
  int next_slack = nz + 2 * ns;
  for (int k = 0; k <= p.N; ++k) {
    for (int i = 0; i < p.rows_at(k); ++i) {
      VectorXd a = VectorXd::Zero(n);
      double c0 = 0.0;
      if (k == 0) {
        c0 = p.Dg[k].row(i).dot(p.x0);
      } else {
        a.segment(xi(p, k), p.nx) = p.Dg[k].row(i).transpose();
      }
      if (k < p.N && p.Eg[k].size() > 0) a.segment(ui(p, k), p.nu) = p.Eg[k].row(i).transpose();
      const bool soft = p.wg[k](i) > 0.0;
      for (int side = 0; side < 2; ++side) {
        const double bound = side == 0 ? p.lg[k](i) : p.ug[k](i);
        if (!std::isfinite(bound)) continue;
        const double sign = side == 0 ? -1.0 : 1.0;
        VectorXd gr = sign * a;
        if (soft) {
          gr(next_slack) = -1.0;
          d.g(next_slack) = p.wg[k](i);
          VectorXd pos = VectorXd::Zero(n);
          pos(next_slack) = -1.0;
          rows.emplace_back(pos, 0.0);
          ++next_slack;
        }
        rows.emplace_back(gr, sign * (bound - c0));
      }
    }
  }
  d.G = MatrixXd::Zero(static_cast<int>(rows.size()), n);
  d.h = VectorXd::Zero(static_cast<int>(rows.size()));
  for (int i = 0; i < static_cast<int>(rows.size()); ++i) {
    d.G.row(i) = rows[i].first.transpose();
    d.h(i) = rows[i].second;
  }
  return d;
}

// Dense primal-dual path following (no structure, full KKT LU); returns the
// optimal objective (including the constant) and the primal z.
inline double dense_solve(const DenseQp& d, VectorXd& z) {
  const int n = static_cast<int>(d.H.rows()), me = static_cast<int>(d.E.rows());
  const int mi = static_cast<int>(d.G.rows());
  z = VectorXd::Zero(n);
  VectorXd y = VectorXd::Zero(me), s = VectorXd::Ones(mi), l = VectorXd::Ones(mi);
  for (int it = 0; it < 120; ++it) {
    const VectorXd rd = d.H * z + d.g + d.E.transpose() * y + d.G.transpose() * l;
    const VectorXd re = d.E * z - d.f;
    const VectorXd ri = d.G * z + s - d.h;
    const double mu = mi > 0 ? s.dot(l) / mi : 0.0;
    if (rd.lpNorm<Eigen::Infinity>() < 1e-10 && re.lpNorm<Eigen::Infinity>() < 1e-10 &&
        (mi == 0 || ri.lpNorm<Eigen::Infinity>() < 1e-10) && mu < 1e-12)
      break;
    const double sigma = 0.1;
    // reduce: dl = (l/s) (G dz + ri) + (sigma mu - s l)/s ... (standard)
    const VectorXd dinv = l.cwiseQuotient(s);
    MatrixXd K = MatrixXd::Zero(n + me, n + me);
    K.topLeftCorner(n, n) = d.H + d.G.transpose() * dinv.asDiagonal() * d.G;
    K.topRightCorner(n, me) = d.E.transpose();
    K.bottomLeftCorner(me, n) = d.E;
    K.topLeftCorner(n, n).diagonal().array() += 1e-13;
    VectorXd rhs(n + me);
    const VectorXd rc = sigma * mu * VectorXd::Ones(mi) - s.cwiseProduct(l);
    // s dl + l ds = rc, ds = -G dz - ri  ->  dl = (rc + l (G dz + ri)) / s
    rhs.head(n) = -rd - d.G.transpose() * (rc + l.cwiseProduct(ri)).cwiseQuotient(s);
    rhs.tail(me) = -re;
    const VectorXd sol = K.partialPivLu().solve(rhs);
    const VectorXd dz = sol.head(n), dy = sol.tail(me);
    const VectorXd ds = -d.G * dz - ri;
    const VectorXd dl = (rc - l.cwiseProduct(ds)).cwiseQuotient(s);
    double a = 1.0;
    for (int i = 0; i < mi; ++i) {
      if (ds(i) < 0) a = std::min(a, -0.99 * s(i) / ds(i));
      if (dl(i) < 0) a = std::min(a, -0.99 * l(i) / dl(i));
    }
    z += a * dz;
    y += a * dy;
    s += a * ds;
    l += a * dl;
  }
  return 0.5 * z.dot(d.H * z) + d.g.dot(z) + d.constant;
}

// Objective of the solver's convention evaluated independently from its primal.
template <class Solver>
double objective_of(const Mpc& p, const Solver& s) {
  double f = 0.0;
  for (int k = 0; k <= p.N; ++k) {
    const VectorXd x = s.state(k);
    f += 0.5 * x.dot(p.Q[k] * x) + p.q[k].dot(x);
    if (k < p.N) {
      const VectorXd u = s.input(k);
      f += 0.5 * u.dot(p.R[k] * u) + u.dot(p.S[k] * x) + p.r[k].dot(u);
    }
    if (k >= 1)
      for (int i = 0; i < p.nx; ++i)
        f += p.w[k](i) * (std::max(0.0, p.xlb[k](i) - x(i)) + std::max(0.0, x(i) - p.xub[k](i)));
    for (int i = 0; i < p.rows_at(k); ++i) {
      if (!(p.wg[k](i) > 0.0)) continue;
      double v = p.Dg[k].row(i).dot(x);
      if (k < p.N && p.Eg[k].size() > 0) v += p.Eg[k].row(i).dot(VectorXd(s.input(k)));
      f += p.wg[k](i) * (std::max(0.0, p.lg[k](i) - v) + std::max(0.0, v - p.ug[k](i)));
    }
  }
  return f;
}

/// Largest KKT residuals of a solver's point: stationarity, primal
/// feasibility (dynamics, bounds, terminal rows, x_0), dual feasibility (the
/// most negative multiplier, <= 0) and complementarity (largest product).
struct KktResiduals {
  double stationarity = 0.0, primal = 0.0, dual = 0.0, complementarity = 0.0;
};

template <class Solver>
KktResiduals kkt_residuals(const Mpc& p, const Solver& s) {
  double stat = 0.0, prim = 0.0, comp = 0.0, dual = 0.0;
  prim = (VectorXd(s.state(0)) - p.x0).lpNorm<Eigen::Infinity>();
  for (int k = 0; k < p.N; ++k) {
    const VectorXd x = s.state(k), u = s.input(k), xn = s.state(k + 1);
    prim = std::max(prim, (p.A[k] * x + p.B[k] * u + p.c[k] - xn).lpNorm<Eigen::Infinity>());
    const VectorXd ll = s.input_lower_multiplier(k), lu = s.input_upper_multiplier(k);
    VectorXd gu = p.R[k] * u + p.S[k] * x + p.r[k] +
                  p.B[k].transpose() * VectorXd(s.costate(k + 1)) - ll + lu;
    if (p.rows_at(k) > 0 && p.Eg[k].size() > 0)
      gu -= p.Eg[k].transpose() * (s.general_lower_multiplier(k) - s.general_upper_multiplier(k));
    stat = std::max(stat, gu.lpNorm<Eigen::Infinity>());
    for (int i = 0; i < p.nu; ++i) {
      dual = std::min({dual, ll(i), lu(i)});
      if (std::isfinite(p.ulb[k](i))) {
        prim = std::max(prim, p.ulb[k](i) - u(i));
        comp = std::max(comp, ll(i) * std::abs(u(i) - p.ulb[k](i)));
      } else {
        EXPECT_EQ(ll(i), 0.0);
      }
      if (std::isfinite(p.uub[k](i))) {
        prim = std::max(prim, u(i) - p.uub[k](i));
        comp = std::max(comp, lu(i) * std::abs(p.uub[k](i) - u(i)));
      } else {
        EXPECT_EQ(lu(i), 0.0);
      }
    }
  }
  for (int k = 1; k <= p.N; ++k) {
    const VectorXd x = s.state(k);
    const VectorXd ll = s.state_lower_multiplier(k), lu = s.state_upper_multiplier(k);
    VectorXd gx = p.Q[k] * x + p.q[k] - VectorXd(s.costate(k)) - ll + lu;
    if (k < p.N) {
      gx += p.S[k].transpose() * VectorXd(s.input(k)) +
            p.A[k].transpose() * VectorXd(s.costate(k + 1));
    } else if (p.nt > 0) {
      gx += p.C.transpose() * VectorXd(s.terminal_multiplier());
    }
    if (p.rows_at(k) > 0)
      gx -= p.Dg[k].transpose() * (s.general_lower_multiplier(k) - s.general_upper_multiplier(k));
    stat = std::max(stat, gx.lpNorm<Eigen::Infinity>());
    for (int i = 0; i < p.nx; ++i) {
      dual = std::min({dual, ll(i), lu(i)});
      const bool soft = p.w[k](i) > 0.0;
      if (soft) {
        // exact penalty: multiplier in [0, w]; equals w when violated.
        dual = std::min({dual, p.w[k](i) - ll(i), p.w[k](i) - lu(i)});
      }
      if (std::isfinite(p.xlb[k](i))) {
        const double slack = x(i) - p.xlb[k](i);
        if (!soft) prim = std::max(prim, -slack);
        if (slack >= 0.0)
          comp = std::max(comp, ll(i) * slack);
        else
          comp = std::max(comp, (p.w[k](i) - ll(i)) * -slack);
      }
      if (std::isfinite(p.xub[k](i))) {
        const double slack = p.xub[k](i) - x(i);
        if (!soft) prim = std::max(prim, -slack);
        if (slack >= 0.0)
          comp = std::max(comp, lu(i) * slack);
        else
          comp = std::max(comp, (p.w[k](i) - lu(i)) * -slack);
      }
    }
  }
  if (p.nt > 0)
    prim = std::max(prim, (p.C * VectorXd(s.state(p.N)) - p.d).lpNorm<Eigen::Infinity>());
  // General rows: feasibility (hard), multiplier signs and bounds (soft:
  // in [0, w]), complementarity as for the soft state rows.
  for (int k = 0; k <= p.N; ++k) {
    const int m = p.rows_at(k);
    if (m == 0) continue;
    const VectorXd ll = s.general_lower_multiplier(k), lu = s.general_upper_multiplier(k);
    for (int i = 0; i < m; ++i) {
      double v = p.Dg[k].row(i).dot(VectorXd(s.state(k)));
      if (k < p.N && p.Eg[k].size() > 0) v += p.Eg[k].row(i).dot(VectorXd(s.input(k)));
      const double w = p.wg[k](i);
      const bool soft = w > 0.0;
      dual = std::min({dual, ll(i), lu(i)});
      if (soft) dual = std::min({dual, w - ll(i), w - lu(i)});
      for (int side = 0; side < 2; ++side) {
        const double bound = side == 0 ? p.lg[k](i) : p.ug[k](i);
        const double l = side == 0 ? ll(i) : lu(i);
        if (!std::isfinite(bound)) {
          EXPECT_EQ(l, 0.0);
          continue;
        }
        const double slack = side == 0 ? v - bound : bound - v;
        if (!soft) prim = std::max(prim, -slack);
        comp = std::max(comp, slack >= 0.0 ? l * slack : (w - l) * -slack);
      }
    }
  }
  return {.stationarity = stat, .primal = prim, .dual = dual, .complementarity = comp};
}

// KKT conditions at the returned point: stationarity (with costates and box
// multipliers) and complementarity to tol, primal feasibility to 1e-9, dual
// feasibility to 1e-12.
template <class Solver>
void expect_kkt(const Mpc& p, const Solver& s, double tol) {
  EXPECT_LE((VectorXd(s.state(0)) - p.x0).lpNorm<Eigen::Infinity>(), 1e-14);
  const KktResiduals r = kkt_residuals(p, s);
  EXPECT_LE(r.stationarity, tol) << "stationarity";
  EXPECT_LE(r.primal, 1e-9) << "primal feasibility";
  EXPECT_GE(r.dual, -1e-12) << "dual feasibility";
  EXPECT_LE(r.complementarity, tol) << "complementarity";
}

// ---- random problems shared by the solver tests --------------------------------
using quadgnc::opt::MpcQpDims;
using quadgnc::opt::MpcQpSolver;
using quadgnc::opt::MpcQpSolverX;
using quadgnc::opt::SolveStatus;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

// Sizes of a random problem.
struct Size {
  int N, nx, nu, nt;
};

// Simulates the inputs u from x0, widens the hard state boxes to contain the
// trajectory and puts the terminal target at its end point: p is feasible.
inline void make_feasible(Mpc& p, const std::vector<VectorXd>& u) {
  VectorXd x = p.x0;
  p.uf = u;
  p.xf.assign(1, x);
  for (int k = 0; k < p.N; ++k) {
    x = p.A[k] * x + p.B[k] * u[k] + p.c[k];
    p.xf.push_back(x);
    for (int i = 0; i < p.nx; ++i) {
      if (p.w[k + 1](i) > 0.0) continue;  // soft rows may stay violated
      p.xlb[k + 1](i) = std::min(p.xlb[k + 1](i), x(i) - 0.05);
      p.xub[k + 1](i) = std::max(p.xub[k + 1](i), x(i) + 0.05);
    }
  }
  p.d = p.C * x;
}

inline Mpc random_mpc(int N, int nx, int nu, int nt, unsigned seed, bool bounds,
                      bool soft = false) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  auto rnd = [&](int r, int c) {
    MatrixXd m(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) m(i, j) = nd(gen);
    return m;
  };
  Mpc p;
  p.N = N;
  p.nx = nx;
  p.nu = nu;
  p.nt = nt;
  for (int k = 0; k <= N; ++k) {
    MatrixXd A = MatrixXd::Identity(nx, nx) + 0.2 * rnd(nx, nx);
    p.A.push_back(A);
    p.B.push_back(rnd(nx, nu));
    p.c.push_back(0.1 * rnd(nx, 1));
    // PSD joint Hessian [Q S'; S R] of rank < nx + nu (singular) on even k.
    const int rank = (k % 2 == 0) ? std::max(1, (nx + nu) / 2) : nx + nu;
    MatrixXd L = rnd(nx + nu, rank);
    MatrixXd H = L * L.transpose() / rank;
    if (k % 2 == 1) H += 0.1 * MatrixXd::Identity(nx + nu, nx + nu);
    p.Q.push_back(H.topLeftCorner(nx, nx));
    p.R.push_back(H.bottomRightCorner(nu, nu) + 0.01 * MatrixXd::Identity(nu, nu));
    p.S.push_back(H.bottomLeftCorner(nu, nx));
    p.q.push_back(rnd(nx, 1));
    p.r.push_back(rnd(nu, 1));
    VectorXd xl = VectorXd::Constant(nx, -kInf), xu = VectorXd::Constant(nx, kInf);
    VectorXd ul = VectorXd::Constant(nu, -kInf), uu = VectorXd::Constant(nu, kInf);
    if (bounds) {
      for (int i = 0; i < nx; ++i) {
        if (ud(gen) < 0.6) xl(i) = -0.5 - ud(gen);
        if (ud(gen) < 0.6) xu(i) = 0.5 + ud(gen);
      }
      for (int i = 0; i < nu; ++i) {
        if (ud(gen) < 0.8) ul(i) = -0.3 - ud(gen);
        if (ud(gen) < 0.8) uu(i) = 0.3 + ud(gen);
      }
    }
    p.xlb.push_back(xl);
    p.xub.push_back(xu);
    p.ulb.push_back(ul);
    p.uub.push_back(uu);
    VectorXd w = VectorXd::Zero(nx);
    if (soft)
      for (int i = 0; i < nx; ++i) w(i) = (ud(gen) < 0.5) ? 0.5 + ud(gen) : 0.0;
    p.w.push_back(w);
  }
  p.C = rnd(nt, nx);
  p.x0 = 0.2 * rnd(nx, 1);
  // Feasible by construction: an input sequence inside the input box.
  std::vector<VectorXd> u(N, VectorXd(nu));
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < nu; ++i) {
      const double lo = std::isfinite(p.ulb[k](i)) ? p.ulb[k](i) : -1.0;
      const double hi = std::isfinite(p.uub[k](i)) ? p.uub[k](i) : 1.0;
      u[k](i) = lo + (hi - lo) * ud(gen);
    }
  }
  make_feasible(p, u);
  return p;
}

// Adds `rows` random general rows per stage (k = 0..N, none on stage 0 when
// x0_rows is false) around the feasible trajectory of make_feasible(): each
// side finite with probability 0.7 at 0.02-0.5 from the row's value there
// (so p stays feasible and several rows bind), soft with probability
// soft_share (weight 0.5-1.5). E is empty on a random third of the stages.
inline void add_general_rows(Mpc& p, int rows, unsigned seed, double soft_share = 0.0) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  p.Dg.assign(p.N + 1, MatrixXd());
  p.Eg.assign(p.N + 1, MatrixXd());
  p.lg.assign(p.N + 1, VectorXd());
  p.ug.assign(p.N + 1, VectorXd());
  p.wg.assign(p.N + 1, VectorXd());
  for (int k = 0; k <= p.N; ++k) {
    const int m = (k % 3 == 2) ? rows / 2 : rows;  // the count varies per stage
    MatrixXd D(m, p.nx), E(m, p.nu);
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < p.nx; ++j) D(i, j) = nd(gen);
      for (int j = 0; j < p.nu; ++j) E(i, j) = nd(gen);
    }
    const bool with_e = k < p.N && ud(gen) < 0.67;
    if (!with_e) E.resize(0, 0);
    VectorXd v = D * p.xf[k];
    if (with_e) v += E * p.uf[k];
    VectorXd lo = VectorXd::Constant(m, -kInf), hi = VectorXd::Constant(m, kInf),
             w = VectorXd::Zero(m);
    for (int i = 0; i < m; ++i) {
      if (ud(gen) < 0.7) lo(i) = v(i) - 0.02 - 0.48 * ud(gen);
      if (ud(gen) < 0.7) hi(i) = v(i) + 0.02 + 0.48 * ud(gen);
      if (ud(gen) < soft_share) w(i) = 0.5 + ud(gen);
    }
    p.Dg[k] = D;
    p.Eg[k] = E;
    p.lg[k] = lo;
    p.ug[k] = hi;
    p.wg[k] = w;
  }
}

// The problem of random_mpc(bounds = false) with finite bounds around its own
// equality-constrained optimum z_u (computed by the interior-point iteration,
// check off): margin > 0 leaves every bound idle (hard and soft rows), margin
// < 0 on one state row cuts z_u off.
inline Mpc boxed_around_unconstrained(int N, int nx, int nu, int nt, unsigned seed, double margin) {
  Mpc p = random_mpc(N, nx, nu, nt, seed, false);
  for (auto& Q : p.Q) Q += 0.1 * MatrixXd::Identity(nx, nx);
  MpcQpSolverX ref;
  MpcQpConfig opt;
  opt.unconstrained_check = false;
  load(p, ref, opt);
  EXPECT_EQ(ref.solve().status, SolveStatus::kSolved);
  for (int k = 0; k <= N; ++k) {
    const VectorXd x = ref.state(k);
    p.xlb[k] = x.array() - 0.05;
    p.xub[k] = x.array() + 0.05;
    if (k >= 1) p.w[k](0) = 2.0;  // one soft row per stage
    if (k < N) {
      const VectorXd u = ref.input(k);
      p.ulb[k] = u.array() - 0.05;
      p.uub[k] = u.array() + 0.05;
    }
  }
  if (margin < 0.0) p.xub[N / 2](nx - 1) = VectorXd(ref.state(N / 2))(nx - 1) + margin;
  return p;
}

inline Mpc p_with_x0(Mpc p, const VectorXd& x0) {
  p.x0 = x0;
  return p;
}

// Solves p (no presolve) with the given active-set limit.
inline const quadgnc::opt::MpcQpSummary& solve_with_limit(const Mpc& p, MpcQpSolverX& s,
                                                          int limit) {
  MpcQpConfig opt;
  opt.presolve_check = false;
  opt.active_set_limit = limit;
  load(p, s, opt);
  return s.solve();
}

}  // namespace quadgnc::test_support
