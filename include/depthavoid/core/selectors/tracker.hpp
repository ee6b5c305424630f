#pragma once
// Target tracking by optical flow (paper §4.3.2, eq. 15).
//
// The previous target (x_{t−1}, y_{t−1}) moves to (x_t, y_t) = (x_{t−1} + v_x, y_{t−1} + v_y),
// with the flow (v_x, v_y) from pyramidal Lucas–Kanade (cv::calcOpticalFlowPyrLK) between the
// previous and the current left image — the camera images, not the depth images, which have too
// little texture to track. The image pyramid of each frame is built once and reused as the
// "previous" pyramid of the next frame.

#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "depthavoid/core/error.hpp"

namespace depthavoid {

struct TrackerConfig {
  int window_px = 21;          ///< px; side of the Lucas–Kanade window
  int pyramid_levels = 3;      ///< levels of the image pyramid above the full image
  int max_iterations = 30;     ///< per level
  double epsilon_px = 0.01;    ///< px; iteration stops when the update is smaller
  /// px; track back from the new point and call the track lost when it does not return within
  /// this distance (≤ 0 switches the check off).
  double max_forward_backward_error_px = 1.0;

  void validate() const {
    detail::require_in_range("TrackerConfig.window_px", window_px, 3, 255, " px");
    detail::require_in_range("TrackerConfig.pyramid_levels", pyramid_levels, 0, 8);
    detail::require_in_range("TrackerConfig.max_iterations", max_iterations, 1, 1000);
    detail::require_in_range("TrackerConfig.epsilon_px", epsilon_px, 1e-6, 10.0, " px");
    if (!(max_forward_backward_error_px <= 1e6)) {
      detail::fail("TrackerConfig.max_forward_backward_error_px = ", max_forward_backward_error_px,
                   " must be <= 1e6 px");
    }
  }
};

/// Keeps the image pyramids of the previous and the current frame and tracks points between
/// them. One tracker per camera; not shareable between threads.
class TargetTracker {
 public:
  explicit TargetTracker(const TrackerConfig& config = {}) : config_(config) { config_.validate(); }

  /// Makes `gray` (8-bit, one channel) the current frame; the former current frame becomes
  /// the previous one. Throws Error for another type or a size change without reset().
  void push_frame(const cv::Mat& gray);

  /// Eq. 15: where the point at `previous_px` of the previous frame is in the current frame;
  /// std::nullopt when there is no previous frame, the flow fails, the forward–backward check
  /// fails, or the point leaves the image.
  std::optional<Eigen::Vector2d> track(const Eigen::Vector2d& previous_px) const;

  bool has_previous() const { return has_previous_; }
  /// Forgets both frames (e.g. after a jump in the image stream).
  void reset() {
    has_previous_ = false;
    has_current_ = false;
  }

 private:
  TrackerConfig config_;
  std::vector<cv::Mat> previous_, current_;
  bool has_previous_ = false;
  bool has_current_ = false;
};

}  // namespace depthavoid
