#pragma once
// The standard guidance problems of docs/guidance-formulation.md ("Standard
// problems") and their receding-horizon ("warm") run.
//
//   tbvp-thesis-N150          TBVP preset, N 150, origin -> (10, 10, 10)
//   tracking-thesis-N150      Tracking, N 150, pref = 0 for t < 3 s, then (10, 10, 10)
//   tracking-thesis-N150-P10  as above with control horizon P = 10
//   tracking-figure8-N30      Tracking, N 30, start (0, 0, 2),
//                             pref(t) = (4 sin wt, 4 sin wt cos wt, 2), w = 2 pi / 20 s,
//                             vref = d pref / dt, aref = 0
//   tracking-figure8-N10      as above with N 10
//   tbvp-tilt-N150            the same move as tbvp-thesis-N150 with the separable
//                             `tilt` preset (see MpcPreset::kTilt)
//   tbvp-pillar-N100          TBVP preset, N 100, origin -> (10, 10, 10) around a
//                             pillar (radius 1 m) through (5, 5): general rows
//   tracking-forest-N50       Tracking, N 50, start (0, 0, 2), pref moving at
//                             1.5 m/s along x through the 30-pillar forest of
//                             scenarios/obstacle-forest.toml: general rows
// The obstacle problems carry the rows of one linearisation (the route of
// world::plan_route, clearance 0.577 m: the Borea's radius plus the default
// margin; tracking-forest-N50 its first 4 m), frozen: the receding-horizon
// run shifts them by one stage per sample with the horizon (the last
// stage's rows repeated), as the in-loop guidance would shift its
// linearisation.
//
// All: Ts = 0.1 s, the thesis bounds, a_{-1} = 0, at rest. References are
// sampled at the stage times t0 + k Ts.
//
// Receding-horizon run (docs/guidance-formulation.md): apply a_0 to the planner's own
// model, advance one sample, shift the reference window by one sample (TBVP:
// shrink the horizon by one keeping the arrival time), re-solve; 150 samples
// (TBVP: until the horizon is exhausted).
//
//   StandardProblem sp("tracking-figure8-N30");
//   MpcFormulation f = sp.initial();
//   MpcGuidanceSolver s;  s.setup(f);
//   for (int i = 0; i < sp.run_length() && ok; ++i) {
//     s.solve(f, i > 0);  ok = sp.advance(f, s.acceleration(0));
//   }
#include <string>
#include <vector>

#include "quadgnc/guidance/mpc_formulation.hpp"
#include "quadgnc/world/obstacle_map.hpp"

namespace quadgnc::guidance {

class StandardProblem {
 public:
  /// The eight names above, in that order.
  [[nodiscard]] static std::vector<std::string> Names();
  /// Throws quadgnc::InputError("problem", ...) for an unknown name.
  explicit StandardProblem(const std::string& name);

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// The problem at t = 0.
  [[nodiscard]] const MpcFormulation& initial() const noexcept { return initial_; }
  /// Number of solves of the receding-horizon run (150).
  [[nodiscard]] int run_length() const noexcept { return 150; }
  /// One receding-horizon step: apply a0 (m/s^2) to the planner model of f,
  /// advance one sample, re-sample the references (tracking) or shrink the
  /// horizon (TBVP). Returns false when no further problem exists (TBVP
  /// horizon exhausted). Allocates nothing.
  bool advance(MpcFormulation& f, const Eigen::Vector3d& a0_mps2) const;
  /// Writes the references of f for its t0_s and horizon.
  void sample_references(MpcFormulation& f) const;
  /// Moves f's position rows one stage earlier (the last stage keeps its own).
  static void shift_rows(MpcFormulation& f);

 private:
  enum class Kind { kTbvp, kStep, kFigure8, kLine };
  // The rows of one linearisation about the route from p0 to `goal`.
  void add_obstacle_rows(const world::ObstacleMap& map, const Eigen::Vector3d& goal_m,
                         double lookahead_m);
  std::string name_;
  Kind kind_ = Kind::kTbvp;
  MpcFormulation initial_;
};

}  // namespace quadgnc::guidance
