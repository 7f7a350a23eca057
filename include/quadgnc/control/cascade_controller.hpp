#pragma once
// The cascade the flight loop calls every physics step (1 kHz):
// reference + estimated state -> position loop -> flatness -> attitude loop
// -> total thrust (N, along body z) and body torques (N m). The flight layer
// dispatches them to the rotors with model/allocation.
//
//   CascadeController ctl(CascadeParams{...});
//   ControlOutput u = ctl.update(ref, {p, v, q, w}, 1e-3);
//   // u.thrust_N, u.torque_body_Nm -> allocation
#include "quadgnc/control/attitude_controller.hpp"
#include "quadgnc/control/position_controller.hpp"

namespace quadgnc::control {

struct CascadeParams {
  PositionControllerParams position;
  AttitudeControllerParams attitude;
};

/// Estimated state of the vehicle (local frame, body rates).
struct VehicleStateEstimate {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_local_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_body = Eigen::Vector3d::Zero();
};

struct ControlOutput {
  double thrust_N = 0.0;
  Eigen::Vector3d torque_body_Nm = Eigen::Vector3d::Zero();
  PositionCommand position;  ///< diagnostics: desired attitude, clamps, status
  AttitudeCommand attitude;
};

class CascadeController {
 public:
  /// Both parameter sets are taken as given (fill both from VehicleParams).
  /// Throws InputError as the two loops' constructors do.
  explicit CascadeController(const CascadeParams& params = {});
  ControlOutput update(const TrajectoryReference& ref, const VehicleStateEstimate& x,
                       double dt_s) noexcept;
  void reset() noexcept { position_.reset(); }
  [[nodiscard]] PositionController& position() noexcept { return position_; }
  [[nodiscard]] const AttitudeController& attitude() const noexcept { return attitude_; }

 private:
  PositionController position_;
  AttitudeController attitude_;
};

}  // namespace quadgnc::control
