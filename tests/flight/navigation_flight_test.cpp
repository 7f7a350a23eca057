// Flights on estimated states: the sensors (sim/sensors.hpp) feed the
// navigator (nav/navigator.hpp) and the guidance and the controller see only
// its estimate.
#include <gtest/gtest.h>

#include <cstdio>

#include "quadgnc/error.hpp"
#include "quadgnc/flight/flight.hpp"
#include "thesis_configs.hpp"

namespace quadgnc::flight {
namespace {

using testing::thesis_tbvp;

/// An RTK-class GPS (u-blox ZED-F9P class: 1-2 cm, 0.02 m/s): a 10 cm arrival
/// needs a centimetre-class position fix; the default standalone GPS (1 m)
/// arrives within ~0.4 m (measured; docs/navigation.md).
sim::SensorSuiteConfig rtk_sensors() {
  sim::SensorSuiteConfig s;
  s.gps.position_noise_m = 0.02;
  s.gps.velocity_noise_mps = 0.02;
  s.gps.altitude_noise_m = 0.03;
  return s;
}

void use_rtk(FlightConfig& c) {
  c.sensors = rtk_sensors();
  c.navigation.params.ekf.gps_max_position_gain = 1.0;  // the caps are for a metre-class GPS
  c.navigation.params.ekf.gps_max_velocity_gain = 1.0;
}

FlightConfig hover(double duration_s) {
  FlightConfig c;
  c.name = "hover";
  c.simulation.duration_s = duration_s;
  c.initial.position_m = Eigen::Vector3d(1, -2, 3);
  c.target.given = true;
  c.target.position_m = c.initial.position_m;
  c.guidance.method = GuidanceMethod::kPolynomial;
  c.sensors = sim::SensorSuiteConfig{};
  return c;
}

void print(const char* what, const FlightResult& r) {
  const auto& s = r.summary;
  std::printf("%s: final %.3f m, nav p rms %.3f max %.3f, att rms %.3f max %.3f deg, status %s\n",
              what, s.final_position_error_m, s.nav_position_error_rms_m,
              s.nav_position_error_max_m, s.nav_attitude_error_rms_deg,
              s.nav_attitude_error_max_deg, s.status.c_str());
}

}  // namespace

TEST(NavigationFlight, ThesisTbvpOnEstimatedStatesArrivesWithinTenCentimetres) {
  FlightConfig c = thesis_tbvp();
  use_rtk(c);
  ASSERT_TRUE(c.flies_on_estimate());
  const FlightResult r = fly(c);
  print("tbvp estimated (rtk)", r);
  const FlightSummary& s = r.summary;
  EXPECT_EQ(s.navigation, "estimated");
  EXPECT_EQ(s.status, "ok");
  EXPECT_LT(s.final_position_error_m, 0.10);
  EXPECT_LT(r.samples.back().v_local.norm(), 0.1);
  EXPECT_GE(s.min_altitude_m, 0.0);
  // The estimate really differs from the truth (the loop did not see the truth).
  EXPECT_GT(s.nav_position_error_max_m, 1e-3);
  EXPECT_LT(s.nav_position_error_max_m, 0.10);
  EXPECT_LT(s.nav_attitude_error_max_deg,
            3.0);  // mostly the magnetometer's hard-iron heading error
}

TEST(NavigationFlight, TruthModeIgnoresTheSensors) {
  FlightConfig c = thesis_tbvp();
  use_rtk(c);
  c.navigation.mode = NavigationMode::kTruth;
  const FlightResult with_sensors = fly(c);
  const FlightResult plain = fly(thesis_tbvp());
  EXPECT_EQ(with_sensors.summary.navigation, "truth");
  EXPECT_TRUE(with_sensors.summary.sensors);
  // The sensors only observe: the flight is the truth-state one to the bit.
  EXPECT_EQ(with_sensors.samples.back().p_local, plain.samples.back().p_local);
  EXPECT_GT(with_sensors.summary.nav_position_error_max_m, 0.0);
}

// Hover on the default (standalone, 1 m) GPS with a 5 s GPS dropout from
// 20 s: the vehicle, flying on the estimate, drifts by less than 1 m while
// the GPS is out (measured 0.73 m: the velocity error at the loss, ~0.03
// m/s, and the tilt/accelerometer-bias residue, ~0.02 m/s^2, over 5 s), and the estimate recovers
// without a jump when it returns (the largest per-sample change stays of the order of the normal
// per-sample wander with the GPS in use).
TEST(NavigationFlight, GpsDropoutDuringHover) {
  FlightConfig c = hover(40.0);
  c.sensors->faults_of(sim::SensorId::kGps).add_dropout(20.0, 5.0);
  const FlightResult r = fly(c);
  print("hover gps dropout", r);
  ASSERT_EQ(r.summary.status, "ok");
  const Eigen::Vector3d target = c.target.position_m;
  Eigen::Vector3d p_at_loss = Eigen::Vector3d::Zero(), last = Eigen::Vector3d::Zero();
  double drift = 0, step_before = 0, step_after = 0, err_before = 0;
  for (const auto& rec : r.samples) {
    const double step = (rec.p_est_local - last).norm();
    last = rec.p_est_local;
    if (rec.t_s > 10.0 && rec.t_s < 20.0) {
      step_before = std::max(step_before, step);
      err_before = std::max(err_before, (rec.p_local - target).norm());
    }
    if (std::abs(rec.t_s - 20.0) < 1e-9) p_at_loss = rec.p_local;
    if (rec.t_s > 20.0 && rec.t_s <= 25.2)
      drift = std::max(drift, (rec.p_local - p_at_loss).norm());
    if (rec.t_s > 25.1 && rec.t_s < 35.0) step_after = std::max(step_after, step);
  }
  std::printf(
      "dropout: hover error before %.3f m, drift in the gap %.3f m, estimate step before "
      "%.3f after %.3f m\n",
      err_before, drift, step_before, step_after);
  EXPECT_LT(drift, 1.0);
  EXPECT_LT(step_after, 2.0 * step_before + 0.02);
}

TEST(NavigationFlight, NoSensorsFliesOnTruth) {
  const FlightResult r = fly(thesis_tbvp());
  EXPECT_EQ(r.summary.navigation, "truth");
  EXPECT_FALSE(r.summary.sensors);
  EXPECT_EQ(r.summary.nav_position_error_max_m, 0.0);
  FlightConfig bad = thesis_tbvp();
  bad.navigation.mode = NavigationMode::kEstimated;
  EXPECT_THROW((void)fly(bad), InputError);
}

}  // namespace quadgnc::flight
