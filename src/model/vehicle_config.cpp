#include "quadgnc/model/vehicle_config.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::model {

namespace {
void require_positive(double v, const char* field) {
  if (!std::isfinite(v) || v <= 0.0) {
    throw InputError(std::string("vehicle.") + field,
                     "must be positive and finite (got " + std::to_string(v) + ")");
  }
}
}  // namespace

void VehicleConfig::validate() const {
  require_positive(mass_kg, "mass_kg");
  require_positive(arm_length_m, "arm_length_m");
  require_positive(propeller_diameter_m, "propeller_diameter_m");
  require_positive(height_m, "height_m");
  if (!(radius_m >= 0.0) || !std::isfinite(radius_m)) {
    throw InputError("vehicle.radius_m",
                     "must be finite and >= 0 (0: arm length plus half a propeller)");
  }
  require_positive(thrust_coefficient_N_s2, "thrust_coefficient_N_s2");
  require_positive(yaw_torque_coefficient_m, "yaw_torque_coefficient_m");
  require_positive(gravity_mps2, "gravity_mps2");
  if (!inertia_kgm2.allFinite()) throw InputError("vehicle.inertia_kgm2", "must be finite");
  if ((inertia_kgm2 - inertia_kgm2.transpose()).norm() > 1e-12 * inertia_kgm2.norm()) {
    throw InputError("vehicle.inertia_kgm2", "must be symmetric");
  }
  const Eigen::Vector3d I =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(inertia_kgm2, Eigen::EigenvaluesOnly)
          .eigenvalues();
  if (!(I.minCoeff() > 0.0)) {
    throw InputError("vehicle.inertia_kgm2",
                     "must be positive definite (smallest principal moment " +
                         std::to_string(I.minCoeff()) + ")");
  }
  // Eigenvalues are sorted ascending: the only binding inequality is I0 + I1 >= I2.
  if (I(0) + I(1) < I(2) * (1.0 - 1e-12)) {
    throw InputError("vehicle.inertia_kgm2",
                     "principal moments violate the triangle inequality (I1 + I2 >= I3)");
  }
  if (rotor_count < 4 || rotor_count > kMaxRotors || rotor_count % 2 != 0) {
    throw InputError("vehicle.rotor_count", "must be even and within [4, " +
                                                std::to_string(kMaxRotors) + "] (got " +
                                                std::to_string(rotor_count) + ")");
  }
  if (!std::isfinite(first_rotor_angle_rad)) {
    throw InputError("vehicle.first_rotor_angle_rad", "must be finite");
  }
  if (!std::isfinite(rotor_force_min_N) || rotor_force_min_N < 0.0) {
    throw InputError("vehicle.rotor_force_min_N",
                     "must be finite and >= 0 (got " + std::to_string(rotor_force_min_N) + ")");
  }
  if (!std::isfinite(rotor_force_max_N) || !(rotor_force_max_N > rotor_force_min_N)) {
    throw InputError("vehicle.rotor_force_max_N",
                     "must be finite and greater than rotor_force_min_N (got " +
                         std::to_string(rotor_force_max_N) + ")");
  }
  if (rotor_count * rotor_force_max_N <= mass_kg * gravity_mps2) {
    throw InputError("vehicle.rotor_force_max_N",
                     "rotor_count * rotor_force_max_N must exceed the weight mass_kg * "
                     "gravity_mps2 (the vehicle could not hover)");
  }
  if (!std::isfinite(motor_time_constant_s) || motor_time_constant_s < 0.0) {
    throw InputError("vehicle.motor_time_constant_s",
                     "must be finite and >= 0 (got " + std::to_string(motor_time_constant_s) + ")");
  }
}

}  // namespace quadgnc::model
