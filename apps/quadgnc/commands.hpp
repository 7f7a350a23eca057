#pragma once
// One function per subcommand of the quadgnc program. Each adds its
// subcommand (options and callback) to the application. Errors propagate as
// exceptions; main() prints one clear line and exits nonzero.
#include <CLI/CLI.hpp>

namespace quadgnc::cli {

void add_simulate_command(CLI::App& app);
void add_run_command(CLI::App& app);
void add_plan_command(CLI::App& app);
void add_compare_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_montecarlo_command(CLI::App& app);

}  // namespace quadgnc::cli
