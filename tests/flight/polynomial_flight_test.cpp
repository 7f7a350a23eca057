// Closed-loop flights with the polynomial guidance through the nonlinear
// simulator: the whole chain guidance -> flatness -> control -> allocation
// -> 6-DOF dynamics must deliver the vehicle to the target.
#include <gtest/gtest.h>

#include "quadgnc/flight/flight.hpp"

namespace quadgnc::flight {
namespace {

FlightConfig thesis_polynomial() {
  FlightConfig c;
  c.name = "thesis-polynomial";
  c.simulation.duration_s = 14.0;
  c.target.given = true;
  c.target.position_m = Eigen::Vector3d(10.0, 10.0, 10.0);
  c.guidance.method = GuidanceMethod::kPolynomial;
  c.guidance.polynomial.t_min_s = 1.0;
  c.guidance.polynomial.t_max_s = 10.0;
  return c;
}

TEST(PolynomialFlight, ReachesTenMetreTargetWithinFiveCentimetres) {
  const FlightResult r = fly(thesis_polynomial());
  const FlightSummary& s = r.summary;
  EXPECT_EQ(s.status, "ok");
  EXPECT_LT(s.final_position_error_m, 0.05);
  EXPECT_GE(s.time_to_target_s, 8.0);  // t_f* = 10 s: cannot arrive much earlier
  EXPECT_LE(s.time_to_target_s, 11.0);
  // Rotors stayed inside their limits and the vehicle above ground.
  const model::VehicleConfig v;
  EXPECT_LE(s.max_rotor_force_N, v.rotor_force_max_N + 1e-9);
  EXPECT_GE(s.min_altitude_m, 0.0);
  EXPECT_DOUBLE_EQ(s.saturation_time_s, 0.0);
  // The flown path follows the reference closely (the controller works).
  EXPECT_LT(s.rms_tracking_error_m, 0.05);
  // Hovering at the end: the four rotors share the weight.
  const auto& f = r.samples.back().rotor_force_N;
  for (int i = 0; i < f.size(); ++i) EXPECT_NEAR(f[i], v.hover_rotor_force_N(), 0.05);
}

TEST(PolynomialFlight, ThrustMatchesNewtonAtPeakAcceleration) {
  // Independent check of the loop's physics: at every sample the actual
  // thrust must be close to m |a + g e_z| of the reference acceleration.
  const FlightResult r = fly(thesis_polynomial());
  const model::VehicleConfig v;
  double worst = 0.0;
  for (const auto& s : r.samples) {
    const double expected =
        v.mass_kg * (s.a_ref_local + Eigen::Vector3d(0, 0, v.gravity_mps2)).norm();
    worst = std::max(worst, std::abs(s.thrust_N - expected));
  }
  EXPECT_LT(worst, 0.3);  // N, motor lag and feedback included
}

TEST(PolynomialFlight, HoverStaysPut) {
  FlightConfig c = thesis_polynomial();
  c.initial.position_m = Eigen::Vector3d(1.0, -2.0, 3.0);
  c.target.position_m = c.initial.position_m;
  c.simulation.duration_s = 5.0;
  const FlightResult r = fly(c);
  EXPECT_LT(r.summary.final_position_error_m, 1e-3);
  EXPECT_LT(r.summary.max_tilt_deg, 0.1);
}

}  // namespace
}  // namespace quadgnc::flight
