#pragma once
// detect_sky — sky detection (paper §3.3.2, eq. 6–8).
//
// d(x, y) := 0 (infinitely far) where d(x, y) < 0 (eq. 6), |g(x, y) − g(x−1, y)| < texture
// threshold (eq. 7) and g(x, y) > brightness threshold (eq. 8); column 0 is ignored. g is the
// rectified left image as 8-bit gray (colour input is converted).
//
// Beyond the paper, `require_top_connected` keeps only candidate regions 4-connected to the top
// image row: a bright, textureless wall is the known way the plain rule turns an obstacle into
// "infinitely far". Off by default, so the default is the paper's rule.

#include <cstdint>
#include <cstdlib>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/depth_image.hpp"
#include "depthavoid/error.hpp"

namespace depthavoid {

struct SkyDetectorConfig {
  int texture_threshold = 4;        ///< gray levels; eq. 7: |g(x,y) − g(x−1,y)| < this
  int brightness_threshold = 150;   ///< gray levels; eq. 8: g(x,y) > this
  bool require_top_connected = false;  ///< keep only candidate regions touching row 0

  void validate() const {
    detail::require_in_range("SkyDetectorConfig.texture_threshold", texture_threshold, 0, 256,
                             " gray levels");
    detail::require_in_range("SkyDetectorConfig.brightness_threshold", brightness_threshold, -1,
                             255, " gray levels");
  }
};

/// Scratch memory of detect_sky (gray conversion, candidate mask, flood-fill stack); reused
/// between frames of one size without allocating. Not shareable between threads.
class SkyDetectorWorkspace {
 public:
  cv::Mat gray;                      // 8-bit gray left image when the input is colour
  cv::Mat mask;                      // CV_8UC1: 1 candidate, 2 kept
  std::vector<std::int32_t> stack;   // flood-fill stack (top-connected option)
};

namespace detail {

/// The left image as 8-bit gray of the depth image's size; converts colour into ws.gray.
inline const cv::Mat& gray_of(const cv::Mat& left, const cv::Size& size, cv::Mat& converted,
                              const char* what) {
  if (left.empty()) fail(what, ": the left image is empty");
  if (left.depth() != CV_8U || (left.channels() != 1 && left.channels() != 3 && left.channels() != 4)) {
    fail(what, ": expected an 8-bit gray, BGR or BGRA left image, got depth ", left.depth(),
         " with ", left.channels(), " channels");
  }
  if (left.size() != size) {
    fail(what, ": the left image is ", left.cols, "x", left.rows, " but the depth image is ",
         size.width, "x", size.height);
  }
  if (left.channels() == 1) return left;
  // OpenCV's 8-bit BGR→gray formula (Y = (3735·B + 19235·G + 9798·R + 2^14) >> 15, bit for bit
  // what cv::cvtColor computes; tested), written out: cvtColor runs on a thread pool, whose workers
  // allocate their thread-local state the first time they run, which may be any frame.
  converted.create(left.size(), CV_8UC1);
  const int channels = left.channels();
  for (int y = 0; y < left.rows; ++y) {
    const std::uint8_t* in = left.ptr<std::uint8_t>(y);
    std::uint8_t* out = converted.ptr<std::uint8_t>(y);
    for (int x = 0; x < left.cols; ++x, in += channels) {
      out[x] = static_cast<std::uint8_t>((3735 * in[0] + 19235 * in[1] + 9798 * in[2] + (1 << 14)) >> 15);
    }
  }
  return converted;
}

}  // namespace detail

/// Sets sky pixels to 0 (infinitely far) in place; returns how many it set. Throws Error for a
/// bad config, a depth image that is not CV_16SC1, or a left image of another size or type.
inline int detect_sky(DepthImage& depth, const cv::Mat& left, const SkyDetectorConfig& config,
                      SkyDetectorWorkspace& ws) {
  config.validate();
  DepthImage::check_raw(depth.mat(), "detect_sky: depth");
  const cv::Mat& g = detail::gray_of(left, depth.size(), ws.gray, "detect_sky");
  const int w = depth.width();
  const int h = depth.height();
  const int texture = config.texture_threshold;
  const int bright = config.brightness_threshold;

  if (!config.require_top_connected) {
    int set = 0;
    for (int y = 0; y < h; ++y) {
      std::int16_t* d = depth.row(y);
      const std::uint8_t* gr = g.ptr<std::uint8_t>(y);
      for (int x = 1; x < w; ++x) {
        if (d[x] < 0 && std::abs(gr[x] - gr[x - 1]) < texture && gr[x] > bright) {
          d[x] = DepthImage::kInfinity;
          ++set;
        }
      }
    }
    return set;
  }

  ws.mask.create(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    const std::int16_t* d = depth.row(y);
    const std::uint8_t* gr = g.ptr<std::uint8_t>(y);
    std::uint8_t* m = ws.mask.ptr<std::uint8_t>(y);
    m[0] = 0;
    for (int x = 1; x < w; ++x) {
      m[x] = (d[x] < 0 && std::abs(gr[x] - gr[x - 1]) < texture && gr[x] > bright) ? 1 : 0;
    }
  }
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  if (ws.stack.capacity() < n) ws.stack.reserve(n);
  ws.stack.clear();
  auto mask_at = [&](int x, int y) -> std::uint8_t& { return ws.mask.ptr<std::uint8_t>(y)[x]; };
  auto push = [&](int x, int y) {
    std::uint8_t& m = mask_at(x, y);
    if (m == 1) {
      m = 2;
      ws.stack.push_back(y * w + x);
    }
  };
  for (int x = 0; x < w; ++x) push(x, 0);
  while (!ws.stack.empty()) {
    const std::int32_t i = ws.stack.back();
    ws.stack.pop_back();
    const int x = i % w;
    const int y = i / w;
    if (x > 0) push(x - 1, y);
    if (x + 1 < w) push(x + 1, y);
    if (y > 0) push(x, y - 1);
    if (y + 1 < h) push(x, y + 1);
  }
  int set = 0;
  for (int y = 0; y < h; ++y) {
    std::int16_t* d = depth.row(y);
    const std::uint8_t* m = ws.mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (m[x] == 2) {
        d[x] = DepthImage::kInfinity;
        ++set;
      }
    }
  }
  return set;
}

/// Convenience overload with a temporary workspace (allocates; not for a per-frame loop).
inline int detect_sky(DepthImage& depth, const cv::Mat& left, const SkyDetectorConfig& config = {}) {
  SkyDetectorWorkspace ws;
  return detect_sky(depth, left, config, ws);
}

}  // namespace depthavoid
