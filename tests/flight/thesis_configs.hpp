#pragma once
// Flight configurations shared by the flight tests (built in code, so the
// tests do not depend on the scenario parser).
#include <algorithm>
#include <string>

#include "quadgnc/flight/flight.hpp"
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

/// Polynomial guidance holding `position_m` for the whole flight (the target
/// is the start and the departure never comes).
inline FlightConfig hold_hover(const std::string& name, const Eigen::Vector3d& position_m,
                               double duration_s) {
  FlightConfig c;
  c.name = name;
  c.simulation.duration_s = duration_s;
  c.initial.position_m = position_m;
  c.target.given = true;
  c.target.position_m = position_m;
  c.target.departure_time_s = 100.0;  // never departs: holds the target
  c.guidance.method = GuidanceMethod::kPolynomial;
  return c;
}

/// Largest |p - target| over the samples with t >= t0 (steady state).
inline double worst_error_after(const FlightResult& r, double t0) {
  double worst = 0.0;
  for (const auto& s : r.samples) {
    if (s.t_s >= t0) worst = std::max(worst, (s.p_local - r.target_m).norm());
  }
  return worst;
}

}  // namespace quadgnc::flight::testing
