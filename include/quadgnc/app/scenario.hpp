#pragma once
// Scenario files (TOML) -> a validated flight::FlightConfig.
//
// Every key is documented in docs/scenario-reference.md. Unknown keys
// are errors naming the key; every value is checked for type, finiteness and
// range, and errors name the dotted field ("guidance.bounds.z_min_m") and the
// reason. Vectors are [x, y, z] in the local frame (x north, y west, z up).
#include <string>
#include <string_view>

#include "quadgnc/app/montecarlo.hpp"
#include "quadgnc/flight/flight_config.hpp"

namespace quadgnc::app {

/// Reads and validates a scenario file. Relative paths inside the scenario
/// (reference.file) are resolved against the scenario's folder.
[[nodiscard]] flight::FlightConfig load_scenario(const std::string& path);

/// Same, from TOML text (`source_name` appears in error messages, `base_dir`
/// resolves relative paths).
[[nodiscard]] flight::FlightConfig parse_scenario(std::string_view toml_text,
                                                  const std::string& source_name,
                                                  const std::string& base_dir = ".");

/// The [montecarlo] table of a scenario (defaults when absent; strict keys,
/// errors name "montecarlo.<key>"). Keys and meaning: app/montecarlo.hpp.
[[nodiscard]] MonteCarloConfig load_montecarlo_config(const std::string& path);
[[nodiscard]] MonteCarloConfig parse_montecarlo_config(std::string_view toml_text,
                                                       const std::string& source_name);

}  // namespace quadgnc::app
