#include <string>
#include <vector>

#include "html_page.hpp"
#include "quadgnc/app/compare.hpp"
#include "quadgnc/app/report.hpp"
#include "quadgnc/error.hpp"
#include "report_assets.hpp"

namespace quadgnc::app {

// Each run's data is exactly the flight report's (report_data), so the two
// pages plot the same numbers; report/compare.js only overlays them.
void write_compare_report(const std::string& path, const std::string& scenario,
                          const std::vector<flight::FlightConfig>& configs,
                          const std::vector<flight::FlightResult>& results,
                          const std::string& plotly_js_path) {
  if (configs.empty() || configs.size() != results.size()) {
    throw InputError("compare", "needs one flight result per config");
  }
  nlohmann::json data;
  data["name"] = scenario;
  data["runs"] = nlohmann::json::array();
  for (std::size_t i = 0; i < configs.size(); ++i) {
    nlohmann::json run = report_data(configs[i], results[i]);
    run["method"] = results[i].summary.method;
    data["runs"].push_back(std::move(run));
  }
  data["metrics"] = {"verdict",
                     "verdict_time_s",
                     "time_to_target_s",
                     "final_position_error_m",
                     "rms_tracking_error_m",
                     "max_tilt_deg",
                     "max_thrust_n",
                     "max_rotor_force_n",
                     "max_bound_violation",
                     "solve_time_us",
                     "infeasible_solves",
                     "fallbacks",
                     "status",
                     "path_length_m"};
  if (!configs.front().obstacles.empty()) {
    for (const char* k : {"min_clearance_m", "collisions", "collision_time_s",
                          "geofence_violation_m", "obstacle_rows_max"}) {
      data["metrics"].push_back(k);
    }
  }
  html::write_page(path,
                   {.title = "quadgnc compare: " + scenario,
                    .extra_style = "",
                    .body = assets::kCompareHtml,
                    .data = std::move(data),
                    .script = assets::kCompareJs},
                   plotly_js_path);
}

}  // namespace quadgnc::app
