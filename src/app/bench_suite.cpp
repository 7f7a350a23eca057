#include "quadgnc/app/bench_suite.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "quadgnc/error.hpp"
#include "quadgnc/guidance/mpc_formulation.hpp"
#include "quadgnc/guidance/standard_problems.hpp"

namespace quadgnc::app {

using guidance::MpcFormulation;
using guidance::MpcGuidanceSolver;
using guidance::StandardProblem;

namespace {
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto idx = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())) - 1);
  return v[std::min(idx, v.size() - 1)];
}

// The machine's timing floor: a dependent chain of multiply-adds that touches
// no memory, allocates nothing and takes no branch that depends on data, so
// every run executes the same instructions; any spread of its times is the
// machine's (interrupts, the hypervisor, frequency), not the code's. The
// count comes through a volatile read and the result leaves through a
// volatile write, so the compiler can neither hoist the loop out of the
// timing nor move it past the clock reads.
volatile long floor_count = 0;
volatile double floor_sink = 0.0;

double timed_floor() {
  const long n = floor_count;
  double a = 1.0, b = 1.0000001;
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < n; ++i) {
    a = a * b + 1e-9;
    b = b * 0.9999999 + 1e-7;
  }
  floor_sink = a + b;
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

// Chain length whose run takes about target_us (median of 21 timed runs).
long floor_count_for(double target_us) {
  constexpr long kProbe = 20000;
  floor_count = kProbe;
  std::vector<double> t(21);
  for (double& v : t) v = timed_floor();
  const double per_link_us = std::max(quantile(t, 0.5), 1e-3) / kProbe;
  return std::max(1L, std::lround(target_us / per_link_us));
}

double timed_solve(MpcGuidanceSolver& s, const MpcFormulation& f, bool warm) {
  const auto t0 = std::chrono::steady_clock::now();
  s.solve(f, warm);
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

// Receding-horizon run; returns solve times, counts failures and iterations.
std::vector<double> run(const StandardProblem& sp, const opt::MpcQpConfig& o, bool warm,
                        int& solves, int& failures, double& mean_it) {
  MpcFormulation f = sp.initial();
  MpcGuidanceSolver s;
  s.setup(f, o);
  std::vector<double> times;
  times.reserve(sp.run_length());
  solves = failures = 0;
  double it = 0.0;
  for (int i = 0; i < sp.run_length(); ++i) {
    times.push_back(timed_solve(s, f, warm && i > 0));
    ++solves;
    it += s.summary().iterations;
    if (s.summary().status != opt::SolveStatus::kSolved) ++failures;
    if (!sp.advance(f, s.acceleration(0))) break;
  }
  mean_it = it / std::max(1, solves);
  return times;
}
}  // namespace

std::vector<BenchResult> run_bench_suite(const BenchConfig& options) {
  if (options.cold_repeats < 1) throw InputError("bench.cold_repeats", "must be >= 1");
  options.solver.validate();
  const std::vector<std::string> names =
      options.problems.empty() ? StandardProblem::Names() : options.problems;
  std::vector<BenchResult> out;
  for (const auto& name : names) {
    const StandardProblem sp(name);
    const MpcFormulation& f = sp.initial();
    BenchResult r;
    r.name = name;
    r.horizon = f.horizon;
    MpcGuidanceSolver s;
    s.setup(f, options.solver);
    // The first solve after setup finds instructions and data in memory,
    // not in the caches, and can take several times as long as the next
    // ones: it is reported apart (first_us), and median and p99 are over the
    // cold_repeats solves after it, as a receding-horizon loop sees them.
    r.first_us = timed_solve(s, f, false);
    r.status = s.summary().status;
    r.objective = s.objective();
    r.iterations = s.summary().iterations;
    r.active_set_rows = s.summary().active_set_rows;
    r.polished = s.summary().polished;
    r.variables = s.num_variables();
    r.constraints = s.num_constraints();
    // The floor is sized to the median of a short pre-run and timed in turn
    // with the cold solves, so that both see the same spells of the machine.
    constexpr int kPreRun = 11;
    std::vector<double> cold, floor;
    cold.reserve(std::max(options.cold_repeats, kPreRun));
    for (int i = 0; i < kPreRun; ++i) cold.push_back(timed_solve(s, f, false));
    floor_count = floor_count_for(quantile(cold, 0.5));
    cold.clear();
    floor.reserve(options.cold_repeats);
    for (int i = 0; i < options.cold_repeats; ++i) {
      cold.push_back(timed_solve(s, f, false));
      floor.push_back(timed_floor());
    }
    r.reused_factorization = s.summary().reused_factorization;
    r.median_us = quantile(cold, 0.5);
    r.p99_us = quantile(cold, 0.99);
    r.floor_median_us = quantile(floor, 0.5);
    r.floor_p99_us = quantile(floor, 0.99);
    int solves = 0, failures = 0;
    r.cold_median_us =
        quantile(run(sp, options.solver, false, solves, failures, r.cold_mean_iterations), 0.5);
    r.warm_median_us = quantile(
        run(sp, options.solver, true, r.run_solves, r.run_failures, r.warm_mean_iterations), 0.5);
    r.run_failures = std::max(r.run_failures, failures);
    out.push_back(r);
  }
  return out;
}

}  // namespace quadgnc::app
