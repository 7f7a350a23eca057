#include "quadgnc/control/emc_estimator.hpp"

#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::control {
namespace {

ChainNoiseEstimator make_channel(const ChainNoiseEstimator::Model& m, double w, bool wrap,
                                 const char* field) {
  try {
    return ChainNoiseEstimator(m, w, wrap);
  } catch (const InputError& e) {
    const std::string msg = e.what();
    throw InputError(field, msg.substr(msg.find(": ") + 2));
  }
}

}  // namespace

EmcEstimator::EmcEstimator(const EmcConfig& p, double g) {
  if (!std::isfinite(p.sample_time_s) || p.sample_time_s <= 0.0) {
    throw InputError("emc.sample_time_s", "must be positive and finite");
  }
  const double Ts = p.sample_time_s;
  const auto horizontal = model::make_vertical_model(Ts, 0.0, p.discretisation);
  const auto vertical = model::make_vertical_model(Ts, g, p.discretisation);
  const auto spin = model::make_spin_model(Ts, p.discretisation);
  const char* wt = "emc.translation_bandwidth_radps";
  ch_[0] = make_channel(horizontal, p.translation_bandwidth_radps, false, wt);
  ch_[1] = make_channel(horizontal, p.translation_bandwidth_radps, false, wt);
  ch_[2] = make_channel(vertical, p.translation_bandwidth_radps, false, wt);
  ch_[kYaw] = make_channel(spin, p.yaw_bandwidth_radps, true, "emc.yaw_bandwidth_radps");
}

void EmcEstimator::reset(const Eigen::Vector3d& p, const Eigen::Vector3d& v, double yaw,
                         double yaw_rate) noexcept {
  for (int i = 0; i < 3; ++i) ch_[static_cast<std::size_t>(i)].reset(p(i), v(i));
  ch_[kYaw].reset(yaw, yaw_rate);
  initialised_ = true;
}

void EmcEstimator::correct(const Eigen::Vector3d& p, double yaw) noexcept {
  for (int i = 0; i < 3; ++i) (void)ch_[static_cast<std::size_t>(i)].correct(p(i));
  (void)ch_[kYaw].correct(yaw);
}

void EmcEstimator::predict(const Eigen::Vector3d& u, double yaw_accel) noexcept {
  for (int i = 0; i < 3; ++i) ch_[static_cast<std::size_t>(i)].predict(u(i));
  ch_[kYaw].predict(yaw_accel);
}

Eigen::Vector3d EmcEstimator::acceleration_disturbance_local_mps2() const noexcept {
  return {ch_[0].disturbance(), ch_[1].disturbance(), ch_[2].disturbance()};
}

}  // namespace quadgnc::control
