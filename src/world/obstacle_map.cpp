// The map as a whole: clearance of a body, the first conflict at a point,
// the sampled clearance along a segment.
#include "quadgnc/world/obstacle_map.hpp"

#include <algorithm>
#include <cmath>

namespace quadgnc::world {

double clearance(const ObstacleMap& map, const Eigen::Vector3d& p_m, double radius_m,
                 int* nearest) {
  double best = kInf;
  int best_i = -1;
  for (std::size_t i = 0; i < map.obstacles.size(); ++i) {
    const double d = signed_distance(map.obstacles[i], p_m);
    if (d < best) {
      best = d;
      best_i = static_cast<int>(i);
    }
  }
  if (map.geofence.enabled()) {
    const double d = geofence_distance(map.geofence, p_m);
    if (d < best) {
      best = d;
      best_i = -1;
    }
  }
  if (nearest != nullptr) *nearest = best_i;
  return best - radius_m;
}

std::string conflict_at(const ObstacleMap& map, const Eigen::Vector3d& p_m, double clearance_m) {
  for (std::size_t i = 0; i < map.obstacles.size(); ++i) {
    if (signed_distance(map.obstacles[i], p_m) < clearance_m) {
      const auto& label = map.obstacles[i].label;
      return label.empty() ? "obstacles[" + std::to_string(i) + "]" : label;
    }
  }
  if (map.geofence.enabled() && geofence_distance(map.geofence, p_m) < clearance_m) {
    return "geofence";
  }
  return "";
}

double segment_clearance(const ObstacleMap& map, const Eigen::Vector3d& a_m,
                         const Eigen::Vector3d& b_m, double step_m) {
  const double length = (b_m - a_m).norm();
  const int steps = step_m > 0.0 && std::isfinite(length / step_m)
                        ? std::max(1, static_cast<int>(std::ceil(length / step_m)))
                        : 1;
  double least = kInf;
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    least = std::min(least, clearance(map, a_m + t * (b_m - a_m), 0.0));
  }
  return least;
}

}  // namespace quadgnc::world
