// `quadgnc bench [--json] [--problem NAME]... [--repeats N]`: timing suite of
// the MPC solver over the standard problems (app/bench_suite.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "quadgnc/app/bench_suite.hpp"

namespace quadgnc::cli {

void add_bench_command(CLI::App& app) {
  struct Args {
    bool json = false;
    int repeats = 200;
    std::vector<std::string> problems;
  };
  auto args = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("bench", "Time the MPC solver on the standard guidance problems");
  cmd->add_flag("--json", args->json, "Print {\"problems\": [...]} as JSON");
  cmd->add_option("--repeats", args->repeats, "Cold solves per problem")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--problem", args->problems, "Run only these problems (repeatable)");
  cmd->callback([args] {
    app::BenchConfig options;
    options.cold_repeats = args->repeats;
    options.problems = args->problems;
    const auto results = app::run_bench_suite(options);
    if (args->json) {
      nlohmann::json problems = nlohmann::json::array();
      for (const auto& r : results) {
        problems.push_back({{"name", r.name},
                            {"horizon", r.horizon},
                            {"variables", r.variables},
                            {"constraints", r.constraints},
                            {"status", opt::ToString(r.status)},
                            {"objective", r.objective},
                            {"iterations", r.iterations},
                            {"median_us", r.median_us},
                            {"p99_us", r.p99_us},
                            {"floor_median_us", r.floor_median_us},
                            {"floor_p99_us", r.floor_p99_us},
                            {"cold_median_us", r.cold_median_us},
                            {"warm_median_us", r.warm_median_us},
                            {"active_set_rows", r.active_set_rows},
                            {"polished", r.polished},
                            {"reused_factorization", r.reused_factorization},
                            {"first_us", r.first_us},
                            {"warm_mean_iterations", r.warm_mean_iterations}});
      }
      std::cout << nlohmann::json{{"problems", problems}}.dump(2) << "\n";
      return;
    }
    std::cout << fmt::format(
        "{:<26} {:>4} {:>5} {:>5} {:>10} {:>13} {:>4} {:>4} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
        "problem", "N", "vars", "cons", "status", "objective", "it", "as", "median_us", "p99_us",
        "floor_p99", "cold_us", "warm_us", "first_us");
    for (const auto& r : results) {
      std::cout << fmt::format(
          "{:<26} {:>4} {:>5} {:>5} {:>10} {:>13.6e} {:>4} {:>4} {:>9.1f} {:>9.1f} {:>8.2f}x "
          "{:>9.1f} {:>9.1f} {:>9.1f}\n",
          r.name, r.horizon, r.variables, r.constraints, opt::ToString(r.status), r.objective,
          r.iterations, r.active_set_rows, r.median_us, r.p99_us,
          r.floor_p99_us / std::max(r.floor_median_us, 1e-9), r.cold_median_us, r.warm_median_us,
          r.first_us);
    }
  });
}

}  // namespace quadgnc::cli
