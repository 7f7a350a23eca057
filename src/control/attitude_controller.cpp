#include "quadgnc/control/attitude_controller.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "quadgnc/error.hpp"

namespace quadgnc::control {

AttitudeController::AttitudeController(const AttitudeControllerConfig& p) : params_(p) {
  const Eigen::Matrix3d& I = p.inertia_kgm2;
  if (!I.allFinite() || (I - I.transpose()).norm() > 1e-12 * I.norm())
    throw InputError("inertia_kgm2", "must be finite and symmetric");
  if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I).eigenvalues().minCoeff() <= 0.0)
    throw InputError("inertia_kgm2", "must be positive definite");
  const auto& wn = p.gains.natural_frequency_radps;
  const auto& z = p.gains.damping;
  if (!wn.allFinite() || (wn.array() <= 0.0).any())
    throw InputError("gains.natural_frequency_radps", "must be positive and finite");
  if (!z.allFinite() || (z.array() <= 0.0).any())
    throw InputError("gains.damping", "must be positive and finite");
  if (p.torque_max_Nm.hasNaN() || (p.torque_max_Nm.array() <= 0.0).any())
    throw InputError("torque_max_Nm", "must be positive (infinite = no clamp)");
  kq_ = 2.0 * I * wn.cwiseProduct(wn).asDiagonal();
  kw_ = 2.0 * I * z.cwiseProduct(wn).asDiagonal();
}

AttitudeCommand AttitudeController::update(const Eigen::Quaterniond& q_des_in,
                                           const Eigen::Vector3d& w_des,
                                           const Eigen::Vector3d& w_dot_des,
                                           const Eigen::Quaterniond& q_in,
                                           const Eigen::Vector3d& w) const noexcept {
  AttitudeCommand out;
  if (!q_des_in.coeffs().allFinite() || !q_in.coeffs().allFinite() || !w_des.allFinite() ||
      !w_dot_des.allFinite() || !w.allFinite())
    return out;
  const Eigen::Quaterniond q_des = q_des_in.normalized();
  const Eigen::Quaterniond q = q_in.normalized();
  const Eigen::Quaterniond qe = q_des.conjugate() * q;  // desired body -> actual body
  const double sgn = qe.w() >= 0.0 ? 1.0 : -1.0;
  const Eigen::Vector3d qv = sgn * qe.vec();
  const Eigen::Matrix3d re_t = qe.toRotationMatrix().transpose();
  const Eigen::Vector3d w_d = re_t * w_des;
  const Eigen::Vector3d w_dot_d = re_t * w_dot_des;
  out.error_rotation_body = 2.0 * qv;
  out.rate_error_body = w - w_d;
  Eigen::Vector3d tau = -kq_ * qv - kw_ * out.rate_error_body;
  if (params_.feedforward) {
    const Eigen::Matrix3d& I = params_.inertia_kgm2;
    tau += w.cross(I * w) - I * (w.cross(w_d) - w_dot_d);
  }
  for (int i = 0; i < 3; ++i) {
    const double lim = params_.torque_max_Nm(i);
    if (std::abs(tau(i)) > lim) {
      tau(i) = std::clamp(tau(i), -lim, lim);
      out.torque_limited = true;
    }
  }
  out.torque_body_Nm = tau;
  return out;
}

}  // namespace quadgnc::control
