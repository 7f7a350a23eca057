#include "quadgnc/control/torque_disturbance_estimator.hpp"

#include <cmath>
#include <numbers>

#include "quadgnc/error.hpp"

namespace quadgnc::control {

TorqueDisturbanceEstimator::TorqueDisturbanceEstimator(double w, double Ts,
                                                       const Eigen::Matrix3d& inertia_kgm2)
    : Ts_(Ts), I_(inertia_kgm2), I_inv_(inertia_kgm2.inverse()) {
  if (!std::isfinite(Ts) || Ts <= 0.0) {
    throw InputError("emc.sample_time_s", "must be positive and finite");
  }
  if (!std::isfinite(w) || w <= 0.0 || w > 50.0 || 1.25 * w * Ts >= std::numbers::pi) {
    throw InputError("emc.attitude_bandwidth_radps",
                     "must be in (0, 50] rad/s and below the Nyquist rate of the sample time");
  }
  const double z1 = std::exp(-w * Ts), z2 = std::exp(-1.25 * w * Ts);
  l1_ = 2.0 - (z1 + z2);
  l2_ = (z1 * z2 - 1.0 + l1_) / Ts;
}

void TorqueDisturbanceEstimator::reset(const Eigen::Vector3d& w_body) noexcept {
  w_hat_ = w_body.head<2>();
  d_hat_.setZero();
  e_.setZero();
}

void TorqueDisturbanceEstimator::correct(const Eigen::Vector3d& w_body) noexcept {
  e_ = w_body.head<2>() - w_hat_;
}

void TorqueDisturbanceEstimator::predict(const Eigen::Vector3d& torque_cmd_body_Nm,
                                         const Eigen::Vector3d& w_body) noexcept {
  const Eigen::Vector3d u = I_inv_ * (torque_cmd_body_Nm - w_body.cross(I_ * w_body));
  w_hat_ += Ts_ * (u.head<2>() + d_hat_) + l1_ * e_;
  d_hat_ += l2_ * e_;
}

Eigen::Vector3d TorqueDisturbanceEstimator::torque_body_Nm() const noexcept {
  return I_ * Eigen::Vector3d(d_hat_.x(), d_hat_.y(), 0.0);
}

Eigen::Matrix2d TorqueDisturbanceEstimator::error_dynamics() const noexcept {
  Eigen::Matrix2d M;
  M << 1.0 - l1_, Ts_, -l2_, 1.0;
  return M;
}

}  // namespace quadgnc::control
