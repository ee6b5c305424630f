#pragma once
// explain_unmatched — why a pixel has no depth, and what that means (safe model, beyond the paper).
//
// A stereo matcher leaves a pixel invalid (d < 0) for different reasons, and they mean different
// things to a corridor test. One allowance for all of them (CorridorConfig::max_unseen_fraction)
// is both too strict (an occlusion shadow beside every near edge is unseen, although it shows the
// background) and not strict enough (an object nearer than the matcher's range is "unseen" on the
// depth slices it does not reach, and so never blocks). explain_unmatched() looks at each
// horizontal run of invalid pixels of a row, between its two valid (or sky, or border)
// neighbours, and decides one cause (docs/algorithm.md, "Why a pixel has no depth"):
//
//  * occlusion shadow: the left neighbour is farther than the right one (dL < dR, both measured)
//    and the run is no wider than the disparity step, (dR − dL)/16 px, plus occlusion_slack_px.
//    That is the strip of background which the right camera cannot see past the near edge to its
//    right (for the left image the shadow lies left of the edge). Filled with dL, the background.
//  * out of the matcher's range (too near): the matcher's largest disparity is known
//    (max_disparity_px; with_matcher() sets it), a neighbour is a measured surface (a run
//    between sky and sky, or sky and the border, is as likely beyond the far end of the range —
//    the textured ground at the horizon is — and stays unknown; so does a run that starts at the
//    left border or the blind band, which is what the matcher's blind band itself looks like when
//    no blind columns are configured), the run is textured (the mean of
//    |g(x+1) − g(x−1)|/2 over it is at least min_texture; without a left image every run counts as
//    textured) and at least as wide as the shadow an object nearer than the matcher's range casts
//    beside itself, max_disparity_px − dL/16 − occlusion_slack_px (dL = 0 when the left
//    neighbour is sky, the border or a blind column). Filled with max_disparity_px: an obstacle
//    at the nearest depth the matcher can measure, which blocks every corridor whose cylinder
//    the pixel's ray enters at or before that depth — where it is nearer than z_near too.
//  * textureless, or any other run: unknown, left invalid (it counts as unseen on the slices).
//
// Sky (d = 0) was decided before (detect_sky); the speck filter's removed pixels are its own
// concern (SpeckFilterConfig). The matcher's blind columns are not explained here: the avoider
// sets them invalid afterwards, whatever this made of them.

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"

namespace depthavoid {

/// The causes of invalid pixels (stages.unmatched; safe model only).
struct UnmatchedConfig {
  /// ObstacleAvoider explains invalid pixels in the safe model (explain_unmatched itself does not
  /// read this).
  bool enabled = true;
  /// px: the largest disparity the matcher measures (min_disparity + num_disparities − 1 for
  /// OpenCV's matchers; with_matcher() sets it). 0: unknown, and the too-near cause is not used.
  double max_disparity_px = 0.0;
  /// px: how much wider than its disparity step an occlusion shadow may be (the matcher's block
  /// and its left–right check widen it), and how much narrower than a too-near object's shadow a
  /// too-near run may be.
  double occlusion_slack_px = 2.0;
  /// Gray levels: a run whose mean |g(x+1) − g(x−1)|/2 is below this is textureless (unknown).
  double min_texture = 4.0;

  /// Throws Error naming the first field out of range.
  void validate(const char* what = "UnmatchedConfig") const {
    if (!(max_disparity_px >= 0.0 && max_disparity_px <= 2047.0)) {
      detail::fail(what, ".max_disparity_px = ", max_disparity_px, " px is out of range [0, 2047]");
    }
    if (!(occlusion_slack_px >= 0.0 && occlusion_slack_px <= 1024.0)) {
      detail::fail(what, ".occlusion_slack_px = ", occlusion_slack_px, " px is out of range [0, 1024]");
    }
    if (!(min_texture >= 0.0 && min_texture <= 255.0)) {
      detail::fail(what, ".min_texture = ", min_texture, " gray levels is out of range [0, 255]");
    }
  }
};

/// What explain_unmatched found, in pixels.
struct UnmatchedCounts {
  int occlusion = 0;  ///< occlusion shadows, filled with the background's disparity
  int too_near = 0;   ///< out of the matcher's range, filled with its largest disparity
  int unknown = 0;    ///< left invalid (textureless or unexplained)
};

namespace detail {

/// Mean of |g(x+1) − g(x−1)| / 2 over x0..x1 of one gray row of width w (clamped at the borders).
inline double run_texture(const std::uint8_t* g, int w, int x0, int x1) {
  long sum = 0;
  for (int x = x0; x <= x1; ++x) {
    const int a = g[x + 1 < w ? x + 1 : w - 1], b = g[x > 0 ? x - 1 : 0];
    sum += std::abs(a - b);
  }
  return 0.5 * static_cast<double>(sum) / static_cast<double>(x1 - x0 + 1);
}

}  // namespace detail

/// Explains the invalid runs of `depth` between columns `first` and `last` (inclusive; the
/// matcher's blind columns outside them are left alone and count as image border) and fills the
/// occlusion shadows and too-near runs (see the header comment). `gray` is the rectified left
/// image as 8-bit gray of the depth image's size, or empty (no texture known). Allocates nothing.
/// Throws Error for a gray image of another size or type, or a config out of range.
inline UnmatchedCounts explain_unmatched(DepthImage& depth, const cv::Mat& gray, const UnmatchedConfig& config,
                                         int first = 0, int last = -1) {
  config.validate();
  if (!gray.empty() && (gray.type() != CV_8UC1 || gray.cols != depth.width() || gray.rows != depth.height())) {
    detail::fail("explain_unmatched: the gray image must be 8-bit, one channel, ", depth.width(), "x", depth.height());
  }
  UnmatchedCounts counts;
  const int w = depth.width();
  if (last < 0 || last >= w) last = w - 1;
  if (first < 0) first = 0;
  const double sub = DepthImage::kSubpixel;
  const double slack = config.occlusion_slack_px;
  const bool range_known = config.max_disparity_px > 0.0;
  const auto near_fill = static_cast<std::int16_t>(std::lround(config.max_disparity_px * sub));
  for (int y = 0; y < depth.height(); ++y) {
    std::int16_t* row = depth.row(y);
    const std::uint8_t* g = gray.empty() ? nullptr : gray.ptr<std::uint8_t>(y);
    int x = first;
    while (x <= last) {
      // Four valid pixels at a time (no sign bit set): most of a row is measured.
      std::uint64_t four = 0;
      if (x + 3 <= last && (std::memcpy(&four, row + x, sizeof four), (four & 0x8000800080008000ULL) == 0)) {
        x += 4;
        continue;
      }
      if (row[x] >= 0) {
        ++x;
        continue;
      }
      const int x0 = x;
      while (x <= last && row[x] < 0) ++x;
      const int x1 = x - 1;
      const int width = x1 - x0 + 1;
      // The neighbours' disparities (px); 0 for sky, the border or a blind column.
      const std::int16_t left = x0 > first ? row[x0 - 1] : std::int16_t{0};
      const std::int16_t right = x1 < last ? row[x1 + 1] : std::int16_t{0};
      const double dl = left / sub, dr = right / sub;
      std::int16_t fill = -1;
      if (left > 0 && right > left && width <= (dr - dl) + slack) {
        fill = left;
        counts.occlusion += width;
      } else if (range_known && x0 > first && (left > 0 || right > 0) &&
                 width >= config.max_disparity_px - dl - slack &&
                 (g == nullptr || detail::run_texture(g, w, x0, x1) >= config.min_texture)) {
        fill = near_fill;
        counts.too_near += width;
      } else {
        counts.unknown += width;
      }
      if (fill >= 0) {
        for (int k = x0; k <= x1; ++k) row[k] = fill;
      }
    }
  }
  return counts;
}

}  // namespace depthavoid
