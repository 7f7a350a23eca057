#include "quadgnc/sim/disturbance.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::sim {

double Gust::shape(double t_s) const {
  const double tau = t_s - start_s;
  if (tau < 0.0 || tau > duration_s) return 0.0;
  if (sudden) return tau < duration_s ? 1.0 : 0.0;
  return 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * tau / duration_s));
}

void Disturbances::add_gust(const Gust& g) {
  if (!std::isfinite(g.duration_s) || g.duration_s <= 0.0) {
    throw InputError("gust.duration_s",
                     "must be positive and finite (got " + std::to_string(g.duration_s) + ")");
  }
  if (!std::isfinite(g.start_s)) throw InputError("gust.start_s", "must be finite");
  if (!g.force_local_N.allFinite()) throw InputError("gust.force_local_N", "must be finite");
  if (!g.torque_body_Nm.allFinite()) throw InputError("gust.torque_body_Nm", "must be finite");
  if (count_ >= kMaxGusts) {
    throw InputError("gusts", "at most " + std::to_string(kMaxGusts) + " gusts are supported");
  }
  gusts_[static_cast<std::size_t>(count_++)] = g;
}

void Disturbances::add_random_gusts(const RandomGustConfig& o) {
  if (o.count < 0) throw InputError("random_gusts.count", "must be >= 0");
  if (!(o.start_max_s >= o.start_min_s)) {
    throw InputError("random_gusts.start_max_s", "must be >= start_min_s");
  }
  if (!(o.duration_min_s > 0.0) || !(o.duration_max_s >= o.duration_min_s)) {
    throw InputError("random_gusts.duration_min_s", "need 0 < duration_min_s <= duration_max_s");
  }
  if (!(o.force_max_N >= 0.0) || !(o.torque_max_Nm >= 0.0)) {
    throw InputError("random_gusts.force_max_N", "amplitudes must be >= 0");
  }
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto between = [&](double a, double b) { return a + (b - a) * unit(rng); };
  for (int k = 0; k < o.count; ++k) {
    Gust g;
    g.start_s = between(o.start_min_s, o.start_max_s);
    g.duration_s = between(o.duration_min_s, o.duration_max_s);
    for (int i = 0; i < 3; ++i) g.force_local_N(i) = between(-o.force_max_N, o.force_max_N);
    for (int i = 0; i < 3; ++i) g.torque_body_Nm(i) = between(-o.torque_max_Nm, o.torque_max_Nm);
    add_gust(g);
  }
}

Eigen::Vector3d Disturbances::force_local_N(double t_s) const {
  Eigen::Vector3d f = constant_force_local_N;
  for (int i = 0; i < count_; ++i) {
    const Gust& g = gusts_[static_cast<std::size_t>(i)];
    f += g.shape(t_s) * g.force_local_N;
  }
  return f;
}

Eigen::Vector3d Disturbances::torque_body_Nm(double t_s) const {
  Eigen::Vector3d tau = constant_torque_body_Nm;
  for (int i = 0; i < count_; ++i) {
    const Gust& g = gusts_[static_cast<std::size_t>(i)];
    tau += g.shape(t_s) * g.torque_body_Nm;
  }
  return tau;
}

}  // namespace quadgnc::sim
