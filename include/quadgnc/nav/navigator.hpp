#pragma once
// The navigator: the flight layer's entry point into navigation. It holds the
// INS/GPS error-state EKF (nav/ins_ekf.hpp) and hands it each sensor sample
// as it is delivered:
//
//   Navigator nav(NavigatorConfig{});
//   nav.reset(t0, p0, v0, align_static(accel, mag, field));   // on the pad
//   every IMU sample:       nav.imu(t, gyro_body, accel_body);
//   a magnetometer sample:  nav.magnetometer(m_body);
//   a GPS fix sampled at t_s:    nav.gps(t_s, fix);
//   a sonar range sampled at t_s: nav.sonar(t_s, range_m);
//   const NavState& x = nav.state();
//
// The IMU's own latency (~2 ms) is not compensated: the estimate lags by it.
// Units: SI; the magnetometer in any unit (its direction is used).
// Allocation-free after construction.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "quadgnc/model/rigid_body_state.hpp"
#include "quadgnc/nav/ins_ekf.hpp"

namespace quadgnc::nav {

struct NavigatorConfig {
  InsEkfConfig ekf;
  /// IMU period assumed for the first sample after reset (s).
  double imu_rate_hz = 1000.0;
  void validate() const;
};

/// The estimate: the vehicle's rigid-body state (w_body: the gyro minus its
/// estimated bias), which guidance and control take as it is, and what the
/// filter knows besides.
struct NavState : model::RigidBodyState {
  double t_s = 0.0;
  Eigen::Vector3d accel_bias_body = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_body = Eigen::Vector3d::Zero();
  /// Error-state variances: p(3) m^2, v(3), attitude(3) rad^2 (body), b_a(3), b_g(3).
  Vector15d covariance_diag = Vector15d::Zero();
};

struct GpsFix {
  Eigen::Vector2d p_xy_local = Eigen::Vector2d::Zero();
  Eigen::Vector2d v_xy_local = Eigen::Vector2d::Zero();
  double z_local = 0.0;
  bool has_altitude = true;
};

/// Static alignment (TRIAD): the attitude whose body axes see "up" along the
/// specific force and the Earth field's horizontal part along the measured
/// field's. Exact for exact measurements of a vehicle at rest.
[[nodiscard]] Eigen::Quaterniond align_static(const Eigen::Vector3d& accel_body,
                                              const Eigen::Vector3d& mag_body,
                                              const Eigen::Vector3d& field_local);

class Navigator {
 public:
  explicit Navigator(const NavigatorConfig& params = {});
  void reset(double t_s, const Eigen::Vector3d& p_local, const Eigen::Vector3d& v_local,
             const Eigen::Quaterniond& q_local_body);

  void imu(double t_s, const Eigen::Vector3d& gyro_body, const Eigen::Vector3d& accel_body);
  void magnetometer(const Eigen::Vector3d& mag_body);
  void gps(double t_sample_s, const GpsFix& fix);
  void sonar(double t_sample_s, double range_m);
  /// The vehicle is held at rest at p_local (pre-flight alignment on the pad).
  void stationary(const Eigen::Vector3d& p_local, double position_std_m = 0.01,
                  double velocity_std_mps = 0.01);

  [[nodiscard]] const NavState& state() const noexcept { return state_; }
  [[nodiscard]] const InsEkf& ekf() const noexcept { return ekf_; }

 private:
  void publish() noexcept;
  /// A sensor's sample time on the EKF clock (which starts with the nominal period).
  [[nodiscard]] double on_ekf_clock(double t_s) const noexcept {
    return t_s - t_imu_ + ekf_.time_s();
  }

  NavigatorConfig p_;
  InsEkf ekf_;
  NavState state_;
  double t_imu_ = 0.0;
  bool first_imu_ = true;
};

}  // namespace quadgnc::nav
