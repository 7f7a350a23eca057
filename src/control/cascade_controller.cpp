#include "quadgnc/control/cascade_controller.hpp"

namespace quadgnc::control {

CascadeController::CascadeController(const CascadeParams& p)
    : position_(p.position), attitude_(p.attitude) {}

ControlOutput CascadeController::update(const TrajectoryReference& ref,
                                        const VehicleStateEstimate& x, double dt_s) noexcept {
  ControlOutput out;
  out.position = position_.update(ref, x.position_m, x.velocity_mps, x.q_local_body, dt_s);
  out.attitude = attitude_.update(out.position.q_local_body_des, out.position.w_body_des,
                                  out.position.w_dot_body_des, x.q_local_body, x.w_body);
  out.thrust_N = out.position.thrust_N;
  out.torque_body_Nm = out.attitude.torque_body_Nm;
  return out;
}

}  // namespace quadgnc::control
