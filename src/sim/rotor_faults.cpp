#include "quadgnc/sim/rotor_faults.hpp"

#include <cmath>

#include "quadgnc/error.hpp"

namespace quadgnc::sim {

void RotorFaults::add(const RotorFault& f) {
  if (f.rotor < 0) throw InputError("faults.rotor.rotor", "must be >= 0 (0-based rotor index)");
  if (!std::isfinite(f.start_s) || f.start_s < 0.0) {
    throw InputError("faults.rotor.start_s", "must be finite and >= 0");
  }
  if (std::isnan(f.duration_s) || !(f.duration_s > 0.0)) {
    throw InputError("faults.rotor.duration_s", "must be > 0 (inf: until the end)");
  }
  if (!std::isfinite(f.efficiency) || f.efficiency < 0.0 || f.efficiency > 1.0) {
    throw InputError("faults.rotor.efficiency", "must be in [0, 1] (fraction of thrust left)");
  }
  if (count_ >= kMaxFaults) {
    throw InputError("faults.rotor", "at most " + std::to_string(kMaxFaults) + " rotor faults");
  }
  faults_[static_cast<std::size_t>(count_++)] = f;
}

int RotorFaults::max_rotor() const noexcept {
  int m = -1;
  for (int i = 0; i < count_; ++i) m = std::max(m, faults_[static_cast<std::size_t>(i)].rotor);
  return m;
}

double RotorFaults::efficiency(int rotor, double t_s) const noexcept {
  double eta = 1.0;
  for (int i = 0; i < count_; ++i) {
    const RotorFault& f = faults_[static_cast<std::size_t>(i)];
    if (f.rotor == rotor && t_s >= f.start_s && t_s - f.start_s < f.duration_s) eta *= f.efficiency;
  }
  return eta;
}

}  // namespace quadgnc::sim
