#pragma once
// One sample of a reference trajectory: the flat outputs of the quadrotor
// (position and its derivatives up to snap, local frame) and the yaw with its
// derivatives (thesis 3.1, differential flatness). Guidance laws produce it
// (polynomial plans, MPC plans, tracking references); the controller tracks
// it and the flatness map turns it into attitude, rates and torques.
// Derivatives a reference does not define are zero.
#include <Eigen/Core>

namespace quadgnc::model {

struct ReferenceSample {
  Eigen::Vector3d p_local = Eigen::Vector3d::Zero();     ///< m
  Eigen::Vector3d v_local = Eigen::Vector3d::Zero();     ///< m/s
  Eigen::Vector3d a_local = Eigen::Vector3d::Zero();     ///< m/s^2
  Eigen::Vector3d jerk_local = Eigen::Vector3d::Zero();  ///< m/s^3
  Eigen::Vector3d snap_local = Eigen::Vector3d::Zero();  ///< m/s^4
  double yaw_rad = 0.0;  ///< control/flatness.hpp yaw definition (projected body x heading)
  double yaw_rate_radps = 0.0;
  double yaw_accel_radps2 = 0.0;
};

}  // namespace quadgnc::model
