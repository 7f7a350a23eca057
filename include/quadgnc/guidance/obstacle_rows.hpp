#pragma once
// Keep-out zones as linear position rows of the guidance QP
// (MpcFormulation::position_rows), by successive convexification with
// separating half-spaces.
//
// Given a linearisation trajectory p_lin[0..n] (the previous plan shifted by
// one sample, or seed_from_route() for the first solve), every segment
// p_lin[k] -> p_lin[k+1] (k = 0..n-1) takes up to K obstacles nearest to it
// (ranked by the least world::signed_distance of its ends and midpoint, ties
// by index), and finds the segment's point closest to each.
// Each one becomes the separating half-space of world::separating_half_space
// at that closest point, moved out by the clearance:
//   n' p >= b,   |n| = 1,   every point of it at least clearance_m from the obstacle,
// and the row is put on BOTH ends of the segment, p_k and p_{k+1} (stage 0
// gets none: x_0 is fixed). Stage k thus holds the rows of segments k-1 and
// k, at most 2 K (MpcFormulation::max_position_rows). The geofence polygon
// enters as its edges (world::geofence_walls), obstacles like the others;
// the ground and the geofence ceiling are box bounds (p_min_m, p_max_m), not
// rows.
//
// Between samples. Both ends of planned segment k lie in each half-space of
// segment k, and a half-space is convex, so the whole chord p_k -> p_{k+1} is
// at least clearance_m from every obstacle selected for that segment (for
// k = 0 through p_0 itself: it is p_lin[0], inside the planes when clear). The
// planner model (zero-order hold on a_k, mpc_formulation.hpp) flies
//   p(t) = p_k + v_k t + a_k t^2 / 2,   t in [0, Ts],
// while the chord at the same time is p_k + (p_{k+1} - p_k) t / Ts
// = p_k + v_k t + a_k Ts t / 2, so
//   p(t) - chord(t) = -a_k t (Ts - t) / 2,   |p(t) - chord| <= Ts^2 |a_k| / 8,
// the largest at mid-sample (chord_deviation_bound()). The clearance the
// caller gives must cover this (with Ts = 0.1 s and |a| <= 10 m/s^2: 12.5 mm)
// plus the tracking error of the vehicle about the plan.
//
// What it does not guarantee: an obstacle that is not among the K selected
// for a segment (farther than near_m + segment length, or crowded out by K
// nearer ones), or a plan far from its linearisation. Hence deviation()
// (another succession when the plan moved) and plan_clearance() (refuse a
// plan that still touches an obstacle). The planes never flip sides as long
// as the linearisation keeps one side of every obstacle: the route of
// world::plan_route picks it, seed_from_route() samples it.
//
// Usage:
//   ObstacleRows rows;
//   rows.setup(map, {.clearance_m = vehicle.collision_radius_m() + margin}, N);  // allocates
//   rows.size(f, N);                                                            // allocates
//   seed_from_route(world::plan_route(map, p0, target, route_cfg), N, Ts, p_lin);
//   rows.build(p_lin, N, f);                                // per succession, no allocation
#include <Eigen/Core>
#include <vector>

#include "quadgnc/guidance/mpc_formulation.hpp"
#include "quadgnc/world/obstacle_map.hpp"

namespace quadgnc::guidance {

struct ObstacleRowsConfig {
  /// Vehicle collision radius plus margin (m): every point meeting a row is
  /// this far from that row's obstacle. Must cover chord_deviation_bound().
  double clearance_m = 0.0;
  /// K: obstacles per segment, 0..kMaxObstaclesPerSegment.
  int max_obstacles_per_segment = 4;
  /// An obstacle is a candidate for a segment when its distance to the
  /// segment is below near_m + the segment's length.
  double near_m = 3.0;
  /// Steps refining the segment's point closest to a selected obstacle after
  /// the ends and the midpoint (the distance is convex along the segment):
  /// the point is found to 2^-(steps+1) of the segment length.
  int closest_point_steps = 6;
};

class ObstacleRows {
 public:
  static constexpr int kMaxObstaclesPerSegment = 16;

  /// Keeps the map's convex obstacles and the geofence walls as one list,
  /// with a bounding box of each for the candidate test. Throws InputError
  /// ("obstacle_rows.<field>") for a bad config or horizon < 1. Allocates.
  void setup(const world::ObstacleMap& map, const ObstacleRowsConfig& config, int horizon);

  /// Sizes f's row storage for `horizon` stages: max_position_rows =
  /// max_rows(), position_row_count N+1 zeros, position_rows (N+1) * max.
  /// Allocates. A map with nothing to avoid gives max 0 (f stays separable).
  void size(MpcFormulation& f, int horizon) const;

  /// Fills f.position_row_count[0..] and f.position_rows from the segments of
  /// p_lin_m[0..n] (n <= setup horizon, p_lin_m.size() >= n+1); stages past n
  /// get no rows. `row_obstacle` (optional, size >= f.position_rows.size())
  /// receives the index into obstacles() of every row written. Returns the
  /// largest row count of a stage. Allocates nothing; throws InputError when
  /// f was not sized for n stages by size().
  int build(const std::vector<Eigen::Vector3d>& p_lin_m, int n, MpcFormulation& f,
            std::vector<int>* row_obstacle = nullptr) const;

  /// 2 K, or 0 when there is nothing to avoid.
  [[nodiscard]] int max_rows() const noexcept;
  /// The convex obstacles of the map followed by the geofence walls.
  [[nodiscard]] const std::vector<world::Obstacle>& obstacles() const noexcept {
    return obstacles_;
  }
  [[nodiscard]] const ObstacleRowsConfig& config() const noexcept { return config_; }
  [[nodiscard]] int horizon() const noexcept { return horizon_; }

 private:
  struct Bounds {
    Eigen::Vector3d lo, hi;  // axis-aligned box around the obstacle (may be infinite)
  };
  std::vector<world::Obstacle> obstacles_;
  std::vector<Bounds> bounds_;
  ObstacleRowsConfig config_;
  int horizon_ = 0;
};

/// The first linearisation: n+1 points along the route by arc length,
/// s_k = L (10 tau^3 - 15 tau^4 + 6 tau^5) with tau = k / n (rest to rest,
/// minimum jerk over the n stages of Ts_s each; the points depend on tau
/// only). p_lin_m[0] and p_lin_m[n] are the route's ends. Throws InputError
/// for an empty route, n < 1 or Ts_s <= 0. Resizes p_lin_m (allocates when it
/// grows).
void seed_from_route(const world::Route& route, int n, double Ts_s,
                     std::vector<Eigen::Vector3d>& p_lin_m);

/// max_k |plan_m[k] - p_lin_m[k]|, k = 0..n.
[[nodiscard]] double deviation(const std::vector<Eigen::Vector3d>& plan_m,
                               const std::vector<Eigen::Vector3d>& p_lin_m, int n);

/// Least clearance (radius 0, geofence included) of plan_m[0..n] and its
/// chords, world::segment_clearance sampled every step_m. Negative: the plan
/// goes through an obstacle.
[[nodiscard]] double plan_clearance(const world::ObstacleMap& map,
                                    const std::vector<Eigen::Vector3d>& plan_m, int n,
                                    double step_m = 0.05);

/// Ts^2 a_max / 8: the largest distance of the zero-order-hold path from the
/// chord of its sample when |a_k| <= a_max (see the header comment).
[[nodiscard]] constexpr double chord_deviation_bound(double Ts_s, double a_max_mps2) noexcept {
  return Ts_s * Ts_s * a_max_mps2 / 8.0;
}

}  // namespace quadgnc::guidance
