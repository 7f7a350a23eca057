// Property test (own seeded generator): for random wrench schedules, random
// vehicles and random initial states, the simulator never produces NaN or
// infinity and keeps |q| = 1 to 1e-12 at every step.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "quadgnc/error.hpp"
#include "quadgnc/sim/simulator.hpp"
#include "quadgnc/sim/wrench_schedule.hpp"

namespace qs = quadgnc::sim;
using Eigen::Vector3d;

namespace {

Vector3d uniform3(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  return {u(rng), u(rng), u(rng)};
}

}  // namespace

TEST(SimulatorProperty, RandomWrenchSchedulesStayFiniteWithUnitQuaternion) {
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  constexpr int kCases = 60;
  double worst_q = 0.0;
  long long steps = 0;
  for (int c = 0; c < kCases; ++c) {
    quadgnc::model::VehicleConfig v;
    v.mass_kg = 0.5 + 3.0 * u01(rng);
    // Principal moments obeying every triangle inequality: |a - b| <= c <= a + b.
    const double a = 5e-3 + 4.5e-2 * u01(rng), b = 5e-3 + 4.5e-2 * u01(rng);
    const double c_moment = std::abs(a - b) + u01(rng) * (a + b - std::abs(a - b));
    v.inertia_kgm2 = Vector3d(a, b, std::max(c_moment, 1e-4)).asDiagonal();
    qs::SimulatorConfig o;
    o.ground_contact = u01(rng) < 0.5;
    o.rate_hz = u01(rng) < 0.5 ? 1000.0 : 250.0;
    qs::Simulator sim(v, o);

    // Rows at random increasing times; forces up to 5 g, torques up to 2 N m
    // (tumbling fast), with occasional zero and extreme rows.
    std::vector<qs::WrenchSample> rows;
    double t = 0.0;
    const int n_rows = 2 + static_cast<int>(u01(rng) * 20);
    for (int r = 0; r < n_rows; ++r) {
      qs::WrenchSample s;
      s.t_s = t;
      const double scale = u01(rng) < 0.1 ? 0.0 : 1.0;
      s.force_body_N = scale * uniform3(rng, -5.0, 5.0) * v.mass_kg * 9.81;
      s.torque_body_Nm = scale * uniform3(rng, -2.0, 2.0);
      rows.push_back(s);
      t += 0.01 + 0.3 * u01(rng);
    }
    const qs::WrenchSchedule schedule(rows);

    quadgnc::model::RigidBodyState x0;
    x0.p_local = uniform3(rng, -5.0, 5.0);
    x0.p_local.z() = std::abs(x0.p_local.z());
    x0.v_local = uniform3(rng, -3.0, 3.0);
    x0.q_local_body =
        Eigen::Quaterniond(Eigen::Vector4d(uniform3(rng, -1, 1).homogeneous())).normalized();
    x0.w_body = uniform3(rng, -10.0, 10.0);
    sim.reset(x0);

    qs::ReplayConfig ro;
    ro.extra_duration_s = 0.5;
    ro.output_period_s = sim.dt_s();  // observe every step
    bool finite = true;
    qs::replay(sim, schedule, ro, [&](const qs::Simulator& s) {
      const auto& x = s.state();
      finite = finite && x.p_local.allFinite() && x.v_local.allFinite() && x.w_body.allFinite() &&
               x.q_local_body.coeffs().allFinite();
      worst_q = std::max(worst_q, std::abs(x.q_local_body.norm() - 1.0));
      if (o.ground_contact) {
        ASSERT_GE(x.p_local.z(), 0.0) << "case " << c << " went below the ground";
      }
      ++steps;
    });
    ASSERT_TRUE(finite) << "case " << c << " produced a non-finite state";
  }
  EXPECT_LE(worst_q, 1e-12);
  EXPECT_GT(steps, kCases * 100);  // the property was checked on many states
}

TEST(SimulatorProperty, RandomRotorCommandsStayFiniteWithUnitQuaternion) {
  // Same property through the rotor path (saturation, motor lag).
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  double worst_q = 0.0;
  for (int c = 0; c < 20; ++c) {
    quadgnc::model::VehicleConfig v;
    // 0 (instantaneous) or from dt/2 (the stability limit the simulator
    // enforces) to 50 ms.
    v.motor_time_constant_s = u01(rng) < 0.3 ? 0.0 : 0.0005 + 0.0495 * u01(rng);
    qs::Simulator sim(v);
    quadgnc::model::RigidBodyState x0;
    x0.p_local = {0, 0, 20};
    x0.w_body = uniform3(rng, -5, 5);
    sim.reset(x0);
    quadgnc::model::RotorVector f(v.rotor_count);
    for (int k = 0; k < 2000; ++k) {
      if (k % 50 == 0) {
        // Commands beyond the limits on purpose: the simulator saturates them.
        for (int i = 0; i < v.rotor_count; ++i) f[i] = -5.0 + 20.0 * u01(rng);
      }
      sim.step(f);
      const auto& x = sim.state();
      ASSERT_TRUE(x.p_local.allFinite() && x.v_local.allFinite() && x.w_body.allFinite())
          << "case " << c << " step " << k;
      worst_q = std::max(worst_q, std::abs(x.q_local_body.norm() - 1.0));
    }
  }
  EXPECT_LE(worst_q, 1e-12);
}

TEST(SimulatorProperty, MotorsFasterThanHalfAStepAreRejected) {
  // Found by the property above: tau_m = 1e-4 s at 1 kHz made RK4 diverge to
  // NaN in three steps. Now a named InputError; tau_m = dt/2 is still stable.
  quadgnc::model::VehicleConfig v;
  v.motor_time_constant_s = 1e-4;
  try {
    qs::Simulator sim(v);
    FAIL() << "expected an InputError";
  } catch (const quadgnc::InputError& e) {
    EXPECT_EQ(e.field(), "vehicle.motor_time_constant_s");
  }
  v.motor_time_constant_s = 5e-4;
  qs::Simulator sim(v);
  quadgnc::model::RigidBodyState x0;
  x0.p_local = {0, 0, 10};
  sim.reset(x0);
  quadgnc::model::RotorVector f(v.rotor_count);
  for (int k = 0; k < 1000; ++k) {
    f.setConstant(k % 2 ? v.rotor_force_max_N : v.rotor_force_min_N);  // bang-bang
    sim.step(f);
    ASSERT_TRUE(sim.rotor_forces_N().allFinite());
    ASSERT_LE(sim.rotor_forces_N().maxCoeff(), v.rotor_force_max_N + 1e-9);
    ASSERT_GE(sim.rotor_forces_N().minCoeff(), v.rotor_force_min_N - 1e-9);
  }
}
