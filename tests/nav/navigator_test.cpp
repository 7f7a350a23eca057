#include "quadgnc/nav/navigator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "nav/synthetic_flight.hpp"
#include "quadgnc/error.hpp"
#include "support/allocation_counter.hpp"

namespace qn = quadgnc::nav;
namespace qt = quadgnc::test;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Quaterniond attitude(double roll, double pitch, double yaw) {
  return Quaterniond(Eigen::AngleAxisd(roll, Vector3d::UnitX()) *
                     Eigen::AngleAxisd(pitch, Vector3d::UnitY()) *
                     Eigen::AngleAxisd(yaw, Vector3d::UnitZ()));
}

// Chi-square quantile (Wilson-Hilferty; within 1 % for k > 20) for z standard normal.
double chi2_quantile(double k, double z) {
  const double c = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - c + z * std::sqrt(c), 3);
}

}  // namespace

// A static vehicle, sensors with biases and noise: the gyro bias and the
// vertical accelerometer bias converge to the true ones, the attitude error is
// the accelerometer's horizontal bias seen as a tilt (|b_h| / g, 0.37 deg
// here: indistinguishable while static) plus a small residue, and the GPS
// innovations are consistent with their covariance.
TEST(Navigator, StaticVehicleConverges) {
  const Quaterniond q_true = attitude(0.05, -0.03, 0.8);
  qt::SyntheticSensors s;
  qt::SyntheticFlight flight(qt::static_pose(Vector3d(0, 0, 1), q_true), s, 42);
  qn::Navigator nav;
  nav.reset(0.0, Vector3d(0, 0, 1), Vector3d::Zero(), attitude(0.06, -0.04, 0.7));  // 6 deg off
  double max_att_late = 0, max_pos_late = 0;
  flight.run(nav, 0.0, 60.0, [&](double t, const qt::Truth& x, qn::Navigator& n) {
    if (t > 40.0) {
      max_att_late = std::max(max_att_late, qt::attitude_error(n.state().q_local_body, x.q));
      max_pos_late = std::max(max_pos_late, (n.state().p_local - x.p).norm());
    }
  });
  const qn::NavState& e = nav.state();
  const double b_h = s.accel_bias.head<2>().norm() / 9.81;
  std::printf(
      "gyro bias err %.2e rad/s, az bias err %.2e, att err %.3f deg (b_h/g %.3f), pos %.3f\n",
      (e.gyro_bias_body - s.gyro_bias).norm(), std::abs(e.accel_bias_body.z() - s.accel_bias.z()),
      max_att_late / kDeg, b_h / kDeg, max_pos_late);
  EXPECT_LT((e.gyro_bias_body - s.gyro_bias).norm(), 5e-4);  // 4 % of the 0.014 rad/s bias
  EXPECT_NEAR(e.accel_bias_body.z(), s.accel_bias.z(), 0.01);
  // What is observable while static: the accelerometer's prediction (tilted
  // gravity plus bias) matches the true specific force plus bias.
  const Vector3d f_pred = e.q_local_body.conjugate() * Vector3d(0, 0, 9.81) + e.accel_bias_body;
  const Vector3d f_true = q_true.conjugate() * Vector3d(0, 0, 9.81) + s.accel_bias;
  std::printf("accel prediction error %.4f m/s^2\n", (f_pred - f_true).norm());
  EXPECT_LT((f_pred - f_true).norm(), 0.04);  // 0.23 deg of tilt; measured 0.024
  // The split between tilt and horizontal bias is set by their priors: the
  // attitude error is within |b_h| / g plus half a degree.
  EXPECT_LT(max_att_late, b_h + 0.5 * kDeg);
  EXPECT_LT(max_pos_late, 0.5);  // GPS 1 m white noise, averaged

  const auto& gp = nav.ekf().stats(qn::Correction::kGpsPosition);
  const auto& gv = nav.ekf().stats(qn::Correction::kGpsVelocity);
  ASSERT_GT(gp.accepted, 250);
  // Sum of N NIS ~ chi2(2N): the 0.1 % / 99.9 % quantiles (z = -+3.09).
  for (const auto* st : {&gp, &gv}) {
    const double k = 2.0 * st->accepted;
    std::printf("mean NIS %.3f over %d\n", st->sum_nis / st->accepted, st->accepted);
    EXPECT_GT(st->sum_nis, chi2_quantile(k, -3.09));
    EXPECT_LT(st->sum_nis, chi2_quantile(k, 3.09));
    EXPECT_LE(st->rejected, 2);
  }
}

// Static alignment (TRIAD) is exact on exact measurements, and the EKF
// removes the error it makes from noisy, biased ones (a few degrees) while parked.
TEST(Navigator, AlignsStatically) {
  const Quaterniond q_true = attitude(0.2, 0.1, -1.0);
  const Vector3d field(22.8, -1.2, -41.1);
  const Vector3d f = q_true.conjugate() * Vector3d(0, 0, 9.81);
  const Vector3d m = q_true.conjugate() * field;
  EXPECT_LT(qt::attitude_error(qn::align_static(f, m, field), q_true), 1e-9);

  qt::SyntheticSensors s;
  qt::SyntheticFlight flight(qt::static_pose(Vector3d(0, 0, 1), q_true), s, 3);
  const Quaterniond q0 = qn::align_static(f + Vector3d(0.3, -0.3, 0), m + Vector3d(1, 1, 0), field);
  const double err0 = qt::attitude_error(q0, q_true);
  ASSERT_GT(err0, 2 * kDeg);
  qn::Navigator nav;
  nav.reset(0.0, Vector3d(0, 0, 1), Vector3d::Zero(), q0);
  flight.run(nav, 0.0, 10.0, {});
  const double err = qt::attitude_error(nav.state().q_local_body, q_true);
  std::printf("align: %.2f deg -> %.3f deg\n", err0 / kDeg, err / kDeg);
  EXPECT_LT(err, 1.2 * kDeg);  // the tilt / horizontal-bias split, see StaticVehicleConverges
}

// After 10 s parked (alignment), a 3 m circle at 0.31 rad/s (0.94 m/s, 0.3
// m/s^2, 1.7 deg tilt) with the heading turning at 0.1 rad/s; noisy sensors
// with biases, GPS 5 Hz 1 m.
TEST(Navigator, TracksACircle) {
  qt::SyntheticSensors s;
  const auto traj = qt::circle(3.0, 2 * 3.14159265358979 / 20.0, 2.0, 0.1, 10.0);
  qt::SyntheticFlight flight(traj, s, 7);
  qn::Navigator nav;
  const qt::Truth x0 = traj(0.0);
  nav.reset(0.0, x0.p, x0.v, x0.q);
  double sum_p2 = 0, max_att = 0, max_v = 0;
  int n = 0;
  flight.run(nav, 0.0, 90.0, [&](double t, const qt::Truth& x, qn::Navigator& nv) {
    if (t < 30.0) return;
    sum_p2 += (nv.state().p_local - x.p).squaredNorm();
    max_att = std::max(max_att, qt::attitude_error(nv.state().q_local_body, x.q));
    max_v = std::max(max_v, (nv.state().v_local - x.v).norm());
    ++n;
  });
  const double rms_p = std::sqrt(sum_p2 / n);
  std::printf("circle: pos rms %.3f m, vel max %.3f, att max %.3f deg\n", rms_p, max_v,
              max_att / kDeg);
  EXPECT_LT(rms_p, 0.5);
  EXPECT_LT(max_v, 0.2);
  EXPECT_LT(max_att, 1.0 * kDeg);
}

// Latency: exact sensors, the GPS delayed 0.15 s. Aligning the fix with the
// state at its sample time keeps the error at the centimetre level; a filter
// that took the fix as current would lag by ~v * 0.15 s.
TEST(Navigator, DelayedGpsIsAlignedWithItsSampleTime) {
  auto run = [](bool stamped) {
    qt::SyntheticSensors s;
    s.gyro_noise = s.accel_noise = s.mag_noise = 0;
    s.gyro_bias.setZero();
    s.accel_bias.setZero();
    s.gps_pos_noise = 0.01;
    s.gps_vel_noise = 0.01;
    s.stamp_gps = stamped;
    const auto traj = qt::circle(3.0, 0.5, 2.0, 0.0, 6.0);  // 1.5 m/s after 6 s parked
    qt::SyntheticFlight flight(traj, s, 11);
    qn::NavigatorConfig p;
    p.ekf.gps_position_std_m = 0.01;
    p.ekf.gps_velocity_std_mps = 0.01;
    p.ekf.gps_max_position_gain = 1.0;  // the re-acquisition caps are for a metre-class GPS
    p.ekf.gps_max_velocity_gain = 1.0;
    qn::Navigator nav(p);
    const qt::Truth x0 = traj(0.0);
    nav.reset(0.0, x0.p, x0.v, x0.q);
    double max_err = 0;
    flight.run(nav, 0.0, 40.0, [&](double t, const qt::Truth& x, qn::Navigator& nv) {
      if (t > 20.0) max_err = std::max(max_err, (nv.state().p_local - x.p).head<2>().norm());
    });
    return max_err;
  };
  const double aligned = run(true), naive = run(false);
  std::printf("latency: aligned %.4f m, naive %.4f m\n", aligned, naive);
  EXPECT_LT(aligned, 0.03);
  EXPECT_GT(naive, 5 * aligned);
}

// An outlier (a 30 m GPS jump) is rejected by the chi-square gate and does not move the estimate.
TEST(Navigator, GatesAnOutlier) {
  qt::SyntheticSensors s;
  qt::SyntheticFlight flight(qt::static_pose(Vector3d(0, 0, 1), Quaterniond::Identity()), s, 5);
  qn::Navigator nav;
  nav.reset(0.0, Vector3d(0, 0, 1), Vector3d::Zero(), Quaterniond::Identity());
  flight.run(nav, 0.0, 20.0, {});
  const auto before = nav.ekf().stats(qn::Correction::kGpsPosition);
  // The same fix with a position that agrees with the estimate, as a reference
  // for what the (valid) velocity part does.
  qn::Navigator reference = nav;
  qn::GpsFix fix;
  fix.has_altitude = false;
  fix.p_xy_local = nav.state().p_local.head<2>();
  reference.gps(nav.state().t_s, fix);
  fix.p_xy_local += Eigen::Vector2d(30.0, -30.0);
  nav.gps(nav.state().t_s, fix);
  const auto after = nav.ekf().stats(qn::Correction::kGpsPosition);
  EXPECT_EQ(after.rejected, before.rejected + 1);
  EXPECT_GT(after.last_nis, 100.0);
  // (The reference's zero-innovation position update changed its covariance,
  // hence its velocity gain, slightly: 1 mm against a 42 m outlier.)
  EXPECT_LT((nav.state().p_local - reference.state().p_local).norm(), 1e-3);
}

// A GPS dropout: the horizontal covariance grows (predict only), the error
// stays bounded by it, and the first fixes after it correct without a jump
// beyond the accumulated drift.
TEST(Navigator, GpsDropoutGrowsTheCovarianceAndRecovers) {
  qt::SyntheticSensors s;
  const auto traj = qt::static_pose(Vector3d(0, 0, 1), attitude(0.02, 0.01, 0.3));
  qt::SyntheticFlight flight(traj, s, 9);
  qn::Navigator nav;
  nav.reset(0.0, Vector3d(0, 0, 1), Vector3d::Zero(), attitude(0.02, 0.01, 0.3));
  double var_at_start = 0, var_at_end = 0, max_step_after = 0, drift = 0, max_step_before = 0;
  Vector3d err_at_start = Vector3d::Zero();
  bool monotone = true;
  double last_var = 0;
  Vector3d last_p = Vector3d::Zero();
  flight.run(
      nav, 0.0, 40.0,
      [&](double t, const qt::Truth& x, qn::Navigator& nv) {
        const double var = nv.state().covariance_diag(0);
        if (t > 19.9995 && t < 20.0005) {
          var_at_start = var;
          err_at_start = nv.state().p_local - x.p;
        }
        if (t > 20.2 && t < 25.15) {
          monotone = monotone && var >= last_var;
          var_at_end = var;
          drift = std::max(drift, (nv.state().p_local - x.p - err_at_start).head<2>().norm());
        }
        if (t > 10.0 && t < 20.0) {
          max_step_before = std::max(max_step_before, (nv.state().p_local - last_p).norm());
        }
        if (t > 25.15 && t < 32.0) {
          max_step_after = std::max(max_step_after, (nv.state().p_local - last_p).norm());
        }
        last_var = var;
        last_p = nv.state().p_local;
      },
      [](double t_sample) { return t_sample < 20.0 || t_sample >= 25.0; });
  std::printf("dropout: var %.2e -> %.2e, drift %.3f m, max step before %.4f after %.4f m\n",
              var_at_start, var_at_end, drift, max_step_before, max_step_after);
  EXPECT_TRUE(monotone);
  EXPECT_GT(var_at_end, 1.5 * var_at_start);
  EXPECT_LT(drift, 0.5);
  // No jump: the largest per-sample change after the GPS returns is of the
  // order of the normal per-fix correction with the GPS in use.
  EXPECT_LT(max_step_after, 2.0 * max_step_before);
}

// On the pad, below the sonar's minimum range: zero-velocity updates alone
// observe the vertical accelerometer bias and hold the position.
TEST(Navigator, StationaryAlignmentObservesTheVerticalAccelBias) {
  qt::SyntheticSensors s;
  s.gps_on = false;
  s.sonar_on = false;
  const Quaterniond q = attitude(0.01, -0.02, 0.4);
  qt::SyntheticFlight flight(qt::static_pose(Vector3d::Zero(), q), s, 21);
  qn::Navigator nav;
  nav.reset(0.0, Vector3d::Zero(), Vector3d::Zero(), q);
  int k = 0;
  flight.run(nav, 0.0, 5.0, [&](double, const qt::Truth&, qn::Navigator& n) {
    if (++k % 10 == 0) n.stationary(Vector3d::Zero());
  });
  std::printf("stationary: b_az error %.4f, |p| %.4f\n",
              nav.state().accel_bias_body.z() - s.accel_bias.z(), nav.state().p_local.norm());
  EXPECT_NEAR(nav.state().accel_bias_body.z(), s.accel_bias.z(), 0.005);
  EXPECT_LT(nav.state().p_local.norm(), 0.01);
  EXPECT_LT(nav.state().v_local.norm(), 0.01);
}

TEST(Navigator, StepsAllocateNothing) {
  qt::SyntheticSensors s;
  qt::SyntheticFlight flight(qt::circle(3.0, 0.3, 2.0, 0.1), s, 1);
  qn::Navigator nav;
  nav.reset(0.0, Vector3d(3, 0, 2), Vector3d::Zero(), Quaterniond::Identity());
  flight.run(nav, 0.0, 1.0, {});  // warm up (the std::function calls are the test's)
  quadgnc::test::AllocationScope scope;
  for (int k = 1; k <= 1000; ++k) {
    const double t = 1.0 + k * 1e-3;
    nav.imu(t, Vector3d(0.01, 0, 0), Vector3d(0, 0, 9.81));
    if (k % 13 == 0) nav.magnetometer(Vector3d(0.5, 0, -0.8));
    if (k % 50 == 0) nav.sonar(t - 0.05, 2.0);
    if (k % 200 == 0) nav.gps(t - 0.15, qn::GpsFix{});
    if (k % 10 == 0) nav.stationary(Vector3d(3, 0, 2));
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST(Navigator, BadParamsNameTheField) {
  qn::NavigatorConfig p;
  p.ekf.gyro_noise_density_radps_per_sqrt_hz = 0;
  try {
    qn::Navigator nav(p);
    ADD_FAILURE();
  } catch (const quadgnc::InputError& e) {
    EXPECT_EQ(e.field(), "navigation.gyro_noise_density_radps_per_sqrt_hz");
  }
  p = {};
  p.ekf.gps_position_std_m = -1;
  EXPECT_THROW(qn::Navigator{p}, quadgnc::InputError);
}
