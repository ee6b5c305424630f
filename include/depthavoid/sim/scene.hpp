#pragma once
// A simulated world for closed-loop flights (paper §5): ground plane, sky, vertical cylinders
// (trees, poles) and boxes (walls, buildings), each with a procedural texture.
//
// World frame: x east, y north, z up (m); the ground is the plane z = 0.
//
// Threads: a Scene is a plain value; its const members (clearance, validate) may run on
// several threads at once while nobody changes it. The scene builders keep no static or global
// state: random_forest() draws from its own generator seeded by ForestSpec::seed (no global
// RNG, neither std::rand nor cv::theRNG), so a seed gives the same forest on any thread.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace depthavoid::sim {

/// A vertical cylinder standing on the ground: a tree trunk or a pole.
struct Cylinder {
  Eigen::Vector2d centre_xy = Eigen::Vector2d::Zero();  ///< m
  double radius_m = 0.5;
  double height_m = 20.0;
  std::uint32_t texture_seed = 1;
};

/// An axis-aligned box: a wall or a building.
struct Box {
  Eigen::Vector3d min_corner = Eigen::Vector3d::Zero();  ///< m
  Eigen::Vector3d max_corner = Eigen::Vector3d::Ones();  ///< m
  std::uint32_t texture_seed = 2;
};

struct Scene {
  std::vector<Cylinder> cylinders;
  std::vector<Box> boxes;
  double sky_gray = 225.0;  ///< gray level of the (textureless) sky
  std::uint32_t ground_seed = 7;
  /// Optional start and goal of a flight in this scene (m, world), e.g. from a scene file.
  std::optional<Eigen::Vector3d> start, goal;

  /// Distance (m) from a point to the nearest obstacle surface (ground, cylinders, boxes);
  /// negative inside an obstacle.
  double clearance(const Eigen::Vector3d& p_world) const;
  /// Distance to the nearest cylinder or box, ignoring the ground.
  double obstacle_clearance(const Eigen::Vector3d& p_world) const;

  /// Throws Error for a negative radius or height, or an inverted box.
  void validate() const;
};

/// The paper's experiment (§5): one tree of 10 m diameter on the straight path from the start
/// to the goal, 25 m tall.
Scene paper_tree_scene();

/// A random forest in the rectangle [x0, x1] × [y0, y1]: `density` trees per 100 m², trunk
/// radii uniform in [r_min, r_max], kept `keep_clear_m` from the start point (0, 0). Seeded.
struct ForestSpec {
  double x0 = 20, x1 = 120, y0 = -30, y1 = 30;  ///< m
  double density_per_100m2 = 0.5;
  double radius_min_m = 0.3, radius_max_m = 1.0;
  double height_m = 20.0;
  double keep_clear_m = 8.0;
  std::uint64_t seed = 1;
};
Scene random_forest(const ForestSpec& spec);

/// The Monte-Carlo's forest (docs/simulation.md): trees from x = 15 m to 5 m before a goal at
/// (goal_distance_m, 0), 30 m either side, none within 5 m of the goal. Throws Error for a goal
/// nearer than 25 m.
Scene goal_forest(std::uint64_t seed, double goal_distance_m);

/// A field of thin poles (radius 0.1–0.2 m) across the path.
Scene pole_field(std::uint64_t seed);
/// A wall across the path with a gap of `gap_m` (m) wide, offset sideways.
Scene wall_with_gap(double gap_m = 8.0, double gap_offset_m = 6.0);
/// A dead end: walls left, right and ahead, too tall to fly over within the field of view.
Scene dead_end();

/// A scene from a small YAML file (OpenCV FileStorage):
///   cylinders: [ {x: 60, y: 0, radius: 5, height: 20}, ... ]
///   boxes: [ {min: [x, y, z], max: [x, y, z]}, ... ]
///   sky_gray: 225
///   start: [0, 0, 5]      # optional
///   goal: [120, 0, 5]     # optional
/// A leading "%YAML:1.0" line is optional.
/// Throws Error for a missing or malformed file.
Scene load_scene(const std::string& path);

}  // namespace depthavoid::sim
