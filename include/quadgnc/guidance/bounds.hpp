#pragma once
// The guidance envelope: the bounds of docs/guidance-formulation.md, per axis in
// the local frame (x north, y west, z up). Any bound may be infinite.
//
//   accel_min <= a_k <= accel_max                (thrust/tilt envelope)
//   |a_k - a_{k-1}| <= accel_step_max            (per guidance sample)
//   |v_k| <= velocity_max
//   position_min <= p_k <= position_max          (default: only z >= 0)
//
// The defaults are the thesis's chapter-7 bounds.
#include <Eigen/Core>
#include <limits>

namespace quadgnc::guidance {

struct GuidanceBounds {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  Eigen::Vector3d accel_min_mps2{-33.33, -33.33, -9.81};
  Eigen::Vector3d accel_max_mps2{33.33, 33.33, 33.33};
  Eigen::Vector3d accel_step_max_mps2{0.1, 0.1, 0.1};  ///< per sample
  Eigen::Vector3d velocity_max_mps = Eigen::Vector3d::Constant(kInf);
  Eigen::Vector3d position_min_m{-kInf, -kInf, 0.0};
  Eigen::Vector3d position_max_m = Eigen::Vector3d::Constant(kInf);

  /// Throws quadgnc::InputError naming "<prefix>.<field>" for NaN, min > max,
  /// a negative step or velocity bound, or an acceleration envelope that
  /// excludes hover (a = 0).
  void validate(const char* prefix = "guidance.bounds") const;

  /// Largest excess of (p, v, a, a - a_prev) over these bounds; 0 if inside.
  /// Mixed units (m, m/s, m/s^2): the largest number, as reported in
  /// summary.json's max_bound_violation.
  [[nodiscard]] double violation(const Eigen::Vector3d& p_local, const Eigen::Vector3d& v_local,
                                 const Eigen::Vector3d& a_local,
                                 const Eigen::Vector3d& a_prev_local) const;
};

}  // namespace quadgnc::guidance
