#include "quadgnc/nav/ins_ekf.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "quadgnc/error.hpp"
#include "quadgnc/math/rotation.hpp"

namespace quadgnc::nav {

namespace {
void positive(double v, const char* f) {
  if (!std::isfinite(v) || v <= 0.0) {
    throw InputError(std::string("navigation.") + f, "must be positive and finite");
  }
}
void nonnegative(double v, const char* f) {
  if (!std::isfinite(v) || v < 0.0) {
    throw InputError(std::string("navigation.") + f, "must be finite and >= 0");
  }
}

// exp of a rotation vector as a unit quaternion.
Eigen::Quaterniond exp_rotation(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  if (a < 1e-12) {
    return Eigen::Quaterniond(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z()).normalized();
  }
  const double s = std::sin(0.5 * a) / a;
  return Eigen::Quaterniond(std::cos(0.5 * a), s * phi.x(), s * phi.y(), s * phi.z());
}

double wrap_pi(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }
}  // namespace

void InsEkfConfig::validate() const {
  positive(gravity_mps2, "gravity_mps2");
  positive(accel_noise_density_mps2_per_sqrt_hz, "accel_noise_density_mps2_per_sqrt_hz");
  positive(gyro_noise_density_radps_per_sqrt_hz, "gyro_noise_density_radps_per_sqrt_hz");
  nonnegative(accel_bias_walk_mps2_per_sqrt_s, "accel_bias_walk_mps2_per_sqrt_s");
  nonnegative(gyro_bias_walk_radps_per_sqrt_s, "gyro_bias_walk_radps_per_sqrt_s");
  nonnegative(position_walk_m_per_sqrt_s, "position_walk_m_per_sqrt_s");
  positive(gps_position_std_m, "gps_position_std_m");
  positive(gps_velocity_std_mps, "gps_velocity_std_mps");
  positive(gps_altitude_std_m, "gps_altitude_std_m");
  positive(sonar_std_m, "sonar_std_m");
  positive(heading_std_rad, "heading_std_rad");
  if (!field_local.allFinite() || field_local.head<2>().norm() < 1e-9) {
    throw InputError("navigation.field_local", "must be finite with a horizontal component");
  }
  positive(initial_position_std_m, "initial_position_std_m");
  positive(initial_velocity_std_mps, "initial_velocity_std_mps");
  positive(initial_tilt_std_rad, "initial_tilt_std_rad");
  positive(initial_heading_std_rad, "initial_heading_std_rad");
  positive(initial_accel_bias_std_mps2, "initial_accel_bias_std_mps2");
  positive(initial_gyro_bias_std_radps, "initial_gyro_bias_std_radps");
  if (!(gps_max_position_gain > 0.0 && gps_max_position_gain <= 1.0)) {
    throw InputError("navigation.gps_max_position_gain", "must be in (0, 1]");
  }
  if (!(gps_max_velocity_gain > 0.0 && gps_max_velocity_gain <= 1.0)) {
    throw InputError("navigation.gps_max_velocity_gain", "must be in (0, 1]");
  }
  positive(gate_chi2_1dof, "gate_chi2_1dof");
  positive(gate_chi2_2dof, "gate_chi2_2dof");
  if (max_consecutive_rejections < 1) {
    throw InputError("navigation.max_consecutive_rejections", "must be >= 1");
  }
}

InsEkf::InsEkf(const InsEkfConfig& params) : prm_(params) {
  prm_.validate();
  field_dir_ = prm_.field_local.normalized();
  reset(0.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
}

void InsEkf::reset(double t_s, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                   const Eigen::Quaterniond& q) {
  p_ = p;
  v_ = v;
  q_ = q.normalized();
  ba_.setZero();
  bg_.setZero();
  w_.setZero();
  P_.setZero();
  auto set = [&](int i, double s) { P_.diagonal().segment<3>(i).setConstant(s * s); };
  set(0, prm_.initial_position_std_m);
  set(3, prm_.initial_velocity_std_mps);
  set(9, prm_.initial_accel_bias_std_mps2);
  set(12, prm_.initial_gyro_bias_std_radps);
  // Attitude: tilt and heading uncertainties as a local-frame covariance,
  // mapped into the body-frame error (dtheta_body = R^T dtheta_local).
  const Eigen::Matrix3d R = q_.toRotationMatrix();
  const double st = prm_.initial_tilt_std_rad, sh = prm_.initial_heading_std_rad;
  const Eigen::Vector3d local_var(st * st, st * st, sh * sh);
  P_.block<3, 3>(6, 6) = R.transpose() * local_var.asDiagonal() * R;
  t_ = t_s;
  head_ = 0;
  count_ = 1;
  history_[0] = {t_s, p_, v_};
  stats_ = {};
}

void InsEkf::predict(double t_s, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
  const double T = t_s - t_;
  if (!(T > 0.0)) return;
  w_ = gyro - bg_;
  const Eigen::Vector3d f = accel - ba_;
  const Eigen::Matrix3d R = q_.toRotationMatrix();
  Eigen::Vector3d a = R * f;
  a.z() -= prm_.gravity_mps2;
  p_ += v_ * T + 0.5 * T * T * a;
  v_ += a * T;
  q_ = (q_ * exp_rotation(w_ * T)).normalized();

  F_.setIdentity();
  F_.block<3, 3>(0, 3).diagonal().setConstant(T);
  F_.block<3, 3>(3, 6) = -T * R * math::skew(f);
  F_.block<3, 3>(3, 9) = -T * R;
  F_.block<3, 3>(6, 6) -= T * math::skew(w_);
  F_.block<3, 3>(6, 12).diagonal().setConstant(-T);
  P_ = (F_ * P_ * F_.transpose()).eval();
  auto add = [&](int i, double density) {
    P_.diagonal().segment<3>(i).array() += density * density * T;
  };
  P_(0, 0) += prm_.position_walk_m_per_sqrt_s * prm_.position_walk_m_per_sqrt_s * T;
  P_(1, 1) += prm_.position_walk_m_per_sqrt_s * prm_.position_walk_m_per_sqrt_s * T;
  add(3, prm_.accel_noise_density_mps2_per_sqrt_hz);
  add(6, prm_.gyro_noise_density_radps_per_sqrt_hz);
  add(9, prm_.accel_bias_walk_mps2_per_sqrt_s);
  add(12, prm_.gyro_bias_walk_radps_per_sqrt_s);

  t_ = t_s;
  head_ = (head_ + 1) % kHistory;
  history_[static_cast<std::size_t>(head_)] = {t_s, p_, v_};
  if (count_ < kHistory) ++count_;
}

int InsEkf::age_index(double t_s) const noexcept {
  // Age (0 = newest) of the newest snapshot at or before t_s (the oldest one
  // if t_s predates the history).
  int k = 0;
  for (; k < count_ - 1; ++k) {
    if (snapshot(k).t_s <= t_s + 1e-9) break;
  }
  return k;
}

const InsEkf::Snapshot& InsEkf::snapshot(int age) const noexcept {
  return history_[static_cast<std::size_t>((head_ - age + kHistory) % kHistory)];
}

void InsEkf::inject(const Vector15d& dx, int age) noexcept {
  p_ += dx.segment<3>(0);
  v_ += dx.segment<3>(3);
  q_ = (q_ * exp_rotation(dx.segment<3>(6))).normalized();
  ba_ += dx.segment<3>(9);
  bg_ += dx.segment<3>(12);
  for (int k = 0; k <= age; ++k) {
    Snapshot& s = history_[static_cast<std::size_t>((head_ - k + kHistory) % kHistory)];
    s.p += dx.segment<3>(0);
    s.v += dx.segment<3>(3);
  }
}

template <int M>
bool InsEkf::update(Correction kind, int age, const Eigen::Matrix<double, M, kErrorStates>& H,
                    const Eigen::Matrix<double, M, 1>& y, const Eigen::Matrix<double, M, M>& R,
                    double gate) {
  CorrectionStats& st = stats_[static_cast<int>(kind)];
  const Eigen::Matrix<double, kErrorStates, M> PHt = P_ * H.transpose();
  const Eigen::Matrix<double, M, M> S = H * PHt + R;
  const Eigen::Matrix<double, M, M> S_inv = S.inverse();
  const double nis = y.dot(S_inv * y);
  st.last_nis = nis;
  if (nis > gate && st.consecutive_rejections < prm_.max_consecutive_rejections) {
    ++st.rejected;
    ++st.consecutive_rejections;
    return false;
  }
  const Eigen::Matrix<double, kErrorStates, M> K = PHt * S_inv;
  inject(K * y, age);
  F_ = Matrix15d::Identity() - K * H;  // (I - K H), reusing the work space
  P_ = (F_ * P_ * F_.transpose() + K * R * K.transpose()).eval();
  ++st.accepted;
  st.consecutive_rejections = 0;
  st.sum_nis += nis;
  return true;
}

template <int M>
double InsEkf::gps_inflation(const Eigen::Matrix<double, M, kErrorStates>& H, double r,
                             double k_max) const noexcept {
  // The gain of measurement j on position i is (P H^T)(i, j) / (S(j, j) + ...)
  // (off-diagonal of S ignored): alpha r >= |P H^T|(i, j) / k_max - (H P H^T)(j, j).
  const Eigen::Matrix<double, kErrorStates, M> PHt = P_ * H.transpose();
  double alpha = 1.0;
  for (int j = 0; j < M; ++j) {
    const double s_jj = H.row(j).dot(PHt.col(j));
    for (int i = 0; i < 3; ++i) {
      alpha = std::max(alpha, (std::abs(PHt(i, j)) / k_max - s_jj) / r);
    }
  }
  return alpha;
}

bool InsEkf::correct_gps_xy(Correction kind, int age, int first_state,
                            const Eigen::Vector2d& innovation, double std_dev, double k_max) {
  Eigen::Matrix<double, 2, kErrorStates> H = Eigen::Matrix<double, 2, kErrorStates>::Zero();
  H(0, first_state) = 1.0;
  H(1, first_state + 1) = 1.0;
  const double r0 = std_dev * std_dev;
  const double r = gps_inflation<2>(H, r0, k_max) * r0;
  return update<2>(kind, age, H, innovation, Eigen::Matrix2d::Identity() * r, prm_.gate_chi2_2dof);
}

bool InsEkf::correct_gps_position(double t, const Eigen::Vector2d& p_xy) {
  const int age = age_index(t);
  return correct_gps_xy(Correction::kGpsPosition, age, 0, p_xy - snapshot(age).p.head<2>(),
                        prm_.gps_position_std_m, prm_.gps_max_position_gain);
}

bool InsEkf::correct_gps_velocity(double t, const Eigen::Vector2d& v_xy) {
  const int age = age_index(t);
  return correct_gps_xy(Correction::kGpsVelocity, age, 3, v_xy - snapshot(age).v.head<2>(),
                        prm_.gps_velocity_std_mps, prm_.gps_max_velocity_gain);
}

bool InsEkf::correct_gps_altitude(double t, double z) {
  if (!prm_.use_gps_altitude) return false;
  const int age = age_index(t);
  Eigen::Matrix<double, 1, kErrorStates> H = Eigen::Matrix<double, 1, kErrorStates>::Zero();
  H(0, 2) = 1.0;
  const double r = prm_.gps_altitude_std_m * prm_.gps_altitude_std_m;
  return update<1>(Correction::kGpsAltitude, age, H,
                   Eigen::Matrix<double, 1, 1>(z - snapshot(age).p.z()),
                   Eigen::Matrix<double, 1, 1>(r), prm_.gate_chi2_1dof);
}

bool InsEkf::correct_sonar(double t, double range_m) {
  const double cos_tilt = q_.toRotationMatrix()(2, 2);
  if (cos_tilt < 0.1) return false;
  const int age = age_index(t);
  Eigen::Matrix<double, 1, kErrorStates> H = Eigen::Matrix<double, 1, kErrorStates>::Zero();
  H(0, 2) = 1.0;
  const double s = prm_.sonar_std_m * cos_tilt;
  return update<1>(Correction::kSonar, age, H,
                   Eigen::Matrix<double, 1, 1>(range_m * cos_tilt - snapshot(age).p.z()),
                   Eigen::Matrix<double, 1, 1>(s * s), prm_.gate_chi2_1dof);
}

bool InsEkf::correct_magnetometer(const Eigen::Vector3d& mag_body) {
  const Eigen::Matrix3d R = q_.toRotationMatrix();
  const Eigen::Vector3d m_local = R * mag_body;
  if (!m_local.allFinite() || m_local.head<2>().norm() < 1e-9) return false;
  // A local-frame rotation by d_psi about z turns the measured field by -d_psi.
  const double y =
      wrap_pi(std::atan2(field_dir_.y(), field_dir_.x()) - std::atan2(m_local.y(), m_local.x()));
  Eigen::Matrix<double, 1, kErrorStates> H = Eigen::Matrix<double, 1, kErrorStates>::Zero();
  H.block<1, 3>(0, 6) = R.row(2);  // d_psi = e_z^T R dtheta_body
  const double r = prm_.heading_std_rad * prm_.heading_std_rad;
  return update<1>(Correction::kHeading, 0, H, Eigen::Matrix<double, 1, 1>(y),
                   Eigen::Matrix<double, 1, 1>(r), prm_.gate_chi2_1dof);
}

}  // namespace quadgnc::nav

namespace quadgnc::nav {

void InsEkf::correct_stationary(const Eigen::Vector3d& p, double sp, double sv) {
  Eigen::Matrix<double, 6, kErrorStates> H = Eigen::Matrix<double, 6, kErrorStates>::Zero();
  H.block<6, 6>(0, 0).setIdentity();
  Eigen::Matrix<double, 6, 1> y;
  y << p - p_, -v_;
  Eigen::Matrix<double, 6, 6> R = Eigen::Matrix<double, 6, 6>::Zero();
  R.diagonal() << sp * sp, sp * sp, sp * sp, sv * sv, sv * sv, sv * sv;
  // Not gated (a constraint, not a sensor) and not counted in the statistics.
  const Eigen::Matrix<double, kErrorStates, 6> PHt = P_ * H.transpose();
  const Eigen::Matrix<double, 6, 6> S = H * PHt + R;
  const Eigen::Matrix<double, kErrorStates, 6> K = PHt * S.inverse();
  inject(K * y, 0);
  F_ = Matrix15d::Identity() - K * H;
  P_ = (F_ * P_ * F_.transpose() + K * R * K.transpose()).eval();
}

}  // namespace quadgnc::nav
