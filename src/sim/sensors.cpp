#include "quadgnc/sim/sensors.hpp"

#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::sim {

namespace {

constexpr std::array<const char*, kSensorCount> kNames = {"accel", "gyro", "mag", "sonar", "gps"};
constexpr double kTimeEps = 1e-9;

double quantise(double v, double q) noexcept { return q > 0.0 ? q * std::round(v / q) : v; }

std::string field(SensorId id, const char* name) {
  return std::string("sensors.") + kNames[static_cast<int>(id)] + "." + name;
}

void require_positive(double v, SensorId id, const char* name) {
  if (!std::isfinite(v) || v <= 0.0)
    throw InputError(field(id, name), "must be positive and finite");
}
void require_nonnegative(double v, SensorId id, const char* name) {
  if (!std::isfinite(v) || v < 0.0) throw InputError(field(id, name), "must be finite and >= 0");
}
void require_finite(const Eigen::Vector3d& v, SensorId id, const char* name) {
  if (!v.allFinite()) throw InputError(field(id, name), "must be finite");
}
void require_timing(double rate_hz, double latency_s, SensorId id) {
  require_positive(rate_hz, id, "rate_hz");
  require_nonnegative(latency_s, id, "latency_s");
  if (latency_s * rate_hz + 2.0 > SensorSuite::kLatencySlots) {
    throw InputError(field(id, "latency_s"), "holds more than " +
                                                 std::to_string(SensorSuite::kLatencySlots - 2) +
                                                 " samples in flight (latency_s * rate_hz)");
  }
}

// splitmix64: decorrelates the per-sensor seeds derived from one seed.
std::uint64_t mix(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

const char* sensor_name(SensorId id) noexcept { return kNames[static_cast<int>(id)]; }

std::optional<SensorId> sensor_from_name(std::string_view name) noexcept {
  for (int i = 0; i < kSensorCount; ++i) {
    if (name == kNames[i]) return static_cast<SensorId>(i);
  }
  return std::nullopt;
}

void SensorFaults::add_dropout(double start_s, double duration_s, const std::string& f) {
  if (!std::isfinite(start_s) || start_s < 0.0) {
    throw InputError(f + ".start_s", "must be finite and >= 0");
  }
  if (!std::isfinite(duration_s) || duration_s <= 0.0) {
    throw InputError(f + ".duration_s", "must be positive and finite");
  }
  if (dropout_count >= kMaxDropouts) {
    throw InputError(f, "at most " + std::to_string(kMaxDropouts) + " dropouts per sensor");
  }
  dropouts[static_cast<std::size_t>(dropout_count++)] = {start_s, duration_s};
}

bool SensorFaults::dropped(double t_s) const noexcept {
  for (int i = 0; i < dropout_count; ++i) {
    const auto& w = dropouts[static_cast<std::size_t>(i)];
    if (t_s >= w.start_s && t_s < w.start_s + w.duration_s) return true;
  }
  return false;
}

void SensorSuiteConfig::validate() const {
  using S = SensorId;
  require_timing(accel.rate_hz, accel.latency_s, S::kAccelerometer);
  require_nonnegative(accel.noise_std_mps2, S::kAccelerometer, "noise_std_mps2");
  require_finite(accel.bias_mps2, S::kAccelerometer, "bias_mps2");
  require_nonnegative(accel.bias_walk_mps2_per_sqrt_s, S::kAccelerometer,
                      "bias_walk_mps2_per_sqrt_s");
  require_nonnegative(accel.quantum_mps2, S::kAccelerometer, "quantum_mps2");

  require_timing(gyro.rate_hz, gyro.latency_s, S::kGyroscope);
  require_nonnegative(gyro.noise_std_radps, S::kGyroscope, "noise_std_radps");
  require_finite(gyro.bias_radps, S::kGyroscope, "bias_radps");
  require_nonnegative(gyro.bias_walk_radps_per_sqrt_s, S::kGyroscope, "bias_walk_radps_per_sqrt_s");
  require_nonnegative(gyro.quantum_radps, S::kGyroscope, "quantum_radps");

  require_timing(mag.rate_hz, mag.latency_s, S::kMagnetometer);
  require_nonnegative(mag.noise_std_uT, S::kMagnetometer, "noise_std_uT");
  require_finite(mag.bias_uT, S::kMagnetometer, "bias_uT");
  require_nonnegative(mag.quantum_uT, S::kMagnetometer, "quantum_uT");
  require_finite(mag.field_local_uT, S::kMagnetometer, "field_local_uT");
  if (mag.field_local_uT.head<2>().norm() < 1e-3) {
    throw InputError(field(S::kMagnetometer, "field_local_uT"),
                     "needs a horizontal component (heading reference)");
  }

  require_timing(sonar.rate_hz, sonar.latency_s, S::kSonar);
  require_nonnegative(sonar.noise_std_m, S::kSonar, "noise_std_m");
  if (!std::isfinite(sonar.bias_m)) throw InputError(field(S::kSonar, "bias_m"), "must be finite");
  require_nonnegative(sonar.quantum_m, S::kSonar, "quantum_m");
  require_nonnegative(sonar.min_range_m, S::kSonar, "min_range_m");
  require_positive(sonar.max_range_m, S::kSonar, "max_range_m");
  if (sonar.max_range_m <= sonar.min_range_m) {
    throw InputError(field(S::kSonar, "max_range_m"), "must exceed min_range_m");
  }

  require_timing(gps.rate_hz, gps.latency_s, S::kGps);
  require_nonnegative(gps.position_noise_m, S::kGps, "position_noise_m");
  require_nonnegative(gps.velocity_noise_mps, S::kGps, "velocity_noise_mps");
  require_nonnegative(gps.altitude_noise_m, S::kGps, "altitude_noise_m");
  require_nonnegative(gps.quantum_m, S::kGps, "quantum_m");

  for (int i = 0; i < kSensorCount; ++i) {
    const std::string f = std::string("faults.") + kNames[i];
    const SensorFaults& fs = faults[static_cast<std::size_t>(i)];
    if (std::isnan(fs.stuck_from_s) || fs.stuck_from_s < 0.0) {
      throw InputError(f + ".stuck.start_s", "must be >= 0");
    }
    if (fs.dropout_count < 0 || fs.dropout_count > SensorFaults::kMaxDropouts) {
      throw InputError(f + ".dropout", "bad dropout count");
    }
  }
}

template <int N>
void SensorSuite::DelayLine<N>::push(const Reading<N>& r) noexcept {
  if (size == kLatencySlots) {  // cannot happen after validate(); keep the newest
    head = (head + 1) % kLatencySlots;
    --size;
  }
  slots[static_cast<std::size_t>((head + size) % kLatencySlots)] = r;
  ++size;
}

template <int N>
bool SensorSuite::DelayLine<N>::pop_due(double t_s, Reading<N>& out) noexcept {
  bool got = false;
  while (size > 0 && slots[static_cast<std::size_t>(head)].t_delivered_s <= t_s + kTimeEps) {
    out = slots[static_cast<std::size_t>(head)];
    head = (head + 1) % kLatencySlots;
    --size;
    got = true;
  }
  return got;
}

bool SensorSuite::Clock::due(double t_s) noexcept {
  if (t_s + kTimeEps < static_cast<double>(next) / rate_hz) return false;
  // Skip instants already passed (rate above the update rate).
  next = static_cast<long long>(std::floor((t_s + kTimeEps) * rate_hz)) + 1;
  return true;
}

SensorSuite::SensorSuite(const SensorSuiteConfig& config, double t0_s) : cfg_(config) {
  cfg_.validate();
  for (int i = 0; i < kSensorCount; ++i) {
    rng_[static_cast<std::size_t>(i)].seed(mix(cfg_.seed * 16u + static_cast<std::uint64_t>(i)));
  }
  bias_a_ = cfg_.accel.bias_mps2;
  bias_g_ = cfg_.gyro.bias_radps;
  accel_.clock.rate_hz = cfg_.accel.rate_hz;
  gyro_.clock.rate_hz = cfg_.gyro.rate_hz;
  mag_.clock.rate_hz = cfg_.mag.rate_hz;
  sonar_.clock.rate_hz = cfg_.sonar.rate_hz;
  gps_.clock.rate_hz = cfg_.gps.rate_hz;
  for (Clock* c : {&accel_.clock, &gyro_.clock, &mag_.clock, &sonar_.clock, &gps_.clock}) {
    c->next = static_cast<long long>(std::ceil(t0_s * c->rate_hz - kTimeEps));
  }
}

double SensorSuite::gauss(SensorId id) noexcept {
  const auto i = static_cast<std::size_t>(id);
  return normal_[i](rng_[i]);
}

template <int N>
void SensorSuite::emit(SensorId id, Channel<N>& ch, double t_s, double latency_s,
                       const Eigen::Matrix<double, N, 1>& value) {
  const SensorFaults& f = cfg_.faults_of(id);
  if (f.dropped(t_s)) return;
  Reading<N> r;
  r.t_sample_s = t_s;
  r.t_delivered_s = t_s + latency_s;
  if (f.stuck(t_s) && ch.have_last) {
    r.value = ch.last;
  } else {
    r.value = value;
    if (!f.stuck(t_s)) {
      ch.last = value;
      ch.have_last = true;
    }
  }
  ch.line.push(r);
}

template <int N>
void SensorSuite::deliver(Channel<N>& ch, double t_s, Reading<N>& out) noexcept {
  Reading<N> r;
  if (ch.line.pop_due(t_s, r)) {
    out = r;
    out.fresh = true;
  } else {
    out.fresh = false;
  }
}

void SensorSuite::update(double t_s, const model::RigidBodyState& x,
                         const Eigen::Vector3d& specific_force_body) {
  using S = SensorId;
  const Eigen::Matrix3d R = x.q_local_body.toRotationMatrix();

  if (accel_.clock.due(t_s)) {
    const auto& c = cfg_.accel;
    const double T = 1.0 / c.rate_hz;
    Eigen::Vector3d y;
    for (int i = 0; i < 3; ++i) {
      bias_a_(i) += c.bias_walk_mps2_per_sqrt_s * std::sqrt(T) * gauss(S::kAccelerometer);
      y(i) = quantise(
          specific_force_body(i) + bias_a_(i) + c.noise_std_mps2 * gauss(S::kAccelerometer),
          c.quantum_mps2);
    }
    emit(S::kAccelerometer, accel_, t_s, c.latency_s, y);
  }
  if (gyro_.clock.due(t_s)) {
    const auto& c = cfg_.gyro;
    const double T = 1.0 / c.rate_hz;
    Eigen::Vector3d y;
    for (int i = 0; i < 3; ++i) {
      bias_g_(i) += c.bias_walk_radps_per_sqrt_s * std::sqrt(T) * gauss(S::kGyroscope);
      y(i) = quantise(x.w_body(i) + bias_g_(i) + c.noise_std_radps * gauss(S::kGyroscope),
                      c.quantum_radps);
    }
    emit(S::kGyroscope, gyro_, t_s, c.latency_s, y);
  }
  if (mag_.clock.due(t_s)) {
    const auto& c = cfg_.mag;
    const Eigen::Vector3d m = R.transpose() * c.field_local_uT;
    Eigen::Vector3d y;
    for (int i = 0; i < 3; ++i) {
      y(i) = quantise(m(i) + c.bias_uT(i) + c.noise_std_uT * gauss(S::kMagnetometer), c.quantum_uT);
    }
    emit(S::kMagnetometer, mag_, t_s, c.latency_s, y);
  }
  if (sonar_.clock.due(t_s)) {
    const auto& c = cfg_.sonar;
    const double n = gauss(S::kSonar);
    const double cos_tilt = R(2, 2);
    if (cos_tilt > 0.1) {
      const double range = x.p_local.z() / cos_tilt + c.bias_m + c.noise_std_m * n;
      if (range >= c.min_range_m && range <= c.max_range_m) {
        emit(S::kSonar, sonar_, t_s, c.latency_s,
             Eigen::Matrix<double, 1, 1>(quantise(range, c.quantum_m)));
      }
    }
  }
  if (gps_.clock.due(t_s)) {
    const auto& c = cfg_.gps;
    Eigen::Matrix<double, 5, 1> y;
    y(0) = x.p_local.x() + c.position_noise_m * gauss(S::kGps);
    y(1) = x.p_local.y() + c.position_noise_m * gauss(S::kGps);
    y(2) = x.p_local.z() + c.altitude_noise_m * gauss(S::kGps);
    y(3) = x.v_local.x() + c.velocity_noise_mps * gauss(S::kGps);
    y(4) = x.v_local.y() + c.velocity_noise_mps * gauss(S::kGps);
    for (int i = 0; i < 5; ++i) y(i) = quantise(y(i), c.quantum_m);
    emit(S::kGps, gps_, t_s, c.latency_s, y);
  }

  deliver(accel_, t_s, out3_[0]);
  deliver(gyro_, t_s, out3_[1]);
  deliver(mag_, t_s, out3_[2]);
  deliver(sonar_, t_s, sonar_out_);
  deliver(gps_, t_s, gps_out_);
}

}  // namespace quadgnc::sim
