#pragma once
// Pictures of what the avoider saw and decided: the paper's Fig. 1 as panels.
//
// Threads: free functions without mutable static or global state that only read their arguments
// (colorize_depth and render_chain return a new image). They may run on several threads at once
// on distinct arguments, or on the same arguments while nobody changes them.
// render_chain() reads the avoider's last frame (its cleaned depth, pyramid, dark cells and
// tested corridors), so it must not run while that avoider's process() runs on another thread.
// The OpenCV calls inside (cvtColor, resize, applyColorMap) may use OpenCV's own thread pool.

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// Depth range of a colour map: disparities map to colours, labelled in metres.
struct DepthColorScale {
  double near_m = 1.0;   ///< m; red end
  double far_m = 100.0;  ///< m; blue end
};

/// A scale spanning the valid depths of `depth` (2nd to 98th percentile of disparity).
DepthColorScale color_scale_for(const DepthImage& depth, const StereoGeometry& geometry);

/// BGR picture of a depth image: near red … far blue (turbo colour map on disparity), invalid
/// white and infinitely far black, as the paper's Fig. 5 and 7.
cv::Mat colorize_depth(const DepthImage& depth, const StereoGeometry& geometry, const DepthColorScale& scale);

/// The chain of paper Fig. 1 for one processed frame, as a BGR picture of six panels —
/// (a) left image, (b) raw depth, (c) filtered depth with sky, (d) dark regions (quadtree cells),
/// (e) corridors of the dark regions and of the steps that ran, free green / blocked red,
/// (f) the chosen target with its corridor at τ, or HOVER — a colour bar in metres and the
/// decision text. `raw` is the depth image given to process(); the avoider must have processed
/// the frame that `decision` came from.
cv::Mat render_chain(const cv::Mat& left, const DepthImage& raw, const ObstacleAvoider& avoider,
                     const Decision& decision);

}  // namespace depthavoid
