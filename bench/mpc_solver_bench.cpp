// Google Benchmark of the MPC solver on the standard guidance problems
// (docs/guidance-formulation.md): cold solves of the initial problem, and the
// receding-horizon run with warm start (one solve + advance per iteration).
#include <benchmark/benchmark.h>

#include <string>

#include "quadgnc/guidance/mpc_formulation.hpp"
#include "quadgnc/guidance/standard_problems.hpp"

namespace {
using quadgnc::guidance::MpcFormulation;
using quadgnc::guidance::MpcGuidanceSolver;
using quadgnc::guidance::StandardProblem;

void BM_Cold(benchmark::State& state, const std::string& name) {
  const StandardProblem sp(name);
  const MpcFormulation f = sp.initial();
  MpcGuidanceSolver s;
  s.setup(f);
  int iterations = 0;
  for (auto _ : state) {
    iterations = s.solve(f, false).iterations;
    benchmark::DoNotOptimize(s.objective());
  }
  state.counters["ipm_iterations"] = iterations;
  state.counters["J"] = s.objective();
}

void BM_RecedingWarm(benchmark::State& state, const std::string& name, bool warm) {
  const StandardProblem sp(name);
  MpcFormulation f = sp.initial();
  MpcGuidanceSolver s;
  s.setup(f);
  int step = 0;
  double iterations = 0.0, solves = 0.0;
  for (auto _ : state) {
    s.solve(f, warm && step > 0);
    iterations += s.summary().iterations;
    solves += 1.0;
    ++step;
    if (!sp.advance(f, s.acceleration(0)) || step >= sp.run_length()) {
      state.PauseTiming();
      f = sp.initial();
      step = 0;
      state.ResumeTiming();
    }
  }
  state.counters["ipm_iterations"] = iterations / solves;
}

const bool registered = [] {
  for (const auto& name : StandardProblem::Names()) {
    benchmark::RegisterBenchmark((name + "/cold").c_str(), BM_Cold, name)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark((name + "/run-cold").c_str(), BM_RecedingWarm, name, false)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark((name + "/run-warm").c_str(), BM_RecedingWarm, name, true)
        ->Unit(benchmark::kMicrosecond);
  }
  return true;
}();
}  // namespace
