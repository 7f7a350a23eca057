// The flight loop as an object: step() flies one guidance sample and, after
// the first (where the polynomial guidance plans), allocates nothing: with
// sensors and navigation, and with the TBVP's solves; a flight is deterministic
// (the same records to the bit, timings aside); fly() is FlightLoop::run().
#include "quadgnc/flight/flight_loop.hpp"

#include <gtest/gtest.h>

#include "quadgnc/world/obstacle_map.hpp"
#include "support/allocation_counter.hpp"
#include "thesis_configs.hpp"

namespace quadgnc::flight {
namespace {

using testing::hold_hover;
using testing::thesis_tbvp;

/// The polynomial guidance of the thesis (7.1): departs at 0 s.
FlightConfig thesis_polynomial() {
  FlightConfig c;
  c.name = "thesis-polynomial";
  c.simulation.duration_s = 12.0;
  c.target.given = true;
  c.target.position_m = Eigen::Vector3d(10.0, 10.0, 10.0);
  c.guidance.method = GuidanceMethod::kPolynomial;
  return c;
}

/// Hover on the navigator's estimate: sensors, navigator and the pad
/// alignment all run.
FlightConfig hover_on_estimate() {
  FlightConfig c = hold_hover("hover-estimated", Eigen::Vector3d(1, -2, 3), 6.0);
  c.sensors = sim::SensorSuiteConfig{};
  return c;
}

/// Every field of two records but the wall-clock solve time.
void expect_same_record(const SampleRecord& a, const SampleRecord& b) {
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_EQ(a.p_local, b.p_local);
  EXPECT_EQ(a.v_local, b.v_local);
  EXPECT_EQ(a.a_local, b.a_local);
  EXPECT_EQ(a.p_ref_local, b.p_ref_local);
  EXPECT_EQ(a.v_ref_local, b.v_ref_local);
  EXPECT_EQ(a.a_ref_local, b.a_ref_local);
  EXPECT_EQ(a.roll_deg, b.roll_deg);
  EXPECT_EQ(a.pitch_deg, b.pitch_deg);
  EXPECT_EQ(a.yaw_deg, b.yaw_deg);
  EXPECT_EQ(a.thrust_N, b.thrust_N);
  EXPECT_EQ(a.torque_body_Nm, b.torque_body_Nm);
  EXPECT_EQ(a.rotor_force_N, b.rotor_force_N);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.horizon, b.horizon);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.saturated, b.saturated);
  EXPECT_EQ(a.disturbance_accel_local_mps2, b.disturbance_accel_local_mps2);
  EXPECT_EQ(a.p_est_local, b.p_est_local);
  EXPECT_EQ(a.v_est_local, b.v_est_local);
  EXPECT_EQ(a.nav_attitude_error_deg, b.nav_attitude_error_deg);
}

TEST(FlightLoop, StepsOneGuidanceSampleAtATimeAndStopsAfterTheFinalState) {
  const FlightConfig c = hold_hover("hold", Eigen::Vector3d(0, 0, 1), 1.0);
  FlightLoop loop(c);
  EXPECT_TRUE(loop.samples().empty());
  int flown = 0;
  while (loop.step()) {
    ++flown;
    ASSERT_EQ(loop.samples().size(), static_cast<std::size_t>(flown));
    EXPECT_NEAR(loop.time_s(), flown * c.simulation.sample_time_s, 1e-9);
  }
  EXPECT_EQ(flown, 10);                   // 1 s at Ts = 0.1 s
  EXPECT_EQ(loop.samples().size(), 11u);  // and the final state
  EXPECT_FALSE(loop.step());              // spent: nothing more is flown
  EXPECT_EQ(loop.samples().size(), 11u);
  const FlightResult r = loop.finish();
  EXPECT_EQ(r.summary.steps, 11);
  EXPECT_EQ(r.summary.status, "ok");
}

// The thesis TBVP around a pillar: obstacle rows, successions, the plan
// check and the clearance at every physics step.
FlightConfig tbvp_pillar() {
  FlightConfig c = thesis_tbvp();
  c.name = "tbvp-pillar";
  c.obstacles.obstacles.push_back(
      world::make_cylinder({5.0, 5.0}, 1.0, 0.0, world::kInf, "obstacles[0]"));
  return c;
}

TEST(FlightLoop, StepAllocatesNothingAfterTheFirstSample) {
  for (const FlightConfig& c :
       {thesis_polynomial(), hover_on_estimate(), thesis_tbvp(), tbvp_pillar()}) {
    SCOPED_TRACE(c.name);
    FlightLoop loop(c);
    ASSERT_TRUE(loop.step());  // t = 0: the polynomial plan is made here
    test::AllocationScope scope;
    int flown = 1;
    while (loop.step()) ++flown;
    EXPECT_EQ(scope.count(), 0u);
    EXPECT_GT(flown, 50);
  }
}

TEST(FlightLoop, FlightsAreDeterministicAndFlyIsRun) {
  for (const FlightConfig& c : {thesis_tbvp(), hover_on_estimate()}) {
    SCOPED_TRACE(c.name);
    const FlightResult a = fly(c);
    const FlightResult b = FlightLoop(c).run();
    ASSERT_EQ(a.samples.size(), b.samples.size());
    for (std::size_t i = 0; i < a.samples.size(); ++i) {
      SCOPED_TRACE(i);
      expect_same_record(a.samples[i], b.samples[i]);
    }
    EXPECT_EQ(a.summary.final_position_error_m, b.summary.final_position_error_m);
    EXPECT_EQ(a.summary.max_tilt_deg, b.summary.max_tilt_deg);
    EXPECT_EQ(a.summary.max_bound_violation, b.summary.max_bound_violation);
    EXPECT_EQ(a.summary.nav_position_error_rms_m, b.summary.nav_position_error_rms_m);
    EXPECT_EQ(a.summary.solve_time.count, b.summary.solve_time.count);
  }
}

}  // namespace
}  // namespace quadgnc::flight
