#include "quadgnc/control/torque_disturbance_estimator.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>

#include "quadgnc/error.hpp"
#include "quadgnc/model/vehicle_config.hpp"

namespace quadgnc::control {
namespace {

// The error dynamics A - L C have exactly the designed poles exp(-w {1, 1.25} Ts).
TEST(TorqueDisturbanceEstimator, ErrorDynamicsHaveTheDesignedPoles) {
  const Eigen::Matrix3d I = model::VehicleConfig{}.inertia_kgm2;
  for (double Ts : {1e-3, 5e-3, 2e-2}) {
    for (double w : {1.0, 5.0, 20.0}) {
      const TorqueDisturbanceEstimator est(w, Ts, I);
      Eigen::EigenSolver<Eigen::Matrix2d> es(est.error_dynamics());
      std::array<double, 2> z{es.eigenvalues()[0].real(), es.eigenvalues()[1].real()};
      std::sort(z.begin(), z.end());
      EXPECT_NEAR(es.eigenvalues()[0].imag(), 0.0, 1e-9);
      EXPECT_NEAR(z[0], std::exp(-1.25 * w * Ts), 1e-9) << "Ts " << Ts << " w " << w;
      EXPECT_NEAR(z[1], std::exp(-w * Ts), 1e-9) << "Ts " << Ts << " w " << w;
    }
  }
}

// A rigid body under a constant unknown torque: the estimate converges to it,
// through the gyroscopic coupling of a spinning body.
TEST(TorqueDisturbanceEstimator, ConvergesToAConstantTorqueOnASpinningBody) {
  const Eigen::Matrix3d I = model::VehicleConfig{}.inertia_kgm2;
  const double Ts = 1e-3;
  TorqueDisturbanceEstimator est(5.0, Ts, I);
  const Eigen::Vector3d tau_d(0.02, -0.035, 0.0);  // N m, unknown to the estimator
  Eigen::Vector3d w(0.0, 0.0, 0.5);                // a slow yaw spin
  est.reset(w);
  const Eigen::Matrix3d I_inv = I.inverse();
  for (int k = 0; k < 4000; ++k) {  // 4 s = 20 time constants of the slow pole
    const Eigen::Vector3d tau_cmd(0.01 * std::sin(0.003 * k), -0.005, 0.0);
    est.correct(w);
    est.predict(tau_cmd, w);
    // Plant: Euler's equations, RK4 over the sample with the torque held.
    auto f = [&](const Eigen::Vector3d& x) {
      return Eigen::Vector3d(I_inv * (tau_cmd + tau_d - x.cross(I * x)));
    };
    const Eigen::Vector3d k1 = f(w), k2 = f(w + 0.5 * Ts * k1), k3 = f(w + 0.5 * Ts * k2),
                          k4 = f(w + Ts * k3);
    w += Ts / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  // The model's zero-order hold of w x I w over 1 ms leaves ~1e-5 N m.
  EXPECT_NEAR(est.torque_body_Nm().x(), tau_d.x(), 2e-4);
  EXPECT_NEAR(est.torque_body_Nm().y(), tau_d.y(), 2e-4);
  EXPECT_EQ(est.torque_body_Nm().z(), 0.0);
}

TEST(TorqueDisturbanceEstimator, BadDesignsNameTheField) {
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (double w : {0.0, -1.0, 60.0, std::nan("")}) {
    try {
      (void)TorqueDisturbanceEstimator(w, 1e-3, I);
      ADD_FAILURE() << "w = " << w;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "emc.attitude_bandwidth_radps");
    }
  }
  EXPECT_THROW((void)TorqueDisturbanceEstimator(5.0, 0.0, I), InputError);
}

}  // namespace
}  // namespace quadgnc::control
