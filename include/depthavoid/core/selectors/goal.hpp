#pragma once
// Steering toward the goal of a global planner (decision step 0, docs/algorithm.md).
//
// The goal's ray is tested when its corridor can be observed. Otherwise (safe model) the ray
// tested is the farthest point toward the goal's image point, on the segment from the image
// centre, whose corridor footprint at z_near lies inside the image and off the matcher's blind
// columns (a bisection along the segment); the goal is then "clamped". A vehicle flying such a
// clamped ray must not circle the goal: the target range on it is capped by the arc rule
// (goal_max_range_m). The paper model tests the goal's own ray when it projects into the image.
//
// Free functions of explicit inputs, so that the facade (ObstacleAvoider) and the tests share
// them; they allocate nothing.

#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Core>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// What the goal search needs of the corridor rule and the stereo matcher.
struct GoalSearchConfig {
  CorridorModel model = CorridorModel::kSafe;  ///< kPaper: the goal's own ray only, no clamping
  double near_distance_m = 5.0;                ///< z_near (m): the footprint is the corridor's cross-section there
  int unseen_left_columns = 0;                 ///< px: columns at the left border the matcher never matches
  int unseen_right_columns = 0;                ///< px: likewise at the right border
};

/// Bisection steps of goal_pixel: the segment's parameter to 2⁻²⁰ (a millionth of its length).
inline constexpr int kGoalBisectionSteps = 20;

/// The pixel (px) of a direction (camera frame, any length) in front of the camera whose
/// projection lies on the image (StereoGeometry::contains); nullopt otherwise.
std::optional<Eigen::Vector2d> pixel_of_direction(const StereoGeometry& g, const Eigen::Vector3d& dir_cam);

/// Whether the corridor of ray pixel (x, y) and radius `radius_m` (m) can be observed from z_near
/// on: the bounding box of its cross-section at z_near (half-widths (r/z_near)·√(f² + Δx²) px,
/// likewise in y) lies inside the image and right / left of the blind columns.
bool footprint_observable(const StereoGeometry& g, const GoalSearchConfig& config, double x_px, double y_px,
                          double radius_m);

/// Where the goal's direction (camera frame, any length) meets the image plane (px), moved in to
/// at most 4 f from the image centre (76° off the axis); a direction beside or behind the camera
/// (z ≤ 10⁻⁶ of its length) gives the point 4 f out on its side, on the centre row.
Eigen::Vector2d goal_far_point(const StereoGeometry& g, const Eigen::Vector3d& dir_cam);

/// The ray pixel goal_pixel chose.
struct GoalPixel {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< px
  /// Not the goal's own ray but the nearest observable one toward it (safe model).
  bool clamped = false;
};

/// The ray pixel to test for the goal direction `dir_cam` (camera frame, any length), or nullopt
/// when there is none: in the paper model the goal's own pixel when it is in view; in the safe
/// model the goal's own pixel when it is in view and its footprint observable
/// (footprint_observable with the radius `radius_at(x_px, y_px)`, m), else the point of the
/// segment from the image centre to goal_far_point found by bisection as the farthest whose
/// footprint is observable (clamped), nullopt when the centre's is not.
template <typename RadiusAt>
std::optional<GoalPixel> goal_pixel(const StereoGeometry& g, const GoalSearchConfig& config,
                                    const Eigen::Vector3d& dir_cam, RadiusAt&& radius_at) {
  if (config.model == CorridorModel::kPaper) {
    const std::optional<Eigen::Vector2d> px = pixel_of_direction(g, dir_cam);
    if (!px) return std::nullopt;
    return GoalPixel{*px, false};
  }
  const auto observable = [&](const Eigen::Vector2d& p) {
    return footprint_observable(g, config, p.x(), p.y(), radius_at(p.x(), p.y()));
  };
  const Eigen::Vector2d centre(g.cx_px, g.cy_px);
  const Eigen::Vector2d far = goal_far_point(g, dir_cam);
  if (dir_cam.z() > 1e-6 * dir_cam.norm() && g.contains(far.x(), far.y()) && observable(far)) {
    return GoalPixel{far, false};
  }
  // The farthest point toward it, from the image centre, whose corridor can be observed.
  if (!observable(centre)) return std::nullopt;
  double lo = 0.0, hi = 1.0;  // observable at lo, not (or not known to be) at hi
  for (int i = 0; i < kGoalBisectionSteps; ++i) {
    const double mid = 0.5 * (lo + hi);
    const Eigen::Vector2d p = centre + mid * (far - centre);
    (observable(p) ? lo : hi) = mid;
  }
  return GoalPixel{centre + lo * (far - centre), true};
}

/// The arc rule (m): the largest range along a clamped ray toward a goal out of view. With the
/// heading (the velocity, or the optical axis at rest), the ray and the goal's direction (camera
/// frame, any length), α the angle from the heading to the ray and β to the goal, the arc from
/// the vehicle onto a target at range L on the ray has radius L / (2 sin α), the arc through the
/// goal at distance D (m) D / (2 sin β), with sin β = 1 once the goal is abeam or behind:
/// L = max(min_range_m, D·sin α / sin β) keeps the first no wider than the second, so the vehicle
/// closes on the goal instead of circling it. +inf (no cap) when sin α ≥ sin β.
double goal_max_range_m(const Eigen::Vector3d& heading_cam, const Eigen::Vector3d& ray_cam,
                        const Eigen::Vector3d& goal_dir_cam, double goal_distance_m, double min_range_m);

}  // namespace depthavoid
