#pragma once
// DisparityPyramid — the max-disparity image pyramid (paper §4.2).
//
// Level 0 is the depth image padded with invalid (−16) to a multiple of 2^n in both directions;
// level k+1 holds the maximum of each 2×2 block of level k. The largest disparity is the nearest
// point, and invalid < sky (0) < any disparity, so the maximum is well defined: a cell's value is
// its nearest point, 0 when it holds only sky and invalid, < 0 when it holds only invalid.
// A level-L cell (i, j) covers the level-0 pixels x in [i·2^L, i·2^L + 2^L − 1], y likewise.
//
// Beside the maxima the pyramid keeps what the corridor's coverage check needs (docs/algorithm.md,
// "Free means seen"): a summed-area table of the number of valid pixels (d ≥ 0, sky included)
// per 2×2 block, so that the valid pixels of any block-aligned rectangle are counted with four
// reads, and per row the running count of invalid pixels (d < 0), so that those of any run of a
// row are counted with two (the exact share of a cross-section, row by row).

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"

namespace depthavoid {

/// Rebuilds into its own buffers: building again at the same size and level count allocates
/// nothing. A const pyramid may be read from several threads at once.
class DisparityPyramid {
 public:
  static constexpr int kMaxTopLevel = 12;

  DisparityPyramid() = default;
  DisparityPyramid(const DepthImage& depth, int top_level) { build(depth, top_level); }

  /// Builds levels 0..top_level from `depth`. Throws Error for an empty or non-CV_16SC1 depth
  /// image or top_level outside [0, 12].
  void build(const DepthImage& depth, int top_level) {
    DepthImage::check_raw(depth.mat(), "DisparityPyramid::build: depth");
    detail::require_in_range("DisparityPyramid top_level", top_level, 0, kMaxTopLevel);
    const int unit = 1 << top_level;
    image_width_ = depth.width();
    image_height_ = depth.height();
    const int pw = (image_width_ + unit - 1) / unit * unit;
    const int ph = (image_height_ + unit - 1) / unit * unit;
    if (static_cast<int>(levels_.size()) < top_level + 1) levels_.resize(static_cast<size_t>(top_level) + 1);
    top_level_ = top_level;

    cv::Mat& l0 = levels_[0];
    l0.create(ph, pw, CV_16SC1);
    row_invalid_.create(image_height_, image_width_ + 1, CV_32SC1);
    for (int y = 0; y < image_height_; ++y) {
      const std::int16_t* in = depth.row(y);
      std::int16_t* out = l0.ptr<std::int16_t>(y);
      std::copy(in, in + image_width_, out);
      std::fill(out + image_width_, out + pw, DepthImage::kInvalid);
      std::int32_t* __restrict count = row_invalid_.ptr<std::int32_t>(y);
      std::int32_t running = 0;
      count[0] = 0;
      for (int x = 0; x < image_width_; ++x) {
        running += static_cast<std::int32_t>(static_cast<std::uint16_t>(in[x]) >> 15);  // 1 when d < 0
        count[x + 1] = running;
      }
    }
    for (int y = image_height_; y < ph; ++y) {
      std::int16_t* out = l0.ptr<std::int16_t>(y);
      std::fill(out, out + pw, DepthImage::kInvalid);
    }
    max_value_ = std::numeric_limits<std::int16_t>::min();
    for (int y = 0; y < image_height_; ++y) {
      const std::int16_t* in = depth.row(y);
      max_value_ = std::max(max_value_, *std::max_element(in, in + image_width_));
    }
    if (top_level == 0) build_coverage();
    for (int k = 1; k <= top_level; ++k) {
      const cv::Mat& below = levels_[static_cast<size_t>(k) - 1];
      cv::Mat& here = levels_[static_cast<size_t>(k)];
      here.create(below.rows / 2, below.cols / 2, CV_16SC1);
      if (k == 1) {
        build_level1_and_coverage();
        continue;
      }
      for (int j = 0; j < here.rows; ++j) {
        const std::int16_t* a = below.ptr<std::int16_t>(2 * j);
        const std::int16_t* b = below.ptr<std::int16_t>(2 * j + 1);
        std::int16_t* out = here.ptr<std::int16_t>(j);
        for (int i = 0; i < here.cols; ++i) {
          out[i] = std::max(std::max(a[2 * i], a[2 * i + 1]), std::max(b[2 * i], b[2 * i + 1]));
        }
      }
    }
  }

  bool empty() const { return levels_.empty() || levels_[0].empty(); }
  /// The highest level n (levels 0..n exist).
  int top_level() const { return top_level_; }
  /// Size of the depth image the pyramid was built from (level 0 without padding).
  int image_width() const { return image_width_; }
  int image_height() const { return image_height_; }
  /// Level k as CV_16SC1 (level 0 includes the padding).
  const cv::Mat& level(int k) const { return levels_[static_cast<size_t>(k)]; }
  int width(int k) const { return level(k).cols; }
  int height(int k) const { return level(k).rows; }
  /// Largest d of the whole image (its nearest point).
  std::int16_t max_value() const { return max_value_; }
  /// Largest d of level-k cell (i, j).
  std::int16_t at(int k, int i, int j) const { return level(k).ptr<std::int16_t>(j)[i]; }

  /// Blocks across and down (the image, not the padding, rounded up to whole blocks).
  int coverage_width() const { return coverage_.cols - 1; }
  int coverage_height() const { return coverage_.rows - 1; }
  /// Valid pixels (d ≥ 0) of the image inside the blocks bx0..bx1 × by0..by1 (inclusive; block
  /// (bx, by) covers pixels x in [2·bx, 2·bx + 1], y likewise). Requires
  /// 0 ≤ bx0 ≤ bx1 < coverage_width() and 0 ≤ by0 ≤ by1 < coverage_height().
  std::int32_t valid_in_blocks(int bx0, int by0, int bx1, int by1) const {
    const std::int32_t* top = coverage_.ptr<std::int32_t>(by0);
    const std::int32_t* bottom = coverage_.ptr<std::int32_t>(by1 + 1);
    return bottom[bx1 + 1] - bottom[bx0] - top[bx1 + 1] + top[bx0];
  }
  /// Invalid pixels (d < 0) of image row y in columns x0..x1 (inclusive). Requires
  /// 0 ≤ y < image_height() and 0 ≤ x0 ≤ x1 < image_width().
  std::int32_t invalid_in_row(int y, int x0, int x1) const {
    const std::int32_t* count = row_invalid_.ptr<std::int32_t>(y);
    return count[x1 + 1] - count[x0];
  }

 private:
  // The summed-area table: entry (j, i) = valid pixels in blocks [0, i) × [0, j) of 2×2 pixels.
  // Partial blocks at the right and bottom count only their image pixels.
  void start_coverage() {
    const int bw = (image_width_ + 1) / 2, bh = (image_height_ + 1) / 2;
    coverage_.create(bh + 1, bw + 1, CV_32SC1);
    std::int32_t* first = coverage_.ptr<std::int32_t>(0);
    std::fill(first, first + bw + 1, 0);
  }

  // Row j + 1 of the table from block row j's counts (block_counts_) and row j.
  void accumulate_coverage_row(int j) {
    const int bw = coverage_width();
    const std::int16_t* __restrict counts = block_counts_.data();
    const std::int32_t* __restrict above = coverage_.ptr<std::int32_t>(j);
    std::int32_t* __restrict sums = coverage_.ptr<std::int32_t>(j + 1);
    sums[0] = 0;
    std::int32_t run = 0;
    int i = 0;
    // The running sum four blocks at a time: one dependent add per four instead of per block.
    for (; i + 4 <= bw; i += 4) {
      const std::int32_t c0 = counts[i], c01 = c0 + counts[i + 1], c2 = counts[i + 2];
      const std::int32_t c23 = c2 + counts[i + 3];
      sums[i + 1] = above[i + 1] + run + c0;
      sums[i + 2] = above[i + 2] + run + c01;
      sums[i + 3] = above[i + 3] + run + c01 + c2;
      sums[i + 4] = above[i + 4] + run + c01 + c23;
      run += c01 + c23;
    }
    for (; i < bw; ++i) {
      run += counts[i];
      sums[i + 1] = above[i + 1] + run;
    }
  }

  // Level 1 and the coverage table in one pass over level 0 (padded to even sides here, with
  // invalid padding, so every block has its four pixels): a pixel is valid when d ≥ 0, i.e.
  // when its sign bit (d >> 15, 0 or −1) is clear.
  void build_level1_and_coverage() {
    const cv::Mat& l0 = levels_[0];
    cv::Mat& l1 = levels_[1];
    start_coverage();
    block_counts_.resize(static_cast<size_t>(l1.cols));
    for (int j = 0; j < l1.rows; ++j) {
      const std::int16_t* __restrict a = l0.ptr<std::int16_t>(2 * j);
      const std::int16_t* __restrict b = l0.ptr<std::int16_t>(2 * j + 1);
      std::int16_t* __restrict out = l1.ptr<std::int16_t>(j);
      std::int16_t* __restrict counts = block_counts_.data();
      const int n = l1.cols;
      for (int i = 0; i < n; ++i) {
        const std::int16_t a0 = a[2 * i], a1 = a[2 * i + 1], b0 = b[2 * i], b1 = b[2 * i + 1];
        out[i] = std::max(std::max(a0, a1), std::max(b0, b1));
        counts[i] = static_cast<std::int16_t>(4 + (a0 >> 15) + (a1 >> 15) + (b0 >> 15) + (b1 >> 15));
      }
      if (j < coverage_height()) accumulate_coverage_row(j);
    }
  }

  // The same table straight from level 0, for top_level 0: level 0 is not padded then, and the
  // last column or row of an odd image has no partner.
  void build_coverage() {
    start_coverage();
    const int bw = coverage_width();
    block_counts_.resize(static_cast<size_t>(bw));
    const cv::Mat& l0 = levels_[0];
    const int pairs = std::min(bw, l0.cols / 2);
    for (int j = 0; j < coverage_height(); ++j) {
      const std::int16_t* a = l0.ptr<std::int16_t>(2 * j);
      const bool has_b = 2 * j + 1 < l0.rows;
      const std::int16_t* b = has_b ? l0.ptr<std::int16_t>(2 * j + 1) : a;
      const int b_weight = has_b ? 1 : 0;
      std::int16_t* counts = block_counts_.data();
      for (int i = 0; i < pairs; ++i) {
        counts[i] = static_cast<std::int16_t>((a[2 * i] >= 0) + (a[2 * i + 1] >= 0) +
                                              b_weight * ((b[2 * i] >= 0) + (b[2 * i + 1] >= 0)));
      }
      for (int i = pairs; i < bw; ++i)
        counts[i] = static_cast<std::int16_t>((a[2 * i] >= 0) + b_weight * (b[2 * i] >= 0));
      accumulate_coverage_row(j);
    }
  }

  std::vector<cv::Mat> levels_;
  cv::Mat coverage_;                        // CV_32SC1, (blocks down + 1) × (blocks across + 1)
  cv::Mat row_invalid_;                     // CV_32SC1, rows × (columns + 1): invalid pixels left of x
  std::vector<std::int16_t> block_counts_;  // one block row's counts (scratch)
  int top_level_ = 0;
  std::int16_t max_value_ = DepthImage::kInvalid;
  int image_width_ = 0;
  int image_height_ = 0;
};

}  // namespace depthavoid
