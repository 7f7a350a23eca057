#include "quadgnc/sim/simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include "quadgnc/error.hpp"
#include "quadgnc/math/rotation.hpp"
#include "support/allocation_counter.hpp"

namespace qs = quadgnc::sim;
namespace qmod = quadgnc::model;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

qmod::RotorVector constant_forces(const qmod::VehicleConfig& p, double f) {
  qmod::RotorVector v(p.rotor_count);
  v.setConstant(f);
  return v;
}

struct SpinResult {
  double energy_drift, momentum_norm_drift, momentum_local_drift;
};

// Torque-free asymmetric body (Borea inertia, w = (2, -1, 3) rad/s, a
// tumbling motion): 10 s at 1 kHz with no gravity; largest relative drift.
SpinResult torque_free_spin() {
  qs::SimulatorConfig o;
  o.gravity = false;
  o.ground_contact = false;
  qs::Simulator sim(qmod::borea(), o);
  quadgnc::model::RigidBodyState s;
  s.p_local = Vector3d(0, 0, 10);
  s.q_local_body = quadgnc::math::quaternion_from_angles(Vector3d(0.3, -0.2, 1.0));
  s.w_body = Vector3d(2.0, -1.0, 3.0);
  sim.reset(s);
  const double E0 = sim.rotational_energy_J();
  const Vector3d L0 = sim.angular_momentum_local();
  double dE = 0, dLn = 0, dL = 0;
  for (int k = 0; k < 10000; ++k) {
    sim.step_wrench(Vector3d::Zero(), Vector3d::Zero());
    const Vector3d L = sim.angular_momentum_local();
    dE = std::max(dE, std::abs(sim.rotational_energy_J() - E0) / E0);
    dLn = std::max(dLn, std::abs(L.norm() - L0.norm()) / L0.norm());
    dL = std::max(dL, (L - L0).norm() / L0.norm());
  }
  EXPECT_NEAR(sim.time_s(), 10.0, 1e-12);
  // The motion is not trivial: the body rates changed a lot.
  EXPECT_GT((sim.state().w_body - s.w_body).norm(), 0.1);
  return {dE, dLn, dL};
}

}  // namespace

TEST(Simulator, TorqueFreeSpinConservesEnergyAndMomentum) {
  const SpinResult r = torque_free_spin();
  EXPECT_LT(r.energy_drift, 1e-9);
  EXPECT_LT(r.momentum_norm_drift, 1e-9);
  EXPECT_LT(r.momentum_local_drift, 1e-9);
  // Silent unless asked: QUADGNC_PRINT_DRIFT=1 prints the measured drifts.
  if (std::getenv("QUADGNC_PRINT_DRIFT") != nullptr) {
    std::printf("energy %.3e  |L| %.3e  L_local %.3e\n", r.energy_drift, r.momentum_norm_drift,
                r.momentum_local_drift);
  }
}

TEST(Simulator, HoverStaysPut) {
  const auto p = qmod::borea();
  qs::Simulator sim(p);
  quadgnc::model::RigidBodyState s;
  s.p_local = Vector3d(1.0, -2.0, 5.0);
  s.q_local_body = quadgnc::math::quaternion_from_angles(Vector3d(0, 0, 0.7));
  const auto hover = constant_forces(p, p.hover_rotor_force_N());
  sim.reset(s, hover);
  for (int k = 0; k < 10000; ++k) sim.step(hover);
  EXPECT_LT((sim.state().p_local - s.p_local).norm(), 1e-9);
  EXPECT_LT(sim.state().v_local.norm(), 1e-10);
  EXPECT_LT(sim.state().w_body.norm(), 1e-12);
  EXPECT_LT((sim.state().q_local_body.coeffs() - s.q_local_body.coeffs()).norm(), 1e-12);
  EXPECT_LT((sim.rotor_forces_N() - hover).norm(), 1e-12);
}

TEST(Simulator, FreeFallMatchesClosedForm) {
  qs::Simulator sim(qmod::borea());
  quadgnc::model::RigidBodyState s;
  s.p_local = Vector3d(0, 0, 200);
  s.v_local = Vector3d(1.0, -0.5, 3.0);
  sim.reset(s);
  for (int k = 0; k < 5000; ++k) sim.step_wrench(Vector3d::Zero(), Vector3d::Zero());
  const double t = 5.0, g = 9.81;
  const Vector3d p = s.p_local + s.v_local * t - 0.5 * g * t * t * Vector3d::UnitZ();
  EXPECT_LT((sim.state().p_local - p).norm(), 1e-9);
  EXPECT_LT((sim.state().v_local - (s.v_local - g * t * Vector3d::UnitZ())).norm(), 1e-10);
}

TEST(Simulator, ConstantThrustClimbMatchesClosedForm) {
  const auto p = qmod::borea();
  qs::Simulator sim(p);
  const double f = 5.0;  // per rotor: T = 20 N > m g
  const auto cmd = constant_forces(p, f);
  sim.reset(quadgnc::model::RigidBodyState{}, cmd);  // on the ground, rotors spun up
  for (int k = 0; k < 3000; ++k) sim.step(cmd);
  const double t = 3.0, a = 4 * f / p.mass_kg - p.gravity_mps2;
  EXPECT_NEAR(sim.state().p_local.z(), 0.5 * a * t * t, 1e-9);
  EXPECT_NEAR(sim.state().v_local.z(), a * t, 1e-10);
  EXPECT_LT(sim.state().p_local.head<2>().norm(), 1e-12);
  // Tilted constant thrust via the wrench entry point: a = R F / m - g e_z.
  quadgnc::model::RigidBodyState s;
  s.p_local = Vector3d(0, 0, 100);
  s.q_local_body = quadgnc::math::quaternion_from_angles(Vector3d(0.2, -0.1, 0.4));
  sim.reset(s);
  for (int k = 0; k < 2000; ++k) sim.step_wrench(Vector3d(0, 0, 20.0), Vector3d::Zero());
  const Vector3d acc = quadgnc::math::t123(0.2, -0.1, 0.4) * Vector3d(0, 0, 20.0) / p.mass_kg -
                       p.gravity_mps2 * Vector3d::UnitZ();
  EXPECT_LT((sim.state().p_local - (s.p_local + 0.5 * acc * 4.0)).norm(), 1e-9);
}

TEST(Simulator, ConstantTorqueAboutPrincipalAxis) {
  const auto p = qmod::borea();
  qs::SimulatorConfig o;
  o.gravity = false;
  qs::Simulator sim(p, o);
  sim.reset(quadgnc::model::RigidBodyState{});
  const double tau = 0.01;
  for (int k = 0; k < 2000; ++k) sim.step_wrench(Vector3d::Zero(), Vector3d(0, tau, 0));
  const double t = 2.0, Iyy = p.inertia_kgm2(1, 1);
  const double angle = 0.5 * tau / Iyy * t * t;
  EXPECT_NEAR(sim.state().w_body.y(), tau / Iyy * t, 1e-11);
  const Quaterniond q(std::cos(angle / 2), 0, std::sin(angle / 2), 0);
  EXPECT_LT((sim.state().q_local_body.coeffs() - q.coeffs()).norm(), 1e-10);
}

TEST(Simulator, MotorLagStepResponse) {
  const auto p = qmod::borea();
  qs::SimulatorConfig o;
  o.gravity = false;
  o.ground_contact = false;
  qs::Simulator sim(p, o);
  sim.reset(quadgnc::model::RigidBodyState{});  // rotors at f_min
  const double f0 = p.rotor_force_min_N, fc = 6.0, tau_m = p.motor_time_constant_s;
  const auto cmd = constant_forces(p, fc);
  double worst = 0;
  for (int k = 1; k <= 200; ++k) {
    sim.step(cmd);
    const double t = k * sim.dt_s();
    const double expect = fc + (f0 - fc) * std::exp(-t / tau_m);
    worst = std::max(worst, (sim.rotor_forces_N().array() - expect).abs().maxCoeff());
  }
  // RK4 local error ~ (dt/tau)^5/120 * 5.9 N ~ 1e-9 per step: ~2e-8 overall.
  EXPECT_LT(worst, 5e-8);
  // Commands beyond the limits saturate.
  const auto big = constant_forces(p, 50.0);
  for (int k = 0; k < 1000; ++k) sim.step(big);
  EXPECT_NEAR(sim.rotor_forces_N().maxCoeff(), p.rotor_force_max_N, 1e-9);
  EXPECT_LE(sim.rotor_forces_N().maxCoeff(), p.rotor_force_max_N);
}

TEST(Simulator, RotorTorquesFollowTheAllocation) {
  // A differential command rolls the vehicle: w_x grows with tau_x / I_xx.
  auto p = qmod::borea();
  p.motor_time_constant_s = 0.0;
  qs::SimulatorConfig o;
  o.gravity = false;
  o.ground_contact = false;
  qs::Simulator sim(p, o);
  const Eigen::Vector4d w(14.0, 0.05, 0.0, 0.0);
  const qmod::RotorVector f = sim.allocator().dispatch(w);
  sim.reset(quadgnc::model::RigidBodyState{}, f);
  for (int k = 0; k < 100; ++k) sim.step(f);
  EXPECT_NEAR(sim.state().w_body.x(), 0.05 / p.inertia_kgm2(0, 0) * 0.1, 1e-6);
  EXPECT_NEAR(sim.state().w_body.y(), 0.0, 1e-12);
  EXPECT_NEAR(sim.state().w_body.z(), 0.0, 1e-12);
}

TEST(Simulator, GroundContact) {
  const auto p = qmod::borea();
  qs::Simulator sim(p);
  // Resting on the ground with idle rotors: stays at z = 0 at rest.
  sim.reset(quadgnc::model::RigidBodyState{});
  const auto idle = constant_forces(p, p.rotor_force_min_N);
  for (int k = 0; k < 1000; ++k) sim.step(idle);
  EXPECT_EQ(sim.state().p_local.z(), 0.0);
  EXPECT_EQ(sim.state().v_local.z(), 0.0);
  EXPECT_TRUE(sim.on_ground());
  // Dropped from 1 m: never below the ground, comes to rest there.
  quadgnc::model::RigidBodyState s;
  s.p_local = Vector3d(0, 0, 1.0);
  s.v_local = Vector3d(2.0, 0, 0);
  sim.reset(s);
  double zmin = 1.0;
  for (int k = 0; k < 3000; ++k) {
    sim.step(idle);
    zmin = std::min(zmin, sim.state().p_local.z());
  }
  EXPECT_GE(zmin, 0.0);
  EXPECT_EQ(sim.state().p_local.z(), 0.0);
  EXPECT_EQ(sim.state().v_local.z(), 0.0);
  // Horizontal velocity damped on the ground (exp(-10 * ~2.5 s)).
  EXPECT_LT(std::abs(sim.state().v_local.x()), 1e-6);
  // Takes off again when thrust exceeds weight.
  const auto up = constant_forces(p, 5.0);
  for (int k = 0; k < 1000; ++k) sim.step(up);
  EXPECT_GT(sim.state().p_local.z(), 0.5);
  EXPECT_THROW(sim.reset(quadgnc::model::RigidBodyState{Vector3d(0, 0, -1)}), quadgnc::InputError);
}

TEST(Simulator, GustAndConstantDisturbance) {
  const auto p = qmod::borea();
  qs::SimulatorConfig o;
  o.gravity = false;
  o.ground_contact = false;
  qs::Simulator sim(p, o);
  qs::Disturbances d;
  d.constant_force_local_N = Vector3d(0.3, 0, 0);
  qs::Gust g;
  g.start_s = 0.5;
  g.duration_s = 1.0;
  g.force_local_N = Vector3d(0, 1.0, 0);
  d.add_gust(g);
  sim.set_disturbances(d);
  sim.reset(quadgnc::model::RigidBodyState{});
  for (int k = 0; k < 2000; ++k) sim.step_wrench(Vector3d::Zero(), Vector3d::Zero());
  // v_x = F t / m; v_y = integral of the gust = A T / 2 / m.
  EXPECT_NEAR(sim.state().v_local.x(), 0.3 * 2.0 / p.mass_kg, 1e-10);
  EXPECT_NEAR(sim.state().v_local.y(), 0.5 / p.mass_kg, 1e-9);
  // y(t) after the gust: integral of (t - s) g(s) ds / m from 0.5 to 1.5:
  // = A/2/m [ (2-1)T ... ] evaluated analytically: A/(2m) * T * (t - t0 - T/2).
  EXPECT_NEAR(sim.state().p_local.y(), 1.0 / (2 * p.mass_kg) * 1.0 * (2.0 - 0.5 - 0.5), 1e-9);
  EXPECT_THROW(d.add_gust(qs::Gust{0.0, -1.0, {}, {}}), quadgnc::InputError);
  // Random gusts are reproducible.
  qs::Disturbances r1, r2;
  qs::RandomGustConfig ro;
  ro.seed = 42;
  r1.add_random_gusts(ro);
  r2.add_random_gusts(ro);
  EXPECT_EQ(r1.force_local_N(3.3), r2.force_local_N(3.3));
  EXPECT_EQ(r1.gust_count(), 4);
}

TEST(Simulator, DeterministicAndAllocationFree) {
  const auto p = qmod::borea();
  auto run = [&](qs::Simulator& sim) {
    quadgnc::model::RigidBodyState s;
    s.p_local = Vector3d(0, 0, 3);
    s.w_body = Vector3d(0.1, -0.2, 0.3);
    sim.reset(s);
    qmod::RotorVector cmd(4);
    cmd << 3.0, 4.0, 3.5, 4.2;
    quadgnc::test::AllocationScope scope;
    for (int k = 0; k < 1000; ++k) {
      sim.step(cmd);
      sim.step_wrench(Vector3d(0, 0, 15), Vector3d(0.001, 0, 0));
    }
    EXPECT_EQ(scope.count(), 0u);
    return sim.state();
  };
  qs::Simulator a(p), b(p);
  qs::Disturbances d;
  d.add_gust(qs::Gust{0.2, 0.5, Vector3d(1, 2, 3), Vector3d(0.01, 0, 0)});
  a.set_disturbances(d);
  b.set_disturbances(d);
  const auto sa = run(a), sb = run(b);
  EXPECT_EQ(sa.p_local, sb.p_local);
  EXPECT_EQ(sa.q_local_body.coeffs(), sb.q_local_body.coeffs());
  EXPECT_NEAR(sa.q_local_body.norm(), 1.0, 1e-15);
}
