#pragma once
// Everything a closed-loop flight needs, in SI units and validated types.
// The app layer fills it from a TOML scenario (app/scenario.hpp); Python and
// tests may fill it directly. Defaults reproduce the thesis's set-up:
// the Borea vehicle, Ts = 0.1 s guidance, 1 kHz physics, thesis bounds.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "quadgnc/control/cascade_controller.hpp"
#include "quadgnc/guidance/bounds.hpp"
#include "quadgnc/guidance/polynomial.hpp"
#include "quadgnc/model/vehicle_params.hpp"
#include "quadgnc/sim/disturbance.hpp"

namespace quadgnc::flight {

enum class GuidanceMethod { kPolynomial, kTbvp, kTracking };
[[nodiscard]] const char* to_string(GuidanceMethod m) noexcept;

struct SimulationSettings {
  double duration_s = 15.0;    ///< simulated time
  double sample_time_s = 0.1;  ///< guidance sample Ts (one log row each)
  double physics_rate_hz = 1000.0;
};

struct InitialSettings {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
};

struct TargetSettings {
  bool given = false;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  double departure_time_s = 0.0;         ///< hover at the start until then
  std::optional<double> arrival_time_s;  ///< fixed arrival (TBVP, polynomial)
  double yaw_rad = 0.0;
};

/// Settings of the constrained guidance (TBVP and tracking). Unset optionals
/// take the preset's value (guidance-formulation.md table of presets).
struct MpcSettings {
  std::string preset;                  ///< "" = the method's thesis preset
  std::optional<int> horizon;          ///< N (TBVP default: departure->arrival)
  std::optional<int> control_horizon;  ///< P (da = 0 for k >= P)
  std::optional<double> rho, gamma, gamma_a;
  std::optional<std::vector<std::pair<int, int>>> pairs;  ///< axis indices 0=x 1=y 2=z
  bool soft_bounds = false;           ///< penalise instead of forbid state bounds
  int horizon_growth = 10;            ///< TBVP: stages added per infeasible retry
  int max_horizon = 600;              ///< TBVP: never grow beyond this
  double update_budget_us = 50000.0;  ///< TBVP: stop growing after this much solve time
  double solver_time_limit_us = 0.0;  ///< 0 = no budget
  int solver_max_iterations = 60;
};

struct ReferenceSettings {
  std::string type = "step";  ///< "step" | "waypoints" | "figure8" | "csv"
  double step_time_s = 0.0;
  std::optional<Eigen::Vector3d> step_position_m;  ///< default: the target
  std::vector<double> times_s;
  std::vector<Eigen::Vector3d> positions_m;
  Eigen::Vector3d center_m{0.0, 0.0, 2.0};
  double amplitude_m = 4.0;
  double period_s = 20.0;
  std::string csv_file;
};

struct GuidanceSettings {
  GuidanceMethod method = GuidanceMethod::kPolynomial;
  guidance::GuidanceBounds bounds;
  guidance::PolynomialOptions polynomial;
  MpcSettings mpc;
  ReferenceSettings reference;
};

/// Unmodelled vehicle errors (issue 7 item 4; scenario keys
/// [disturbances] mass_error, inertia_error). The SIMULATED vehicle is the
/// nominal one with mass (1 + mass_error) m and inertia (1 + inertia_error) I
/// (a uniform scale keeps I physical); guidance, controller and embedded
/// models keep the nominal `vehicle`, so the error is truly unmodelled.
struct ModelErrors {
  double mass_error = 0.0;     ///< fraction, > -0.9
  double inertia_error = 0.0;  ///< fraction, > -0.9
};

struct FlightConfig {
  std::string name = "unnamed";
  model::VehicleParams vehicle;
  SimulationSettings simulation;
  InitialSettings initial;
  TargetSettings target;
  GuidanceSettings guidance;
  sim::Disturbances disturbances;
  ModelErrors model_errors;
  /// Controller gains, envelope and EMC. mass, inertia and gravity inside
  /// are overwritten from `vehicle` and emc.sample_time_s from the physics
  /// rate when the flight is built.
  control::CascadeParams control;

  /// Cross-field checks (InputError naming the field): positive durations and
  /// rates, sample time a whole number of physics steps, target above ground
  /// and finite, arrival after departure, a target for TBVP/polynomial.
  /// model_errors in (-0.9, 10] ("disturbances.mass_error",
  /// "disturbances.inertia_error"; the perturbed vehicle must still hover).
  void validate() const;

  /// The simulated vehicle: `vehicle` with model_errors applied.
  [[nodiscard]] model::VehicleParams true_vehicle() const;
};

}  // namespace quadgnc::flight
