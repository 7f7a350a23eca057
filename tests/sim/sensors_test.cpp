#include "quadgnc/sim/sensors.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "quadgnc/error.hpp"
#include "quadgnc/math/rotation.hpp"
#include "support/allocation_counter.hpp"

namespace qs = quadgnc::sim;
using Eigen::Vector3d;

namespace {

constexpr double kDt = 1e-3;  // the physics step the suite is updated at

// A config with every error source off, so that a test switches on only what it checks.
qs::SensorSuiteConfig ideal() {
  qs::SensorSuiteConfig c;
  c.accel.noise_std_mps2 = 0;
  c.accel.bias_mps2.setZero();
  c.accel.bias_walk_mps2_per_sqrt_s = 0;
  c.accel.quantum_mps2 = 0;
  c.accel.latency_s = 0;
  c.gyro.noise_std_radps = 0;
  c.gyro.bias_radps.setZero();
  c.gyro.bias_walk_radps_per_sqrt_s = 0;
  c.gyro.quantum_radps = 0;
  c.gyro.latency_s = 0;
  c.mag.noise_std_uT = 0;
  c.mag.bias_uT.setZero();
  c.mag.quantum_uT = 0;
  c.mag.latency_s = 0;
  c.sonar.noise_std_m = 0;
  c.sonar.quantum_m = 0;
  c.sonar.latency_s = 0;
  c.gps.position_noise_m = 0;
  c.gps.velocity_noise_mps = 0;
  c.gps.altitude_noise_m = 0;
  c.gps.quantum_m = 0;
  c.gps.latency_s = 0;
  return c;
}

quadgnc::model::RigidBodyState hover(double z = 1.0) {
  quadgnc::model::RigidBodyState x;
  x.p_local = Vector3d(0, 0, z);
  return x;
}

const Vector3d kG(0, 0, 9.81);

struct Moments {
  double mean = 0, std = 0;
  int n = 0;
};
Moments moments(const std::vector<double>& v) {
  Moments m;
  m.n = static_cast<int>(v.size());
  for (double x : v) m.mean += x;
  m.mean /= m.n;
  for (double x : v) m.std += (x - m.mean) * (x - m.mean);
  m.std = std::sqrt(m.std / (m.n - 1));
  return m;
}

// Sample mean within 4.5 sigma/sqrt(N) of mu, sample std within 4.5 sigma/sqrt(2N) of sigma
// (Gaussian; a false failure has probability < 1e-5 per check).
void expect_gaussian(const std::vector<double>& v, double mu, double sigma, const char* what) {
  const Moments m = moments(v);
  ASSERT_GT(m.n, 1000) << what;
  EXPECT_NEAR(m.mean, mu, 4.5 * sigma / std::sqrt(m.n)) << what;
  EXPECT_NEAR(m.std, sigma, 4.5 * sigma / std::sqrt(2.0 * m.n)) << what;
}

}  // namespace

TEST(SensorNames, RoundTrip) {
  for (int i = 0; i < qs::kSensorCount; ++i) {
    const auto id = static_cast<qs::SensorId>(i);
    EXPECT_EQ(qs::sensor_from_name(qs::sensor_name(id)), id);
  }
  EXPECT_FALSE(qs::sensor_from_name("lidar").has_value());
}

TEST(SpecificForce, HoverFreeFallAndBodyForce) {
  const auto p = quadgnc::model::borea();
  qs::SimulatorConfig o;
  o.ground_contact = false;
  qs::Simulator sim(p, o);
  quadgnc::model::RigidBodyState s = hover(5.0);
  s.q_local_body = quadgnc::math::quaternion_from_angles(Vector3d(0.2, -0.1, 0.7));
  sim.reset(s);
  // Free fall: an accelerometer reads zero.
  sim.step_wrench(Vector3d::Zero(), Vector3d::Zero());
  EXPECT_LT(sim.specific_force_body().norm(), 1e-9);
  // A body force F reads F / m whatever the attitude and gravity.
  const Vector3d F(0.3, -0.2, 12.0);
  sim.step_wrench(F, Vector3d::Zero());
  EXPECT_LT((sim.specific_force_body() - F / p.mass_kg).norm(), 1e-6);
  // Resting on the ground: the reaction reads +g along local up.
  qs::Simulator ground(p);
  ground.step_wrench(Vector3d::Zero(), Vector3d::Zero());
  EXPECT_LT((ground.specific_force_body() - kG).norm(), 1e-12);
}

TEST(Sensors, WhiteNoiseMatchesConfiguredStd) {
  auto c = ideal();
  c.accel.noise_std_mps2 = 0.05;
  c.accel.bias_mps2 = Vector3d(0.1, -0.2, 0.3);
  c.gyro.noise_std_radps = 0.002;
  c.mag.noise_std_uT = 0.2;
  c.sonar.noise_std_m = 0.01;
  c.sonar.rate_hz = 200;
  c.gps.rate_hz = 200;
  c.gps.position_noise_m = 1.0;
  c.gps.velocity_noise_mps = 0.1;
  c.gps.altitude_noise_m = 2.0;
  qs::SensorSuite s(c);
  const auto x = hover(2.0);
  const Vector3d m_true = c.mag.field_local_uT;  // level, zero yaw: body = local
  std::vector<double> ax, az, gy, mx, son, gpx, gpz, gvy;
  for (int k = 1; k <= 40000; ++k) {
    s.update(k * kDt, x, kG);
    if (s.accel().fresh) {
      ax.push_back(s.accel().value.x());
      az.push_back(s.accel().value.z());
    }
    if (s.gyro().fresh) gy.push_back(s.gyro().value.y());
    if (s.mag().fresh) mx.push_back(s.mag().value.x());
    if (s.sonar().fresh) son.push_back(s.sonar().value(0));
    if (s.gps().fresh) {
      gpx.push_back(s.gps().value(0));
      gpz.push_back(s.gps().value(2));
      gvy.push_back(s.gps().value(4));
    }
  }
  expect_gaussian(ax, 0.1, 0.05, "accel x");
  expect_gaussian(az, 9.81 + 0.3, 0.05, "accel z");
  expect_gaussian(gy, 0.0, 0.002, "gyro y");
  expect_gaussian(mx, m_true.x(), 0.2, "mag x");
  expect_gaussian(son, 2.0, 0.01, "sonar");
  expect_gaussian(gpx, 0.0, 1.0, "gps x");
  expect_gaussian(gpz, 2.0, 2.0, "gps z");
  expect_gaussian(gvy, 0.0, 0.1, "gps vy");
  // The axes are independent streams: sample correlation ~ 0.
  double sxy = 0;
  const Moments mx_ = moments(ax), mz_ = moments(az);
  for (std::size_t i = 0; i < ax.size(); ++i) sxy += (ax[i] - mx_.mean) * (az[i] - mz_.mean);
  const double corr = sxy / ((mx_.n - 1) * mx_.std * mz_.std);
  EXPECT_LT(std::abs(corr), 4.5 / std::sqrt(static_cast<double>(ax.size())));
}

TEST(Sensors, RatesAreHonoured) {
  auto c = ideal();
  c.accel.rate_hz = 500;
  c.mag.rate_hz = 75;
  c.sonar.rate_hz = 20;
  c.gps.rate_hz = 5;
  qs::SensorSuite s(c);
  int n_acc = 0, n_gyro = 0, n_mag = 0, n_son = 0, n_gps = 0;
  const int steps = 10000;  // 10 s
  for (int k = 1; k <= steps; ++k) {
    s.update(k * kDt, hover(), kG);
    n_acc += s.accel().fresh;
    n_gyro += s.gyro().fresh;
    n_mag += s.mag().fresh;
    n_son += s.sonar().fresh;
    n_gps += s.gps().fresh;
  }
  // Sample instants k / rate in (0, 10]: rate * 10 of them, +-1 at the ends.
  EXPECT_NEAR(n_acc, 5000, 1);
  EXPECT_NEAR(n_gyro, 10000, 1);
  EXPECT_NEAR(n_mag, 750, 1);
  EXPECT_NEAR(n_son, 200, 1);
  EXPECT_NEAR(n_gps, 50, 1);
}

TEST(Sensors, LatencyDeliversTheValueSampledEarlier) {
  auto c = ideal();
  c.gps.latency_s = 0.15;
  c.sonar.latency_s = 0.05;
  c.gyro.latency_s = 0.002;
  qs::SensorSuite s(c);
  int checked = 0;
  for (int k = 1; k <= 5000; ++k) {
    const double t = k * kDt;
    quadgnc::model::RigidBodyState x =
        hover(1.0 + 0.1 * t);  // a ramp: the value tells the sample time
    x.p_local.x() = t;
    x.w_body = Vector3d(t, 0, 0);
    s.update(t, x, kG);
    if (s.gps().fresh) {
      EXPECT_NEAR(s.gps().t_delivered_s - s.gps().t_sample_s, 0.15, 1e-9);
      EXPECT_NEAR(t - s.gps().t_sample_s, 0.15, kDt + 1e-9);
      EXPECT_NEAR(s.gps().value(0), s.gps().t_sample_s, 1e-12);
      ++checked;
    }
    if (s.sonar().fresh) {
      EXPECT_NEAR(t - s.sonar().t_sample_s, 0.05, kDt + 1e-9);
      EXPECT_NEAR(s.sonar().value(0), 1.0 + 0.1 * s.sonar().t_sample_s, 1e-12);
    }
    if (s.gyro().fresh && t > 0.01) {
      EXPECT_NEAR(s.gyro().value.x(), t - 0.002, 1e-9);
    }
  }
  EXPECT_GE(checked, 24);
}

TEST(Sensors, QuantisationStep) {
  auto c = ideal();
  c.accel.quantum_mps2 = 0.01;
  c.accel.noise_std_mps2 = 0.05;
  c.sonar.quantum_m = 0.01;
  qs::SensorSuite s(c);
  for (int k = 1; k <= 2000; ++k) {
    s.update(k * kDt, hover(1.23456), Vector3d(0.1234, 0, 9.81));
    const Vector3d a = s.accel().value / 0.01;
    EXPECT_LT((a - a.array().round().matrix()).norm(), 1e-9);
    if (s.sonar().fresh) {
      EXPECT_NEAR(s.sonar().value(0), 1.23, 1e-12);
    }
  }
  // Without noise the reading is the nearest step.
  auto c2 = ideal();
  c2.accel.quantum_mps2 = 0.01;
  qs::SensorSuite s2(c2);
  s2.update(kDt, hover(), Vector3d(0.1234, -0.0151, 9.8149));
  EXPECT_LT((s2.accel().value - Vector3d(0.12, -0.02, 9.81)).norm(), 1e-12);
}

TEST(Sensors, DropoutProducesNoMeasurement) {
  auto c = ideal();
  c.faults_of(qs::SensorId::kGps).add_dropout(2.0, 3.0);
  c.faults_of(qs::SensorId::kGyroscope).add_dropout(1.0, 0.5);
  qs::SensorSuite s(c);
  int gps_before = 0, gps_after = 0, gyro_in = 0;
  for (int k = 1; k <= 8000; ++k) {
    const double t = k * kDt;
    s.update(t, hover(), kG);
    if (s.gps().fresh) {
      EXPECT_FALSE(s.gps().t_sample_s >= 2.0 && s.gps().t_sample_s < 5.0) << t;
      (t < 2.0 ? gps_before : gps_after) += 1;
    }
    if (s.gyro().fresh && t >= 1.0 && t < 1.5) ++gyro_in;
  }
  EXPECT_EQ(gyro_in, 0);
  EXPECT_GE(gps_before, 9);
  EXPECT_GE(gps_after, 14);  // it comes back at 5 s
}

TEST(Sensors, StuckRepeatsTheLastValue) {
  auto c = ideal();
  c.gyro.noise_std_radps = 0.01;
  c.faults_of(qs::SensorId::kGyroscope).stuck_from_s = 1.0;
  qs::SensorSuite s(c);
  Vector3d last = Vector3d::Zero();
  int repeated = 0;
  for (int k = 1; k <= 3000; ++k) {
    const double t = k * kDt;
    quadgnc::model::RigidBodyState x = hover();
    x.w_body = Vector3d(std::sin(t), 0.5 * t, 0);
    s.update(t, x, kG);
    ASSERT_TRUE(s.gyro().fresh);  // a stuck sensor still reports
    if (t < 1.0 - 1e-9) {
      last = s.gyro().value;
    } else {
      EXPECT_EQ(s.gyro().value, last) << t;
      ++repeated;
    }
  }
  EXPECT_GE(repeated, 2000);
}

TEST(Sensors, SonarOutOfRangeGivesNothing) {
  auto c = ideal();
  qs::SensorSuite s(c);
  int fresh = 0;
  for (int k = 1; k <= 1000; ++k) {
    s.update(k * kDt, hover(k < 500 ? 0.1 : 6.0), kG);  // below min, then above max
    fresh += s.sonar().fresh;
  }
  EXPECT_EQ(fresh, 0);
  // Tilted: the slant range z / cos(tilt).
  qs::SensorSuite s2(c);
  quadgnc::model::RigidBodyState x = hover(2.0);
  x.q_local_body = quadgnc::math::quaternion_from_angles(Vector3d(0.3, 0.0, 0.0));
  for (int k = 1; k <= 100; ++k) s2.update(k * kDt, x, kG);
  EXPECT_NEAR(s2.sonar().value(0), 2.0 / std::cos(0.3), 1e-12);
}

TEST(Sensors, MagnetometerIsTheFieldInBody) {
  auto c = ideal();
  qs::SensorSuite s(c);
  quadgnc::model::RigidBodyState x = hover();
  x.q_local_body = quadgnc::math::quaternion_from_angles(Vector3d(0.1, -0.2, 2.0));
  for (int k = 1; k <= 20; ++k) s.update(k * kDt, x, kG);
  const Vector3d expected = x.q_local_body.conjugate() * c.mag.field_local_uT;
  EXPECT_LT((s.mag().value - expected).norm(), 1e-12);
}

TEST(Sensors, BiasRandomWalkGrowsAsSqrtTime) {
  auto c = ideal();
  c.gyro.bias_walk_radps_per_sqrt_s = 1e-3;
  std::vector<double> b;
  const double T = 4.0;
  for (std::uint64_t seed = 1; seed <= 150; ++seed) {
    c.seed = seed;
    qs::SensorSuite s(c);
    for (int k = 1; k <= static_cast<int>(T / kDt); ++k) s.update(k * kDt, hover(), kG);
    for (int i = 0; i < 3; ++i) b.push_back(s.gyro_bias()(i));
  }
  // 450 draws of N(0, (1e-3 sqrt(T))^2): std within 4.5 / sqrt(2 N) relative.
  const Moments m = moments(b);
  const double sigma = 1e-3 * std::sqrt(T);
  EXPECT_NEAR(m.std, sigma, 4.5 * sigma / std::sqrt(2.0 * m.n));
  EXPECT_NEAR(m.mean, 0.0, 4.5 * sigma / std::sqrt(m.n));
}

TEST(Sensors, ReproducibleFromOneSeed) {
  qs::SensorSuiteConfig c;  // the defaults: every error source on
  auto run = [&](std::uint64_t seed) {
    c.seed = seed;
    qs::SensorSuite s(c);
    std::vector<double> out;
    for (int k = 1; k <= 1000; ++k) {
      s.update(k * kDt, hover(), kG);
      out.push_back(s.accel().value.x());
      out.push_back(s.mag().value.y());
      if (s.gps().fresh) out.push_back(s.gps().value(0));
    }
    return out;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

TEST(Sensors, UpdateAllocatesNothing) {
  qs::SensorSuiteConfig c;
  c.faults_of(qs::SensorId::kGps).add_dropout(0.5, 0.2);
  c.faults_of(qs::SensorId::kMagnetometer).stuck_from_s = 0.7;
  qs::SensorSuite s(c);
  quadgnc::test::AllocationScope scope;
  for (int k = 1; k <= 2000; ++k) s.update(k * kDt, hover(), kG);
  EXPECT_EQ(scope.count(), 0u);
}

TEST(Sensors, BadConfigNamesTheField) {
  auto expect_field = [](qs::SensorSuiteConfig c, const char* field) {
    try {
      qs::SensorSuite s(c);
      ADD_FAILURE() << "accepted, expected " << field;
    } catch (const quadgnc::InputError& e) {
      EXPECT_EQ(e.field(), field);
    }
  };
  qs::SensorSuiteConfig c;
  c.gps.rate_hz = 0;
  expect_field(c, "sensors.gps.rate_hz");
  c = {};
  c.accel.noise_std_mps2 = -1;
  expect_field(c, "sensors.accel.noise_std_mps2");
  c = {};
  c.sonar.max_range_m = 0.1;
  expect_field(c, "sensors.sonar.max_range_m");
  c = {};
  c.gyro.latency_s = 1.0;  // 1000 samples in flight
  expect_field(c, "sensors.gyro.latency_s");
  c = {};
  c.mag.field_local_uT = Vector3d(0, 0, -40);
  expect_field(c, "sensors.mag.field_local_uT");
  qs::SensorFaults f;
  EXPECT_THROW(f.add_dropout(1.0, 0.0), quadgnc::InputError);
  EXPECT_THROW(f.add_dropout(-1.0, 1.0), quadgnc::InputError);
}

TEST(Sensors, ClocksStartAtANegativeTimeForPreflight) {
  auto c = ideal();
  c.gps.rate_hz = 5;
  qs::SensorSuite s(c, -1.0);
  int n = 0;
  double first = 1e9;
  for (int k = -999; k <= 0; ++k) {
    s.update(k * kDt, hover(), kG);
    if (s.gps().fresh) {
      first = std::min(first, s.gps().t_sample_s);
      ++n;
    }
  }
  // The instant -1.0 is taken at the first update (-0.999), then -0.8, ..., 0.
  EXPECT_NEAR(first, -0.999, 1e-9);
  EXPECT_EQ(n, 6);
}
