// The constrained guidance around obstacles, closed loop on the nonlinear
// vehicle (docs/obstacles.md): the thesis TBVP with a pillar on its straight
// line arrives without contact, at the physics rate; the polynomial, which is
// obstacle-blind, hits it; a window smaller than the vehicle ends in a hover
// with the reason logged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "quadgnc/flight/flight.hpp"
#include "quadgnc/world/obstacle_map.hpp"
#include "thesis_configs.hpp"

namespace quadgnc::flight {
namespace {

FlightConfig tbvp_with_pillar() {
  FlightConfig c = testing::thesis_tbvp();
  c.name = "tbvp-pillar";
  c.obstacles.obstacles.push_back(
      world::make_cylinder({5.0, 5.0}, 1.0, 0.0, world::kInf, "obstacles[0]"));
  return c;
}

TEST(ObstacleMpcFlight, TbvpFliesAroundAPillarAndArrives) {
  const FlightResult r = fly(tbvp_with_pillar());
  const FlightSummary& s = r.summary;
  EXPECT_EQ(s.collisions, 0);
  EXPECT_GT(s.min_clearance_m, 0.0);
  EXPECT_LT(s.final_position_error_m, 0.1) << s.verdict_reason;
  EXPECT_GT(s.obstacle_rows_max, 0);
  // Around the pillar: longer than the straight 17.3 m.
  EXPECT_GT(s.path_length_m, std::sqrt(300.0));
  int fallbacks = 0;
  for (const auto& rec : r.samples)
    if (rec.status == guidance::GuidanceStatus::kFallback) ++fallbacks;
  EXPECT_EQ(fallbacks, 0);
}

TEST(ObstacleMpcFlight, PolynomialIsObstacleBlind) {
  FlightConfig c = tbvp_with_pillar();
  c.guidance.method = GuidanceMethod::kPolynomial;
  const FlightResult r = fly(c);
  EXPECT_GE(r.summary.collisions, 1);
  EXPECT_LT(r.summary.min_clearance_m, 0.0);
  EXPECT_EQ(r.summary.verdict, Verdict::kCollided);
}

TEST(ObstacleMpcFlight, WindowSmallerThanTheVehicleEndsInHover) {
  FlightConfig c = testing::thesis_tbvp();
  c.name = "tbvp-small-window";
  c.target.position_m = Eigen::Vector3d(10.0, 0.0, 3.0);
  c.initial.position_m = Eigen::Vector3d(0.0, 0.0, 3.0);
  // A corridor (geofence y in [-3, 3], below 8 m) closed by a wall across
  // x = 5 with a 0.5 m square window at (y, z) = (0, 3): smaller than the
  // vehicle's 0.75 m diameter.
  const double t = 0.2, w = 0.25;
  auto box = [&](double y0, double y1, double z0, double z1, int i) {
    c.obstacles.obstacles.push_back(world::make_box({5.0 - t, y0, z0}, {5.0 + t, y1, z1}, 0.0,
                                                    "obstacles[" + std::to_string(i) + "]"));
  };
  box(-4.0, -w, 0.0, 10.0, 0);
  box(w, 4.0, 0.0, 10.0, 1);
  box(-w, w, 0.0, 3.0 - w, 2);
  box(-w, w, 3.0 + w, 10.0, 3);
  c.obstacles.geofence.polygon_m = {{-2.0, -3.0}, {12.0, -3.0}, {12.0, 3.0}, {-2.0, 3.0}};
  c.obstacles.geofence.z_max_m = 8.0;
  const FlightResult r = fly(c);
  EXPECT_EQ(r.summary.collisions, 0);
  EXPECT_GT(r.summary.min_clearance_m, 0.0);
  // It stays near the start, and says why.
  EXPECT_LT((r.samples.back().p_local - c.initial.position_m).norm(), 0.5);
  bool reason_logged = false;
  for (const auto& rec : r.samples)
    if (rec.fallback_reason == "no_route") reason_logged = true;
  EXPECT_TRUE(reason_logged);
}

}  // namespace
}  // namespace quadgnc::flight
