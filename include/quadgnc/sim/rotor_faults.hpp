#pragma once
// Scheduled rotor faults: a rotor that delivers only part of its thrust.
//
// A fault scales rotor i's force by `efficiency` in [0, 1] while
// start_s <= t < start_s + duration_s (a damaged propeller, a weak motor or
// ESC, efficiency 0 a rotor out). The scaling applies to the saturated
// command, before the motor lag, so the ACTUAL rotor force is
// eta * sat(f_cmd): the rotor's drag torque (b f_i in B_zm) falls with it,
// as both scale with the square of the rotor speed. The controller and the
// allocation are not told: the fault is for the loop to survive.
// Several faults on one rotor multiply. Evaluation allocates nothing.
#include <array>
#include <limits>

namespace quadgnc::sim {

struct RotorFault {
  int rotor = 0;  ///< 0-based rotor index (model/vehicle_config.hpp layout)
  double start_s = 0.0;
  double duration_s = std::numeric_limits<double>::infinity();  ///< > 0; inf = for good
  double efficiency = 1.0;                                      ///< in [0, 1]
};

class RotorFaults {
 public:
  static constexpr int kMaxFaults = 16;
  /// Throws InputError naming "faults.rotor.rotor" (negative),
  /// "faults.rotor.start_s", "faults.rotor.duration_s",
  /// "faults.rotor.efficiency" (outside [0, 1] or not finite) or
  /// "faults.rotor" (more than kMaxFaults).
  void add(const RotorFault& fault);
  [[nodiscard]] int count() const noexcept { return count_; }
  [[nodiscard]] const RotorFault& fault(int i) const {
    return faults_.at(static_cast<std::size_t>(i));
  }
  /// Largest rotor index used (-1 if none), for checking against a vehicle.
  [[nodiscard]] int max_rotor() const noexcept;
  /// Product of the efficiencies of the faults on `rotor` active at t.
  [[nodiscard]] double efficiency(int rotor, double t_s) const noexcept;

 private:
  std::array<RotorFault, kMaxFaults> faults_{};
  int count_ = 0;
};

}  // namespace quadgnc::sim
