#include "quadgnc/flight/flight.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "quadgnc/control/cascade_controller.hpp"
#include "quadgnc/control/flatness.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/guidance/polynomial_guidance.hpp"
#include "quadgnc/math/statistics.hpp"
#include "quadgnc/model/allocation.hpp"
#include "quadgnc/nav/navigator.hpp"
#include "quadgnc/sim/sensors.hpp"
#include "quadgnc/sim/simulator.hpp"

namespace quadgnc::flight {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kArrivalTolerance_m = 0.05;

/// Roll and pitch in the convention of thesis eq. 5.12 from a thrust
/// direction b3 (local): b3 = [s_phi c_theta, s_theta, c_phi c_theta].
void thesis_angles(const Eigen::Vector3d& b3, double& roll_rad, double& pitch_rad) {
  roll_rad = std::atan2(b3.x(), b3.z());
  pitch_rad = std::asin(std::clamp(b3.y(), -1.0, 1.0));
}

using math::percentile;

control::CascadeParams controller_params(const FlightConfig& c) {
  control::CascadeParams p = c.control;
  p.position.vehicle.mass_kg = c.vehicle.mass_kg;
  p.position.vehicle.gravity_mps2 = c.vehicle.gravity_mps2;
  p.position.vehicle.inertia_kgm2 = c.vehicle.inertia_kgm2;
  p.attitude.inertia_kgm2 = c.vehicle.inertia_kgm2;
  p.emc.sample_time_s = 1.0 / c.simulation.physics_rate_hz;  // EMC runs every physics step
  // The controller's thrust envelope must fit inside what the rotors give.
  const double n = c.vehicle.rotor_count;
  p.position.thrust_max_N =
      std::min(p.position.thrust_max_N, 0.9 * n * c.vehicle.rotor_force_max_N);
  p.position.thrust_min_N = std::max(p.position.thrust_min_N, n * c.vehicle.rotor_force_min_N);
  return p;
}

/// Hands each sample the sensors delivered in the last update to the navigator.
void feed_navigator(const sim::SensorSuite& s, nav::Navigator& n) {
  if (s.gyro().fresh) n.imu(s.gyro().t_sample_s, s.gyro().value, s.accel().value);
  if (s.mag().fresh) n.magnetometer(s.mag().value);
  if (s.sonar().fresh) n.sonar(s.sonar().t_sample_s, s.sonar().value(0));
  if (s.gps().fresh) {
    const auto& y = s.gps().value;
    nav::GpsFix fix;
    fix.p_xy_local = y.head<2>();
    fix.z_local = y(2);
    fix.v_xy_local = y.tail<2>();
    n.gps(s.gps().t_sample_s, fix);
  }
}

/// Pre-flight stationary alignment: the vehicle held at x0 from -duration_s
/// to 0; static (TRIAD) attitude from the first accelerometer and
/// magnetometer samples, then zero-velocity updates at 100 Hz.
void align_on_pad(const sim::RigidBodyState& x0, double gravity_mps2, double duration_s, double dt,
                  const Eigen::Vector3d& field_local, sim::SensorSuite& s, nav::Navigator& n) {
  const Eigen::Vector3d f_static =
      x0.q_local_body.conjugate() * Eigen::Vector3d(0, 0, gravity_mps2);
  const long long steps = std::llround(duration_s / dt);
  bool started = false, have_accel = false, have_mag = false;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero(), mag = Eigen::Vector3d::Zero();
  const int zupt_every = std::max(1, static_cast<int>(std::lround(0.01 / dt)));
  for (long long i = 1; i <= steps; ++i) {
    const double t = -duration_s + static_cast<double>(i) * dt;
    s.update(t, x0, f_static);
    if (!started) {
      if (s.accel().fresh) accel = s.accel().value, have_accel = true;
      if (s.mag().fresh) mag = s.mag().value, have_mag = true;
      if (have_accel && have_mag) {
        n.reset(t, x0.p_local, x0.v_local, nav::align_static(accel, mag, field_local));
        started = true;
      }
      continue;
    }
    feed_navigator(s, n);
    if (i % zupt_every == 0) n.stationary(x0.p_local);
  }
  if (!started) n.reset(0.0, x0.p_local, x0.v_local, x0.q_local_body);
}

double plan_step_violation(const guidance::GuidanceBounds& b, const Eigen::Vector3d& a,
                           const Eigen::Vector3d& a_prev) {
  double worst = 0.0;
  worst = std::max(worst, (a - b.accel_max_mps2).maxCoeff());
  worst = std::max(worst, (b.accel_min_mps2 - a).maxCoeff());
  worst = std::max(worst, ((a - a_prev).cwiseAbs() - b.accel_step_max_mps2).maxCoeff());
  return worst;
}

}  // namespace

Eigen::Vector3d goal_position(const FlightConfig& config) {
  if (config.target.given) return config.target.position_m;
  const auto& r = config.guidance.reference;
  if (r.type == "step") return r.step_position_m.value_or(config.initial.position_m);
  if (r.type == "waypoints" && !r.positions_m.empty()) return r.positions_m.back();
  if (r.type == "figure8") return r.center_m;
  return config.initial.position_m;
}

guidance::PolynomialGuidanceConfig polynomial_guidance_config(const FlightConfig& config) {
  guidance::PolynomialGuidanceConfig pc;
  pc.target_m = config.target.position_m;
  pc.departure_time_s = config.target.departure_time_s;
  pc.arrival_time_s = config.target.arrival_time_s;
  pc.options = config.guidance.polynomial;
  pc.yaw_rad = config.target.yaw_rad;
  return pc;
}

std::unique_ptr<guidance::Guidance> make_guidance(const FlightConfig& config) {
  switch (config.guidance.method) {
    case GuidanceMethod::kPolynomial:
      return std::make_unique<guidance::PolynomialGuidance>(polynomial_guidance_config(config));
    case GuidanceMethod::kTbvp:
    case GuidanceMethod::kTracking:
      return make_mpc_guidance(config);
  }
  throw InputError("guidance.method", "unknown method");
}

FlightResult fly(const FlightConfig& config, const ProgressFn& progress) {
  config.validate();
  FlightResult result;
  result.target_m = goal_position(config);
  std::unique_ptr<guidance::Guidance> guid = make_guidance(config);

  sim::SimulatorOptions sim_options;
  sim_options.rate_hz = config.simulation.physics_rate_hz;
  // The plant is the perturbed vehicle; guidance and control keep the nominal one.
  sim::Simulator sim(config.true_vehicle(), sim_options);
  sim.set_disturbances(config.disturbances);
  sim.set_rotor_faults(config.rotor_faults);
  sim::RigidBodyState x0;
  x0.p_local = config.initial.position_m;
  x0.v_local = config.initial.velocity_mps;
  x0.q_local_body =
      Eigen::Quaterniond(Eigen::AngleAxisd(config.initial.yaw_rad, Eigen::Vector3d::UnitZ()));
  const int n_rotors = config.vehicle.rotor_count;
  model::RotorVector f_hover =
      model::RotorVector::Constant(n_rotors, config.vehicle.hover_rotor_force_N());
  sim.reset(x0, f_hover, 0.0);

  control::CascadeController controller(controller_params(config));

  // Sensors and navigation.
  const bool on_estimate = config.flies_on_estimate();
  std::optional<sim::SensorSuite> sensors;
  std::optional<nav::Navigator> navigator;
  if (config.sensors) {
    const bool moving_start = config.initial.velocity_mps.norm() > 0.0;
    const double align_s = moving_start ? 0.0 : config.navigation.alignment_s;
    sensors.emplace(*config.sensors, -align_s);
    navigator.emplace(config.navigator_params());
    if (align_s > 0.0) {
      align_on_pad(x0, config.vehicle.gravity_mps2, align_s, sim.dt_s(),
                   config.sensors->mag.field_local_uT, *sensors, *navigator);
    } else {
      navigator->reset(0.0, x0.p_local, x0.v_local, x0.q_local_body);
    }
  }
  auto estimate = [&]() -> control::VehicleStateEstimate {
    if (on_estimate) {
      const nav::NavState& e = navigator->state();
      return {e.p_local, e.v_local, e.q_local_body, e.w_body};
    }
    const auto& x = sim.state();
    return {x.p_local, x.v_local, x.q_local_body, x.w_body};
  };
  const model::Allocator& allocator = sim.allocator();
  const control::FlatnessParams flat{config.vehicle.mass_kg, config.vehicle.gravity_mps2,
                                     config.vehicle.inertia_kgm2};

  const double Ts = config.simulation.sample_time_s;
  const int steps_per_sample =
      static_cast<int>(std::lround(Ts * config.simulation.physics_rate_hz));
  const double dt = sim.dt_s();
  const int n_samples = static_cast<int>(std::ceil(config.simulation.duration_s / Ts - 1e-9));
  const auto& bounds = config.guidance.bounds;

  auto& S = result.summary;
  S.scenario = config.name;
  S.method = std::string(guid->method());
  S.min_altitude_m = sim.state().p_local.z();
  result.samples.reserve(static_cast<std::size_t>(n_samples) + 1);

  std::vector<double> solve_times;
  Eigen::Vector3d a_cmd_prev = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_flown_prev = Eigen::Vector3d::Zero();
  double sq_tracking = 0.0;
  bool diverged = false;

  auto observe_state = [&](SampleRecord& r) {
    const auto& x = sim.state();
    r.t_s = sim.time_s();
    r.p_local = x.p_local;
    r.v_local = x.v_local;
    const Eigen::Matrix3d R = x.q_local_body.toRotationMatrix();
    double roll = 0.0, pitch = 0.0;
    thesis_angles(R.col(2), roll, pitch);
    r.roll_deg = roll * kRadToDeg;
    r.pitch_deg = pitch * kRadToDeg;
    r.yaw_deg = control::yaw_of(R) * kRadToDeg;
    r.tilt_deg = std::acos(std::clamp(R(2, 2), -1.0, 1.0)) * kRadToDeg;
    r.rotor_force_N = sim.rotor_forces_N();
    const Eigen::Vector4d w = allocator.wrench(sim.rotor_forces_N());
    r.thrust_N = w[0];
    r.torque_body_Nm = w.tail<3>();
    r.disturbance_accel_local_mps2 = controller.disturbance_accel_local_mps2();
    r.disturbance_yaw_torque_Nm = controller.disturbance_yaw_torque_Nm();
    r.p_est_local = x.p_local;
    r.v_est_local = x.v_local;
    r.roll_est_deg = r.roll_deg;
    r.pitch_est_deg = r.pitch_deg;
    r.yaw_est_deg = r.yaw_deg;
    if (navigator) {
      const nav::NavState& e = navigator->state();
      r.p_est_local = e.p_local;
      r.v_est_local = e.v_local;
      const Eigen::Matrix3d Re = e.q_local_body.toRotationMatrix();
      thesis_angles(Re.col(2), roll, pitch);
      r.roll_est_deg = roll * kRadToDeg;
      r.pitch_est_deg = pitch * kRadToDeg;
      r.yaw_est_deg = control::yaw_of(Re) * kRadToDeg;
      r.nav_position_error_m = (e.p_local - x.p_local).norm();
      r.nav_attitude_error_deg =
          Eigen::AngleAxisd(e.q_local_body.conjugate() * x.q_local_body).angle() * kRadToDeg;
    }
  };
  double sq_nav_p = 0.0, sq_nav_att = 0.0;

  for (int k = 0; k <= n_samples; ++k) {
    SampleRecord rec;
    observe_state(rec);
    guidance::GuidanceInput in;
    in.t_s = rec.t_s;
    in.p_local = rec.p_est_local;  // the truth unless flying on the estimate
    in.v_local = rec.v_est_local;
    if (!on_estimate) {
      in.p_local = rec.p_local;
      in.v_local = rec.v_local;
    }
    sq_nav_p += rec.nav_position_error_m * rec.nav_position_error_m;
    sq_nav_att += rec.nav_attitude_error_deg * rec.nav_attitude_error_deg;
    S.nav_position_error_max_m = std::max(S.nav_position_error_max_m, rec.nav_position_error_m);
    S.nav_attitude_error_max_deg =
        std::max(S.nav_attitude_error_max_deg, rec.nav_attitude_error_deg);
    in.a_prev_local = a_cmd_prev;
    const guidance::GuidanceStep step = guid->update(in);
    const guidance::FlatOutputs ref0 = guid->reference_at(rec.t_s);
    rec.p_ref_local = ref0.p_local;
    rec.v_ref_local = ref0.v_local;
    rec.a_ref_local = step.a_cmd_local;
    {
      control::FlatState fs;
      if (control::attitude_from_acceleration(flat, step.a_cmd_local, ref0.yaw_rad, fs) ==
          control::FlatnessStatus::Ok) {
        rec.roll_ref_deg = fs.roll_rad * kRadToDeg;
        rec.pitch_ref_deg = fs.pitch_rad * kRadToDeg;
      }
    }
    rec.solve_time_us = step.solve_time_us;
    rec.iterations = step.iterations;
    rec.horizon = step.horizon;
    rec.status = step.status;
    rec.solved = step.solved;
    rec.infeasible = step.infeasible;
    rec.fallback_reason = step.fallback_reason;
    rec.fallback_action = step.fallback_action;
    if (step.solved) solve_times.push_back(step.solve_time_us);
    if (step.infeasible) ++S.infeasible_solves;
    if (step.retried) ++S.solver_retries;
    if (step.status == guidance::GuidanceStatus::kFallback) ++S.fallbacks;
    S.max_plan_violation =
        std::max(S.max_plan_violation, plan_step_violation(bounds, step.a_cmd_local, a_cmd_prev));
    a_cmd_prev = step.a_cmd_local;
    sq_tracking += (rec.p_local - rec.p_ref_local).squaredNorm();
    S.max_abs_roll_deg = std::max(S.max_abs_roll_deg, std::abs(rec.roll_deg));
    S.max_abs_pitch_deg = std::max(S.max_abs_pitch_deg, std::abs(rec.pitch_deg));

    if (k == n_samples) {  // final state only: nothing is flown after it
      rec.a_local = a_flown_prev;
      result.samples.push_back(rec);
      break;
    }

    const Eigen::Vector3d v_start = rec.v_local;
    for (int j = 0; j < steps_per_sample; ++j) {
      const guidance::FlatOutputs ref = guid->reference_at(sim.time_s());
      control::TrajectoryReference tr;
      tr.position_m = ref.p_local;
      tr.velocity_mps = ref.v_local;
      tr.acceleration_mps2 = ref.a_local;
      tr.jerk_mps3 = ref.jerk_local;
      tr.snap_mps4 = ref.snap_local;
      tr.yaw_rad = ref.yaw_rad;
      const control::ControlOutput u = controller.update(tr, estimate(), dt);
      Eigen::Vector4d wrench;
      wrench << u.thrust_N, u.torque_body_Nm;
      model::AllocationReport report;
      const model::RotorVector f_cmd = allocator.allocate(wrench, &report);
      if (report.saturated) {
        rec.saturated = true;
        S.saturation_time_s += dt;
      }
      sim.step(f_cmd);
      if (sensors) {
        sensors->update(sim.time_s(), sim.state(), sim.specific_force_body());
        feed_navigator(*sensors, *navigator);
      }

      const auto& xs = sim.state();
      if (!xs.p_local.allFinite() || !xs.v_local.allFinite() || !xs.w_body.allFinite()) {
        diverged = true;
        break;
      }
      const double tilt =
          std::acos(std::clamp(xs.q_local_body.toRotationMatrix()(2, 2), -1.0, 1.0)) * kRadToDeg;
      S.max_tilt_deg = std::max(S.max_tilt_deg, tilt);
      const auto& f = sim.rotor_forces_N();
      S.max_thrust_N = std::max(S.max_thrust_N, f.sum());
      S.max_rotor_force_N = std::max(S.max_rotor_force_N, f.maxCoeff());
      S.min_altitude_m = std::min(S.min_altitude_m, xs.p_local.z());
    }
    rec.a_local = (sim.state().v_local - v_start) / Ts;
    S.max_bound_violation =
        std::max(S.max_bound_violation,
                 bounds.violation(rec.p_local, rec.v_local, rec.a_local, a_flown_prev));
    a_flown_prev = rec.a_local;
    result.samples.push_back(rec);
    if (diverged) break;
    if (progress)
      progress(sim.time_s(), config.simulation.duration_s, static_cast<int>(solve_times.size()));
  }

  // Final sample's state enters the bound check too (position and velocity).
  const SampleRecord& last = result.samples.back();
  S.max_bound_violation =
      std::max(S.max_bound_violation,
               bounds.violation(last.p_local, last.v_local, last.a_local, last.a_local));
  S.steps = static_cast<int>(result.samples.size());
  S.final_position_error_m = (last.p_local - result.target_m).norm();
  S.rms_tracking_error_m = std::sqrt(sq_tracking / static_cast<double>(result.samples.size()));
  for (std::size_t i = result.samples.size(); i-- > 0;) {
    if ((result.samples[i].p_local - result.target_m).norm() > kArrivalTolerance_m) {
      S.time_to_target_s = i + 1 < result.samples.size() ? result.samples[i + 1].t_s : -1.0;
      break;
    }
    if (i == 0) S.time_to_target_s = result.samples[0].t_s;
  }
  S.disturbance_estimation = controller.disturbance_estimation();
  S.sensors = sensors.has_value();
  S.navigation = on_estimate ? "estimated" : "truth";
  const double n_rec = static_cast<double>(result.samples.size());
  S.nav_position_error_rms_m = std::sqrt(sq_nav_p / n_rec);
  S.nav_attitude_error_rms_deg = std::sqrt(sq_nav_att / n_rec);
  if (navigator) {
    S.gps_rejected = navigator->ekf().stats(nav::Correction::kGpsPosition).rejected +
                     navigator->ekf().stats(nav::Correction::kGpsVelocity).rejected;
  }
  S.final_disturbance_accel_local_mps2 = last.disturbance_accel_local_mps2;
  S.final_disturbance_yaw_torque_Nm = last.disturbance_yaw_torque_Nm;
  S.solve_time.count = static_cast<int>(solve_times.size());
  S.solve_time.median_us = percentile(solve_times, 0.5);
  S.solve_time.p99_us = percentile(solve_times, 0.99);
  S.solve_time.max_us =
      solve_times.empty() ? 0.0 : *std::max_element(solve_times.begin(), solve_times.end());
  if (diverged)
    S.status = "diverged";
  else if (S.fallbacks > 0)
    S.status = "fallback";
  return result;
}

}  // namespace quadgnc::flight
