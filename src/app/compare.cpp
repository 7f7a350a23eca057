#include "quadgnc/app/compare.hpp"

#include <fmt/format.h>

#include <cmath>

#include "quadgnc/error.hpp"
#include "quadgnc/guidance/polynomial_guidance.hpp"

namespace quadgnc::app {

std::vector<flight::FlightConfig> compare_configs(const flight::FlightConfig& base) {
  if (!base.target.given) {
    throw InputError("target.position_m", "compare needs a [target] to fly to");
  }
  using flight::GuidanceMethod;
  std::vector<flight::FlightConfig> out;

  flight::FlightConfig poly = base;
  poly.guidance.method = GuidanceMethod::kPolynomial;
  poly.name = base.name + "/polynomial";
  out.push_back(poly);

  flight::FlightConfig tbvp = base;
  tbvp.name = base.name + "/tbvp";
  if (base.guidance.method != GuidanceMethod::kTbvp) {
    tbvp.guidance.method = GuidanceMethod::kTbvp;
    tbvp.guidance.mpc = flight::MpcConfig{};
    tbvp.guidance.mpc.preset = "thesis-tbvp";
    // A free-final-time scenario: the TBVP flies in the polynomial's optimal
    // time (rounded up to a whole sample), so both move in the same time.
    if (!tbvp.target.arrival_time_s) {
      guidance::PolynomialGuidance pg(flight::polynomial_guidance_config(base));
      guidance::GuidanceInput in;
      in.t_s = base.target.departure_time_s;
      in.p_local = base.initial.position_m;
      in.v_local = base.initial.velocity_mps;
      const double Ts = base.simulation.sample_time_s;
      const double t_f = pg.make_plan(in).duration_s();
      tbvp.target.arrival_time_s = base.target.departure_time_s + std::ceil(t_f / Ts - 1e-9) * Ts;
    }
  }
  out.push_back(tbvp);

  flight::FlightConfig track = base;
  track.name = base.name + "/tracking";
  if (base.guidance.method != GuidanceMethod::kTracking) {
    track.guidance.method = GuidanceMethod::kTracking;
    track.guidance.mpc = flight::MpcConfig{};
    track.guidance.mpc.preset = "thesis-tracking";
    track.guidance.mpc.rho = 100.0;
    track.guidance.mpc.gamma = 1.0;
    track.guidance.mpc.gamma_a = 1.0;
    track.guidance.mpc.horizon = 150;
    track.guidance.reference = flight::ReferenceConfig{};
    track.guidance.reference.type = "step";
    track.guidance.reference.step_time_s = base.target.departure_time_s;
    track.guidance.reference.step_position_m = base.target.position_m;
  }
  out.push_back(track);
  return out;
}

std::string compare_table(const std::vector<CompareRow>& rows) {
  // Scenes with obstacles or a geofence add the clearance, the collisions
  // and the path length.
  bool obstacles = false;
  for (const auto& r : rows) obstacles = obstacles || std::isfinite(r.summary.min_clearance_m);
  std::string t = fmt::format("{:<11} {:<16} {:>10} {:>9} {:>9} {:>9} {:>10} {:>10} {:>10} {:>9}",
                              "method", "verdict", "to 5 cm s", "tilt deg", "thrust N", "rotor N",
                              "bound exc", "solve med", "solve max", "fallback");
  if (obstacles) t += fmt::format(" {:>10} {:>10} {:>9}", "clearance", "collisions", "path");
  t += fmt::format("\n{:<11} {:<16} {:>10} {:>9} {:>9} {:>9} {:>10} {:>10} {:>10} {:>9}", "", "",
                   "", "", "", "", "", "us", "us", "");
  if (obstacles) t += fmt::format(" {:>10} {:>10} {:>9}", "m", "", "m");
  t += "\n";
  for (const auto& r : rows) {
    const auto& s = r.summary;
    const std::string arrive =
        s.time_to_target_s < 0.0 ? std::string("never") : fmt::format("{:.1f}", s.time_to_target_s);
    t += fmt::format(
        "{:<11} {:<16} {:>10} {:>9.2f} {:>9.2f} {:>9.2f} {:>10.3g} {:>10.1f} {:>10.1f} {:>9}",
        r.method, flight::to_string(s.verdict), arrive, s.max_tilt_deg, s.max_thrust_N,
        s.max_rotor_force_N, s.max_bound_violation, s.solve_time.median_us, s.solve_time.max_us,
        s.fallbacks);
    if (obstacles) {
      t += fmt::format(" {:>10.3f} {:>10} {:>9.2f}", s.min_clearance_m, s.collisions,
                       s.path_length_m);
    }
    t += "\n";
  }
  return t;
}

nlohmann::json compare_json(const std::string& scenario, const std::vector<CompareRow>& rows) {
  nlohmann::json j;
  j["scenario"] = scenario;
  j["methods"] = nlohmann::json::array();
  for (const auto& r : rows) {
    const auto& s = r.summary;
    j["methods"].push_back(
        {{"method", r.method},
         {"verdict", flight::to_string(s.verdict)},
         {"verdict_time_s", s.verdict_time_s},
         {"verdict_reason", s.verdict_reason},
         {"time_to_target_s",
          s.time_to_target_s < 0.0 ? nlohmann::json(nullptr) : nlohmann::json(s.time_to_target_s)},
         {"final_position_error_m", s.final_position_error_m},
         {"max_tilt_deg", s.max_tilt_deg},
         {"max_thrust_n", s.max_thrust_N},
         {"max_rotor_force_n", s.max_rotor_force_N},
         {"max_bound_violation", s.max_bound_violation},
         {"solve_time_us", {{"median", s.solve_time.median_us}, {"max", s.solve_time.max_us}}},
         {"infeasible_solves", s.infeasible_solves},
         {"fallbacks", s.fallbacks},
         {"status", s.status},
         {"min_clearance_m", std::isfinite(s.min_clearance_m) ? nlohmann::json(s.min_clearance_m)
                                                              : nlohmann::json(nullptr)},
         {"collisions", s.collisions},
         {"collision_time_s",
          s.collision_time_s < 0.0 ? nlohmann::json(nullptr) : nlohmann::json(s.collision_time_s)},
         {"geofence_violation_m", s.geofence_violation_m},
         {"path_length_m", s.path_length_m}});
  }
  return j;
}

}  // namespace quadgnc::app
