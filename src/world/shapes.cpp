// The shapes: construction checks, nearest points, signed distances and the
// separating half-spaces of the convex obstacles; the geofence's distance.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

#include "geometry.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/world/obstacle_map.hpp"

namespace quadgnc::world {
namespace {

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double signed_area(const std::vector<Eigen::Vector2d>& v) {
  double area = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) area += cross(v[i], v[(i + 1) % v.size()]);
  return 0.5 * area;
}

void require_z_range(double z_min_m, double z_max_m, const std::string& label) {
  if (std::isnan(z_min_m) || z_min_m == kInf) {
    throw InputError(label + ".z_min_m", "must be a number below +inf, got " + num(z_min_m));
  }
  if (std::isnan(z_max_m) || z_max_m == -kInf) {
    throw InputError(label + ".z_max_m", "must be a number above -inf, got " + num(z_max_m));
  }
  if (!(z_max_m > z_min_m)) {
    throw InputError(label + ".z_max_m",
                     "must be above z_min_m (" + num(z_min_m) + "), got " + num(z_max_m));
  }
}

void require_radius(double radius_m, const std::string& label) {
  if (!(radius_m > 0.0) || !std::isfinite(radius_m)) {
    throw InputError(label + ".radius_m", "must be positive and finite, got " + num(radius_m));
  }
}

/// Segments p1..p2 and q1..q2 share a point.
bool segments_intersect(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2,
                        const Eigen::Vector2d& q1, const Eigen::Vector2d& q2) {
  const double d1 = cross(q2 - q1, p1 - q1);
  const double d2 = cross(q2 - q1, p2 - q1);
  const double d3 = cross(p2 - p1, q1 - p1);
  const double d4 = cross(p2 - p1, q2 - p1);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) {
    return true;
  }
  auto on_segment = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                       const Eigen::Vector2d& p) {
    return p.x() >= std::min(a.x(), b.x()) && p.x() <= std::max(a.x(), b.x()) &&
           p.y() >= std::min(a.y(), b.y()) && p.y() <= std::max(a.y(), b.y());
  };
  return (d1 == 0 && on_segment(q1, q2, p1)) || (d2 == 0 && on_segment(q1, q2, p2)) ||
         (d3 == 0 && on_segment(p1, p2, q1)) || (d4 == 0 && on_segment(p1, p2, q2));
}

/// Empty when the polygon is simple (no repeated vertex, no edge touching a
/// non-adjacent edge, no edge folding back on its neighbour, non-zero
/// area); else why not.
std::string simple_polygon_problem(const std::vector<Eigen::Vector2d>& v) {
  const std::size_t n = v.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!v[i].allFinite()) return "vertex " + std::to_string(i) + " is not finite";
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = v[i];
    const Eigen::Vector2d& b = v[(i + 1) % n];
    if ((b - a).norm() == 0.0) {
      return "vertices " + std::to_string(i) + " and " + std::to_string((i + 1) % n) + " coincide";
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    // Adjacent edges meet only at their shared vertex: no fold back.
    const Eigen::Vector2d e1 = v[(i + 1) % n] - v[i];
    const Eigen::Vector2d e2 = v[(i + 2) % n] - v[(i + 1) % n];
    if (cross(e1, e2) == 0.0 && e1.dot(e2) < 0.0) {
      return "edges " + std::to_string(i) + " and " + std::to_string((i + 1) % n) +
             " fold back on each other";
    }
    for (std::size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through the closing edge
      if (segments_intersect(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n])) {
        return "edges " + std::to_string(i) + " and " + std::to_string(j) +
               " intersect (the polygon must be simple)";
      }
    }
  }
  if (std::abs(signed_area(v)) <= 1e-12) return "has zero area";
  return "";
}

/// Footprint nearest point for a convex CCW polygon: the boundary point,
/// its outward normal and the signed distance.
struct Nearest2 {
  Eigen::Vector2d point;
  Eigen::Vector2d normal;
  double distance;
};

Eigen::Vector2d outward_normal(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d e = b - a;
  return Eigen::Vector2d(e.y(), -e.x()) / e.norm();
}

Nearest2 nearest_convex_polygon(const std::vector<Eigen::Vector2d>& v, const Eigen::Vector2d& p) {
  const std::size_t n = v.size();
  double max_s = -kInf;
  std::size_t max_i = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = (p - v[i]).dot(outward_normal(v[i], v[(i + 1) % n]));
    if (s > max_s) {
      max_s = s;
      max_i = i;
    }
  }
  if (max_s <= 0.0) {  // inside or on the boundary: the nearest edge's foot
    const Eigen::Vector2d nrm = outward_normal(v[max_i], v[(max_i + 1) % n]);
    return {p - max_s * nrm, nrm, max_s};
  }
  double best = kInf;
  Eigen::Vector2d foot = v[0];
  std::size_t best_i = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector2d f;
    const double d = detail::segment_distance(v[i], v[(i + 1) % n], p, &f);
    if (d < best) {
      best = d;
      foot = f;
      best_i = i;
    }
  }
  const Eigen::Vector2d nrm = best > 0.0 ? Eigen::Vector2d((p - foot) / best)
                                         : outward_normal(v[best_i], v[(best_i + 1) % n]);
  return {foot, nrm, best};
}

/// The footprint (any 2D shape) extruded over [z_min, z_max].
detail::Nearest extrude_nearest(const Nearest2& f, double z_min, double z_max,
                                const Eigen::Vector3d& p) {
  const double below = z_min - p.z();
  const double above = p.z() - z_max;
  const double dz = std::max(below, above);
  const double z_clamped = std::clamp(p.z(), z_min, z_max);
  detail::Nearest r;
  if (f.distance > 0.0 && dz > 0.0) {
    r.point = Eigen::Vector3d(f.point.x(), f.point.y(), z_clamped);
    const Eigen::Vector3d d = p - r.point;
    r.distance = d.norm();
    r.normal = d / r.distance;
  } else if (f.distance > 0.0 || (dz <= 0.0 && f.distance >= dz)) {
    // Beside it, or inside and nearer to the side than to a cap.
    r.point = Eigen::Vector3d(f.point.x(), f.point.y(), p.z());
    r.normal = Eigen::Vector3d(f.normal.x(), f.normal.y(), 0.0);
    r.distance = f.distance;
  } else {
    // Above or below the footprint, or inside and nearer to a cap.
    const bool top = above >= below;
    r.point = Eigen::Vector3d(p.x(), p.y(), top ? z_max : z_min);
    r.normal = Eigen::Vector3d(0.0, 0.0, top ? 1.0 : -1.0);
    r.distance = dz;
  }
  return r;
}

}  // namespace

namespace detail {

double segment_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        const Eigen::Vector2d& p, Eigen::Vector2d* foot) {
  const Eigen::Vector2d e = b - a;
  const double len2 = e.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(e) / len2, 0.0, 1.0) : 0.0;
  const Eigen::Vector2d f = a + t * e;
  if (foot != nullptr) *foot = f;
  return (p - f).norm();
}

bool inside_polygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  bool inside = false;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

double polygon_signed_distance(const std::vector<Eigen::Vector2d>& polygon,
                               const Eigen::Vector2d& p) {
  double d = kInf;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    d = std::min(d, segment_distance(polygon[i], polygon[(i + 1) % n], p));
  }
  return inside_polygon(polygon, p) ? -d : d;
}

double extrude(double d2, double dz) {
  const double outside = std::hypot(std::max(d2, 0.0), std::max(dz, 0.0));
  return std::min(std::max(d2, dz), 0.0) + outside;
}

Nearest nearest(const Obstacle& o, const Eigen::Vector3d& p) {
  const Eigen::Vector2d xy = p.head<2>();
  switch (o.shape) {
    case ObstacleShape::kSphere: {
      const Eigen::Vector3d v = p - o.center_m;
      const double r = v.norm();
      const Eigen::Vector3d u = r > 0.0 ? Eigen::Vector3d(v / r) : Eigen::Vector3d::UnitX();
      return {o.center_m + o.radius_m * u, u, r - o.radius_m};
    }
    case ObstacleShape::kCylinder: {
      const Eigen::Vector2d v = xy - o.center_m.head<2>();
      const double r = v.norm();
      const Eigen::Vector2d u = r > 0.0 ? Eigen::Vector2d(v / r) : Eigen::Vector2d::UnitX();
      const Nearest2 f{o.center_m.head<2>() + o.radius_m * u, u, r - o.radius_m};
      return extrude_nearest(f, o.z_min_m, o.z_max_m, p);
    }
    case ObstacleShape::kBox:
    case ObstacleShape::kPrism:
      return extrude_nearest(nearest_convex_polygon(o.vertices_m, xy), o.z_min_m, o.z_max_m, p);
    case ObstacleShape::kWall: {
      const Eigen::Vector2d& a = o.vertices_m[0];
      const Eigen::Vector2d& b = o.vertices_m[1];
      Eigen::Vector2d foot;
      const double d = segment_distance(a, b, xy, &foot);
      const Eigen::Vector2d n2 =
          d > 0.0 ? Eigen::Vector2d((xy - foot) / d) : Eigen::Vector2d(-outward_normal(a, b));
      return {Eigen::Vector3d(foot.x(), foot.y(), p.z()), Eigen::Vector3d(n2.x(), n2.y(), 0.0), d};
    }
  }
  return {};
}

double lateral_bound(const Obstacle& o, const Eigen::Vector2d& xy) {
  switch (o.shape) {
    case ObstacleShape::kSphere:
    case ObstacleShape::kCylinder:
      return (xy - o.center_m.head<2>()).norm() - o.radius_m;
    case ObstacleShape::kBox:
    case ObstacleShape::kPrism:
      return nearest_convex_polygon(o.vertices_m, xy).distance;
    case ObstacleShape::kWall:
      return segment_distance(o.vertices_m[0], o.vertices_m[1], xy);
  }
  return -kInf;
}

}  // namespace detail

const char* to_string(ObstacleShape shape) noexcept {
  switch (shape) {
    case ObstacleShape::kCylinder:
      return "cylinder";
    case ObstacleShape::kBox:
      return "box";
    case ObstacleShape::kSphere:
      return "sphere";
    case ObstacleShape::kPrism:
      return "prism";
    case ObstacleShape::kWall:
      return "wall";
  }
  return "unknown";
}

Obstacle make_cylinder(const Eigen::Vector2d& center_m, double radius_m, double z_min_m,
                       double z_max_m, std::string label) {
  if (!center_m.allFinite()) throw InputError(label + ".center_m", "must be finite");
  require_radius(radius_m, label);
  require_z_range(z_min_m, z_max_m, label);
  Obstacle o;
  o.shape = ObstacleShape::kCylinder;
  o.label = std::move(label);
  o.center_m = Eigen::Vector3d(center_m.x(), center_m.y(), 0.0);
  o.radius_m = radius_m;
  o.z_min_m = z_min_m;
  o.z_max_m = z_max_m;
  return o;
}

Obstacle make_box(const Eigen::Vector3d& min_m, const Eigen::Vector3d& max_m, double yaw_deg,
                  std::string label) {
  if (!min_m.allFinite()) throw InputError(label + ".min_m", "must be finite");
  if (!max_m.allFinite()) throw InputError(label + ".max_m", "must be finite");
  if (!std::isfinite(yaw_deg)) throw InputError(label + ".yaw_deg", "must be finite");
  for (int i = 0; i < 3; ++i) {
    if (!(max_m[i] > min_m[i])) {
      throw InputError(label + ".max_m", std::string("must exceed min_m on every axis (") +
                                             "xyz"[i] + ": " + num(min_m[i]) +
                                             " >= " + num(max_m[i]) + ")");
    }
  }
  Obstacle o;
  o.shape = ObstacleShape::kBox;
  o.label = std::move(label);
  o.box_min_m = min_m;
  o.box_max_m = max_m;
  o.yaw_deg = yaw_deg;
  o.center_m = 0.5 * (min_m + max_m);
  o.z_min_m = min_m.z();
  o.z_max_m = max_m.z();
  const double yaw = yaw_deg * std::numbers::pi / 180.0;
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  const Eigen::Vector2d mid = o.center_m.head<2>();
  const Eigen::Vector2d h = 0.5 * (max_m - min_m).head<2>();
  for (const auto& corner : {Eigen::Vector2d(-h.x(), -h.y()), Eigen::Vector2d(h.x(), -h.y()),
                             Eigen::Vector2d(h.x(), h.y()), Eigen::Vector2d(-h.x(), h.y())}) {
    o.vertices_m.emplace_back(mid.x() + c * corner.x() - s * corner.y(),
                              mid.y() + s * corner.x() + c * corner.y());
  }
  return o;
}

Obstacle make_sphere(const Eigen::Vector3d& center_m, double radius_m, std::string label) {
  if (!center_m.allFinite()) throw InputError(label + ".center_m", "must be finite");
  require_radius(radius_m, label);
  Obstacle o;
  o.shape = ObstacleShape::kSphere;
  o.label = std::move(label);
  o.center_m = center_m;
  o.radius_m = radius_m;
  o.z_min_m = center_m.z() - radius_m;
  o.z_max_m = center_m.z() + radius_m;
  return o;
}

Obstacle make_prism(std::vector<Eigen::Vector2d> vertices_m, double z_min_m, double z_max_m,
                    std::string label) {
  const std::string field = label + ".vertices_m";
  if (vertices_m.size() < 3) {
    throw InputError(field, "needs at least 3 vertices, got " + std::to_string(vertices_m.size()));
  }
  if (const std::string why = simple_polygon_problem(vertices_m); !why.empty()) {
    throw InputError(field, why);
  }
  require_z_range(z_min_m, z_max_m, label);
  if (signed_area(vertices_m) < 0.0) std::reverse(vertices_m.begin(), vertices_m.end());
  const std::size_t n = vertices_m.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d e1 = vertices_m[(i + 1) % n] - vertices_m[i];
    const Eigen::Vector2d e2 = vertices_m[(i + 2) % n] - vertices_m[(i + 1) % n];
    if (cross(e1, e2) < -1e-12 * e1.norm() * e2.norm()) {
      throw InputError(field, "must be a convex polygon (it turns the other way at the vertex " +
                                  std::to_string((i + 1) % n) + ")");
    }
  }
  Obstacle o;
  o.shape = ObstacleShape::kPrism;
  o.label = std::move(label);
  o.vertices_m = std::move(vertices_m);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& v : o.vertices_m) mean += v;
  mean /= static_cast<double>(n);
  o.center_m = Eigen::Vector3d(mean.x(), mean.y(), 0.0);
  o.z_min_m = z_min_m;
  o.z_max_m = z_max_m;
  return o;
}

void validate(const Geofence& fence) {
  if (!fence.polygon_m.empty()) {
    if (fence.polygon_m.size() < 3) {
      throw InputError("geofence.polygon_m",
                       "needs at least 3 vertices, got " + std::to_string(fence.polygon_m.size()));
    }
    if (const std::string why = simple_polygon_problem(fence.polygon_m); !why.empty()) {
      throw InputError("geofence.polygon_m", why);
    }
  }
  if (std::isnan(fence.z_max_m) || fence.z_max_m == -kInf) {
    throw InputError("geofence.z_max_m",
                     "must be a number (inf: no ceiling), got " + num(fence.z_max_m));
  }
  if (!(fence.z_max_m > 0.0)) {
    throw InputError("geofence.z_max_m",
                     "must be above the ground (> 0), got " + num(fence.z_max_m));
  }
}

double signed_distance(const Obstacle& obstacle, const Eigen::Vector3d& p_m) {
  const Eigen::Vector2d xy = p_m.head<2>();
  switch (obstacle.shape) {
    case ObstacleShape::kSphere:
      return (p_m - obstacle.center_m).norm() - obstacle.radius_m;
    case ObstacleShape::kWall:
      return detail::segment_distance(obstacle.vertices_m[0], obstacle.vertices_m[1], xy);
    default: {
      const double dz = std::max(obstacle.z_min_m - p_m.z(), p_m.z() - obstacle.z_max_m);
      return detail::extrude(detail::lateral_bound(obstacle, xy), dz);
    }
  }
}

Eigen::Vector3d closest_point(const Obstacle& obstacle, const Eigen::Vector3d& p_m) {
  return detail::nearest(obstacle, p_m).point;
}

double geofence_distance(const Geofence& fence, const Eigen::Vector3d& p_m) {
  const double d2 = fence.polygon_m.empty()
                        ? -kInf
                        : detail::polygon_signed_distance(fence.polygon_m, p_m.head<2>());
  const double dz = p_m.z() - fence.z_max_m;
  return -detail::extrude(d2, dz);
}

std::vector<Obstacle> geofence_walls(const Geofence& fence) {
  std::vector<Obstacle> walls;
  const std::size_t n = fence.polygon_m.size();
  for (std::size_t i = 0; i < n; ++i) {
    Obstacle w;
    w.shape = ObstacleShape::kWall;
    w.label = "geofence.polygon_m[" + std::to_string(i) + "]";
    w.vertices_m = {fence.polygon_m[i], fence.polygon_m[(i + 1) % n]};
    w.z_min_m = -kInf;
    w.z_max_m = kInf;
    const Eigen::Vector2d mid = 0.5 * (w.vertices_m[0] + w.vertices_m[1]);
    w.center_m = Eigen::Vector3d(mid.x(), mid.y(), 0.0);
    walls.push_back(std::move(w));
  }
  return walls;
}

HalfSpace separating_half_space(const Obstacle& obstacle, const Eigen::Vector3d& p_lin_m,
                                double clearance_m) {
  const detail::Nearest nst = detail::nearest(obstacle, p_lin_m);
  HalfSpace h;
  h.n = nst.normal;
  h.b = nst.normal.dot(nst.point) + clearance_m;
  return h;
}

}  // namespace quadgnc::world
