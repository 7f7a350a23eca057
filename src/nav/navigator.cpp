#include "quadgnc/nav/navigator.hpp"

#include <cmath>

#include "quadgnc/error.hpp"

namespace quadgnc::nav {

void NavigatorConfig::validate() const {
  ekf.validate();
  if (!std::isfinite(imu_rate_hz) || imu_rate_hz <= 0.0) {
    throw InputError("navigation.imu_rate_hz", "must be positive and finite");
  }
}

namespace {
const NavigatorConfig& validated(const NavigatorConfig& p) {
  p.validate();
  return p;
}
}  // namespace

Eigen::Quaterniond align_static(const Eigen::Vector3d& accel_body, const Eigen::Vector3d& mag_body,
                                const Eigen::Vector3d& field_local) {
  // Body-frame images of the local axes: z = up, y = up x field (west for a
  // field with a north component), x = y x z.
  const Eigen::Vector3d z_b = accel_body.normalized();
  const Eigen::Vector3d y_b = z_b.cross(mag_body).normalized();
  const Eigen::Vector3d x_b = y_b.cross(z_b);
  Eigen::Matrix3d R_body_ref;  // rows: reference axes in body components
  R_body_ref.row(0) = x_b;
  R_body_ref.row(1) = y_b;
  R_body_ref.row(2) = z_b;
  // The same construction in the local frame from up and the field.
  const Eigen::Vector3d z_l = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d y_l = z_l.cross(field_local).normalized();
  const Eigen::Vector3d x_l = y_l.cross(z_l);
  Eigen::Matrix3d R_local_ref;
  R_local_ref.col(0) = x_l;
  R_local_ref.col(1) = y_l;
  R_local_ref.col(2) = z_l;
  // R_local_body = R_local_ref * R_ref_body.
  return Eigen::Quaterniond(R_local_ref * R_body_ref).normalized();
}

Navigator::Navigator(const NavigatorConfig& params) : p_(validated(params)), ekf_(p_.ekf) {
  reset(0.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
}

void Navigator::reset(double t_s, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                      const Eigen::Quaterniond& q) {
  ekf_.reset(t_s, p, v, q);
  t_imu_ = t_s;
  first_imu_ = true;
  publish();
}

void Navigator::imu(double t_s, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
  double dt = t_s - t_imu_;
  if (first_imu_ || !(dt > 0.0)) dt = 1.0 / p_.imu_rate_hz;
  first_imu_ = false;
  ekf_.predict(ekf_.time_s() + dt, gyro, accel);
  t_imu_ = t_s;
  publish();
}

void Navigator::magnetometer(const Eigen::Vector3d& mag_body) {
  ekf_.correct_magnetometer(mag_body);
  publish();
}

void Navigator::gps(double t_sample_s, const GpsFix& fix) {
  const double t = on_ekf_clock(t_sample_s);
  ekf_.correct_gps_position(t, fix.p_xy_local);
  ekf_.correct_gps_velocity(t, fix.v_xy_local);
  if (fix.has_altitude) ekf_.correct_gps_altitude(t, fix.z_local);
  publish();
}

void Navigator::sonar(double t_sample_s, double range_m) {
  ekf_.correct_sonar(on_ekf_clock(t_sample_s), range_m);
  publish();
}

void Navigator::stationary(const Eigen::Vector3d& p, double sp, double sv) {
  ekf_.correct_stationary(p, sp, sv);
  publish();
}

void Navigator::publish() noexcept {
  state_.t_s = t_imu_;
  state_.p_local = ekf_.p_local();
  state_.v_local = ekf_.v_local();
  state_.q_local_body = ekf_.q_local_body();
  state_.w_body = ekf_.w_body();
  state_.accel_bias_body = ekf_.accel_bias();
  state_.gyro_bias_body = ekf_.gyro_bias();
  state_.covariance_diag = ekf_.P().diagonal();
}

}  // namespace quadgnc::nav
