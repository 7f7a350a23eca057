#pragma once
// Inertial navigation: a multiplicative (error-state) extended Kalman filter,
// the strapdown mechanisation driven by the IMU at its rate and corrected by
// GPS, sonar and magnetometer at theirs (the loosely coupled INS/GPS design).
//
// Nominal state: p_local, v_local, q_local_body, accelerometer bias b_a and
// gyro bias b_g (body). Mechanisation over one IMU period T:
//   w = w_gyro - b_g,  f = f_accel - b_a
//   q <- q (x) exp(0.5 w T)
//   a = R(q) f - g e_z,  p <- p + v T + a T^2 / 2,  v <- v + a T
// Error state dx = (dp, dv, dtheta, db_a, db_g) in R^15, the attitude error in
// the body frame, R = R^ exp(S(dtheta)):
//   dp'     = dv
//   dv'     = -R^ S(f) dtheta - R^ db_a - R^ n_a
//   dtheta' = -S(w) dtheta - db_g - n_g
//   db_a'   = n_ba,  db_g' = n_bg
// discretised F = I + A T, Q = diag(q_p, q_a, q_g, q_ba, q_bg) T. q_a and q_g
// are the accelerometer's and gyro's white-noise densities (sensor sigma /
// sqrt(rate)) inflated for vibration and the unmodelled; q_p a position
// random walk (horizontal) standing for the GPS's correlated error (without it the filter
// averages a white GPS for minutes and grows overconfident in position).
//
// Tilt is observed through the velocity aiding (a tilt error dtheta makes the
// predicted velocity drift as g dtheta t), so that a sustained acceleration
// does not bias it as it biases an accelerometer-levelled complementary
// filter. Consequently the horizontal accelerometer bias is observable only
// from heading changes: on a static vehicle it is seen as a tilt b_h / g.
//
// Corrections (Joseph form; the error state is injected into the nominal one
// after each, q <- q (x) exp(0.5 dtheta)):
//   GPS horizontal position  (x, y),   R = sigma_p^2 I2
//   GPS horizontal velocity  (vx, vy), R = sigma_v^2 I2
//   GPS altitude             z,        R = sigma_alt^2  (optional)
//   sonar                    z = r cos(tilt^)  (slant range to the flat ground z = 0)
//   magnetometer heading     psi = angle from the local horizontal projection
//                            of R^ m to that of the Earth field, H = e_z^T R^
//                            (heading only: magnetic disturbances never tilt
//                            the estimate)
// Latency: a measurement carries its sample time. The innovation is formed
// against the nominal p, v at that time, kept in a fixed-size history
// (kHistory IMU samples, 0.5 s at 1 kHz); the gain is the current one and the
// correction is added to the current state and to the snapshots since the
// sample time (so that the next delayed innovation sees it). DEPARTURE from
// the exact delayed-state filter: the correction is not re-propagated through
// the delay (it should be F(d) K(t_s) y), an error of order d * (velocity
// correction) in position, < 1 cm for the GPS's 0.15 s. Without the history
// the innovation would carry the motion during the delay (15 cm per fix at
// 1 m/s). The magnetometer's ~10 ms delay is not compensated.
//
// Outliers: an update whose normalised innovation squared y^T S^-1 y exceeds
// the chi-square gate (p = 0.999: 10.83 for 1 dof, 13.82 for 2) is rejected;
// after max_consecutive_rejections in a row of one kind the next is accepted
// (a filter that rejects forever never re-acquires after a real jump).
// Dropouts: no update; the covariance grows by Q. When the GPS returns, its
// noise variance R is inflated (R <- alpha R, alpha >= 1 the smallest that
// keeps the gains of a position fix on the position <= gps_max_position_gain
// and of a velocity fix on the position <= gps_max_velocity_gain): the drift of
// the gap is corrected over several fixes, without a jump in the estimate the
// controller flies on (a larger R is conservative: the filter stays consistent).
//
// Allocation-free (fixed-size Eigen matrices, history ring).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

namespace quadgnc::nav {

inline constexpr int kErrorStates = 15;
using Vector15d = Eigen::Matrix<double, kErrorStates, 1>;
using Matrix15d = Eigen::Matrix<double, kErrorStates, kErrorStates>;

struct InsEkfConfig {
  double gravity_mps2 = 9.81;
  // Process noise densities (MPU-6000 class sensors, inflated x3-x10 for
  // vibration, quantisation and the unmodelled).
  double accel_noise_density_mps2_per_sqrt_hz = 0.01;
  double gyro_noise_density_radps_per_sqrt_hz = 3e-4;
  double accel_bias_walk_mps2_per_sqrt_s = 1e-3;
  double gyro_bias_walk_radps_per_sqrt_s = 1.5e-4;
  /// Horizontal only: the GPS's error is correlated, the sonar's is not.
  double position_walk_m_per_sqrt_s = 0.02;
  // Measurement noise (u-blox NEO-M8N class GPS, MB1240 class sonar).
  double gps_position_std_m = 1.0;
  double gps_velocity_std_mps = 0.1;
  double gps_altitude_std_m = 2.0;
  bool use_gps_altitude = true;
  double sonar_std_m = 0.012;     ///< noise + quantisation (q / sqrt(12))
  double heading_std_rad = 0.03;  ///< magnetometer noise + residual hard/soft iron
  /// Earth field in the local frame (direction only; x north, y west, z up).
  Eigen::Vector3d field_local{22.8, -1.2, -41.1};
  // Initial uncertainty (on the pad: position known, attitude from a
  // static alignment).
  double initial_position_std_m = 0.1;
  double initial_velocity_std_mps = 0.1;
  double initial_tilt_std_rad = 0.05;
  double initial_heading_std_rad = 0.2;
  /// Residual after a factory/six-position calibration (raw MPU-6000: +-60 mg).
  double initial_accel_bias_std_mps2 = 0.05;
  double initial_gyro_bias_std_radps = 0.02;
  double gate_chi2_1dof = 10.83;
  double gate_chi2_2dof = 13.82;
  int max_consecutive_rejections = 10;
  /// Soft re-acquisition: the largest gain of a GPS position fix (m/m) and of
  /// a GPS velocity fix (m per m/s) on the position estimate. Inactive in
  /// normal operation; after a dropout they inflate the GPS noise so that the
  /// drift is removed over several fixes.
  double gps_max_position_gain = 0.03;
  double gps_max_velocity_gain = 0.2;
  /// Throws InputError("navigation.<field>").
  void validate() const;
};

/// Kinds of correction, for the statistics.
enum class Correction : int { kGpsPosition = 0, kGpsVelocity, kGpsAltitude, kSonar, kHeading };
inline constexpr int kCorrectionKinds = 5;

struct CorrectionStats {
  int accepted = 0;
  int rejected = 0;
  int consecutive_rejections = 0;
  double last_nis = 0.0;  ///< y^T S^-1 y of the last update (accepted or not)
  double sum_nis = 0.0;   ///< over the accepted updates
};

class InsEkf {
 public:
  static constexpr int kHistory = 512;

  explicit InsEkf(const InsEkfConfig& params = {});
  void reset(double t_s, const Eigen::Vector3d& p_local, const Eigen::Vector3d& v_local,
             const Eigen::Quaterniond& q_local_body);

  /// Mechanisation and covariance propagation to t_s (> time_s()).
  void predict(double t_s, const Eigen::Vector3d& gyro_body, const Eigen::Vector3d& accel_body);

  /// Corrections with measurements sampled at t_sample_s (<= time_s()).
  /// Each returns true when accepted by the gate.
  bool correct_gps_position(double t_sample_s, const Eigen::Vector2d& p_xy);
  bool correct_gps_velocity(double t_sample_s, const Eigen::Vector2d& v_xy);
  bool correct_gps_altitude(double t_sample_s, double z);
  bool correct_sonar(double t_sample_s, double range_m);
  bool correct_magnetometer(const Eigen::Vector3d& mag_body);
  /// Stationary alignment (zero-velocity update): the vehicle is known to be
  /// held at p_local, at rest (p with std position_std_m, v = 0 with std
  /// velocity_std_mps, 3-D). Observes the tilt / bias combination and the
  /// vertical accelerometer bias on the pad, where the sonar is out of range.
  void correct_stationary(const Eigen::Vector3d& p_local, double position_std_m,
                          double velocity_std_mps);

  [[nodiscard]] const Eigen::Vector3d& p_local() const noexcept { return p_; }
  [[nodiscard]] const Eigen::Vector3d& v_local() const noexcept { return v_; }
  [[nodiscard]] const Eigen::Quaterniond& q_local_body() const noexcept { return q_; }
  [[nodiscard]] const Eigen::Vector3d& accel_bias() const noexcept { return ba_; }
  [[nodiscard]] const Eigen::Vector3d& gyro_bias() const noexcept { return bg_; }
  /// Last gyro sample minus the estimated bias.
  [[nodiscard]] const Eigen::Vector3d& w_body() const noexcept { return w_; }
  [[nodiscard]] const Matrix15d& P() const noexcept { return P_; }
  [[nodiscard]] double time_s() const noexcept { return t_; }
  [[nodiscard]] const CorrectionStats& stats(Correction c) const noexcept {
    return stats_[static_cast<int>(c)];
  }

 private:
  struct Snapshot {
    double t_s = 0.0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
  };
  int age_index(double t_s) const noexcept;
  const Snapshot& snapshot(int age) const noexcept;
  template <int M>
  bool update(Correction kind, int age, const Eigen::Matrix<double, M, kErrorStates>& H,
              const Eigen::Matrix<double, M, 1>& y, const Eigen::Matrix<double, M, M>& R,
              double gate);
  void inject(const Vector15d& dx, int age) noexcept;
  /// Horizontal GPS row pair on error states first_state, first_state + 1
  /// (position 0, velocity 3), gain-capped at k_max.
  bool correct_gps_xy(Correction kind, int age, int first_state, const Eigen::Vector2d& innovation,
                      double std_dev, double k_max);
  /// Factor alpha >= 1 on a GPS noise variance r for the gain cap.
  template <int M>
  double gps_inflation(const Eigen::Matrix<double, M, kErrorStates>& H, double r,
                       double k_max) const noexcept;

  InsEkfConfig prm_;
  Eigen::Vector3d field_dir_;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero(), v_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d ba_ = Eigen::Vector3d::Zero(), bg_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_ = Eigen::Vector3d::Zero();
  Matrix15d P_ = Matrix15d::Identity();
  Matrix15d F_ = Matrix15d::Identity();  // work space
  double t_ = 0.0;
  std::array<Snapshot, kHistory> history_{};
  int head_ = 0;  // index of the newest snapshot
  int count_ = 0;
  std::array<CorrectionStats, kCorrectionKinds> stats_{};
};

}  // namespace quadgnc::nav
