#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>

#include "quadgnc/control/cascade_controller.hpp"
#include "quadgnc/error.hpp"
#include "support/allocation_counter.hpp"

namespace qc = quadgnc::control;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {
constexpr double kG = 9.81;
constexpr double kDt = 1e-3;  // inner rate 1 kHz
const Matrix3d kInertia = Vector3d(17.2e-3, 18.5e-3, 26.75e-3).asDiagonal();

// Tiny rigid-body attitude integrator (RK4, torque held over the step):
// q_dot = 0.5 q (x) (0, w),  I w_dot = tau - w x I w.
struct Attitude {
  Quaterniond q = Quaterniond::Identity();
  Vector3d w = Vector3d::Zero();
};
Attitude deriv(const Attitude& s, const Vector3d& tau) {
  Attitude d;
  const Quaterniond wq(0.0, s.w.x(), s.w.y(), s.w.z());
  d.q.coeffs() = 0.5 * (s.q * wq).coeffs();
  d.w = kInertia.inverse() * (tau - s.w.cross(kInertia * s.w));
  return d;
}
Attitude add(const Attitude& s, const Attitude& d, double h) {
  Attitude r;
  r.q.coeffs() = s.q.coeffs() + h * d.q.coeffs();
  r.w = s.w + h * d.w;
  return r;
}
void rk4(Attitude& s, const Vector3d& tau, double h) {
  const Attitude k1 = deriv(s, tau);
  const Attitude k2 = deriv(add(s, k1, h / 2), tau);
  const Attitude k3 = deriv(add(s, k2, h / 2), tau);
  const Attitude k4 = deriv(add(s, k3, h), tau);
  s.q.coeffs() += h / 6 * (k1.q.coeffs() + 2 * k2.q.coeffs() + 2 * k3.q.coeffs() + k4.q.coeffs());
  s.w += h / 6 * (k1.w + 2 * k2.w + 2 * k3.w + k4.w);
  s.q.normalize();
}
// First-order actuator lag, exact over one step.
void lag(Vector3d& actual, const Vector3d& cmd, double tau_m, double h) {
  if (tau_m <= 0.0) {
    actual = cmd;
    return;
  }
  actual += (cmd - actual) * (1.0 - std::exp(-h / tau_m));
}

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
// A flat reference with analytic derivatives (for attitude tracking).
quadgnc::model::ReferenceSample flat_ref(double t) {
  quadgnc::model::ReferenceSample r;
  const Vector3d amp(2.0, -1.5, 1.0), w(1.3, 0.9, 1.7), ph(0.2, 1.1, -0.4);
  for (int i = 0; i < 3; ++i) {
    const double x = w(i) * t + ph(i);
    r.a_local(i) = amp(i) * std::sin(x);
    r.jerk_local(i) = amp(i) * w(i) * std::cos(x);
    r.snap_local(i) = -amp(i) * w(i) * w(i) * std::sin(x);
  }
  r.yaw_rad = 0.3 + 0.5 * std::sin(0.7 * t);
  r.yaw_rate_radps = 0.35 * std::cos(0.7 * t);
  r.yaw_accel_radps2 = -0.245 * std::sin(0.7 * t);
  return r;
}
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

namespace {
// Point mass with ideal attitude: x'' = a_cmd + d, exact over each step.
struct PointMass {
  Vector3d p = Vector3d::Zero(), v = Vector3d::Zero();
  void step(const Vector3d& a, double h) {
    p += v * h + 0.5 * a * h * h;
    v += a * h;
  }
};
}  // namespace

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

TEST(AttitudeController, NonFiniteInputGivesZeroTorque) {
  const qc::AttitudeController ctl;
  const qc::AttitudeCommand c =
      ctl.update(Quaterniond::Identity(), Vector3d(NAN, 0, 0), Vector3d::Zero(),
                 Quaterniond::Identity(), Vector3d::Zero());
  EXPECT_EQ(c.torque_body_Nm, Vector3d::Zero());
}
