// Attitude controller (thesis ch. 5): gains from the design, step responses
// against the second- and third-order models, shortest rotation, flatness
// feed-forward, non-finite input.
#include "quadgnc/control/attitude_controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>

#include "control_plants.hpp"
#include "quadgnc/control/flatness.hpp"
#include "quadgnc/error.hpp"
#include "support/allocation_counter.hpp"

namespace qc = quadgnc::control;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

using namespace quadgnc::test_support;  // kG, kDt, Attitude, rk4, lag, flat_ref, PointMass

namespace {
struct StepMetrics {
  double overshoot = 0.0;   // fraction
  double settling_s = 0.0;  // 2 %
};
// Metrics of y(t) -> 1 sampled every kDt.
StepMetrics metrics(const std::function<double(int)>& y, int n) {
  StepMetrics m;
  double peak = 0.0;
  for (int k = 0; k < n; ++k) {
    peak = std::max(peak, y(k));
    if (std::abs(y(k) - 1.0) > 0.02) m.settling_s = (k + 1) * kDt;
  }
  m.overshoot = peak - 1.0;
  return m;
}

// Prediction from the linear design model, integrated independently:
// theta'' = -wn^2 (theta - 1) - 2 zeta wn theta' through an optional lag.
StepMetrics predicted(double wn, double zeta, double tau_m, double t_end) {
  const int sub = 100;
  const double h = kDt / sub;
  double th = 0, w = 0, acc = 0;
  std::vector<double> y;
  const int n = static_cast<int>(t_end / kDt);
  for (int k = 0; k < n; ++k) {
    const double cmd = -wn * wn * (th - 1.0) - 2 * zeta * wn * w;  // ZOH at 1 kHz
    for (int i = 0; i < sub; ++i) {
      acc = tau_m > 0 ? acc + (cmd - acc) * (1 - std::exp(-h / tau_m)) : cmd;
      w += h * acc;
      th += h * w;
    }
    y.push_back(th);
  }
  return metrics([&](int k) { return y[k]; }, n);
}

// Attitude step of `angle` about body axis `axis` with the default gains.
StepMetrics simulate_step(int axis, double angle, double tau_m, double t_end) {
  const qc::AttitudeController ctl;
  Attitude s;
  const Quaterniond q_des(Eigen::AngleAxisd(angle, Vector3d::Unit(axis)));
  Vector3d tau_actual = Vector3d::Zero();
  std::vector<double> y;
  const int n = static_cast<int>(t_end / kDt);
  for (int k = 0; k < n; ++k) {
    const qc::AttitudeCommand c = ctl.update(q_des, Vector3d::Zero(), Vector3d::Zero(), s.q, s.w);
    const int sub = 10;
    for (int i = 0; i < sub; ++i) {
      lag(tau_actual, c.torque_body_Nm, tau_m, kDt / sub);
      rk4(s, tau_actual, kDt / sub);
    }
    // Response as a fraction of the step: rotation from start about `axis`.
    const Eigen::AngleAxisd aa(s.q);
    y.push_back(aa.angle() * aa.axis()(axis) / angle);
  }
  return metrics([&](int k) { return y[k]; }, n);
}
}  // namespace

TEST(AttitudeController, GainsFollowTheDesign) {
  const qc::AttitudeController ctl;
  EXPECT_NEAR(ctl.kq()(0, 0), 2 * 17.2e-3 * 100, 1e-12);
  EXPECT_NEAR(ctl.kq()(2, 2), 2 * 26.75e-3 * 16, 1e-12);
  EXPECT_NEAR(ctl.kw()(1, 1), 2 * 18.5e-3 * 0.9 * 10, 1e-12);
  EXPECT_NEAR(ctl.kw()(2, 2), 2 * 26.75e-3 * 4, 1e-12);
}

TEST(AttitudeController, StepResponseMatchesSecondOrderDesign) {
  // Roll and pitch: wn = 10, zeta = 0.9 -> overshoot exp(-pi zeta/sqrt(1-zeta^2)) = 0.15 %.
  const double os_theory = std::exp(-M_PI * 0.9 / std::sqrt(1 - 0.81));
  const StepMetrics pred = predicted(10.0, 0.9, 0.0, 3.0);
  EXPECT_NEAR(pred.overshoot, os_theory, 2e-4);
  for (int axis : {0, 1}) {
    const StepMetrics m = simulate_step(axis, 0.2, 0.0, 3.0);
    EXPECT_NEAR(m.overshoot, pred.overshoot, 1e-3) << "axis " << axis;
    EXPECT_NEAR(m.settling_s, pred.settling_s, 0.02) << "axis " << axis;
    EXPECT_NEAR(m.settling_s, 0.47, 0.03);
    RecordProperty("axis" + std::to_string(axis) + "_overshoot", std::to_string(m.overshoot));
    RecordProperty("axis" + std::to_string(axis) + "_settling_s", std::to_string(m.settling_s));
  }
  RecordProperty("predicted_settling_s", std::to_string(pred.settling_s));
  // Yaw: wn = 4, zeta = 1 (no overshoot, ~1.46 s).
  const StepMetrics py = predicted(4.0, 1.0, 0.0, 4.0);
  const StepMetrics my = simulate_step(2, 0.2, 0.0, 4.0);
  EXPECT_LT(my.overshoot, 1e-3);
  EXPECT_NEAR(my.settling_s, py.settling_s, 0.03);
  EXPECT_NEAR(my.settling_s, 1.46, 0.05);
  RecordProperty("yaw_settling_s", std::to_string(my.settling_s));
  RecordProperty("yaw_predicted_settling_s", std::to_string(py.settling_s));
}

TEST(AttitudeController, StepResponseWithMotorLagMatchesThirdOrderModel) {
  const StepMetrics pred = predicted(10.0, 0.9, 0.03, 3.0);
  for (int axis : {0, 1}) {
    const StepMetrics m = simulate_step(axis, 0.2, 0.03, 3.0);
    EXPECT_LT(m.overshoot, 0.01) << "axis " << axis;
    EXPECT_NEAR(m.overshoot, pred.overshoot, 2e-3);
    EXPECT_NEAR(m.settling_s, pred.settling_s, 0.03) << "axis " << axis;
    EXPECT_LT(m.settling_s, 0.6);
    RecordProperty("lag_axis" + std::to_string(axis) + "_overshoot", std::to_string(m.overshoot));
    RecordProperty("lag_axis" + std::to_string(axis) + "_settling_s", std::to_string(m.settling_s));
  }
  RecordProperty("lag_predicted_settling_s", std::to_string(pred.settling_s));
  RecordProperty("lag_predicted_overshoot", std::to_string(pred.overshoot));
}

TEST(AttitudeController, LargeErrorTakesShortRotation) {
  const qc::AttitudeController ctl;
  // 350 deg about x is -10 deg: the torque must push towards -x... i.e. the
  // error is +10 deg about x (actual ahead of desired by 10 deg).
  const Quaterniond q_des(Eigen::AngleAxisd(350.0 * M_PI / 180.0, Vector3d::UnitX()));
  const qc::AttitudeCommand c = ctl.update(q_des, Vector3d::Zero(), Vector3d::Zero(),
                                           Quaterniond::Identity(), Vector3d::Zero());
  EXPECT_NEAR(c.error_rotation_body.x(), 2 * std::sin(5.0 * M_PI / 180.0), 1e-12);
  EXPECT_LT(c.torque_body_Nm.x(), 0.0);
  // Same for -q_des (double cover).
  const Quaterniond neg(-q_des.w(), -q_des.x(), -q_des.y(), -q_des.z());
  const qc::AttitudeCommand c2 = ctl.update(neg, Vector3d::Zero(), Vector3d::Zero(),
                                            Quaterniond::Identity(), Vector3d::Zero());
  EXPECT_LT((c2.torque_body_Nm - c.torque_body_Nm).norm(), 1e-12);
}

namespace {
double track_flat(bool feedforward) {
  qc::AttitudeControllerConfig p;
  p.feedforward = feedforward;
  const qc::AttitudeController ctl(p);
  const qc::FlatnessConfig fp;
  qc::FlatState d = qc::flat_state_or_throw(fp, flat_ref(0.0));
  Attitude s;
  s.q = d.q_local_body;
  s.w = d.w_body;
  double worst = 0.0;
  for (int k = 0; k < 5000; ++k) {
    d = qc::flat_state_or_throw(fp, flat_ref(k * kDt));
    const Vector3d wd = feedforward ? d.w_body : Vector3d::Zero();
    const Vector3d wdd = feedforward ? d.w_dot_body : Vector3d::Zero();
    const qc::AttitudeCommand c = ctl.update(d.q_local_body, wd, wdd, s.q, s.w);
    worst = std::max(worst, c.error_rotation_body.norm());
    rk4(s, c.torque_body_Nm, kDt);
  }
  return worst;
}
}  // namespace

TEST(AttitudeController, FeedforwardTracksFlatnessTrajectory) {
  const double with_ff = track_flat(true);
  const double without = track_flat(false);
  // Only the 1 ms zero-order hold of the torque separates the loop from the
  // reference when the feed-forward is exact.
  EXPECT_LT(with_ff, 1e-3);
  EXPECT_GT(without, 20 * with_ff);
  RecordProperty("worst_error_with_ff_rad", std::to_string(with_ff));
  RecordProperty("worst_error_without_ff_rad", std::to_string(without));
}

TEST(AttitudeController, NonFiniteInputGivesZeroTorque) {
  const qc::AttitudeController ctl;
  const qc::AttitudeCommand c =
      ctl.update(Quaterniond::Identity(), Vector3d(NAN, 0, 0), Vector3d::Zero(),
                 Quaterniond::Identity(), Vector3d::Zero());
  EXPECT_EQ(c.torque_body_Nm, Vector3d::Zero());
}
