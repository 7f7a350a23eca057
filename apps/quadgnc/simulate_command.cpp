#include "commands.hpp"

namespace quadgnc::cli {
void add_simulate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("simulate", "Open-loop replay of a body-frame wrench schedule");
  cmd->callback([] { throw CLI::RuntimeError("simulate: under construction", 1); });
}
}  // namespace quadgnc::cli
