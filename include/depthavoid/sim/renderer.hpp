#pragma once
// Ray-casting renderer of a Scene: the ideal depth image (exact, sky = infinitely far, beyond
// the maximum range invalid) and textured left/right images with a bright, textureless sky, so
// that the full chain — stereo matching, speck removal, sky detection — can be flown.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/sim/scene.hpp"

namespace depthavoid::sim {

/// Pose of the left camera (the library's CameraPose, camera.hpp).
using depthavoid::CameraPose;

/// A level camera at `position` looking along heading `yaw_rad` (0 = east, counter-clockwise).
CameraPose level_camera(const Eigen::Vector3d& position, double yaw_rad);

struct RenderConfig {
  /// m; farther surfaces are invalid in the ideal depth image, except those whose disparity
  /// code rounds to 0 (the encoding cannot tell them from infinitely far): the ground near the
  /// horizon is "infinitely far", as a real matcher sees it, rather than a band of invalid
  /// pixels on the horizon's row (which a tilted camera can put on a pixel row).
  double max_range_m = 10000.0;
  int supersampling = 1;  ///< samples per pixel side for the textured images (2: less aliasing)
};

/// Renders one scene through one StereoGeometry, rows in parallel (cv::parallel_for_, OpenCV's
/// process-wide thread pool, sized by cv::setNumThreads, which no part of the library calls).
/// Holds a copy of the scene. Not thread-safe: every render call (depth, metric_depth, image,
/// render_left) rewrites the renderer's per-column cull lists, so use one renderer from one
/// thread at a time; distinct renderers may render on distinct threads. value_noise() is a pure
/// function (a hash of its arguments, no random-number state).
class Renderer {
 public:
  Renderer(const Scene& scene, const StereoGeometry& geometry, const RenderConfig& config = {});

  /// Ideal depth image: d = round(16·(b·f/Z − doffs)), Z the exact depth along the optical axis;
  /// sky 0 (infinitely far); beyond max_range −16 unless
  /// the code rounds to 0.
  DepthImage depth(const CameraPose& pose);
  /// Exact metric depth Z (m) per pixel (CV_64FC1; +inf for sky), for tests.
  cv::Mat metric_depth(const CameraPose& pose);
  /// Textured 8-bit gray image of the left camera (right = false) or of the right camera, which
  /// sits b metres along the left camera's x axis.
  cv::Mat image(const CameraPose& left_pose, bool right = false);
  /// The ideal depth image and the left image in one pass (the rays are shared).
  void render_left(const CameraPose& pose, DepthImage& depth, cv::Mat& left);

  const Scene& scene() const { return scene_; }
  const StereoGeometry& geometry() const { return geometry_; }

 private:
  struct Hit {
    double t = 0;  // distance along the ray (ray direction with z_cam = 1)
    int kind = 0;  // 0 sky, 1 ground, 2 cylinder, 3 box
    int index = 0;
    Eigen::Vector3d point;  // world point
  };
  Hit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir_world, double min_u, double max_u,
           const std::vector<int>& candidates) const;
  double shade(const Hit& hit) const;
  void cull(const CameraPose& pose);
  void render(const CameraPose& pose, cv::Mat* metric, DepthImage* depth, cv::Mat* image, bool right);

  Scene scene_;
  StereoGeometry geometry_;
  RenderConfig config_;
  std::vector<std::vector<int>> column_cylinders_;  // per image column: cylinders that may be hit
};

/// Deterministic value noise in [0, 1], smooth at scale 1, for procedural textures.
double value_noise(double u, double v, std::uint32_t seed);

}  // namespace depthavoid::sim
