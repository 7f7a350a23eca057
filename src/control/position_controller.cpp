#include "quadgnc/control/position_controller.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::control {
namespace {
void require(bool ok, const char* field, const std::string& why) {
  if (!ok) throw InputError(field, why);
}
bool finite_nonneg(const Eigen::Vector3d& v) { return v.allFinite() && (v.array() >= 0.0).all(); }
}  // namespace

PositionGains PositionGains::from_natural_frequency(double wn, double zeta) {
  require(std::isfinite(wn) && wn > 0.0, "wn_radps", "must be positive and finite");
  require(std::isfinite(zeta) && zeta > 0.0, "zeta", "must be positive and finite");
  PositionGains g;
  g.kp_per_s2.setConstant(wn * wn);
  g.kd_per_s.setConstant(2.0 * zeta * wn);
  return g;
}

PositionController::PositionController(const PositionControllerConfig& p) : params_(p) {
  const auto& v = p.vehicle;
  require(std::isfinite(v.mass_kg) && v.mass_kg > 0.0, "vehicle.mass_kg",
          "must be positive and finite (got " + std::to_string(v.mass_kg) + ")");
  require(std::isfinite(v.gravity_mps2) && v.gravity_mps2 > 0.0, "vehicle.gravity_mps2",
          "must be positive and finite");
  require(v.inertia_kgm2.allFinite(), "vehicle.inertia_kgm2", "must be finite");
  require(finite_nonneg(p.gains.kp_per_s2), "gains.kp_per_s2", "must be finite and >= 0");
  require(finite_nonneg(p.gains.kd_per_s), "gains.kd_per_s", "must be finite and >= 0");
  require(finite_nonneg(p.gains.ki_per_s3), "gains.ki_per_s3", "must be finite and >= 0");
  require(std::isfinite(p.gains.integral_limit_mps2) && p.gains.integral_limit_mps2 >= 0.0,
          "gains.integral_limit_mps2", "must be finite and >= 0");
  require(std::isfinite(p.tilt_max_rad) && p.tilt_max_rad > 0.0 && p.tilt_max_rad < M_PI / 2,
          "tilt_max_rad", "must be in (0, pi/2)");
  require(std::isfinite(p.thrust_min_N) && p.thrust_min_N > 0.0, "thrust_min_N",
          "must be positive and finite");
  require(std::isfinite(p.thrust_max_N) && p.thrust_max_N > p.thrust_min_N, "thrust_max_N",
          "must be finite and > thrust_min_N");
}

PositionCommand PositionController::update(const model::ReferenceSample& ref,
                                           const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                           const Eigen::Quaterniond& q, double dt,
                                           const Eigen::Vector3d& d_hat) noexcept {
  PositionCommand cmd;
  const auto& par = params_;
  const double m = par.vehicle.mass_kg;
  const double g = par.vehicle.gravity_mps2;
  const bool finite = ref.p_local.allFinite() && ref.v_local.allFinite() &&
                      ref.a_local.allFinite() && p.allFinite() && v.allFinite() &&
                      q.coeffs().allFinite() && std::isfinite(dt) && std::isfinite(ref.yaw_rad);
  if (!finite) {
    cmd.status = FlatnessStatus::kInvalidInput;
    cmd.thrust_N = std::clamp(m * g, par.thrust_min_N, par.thrust_max_N);
    return cmd;
  }
  const Eigen::Vector3d e = ref.p_local - p;
  const Eigen::Vector3d ki = par.gains.ki_per_s3;
  const Eigen::Vector3d a_int = ki.cwiseProduct(integral_);
  const Eigen::Vector3d a_raw = ref.a_local + par.gains.kp_per_s2.cwiseProduct(e) +
                                par.gains.kd_per_s.cwiseProduct(ref.v_local - v) + a_int -
                                (d_hat.allFinite() ? d_hat : Eigen::Vector3d::Zero().eval());
  cmd.acceleration_raw_mps2 = a_raw;

  // Clamp the specific force u = a + g e_z to the envelope.
  Eigen::Vector3d u = a_raw + Eigen::Vector3d(0.0, 0.0, g);
  const double u_min = par.thrust_min_N / m;
  const double u_max = par.thrust_max_N / m;
  if (u.z() < u_min || u.z() > u_max) {
    u.z() = std::clamp(u.z(), u_min, u_max);
    cmd.thrust_limited = true;
  }
  const double h = std::hypot(u.x(), u.y());
  const double h_tilt = u.z() * std::tan(par.tilt_max_rad);
  const double h_thrust = std::sqrt(std::max(0.0, u_max * u_max - u.z() * u.z()));
  const double h_max = std::min(h_tilt, h_thrust);
  if (h > h_max) {
    const double k = h > 0.0 ? h_max / h : 0.0;
    u.x() *= k;
    u.y() *= k;
    if (h_tilt <= h_thrust)
      cmd.tilt_limited = true;
    else
      cmd.thrust_limited = true;
  }
  cmd.acceleration_mps2 = u - Eigen::Vector3d(0.0, 0.0, g);

  // Integral with conditional integration (frozen while saturated).
  if (dt > 0.0 && (ki.array() > 0.0).any() && !cmd.tilt_limited && !cmd.thrust_limited) {
    integral_ += e * dt;
    for (int i = 0; i < 3; ++i) {
      if (ki(i) > 0.0) {
        const double lim = par.gains.integral_limit_mps2 / ki(i);
        integral_(i) = std::clamp(integral_(i), -lim, lim);
      } else {
        integral_(i) = 0.0;
      }
    }
  }

  model::ReferenceSample fr;
  fr.a_local = cmd.acceleration_mps2;
  fr.yaw_rad = ref.yaw_rad;
  if (par.rate_feedforward) {
    fr.jerk_local = ref.jerk_local;
    fr.snap_local = ref.snap_local;
    fr.yaw_rate_radps = ref.yaw_rate_radps;
    fr.yaw_accel_radps2 = ref.yaw_accel_radps2;
  }
  FlatState fs;
  cmd.status = flat_state(par.vehicle, fr, fs);
  if (cmd.status != FlatnessStatus::kOk) {  // e.g. non-finite jerk: keep attitude, hover thrust
    cmd.q_local_body_des = q.normalized();
    cmd.thrust_N = std::clamp(m * g, par.thrust_min_N, par.thrust_max_N);
    return cmd;
  }
  cmd.q_local_body_des = fs.q_local_body;
  cmd.w_body_des = fs.w_body;
  cmd.w_dot_body_des = fs.w_dot_body;
  cmd.tilt_des_rad = fs.tilt_rad;
  double f = fs.thrust_N;
  if (par.project_thrust_on_attitude) {
    const Eigen::Vector3d b3_now = q.normalized().toRotationMatrix().col(2);
    f = m * u.dot(b3_now);
  }
  cmd.thrust_N = std::clamp(f, par.thrust_min_N, par.thrust_max_N);
  return cmd;
}

}  // namespace quadgnc::control
