#pragma once
// Target tracking by optical flow (paper §4.3.2, eq. 15).
//
// The previous target (x_{t−1}, y_{t−1}) moves to (x_t, y_t) = (x_{t−1} + v_x, y_{t−1} + v_y),
// with the flow (v_x, v_y) from pyramidal Lucas–Kanade (J.-Y. Bouguet, "Pyramidal Implementation
// of the Lucas Kanade Feature Tracker", Intel, 2000) between the previous and the current left
// image — the camera images, not the depth images, which have too little texture to track. The
// image pyramid of each frame is built once, when a point is first tracked into or out of it,
// and reused as the "previous" pyramid of the next frame: a frame with nothing to track (the
// first one, or one after a hover) costs a copy of the image, not a pyramid.
//
// Why the project's own tracker (src/core/tracker.cpp, plain C++ on 8-bit buffers) rather than
// cv::calcOpticalFlowPyrLK:
//   - no allocation per frame: every buffer is sized once (constructor or reserve()), so
//     process() allocates nothing with tracking on (tests/test_no_allocation.cpp), while
//     calcOpticalFlowPyrLK allocates its working buffers on every call;
//   - pyramid reuse between frames: a frame's pyramid is built once and serves as the previous
//     pyramid of the next frame, where calcOpticalFlowPyrLK on two images builds both pyramids
//     on every call;
//   - speed, at 640x480 for one new frame and one point tracked forward and back (what
//     process() spends on tracking): 93 µs against 312 µs for cv::buildOpticalFlowPyramid +
//     cv::calcOpticalFlowPyrLK (271 µs with OpenCV on one thread), 0.30×; a frame pushed with
//     nothing to track costs 7 µs (the copy), and tracking alone between two built pyramids is
//     OpenCV's speed within 10 %. Wall clock, from bench_tracker
//     (`build/release/benchmarks/bench_tracker --benchmark_filter=640x480`, or
//     benchmarks/run_all.sh; docs/performance.md, "The tracker", has the table);
//   - core then needs no OpenCV module beyond core and imgproc (no video, no calib3d).
// On the same settings its tracks lie within a few thousandths of a pixel of
// cv::calcOpticalFlowPyrLK's (a median of 0.0001 px), and it loses the same points
// (tests/test_tracker.cpp compares them).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "depthavoid/core/error.hpp"

namespace depthavoid {

struct TrackerConfig {
  /// ObstacleAvoider tracks the previous target (TargetTracker itself does not read this).
  bool enabled = true;
  int window_px = 21;        ///< px; side of the Lucas–Kanade window
  int pyramid_levels = 3;    ///< levels of the image pyramid above the full image
  int max_iterations = 30;   ///< per level
  double epsilon_px = 0.01;  ///< px; iteration stops when the update is smaller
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
/// them. One tracker per camera; not shareable between threads (track() uses scratch buffers
/// of the tracker). Copies are independent: the pyramids are held by value.
class TargetTracker {
 public:
  explicit TargetTracker(const TrackerConfig& config = {});

  /// Makes `gray` (8-bit, one channel) the current frame; the former current frame becomes
  /// the previous one. Level 0 of the pyramid is a copy of `gray` (the caller may reuse its
  /// buffer); each further level is the one below smoothed by the 5-tap binomial filter and
  /// halved, built while both its sides exceed the window — by the first track() that needs
  /// it, so a frame nobody tracks into or out of costs only the copy. Once sized for a
  /// resolution (here or by reserve()) the buffers are reused and nothing is allocated. Throws
  /// Error for another type or a size change without reset().
  void push_frame(const cv::Mat& gray);

  /// Sizes both pyramids for width × height, so that not even the first frames allocate.
  void reserve(int width, int height);

  /// Eq. 15: where the point at `previous_px` of the previous frame is in the current frame;
  /// std::nullopt when there is no previous frame, the flow fails (the window's 2×2 gradient
  /// matrix is near-singular: too little texture), the forward–backward check fails, or the
  /// point leaves the image. Builds the two frames' pyramids first where they are not yet
  /// built (the result is the same either way); allocates nothing.
  std::optional<Eigen::Vector2d> track(const Eigen::Vector2d& previous_px) const;

  bool has_previous() const { return has_previous_; }
  /// Forgets both frames (e.g. after a jump in the image stream). The buffers are kept.
  void reset() {
    has_previous_ = false;
    has_current_ = false;
  }

 private:
  /// One pyramid level: 8-bit pixels, rows contiguous (stride = width).
  struct Level {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> pixels;
    const std::uint8_t* row(int y) const {
      return pixels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
    }
    std::uint8_t* row(int y) { return pixels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width); }
  };
  using Pyramid = std::vector<Level>;

  /// track()'s working memory, sized once for the window: n = window_px, its rows padded to
  /// m = n rounded up to a multiple of 8.
  struct Scratch {
    std::vector<float> block;                    ///< (n+3)(m+8) pixels, the border reflected
    std::vector<int> columns;                    ///< m+8 reflected column indices
    std::vector<float> grid_x, grid_y;           ///< (n+1)(m+1) derivatives on the pixel grid
    std::vector<float> patch, patch_x, patch_y;  ///< n·m window of the first image, its gradient
    std::vector<float> sums;                     ///< 3m per-column partial sums of G and b
  };

  /// Gives `pyramid` `levels` levels of width × height halved (rounded up) per level.
  static void shape(Pyramid& pyramid, int width, int height, int levels);
  /// The levels of a width × height image: each one while both its sides exceed the window.
  int levels_for(int width, int height) const;
  /// Fills the levels above 0 of `pyramid` from its level 0, unless `built` says they are.
  void build_levels(Pyramid& pyramid, bool& built) const;
  /// Pyramidal LK from `from` to `to` of the point `p` (level-0 pixels); nullopt when lost.
  std::optional<Eigen::Vector2d> flow(const Pyramid& from, const Pyramid& to, const Eigen::Vector2d& p) const;

  TrackerConfig config_;
  // The levels above 0 are a cache of level 0 (build_levels), filled by the const track().
  mutable Pyramid previous_, current_;
  mutable bool previous_built_ = false, current_built_ = false;
  mutable std::vector<std::uint16_t> row_sums_;  ///< build_levels' vertical filter sums of one row
  mutable Scratch scratch_;
  bool has_previous_ = false;
  bool has_current_ = false;
};

}  // namespace depthavoid
