#pragma once
// Private to the world layer: the nearest-point kernels shared by the
// distance functions, the half-spaces and the route search.
#include <Eigen/Core>
#include <vector>

#include "quadgnc/world/obstacle_map.hpp"

namespace quadgnc::world::detail {

/// The obstacle's surface point nearest to p, the outward unit normal there
/// (for p outside: (p - point) / |p - point|) and the signed distance.
struct Nearest {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double distance = 0.0;
};
[[nodiscard]] Nearest nearest(const Obstacle& obstacle, const Eigen::Vector3d& p_m);

/// A lower bound on signed_distance(obstacle, p) that depends on p's x, y
/// only, 1-Lipschitz in them: the horizontal signed distance to the
/// obstacle's footprint.
[[nodiscard]] double lateral_bound(const Obstacle& obstacle, const Eigen::Vector2d& xy_m);

/// Euclidean distance from p to the segment a..b; `foot` gets the nearest point.
[[nodiscard]] double segment_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                      const Eigen::Vector2d& p, Eigen::Vector2d* foot = nullptr);

/// Crossing-number test (simple polygon, either orientation).
[[nodiscard]] bool inside_polygon(const std::vector<Eigen::Vector2d>& polygon,
                                  const Eigen::Vector2d& p);

/// Signed horizontal distance to a simple polygon's boundary (< 0 inside).
[[nodiscard]] double polygon_signed_distance(const std::vector<Eigen::Vector2d>& polygon,
                                             const Eigen::Vector2d& p);

/// The signed distance of a footprint extruded over z_min..z_max, given the
/// footprint's signed distance d2 and dz = max(z_min - z, z - z_max).
[[nodiscard]] double extrude(double d2, double dz);

}  // namespace quadgnc::world::detail
