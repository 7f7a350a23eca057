#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "quadgnc/app/plan_json.hpp"
#include "quadgnc/app/scenario.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/flight/flight.hpp"
#include "quadgnc/guidance/polynomial_guidance.hpp"

namespace quadgnc::cli {

nlohmann::json plan_json(const flight::FlightConfig& config);

nlohmann::json plan_json(const flight::FlightConfig& config) { return app::plan_json(config); }

namespace {

std::string vec3(const nlohmann::json& v) {
  if (v.is_null()) return "none";
  return fmt::format("[{:.6g}, {:.6g}, {:.6g}]", v[0].get<double>(), v[1].get<double>(),
                     v[2].get<double>());
}

// The plan in a few lines; `--json` has every field (quadgnc/app/plan_json.hpp).
void print_plan_summary(const nlohmann::json& j) {
  const std::string method = j["method"];
  std::cout << "method: " << method << "\n";
  if (method == "polynomial") {
    for (const char* axis : {"x", "y", "z"}) {
      std::cout << fmt::format("  {}: t_f {:.4g} s, J_E {:.6g}\n", axis,
                               j["axes"][axis]["t_f"].get<double>(),
                               j["axes"][axis]["J_E"].get<double>());
    }
    std::cout << fmt::format("peak tilt {:.3g} deg, peak thrust {:.4g} N, within bounds: {}\n",
                             j["peak_tilt_deg"].get<double>(), j["peak_thrust_n"].get<double>(),
                             j["within_bounds"].get<bool>() ? "yes" : "no");
    return;
  }
  std::cout << fmt::format("solver: {} in {} iterations, {:.0f} us (horizon {})\n",
                           j["status"].get<std::string>(), j["iterations"].get<int>(),
                           j["solve_time_us"].get<double>(), j["horizon"].get<int>());
  std::cout << "guidance: " << j["guidance_status"].get<std::string>();
  if (!j["fallback_reason"].get<std::string>().empty()) {
    std::cout << " (" << j["fallback_reason"].get<std::string>() << " -> "
              << j["fallback_action"].get<std::string>() << ")";
  }
  std::cout << "\n";
  if (!j["objective"].is_null())
    std::cout << fmt::format("objective J: {:.9g}\n", j["objective"].get<double>());
  std::cout << "plan first move a_0 (m/s^2): " << vec3(j["plan_a0"]) << "\n";
  std::cout << "command flown (m/s^2):       " << vec3(j["a_cmd"]) << "\n";
  std::cout << fmt::format("max tilt {:.3g} deg; {} variables, {} constraints\n",
                           j["max_tilt_deg"].get<double>(), j["variables"].get<int>(),
                           j["constraints"].get<int>());
}

}  // namespace

void add_plan_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("plan", "Print the guidance's first plan without flying");
  auto scenario = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  cmd->add_option("scenario", *scenario, "Scenario file (TOML)")->required();
  cmd->add_flag("--json", *as_json, "Print the whole plan as JSON (default: a summary)");
  cmd->callback([scenario, as_json] {
    const flight::FlightConfig config = app::load_scenario(*scenario);
    const nlohmann::json j = plan_json(config);
    if (*as_json) {
      std::cout << j.dump(2) << "\n";
    } else {
      print_plan_summary(j);
    }
  });
}

}  // namespace quadgnc::cli
