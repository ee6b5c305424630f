// DepthImage and its conversions (docs/formats.md, depth_image.hpp); the files are io/depth_io.cpp.

#include "depthavoid/core/depth_image.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "depthavoid/core/detail/mat_checks.hpp"

namespace depthavoid {
namespace {

using detail::require_non_empty;
using detail::type_name;

}  // namespace

void DepthImage::check_raw(const cv::Mat& raw, const char* what) {
  require_non_empty(raw, what);
  if (raw.type() != CV_16SC1) {
    detail::fail(what, ": expected raw d values as CV_16SC1, got ", type_name(raw.type()));
  }
}

DepthImage& DepthImage::apply_matcher_rules(DepthImage& depth, int min_disparity, double doffs_px) {
  detail::require_in_range("min_disparity", min_disparity, -2048, 2047, " px");
  if (!std::isfinite(doffs_px)) detail::fail("DepthImage::from_matcher: doffs_px = ", doffs_px, " must be finite");
  const int lowest_valid = kSubpixel * std::max(min_disparity, 0);
  const bool remap_zero = doffs_px != 0.0;
  if (min_disparity == 0 && !remap_zero) return depth;  // OpenCV writes -16 for no match
  for (int y = 0; y < depth.height(); ++y) {
    std::int16_t* r = depth.row(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (r[x] < lowest_valid) {
        r[x] = kInvalid;
      } else if (r[x] == 0 && remap_zero) {
        r[x] = 1;  // δ = 0 with doffs ≠ 0: the finite depth b·f / doffs, not "infinitely far"
      }
    }
  }
  return depth;
}

DepthImage DepthImage::from_matcher(const cv::Mat& matcher_output, int min_disparity, double doffs_px) {
  check_raw(matcher_output, "DepthImage::from_matcher");
  detail::require_in_range("min_disparity", min_disparity, -2048, 2047, " px");
  if (min_disparity == 0 && doffs_px == 0.0) return DepthImage(matcher_output);
  DepthImage out(matcher_output.clone());
  return apply_matcher_rules(out, min_disparity, doffs_px);
}

DepthImage DepthImage::from_disparity(const cv::Mat& disparity_px) {
  require_non_empty(disparity_px, "DepthImage::from_disparity");
  cv::Mat d64;
  if (disparity_px.type() == CV_32FC1) {
    disparity_px.convertTo(d64, CV_64F);
  } else if (disparity_px.type() == CV_64FC1) {
    d64 = disparity_px;
  } else {
    detail::fail("DepthImage::from_disparity: expected CV_32FC1 or CV_64FC1 disparity in px, got ",
                 type_name(disparity_px.type()));
  }
  DepthImage out(d64.cols, d64.rows);
  for (int y = 0; y < d64.rows; ++y) {
    const double* in = d64.ptr<double>(y);
    std::int16_t* o = out.row(y);
    for (int x = 0; x < d64.cols; ++x) {
      const double v = in[x];
      if (!std::isfinite(v) || v < 0) {
        o[x] = kInvalid;
        continue;
      }
      const double d = std::round(v * kSubpixel);
      if (d > 32767) {
        detail::fail("DepthImage::from_disparity: disparity ", v, " px at (", x, ", ", y,
                     ") exceeds the largest encodable 2047.9375 px");
      }
      o[x] = static_cast<std::int16_t>(d);
    }
  }
  return out;
}

void MetricDepthOptions::validate() const {
  if (!(metres_per_count > 0) || !std::isfinite(metres_per_count)) {
    detail::fail("MetricDepthOptions.metres_per_count = ", metres_per_count, " must be finite and > 0");
  }
  if (std::isinf(infinity_code)) {
    detail::fail("MetricDepthOptions.infinity_code = ", infinity_code, " must be finite or NaN (none)");
  }
}

namespace {

// d = ⌈16·(b·f/Z − doffs) − ε⌉ with ε = 3e-7·(v + 16·|doffs|) + 1e-6: ε absorbs the rounding of
// the float input and of this arithmetic (a value that is exactly a code stays that code, so a
// depth written by to_metric_depth reads back the same), never more than 1e-6 of a code past
// the input's own precision. In float: vectorisable, and well inside the 2^24 of its mantissa.
struct MetricKernel {
  float k, c, c_abs;  // 16·b·f, 16·doffs, |16·doffs|
  explicit MetricKernel(const StereoGeometry& g)
      : k(static_cast<float>(16.0 * g.bf())),
        c(static_cast<float>(16.0 * g.doffs_px)),
        c_abs(static_cast<float>(std::abs(16.0 * g.doffs_px))) {}
};

void check_metric_input(const cv::Mat& depth, const StereoGeometry& g, const char* what) {
  if (depth.empty()) detail::fail(what, ": the depth image is empty");
  if (depth.cols != g.width || depth.rows != g.height) {
    detail::fail(what, ": depth image is ", depth.cols, "x", depth.rows, " but the geometry is ", g.width, "x",
                 g.height);
  }
  if (depth.type() != CV_32FC1 && depth.type() != CV_16UC1) {
    detail::fail(what, ": expected CV_32FC1 metres or CV_16UC1 millimetres (counts), got ", type_name(depth.type()));
  }
}

}  // namespace

MetricDepthConverter::MetricDepthConverter(const StereoGeometry& geometry, const MetricDepthOptions& options)
    : geometry_(geometry), options_(options) {
  geometry_.validate();
  options_.validate();
  // The table of every 16-bit count, in double (exact for integer counts).
  const MetricKernel kernel(geometry_);
  table_.resize(65536);
  for (std::uint32_t n = 1; n < 65536; ++n) {
    const double z = n * options_.metres_per_count;
    const double v = 16.0 * (geometry_.bf() / z - geometry_.doffs_px);
    const double lowered = v - (3e-7 * (std::abs(v) + kernel.c_abs) + 1e-6);
    table_[n] = static_cast<std::int16_t>(std::ceil(std::clamp(lowered, 0.0, 32767.0)));
  }
  table_[0] = DepthImage::kInvalid;
  if (!std::isnan(options_.infinity_code) && options_.infinity_code >= 0 && options_.infinity_code <= 65535 &&
      options_.infinity_code == std::floor(options_.infinity_code)) {
    table_[static_cast<size_t>(options_.infinity_code)] = 0;
  }
}

namespace {

// The row kernels are compiled twice on x86-64 with GCC or Clang, for AVX2 and for the baseline,
// and the loader picks the one the CPU runs (ifunc): the same arithmetic, 8 instead of 4 floats
// at a time. Not under a sanitizer (AddressSanitizer's and ThreadSanitizer's runtimes are not ready
// when ifunc resolvers run; GCC names them __SANITIZE_*__, Clang __has_feature).
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define DEPTHAVOID_NO_ROW_CLONES
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define DEPTHAVOID_NO_ROW_CLONES
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(DEPTHAVOID_NO_ROW_CLONES) && \
    defined(__has_attribute)
#if __has_attribute(target_clones)
#define DEPTHAVOID_ROW_CLONES __attribute__((target_clones("avx2", "default")))
#endif
#endif
#ifndef DEPTHAVOID_ROW_CLONES
#define DEPTHAVOID_ROW_CLONES
#endif

/// Adds the counts of one written row: invalid (the only negative code), the nearest code 32767,
/// infinitely far.
inline void count_codes(const std::int16_t* o, int w, MetricDepthCounts& counts) {
  int invalid = 0, near = 0, far = 0;
  for (int x = 0; x < w; ++x) {
    invalid += o[x] < 0;
    near += o[x] == 32767;
    far += o[x] == 0;
  }
  counts.invalid += invalid;
  counts.clamped_near += near;
  counts.infinitely_far += far;
}

DEPTHAVOID_ROW_CLONES
void convert_u16_row(const std::uint16_t* in, std::int16_t* o, int w, const std::int16_t* table,
                     MetricDepthCounts& counts) {
  for (int x = 0; x < w; ++x) o[x] = table[in[x]];  // the table holds every rule
  count_codes(o, w, counts);
}

DEPTHAVOID_ROW_CLONES
void convert_float_row(const float* in, std::int16_t* o, int w, float k, float c, float c_abs, float code,
                       MetricDepthCounts& counts) {
  const float inf = std::numeric_limits<float>::infinity();
  // Branch-free per pixel so that the compiler vectorises the row.
  for (int x = 0; x < w; ++x) {
    const float z = in[x];
    const float v = k / z - c;
    const float lowered = v - (3e-7f * (std::abs(v) + c_abs) + 1e-6f);
    // std::max(0, x) is x only when 0 < x: a NaN (z NaN) becomes 0 here, before the conversion
    // to int (which a NaN would make undefined), and is sorted out by `valid` below.
    const float bounded = std::min(32767.0f, std::max(0.0f, lowered));
    int t = static_cast<int>(bounded);
    t += static_cast<int>(static_cast<float>(t) < bounded);  // ceil of a value ≥ 0
    // Masks (all ones or zero) instead of branches.
    const int valid = -static_cast<int>(z > 0.0f);
    const int is_far = -static_cast<int>((z == inf) | (z == code));
    o[x] = static_cast<std::int16_t>(((t & valid) | (DepthImage::kInvalid & ~valid)) & ~is_far);
  }
  count_codes(o, w, counts);
}

}  // namespace

MetricDepthCounts MetricDepthConverter::convert(const cv::Mat& depth, DepthImage& out) const {
  check_metric_input(depth, geometry_, "MetricDepthConverter::convert");
  if (out.mat().empty() || out.width() != depth.cols || out.height() != depth.rows) {
    out = DepthImage(depth.cols, depth.rows);
  }
  MetricDepthCounts counts;
  if (depth.type() == CV_16UC1) {
    for (int y = 0; y < depth.rows; ++y) {
      convert_u16_row(depth.ptr<std::uint16_t>(y), out.row(y), depth.cols, table_.data(), counts);
    }
    return counts;
  }
  const MetricKernel kernel(geometry_);
  const bool has_code = !std::isnan(options_.infinity_code);
  const float code = has_code ? static_cast<float>(options_.infinity_code) : std::numeric_limits<float>::infinity();
  for (int y = 0; y < depth.rows; ++y) {
    convert_float_row(depth.ptr<float>(y), out.row(y), depth.cols, kernel.k, kernel.c, kernel.c_abs, code, counts);
  }
  return counts;
}

DepthImage DepthImage::from_metric_depth(const cv::Mat& depth, const StereoGeometry& geometry,
                                         const MetricDepthOptions& options, MetricDepthCounts* counts) {
  check_metric_input(depth, geometry, "DepthImage::from_metric_depth");  // before the 16-bit table is built
  const MetricDepthConverter converter(geometry, options);
  DepthImage out;
  const MetricDepthCounts c = converter.convert(depth, out);
  if (counts != nullptr) *counts = c;
  return out;
}

DepthImage DepthImage::from_metric_depth(const cv::Mat& depth, const StereoGeometry& geometry) {
  return from_metric_depth(depth, geometry, MetricDepthOptions{});
}

DepthImage DepthImage::from_kitti(const cv::Mat& kitti_u16) {
  require_non_empty(kitti_u16, "DepthImage::from_kitti");
  if (kitti_u16.type() != CV_16UC1) {
    detail::fail("DepthImage::from_kitti: expected CV_16UC1 (v = 256 * disparity), got ", type_name(kitti_u16.type()));
  }
  DepthImage out(kitti_u16.cols, kitti_u16.rows);
  for (int y = 0; y < kitti_u16.rows; ++y) {
    const std::uint16_t* in = kitti_u16.ptr<std::uint16_t>(y);
    std::int16_t* o = out.row(y);
    for (int x = 0; x < kitti_u16.cols; ++x) {
      // d = 16·δ = v / 16, rounded to nearest (v = 1..7 -> 0: infinitely far).
      o[x] = in[x] == 0 ? kInvalid : static_cast<std::int16_t>((in[x] + 8) / 16);
    }
  }
  return out;
}

cv::Mat DepthImage::to_disparity(float invalid_value) const {
  check_raw(mat_, "DepthImage::to_disparity");
  cv::Mat out(mat_.rows, mat_.cols, CV_32FC1);
  for (int y = 0; y < mat_.rows; ++y) {
    const std::int16_t* in = row(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < mat_.cols; ++x) {
      o[x] = in[x] < 0 ? invalid_value : static_cast<float>(in[x]) / kSubpixel;
    }
  }
  return out;
}

cv::Mat DepthImage::to_metric_depth(const StereoGeometry& geometry) const {
  check_raw(mat_, "DepthImage::to_metric_depth");
  geometry.validate();
  if (mat_.cols != geometry.width || mat_.rows != geometry.height) {
    detail::fail("DepthImage::to_metric_depth: depth image is ", mat_.cols, "x", mat_.rows, " but the geometry is ",
                 geometry.width, "x", geometry.height);
  }
  cv::Mat out(mat_.rows, mat_.cols, CV_32FC1);
  for (int y = 0; y < mat_.rows; ++y) {
    const std::int16_t* in = row(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < mat_.cols; ++x) {
      // d == 0 is infinitely far whatever doffs is (not b·f / doffs).
      o[x] = in[x] < 0    ? std::numeric_limits<float>::quiet_NaN()
             : in[x] == 0 ? std::numeric_limits<float>::infinity()
                          : static_cast<float>(geometry.depth_from_disparity(disparity_px(in[x])));
    }
  }
  return out;
}

cv::Mat DepthImage::to_kitti() const {
  check_raw(mat_, "DepthImage::to_kitti");
  cv::Mat out(mat_.rows, mat_.cols, CV_16UC1);
  for (int y = 0; y < mat_.rows; ++y) {
    const std::int16_t* in = row(y);
    std::uint16_t* o = out.ptr<std::uint16_t>(y);
    for (int x = 0; x < mat_.cols; ++x) {
      const std::int16_t d = in[x];
      if (d > 4095) {
        detail::fail("DepthImage::to_kitti: d = ", d, " at (", x, ", ", y,
                     ") is a disparity >= 256 px, which KITTI's 16-bit encoding cannot hold");
      }
      o[x] = d < 0 ? std::uint16_t{0} : d == 0 ? std::uint16_t{1} : static_cast<std::uint16_t>(d * 16);
    }
  }
  return out;
}

}  // namespace depthavoid
