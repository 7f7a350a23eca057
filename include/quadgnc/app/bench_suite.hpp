#pragma once
// Timing suite of the MPC solver over the standard problems
// (guidance/standard_problems.hpp); the data behind `quadgnc bench [--json]`.
//
// Per problem:
//   objective, status, iterations, of the first (cold) solve; objective is J
//   active_set_rows                exactly as in docs/guidance-formulation.md
//   median_us, p99_us              over `cold_repeats` cold solves of the
//                                  initial problem (load + solve, one core)
//   first_us                       the first of those solves, with cold
//                                  caches and the equality-constrained
//                                  factorisation still to form: not in
//                                  median_us and p99_us (cold there: no warm
//                                  start, that factorisation reused, as in a
//                                  time-invariant receding-horizon loop)
//   floor_median_us, floor_p99_us  a fixed chain of arithmetic (no memory, no
//                                  data-dependent branch) of about the solve's
//                                  median length, timed in turn with those
//                                  cold solves: the p99 / median that the
//                                  machine alone gives a deterministic
//                                  computation of that length (the solve's
//                                  instruction count is the same on every
//                                  repeat, so its spread beyond the floor's
//                                  is the code's: caches, branches)
//   cold_median_us                 median over the receding-horizon run, every
//                                  solve cold
//   warm_median_us                 median over the same run, every solve after
//                                  the first warm-started from the shifted
//                                  previous solution
// Times are std::chrono::steady_clock wall times of MpcGuidanceSolver::solve.
#include <string>
#include <vector>

#include "quadgnc/opt/mpc_qp.hpp"

namespace quadgnc::app {

struct BenchConfig {
  int cold_repeats = 200;             ///< cold solves of the initial problem (>= 1)
  std::vector<std::string> problems;  ///< empty = all standard problems
  opt::MpcQpConfig solver;            ///< solver options of every solve
};

struct BenchResult {
  std::string name;
  int horizon = 0;
  int variables = 0;
  int constraints = 0;
  opt::SolveStatus status = opt::SolveStatus::kNotRun;  ///< of the first solve
  double objective = 0.0;
  int iterations = 0;
  int active_set_rows = 0;  ///< rows the first solve's active-set phase fixed (0: none / not used)
  bool polished = false;    ///< the first solve ended in the crossover (MpcQpConfig::polish)
  /// The timed cold solves reused the equality-constrained factorisation of
  /// the first (opt::MpcQpSummary::reused_factorization): first_us paid it.
  bool reused_factorization = false;
  double first_us = 0.0;  ///< first solve after setup (cold caches), not in the statistics
  double median_us = 0.0;
  double p99_us = 0.0;
  double floor_median_us = 0.0;  ///< fixed work of about median_us, timed in turn with the solves
  double floor_p99_us = 0.0;
  double cold_median_us = 0.0;
  double warm_median_us = 0.0;
  int run_solves = 0;    ///< solves in the receding-horizon run
  int run_failures = 0;  ///< run solves whose status was not solved
  double warm_mean_iterations = 0.0;
  double cold_mean_iterations = 0.0;
};

/// Runs the suite (single thread). Throws InputError for an unknown problem.
[[nodiscard]] std::vector<BenchResult> run_bench_suite(const BenchConfig& options = {});

}  // namespace quadgnc::app
