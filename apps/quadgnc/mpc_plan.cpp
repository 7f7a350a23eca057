#include "commands.hpp"
#include "quadgnc/error.hpp"

namespace quadgnc::cli {
nlohmann::json mpc_plan_json(const flight::FlightConfig& config) {
  throw InputError(
      "guidance.method",
      std::string("\"") + flight::to_string(config.guidance.method) + "\" is being wired");
}
}  // namespace quadgnc::cli
