#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "quadgnc/app/scenario.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/flight/flight.hpp"
#include "quadgnc/guidance/polynomial_guidance.hpp"

namespace quadgnc::cli {

namespace {

nlohmann::json polynomial_plan_json(const flight::FlightConfig& config) {
  guidance::PolynomialGuidance g(flight::polynomial_guidance_config(config));
  guidance::GuidanceInput in;
  in.t_s = config.target.departure_time_s;
  in.p_local = config.initial.position_m;
  in.v_local = config.initial.velocity_mps;
  const guidance::PolynomialPlan& plan = g.make_plan(in);

  const auto& b = config.guidance.bounds;
  guidance::PolynomialBounds pb;
  pb.accel_min_mps2 = b.accel_min_mps2;
  pb.accel_max_mps2 = b.accel_max_mps2;
  pb.accel_step_max_mps2 = b.accel_step_max_mps2.minCoeff();
  pb.sample_time_s = config.simulation.sample_time_s;
  pb.velocity_max_mps = b.velocity_max_mps.minCoeff();
  pb.z_min_m = b.position_min_m.z();
  pb.tilt_max_rad = config.control.position.tilt_max_rad;
  pb.thrust_max_N = config.vehicle.rotor_count * config.vehicle.rotor_force_max_N;
  pb.mass_kg = config.vehicle.mass_kg;
  pb.gravity_mps2 = config.vehicle.gravity_mps2;
  const guidance::PolynomialEnvelope env = guidance::check_envelope(plan, pb);

  nlohmann::json j;
  j["method"] = "polynomial";
  static const char* names[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    const auto& ax = plan.axis(i);
    j["axes"][names[i]] = {
        {"t_f", ax.t_f_s},
        {"coefficients", std::vector<double>(ax.coefficients.data(), ax.coefficients.data() + 5)},
        {"J_E", ax.cost}};
  }
  j["peak_accel_mps2"] = env.peak_accel_norm_mps2;
  j["peak_tilt_deg"] = env.peak_tilt_deg;
  j["peak_thrust_n"] = env.peak_thrust_N;
  j["within_bounds"] = env.within_bounds;
  auto check = [](const guidance::BoundCheck& c) {
    return nlohmann::json{
        {"worst", c.worst}, {"limit", c.limit}, {"excess", c.excess}, {"ok", c.ok}};
  };
  j["checks"] = {{"accel_mps2", check(env.accel)},      {"accel_step_mps2", check(env.accel_step)},
                 {"velocity_mps", check(env.velocity)}, {"z_min_m", check(env.z_min)},
                 {"tilt_deg", check(env.tilt)},         {"thrust_n", check(env.thrust)}};
  return j;
}

}  // namespace

nlohmann::json plan_json(const flight::FlightConfig& config);

nlohmann::json plan_json(const flight::FlightConfig& config) {
  if (config.guidance.method == flight::GuidanceMethod::kPolynomial) {
    return polynomial_plan_json(config);
  }
  return mpc_plan_json(config);
}

void add_plan_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("plan", "Print the guidance's first plan without flying");
  auto scenario = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  cmd->add_option("scenario", *scenario, "Scenario file (TOML)")->required();
  cmd->add_flag("--json", *as_json, "Print the plan as JSON");
  cmd->callback([scenario, as_json] {
    const flight::FlightConfig config = app::load_scenario(*scenario);
    const nlohmann::json j = plan_json(config);
    std::cout << j.dump(*as_json ? 2 : 2) << "\n";
  });
}

}  // namespace quadgnc::cli
