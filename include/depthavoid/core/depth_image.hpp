#pragma once
// DepthImage — the depth image d(x, y) of paper §3.2, eq. 4, and its conversions.
//
// Encoding (docs/formats.md): int16 d = 16·δ (OpenCV StereoBM/SGBM fixed point).
//   d < 0   invalid, no information (the library writes kInvalid = −16);
//   d == 0  infinitely far (what sky detection writes);
//   d > 0   disparity δ = d / 16 px, depth Z = b·f / (δ + doffs).

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

struct MetricDepthOptions;
struct MetricDepthCounts;

/// Owns (or shares, cv::Mat style) a CV_16SC1 image of raw d values.
///
/// Copying a DepthImage shares the pixels like cv::Mat does; use clone() for a deep copy.
/// Any int16 value is a legal d, so the encoding holds by construction once the type is right.
class DepthImage {
 public:
  static constexpr std::int16_t kInvalid = -16;  ///< what the library writes for "no information"
  static constexpr std::int16_t kInfinity = 0;   ///< infinitely far (sky)
  static constexpr int kSubpixel = 16;           ///< d = kSubpixel · δ

  DepthImage() = default;

  /// A width×height image filled with `fill` (kInvalid by default).
  DepthImage(int width, int height, std::int16_t fill = kInvalid) {
    detail::require_in_range("DepthImage width", width, 1, 1 << 15, " px");
    detail::require_in_range("DepthImage height", height, 1, 1 << 15, " px");
    mat_.create(height, width, CV_16SC1);
    mat_.setTo(fill);
  }

  /// Wraps raw d values (CV_16SC1) without copying. Throws Error for any other type or an
  /// empty image.
  explicit DepthImage(const cv::Mat& raw) : mat_(raw) { check_raw(raw, "DepthImage"); }

  /// OpenCV matcher output (StereoBM / StereoSGBM::compute, CV_16SC1, already 16·δ). Its
  /// "no match" value is (min_disparity − 1)·16. Every d < 16·max(min_disparity, 0) becomes
  /// kInvalid (negative disparities cannot be encoded). With doffs ≠ 0 (the geometry's
  /// doffs_px) a match at δ = 0 is a finite depth b·f / doffs, not "infinitely far": it becomes
  /// d = 1 (1/16 px, the nearest side of the encoding). StereoMatcher::compute applies exactly
  /// this. When nothing needs to change (min_disparity == 0 and doffs == 0) the pixels are
  /// shared, not copied; otherwise the caller's image is left as it is and a copy is changed.
  static DepthImage from_matcher(const cv::Mat& matcher_output, int min_disparity = 0, double doffs_px = 0.0);

  /// Float disparity in px (CV_32FC1 or CV_64FC1). Non-finite or negative values become
  /// invalid; δ ≥ 0 becomes round(16·δ), which must fit int16 (δ < 2048) or Error is thrown.
  static DepthImage from_disparity(const cv::Mat& disparity_px);

  /// Metric depth from an RGB-D sensor or a depth network, in a new image: as
  /// MetricDepthConverter (below) with `options`; `counts`, when given, receives what it did.
  static DepthImage from_metric_depth(const cv::Mat& depth, const StereoGeometry& geometry,
                                      const MetricDepthOptions& options, MetricDepthCounts* counts = nullptr);
  static DepthImage from_metric_depth(const cv::Mat& depth, const StereoGeometry& geometry);

  /// KITTI 16-bit PNG encoding as a CV_16UC1 image: v = 256·δ, v == 0 invalid.
  static DepthImage from_kitti(const cv::Mat& kitti_u16);

  /// Float disparity in px; invalid pixels become `invalid_value`, infinitely far becomes 0.
  cv::Mat to_disparity(float invalid_value = std::numeric_limits<float>::infinity()) const;

  /// Metric depth in metres (CV_32FC1): invalid NaN, infinitely far (d == 0) +inf whatever
  /// doffs is. The geometry's size must equal the image's.
  cv::Mat to_metric_depth(const StereoGeometry& geometry) const;

  /// KITTI encoding (CV_16UC1): v = 16·d for d > 0, v = 0 for invalid, and v = 1 (δ = 1/256 px,
  /// which reads back as d = 0) for infinitely far. Throws Error when a d > 4095 (δ ≥ 256 px)
  /// does not fit KITTI's 16 bits.
  cv::Mat to_kitti() const;

  // ---- access --------------------------------------------------------------------------------
  bool empty() const { return mat_.empty(); }
  int width() const { return mat_.cols; }
  int height() const { return mat_.rows; }
  cv::Size size() const { return mat_.size(); }
  const cv::Mat& mat() const { return mat_; }
  cv::Mat& mat() { return mat_; }
  std::int16_t at(int x, int y) const { return mat_.at<std::int16_t>(y, x); }
  std::int16_t& at(int x, int y) { return mat_.at<std::int16_t>(y, x); }
  const std::int16_t* row(int y) const { return mat_.ptr<std::int16_t>(y); }
  std::int16_t* row(int y) { return mat_.ptr<std::int16_t>(y); }
  DepthImage clone() const {
    DepthImage out;
    out.mat_ = mat_.clone();
    return out;
  }

  /// from_matcher's rules applied in place to a CV_16SC1 matcher output (StereoMatcher uses it
  /// on its own buffer); returns the image.
  static DepthImage& apply_matcher_rules(DepthImage& depth, int min_disparity, double doffs_px);

  static constexpr bool is_valid(std::int16_t d) { return d >= 0; }
  static constexpr bool is_infinitely_far(std::int16_t d) { return d == 0; }
  static constexpr double disparity_px(std::int16_t d) { return d / static_cast<double>(kSubpixel); }

  /// Throws Error unless `raw` is a non-empty CV_16SC1 image; `what` names the argument.
  static void check_raw(const cv::Mat& raw, const char* what);

 private:
  cv::Mat mat_;
};

/// How metric depth is read (MetricDepthConverter, DepthImage::from_metric_depth).
struct MetricDepthOptions {
  /// A raw input value that means "beyond the sensor's range, infinitely far" (d = 0): for
  /// CV_16UC1 a count (e.g. 65535, which several sensors write), for CV_32FC1 metres. NaN: none.
  /// Float +inf is infinitely far always; 16-bit 0, float NaN and Z ≤ 0 are invalid always.
  double infinity_code = std::numeric_limits<double>::quiet_NaN();
  /// Metres per count of a CV_16UC1 input (0.001: millimetres).
  double metres_per_count = 0.001;
  /// Throws Error naming the field.
  void validate() const;
};

/// What one conversion did (pixel counts).
struct MetricDepthCounts {
  long invalid = 0;         ///< no depth (16-bit 0; float NaN, Z ≤ 0)
  long infinitely_far = 0;  ///< +inf, the infinity code, or a disparity ≤ 0 (with doffs > 0)
  /// written as d = 32767, the nearest code (b·f / (2047.9375 + doffs)), not refused: nearer
  /// than the encoding holds, or within one code of it
  long clamped_near = 0;
};

/// Metric depth Z → d = ⌈16·(b·f / Z − doffs)⌉: rounded toward the larger disparity, so that a
/// pixel never reads farther than its depth (up to the input's own precision, 1e-7 relative for
/// float), clamped to 0 (infinitely far) and 32767 (counted). For CV_16UC1 a table of all 65 536
/// codes is built once per converter; convert() writes into the caller's DepthImage, allocating
/// only when its size differs, and is safe to call from several threads on different outputs.
class MetricDepthConverter {
 public:
  /// Throws Error for an invalid geometry or options.
  explicit MetricDepthConverter(const StereoGeometry& geometry, const MetricDepthOptions& options = {});
  /// Converts CV_32FC1 metres or CV_16UC1 counts of the geometry's size into `out`. Throws Error
  /// for another type or size.
  MetricDepthCounts convert(const cv::Mat& depth, DepthImage& out) const;
  const StereoGeometry& geometry() const { return geometry_; }
  const MetricDepthOptions& options() const { return options_; }

 private:
  StereoGeometry geometry_;
  MetricDepthOptions options_;
  std::vector<std::int16_t> table_;  // CV_16UC1: d per count
};

// The files (PFM, KITTI PNG, .dimg) are read and written by depthavoid/io/depth_io.hpp.

}  // namespace depthavoid
