// `quadgnc plan --json` for TBVP and tracking: the first solve, as the loop
// would make it at departure (TBVP) or at t = 0 (tracking). The JSON is built
// in the app layer (quadgnc/app/plan_json.hpp), shared with Python.
#include "commands.hpp"
#include "quadgnc/app/plan_json.hpp"

namespace quadgnc::cli {

nlohmann::json mpc_plan_json(const flight::FlightConfig& config) {
  return app::mpc_plan_json(config);
}

}  // namespace quadgnc::cli
