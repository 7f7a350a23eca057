#include "quadgnc/model/allocation.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace quadgnc::model {

namespace {
// Largest s in [0, 1] with lo <= a + s d <= hi (a assumed feasible, within
// a small slack).
double max_feasible_scale(const RotorVector& a, const RotorVector& d, double lo, double hi) {
  double s = 1.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (d(i) > 0.0) {
      s = std::min(s, (hi - a(i)) / d(i));
    } else if (d(i) < 0.0) {
      s = std::min(s, (lo - a(i)) / d(i));
    }
  }
  return std::clamp(s, 0.0, 1.0);
}
}  // namespace

Allocator::Allocator(const VehicleConfig& p)
    : n_(p.rotor_count),
      r_(p.arm_length_m),
      b_(p.yaw_torque_coefficient_m),
      k_f_(p.thrust_coefficient_N_s2),
      f_min_(p.rotor_force_min_N),
      f_max_(p.rotor_force_max_N),
      a0_(p.first_rotor_angle_rad) {
  p.validate();
  B_.resize(4, n_);
  for (int i = 0; i < n_; ++i) {
    const Eigen::Vector3d r_i = rotor_position_body(i);
    const Eigen::Vector3d tau = r_i.cross(Eigen::Vector3d::UnitZ());  // per newton of thrust
    B_(0, i) = 1.0;
    B_(1, i) = tau.x();
    B_(2, i) = tau.y();
    B_(3, i) = -spin_direction(i) * b_;
  }
  G_ = B_ * B_.transpose();
  G_inv_ = G_.inverse();
}

Eigen::Vector3d Allocator::rotor_position_body(int i) const {
  const double a = a0_ + 2.0 * std::numbers::pi * i / n_;
  return {r_ * std::cos(a), r_ * std::sin(a), 0.0};
}

int Allocator::spin_direction(int i) const { return (i % 2 == 0) ? +1 : -1; }

Eigen::Vector4d Allocator::wrench(const RotorVector& f) const { return B_ * f; }

RotorVector Allocator::dispatch(const Eigen::Vector4d& w) const {
  RotorVector f = B_.transpose() * (G_inv_ * w);
  return f;
}

RotorVector Allocator::allocate(const Eigen::Vector4d& w, AllocationReport* report) const {
  const double slack = 1e-12 * f_max_;
  RotorVector f = dispatch(w);
  AllocationReport rep;
  rep.requested = w;
  const bool feasible = f.minCoeff() >= f_min_ - slack && f.maxCoeff() <= f_max_ + slack;
  if (!feasible) {
    rep.saturated = true;
    // 1. thrust
    const double thrust = std::clamp(w(0), n_ * f_min_, n_ * f_max_);
    rep.thrust_reduced = thrust != w(0);
    const RotorVector f0 = dispatch(Eigen::Vector4d(thrust, 0.0, 0.0, 0.0));
    // 2. roll / pitch
    const RotorVector f_rp = dispatch(Eigen::Vector4d(0.0, w(1), w(2), 0.0));
    rep.roll_pitch_scale = max_feasible_scale(f0, f_rp, f_min_, f_max_);
    const RotorVector base = f0 + rep.roll_pitch_scale * f_rp;
    // 3. yaw
    const RotorVector f_y = dispatch(Eigen::Vector4d(0.0, 0.0, 0.0, w(3)));
    rep.yaw_scale = max_feasible_scale(base, f_y, f_min_, f_max_);
    f = base + rep.yaw_scale * f_y;
    rep.roll_pitch_reduced = rep.roll_pitch_scale < 1.0 && (w(1) != 0.0 || w(2) != 0.0);
    rep.yaw_reduced = rep.yaw_scale < 1.0 && w(3) != 0.0;
    if (!rep.roll_pitch_reduced) rep.roll_pitch_scale = 1.0;
    if (!rep.yaw_reduced) rep.yaw_scale = 1.0;
    // Round-off may leave a rotor a hair outside; clip it.
    f = f.cwiseMax(f_min_).cwiseMin(f_max_);
  }
  if (report != nullptr) {
    rep.achieved = wrench(f);
    *report = rep;
  }
  return f;
}

double Allocator::rotor_speed_rad_s(double force_N) const {
  return std::sqrt(std::max(force_N, 0.0) / k_f_);
}

}  // namespace quadgnc::model
