#pragma once
// The guidance's first plan as JSON, without flying (`quadgnc plan --json`,
// Python quadgnc.plan).
//
//   polynomial: {method, axes {x,y,z: {t_f, coefficients C0..C4, J_E}},
//                peak_accel_mps2, peak_tilt_deg, peak_thrust_n, within_bounds,
//                checks {accel_mps2, accel_step_mps2, velocity_mps, z_min_m,
//                        tilt_deg, thrust_n: {worst, limit, excess, ok}}}
//   TBVP / tracking: the first solve as the loop would make it at departure
//                (TBVP) or t = 0 (tracking): {method, preset, horizon, status,
//                guidance_status, iterations, solve_time_us, regularised_retry,
//                objective, a0, a_cmd, plan_a0, fallback_reason,
//                fallback_action, accelerations[N], positions[N+1],
//                velocities[N+1], max_tilt_deg, variables, constraints}
//                a0 and a_cmd: the command the guidance flies at that sample
//                (the plan's first move, or the fallback's command when no
//                usable plan exists); plan_a0: the plan's own first move
//                (null when the solver returned no usable plan);
//                fallback_reason / fallback_action: "" unless falling back.
// Vectors are [x, y, z] in the local frame (x north, y west, z up), SI units.
#include <nlohmann/json.hpp>

#include "quadgnc/flight/flight_config.hpp"

namespace quadgnc::app {

[[nodiscard]] nlohmann::json polynomial_plan_json(const flight::FlightConfig& config);
[[nodiscard]] nlohmann::json mpc_plan_json(const flight::FlightConfig& config);
/// The plan of the config's guidance method.
[[nodiscard]] nlohmann::json plan_json(const flight::FlightConfig& config);

}  // namespace quadgnc::app
