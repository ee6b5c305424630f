// Goal steering (selectors/goal.hpp): decision step 0's geometry.

#include "depthavoid/core/selectors/goal.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace depthavoid {

std::optional<Eigen::Vector2d> pixel_of_direction(const StereoGeometry& g, const Eigen::Vector3d& dir_cam) {
  if (!(dir_cam.z() > 0)) return std::nullopt;
  const Eigen::Vector2d px = g.pixel_from_point(dir_cam);
  if (!g.contains(px.x(), px.y())) return std::nullopt;
  return px;
}

bool footprint_observable(const StereoGeometry& g, const GoalSearchConfig& config, double x_px, double y_px,
                          double radius_m) {
  const double R = radius_m / config.near_distance_m;
  const CorridorQuadric quad = corridor_quadric(g, x_px, y_px, CorridorModel::kSafe);
  const double hx = R * std::sqrt(quad.width2), hy = R * std::sqrt(quad.height2);
  return std::ceil(x_px - hx) >= config.unseen_left_columns &&
         std::floor(x_px + hx) <= g.width - 1 - config.unseen_right_columns && std::ceil(y_px - hy) >= 0 &&
         std::floor(y_px + hy) <= g.height - 1;
}

Eigen::Vector2d goal_far_point(const StereoGeometry& g, const Eigen::Vector3d& dir_cam) {
  const Eigen::Vector2d centre(g.cx_px, g.cy_px);
  if (!(dir_cam.z() > 1e-6 * dir_cam.norm())) {
    return centre + Eigen::Vector2d(dir_cam.x() >= 0 ? 4.0 * g.focal_px : -4.0 * g.focal_px, 0.0);
  }
  Eigen::Vector2d far = g.pixel_from_point(dir_cam);
  const double reach = (far - centre).norm(), limit = 4.0 * g.focal_px;
  if (reach > limit) far = centre + (far - centre) * (limit / reach);
  return far;
}

double goal_max_range_m(const Eigen::Vector3d& heading_cam, const Eigen::Vector3d& ray_cam,
                        const Eigen::Vector3d& goal_dir_cam, double goal_distance_m, double min_range_m) {
  const Eigen::Vector3d heading = heading_cam.normalized();
  const Eigen::Vector3d ray = ray_cam.normalized();
  const Eigen::Vector3d goal = goal_dir_cam.normalized();
  const double sin_a = heading.cross(ray).norm();
  const double sin_b = heading.dot(goal) <= 0 ? 1.0 : heading.cross(goal).norm();
  if (!(sin_a < sin_b)) return std::numeric_limits<double>::infinity();
  return std::max(min_range_m, goal_distance_m * sin_a / sin_b);
}

}  // namespace depthavoid
