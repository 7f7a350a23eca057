// quadgnc simulate --wrench FILE.csv --out STATES.csv: open-loop replay of a
// body-frame wrench schedule on the 6-DOF simulator (Borea parameters).
#include <cmath>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/model/vehicle_config.hpp"
#include "quadgnc/sim/simulator.hpp"
#include "quadgnc/sim/wrench_schedule.hpp"

namespace quadgnc::cli {

namespace {

struct SimulateArgs {
  std::string wrench_path;
  std::string out_path;
  std::vector<double> position{0.0, 0.0, 0.0};
  std::vector<double> velocity{0.0, 0.0, 0.0};
  std::vector<double> quaternion{1.0, 0.0, 0.0, 0.0};
  std::vector<double> rates{0.0, 0.0, 0.0};
  bool no_gravity = false;
  bool no_ground = false;
  double rate_hz = 1000.0;
  double duration_s = 0.0;
};

Eigen::Vector3d vec3(const std::vector<double>& v, const char* option) {
  const Eigen::Vector3d out(v[0], v[1], v[2]);
  if (!out.allFinite()) throw InputError(option, "values must be finite");
  return out;
}

void run(const SimulateArgs& a) {
  std::ifstream in(a.wrench_path);
  if (!in) throw InputError("--wrench", "cannot open '" + a.wrench_path + "'");
  const sim::WrenchSchedule schedule = sim::WrenchSchedule::parse(in, a.wrench_path);

  sim::SimulatorConfig opt;
  opt.rate_hz = a.rate_hz;
  opt.gravity = !a.no_gravity;
  opt.ground_contact = !a.no_ground;
  sim::Simulator simulator(model::borea(), opt);

  model::RigidBodyState s;
  s.p_local = vec3(a.position, "--position");
  s.v_local = vec3(a.velocity, "--velocity");
  s.w_body = vec3(a.rates, "--rates");
  const Eigen::Quaterniond q(a.quaternion[0], a.quaternion[1], a.quaternion[2], a.quaternion[3]);
  if (!q.coeffs().allFinite() || q.norm() < 1e-9) {
    throw InputError("--quaternion", "must be finite with nonzero norm (w,x,y,z)");
  }
  s.q_local_body = q.normalized();
  if (opt.ground_contact && s.p_local.z() < 0.0) {
    throw InputError("--position", "z must be >= 0 (the ground is z = 0; see --no-ground)");
  }
  simulator.reset(s);

  std::ofstream out(a.out_path);
  if (!out) throw InputError("--out", "cannot write '" + a.out_path + "'");
  out.precision(12);
  out << "t,px,py,pz,vx,vy,vz,qw,qx,qy,qz,wx,wy,wz\n";
  sim::ReplayConfig ro;
  ro.extra_duration_s = a.duration_s;
  ro.output_period_s = 0.01;
  sim::replay(simulator, schedule, ro, [&out](const sim::Simulator& sm) {
    const auto& x = sm.state();
    const auto& q_lb = x.q_local_body;
    out << sm.time_s() << ',' << x.p_local.x() << ',' << x.p_local.y() << ',' << x.p_local.z()
        << ',' << x.v_local.x() << ',' << x.v_local.y() << ',' << x.v_local.z() << ',' << q_lb.w()
        << ',' << q_lb.x() << ',' << q_lb.y() << ',' << q_lb.z() << ',' << x.w_body.x() << ','
        << x.w_body.y() << ',' << x.w_body.z() << '\n';
  });
  out.flush();
  if (!out) throw InputError("--out", "write failed for '" + a.out_path + "'");
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  auto* cmd = app.add_subcommand(
      "simulate",
      "Open-loop replay of a body-frame wrench schedule (CSV t,fx,fy,fz,tx,ty,tz; each row "
      "held until the next) on the 6-DOF simulator with the Borea parameters; writes "
      "t,px,py,pz,vx,vy,vz,qw,qx,qy,qz,wx,wy,wz every 10 ms (local-frame position and "
      "velocity, x north, y west, z up; body rates).");
  cmd->add_option("--wrench", args->wrench_path, "Wrench schedule CSV")->required();
  cmd->add_option("--out", args->out_path, "Output states CSV")->required();
  cmd->add_option("--position", args->position, "Initial position x,y,z (m, local)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--velocity", args->velocity, "Initial velocity x,y,z (m/s, local)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--quaternion", args->quaternion,
                  "Initial attitude q_local_body w,x,y,z (normalised)")
      ->delimiter(',')
      ->expected(4);
  cmd->add_option("--rates", args->rates, "Initial body rates p,q,r (rad/s)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_flag("--no-gravity", args->no_gravity, "Switch gravity off");
  cmd->add_flag("--no-ground", args->no_ground, "Switch ground contact (z >= 0) off");
  cmd->add_option("--rate-hz", args->rate_hz, "Integration rate (Hz, multiple of 100)")
      ->capture_default_str();
  cmd->add_option("--duration", args->duration_s,
                  "Seconds to simulate beyond the last row (its wrench held)")
      ->capture_default_str();
  cmd->callback([args] { run(*args); });
}

}  // namespace quadgnc::cli
