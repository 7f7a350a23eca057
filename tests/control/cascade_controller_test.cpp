// The cascade (position -> attitude) controller: no allocation in update(),
// and a 10 m flight on a rigid body with motor lag.
#include "quadgnc/control/cascade_controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>

#include "control_plants.hpp"
#include "quadgnc/error.hpp"
#include "support/allocation_counter.hpp"

namespace qc = quadgnc::control;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

using namespace quadgnc::test_support;  // kG, kDt, Attitude, rk4, lag, flat_ref, PointMass

TEST(CascadeController, UpdateIsAllocationFree) {
  qc::CascadeConfig p;
  p.position.gains.ki_per_s3.setConstant(0.2);
  qc::CascadeController ctl(p);
  quadgnc::model::RigidBodyState x;
  x.p_local = Vector3d(0.1, -0.2, 0.3);
  quadgnc::test::AllocationScope scope;
  double sum = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const quadgnc::model::ReferenceSample f = flat_ref(k * kDt);
    quadgnc::model::ReferenceSample r;
    r.a_local = f.a_local;
    r.jerk_local = f.jerk_local;
    r.snap_local = f.snap_local;
    r.yaw_rad = f.yaw_rad;
    const qc::ControlOutput u = ctl.update(r, x, kDt);
    sum += u.thrust_N + u.torque_body_Nm.sum();
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
}

namespace {
// Rest-to-rest 10 m per axis in T seconds: p = D (35 s^4 - 84 s^5 + 70 s^6 - 20 s^7),
// s = t/T (zero velocity, acceleration and jerk at both ends).
quadgnc::model::ReferenceSample septic(double t, double T, const Vector3d& D) {
  quadgnc::model::ReferenceSample r;
  const double s = std::clamp(t / T, 0.0, 1.0);
  const double p =
      35 * std::pow(s, 4) - 84 * std::pow(s, 5) + 70 * std::pow(s, 6) - 20 * std::pow(s, 7);
  const double v =
      (140 * std::pow(s, 3) - 420 * std::pow(s, 4) + 420 * std::pow(s, 5) - 140 * std::pow(s, 6)) /
      T;
  const double a =
      (420 * s * s - 1680 * std::pow(s, 3) + 2100 * std::pow(s, 4) - 840 * std::pow(s, 5)) /
      (T * T);
  const double j =
      (840 * s - 5040 * s * s + 8400 * std::pow(s, 3) - 4200 * std::pow(s, 4)) / (T * T * T);
  const double sn = (840 - 10080 * s + 25200 * s * s - 16800 * std::pow(s, 3)) / (T * T * T * T);
  const bool moving = t > 0.0 && t < T;
  r.p_local = D * p;
  r.v_local = D * v;
  r.a_local = D * a;
  r.jerk_local = moving ? Vector3d(D * j) : Vector3d::Zero();
  r.snap_local = moving ? Vector3d(D * sn) : Vector3d::Zero();
  return r;
}
}  // namespace

// The whole cascade on a 6-DOF rigid body with 0.03 s lag on thrust and
// torques (ideal allocation): flies 10 m on each axis and settles there.
TEST(CascadeController, FliesTenMetresOnRigidBodyWithMotorLag) {
  qc::CascadeController ctl;
  Attitude att;
  PointMass pm;
  double thrust = 1.49 * kG;
  Vector3d tau = Vector3d::Zero();
  const Vector3d D(10, 10, 10);
  double max_err = 0.0, max_tilt = 0.0;
  for (int k = 0; k < 15000; ++k) {
    const double t = k * kDt;
    const quadgnc::model::ReferenceSample ref = septic(t, 10.0, D);
    const qc::ControlOutput u = ctl.update(ref, {pm.p, pm.v, att.q, att.w}, kDt);
    const double a_thr = 1.0 - std::exp(-kDt / 0.03);
    thrust += (u.thrust_N - thrust) * a_thr;
    tau += (u.torque_body_Nm - tau) * a_thr;
    const Vector3d acc = att.q.toRotationMatrix().col(2) * thrust / 1.49 - Vector3d(0, 0, kG);
    pm.step(acc, kDt);
    rk4(att, tau, kDt);
    max_err = std::max(max_err, (pm.p - ref.p_local).norm());
    max_tilt = std::max(max_tilt, std::acos(att.q.toRotationMatrix()(2, 2)));
  }
  EXPECT_LT((pm.p - D).norm(), 0.01);
  EXPECT_LT(pm.v.norm(), 0.01);
  EXPECT_LT(max_err, 0.05);  // tracking error along the way
  EXPECT_LT(max_tilt, 15.0 * M_PI / 180.0);
  RecordProperty("max_tracking_error_m", std::to_string(max_err));
}
