#include "quadgnc/guidance/obstacle_rows.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {

namespace {
using Eigen::Vector3d;
constexpr double kInf = world::kInf;

// Distance between two axis-aligned boxes (0 when they overlap); a lower
// bound of the distance between anything inside them.
double box_distance(const Vector3d& lo1, const Vector3d& hi1, const Vector3d& lo2,
                    const Vector3d& hi2) {
  double d2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double gap = std::max({0.0, lo2(i) - hi1(i), lo1(i) - hi2(i)});
    d2 += gap * gap;
  }
  return std::sqrt(d2);
}

struct Closest {
  double distance_m = kInf;
  double t = 0.0;  // a + t (b - a)
};

// The point of segment a..b nearest to the obstacle, in two steps: the best
// of the ends and the midpoint (the candidates are ranked by it), then
// refine() halves the spacing around it. The signed distance of a convex set
// is convex along a line, so the discrete minimiser on a grid of spacing h
// is within h of the true one.
Closest coarse_closest(const world::Obstacle& obstacle, const Vector3d& a, const Vector3d& b) {
  Closest best{world::signed_distance(obstacle, a), 0.0};
  if (a == b) return best;
  for (const double t : {0.5, 1.0}) {
    const double d = world::signed_distance(obstacle, a + t * (b - a));
    if (d < best.distance_m) best = {d, t};
  }
  return best;
}
Closest refine(const world::Obstacle& obstacle, const Vector3d& a, const Vector3d& b, Closest best,
               int steps) {
  if (a == b) return best;
  double h = 0.5;
  for (int s = 0; s < steps; ++s) {
    h *= 0.5;
    const double centre = best.t;
    for (const double t : {centre - h, centre + h}) {
      if (t < 0.0 || t > 1.0) continue;
      const double d = world::signed_distance(obstacle, a + t * (b - a));
      if (d < best.distance_m) best = {d, t};
    }
  }
  return best;
}

struct Candidate {
  Closest closest;
  int index;
};
}  // namespace

void ObstacleRows::setup(const world::ObstacleMap& map, const ObstacleRowsConfig& config,
                         int horizon) {
  if (!(std::isfinite(config.clearance_m) && config.clearance_m >= 0.0))
    throw InputError("obstacle_rows.clearance_m", "must be finite and >= 0");
  if (config.max_obstacles_per_segment < 0 ||
      config.max_obstacles_per_segment > kMaxObstaclesPerSegment)
    throw InputError("obstacle_rows.max_obstacles_per_segment",
                     "must be in 0.." + std::to_string(kMaxObstaclesPerSegment));
  if (!(config.near_m >= 0.0) || std::isnan(config.near_m))
    throw InputError("obstacle_rows.near_m", "must be >= 0");
  if (config.closest_point_steps < 0 || config.closest_point_steps > 30)
    throw InputError("obstacle_rows.closest_point_steps", "must be in 0..30");
  if (horizon < 1) throw InputError("obstacle_rows.horizon", "must be >= 1");

  config_ = config;
  horizon_ = horizon;
  obstacles_ = map.obstacles;
  if (!map.geofence.polygon_m.empty()) {
    std::vector<world::Obstacle> walls = world::geofence_walls(map.geofence);
    obstacles_.insert(obstacles_.end(), walls.begin(), walls.end());
  }

  bounds_.clear();
  bounds_.reserve(obstacles_.size());
  for (const world::Obstacle& o : obstacles_) {
    Bounds box{Vector3d::Constant(-kInf), Vector3d::Constant(kInf)};
    switch (o.shape) {
      case world::ObstacleShape::kCylinder:
        box.lo = {o.center_m.x() - o.radius_m, o.center_m.y() - o.radius_m, o.z_min_m};
        box.hi = {o.center_m.x() + o.radius_m, o.center_m.y() + o.radius_m, o.z_max_m};
        break;
      case world::ObstacleShape::kSphere:
        box.lo = o.center_m.array() - o.radius_m;
        box.hi = o.center_m.array() + o.radius_m;
        break;
      case world::ObstacleShape::kBox:
      case world::ObstacleShape::kPrism:
      case world::ObstacleShape::kWall:
        if (!o.vertices_m.empty()) {
          box.lo.head<2>() = box.hi.head<2>() = o.vertices_m.front();
          for (const Eigen::Vector2d& v : o.vertices_m) {
            box.lo.head<2>() = box.lo.head<2>().cwiseMin(v);
            box.hi.head<2>() = box.hi.head<2>().cwiseMax(v);
          }
        }
        if (o.shape != world::ObstacleShape::kWall) {
          box.lo.z() = o.z_min_m;
          box.hi.z() = o.z_max_m;
        }
        break;
    }
    bounds_.push_back(box);
  }
}

int ObstacleRows::max_rows() const noexcept {
  return obstacles_.empty() ? 0 : 2 * config_.max_obstacles_per_segment;
}

void ObstacleRows::size(MpcFormulation& f, int horizon) const {
  if (horizon < 1) throw InputError("obstacle_rows.horizon", "must be >= 1");
  const int max = max_rows();
  f.max_position_rows = max;
  f.position_row_count.assign(static_cast<std::size_t>(horizon) + 1, 0);
  f.position_rows.assign(static_cast<std::size_t>(horizon + 1) * max,
                         MpcFormulation::PositionRow{});
}

int ObstacleRows::build(const std::vector<Vector3d>& p_lin_m, int n, MpcFormulation& f,
                        std::vector<int>* row_obstacle) const {
  const int max = max_rows();
  if (n < 1) throw InputError("obstacle_rows.n", "must be >= 1");
  if (static_cast<int>(p_lin_m.size()) < n + 1)
    throw InputError("obstacle_rows.p_lin_m", "fewer than n+1 points");
  std::fill(f.position_row_count.begin(), f.position_row_count.end(), 0);
  if (max == 0) return 0;
  if (f.max_position_rows != max || static_cast<int>(f.position_row_count.size()) < n + 1 ||
      f.position_rows.size() < static_cast<std::size_t>(n + 1) * max)
    throw InputError("obstacle_rows.formulation", "row storage not sized by size() for n stages");
  if (row_obstacle != nullptr && row_obstacle->size() < f.position_rows.size())
    throw InputError("obstacle_rows.row_obstacle", "smaller than position_rows");

  const int K = config_.max_obstacles_per_segment;
  const int n_obstacles = static_cast<int>(obstacles_.size());
  auto add_row = [&](int stage, const world::HalfSpace& hs, int index) {
    int& count = f.position_row_count[stage];
    const std::size_t slot = static_cast<std::size_t>(stage) * max + count;
    f.position_rows[slot].n_local = hs.n;
    f.position_rows[slot].b_m = hs.b;
    if (row_obstacle != nullptr) (*row_obstacle)[slot] = index;
    ++count;
  };

  Candidate best[kMaxObstaclesPerSegment];
  for (int k = 0; k < n; ++k) {
    const Vector3d& a = p_lin_m[k];
    const Vector3d& b = p_lin_m[k + 1];
    const Vector3d seg_lo = a.cwiseMin(b);
    const Vector3d seg_hi = a.cwiseMax(b);
    const double limit = config_.near_m + (b - a).norm();

    // The K nearest, sorted by distance then index (insertion keeps the
    // earlier index first on a tie).
    int m = 0;
    for (int i = 0; i < n_obstacles; ++i) {
      if (box_distance(seg_lo, seg_hi, bounds_[i].lo, bounds_[i].hi) >= limit) continue;
      const Closest c = coarse_closest(obstacles_[i], a, b);
      if (!(c.distance_m < limit)) continue;
      if (m == K && !(c.distance_m < best[m - 1].closest.distance_m)) continue;
      int j = (m < K) ? m++ : m - 1;
      while (j > 0 && c.distance_m < best[j - 1].closest.distance_m) {
        best[j] = best[j - 1];
        --j;
      }
      best[j] = {c, i};
    }

    for (int j = 0; j < m; ++j) {
      const world::Obstacle& obstacle = obstacles_[best[j].index];
      const Closest c = refine(obstacle, a, b, best[j].closest, config_.closest_point_steps);
      const Vector3d point = a + c.t * (b - a);
      const world::HalfSpace hs =
          world::separating_half_space(obstacle, point, config_.clearance_m);
      if (k >= 1) add_row(k, hs, best[j].index);
      add_row(k + 1, hs, best[j].index);
    }
  }

  int largest = 0;
  for (int k = 0; k <= n; ++k) largest = std::max(largest, f.position_row_count[k]);
  return largest;
}

void seed_from_route(const world::Route& route, int n, double Ts_s,
                     std::vector<Vector3d>& p_lin_m) {
  if (route.points_m.empty()) throw InputError("obstacle_rows.route", "has no points");
  if (n < 1) throw InputError("obstacle_rows.n", "must be >= 1");
  if (!(std::isfinite(Ts_s) && Ts_s > 0.0))
    throw InputError("obstacle_rows.Ts_s", "must be positive");
  const std::vector<Vector3d>& P = route.points_m;
  const int segments = static_cast<int>(P.size()) - 1;
  double length = 0.0;
  for (int j = 0; j < segments; ++j) length += (P[j + 1] - P[j]).norm();

  p_lin_m.resize(static_cast<std::size_t>(n) + 1);
  int j = 0;           // current route segment
  double start = 0.0;  // arc length at P[j]
  for (int k = 0; k <= n; ++k) {
    const double tau = static_cast<double>(k) / n;
    const double s = length * tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
    while (j < segments - 1 && start + (P[j + 1] - P[j]).norm() < s) {
      start += (P[j + 1] - P[j]).norm();
      ++j;
    }
    if (segments == 0) {
      p_lin_m[k] = P[0];
      continue;
    }
    const double len = (P[j + 1] - P[j]).norm();
    const double u = len > 0.0 ? std::clamp((s - start) / len, 0.0, 1.0) : 0.0;
    p_lin_m[k] = P[j] + u * (P[j + 1] - P[j]);
  }
  p_lin_m[0] = P.front();
  p_lin_m[n] = P.back();
}

double deviation(const std::vector<Vector3d>& plan_m, const std::vector<Vector3d>& p_lin_m, int n) {
  if (n < 0 || static_cast<int>(plan_m.size()) < n + 1 || static_cast<int>(p_lin_m.size()) < n + 1)
    throw InputError("obstacle_rows.deviation", "fewer than n+1 points");
  double worst = 0.0;
  for (int k = 0; k <= n; ++k) worst = std::max(worst, (plan_m[k] - p_lin_m[k]).norm());
  return worst;
}

double plan_clearance(const world::ObstacleMap& map, const std::vector<Vector3d>& plan_m, int n,
                      double step_m) {
  if (n < 0 || static_cast<int>(plan_m.size()) < n + 1)
    throw InputError("obstacle_rows.plan_clearance", "fewer than n+1 points");
  if (!(step_m > 0.0)) throw InputError("obstacle_rows.step_m", "must be positive");
  if (n == 0) return world::clearance(map, plan_m[0], 0.0);
  double least = kInf;
  for (int k = 0; k < n; ++k)
    least = std::min(least, world::segment_clearance(map, plan_m[k], plan_m[k + 1], step_m));
  return least;
}

}  // namespace quadgnc::guidance
