#pragma once
// The vehicle's sensors (thesis table 3.3): accelerometer, gyroscope,
// magnetometer, sonar and GPS, sampled from the simulator's true state.
//
// Measurement models (x = true state after the physics step at time t):
//   accelerometer  y = f_body + b_a + n        f_body: Simulator::specific_force_body()
//   gyroscope      y = w_body + b_g + n
//   magnetometer   y = R_local_body^T B_local + b_m + n
//   sonar          y = z / R(2,2) + b_s + n    slant range along -z_body to the
//                                              flat ground z = 0; no reading when
//                                              the range is outside [min, max]
//                                              or the tilt is above ~84 deg
//   GPS            y = (x, y, z, vx, vy) + n   horizontal position/velocity, and a
//                                              noisier altitude
// n is white Gaussian with the configured per-sample standard deviation. The
// biases b are constant turn-on offsets; the accelerometer's and gyroscope's
// also drift as a random walk, b += sigma_walk sqrt(T) N(0, 1) per sample of
// period T (units/s/sqrt(s), i.e. a rate random walk density).
// Each value is then quantised, y = q round(y / q) (q = 0: none).
//
// Timing. A sensor samples at the first update() whose time reaches its next
// sample instant k / rate_hz (so its rate is honoured to within one physics
// step; a rate above the update rate degrades to the update rate). A sample
// is delivered latency_s later through a fixed-size ring buffer
// (kLatencySlots entries; validate() rejects latency_s * rate_hz beyond it),
// carrying its sample time so that the estimator can align it.
//
// Faults (per sensor, scheduled): a dropout window [start, start + duration)
// produces no sample; "stuck" from a time on repeats the last value sampled
// before it (at the sensor's rate, still marked fresh: a stuck sensor does not
// announce itself).
//
// Randomness: each sensor has its own std::mt19937_64 seeded from (seed,
// sensor index), so the streams are reproducible from one seed and
// independent of one another. update() allocates nothing.
//
// Defaults, typical of a small quadrotor's parts (the class of part in each
// comment). DEPARTURE: GPS errors are white here; a real receiver's errors are
// correlated over tens of seconds (multipath, ionosphere), so the estimator's
// averaging of GPS is optimistic.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <string_view>

#include "quadgnc/sim/simulator.hpp"

namespace quadgnc::sim {

enum class SensorId : int { kAccelerometer = 0, kGyroscope, kMagnetometer, kSonar, kGps };
inline constexpr int kSensorCount = 5;

/// "accel", "gyro", "mag", "sonar", "gps" (the scenario names).
[[nodiscard]] const char* sensor_name(SensorId id) noexcept;
[[nodiscard]] std::optional<SensorId> sensor_from_name(std::string_view name) noexcept;

struct FaultWindow {
  double start_s = 0.0;
  double duration_s = 0.0;
};

struct SensorFaults {
  static constexpr int kMaxDropouts = 8;
  std::array<FaultWindow, kMaxDropouts> dropouts{};
  int dropout_count = 0;
  double stuck_from_s = std::numeric_limits<double>::infinity();  ///< inf: never stuck

  /// Throws InputError(field + ".start_s" / ".duration_s" / "faults.dropout").
  void add_dropout(double start_s, double duration_s, const std::string& field = "faults.dropout");
  [[nodiscard]] bool dropped(double t_s) const noexcept;
  [[nodiscard]] bool stuck(double t_s) const noexcept { return t_s >= stuck_from_s; }
};

/// Accelerometer: InvenSense MPU-6000 class, +-8 g range.
struct AccelerometerConfig {
  double rate_hz = 1000.0;
  double noise_std_mps2 = 0.05;                  ///< 400 ug/sqrt(Hz) over a ~150 Hz DLPF bandwidth
  Eigen::Vector3d bias_mps2{0.05, -0.04, 0.06};  ///< residual after calibration (raw is +-60 mg)
  double bias_walk_mps2_per_sqrt_s = 5e-4;
  double quantum_mps2 = 9.81 / 4096.0;  ///< 4096 LSB/g
  double latency_s = 0.002;             ///< DLPF group delay
};

/// Gyroscope: MPU-6000 class, +-500 deg/s range.
struct GyroscopeConfig {
  double rate_hz = 1000.0;
  double noise_std_radps = 0.002;  ///< 0.005 deg/s/sqrt(Hz) over ~150 Hz, plus vibration
  Eigen::Vector3d bias_radps{0.01, -0.008, 0.005};  ///< ~0.5 deg/s residual zero-rate offset
  double bias_walk_radps_per_sqrt_s = 1e-4;
  double quantum_radps = 3.14159265358979 / 180.0 / 65.5;  ///< 65.5 LSB/(deg/s)
  double latency_s = 0.002;
};

/// Magnetometer: Honeywell HMC5883L class, +-1.3 Ga range, 75 Hz continuous mode.
struct MagnetometerConfig {
  double rate_hz = 75.0;
  double noise_std_uT = 0.2;                ///< ~2 mGa
  Eigen::Vector3d bias_uT{0.5, -0.3, 0.4};  ///< residual hard-iron offset
  double quantum_uT = 100.0 / 1090.0;       ///< 1090 LSB/Ga, 1 Ga = 100 uT
  double latency_s = 0.01;
  /// Earth field in the local frame (x north, y west, z up), uT: Turin, Italy
  /// (WMM): 47 uT, inclination 61 deg down, declination 3 deg east.
  Eigen::Vector3d field_local_uT{22.8, -1.2, -41.1};
};

/// Sonar: MaxBotix MB1240 / HC-SR04 class ultrasonic ranger.
struct SonarConfig {
  double rate_hz = 20.0;
  double noise_std_m = 0.01;
  double bias_m = 0.0;
  double quantum_m = 0.01;  ///< 1 cm resolution
  double latency_s = 0.05;  ///< echo time of flight + one ranging cycle
  double min_range_m = 0.2;
  double max_range_m = 5.0;
};

/// GPS: u-blox NEO-M8N class (standalone, no RTK; 2.5 m CEP).
struct GpsConfig {
  double rate_hz = 5.0;
  double position_noise_m = 1.0;  ///< per horizontal axis
  double velocity_noise_mps = 0.1;
  double altitude_noise_m = 2.0;
  double quantum_m = 0.01;  ///< position and velocity (m, m/s) resolution
  double latency_s = 0.15;
};

struct SensorSuiteConfig {
  std::uint64_t seed = 1;
  AccelerometerConfig accel;
  GyroscopeConfig gyro;
  MagnetometerConfig mag;
  SonarConfig sonar;
  GpsConfig gps;
  std::array<SensorFaults, kSensorCount> faults{};

  [[nodiscard]] SensorFaults& faults_of(SensorId id) { return faults[static_cast<int>(id)]; }
  [[nodiscard]] const SensorFaults& faults_of(SensorId id) const {
    return faults[static_cast<int>(id)];
  }
  /// Throws InputError naming "sensors.<name>.<field>".
  void validate() const;
};

/// One delivered measurement: value sampled at t_sample_s, available from
/// t_delivered_s = t_sample_s + latency.
template <int N>
struct Reading {
  bool fresh = false;  ///< delivered during the last update()
  double t_sample_s = 0.0;
  double t_delivered_s = 0.0;
  Eigen::Matrix<double, N, 1> value = Eigen::Matrix<double, N, 1>::Zero();
};

/// GPS value layout: (x, y, z, vx, vy) local.
using GpsReading = Reading<5>;

class SensorSuite {
 public:
  static constexpr int kLatencySlots = 64;

  /// Validates the config (throws InputError); the sample clocks start at
  /// the first instant k / rate_hz >= t0_s (t0_s < 0: a pre-flight alignment).
  explicit SensorSuite(const SensorSuiteConfig& config, double t0_s = 0.0);

  /// Samples the true state at time t_s (call once per physics step, after
  /// it, with the simulator's specific_force_body()). Allocation-free.
  void update(double t_s, const model::RigidBodyState& x,
              const Eigen::Vector3d& specific_force_body);

  [[nodiscard]] const Reading<3>& accel() const noexcept { return out3_[0]; }
  [[nodiscard]] const Reading<3>& gyro() const noexcept { return out3_[1]; }
  [[nodiscard]] const Reading<3>& mag() const noexcept { return out3_[2]; }
  [[nodiscard]] const Reading<1>& sonar() const noexcept { return sonar_out_; }
  [[nodiscard]] const GpsReading& gps() const noexcept { return gps_out_; }

  /// Current (drifted) biases of the accelerometer and gyroscope.
  [[nodiscard]] const Eigen::Vector3d& accel_bias() const noexcept { return bias_a_; }
  [[nodiscard]] const Eigen::Vector3d& gyro_bias() const noexcept { return bias_g_; }
  [[nodiscard]] const SensorSuiteConfig& config() const noexcept { return cfg_; }

 private:
  // Fixed-size delay line of samples waiting for their delivery time.
  template <int N>
  struct DelayLine {
    std::array<Reading<N>, kLatencySlots> slots{};
    int head = 0, size = 0;
    void push(const Reading<N>& r) noexcept;
    bool pop_due(double t_s, Reading<N>& out) noexcept;  // latest due sample, if any
  };
  struct Clock {
    double rate_hz = 1.0;
    long long next = 0;  // index of the next sample instant
    bool due(double t_s) noexcept;
  };
  template <int N>
  struct Channel {
    Clock clock;
    DelayLine<N> line;
    bool have_last = false;
    Eigen::Matrix<double, N, 1> last = Eigen::Matrix<double, N, 1>::Zero();  // for "stuck"
  };

  template <int N>
  void emit(SensorId id, Channel<N>& ch, double t_s, double latency_s,
            const Eigen::Matrix<double, N, 1>& value);
  template <int N>
  static void deliver(Channel<N>& ch, double t_s, Reading<N>& out) noexcept;
  double gauss(SensorId id) noexcept;

  SensorSuiteConfig cfg_;
  std::array<std::mt19937_64, kSensorCount> rng_;
  // One distribution per stream: it caches the second value of each pair it draws.
  std::array<std::normal_distribution<double>, kSensorCount> normal_{};
  Eigen::Vector3d bias_a_, bias_g_;
  Channel<3> accel_, gyro_, mag_;
  Channel<1> sonar_;
  Channel<5> gps_;
  std::array<Reading<3>, 3> out3_{};
  Reading<1> sonar_out_;
  GpsReading gps_out_;
};

}  // namespace quadgnc::sim
