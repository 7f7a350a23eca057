#pragma once
// One function per subcommand of the quadgnc program. Each adds its
// subcommand (options and callback) to the application; the callback returns
// through CLI::RuntimeError with a nonzero code on failure so that main()
// prints one clear line and exits nonzero.
#include <CLI/CLI.hpp>

namespace quadgnc::cli {

void add_simulate_command(CLI::App& app);

}  // namespace quadgnc::cli
