#include "quadgnc/app/plan_json.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "quadgnc/flight/flight.hpp"
#include "quadgnc/guidance/mpc_guidance.hpp"
#include "quadgnc/guidance/polynomial_guidance.hpp"

namespace quadgnc::app {
namespace {
nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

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

nlohmann::json mpc_plan_json(const flight::FlightConfig& config) {
  const guidance::MpcGuidanceConfig gc = flight::mpc_guidance_config(config);
  guidance::MpcGuidance g(gc);
  guidance::GuidanceInput in;
  in.t_s = gc.mode == guidance::MpcGuidanceConfig::Mode::kTbvp ? gc.departure_time_s : 0.0;
  in.p_local = config.initial.position_m;
  in.v_local = config.initial.velocity_mps;
  const guidance::GuidanceStep step = g.update(in);
  const auto& solver = g.solver();
  const auto& summary = solver.summary();

  nlohmann::json j;
  j["method"] = std::string(g.method());
  j["preset"] = config.guidance.mpc.preset;
  j["horizon"] = step.horizon;
  j["status"] = opt::ToString(step.solver_status);
  j["guidance_status"] = guidance::to_string(step.status);
  j["iterations"] = step.iterations;
  j["solve_time_us"] = step.solve_time_us;
  j["regularised_retry"] = step.retried;
  const bool usable = summary.IsSolutionUsable();
  j["objective"] = usable ? nlohmann::json(solver.objective()) : nlohmann::json(nullptr);
  j["a0"] = vec(step.a_cmd_local);
  j["a_cmd"] = vec(step.a_cmd_local);
  j["plan_a0"] = usable ? vec(solver.acceleration(0)) : nlohmann::json(nullptr);
  j["fallback_reason"] = std::string(step.fallback_reason);
  j["fallback_action"] = std::string(step.fallback_action);
  nlohmann::json acc = nlohmann::json::array(), pos = nlohmann::json::array(),
                 vel = nlohmann::json::array();
  double max_tilt_deg = 0.0;
  const double g0 = config.vehicle.gravity_mps2;
  if (usable) {
    for (int k = 0; k < step.horizon; ++k) {
      const Eigen::Vector3d a = solver.acceleration(k);
      acc.push_back(vec(a));
      const Eigen::Vector3d u = a + Eigen::Vector3d(0, 0, g0);
      max_tilt_deg = std::max(max_tilt_deg, std::acos(std::clamp(u.z() / u.norm(), -1.0, 1.0)) *
                                                180.0 / std::numbers::pi);
    }
    for (int k = 0; k <= step.horizon; ++k) {
      pos.push_back(vec(solver.position(k)));
      vel.push_back(vec(solver.velocity(k)));
    }
  }
  j["accelerations"] = acc;
  j["positions"] = pos;
  j["velocities"] = vel;
  j["max_tilt_deg"] = max_tilt_deg;
  j["variables"] = solver.num_variables();
  j["constraints"] = solver.num_constraints();
  // Obstacles: the rows of the flown problem (stage, normal, offset: n' p_k
  // >= b) and the route that seeded its linearisation.
  const guidance::MpcFormulation& f = g.last_formulation();
  nlohmann::json rows = nlohmann::json::array();
  if (usable && f.max_position_rows > 0) {
    for (int k = 0; k <= step.horizon; ++k) {
      for (int i = 0; i < f.rows_at(k); ++i) {
        const auto& r = f.position_rows[static_cast<std::size_t>(k) *
                                            static_cast<std::size_t>(f.max_position_rows) +
                                        static_cast<std::size_t>(i)];
        rows.push_back({{"stage", k}, {"n", vec(r.n_local)}, {"b_m", r.b_m}});
      }
    }
  }
  j["obstacle_rows"] = rows;
  j["obstacle_rows_used"] = step.obstacle_rows;
  nlohmann::json route = nlohmann::json::array();
  for (const Eigen::Vector3d& p : g.route().points_m) route.push_back(vec(p));
  j["route"] = route;
  j["route_found"] = g.route().found;
  if (!g.route().found && !g.route().reason.empty()) j["route_reason"] = g.route().reason;
  return j;
}

nlohmann::json plan_json(const flight::FlightConfig& config) {
  if (config.guidance.method == flight::GuidanceMethod::kPolynomial) {
    return polynomial_plan_json(config);
  }
  return mpc_plan_json(config);
}

}  // namespace quadgnc::app
