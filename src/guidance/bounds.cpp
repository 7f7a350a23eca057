#include "quadgnc/guidance/bounds.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {
namespace {

void check_not_nan(const Eigen::Vector3d& v, const std::string& field) {
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(v[i])) throw InputError(field, "must not be nan");
  }
}

double excess_above(const Eigen::Vector3d& x, const Eigen::Vector3d& hi) {
  return std::max(0.0, (x - hi).maxCoeff());
}

}  // namespace

void GuidanceBounds::validate(const char* prefix) const {
  const std::string p(prefix);
  check_not_nan(accel_min_mps2, p + ".accel_min_mps2");
  check_not_nan(accel_max_mps2, p + ".accel_max_mps2");
  check_not_nan(accel_step_max_mps2, p + ".accel_step_max_mps2");
  check_not_nan(velocity_max_mps, p + ".velocity_max_mps");
  check_not_nan(position_min_m, p + ".position_min_m");
  check_not_nan(position_max_m, p + ".position_max_m");
  static const char* axis[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    if (accel_min_mps2[i] > accel_max_mps2[i]) {
      throw InputError(p + ".accel_min_mps2",
                       std::string("exceeds accel_max_mps2 on axis ") + axis[i]);
    }
    if (accel_min_mps2[i] > 0.0 || accel_max_mps2[i] < 0.0) {
      throw InputError(p + ".accel_min_mps2",
                       std::string("the envelope must contain a = 0 (hover) on axis ") + axis[i]);
    }
    if (!(accel_step_max_mps2[i] > 0.0)) {
      throw InputError(p + ".accel_step_max_mps2",
                       std::string("must be positive on axis ") + axis[i]);
    }
    if (!(velocity_max_mps[i] > 0.0)) {
      throw InputError(p + ".velocity_max_mps", std::string("must be positive on axis ") + axis[i]);
    }
    if (position_min_m[i] > position_max_m[i]) {
      throw InputError(p + ".position_min_m",
                       std::string("exceeds position_max_m on axis ") + axis[i]);
    }
  }
}

double GuidanceBounds::violation(const Eigen::Vector3d& p_local, const Eigen::Vector3d& v_local,
                                 const Eigen::Vector3d& a_local,
                                 const Eigen::Vector3d& a_prev_local) const {
  double worst = 0.0;
  worst = std::max(worst, excess_above(a_local, accel_max_mps2));
  worst = std::max(worst, excess_above(-a_local, -accel_min_mps2));
  worst = std::max(worst, excess_above((a_local - a_prev_local).cwiseAbs(), accel_step_max_mps2));
  worst = std::max(worst, excess_above(v_local.cwiseAbs(), velocity_max_mps));
  worst = std::max(worst, excess_above(p_local, position_max_m));
  worst = std::max(worst, excess_above(-p_local, -position_min_m));
  return worst;
}

}  // namespace quadgnc::guidance
