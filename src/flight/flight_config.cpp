#include "quadgnc/flight/flight_config.hpp"

#include <cmath>

#include "quadgnc/error.hpp"

namespace quadgnc::flight {

const char* to_string(GuidanceMethod m) noexcept {
  switch (m) {
    case GuidanceMethod::kPolynomial:
      return "polynomial";
    case GuidanceMethod::kTbvp:
      return "tbvp";
    case GuidanceMethod::kTracking:
      return "tracking";
  }
  return "unknown";
}

void FlightConfig::validate() const {
  vehicle.validate();
  const auto& s = simulation;
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s)) {
    throw InputError("simulation.duration_s", "must be positive and finite");
  }
  if (s.duration_s > 3600.0) throw InputError("simulation.duration_s", "must be at most 3600 s");
  if (!(s.physics_rate_hz >= 50.0 && s.physics_rate_hz <= 100000.0)) {
    throw InputError("simulation.physics_rate_hz", "must be in [50, 100000] Hz");
  }
  if (!(s.sample_time_s > 0.0) || s.sample_time_s > 10.0) {
    throw InputError("simulation.sample_time_s", "must be in (0, 10] s");
  }
  const double steps = s.sample_time_s * s.physics_rate_hz;
  if (std::abs(steps - std::round(steps)) > 1e-6 || std::round(steps) < 1.0) {
    throw InputError("simulation.sample_time_s",
                     "must be a whole number of physics steps (sample_time_s * physics_rate_hz = " +
                         std::to_string(steps) + ")");
  }
  if (!initial.position_m.allFinite()) throw InputError("initial.position_m", "must be finite");
  if (!initial.velocity_mps.allFinite()) throw InputError("initial.velocity_mps", "must be finite");
  if (initial.position_m.z() < 0.0) {
    throw InputError("initial.position_m", "z must not be below the ground (z >= 0)");
  }
  guidance.bounds.validate();
  if (guidance.method != GuidanceMethod::kTracking && !target.given) {
    throw InputError("target.position_m", std::string("is required for guidance.method = \"") +
                                              to_string(guidance.method) + "\"");
  }
  if (target.given) {
    if (!target.position_m.allFinite()) throw InputError("target.position_m", "must be finite");
    if (target.position_m.z() < guidance.bounds.position_min_m.z()) {
      throw InputError("target.position_m",
                       "z is below the altitude floor guidance.bounds.z_min_m (" +
                           std::to_string(guidance.bounds.position_min_m.z()) + " m)");
    }
    if (target.arrival_time_s && !(*target.arrival_time_s > target.departure_time_s)) {
      throw InputError("target.arrival_time_s", "must be later than target.departure_time_s");
    }
  }
  if (guidance.polynomial.t_min_s > guidance.polynomial.t_max_s) {
    throw InputError("guidance.polynomial.t_min_s", "must not exceed t_max_s");
  }
  if (guidance.mpc.control_horizon && guidance.mpc.horizon &&
      *guidance.mpc.control_horizon > *guidance.mpc.horizon) {
    throw InputError("guidance.control_horizon", "must not exceed guidance.horizon");
  }
}

}  // namespace quadgnc::flight
