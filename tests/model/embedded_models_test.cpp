#include "quadgnc/model/embedded_models.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "quadgnc/error.hpp"

namespace qmod = quadgnc::model;

TEST(EmbeddedModels, EulerWithUnitTsIsThePrintedVerticalAndSpin) {
  const auto v = qmod::make_vertical_model(1.0, 9.81, qmod::Discretisation::kForwardEuler);
  Eigen::Matrix3d A;
  A << 1, 1, 0, 0, 1, 1, 0, 0, 1;
  Eigen::Matrix<double, 3, 2> G;
  G << 0, 0, 0, 1, 1, 0;
  EXPECT_EQ(v.A, A);
  EXPECT_EQ(v.B, Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(v.G, G);
  EXPECT_EQ(v.c, Eigen::Vector3d(0, -9.81, 0));
  const auto s = qmod::make_spin_model(1.0, qmod::Discretisation::kForwardEuler);
  Eigen::Matrix<double, 3, 2> Gs;
  Gs << 0, 0, 1, 0, 0, 1;
  EXPECT_EQ(s.A, A);
  EXPECT_EQ(s.G, Gs);
  EXPECT_THROW((void)qmod::make_vertical_model(0.0), quadgnc::InputError);
  EXPECT_THROW((void)qmod::make_horizontal_model(-1.0, 9.81), quadgnc::InputError);
}

// Vertical: double integrator with constant disturbance and gravity.
TEST(EmbeddedModels, VerticalStepResponseMatchesContinuous) {
  const double Ts = 0.1, g = 9.81, u = 10.5, D0 = -0.3, z0 = 1.0, v0 = 0.2;
  auto z_exact = [&](double t) { return z0 + v0 * t + 0.5 * (u - g + D0) * t * t; };
  const auto zoh = qmod::make_vertical_model(Ts, g);
  qmod::VerticalModel::State x(z0, v0, D0);
  for (int k = 1; k <= 100; ++k) {
    x = zoh.step(x, qmod::VerticalModel::Input(u));
    EXPECT_NEAR(x(0), z_exact(k * Ts), 1e-11);
    EXPECT_NEAR(x(1), v0 + (u - g + D0) * k * Ts, 1e-12);
    EXPECT_EQ(x(2), D0);
  }
  EXPECT_DOUBLE_EQ(zoh.output(x)(0), x(0));
  // Forward Euler: first-order error in position, exact velocity.
  double err_prev = 0;
  for (double ts : {0.1, 0.05, 0.025}) {
    const auto eu = qmod::make_vertical_model(ts, g, qmod::Discretisation::kForwardEuler);
    qmod::VerticalModel::State y(z0, v0, D0);
    const int N = static_cast<int>(std::lround(2.0 / ts));
    for (int k = 0; k < N; ++k) y = eu.step(y, qmod::VerticalModel::Input(u));
    EXPECT_NEAR(y(1), v0 + (u - g + D0) * 2.0, 1e-11);
    const double err = std::abs(y(0) - z_exact(2.0));
    // Closed form of the Euler error: a T_s t / 2.
    EXPECT_NEAR(err, 0.5 * std::abs(u - g + D0) * ts * 2.0, 1e-10);
    if (err_prev > 0) {
      EXPECT_NEAR(err_prev / err, 2.0, 1e-6);
    }
    err_prev = err;
  }
}

TEST(EmbeddedModels, SpinRespondsToNoiseOnTheRightStates) {
  const auto s = qmod::make_spin_model(0.01);
  const qmod::SpinModel::State x(0.1, 0.0, 0.0);
  // w2 -> D_psi ramps, which then drives Gamma and psi.
  auto y = s.step(x, qmod::SpinModel::Input(0.0), qmod::SpinModel::Noise(0.0, 1.0));
  EXPECT_NEAR(y(2), 0.01, 1e-15);
  EXPECT_NEAR(y(1), 0.5e-4, 1e-15);
  EXPECT_NEAR(y(0), 0.1 + 1e-6 / 6, 1e-15);
  const double u = 2.0, D = 0.5;
  qmod::SpinModel::State z(0.0, 0.1, D);
  for (int k = 1; k <= 50; ++k) {
    z = s.step(z, qmod::SpinModel::Input(u));
    const double t = k * 0.01;
    EXPECT_NEAR(z(0), 0.1 * t + 0.5 * (u + D) * t * t, 1e-13);
  }
}

// Horizontal: chain x <- v <- alpha q <- Omega <- (u + D1) <- D2, plus D3.
TEST(EmbeddedModels, HorizontalStepResponseMatchesContinuousPolynomial) {
  const double Ts = 0.05, alpha = 9.81, u = 0.4;
  qmod::HorizontalModel::State x0;
  x0 << 0.5, -0.2, 0.01, 0.03, -0.1, 0.02, 0.15;  // x v q Omega D1 D2 D3
  const auto m = qmod::make_horizontal_model(Ts, alpha);
  auto exact = [&](double t) {
    const double a = u + x0(4), d2 = x0(5), d3 = x0(6);
    qmod::HorizontalModel::State s;
    s(3) = x0(3) + a * t + d2 * t * t / 2;
    s(2) = x0(2) + x0(3) * t + a * t * t / 2 + d2 * std::pow(t, 3) / 6;
    const double iq =
        x0(2) * t + x0(3) * t * t / 2 + a * std::pow(t, 3) / 6 + d2 * std::pow(t, 4) / 24;
    const double iiq = x0(2) * t * t / 2 + x0(3) * std::pow(t, 3) / 6 + a * std::pow(t, 4) / 24 +
                       d2 * std::pow(t, 5) / 120;
    s(1) = x0(1) + alpha * iq + d3 * t;
    s(0) = x0(0) + x0(1) * t + alpha * iiq + d3 * t * t / 2;
    s(4) = x0(4) + d2 * t;
    s(5) = d2;
    s(6) = d3;
    return s;
  };
  qmod::HorizontalModel::State x = x0;
  for (int k = 1; k <= 60; ++k) {
    x = m.step(x, qmod::HorizontalModel::Input(u));
    EXPECT_LT((x - exact(k * Ts)).norm(), 1e-11) << k;
  }
  const auto y = m.output(x);
  EXPECT_EQ(y(0), x(0));
  EXPECT_EQ(y(1), x(2));
  // alpha really is a parameter: the q -> v coupling scales with it.
  const auto m2 = qmod::make_horizontal_model(Ts, 2 * alpha);
  EXPECT_NEAR(m2.A(1, 2), 2 * m.A(1, 2), 1e-15);
  EXPECT_NEAR(m.A(1, 2), alpha * Ts, 1e-15);
}
