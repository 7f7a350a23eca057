#include "quadgnc/control/noise_estimator.hpp"

#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::control {
namespace {

double wrap_pi(double a) noexcept {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  a = std::remainder(a, kTwoPi);  // [-pi, pi]
  return a <= -std::numbers::pi ? a + kTwoPi : a;
}

bool is_chain(const ChainNoiseEstimator::Model& m) {
  const Eigen::Matrix3d N = m.A - Eigen::Matrix3d::Identity();
  const double scale = std::abs(N(0, 1)) + std::abs(N(1, 2));
  const bool upper = std::abs(N(0, 0)) + std::abs(N(1, 1)) + std::abs(N(2, 2)) + std::abs(N(1, 0)) +
                         std::abs(N(2, 0)) + std::abs(N(2, 1)) <=
                     1e-12 * scale;
  const bool output = m.C(0, 0) == 1.0 && m.C(0, 1) == 0.0 && m.C(0, 2) == 0.0;
  return upper && N(0, 1) > 0.0 && N(1, 2) > 0.0 && output;
}

}  // namespace

std::array<double, 3> ChainNoiseEstimator::poles_radps(double w) noexcept {
  return {-0.8 * w, -w, -1.25 * w};
}

ChainNoiseEstimator::ChainNoiseEstimator(const Model& model, double w, bool wrap_angle)
    : model_(model), wrap_(wrap_angle) {
  const double Ts = model.Ts_s;
  if (!std::isfinite(w) || w <= 0.0) {
    throw InputError("bandwidth_radps",
                     "must be positive and finite (got " + std::to_string(w) + ")");
  }
  if (!(1.25 * w * Ts < 0.5)) {
    throw InputError("bandwidth_radps", "too high for the sample time: 1.25 w Ts = " +
                                            std::to_string(1.25 * w * Ts) + " must be below 0.5");
  }
  if (!is_chain(model)) {
    throw InputError("model", "must be an integrator chain [y, rate, D] with output y");
  }
  const auto s = poles_radps(w);
  // delta_i = z_i - 1 and the delta polynomial prod(delta - delta_i).
  double d[3];
  for (int i = 0; i < 3; ++i) {
    z_[static_cast<std::size_t>(i)] = std::exp(s[static_cast<std::size_t>(i)] * Ts);
    d[i] = std::expm1(s[static_cast<std::size_t>(i)] * Ts);
  }
  const double c2 = -(d[0] + d[1] + d[2]);
  const double c1 = d[0] * d[1] + d[0] * d[2] + d[1] * d[2];
  const double c0 = -d[0] * d[1] * d[2];
  const Eigen::Matrix3d N = model.A - Eigen::Matrix3d::Identity();
  Eigen::Vector3d K;
  K(2) = c0 / (N(0, 1) * N(1, 2));
  K(1) = (c1 - N(0, 2) * K(2)) / N(0, 1);
  K(0) = c2;
  Ge_.leftCols<2>() = model.G;
  Ge_.col(2) = Eigen::Vector3d(Ts, 0.0, 0.0);
  L_ = Ge_.fullPivLu().solve(K);
}

Eigen::Matrix3d ChainNoiseEstimator::error_dynamics() const noexcept {
  return model_.A - Ge_ * L_ * model_.C;
}

void ChainNoiseEstimator::reset(double y, double rate) noexcept {
  x_ << (wrap_ ? wrap_pi(y) : y), rate, 0.0;
  w_.setZero();
}

double ChainNoiseEstimator::correct(double y) noexcept {
  double e = y - x_(0);
  if (wrap_) e = wrap_pi(e);
  if (!std::isfinite(e)) e = 0.0;  // a bad sample must not poison the state
  w_ = L_ * e;
  return e;
}

void ChainNoiseEstimator::predict(double u) noexcept {
  if (!std::isfinite(u)) u = 0.0;
  x_ = model_.A * x_ + model_.B * u + model_.c + Ge_ * w_;
  if (wrap_) x_(0) = wrap_pi(x_(0));
}

}  // namespace quadgnc::control
