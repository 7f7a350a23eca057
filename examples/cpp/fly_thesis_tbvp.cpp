// Flies the thesis TBVP (scenarios/thesis-tbvp.toml: MPC guidance from rest to
// (10, 10, 10) m) through the C++ library and prints where it arrived.
//
//   fly_thesis_tbvp [SCENARIO]     default: scenarios/thesis-tbvp.toml
#include <cstdio>
#include <exception>
#include <string>

#include "quadgnc/app/scenario.hpp"
#include "quadgnc/flight/flight.hpp"
#include "quadgnc/version.hpp"

int main(int argc, char** argv) {
  const std::string path = argc > 1 ? argv[1] : "scenarios/thesis-tbvp.toml";
  try {
    const quadgnc::flight::FlightConfig config = quadgnc::app::load_scenario(path);
    const quadgnc::flight::FlightResult result = quadgnc::flight::fly(config);
    const quadgnc::flight::FlightSummary& s = result.summary;
    std::printf("quadgnc %s\n", quadgnc::kVersion);
    std::printf("scenario %s: %d guidance samples, time to target %.2f s\n", s.scenario.c_str(),
                s.steps, s.time_to_target_s);
    std::printf("final position error %.6f m\n", s.final_position_error_m);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fly_thesis_tbvp: %s\n", e.what());
    return 1;
  }
  return 0;
}
