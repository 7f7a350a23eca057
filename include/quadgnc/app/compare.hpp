#pragma once
// `quadgnc compare`: the same move flown by the three guidance laws (thesis
// 7.3 and table 8.1, measured instead of argued).
//
// From one scenario with a [target], three flights are derived:
//   polynomial  free final time in [t_min, t_max], or fixed to the
//               scenario's arrival time if it has one;
//   tbvp        the thesis TBVP preset (or the scenario's own settings when
//               it is a TBVP scenario), same departure and arrival;
//   tracking    weighted tracking (thesis eq. 7.3: rho = 100, gamma =
//               gamma_a = 1, pairs (x,z), (y,z)) of a step to the target at
//               the departure time, or the scenario's own settings when it
//               is a tracking scenario.
// Everything else (vehicle, bounds, disturbances, duration) is shared.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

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

}  // namespace quadgnc::app
