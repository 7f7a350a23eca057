// Partial thrust loss (Simulator::set_rotor_efficiency): the faulty rotor's
// force is eta times its saturated command, the rigid body feels exactly the
// wrench of the actual forces (Newton and Euler checked over one short step
// from rest), the fault is unmodelled by the allocator, bad values are named,
// and stepping with a fault still allocates nothing.
#include <gtest/gtest.h>

#include <cmath>

#include "quadgnc/error.hpp"
#include "quadgnc/sim/simulator.hpp"
#include "support/allocation_counter.hpp"

namespace qs = quadgnc::sim;
using Eigen::Vector3d;
using Eigen::Vector4d;

namespace {

quadgnc::model::VehicleParams instantaneous_rotors() {
  quadgnc::model::VehicleParams v;
  v.motor_time_constant_s = 0.0;  // the actual force is the command at once
  return v;
}

}  // namespace

TEST(RotorFault, FaultyRotorDeliversEtaTimesItsCommand) {
  const auto v = instantaneous_rotors();
  qs::Simulator sim(v);
  qs::RigidBodyState x0;
  x0.p_local = {0, 0, 10};
  sim.reset(x0);
  sim.set_rotor_efficiency(2, 0.6);
  quadgnc::model::RotorVector cmd(4);
  cmd << 4.0, 5.0, 6.0, 20.0;  // the last one above f_max: saturated first, then scaled
  sim.step(cmd);
  EXPECT_DOUBLE_EQ(sim.rotor_forces_N()[0], 4.0);
  EXPECT_DOUBLE_EQ(sim.rotor_forces_N()[1], 5.0);
  EXPECT_DOUBLE_EQ(sim.rotor_forces_N()[2], 0.6 * 6.0);
  EXPECT_DOUBLE_EQ(sim.rotor_forces_N()[3], v.rotor_force_max_N);
  sim.set_rotor_efficiency(3, 0.0);  // rotor out
  sim.step(cmd);
  EXPECT_DOUBLE_EQ(sim.rotor_forces_N()[3], 0.0);
  sim.set_rotor_efficiency(2, 1.0);  // repaired
  sim.step(cmd);
  EXPECT_DOUBLE_EQ(sim.rotor_forces_N()[2], 6.0);
}

TEST(RotorFault, BodyFeelsTheWrenchOfTheActualForces) {
  // Hover commands with rotor 0 at half thrust, from rest, level, no
  // gravity-free tricks: over one 0.1 ms step the mean accelerations equal
  // (sum f - m g) / m and I^-1 tau(actual f) to O(dt).
  auto v = instantaneous_rotors();
  qs::SimulatorOptions o;
  o.rate_hz = 10000.0;
  qs::Simulator sim(v, o);
  qs::RigidBodyState x0;
  x0.p_local = {0, 0, 10};
  sim.reset(x0);
  const double eta = 0.5;
  sim.set_rotor_efficiency(0, eta);
  const quadgnc::model::RotorVector cmd =
      quadgnc::model::RotorVector::Constant(4, v.hover_rotor_force_N());
  sim.step(cmd);
  quadgnc::model::RotorVector actual = cmd;
  actual[0] *= eta;
  const Vector4d wrench = sim.allocator().wrench(actual);
  const double dt = sim.dt_s();
  const double az = sim.state().v_local.z() / dt;
  EXPECT_NEAR(az, (wrench[0] - v.mass_kg * v.gravity_mps2) / v.mass_kg, 1e-3);
  const Vector3d alpha = sim.state().w_body / dt;
  const Vector3d expected = v.inertia_kgm2.inverse() * wrench.tail<3>();
  EXPECT_GT(expected.norm(), 1.0);  // a real torque imbalance
  EXPECT_LE((alpha - expected).norm(), 1e-6 * expected.norm() + 1e-9);
  // The allocator still believes every rotor is healthy (unmodelled fault).
  EXPECT_NE(sim.allocator().wrench(cmd)[0], wrench[0]);
}

TEST(RotorFault, BadRotorOrEfficiencyIsNamed) {
  qs::Simulator sim(instantaneous_rotors());
  auto field_of = [&](int rotor, double eta) -> std::string {
    try {
      sim.set_rotor_efficiency(rotor, eta);
    } catch (const quadgnc::InputError& e) {
      return e.field();
    }
    return "";
  };
  EXPECT_EQ(field_of(-1, 0.5), "faults.rotor");
  EXPECT_EQ(field_of(4, 0.5), "faults.rotor");
  EXPECT_EQ(field_of(0, 1.5), "faults.efficiency");
  EXPECT_EQ(field_of(0, -0.1), "faults.efficiency");
  EXPECT_EQ(field_of(0, std::nan("")), "faults.efficiency");
  EXPECT_EQ(field_of(1, 0.7), "");
  EXPECT_DOUBLE_EQ(sim.rotor_efficiency()[1], 0.7);
}

TEST(RotorFault, SteppingWithAFaultAllocatesNothing) {
  qs::Simulator sim(quadgnc::model::borea());
  qs::RigidBodyState x0;
  x0.p_local = {0, 0, 10};
  sim.reset(x0);
  sim.set_rotor_efficiency(1, 0.3);
  const quadgnc::model::RotorVector cmd = quadgnc::model::RotorVector::Constant(4, 3.0);
  quadgnc::test::AllocationScope scope;
  for (int k = 0; k < 1000; ++k) sim.step(cmd);
  EXPECT_EQ(scope.count(), 0u);
}
