// Position controller: feed-forward on the reference, the critically damped
// design, integral action, tilt and thrust limits, projection on the attitude.
#include "quadgnc/control/position_controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>

#include "control_plants.hpp"
#include "quadgnc/control/attitude_controller.hpp"
#include "quadgnc/control/flatness.hpp"
#include "quadgnc/error.hpp"
#include "support/allocation_counter.hpp"

namespace qc = quadgnc::control;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

using namespace quadgnc::test_support;  // kG, kDt, Attitude, rk4, lag, flat_ref, PointMass

namespace {
qc::PositionControllerConfig borea() { return {}; }
}  // namespace

TEST(PositionController, OnReferenceCommandsTheFeedforward) {
  qc::PositionController ctl(borea());
  quadgnc::model::ReferenceSample ref;
  ref.p_local = Vector3d(1, 2, 3);
  ref.v_local = Vector3d(0.5, -0.2, 0.1);
  ref.a_local = Vector3d(0.8, -0.6, 0.4);
  ref.jerk_local = Vector3d(0.1, 0.2, -0.3);
  ref.yaw_rad = 0.4;
  qc::FlatState fs;
  ASSERT_EQ(qc::attitude_from_acceleration({}, ref.a_local, 0.4, fs), qc::FlatnessStatus::kOk);
  const qc::PositionCommand c = ctl.update(ref, ref.p_local, ref.v_local, fs.q_local_body, kDt);
  EXPECT_LT((c.acceleration_mps2 - ref.a_local).norm(), 1e-14);
  EXPECT_NEAR(c.thrust_N, 1.49 * (ref.a_local + Vector3d(0, 0, kG)).norm(), 1e-12);
  EXPECT_LT(
      (qc::acceleration_from_attitude({}, c.q_local_body_des, c.thrust_N) - ref.a_local).norm(),
      1e-12);
  EXPECT_FALSE(c.tilt_limited);
  EXPECT_FALSE(c.thrust_limited);
  EXPECT_GT(c.w_body_des.norm(), 0.0);  // feed-forward rates from the jerk
}

TEST(PositionController, ErrorDecaysAsCriticallyDampedDesign) {
  qc::PositionController ctl(borea());
  PointMass m;
  m.p = Vector3d(-1.0, 0.5, -0.3);  // reference at rest at the origin
  const quadgnc::model::ReferenceSample ref;
  const double wn = 1.2;
  double worst = 0.0;
  for (int k = 0; k <= 8000; ++k) {
    const double t = k * kDt;
    const double model = (1 + wn * t) * std::exp(-wn * t);  // e(t)/e0, zeta = 1
    for (int i = 0; i < 3; ++i) {
      const double e0 = i == 0 ? -1.0 : (i == 1 ? 0.5 : -0.3);
      worst = std::max(worst, std::abs(m.p(i) / e0 - model));
    }
    const qc::PositionCommand c = ctl.update(ref, m.p, m.v, Quaterniond::Identity(), kDt);
    m.step(c.acceleration_mps2, kDt);
  }
  EXPECT_LT(worst, 2e-3);  // ZOH at 1 kHz vs the continuous design
}

TEST(PositionController, IntegralRemovesConstantDisturbance) {
  const Vector3d d(0.3, 0.0, -0.5);  // e.g. wind and a heavier vehicle, m/s^2
  auto run = [&](double ki) {
    qc::PositionControllerConfig p = borea();
    p.gains.ki_per_s3.setConstant(ki);
    qc::PositionController ctl(p);
    PointMass m;
    const quadgnc::model::ReferenceSample ref;
    for (int k = 0; k < 60000; ++k) {
      const qc::PositionCommand c = ctl.update(ref, m.p, m.v, Quaterniond::Identity(), kDt);
      m.step(c.acceleration_mps2 + d, kDt);
    }
    return m.p;
  };
  const Vector3d no_i = run(0.0);
  EXPECT_LT((no_i - d / 1.44).norm(), 1e-6);  // steady state d / Kp
  const Vector3d with_i = run(0.4);           // Routh: Kd Kp = 3.46 > Ki
  EXPECT_LT(with_i.norm(), 1e-3);
}

TEST(PositionController, ClampsTiltAndThrustAndStopsWindup) {
  qc::PositionControllerConfig p = borea();
  p.gains.ki_per_s3.setConstant(0.4);
  qc::PositionController ctl(p);
  quadgnc::model::ReferenceSample ref;
  const double m = 1.49;
  // Far sideways: tilt limited to exactly tilt_max, thrust within range.
  ref.p_local = Vector3d(100.0, -50.0, 0.0);
  for (int k = 0; k < 1000; ++k) {
    const qc::PositionCommand c =
        ctl.update(ref, Vector3d::Zero(), Vector3d::Zero(), Quaterniond::Identity(), kDt);
    ASSERT_TRUE(c.tilt_limited);
    EXPECT_NEAR(c.tilt_des_rad, p.tilt_max_rad, 1e-12);
    EXPECT_NEAR(c.acceleration_mps2.z(), 0.0, 1e-12);  // altitude kept
    EXPECT_LE(c.thrust_N, p.thrust_max_N);
  }
  EXPECT_EQ(ctl.integral(), Vector3d::Zero());  // conditional integration
  // Far above: thrust max, no horizontal component left.
  ref.p_local = Vector3d(5.0, 0.0, 100.0);
  qc::PositionCommand c =
      ctl.update(ref, Vector3d::Zero(), Vector3d::Zero(), Quaterniond::Identity(), kDt);
  EXPECT_TRUE(c.thrust_limited);
  EXPECT_NEAR(c.thrust_N, p.thrust_max_N, 1e-12);
  EXPECT_NEAR(m * (c.acceleration_mps2 + Vector3d(0, 0, kG)).norm(), p.thrust_max_N, 1e-9);
  // Far below: thrust min, level.
  ref.p_local = Vector3d(0.0, 0.0, -100.0);
  c = ctl.update(ref, Vector3d::Zero(), Vector3d::Zero(), Quaterniond::Identity(), kDt);
  EXPECT_TRUE(c.thrust_limited);
  EXPECT_NEAR(c.thrust_N, p.thrust_min_N, 1e-12);
  EXPECT_NEAR(c.tilt_des_rad, 0.0, 1e-12);
  // Both: high and sideways -> thrust max with the horizontal share that fits.
  ref.p_local = Vector3d(3.0, 0.0, 12.0);
  c = ctl.update(ref, Vector3d::Zero(), Vector3d::Zero(), Quaterniond::Identity(), kDt);
  const Vector3d u = c.acceleration_mps2 + Vector3d(0, 0, kG);
  EXPECT_LE(m * u.norm(), p.thrust_max_N + 1e-9);
  EXPECT_LE(std::atan2(u.head<2>().norm(), u.z()), p.tilt_max_rad + 1e-12);
}

TEST(PositionController, ProjectsThrustOnCurrentAttitude) {
  qc::PositionController ctl(borea());
  const quadgnc::model::ReferenceSample ref;  // hover
  const Quaterniond tilted(Eigen::AngleAxisd(0.3, Vector3d::UnitX()));
  const qc::PositionCommand c = ctl.update(ref, Vector3d::Zero(), Vector3d::Zero(), tilted, kDt);
  EXPECT_NEAR(c.thrust_N, 1.49 * kG * std::cos(0.3), 1e-12);
}

TEST(PositionController, RejectsBadParameters) {
  auto field_of = [](const qc::PositionControllerConfig& p) {
    try {
      qc::PositionController c(p);
    } catch (const quadgnc::InputError& e) {
      return e.field();
    }
    return std::string("<none>");
  };
  qc::PositionControllerConfig p;
  p.vehicle.mass_kg = -1.0;
  EXPECT_EQ(field_of(p), "vehicle.mass_kg");
  p = {};
  p.tilt_max_rad = 0.0;
  EXPECT_EQ(field_of(p), "tilt_max_rad");
  p = {};
  p.thrust_max_N = 1.0;
  EXPECT_EQ(field_of(p), "thrust_max_N");
  p = {};
  p.gains.kp_per_s2.x() = NAN;
  EXPECT_EQ(field_of(p), "gains.kp_per_s2");
  qc::AttitudeControllerConfig a;
  a.inertia_kgm2(0, 0) = -1.0;
  EXPECT_THROW(qc::AttitudeController{a}, quadgnc::InputError);
  a = {};
  a.gains.damping.z() = 0.0;
  EXPECT_THROW(qc::AttitudeController{a}, quadgnc::InputError);
}
