// Embedded Model Control in the closed loop: hover at a target
// with a constant 0.5 N horizontal wind force and a 10 % mass error. The
// same loop flies with disturbance estimation on and off; the numbers are
// checked against Newton's law, not against recorded answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "quadgnc/flight/flight.hpp"
#include "thesis_configs.hpp"

namespace quadgnc::flight {
namespace {

constexpr double kWind_N = 0.5;
constexpr double kMassError = 0.1;

FlightConfig hover_wind(bool emc) {
  FlightConfig c = testing::hold_hover("hover-wind", Eigen::Vector3d(1.0, -2.0, 3.0), 20.0);
  c.disturbances.constant_force_local_N = Eigen::Vector3d(kWind_N, 0.0, 0.0);
  c.model_errors.mass_error = kMassError;
  c.control.emc.enabled = emc;
  return c;
}

using testing::worst_error_after;

TEST(EmcFlight, HoverWithWindAndMassErrorOnVersusOff) {
  const FlightResult on = fly(hover_wind(true));
  const FlightResult off = fly(hover_wind(false));
  ASSERT_EQ(on.summary.status, "ok");
  ASSERT_EQ(off.summary.status, "ok");
  EXPECT_TRUE(on.summary.disturbance_estimation);
  EXPECT_FALSE(off.summary.disturbance_estimation);

  const double e_on = worst_error_after(on, 12.0);
  const double e_off = worst_error_after(off, 12.0);
  // PD alone, steady state (nominal m, true m_t = 1.1 m, Kp = wn^2 = 1.44):
  // vertical m (g + Kp e_z) = m_t g  -> e_z = 0.1 g / Kp = 0.681 m;
  // horizontal m Kp e_x = F           -> e_x = F / (m Kp)  = 0.233 m.
  const model::VehicleConfig v;
  const double kp = 1.44;
  const double ez = kMassError * v.gravity_mps2 / kp;
  const double ex = kWind_N / (v.mass_kg * kp);
  const Eigen::Vector3d err_off = off.samples.back().p_local - off.target_m;
  EXPECT_NEAR(err_off.z(), -ez, 0.02 * ez);  // sags below the target
  EXPECT_NEAR(err_off.x(), ex, 0.02 * ex);   // blown downwind
  EXPECT_NEAR(e_off, std::hypot(ex, ez), 0.02);
  // EMC: below 3 cm (the brief) -- in fact far below.
  EXPECT_LT(e_on, 0.03);
  EXPECT_LT(e_on, 0.01 * e_off);
  ::testing::Test::RecordProperty("steady_error_emc_on_m", std::to_string(e_on));
  ::testing::Test::RecordProperty("steady_error_emc_off_m", std::to_string(e_off));
  std::printf("steady-state |p - target| over t >= 12 s: EMC on %.3g m, off %.3f m\n", e_on, e_off);
}

TEST(EmcFlight, EstimatorIsDesignedForThePhysicsStep) {
  // The noise estimators are discretised and pole-placed at the physics
  // step, so the rejection does not depend on the rate.
  for (double rate : {100.0, 2000.0}) {
    FlightConfig c = hover_wind(true);
    c.simulation.physics_rate_hz = rate;
    const FlightResult r = fly(c);
    EXPECT_LT(worst_error_after(r, 12.0), 0.03) << rate << " Hz";
  }
}

TEST(EmcFlight, DisturbanceEstimateConvergesToNewton) {
  // In steady hover the true acceleration is zero: the thrust balances weight
  // and wind on the TRUE vehicle, f b3 = m_t g e_z - F. The embedded model is
  // fed f b3 / m (nominal), so D = a_true - (f b3 / m - g e_z) is
  //   D_x = F_x / m,   D_z = g (1 - m_t / m) = -0.1 g.
  const FlightResult r = fly(hover_wind(true));
  const model::VehicleConfig v;
  const Eigen::Vector3d d_true(kWind_N / v.mass_kg, 0.0, -kMassError * v.gravity_mps2);
  const Eigen::Vector3d d = r.summary.final_disturbance_accel_local_mps2;
  EXPECT_LT((d - d_true).norm(), 0.005) << d.transpose() << " vs " << d_true.transpose();
  // Converged early: within 2 % of |D| from t = 8 s on.
  for (const auto& s : r.samples) {
    if (s.t_s >= 8.0) {
      EXPECT_LT((s.disturbance_accel_local_mps2 - d_true).norm(), 0.02 * d_true.norm())
          << "t " << s.t_s;
    }
  }
  // And the yaw channel sees no torque disturbance here.
  EXPECT_LT(std::abs(r.summary.final_disturbance_yaw_torque_Nm), 1e-4);
}

TEST(EmcFlight, YawTorqueDisturbanceIsRejected) {
  // Constant 0.01 N m yaw torque with a 10 % inertia error. Without EMC the
  // yaw PD (tau = -Kq psi / 2, Kq = 2 I_zz wn^2) settles at
  // psi_e = 2 tau_d / Kq = tau_d / (I_zz wn^2). With EMC the steady torque
  // command is -tau_d, so I_zz,nom D_psi = tau_d whatever the true inertia.
  auto cfg = [](bool emc) {
    FlightConfig c = hover_wind(emc);
    c.disturbances.constant_force_local_N.setZero();
    c.disturbances.constant_torque_body_Nm = Eigen::Vector3d(0.0, 0.0, 0.01);
    c.model_errors = {0.0, 0.1};
    return c;
  };
  const FlightResult on = fly(cfg(true));
  const FlightResult off = fly(cfg(false));
  const model::VehicleConfig v;
  const double psi_e = 0.01 / (v.inertia_kgm2(2, 2) * 16.0);  // wn_yaw = 4 rad/s
  const double yaw_off = off.samples.back().yaw_deg * std::numbers::pi / 180.0;
  const double yaw_on = on.samples.back().yaw_deg * std::numbers::pi / 180.0;
  EXPECT_NEAR(yaw_off, psi_e, 0.03 * psi_e);
  EXPECT_LT(std::abs(yaw_on), 0.01 * std::abs(yaw_off));
  EXPECT_NEAR(on.summary.final_disturbance_yaw_torque_Nm, 0.01, 2e-4);
}

}  // namespace
}  // namespace quadgnc::flight
