#pragma once
// The space the vehicle flies through: convex keep-out zones (obstacles) and
// one keep-in zone (the geofence), in the local frame (x north, y west, z up,
// metres). The world layer is pure geometry: it knows nothing of guidance,
// vehicles or scenarios. The guidance turns it into linear rows of its QP
// (separating half-spaces, guidance/obstacle_rows.hpp); the flight measures
// clearance on the flown trajectory with it.
//
// Shapes (scenario keys in docs/scenario-reference.md, [[obstacles]]):
//   cylinder  vertical; axis through center_m (x, y), radius_m, z_min_m..z_max_m
//   box       min_m..max_m, turned by yaw_deg about its vertical centre line;
//             stored as the prism of its rectangle
//   sphere    center_m (x, y, z), radius_m
//   prism     convex polygon vertices_m (x, y), z_min_m..z_max_m
//   wall      internal: one edge of the geofence polygon (two vertices, all
//             heights); a segment, so it has no inside
// Distances are Euclidean, surface to point: signed_distance > 0 outside,
// < 0 inside (minus the depth).
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace quadgnc::world {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

enum class ObstacleShape { kCylinder, kBox, kSphere, kPrism, kWall };
[[nodiscard]] const char* to_string(ObstacleShape shape) noexcept;

/// One convex keep-out zone. Build it with the make_*() functions below,
/// which check it and fill the polygon form of a box.
struct Obstacle {
  ObstacleShape shape = ObstacleShape::kCylinder;
  /// Where it came from, for messages and the report: "obstacles[2]",
  /// "obstacles.forest[7]", "geofence.polygon_m[3]".
  std::string label;
  /// Cylinder: (x, y) of the axis (z unused); sphere: the centre.
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;  ///< cylinder, sphere
  /// Vertical extent of cylinder, box, prism (a wall: -inf..inf).
  double z_min_m = 0.0;
  double z_max_m = kInf;
  /// Box, prism: convex polygon, counter-clockwise seen from above; wall: its
  /// two end points.
  std::vector<Eigen::Vector2d> vertices_m;
  /// Box as given (the report draws it from these): corners before the turn
  /// and the turn about the vertical through the centre.
  Eigen::Vector3d box_min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d box_max_m = Eigen::Vector3d::Zero();
  double yaw_deg = 0.0;
};

// Each throws quadgnc::InputError naming `label` + ".<key>" and the reason
// (radius not positive, z_max <= z_min, min >= max, fewer than 3 vertices,
// a polygon that is not convex or not simple; NaN anywhere). Clockwise
// prism vertices are accepted and reversed.
[[nodiscard]] Obstacle make_cylinder(const Eigen::Vector2d& center_m, double radius_m,
                                     double z_min_m, double z_max_m, std::string label);
[[nodiscard]] Obstacle make_box(const Eigen::Vector3d& min_m, const Eigen::Vector3d& max_m,
                                double yaw_deg, std::string label);
[[nodiscard]] Obstacle make_sphere(const Eigen::Vector3d& center_m, double radius_m,
                                   std::string label);
[[nodiscard]] Obstacle make_prism(std::vector<Eigen::Vector2d> vertices_m, double z_min_m,
                                  double z_max_m, std::string label);

/// The keep-in zone: inside a simple polygon (convex or not) and below
/// z_max_m. Either part may be absent.
struct Geofence {
  std::vector<Eigen::Vector2d> polygon_m;  ///< empty: no lateral fence
  double z_max_m = kInf;
  [[nodiscard]] bool enabled() const noexcept { return !polygon_m.empty() || z_max_m < kInf; }
};
/// Throws InputError ("geofence.polygon_m", "geofence.z_max_m") for fewer
/// than 3 vertices, a self-intersecting polygon, non-finite values.
void validate(const Geofence& fence);

/// [obstacles.forest]: vertical cylinders drawn uniformly in a rectangle, as
/// the planners' standard pillar maps.
struct ForestConfig {
  std::uint64_t seed = 1;
  int count = 0;
  Eigen::Vector2d region_min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d region_max_m = Eigen::Vector2d::Zero();
  double radius_min_m = 0.3;
  double radius_max_m = 0.6;
  double height_m = kInf;  ///< pillars stand on z = 0 up to this height
  /// Horizontal surface distance kept free around the start and the target.
  double keep_clear_m = 2.0;
};
/// The pillars, labelled "obstacles.forest[i]". Deterministic in the seed
/// (its own generator: the same forest on every machine). Pillars do not
/// overlap one another. Throws InputError ("obstacles.forest.<key>") for bad
/// values or when `count` pillars cannot be placed.
[[nodiscard]] std::vector<Obstacle> generate_forest(const ForestConfig& forest,
                                                    const Eigen::Vector3d& start_m,
                                                    const Eigen::Vector3d& target_m);

struct ObstacleMap {
  std::vector<Obstacle> obstacles;
  Geofence geofence;
  [[nodiscard]] bool empty() const noexcept { return obstacles.empty() && !geofence.enabled(); }
};

/// Signed distance from p to the obstacle's surface (> 0 outside).
[[nodiscard]] double signed_distance(const Obstacle& obstacle, const Eigen::Vector3d& p_m);
/// The obstacle's point nearest to p (p outside), or the surface point
/// nearest to p (p inside).
[[nodiscard]] Eigen::Vector3d closest_point(const Obstacle& obstacle, const Eigen::Vector3d& p_m);
/// Distance from p to the geofence boundary, signed: > 0 inside (clear),
/// < 0 outside laterally or above z_max (minus the violation). +inf when
/// there is no fence.
[[nodiscard]] double geofence_distance(const Geofence& fence, const Eigen::Vector3d& p_m);
/// The geofence polygon's edges as wall obstacles ("geofence.polygon_m[i]").
[[nodiscard]] std::vector<Obstacle> geofence_walls(const Geofence& fence);

/// Clearance of a body of radius `radius_m` centred at p: the least surface
/// to surface distance to every obstacle and to the geofence boundary
/// (negative: contact). `nearest` (optional) receives the index of the
/// obstacle that sets it, or -1 for the geofence.
[[nodiscard]] double clearance(const ObstacleMap& map, const Eigen::Vector3d& p_m, double radius_m,
                               int* nearest = nullptr);

/// The half-space n' p >= b (n a unit vector).
struct HalfSpace {
  Eigen::Vector3d n = Eigen::Vector3d::UnitX();
  double b = 0.0;
  [[nodiscard]] double margin(const Eigen::Vector3d& p_m) const { return n.dot(p_m) - b; }
};
/// The separating half-space of a convex obstacle at a linearisation point:
/// the plane through the obstacle's point q nearest to p_lin with normal
/// n = (p_lin - q) / |p_lin - q|, moved out by clearance_m. Every point of
/// it is at least clearance_m from the obstacle (the obstacle lies in
/// n' p <= n' q, by convexity), and p_lin itself is in it when its
/// distance exceeds clearance_m. For p_lin inside, n points out through the
/// nearest surface point (the shallowest way out).
[[nodiscard]] HalfSpace separating_half_space(const Obstacle& obstacle,
                                              const Eigen::Vector3d& p_lin_m, double clearance_m);

/// The first obstacle (label) or "geofence" whose clearance from p is below
/// `clearance_m`; empty when none. For input checks of start and target.
[[nodiscard]] std::string conflict_at(const ObstacleMap& map, const Eigen::Vector3d& p_m,
                                      double clearance_m);

/// The global step of the obstacle guidance: a collision-free route that
/// picks the side of every obstacle, so that the linearisation never flips.
struct RouteConfig {
  double clearance_m = 0.6;   ///< vehicle radius plus margin: every route point this far clear
  double resolution_m = 0.2;  ///< grid cell
  double z_min_m = 0.0;    ///< lowest centre height allowed (the ground plus what the caller wants)
  double z_max_m = kInf;   ///< highest (the geofence's z_max taken as well)
  double padding_m = 3.0;  ///< the search box: start, target and obstacles plus this
  int max_cells = 1'000'000;  ///< larger grids are coarsened to fit (bounds the search time)
};
struct Route {
  bool found = false;
  std::vector<Eigen::Vector3d> points_m;  ///< start .. target, shortcut (any-angle)
  double length_m = 0.0;
  std::string reason;  ///< why none was found (start or target blocked, no passage)
};
/// Grid search (A* on a 3D grid of the search box, 26-neighbour) and a
/// line-of-sight shortcut, both checked against clearance_m. Deterministic.
/// Allocates (called once per plan, not per sample).
[[nodiscard]] Route plan_route(const ObstacleMap& map, const Eigen::Vector3d& start_m,
                               const Eigen::Vector3d& target_m, const RouteConfig& config);
/// Least clearance (radius 0) along the segment a..b, sampled every `step_m`
/// and at both ends.
[[nodiscard]] double segment_clearance(const ObstacleMap& map, const Eigen::Vector3d& a_m,
                                       const Eigen::Vector3d& b_m, double step_m);

}  // namespace quadgnc::world
