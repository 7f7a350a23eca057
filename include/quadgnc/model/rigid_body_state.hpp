#pragma once
// The state of the vehicle as a rigid body (thesis 5.2): the one state type
// the simulator integrates, the navigator estimates and the controller and
// guidance act on. Frames as in docs/conventions.md: position and velocity in
// the local frame (x north, y west, z up), attitude q_local_body (Hamilton,
// w x y z; v_local = q_local_body * v_body), body rates in the body frame.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace quadgnc::model {

struct RigidBodyState {
  Eigen::Vector3d p_local = Eigen::Vector3d::Zero();  ///< m
  Eigen::Vector3d v_local = Eigen::Vector3d::Zero();  ///< m/s
  Eigen::Quaterniond q_local_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_body = Eigen::Vector3d::Zero();  ///< rad/s
};

}  // namespace quadgnc::model
