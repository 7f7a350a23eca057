#pragma once
// Flight configurations shared by the flight tests (built in code, so the
// tests do not depend on the scenario parser).
#include "quadgnc/flight/flight_config.hpp"

namespace quadgnc::flight::testing {

/// scenarios/thesis-tbvp.toml: hover to 3 s, arrive at (10, 10, 10) at 12 s.
inline FlightConfig thesis_tbvp() {
  FlightConfig c;
  c.name = "thesis-tbvp";
  c.simulation.duration_s = 15.0;
  c.target.given = true;
  c.target.position_m = Eigen::Vector3d(10.0, 10.0, 10.0);
  c.target.departure_time_s = 3.0;
  c.target.arrival_time_s = 12.0;
  c.guidance.method = GuidanceMethod::kTbvp;
  c.guidance.mpc.preset = "thesis-tbvp";
  return c;
}

}  // namespace quadgnc::flight::testing
