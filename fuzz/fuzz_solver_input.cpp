// Fuzz target: the MPC QP solver's input checking (opt::MpcQpSolver). Sizes,
// options and problem data come from the bytes, NaN, infinities, min > max
// and out-of-range sizes included. The solver must either reject the input
// with quadgnc::InputError or return a status; a solve is bounded by
// max_iterations (<= 40 here), so a hang is a bug too.
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>

#include "quadgnc/error.hpp"
#include "quadgnc/opt/mpc_qp.hpp"

namespace {

/// A double that is often special: NaN, +-inf, 0, huge, or a plain value.
double any_double(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange<int>(0, 9)) {
    case 0:
      return std::numeric_limits<double>::quiet_NaN();
    case 1:
      return std::numeric_limits<double>::infinity();
    case 2:
      return -std::numeric_limits<double>::infinity();
    case 3:
      return 0.0;
    case 4:
      return in.ConsumeFloatingPoint<double>();
    default:
      return in.ConsumeFloatingPointInRange<double>(-10.0, 10.0);
  }
}

template <class M>
void fill(FuzzedDataProvider& in, M& m) {
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = any_double(in);
}

using Solver = quadgnc::opt::MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic>;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  quadgnc::opt::MpcQpDims dims;
  dims.horizon = in.ConsumeIntegralInRange<int>(-2, 12);
  dims.nx = in.ConsumeIntegralInRange<int>(-1, 4);
  dims.nu = in.ConsumeIntegralInRange<int>(-1, 3);
  dims.n_terminal = in.ConsumeIntegralInRange<int>(-1, 5);
  quadgnc::opt::MpcQpConfig opt;
  opt.max_iterations = in.ConsumeIntegralInRange<int>(-5, 40);
  if (in.ConsumeBool()) opt.time_limit_us = any_double(in);
  if (in.ConsumeBool()) opt.tol_primal = any_double(in);
  if (in.ConsumeBool()) opt.tol_dual = any_double(in);
  if (in.ConsumeBool()) opt.tol_gap = any_double(in);
  if (in.ConsumeBool()) opt.fraction_to_boundary = any_double(in);
  if (in.ConsumeBool()) opt.regularization = any_double(in);
  if (in.ConsumeBool()) opt.initial_slack = any_double(in);
  if (in.ConsumeBool()) opt.divergence_threshold = any_double(in);
  opt.presolve_check = in.ConsumeBool();

  Solver s;
  try {
    s.setup(dims, opt);
  } catch (const quadgnc::InputError&) {
    return 0;
  }
  const int nx = dims.nx, nu = dims.nu, nt = dims.n_terminal;
  // Problem data: each call may be rejected; later calls still run.
  while (in.remaining_bytes() > 0) {
    try {
      const int k = in.ConsumeIntegralInRange<int>(-1, dims.horizon + 1);
      switch (in.ConsumeIntegralInRange<int>(0, 8)) {
        case 0: {
          Eigen::MatrixXd A(nx, nx), B(nx, nu);
          Eigen::VectorXd c(nx);
          fill(in, A), fill(in, B), fill(in, c);
          s.set_dynamics(k, A, B, c);
          break;
        }
        case 1: {
          Eigen::MatrixXd Q(nx, nx), R(nu, nu), S(nu, nx);
          Eigen::VectorXd q(nx), r(nu);
          fill(in, Q), fill(in, R), fill(in, S), fill(in, q), fill(in, r);
          s.set_cost(k, Q, R, S, q, r);
          break;
        }
        case 2: {
          Eigen::VectorXd lb(nx), ub(nx);
          fill(in, lb), fill(in, ub);
          s.set_state_bounds(k, lb, ub);
          break;
        }
        case 3: {
          Eigen::VectorXd lb(nu), ub(nu);
          fill(in, lb), fill(in, ub);
          s.set_input_bounds(k, lb, ub);
          break;
        }
        case 4: {
          Eigen::VectorXd w(nx);
          fill(in, w);
          s.set_soft_state_weights(k, w);
          break;
        }
        case 5: {
          Eigen::MatrixXd C(nt, nx);
          Eigen::VectorXd d(nt);
          fill(in, C), fill(in, d);
          s.set_terminal_constraint(C, d);
          break;
        }
        case 6: {
          Eigen::VectorXd x0(nx);
          fill(in, x0);
          s.set_initial_state(x0);
          break;
        }
        case 7:
          s.set_horizon(k);
          break;
        default: {
          const auto& summary = s.solve(in.ConsumeIntegralInRange<int>(-1, 2));
          if (summary.iterations > opt.max_iterations) std::abort();
          if (summary.IsSolutionUsable() && !std::isfinite(summary.objective)) std::abort();
          break;
        }
      }
    } catch (const quadgnc::InputError&) {
    }
  }
  try {
    (void)s.solve();
  } catch (const quadgnc::InputError&) {
  }
  return 0;
}
