#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "quadgnc/app/plan_json.hpp"
#include "quadgnc/app/scenario.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/flight/flight.hpp"
#include "quadgnc/guidance/polynomial_guidance.hpp"

namespace quadgnc::cli {

nlohmann::json plan_json(const flight::FlightConfig& config);

nlohmann::json plan_json(const flight::FlightConfig& config) { return app::plan_json(config); }

void add_plan_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("plan", "Print the guidance's first plan without flying");
  auto scenario = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  cmd->add_option("scenario", *scenario, "Scenario file (TOML)")->required();
  cmd->add_flag("--json", *as_json, "Print the plan as JSON");
  cmd->callback([scenario, as_json] {
    const flight::FlightConfig config = app::load_scenario(*scenario);
    const nlohmann::json j = plan_json(config);
    std::cout << j.dump(*as_json ? 2 : 2) << "\n";
  });
}

}  // namespace quadgnc::cli
