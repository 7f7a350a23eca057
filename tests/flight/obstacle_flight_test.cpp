// What the flight measures about obstacles and the geofence (flight.hpp,
// docs/outputs.md): the clearance of the true vehicle at the physics rate,
// the collisions and their time, the geofence breach, the path length, and
// the verdict a contact gives. The polynomial guidance is obstacle-blind, so
// a pillar on its straight line is hit where the plan says it is.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "quadgnc/flight/flight.hpp"
#include "quadgnc/guidance/polynomial_guidance.hpp"
#include "quadgnc/world/obstacle_map.hpp"
#include "thesis_configs.hpp"

namespace quadgnc::flight {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Polynomial guidance along x at 2 m: (0, 0, 2) -> (10, 0, 2), departing
/// at 1 s, arriving at 9 s.
FlightConfig straight_line() {
  FlightConfig c;
  c.name = "straight-line";
  c.simulation.duration_s = 11.0;
  c.initial.position_m = Eigen::Vector3d(0.0, 0.0, 2.0);
  c.target.given = true;
  c.target.position_m = Eigen::Vector3d(10.0, 0.0, 2.0);
  c.target.departure_time_s = 1.0;
  c.target.arrival_time_s = 9.0;
  c.guidance.method = GuidanceMethod::kPolynomial;
  return c;
}

/// The time the plan's x reaches x_m (the plan is monotone in x), by bisection.
double plan_crossing_time(const FlightConfig& c, double x_m) {
  guidance::PolynomialGuidance pg(polynomial_guidance_config(c));
  guidance::GuidanceInput in;
  in.t_s = c.target.departure_time_s;
  in.p_local = c.initial.position_m;
  const guidance::PolynomialPlan& plan = pg.make_plan(in);
  double lo = 0.0, hi = plan.duration_s();
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (plan.sample(mid).p_local.x() < x_m ? lo : hi) = mid;
  }
  return c.target.departure_time_s + 0.5 * (lo + hi);
}

int sample_with(const FlightResult& r, unsigned bit) {
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    if (r.samples[i].events & bit) return static_cast<int>(i);
  }
  return -1;
}

TEST(ObstacleFlight, EventNames) {
  EXPECT_EQ(event_names(kEventCollision | kEventGeofence), "collision;geofence");
  EXPECT_STREQ(to_string(Verdict::kCollided), "collided");
  EXPECT_EQ(verdict_from_name("collided"), Verdict::kCollided);
}

TEST(ObstacleFlight, WithoutObstaclesNothingIsMeasuredButThePath) {
  const FlightResult r = fly(straight_line());
  const FlightSummary& s = r.summary;
  EXPECT_EQ(s.verdict, Verdict::kArrived) << s.verdict_reason;
  EXPECT_EQ(s.min_clearance_m, kInf);
  EXPECT_EQ(s.collisions, 0);
  EXPECT_LT(s.collision_time_s, 0.0);
  EXPECT_EQ(s.geofence_violation_m, 0.0);
  EXPECT_EQ(s.obstacle_rows_max, 0);
  for (const auto& rec : r.samples) EXPECT_EQ(rec.clearance_m, kInf);
  // The straight 10 m, and a little for the controller's wobble.
  EXPECT_GT(s.path_length_m, 10.0 - 0.02);
  EXPECT_LT(s.path_length_m, 10.0 * 1.01);
}

TEST(ObstacleFlight, PolynomialThroughAPillarCollidesWhereThePlanMeetsIt) {
  FlightConfig c = straight_line();
  const double pillar_radius = 0.3;
  c.obstacles.obstacles.push_back(
      world::make_cylinder(Eigen::Vector2d(5.0, 0.0), pillar_radius, 0.0, kInf, "obstacles[0]"));
  const double body = c.vehicle.collision_radius_m();
  ASSERT_GT(body, 0.3);
  const FlightResult r = fly(c);
  const FlightSummary& s = r.summary;

  EXPECT_GE(s.collisions, 1);
  EXPECT_EQ(s.collisions, 1);  // through once: in, then out
  // Through the middle: the deepest contact is the two radii.
  EXPECT_LT(s.min_clearance_m, 0.0);
  EXPECT_NEAR(s.min_clearance_m, -(pillar_radius + body), 0.05);
  // Contact begins when the centre is pillar + body radius short of the axis.
  const double t_cross = plan_crossing_time(c, 5.0 - pillar_radius - body);
  EXPECT_NEAR(s.collision_time_s, t_cross, 0.05) << "plan crossing at " << t_cross << " s";
  // The verdict: collided at the contact, naming the pillar.
  EXPECT_EQ(s.verdict, Verdict::kCollided);
  EXPECT_DOUBLE_EQ(s.verdict_time_s, s.collision_time_s);
  EXPECT_DOUBLE_EQ(s.collided.t_s, s.collision_time_s);
  EXPECT_NE(s.verdict_reason.find("obstacles[0] (cylinder)"), std::string::npos)
      << s.verdict_reason;
  EXPECT_FALSE(s.geofence_breached.happened());
  EXPECT_EQ(s.geofence_violation_m, 0.0);
  // The event is on the sample that holds the contact time.
  const int k = sample_with(r, kEventCollision);
  ASSERT_GE(k, 0);
  EXPECT_LE(r.samples[k].t_s, s.collision_time_s);
  EXPECT_GT(r.samples[k].t_s + c.simulation.sample_time_s, s.collision_time_s);
  // The log's clearance is the physics-rate minimum of each sample.
  double least = kInf;
  for (const auto& rec : r.samples) least = std::min(least, rec.clearance_m);
  EXPECT_DOUBLE_EQ(least, s.min_clearance_m);
  EXPECT_LT(r.samples[k].clearance_m, 0.0);
  EXPECT_GT(r.samples.front().clearance_m, 4.0);
  // The pillar changes nothing of the flight itself (the polynomial is blind).
  EXPECT_GT(s.path_length_m, 10.0 - 0.02);
  EXPECT_LT(s.path_length_m, 10.0 * 1.01);
  EXPECT_LT(s.final_position_error_m, 0.1);
}

TEST(ObstacleFlight, ClearanceFarFromObstaclesIsTheAnalyticDistance) {
  // Hovering at (0, 0, 2): a pillar 5 m north, a sphere 4 m above, a box
  // turned 90 deg (still 2 m wide in y) 3 m west.
  FlightConfig c = testing::hold_hover("hover-obstacles", Eigen::Vector3d(0.0, 0.0, 2.0), 3.0);
  c.obstacles.obstacles.push_back(
      world::make_cylinder(Eigen::Vector2d(5.0, 0.0), 0.5, 0.0, kInf, "obstacles[0]"));
  c.obstacles.obstacles.push_back(
      world::make_sphere(Eigen::Vector3d(0.0, 0.0, 6.0), 1.0, "obstacles[1]"));
  c.obstacles.obstacles.push_back(world::make_box(
      Eigen::Vector3d(-1.0, 3.0, 0.0), Eigen::Vector3d(1.0, 5.0, 4.0), 90.0, "obstacles[2]"));
  const double body = c.vehicle.collision_radius_m();
  const FlightResult r = fly(c);
  const FlightSummary& s = r.summary;
  // Nearest: the sphere, 6 - 2 - 1 = 3 m from the centre, and the box's
  // near face at y = 3 m; both 3 m minus the body radius.
  const double want = 3.0 - body;
  EXPECT_NEAR(s.min_clearance_m, want, 5e-3);
  for (const auto& rec : r.samples) EXPECT_NEAR(rec.clearance_m, want, 5e-3);
  EXPECT_EQ(s.collisions, 0);
  EXPECT_LT(s.collision_time_s, 0.0);
  EXPECT_EQ(s.verdict, Verdict::kArrived) << s.verdict_reason;
  EXPECT_LT(s.path_length_m, 0.05);
}

TEST(ObstacleFlight, GeofenceBreachIsMeasuredAndFailsTheFlight) {
  // The obstacle-blind polynomial from (0, 0, 2) to (10, 10, 2) inside an
  // L-shaped corridor 3 m wide (y <= 1.5 for x <= 8.5): its straight line
  // leaves the fence, farthest at (5, 5), 3.5 m beyond both inner edges, and
  // the body's surface a radius more. Start and target are inside, clear.
  FlightConfig c = straight_line();
  c.target.position_m = Eigen::Vector3d(10.0, 10.0, 2.0);
  c.obstacles.geofence.polygon_m = {{-1.5, -1.5}, {11.5, -1.5}, {11.5, 11.5},
                                    {8.5, 11.5},  {8.5, 1.5},   {-1.5, 1.5}};
  const double body = c.vehicle.collision_radius_m();
  const FlightResult r = fly(c);
  const FlightSummary& s = r.summary;
  EXPECT_NEAR(s.geofence_violation_m, 3.5 + body, 0.05);
  EXPECT_NEAR(s.min_clearance_m, -(3.5 + body), 0.05);
  EXPECT_EQ(s.collisions, 1);
  EXPECT_GT(s.collision_time_s, c.target.departure_time_s);
  EXPECT_TRUE(s.geofence_breached.happened());
  EXPECT_FALSE(s.collided.happened());
  EXPECT_EQ(s.verdict, Verdict::kCollided);
  EXPECT_NE(s.verdict_reason.find("geofence"), std::string::npos) << s.verdict_reason;
  EXPECT_GT(sample_with(r, kEventGeofence), 0);

  // Hovering in a 2 m square fence: nothing.
  c = testing::hold_hover("hover-fence", Eigen::Vector3d(0.0, 0.0, 2.0), 3.0);
  c.obstacles.geofence.polygon_m = {Eigen::Vector2d(-1.0, -1.0), Eigen::Vector2d(1.0, -1.0),
                                    Eigen::Vector2d(1.0, 1.0), Eigen::Vector2d(-1.0, 1.0)};
  const FlightResult ok = fly(c);
  EXPECT_EQ(ok.summary.geofence_violation_m, 0.0);
  EXPECT_NEAR(ok.summary.min_clearance_m, 1.0 - body, 5e-3);
  EXPECT_EQ(ok.summary.verdict, Verdict::kArrived) << ok.summary.verdict_reason;
}

TEST(ObstacleFlight, SampleClearanceAgreesWithTheWorldsClearance) {
  // A pillar beside the line and a fence around it: each row's clearance is
  // the least over its physics steps, so at most world::clearance at t_k;
  // the final row is the clearance at its time.
  FlightConfig c = straight_line();
  c.obstacles.obstacles.push_back(
      world::make_cylinder(Eigen::Vector2d(5.0, 1.5), 0.5, 0.0, kInf, "obstacles[0]"));
  c.obstacles.geofence.polygon_m = {Eigen::Vector2d(-2.0, -3.0), Eigen::Vector2d(12.0, -3.0),
                                    Eigen::Vector2d(12.0, 3.0), Eigen::Vector2d(-2.0, 3.0)};
  const double body = c.vehicle.collision_radius_m();
  const FlightResult r = fly(c);
  const FlightSummary& s = r.summary;
  EXPECT_EQ(s.collisions, 0);
  EXPECT_EQ(s.verdict, Verdict::kArrived) << s.verdict_reason;
  bool pillar_sets_it = false;
  for (std::size_t k = 0; k + 1 < r.samples.size(); ++k) {
    const auto& rec = r.samples[k];
    int nearest = -2;
    const double at_t = world::clearance(c.obstacles, rec.p_local, body, &nearest);
    const double at_next = world::clearance(c.obstacles, r.samples[k + 1].p_local, body);
    // The least over [t_k, t_k+1]: at most either end, and below both only
    // by what a 0.1 s chord passing abeam can dip.
    EXPECT_LE(rec.clearance_m, std::min(at_t, at_next) + 1e-12) << "t = " << rec.t_s;
    EXPECT_GT(rec.clearance_m, std::min(at_t, at_next) - 0.02) << "t = " << rec.t_s;
    pillar_sets_it = pillar_sets_it || nearest == 0;
  }
  EXPECT_TRUE(pillar_sets_it);
  EXPECT_DOUBLE_EQ(r.samples.back().clearance_m,
                   world::clearance(c.obstacles, r.samples.back().p_local, body));
  // Abeam of the pillar: 1.5 - 0.5 - body, the least of the flight.
  EXPECT_NEAR(s.min_clearance_m, 1.0 - body, 0.01);
}

TEST(ObstacleFlight, AnEarlierFailureKeepsItsVerdict) {
  // The envelope of 2 m is left at x = 2 m, before the pillar's contact at
  // x ~ 4.3 m: diverged, with the collision counted all the same.
  FlightConfig c = straight_line();
  c.success.envelope_m = 2.0;
  c.obstacles.obstacles.push_back(
      world::make_cylinder(Eigen::Vector2d(5.0, 0.0), 0.3, 0.0, kInf, "obstacles[0]"));
  const FlightResult r = fly(c);
  const FlightSummary& s = r.summary;
  ASSERT_TRUE(s.diverged.happened());
  EXPECT_EQ(s.collisions, 1);
  EXPECT_LT(s.diverged.t_s, s.collision_time_s);
  EXPECT_EQ(s.verdict, Verdict::kDiverged) << s.verdict_reason;
  EXPECT_TRUE(s.collided.happened());
}

}  // namespace
}  // namespace quadgnc::flight
