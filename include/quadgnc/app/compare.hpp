#pragma once
// `quadgnc compare`: the same move flown by the three guidance laws (thesis
// 7.3 and table 8.1, measured instead of argued).
//
// From one scenario with a [target], three flights are derived:
//   polynomial  free final time in [t_min, t_max], or fixed to the
//               scenario's arrival time if it has one;
//   tbvp        the thesis TBVP preset (or the scenario's own settings when
//               it is a TBVP scenario), same departure and arrival; with no
//               arrival time (free final time), it arrives when the
//               polynomial's optimal t_f ends, rounded up to a sample;
//   tracking    weighted tracking (thesis eq. 7.3: rho = 100, gamma =
//               gamma_a = 1, pairs (x,z), (y,z)) of a step to the target at
//               the departure time, or the scenario's own settings when it
//               is a tracking scenario.
// Everything else (vehicle, bounds, disturbances, duration) is shared.
//
// write_compare_report() overlays the flights in one self-contained HTML page
// (thesis fig. 7.23 style): a metric-by-method table, the 3D trajectories and
// the target (with the obstacles and the geofence), the top (x-y) view of
// every path, the clearance over time (scenes with obstacles), position /
// velocity / acceleration per axis with the shared guidance bounds, roll /
// pitch / tilt with the tilt limit, total thrust, the most loaded rotor and
// the solve time per step. Each flight's series are the flight report's own
// (report_data), so both pages plot identical numbers. Its check line, read
// back by the browser test:
//   <pre id="check">methods=3 points=141;141;141 final=x,y,z;x,y,z;x,y,z errors=0 plots=9
//   obstacles=0</pre>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "quadgnc/app/report.hpp"
#include "quadgnc/flight/flight.hpp"

namespace quadgnc::app {

/// The three configs, in the order polynomial, tbvp, tracking. Throws
/// InputError("target.position_m") if the scenario has no target.
[[nodiscard]] std::vector<flight::FlightConfig> compare_configs(const flight::FlightConfig& base);

struct CompareRow {
  std::string method;
  flight::FlightSummary summary;
};

/// The comparison table as text (one row per method).
[[nodiscard]] std::string compare_table(const std::vector<CompareRow>& rows);
/// {"scenario": ..., "methods": [{method, time_to_target_s, max_tilt_deg, ...}]}.
[[nodiscard]] nlohmann::json compare_json(const std::string& scenario,
                                          const std::vector<CompareRow>& rows);

/// Writes the overlay report of `results[i]` flown from `configs[i]`.
/// Throws InputError as write_report does ("report", "--out"), and
/// InputError("compare") unless there is one result per config (>= 1).
void write_compare_report(const std::string& path, const std::string& scenario,
                          const std::vector<flight::FlightConfig>& configs,
                          const std::vector<flight::FlightResult>& results,
                          const std::string& plotly_js_path = default_plotly_js_path());

}  // namespace quadgnc::app
