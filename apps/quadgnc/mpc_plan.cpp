// `quadgnc plan --json` for TBVP and tracking: the first solve, as the loop
// would make it at departure (TBVP) or at t = 0 (tracking).
#include <algorithm>
#include <cmath>
#include <numbers>

#include "commands.hpp"
#include "quadgnc/guidance/mpc_guidance.hpp"

namespace quadgnc::cli {
namespace {
nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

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
  j["status"] = std::string(step.solver_status);
  j["guidance_status"] = guidance::to_string(step.status);
  j["iterations"] = step.iterations;
  j["solve_time_us"] = step.solve_time_us;
  j["regularised_retry"] = step.retried;
  const bool usable = summary.IsSolutionUsable();
  j["objective"] = usable ? nlohmann::json(solver.objective()) : nlohmann::json(nullptr);
  j["a0"] = vec(step.a_cmd_local);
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
  return j;
}

}  // namespace quadgnc::cli
