#pragma once
// Top view of simulated flights, like the paper's Fig. 13: x east to the right, y north up,
// obstacles to scale (cylinders as filled circles, boxes as rectangles), flown paths solid or
// dotted (the straight reference without avoidance), start and goal marked, a metre scale bar,
// a legend, and every collision marked with a red X.
//
// Threads: free functions without mutable static or global state (the palette is a constant
// table); plot_top_view() only reads its arguments and returns a new image, so it may run on
// several threads at once.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "depthavoid/sim/flight.hpp"
#include "depthavoid/sim/scene.hpp"

namespace depthavoid::sim {

/// How one flight is drawn.
struct TrackStyle {
  std::string label;  ///< legend text (empty: not in the legend)
  cv::Scalar colour_bgr = cv::Scalar(200, 90, 20);
  bool dotted = false;  ///< dotted line (the reference), else solid
  int thickness_px = 2;
};

/// The world rectangle shown, in metres.
struct ViewBounds {
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;
};

struct TopViewOptions {
  std::optional<Eigen::Vector3d> start;  ///< marked with a circle when given (m)
  std::optional<Eigen::Vector3d> goal;   ///< marked with a flag/cross when given (m)
  std::string title;                     ///< drawn above the plot when not empty
  /// The world rectangle; unset: the paths, start and goal plus `margin_m`, at least
  /// `min_height_m` tall.
  std::optional<ViewBounds> bounds;
  double margin_m = 8.0;
  double min_height_m = 24.0;
  double pixels_per_metre = 0.0;  ///< 0: the largest scale fitting max_width_px × max_height_px
  int max_width_px = 1400;
  int max_height_px = 900;
  double vehicle_radius_m = 0.0;  ///< > 0: draws the vehicle's collision disc at each collision
};

/// A colour-blind-safe palette (Okabe–Ito, BGR), indexed modulo its size.
cv::Scalar track_colour(int index);

/// Draws the scene and the flights (one style per flight, in order; missing styles get the
/// palette, solid, no label). Returns an 8-bit BGR image. Throws Error when there are more
/// styles than flights, or when the bounds are empty or the picture would be too large.
cv::Mat plot_top_view(const Scene& scene, const std::vector<FlightResult>& flights,
                      const std::vector<TrackStyle>& styles, const TopViewOptions& options = {});

}  // namespace depthavoid::sim
