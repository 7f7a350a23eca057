// Fuzz target: scenario TOML -> FlightConfig (app::parse_scenario, the
// [montecarlo] table) and the guidance built from it. Any input must either
// parse or throw quadgnc::InputError; nothing else (crash, sanitizer report,
// other exception, hang) is acceptable.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "quadgnc/app/scenario.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/flight/flight.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const quadgnc::flight::FlightConfig config =
        quadgnc::app::parse_scenario(text, "fuzz.toml", "/nonexistent");
    (void)quadgnc::app::parse_montecarlo_config(text, "fuzz.toml");
    // Building the guidance runs the cross-field checks the parser leaves to
    // the flight layer (csv references cannot be read from /nonexistent).
    if (config.guidance.reference.type != "csv") (void)quadgnc::flight::make_guidance(config);
  } catch (const quadgnc::InputError&) {
  }
  return 0;
}
