#include "quadgnc/guidance/standard_problems.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "quadgnc/error.hpp"
#include "quadgnc/guidance/obstacle_rows.hpp"
#include "quadgnc/model/vehicle_config.hpp"

namespace {
// tracking-forest-N50: the part of the route its 5 s horizon plans over.
constexpr double kForestLookahead_m = 4.0;
}  // namespace

namespace quadgnc::guidance {

std::vector<std::string> StandardProblem::Names() {
  return {"tbvp-thesis-N150",     "tracking-thesis-N150", "tracking-thesis-N150-P10",
          "tracking-figure8-N30", "tracking-figure8-N10", "tbvp-tilt-N150",
          "tbvp-pillar-N100",     "tracking-forest-N50"};
}

StandardProblem::StandardProblem(const std::string& name) : name_(name) {
  if (name == "tbvp-thesis-N150" || name == "tbvp-tilt-N150") {
    kind_ = Kind::kTbvp;
    initial_ = make_formulation(
        name == "tbvp-thesis-N150" ? MpcPreset::kThesisTbvp : MpcPreset::kTilt, 150);
    initial_.p_target_m = {10.0, 10.0, 10.0};
  } else if (name == "tracking-thesis-N150" || name == "tracking-thesis-N150-P10") {
    kind_ = Kind::kStep;
    initial_ = make_formulation(MpcPreset::kThesisTracking, 150);
    if (name == "tracking-thesis-N150-P10") initial_.control_horizon = 10;
  } else if (name == "tracking-figure8-N30" || name == "tracking-figure8-N10") {
    kind_ = Kind::kFigure8;
    initial_ =
        make_formulation(MpcPreset::kThesisTracking, name == "tracking-figure8-N30" ? 30 : 10);
    initial_.p0_m = {0.0, 0.0, 2.0};
  } else if (name == "tbvp-pillar-N100") {
    kind_ = Kind::kTbvp;
    initial_ = make_formulation(MpcPreset::kThesisTbvp, 100);
    initial_.p_target_m = {10.0, 10.0, 10.0};
    world::ObstacleMap map;
    map.obstacles.push_back(world::make_cylinder({5.0, 5.0}, 1.0, 0.0, world::kInf, "pillar"));
    add_obstacle_rows(map, initial_.p_target_m, world::kInf);
  } else if (name == "tracking-forest-N50") {
    kind_ = Kind::kLine;
    initial_ = make_formulation(MpcPreset::kThesisTracking, 50);
    initial_.p0_m = {0.0, 0.0, 2.0};
    world::ForestConfig forest;  // scenarios/obstacle-forest.toml
    forest.seed = 7;
    forest.count = 30;
    forest.region_min_m = {2.0, -8.0};
    forest.region_max_m = {22.0, 8.0};
    const Eigen::Vector3d goal(24.0, 0.0, 2.0);
    world::ObstacleMap map;
    map.obstacles = world::generate_forest(forest, initial_.p0_m, goal);
    add_obstacle_rows(map, goal, kForestLookahead_m);
  } else {
    throw InputError("problem", "unknown standard problem \"" + name + "\"");
  }
  sample_references(initial_);
}

void StandardProblem::add_obstacle_rows(const world::ObstacleMap& map,
                                        const Eigen::Vector3d& goal_m, double lookahead_m) {
  // The Borea's radius plus the default guidance.obstacle_margin_m.
  const double clearance_m = model::borea().collision_radius_m() + 0.2;
  world::RouteConfig rc;
  rc.clearance_m = clearance_m;
  const world::Route route = world::plan_route(map, initial_.p0_m, goal_m, rc);
  if (!route.found) throw InputError("problem", name_ + ": no route (" + route.reason + ")");
  ObstacleRows rows;
  const int N = initial_.horizon;
  rows.setup(map, {.clearance_m = clearance_m}, N);
  rows.size(initial_, N);
  // The route's first lookahead_m only (a tracking horizon covers part of
  // it): cut there, then sampled like the guidance's first linearisation.
  world::Route part = route;
  if (lookahead_m < route.length_m) {
    part.points_m.assign(1, route.points_m.front());
    double s = 0.0;
    for (std::size_t i = 1; i < route.points_m.size(); ++i) {
      const Eigen::Vector3d d = route.points_m[i] - route.points_m[i - 1];
      const double l = d.norm();
      if (s + l >= lookahead_m) {
        part.points_m.push_back(route.points_m[i - 1] + d * ((lookahead_m - s) / l));
        break;
      }
      part.points_m.push_back(route.points_m[i]);
      s += l;
    }
    part.length_m = lookahead_m;
  }
  std::vector<Eigen::Vector3d> p_lin;
  seed_from_route(part, N, initial_.Ts_s, p_lin);
  rows.build(p_lin, N, initial_);
}

void StandardProblem::sample_references(MpcFormulation& f) const {
  if (kind_ == Kind::kTbvp) return;
  const int N = f.horizon;
  const double w = 2.0 * std::numbers::pi / 20.0;
  for (int k = 0; k <= N; ++k) {
    const double t = f.t0_s + k * f.Ts_s;
    if (kind_ == Kind::kStep) {
      // t_k < 3 s, decided on the sample index to avoid rounding at 3 s.
      const bool before = std::llround(t / f.Ts_s) < std::llround(3.0 / f.Ts_s);
      f.pref_m[k] = before ? Eigen::Vector3d::Zero() : Eigen::Vector3d(10.0, 10.0, 10.0);
      f.vref_mps[k].setZero();
    } else if (kind_ == Kind::kLine) {
      f.pref_m[k] = {std::min(24.0, 1.5 * t), 0.0, 2.0};
      f.vref_mps[k] = {1.5 * t < 24.0 ? 1.5 : 0.0, 0.0, 0.0};
    } else {
      const double s = std::sin(w * t), c = std::cos(w * t);
      f.pref_m[k] = {4.0 * s, 4.0 * s * c, 2.0};
      f.vref_mps[k] = {4.0 * w * c, 4.0 * w * (c * c - s * s), 0.0};
    }
    if (k < N) f.aref_mps2[k].setZero();
  }
}

void StandardProblem::shift_rows(MpcFormulation& f) {
  // Stage k takes the rows of stage k + 1; the last keeps its own.
  const int m = f.max_position_rows;
  if (m == 0) return;
  for (int k = 1; k < f.horizon; ++k) {
    f.position_row_count[k] = f.position_row_count[k + 1];
    for (int i = 0; i < m; ++i) f.position_rows[k * m + i] = f.position_rows[(k + 1) * m + i];
  }
}

bool StandardProblem::advance(MpcFormulation& f, const Eigen::Vector3d& a0) const {
  const double T = f.Ts_s;
  f.p0_m += T * f.v0_mps + 0.5 * T * T * a0;
  f.v0_mps += T * a0;
  f.a_prev_mps2 = a0;
  f.t0_s += T;
  shift_rows(f);
  if (kind_ == Kind::kTbvp) {
    if (f.horizon <= 1) return false;
    f.horizon -= 1;
    return true;
  }
  sample_references(f);
  return true;
}

}  // namespace quadgnc::guidance
