#pragma once
// detect_sky — sky detection (paper §3.3.2, eq. 6–8).
//
// d(x, y) := 0 (infinitely far) where d(x, y) < 0 (eq. 6), |g(x, y) − g(x−1, y)| < texture
// threshold (eq. 7) and g(x, y) > brightness threshold (eq. 8); column 0 is ignored. g is the
// rectified left image as 8-bit gray (colour input is converted).
//
// Beyond the paper, `require_top_connected` keeps only candidate regions 4-connected to the top
// image row: a bright, textureless wall is the known way the plain rule turns an obstacle into
// "infinitely far". (SkyRule::kPaper only; off by default, so that rule is the paper's.)
//
// SkyRule::kEdgeBounded (beyond the paper, the default): texture in both directions (|g(x,y) − g(x−1,y)| and
// |g(x,y) − g(x,y−1)| below the threshold), and only the candidate regions 4-connected to the
// top row: a step between two candidates is then always below the threshold, so the region
// cannot cross an edge of that contrast (a bright wall under a bright sky, a white board, a
// sunlit road stay what they are). A horizon (SkyHorizon: a row, or the gravity direction in the
// camera frame) excludes everything below it.
//
// SkyRule::kEvidence (beyond the paper; not the default yet: in a forest the sky between trunks is
// narrow and enclosed, and the simulator's SGBM flights then hover five times as long, see
// docs/algorithm.md §4): kEdgeBounded's regions, each kept only with
// positive evidence that it is sky. kEdgeBounded turns any bright, textureless, unmatched object
// that touches the top row into sky: a white pole 0.6 m wide 8 m ahead became 18 240 px of
// "infinitely far", and with a horizon row its upper half still did. A region (4-connected
// candidates reaching row 0, above the horizon when one is known) is sky only when
//  * it is wide at the top: its pixels on row 0 are at least min_top_width_fraction of the image
//    width (0.25 of a 64° camera: 16°; the pole is 1.4–4.3°), and
//  * it is not enclosed by measured surfaces: less than max_enclosed_fraction of its pixels lie in
//    rows (runs) whose pixel just left and just right of the run both hold a valid disparity
//    (d > 0), default 0.9. An object has its own edges or its background beside it on every row;
//    the sky reaches the image border or ends at unmatched or sky pixels beside it on some of
//    them (a street's sky between trees is enclosed on most rows, not on all).
// A region that fails stays invalid (unseen): the safe corridor model does not call free through it.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// kPaper: eq. 6–8 (texture along the row only), optionally top-connected. kEdgeBounded: texture
/// in both directions and always top-connected, so that the sky region stops at every edge.
/// kEvidence: kEdgeBounded's regions that are wide at the top and not enclosed by measured pixels.
enum class SkyRule { kPaper, kEdgeBounded, kEvidence };
const char* to_string(SkyRule rule);

/// The horizon as a line in the image: pixel (x, y) lies below it when a·x + b·y + c > 0; below
/// it nothing is sky.
struct SkyHorizon {
  double a = 0, b = 0, c = -1;  ///< the default excludes nothing
  /// Rows ≥ `row` are below the horizon.
  static SkyHorizon from_row(double row) { return {0.0, 1.0, -row + 0.5}; }
  /// From the direction of gravity (down) in the camera frame: a pixel whose ray points below
  /// the horizontal plane, ray·g > 0, is below. Throws Error for a non-finite or zero g.
  static SkyHorizon from_gravity(const Eigen::Vector3d& gravity_cam, const StereoGeometry& g);
  bool below(double x, double y) const { return a * x + b * y + c > 0; }
  /// Throws Error naming `what` unless a, b and c are finite.
  void validate(const char* what) const {
    if (!(std::isfinite(a) && std::isfinite(b) && std::isfinite(c))) {
      detail::fail(what, " (", a, ", ", b, ", ", c, ") must be finite");
    }
  }
};

struct SkyDetectorConfig {
  /// ObstacleAvoider runs sky detection (detect_sky itself does not read this).
  bool enabled = true;
  SkyRule rule = SkyRule::kEdgeBounded;  ///< see SkyRule; kPaper reproduces the paper
  int texture_threshold = 4;             ///< gray levels; eq. 7: |g(x,y) − g(x−1,y)| < this
  int brightness_threshold = 150;        ///< gray levels; eq. 8: g(x,y) > this
  bool require_top_connected = false;    ///< kPaper: keep only candidate regions touching row 0
  /// 0–1, kEvidence: a region is sky only if its pixels on row 0 are at least this share of the width.
  double min_top_width_fraction = 0.25;
  /// 0–1, kEvidence: a region is sky only if less than this share of its pixels lies in runs with a
  /// valid disparity just left and just right of them (enclosed by measured surfaces).
  double max_enclosed_fraction = 0.9;

  void validate() const {
    if (rule != SkyRule::kPaper && rule != SkyRule::kEdgeBounded && rule != SkyRule::kEvidence) {
      detail::fail("SkyDetectorConfig.rule = ", static_cast<int>(rule), " is not a SkyRule");
    }
    detail::require_in_range("SkyDetectorConfig.texture_threshold", texture_threshold, 0, 256, " gray levels");
    detail::require_in_range("SkyDetectorConfig.brightness_threshold", brightness_threshold, -1, 255, " gray levels");
    detail::require_in_range("SkyDetectorConfig.min_top_width_fraction", min_top_width_fraction, 0.0, 1.0);
    detail::require_in_range("SkyDetectorConfig.max_enclosed_fraction", max_enclosed_fraction, 0.0, 1.0);
  }
};

/// Scratch memory of detect_sky (gray conversion, candidate mask, flood-fill stack); reused
/// between frames of one size without allocating. Not shareable between threads.
class SkyDetectorWorkspace {
 public:
  /// Sizes the mask and the flood-fill stack for width × height (then detect_sky allocates
  /// nothing on a gray left image, not even on the first frame).
  void reserve(int width, int height) {
    mask.create(height, width, CV_8UC1);
    const size_t n = static_cast<size_t>(width) * static_cast<size_t>(height);
    if (stack.capacity() < n) stack.reserve(n);
  }

  cv::Mat gray;                     // 8-bit gray left image when the input is colour
  cv::Mat mask;                     // CV_8UC1: 1 candidate, 2 kept
  std::vector<std::int32_t> stack;  // flood-fill stack (top-connected option)
};

namespace detail {

/// The left image as 8-bit gray of the depth image's size; converts colour into ws.gray.
inline const cv::Mat& gray_of(const cv::Mat& left, const cv::Size& size, cv::Mat& converted, const char* what) {
  if (left.empty()) fail(what, ": the left image is empty");
  if (left.depth() != CV_8U || (left.channels() != 1 && left.channels() != 3 && left.channels() != 4)) {
    fail(what, ": expected an 8-bit gray, BGR or BGRA left image, got depth ", left.depth(), " with ", left.channels(),
         " channels");
  }
  if (left.size() != size) {
    fail(what, ": the left image is ", left.cols, "x", left.rows, " but the depth image is ", size.width, "x",
         size.height);
  }
  if (left.channels() == 1) return left;
  // OpenCV's 8-bit BGR→gray formula (Y = (3735·B + 19235·G + 9798·R + 2^14) >> 15, bit for bit
  // what cv::cvtColor computes; tested), written out: cvtColor runs on a thread pool, whose workers
  // allocate their thread-local state the first time they run, which may be any frame.
  converted.create(left.size(), CV_8UC1);
  // The channel count as a constant, so that the row loop is vectorised.
  const auto convert = [&](auto channels) {
    constexpr int kChannels = decltype(channels)::value;
    for (int y = 0; y < left.rows; ++y) {
      const std::uint8_t* in = left.ptr<std::uint8_t>(y);
      std::uint8_t* out = converted.ptr<std::uint8_t>(y);
      for (int x = 0; x < left.cols; ++x) {
        const std::uint8_t* p = in + kChannels * x;
        out[x] = static_cast<std::uint8_t>((3735 * p[0] + 19235 * p[1] + 9798 * p[2] + (1 << 14)) >> 15);
      }
    }
  };
  if (left.channels() == 3) {
    convert(std::integral_constant<int, 3>{});
  } else {
    convert(std::integral_constant<int, 4>{});
  }
  return converted;
}

/// SkyRule::kEvidence after the candidate mask (1) is made: the regions 4-connected to row 0, one
/// at a time, each set to sky only when wide at the top and not enclosed (see the top of the file).
/// Returns the pixels set.
inline int evidence_regions(DepthImage& depth, const SkyDetectorConfig& config, SkyDetectorWorkspace& ws) {
  const int w = depth.width();
  const int h = depth.height();
  // A scan-line flood fill from the seed (x, 0) over pixels `open` (member or queued), which it
  // marks `done`; on_run(y, l, r) for each run. As in detect_sky, a pixel is queued at most once
  // (marked `queued`), so the stack never holds more than w·h entries.
  auto fill = [&](int sx, std::uint8_t member, std::uint8_t queued, std::uint8_t done, auto&& on_run) {
    auto open = [&](std::uint8_t v) { return v == member || v == queued; };
    auto seed_runs = [&](int y, int l, int r) {
      std::uint8_t* m = ws.mask.ptr<std::uint8_t>(y);
      for (int x = l; x <= r; ++x) {
        if (m[x] == member && (x == l || !open(m[x - 1]))) {
          m[x] = queued;
          ws.stack.push_back(y * w + x);
        }
      }
    };
    ws.stack.clear();
    ws.mask.ptr<std::uint8_t>(0)[sx] = queued;
    ws.stack.push_back(sx);
    while (!ws.stack.empty()) {
      const std::int32_t i = ws.stack.back();
      ws.stack.pop_back();
      const int x = i % w;
      const int y = i / w;
      std::uint8_t* m = ws.mask.ptr<std::uint8_t>(y);
      if (!open(m[x])) continue;  // filled by a run queued earlier
      int l = x, r = x;
      while (l > 0 && open(m[l - 1])) --l;
      while (r + 1 < w && open(m[r + 1])) ++r;
      for (int k = l; k <= r; ++k) m[k] = done;
      on_run(y, l, r);
      if (y > 0) seed_runs(y - 1, l, r);
      if (y + 1 < h) seed_runs(y + 1, l, r);
    }
  };
  // Mask values: 1 candidate, 3 queued, 2 in the region being judged; 6 queued again, 4 sky, 8 not.
  int set = 0;
  const std::uint8_t* top = ws.mask.ptr<std::uint8_t>(0);
  for (int x0 = 0; x0 < w; ++x0) {
    if (top[x0] != 1) continue;
    long pixels = 0, top_pixels = 0, enclosed = 0;
    fill(x0, 1, 3, 2, [&](int y, int l, int r) {
      const long n = r - l + 1;
      pixels += n;
      if (y == 0) top_pixels += n;
      // Column 0 is never a candidate: a run from column 1 reaches the border.
      const std::int16_t* d = depth.row(y);
      if (l > 1 && r + 1 < w && d[l - 1] > 0 && d[r + 1] > 0) enclosed += n;
    });
    const bool sky = static_cast<double>(top_pixels) >= config.min_top_width_fraction * w &&
                     static_cast<double>(enclosed) < config.max_enclosed_fraction * static_cast<double>(pixels);
    fill(x0, 2, 6, sky ? 4 : 8, [&](int y, int l, int r) {
      if (!sky) return;
      std::int16_t* d = depth.row(y);
      std::fill(d + l, d + r + 1, DepthImage::kInfinity);
      set += r - l + 1;
    });
  }
  return set;
}

}  // namespace detail

inline const char* to_string(SkyRule rule) {
  switch (rule) {
    case SkyRule::kPaper: return "paper";
    case SkyRule::kEdgeBounded: return "edge_bounded";
    case SkyRule::kEvidence: return "evidence";
  }
  return "unknown";
}

inline SkyHorizon SkyHorizon::from_gravity(const Eigen::Vector3d& gravity_cam, const StereoGeometry& g) {
  if (!gravity_cam.allFinite() || !(gravity_cam.norm() > 0)) {
    detail::fail("SkyHorizon::from_gravity: the gravity direction must be finite and non-zero");
  }
  g.validate();
  // ray(x, y) = ((x − cx)/f, (y − cy)/f, 1); ray·g > 0 ⇔ gx·x + gy·y + (f·gz − gx·cx − gy·cy) > 0.
  const Eigen::Vector3d u = gravity_cam.normalized();
  return {u.x(), u.y(), g.focal_px * u.z() - u.x() * g.cx_px - u.y() * g.cy_px};
}

/// Sets sky pixels to 0 (infinitely far) in place; returns how many it set. Throws Error for a
/// bad config, a depth image that is not CV_16SC1, or a left image of another size or type.
/// `horizon`, when given, excludes every pixel below it (both rules).
inline int detect_sky(DepthImage& depth, const cv::Mat& left, const SkyDetectorConfig& config, SkyDetectorWorkspace& ws,
                      const SkyHorizon* horizon = nullptr) {
  config.validate();
  DepthImage::check_raw(depth.mat(), "detect_sky: depth");
  const cv::Mat& g = detail::gray_of(left, depth.size(), ws.gray, "detect_sky");
  const int w = depth.width();
  const int h = depth.height();
  const int texture = config.texture_threshold;
  const int bright = config.brightness_threshold;
  const bool edge_bounded = config.rule != SkyRule::kPaper;  // kEdgeBounded's candidates, or kEvidence's
  if (horizon != nullptr) horizon->validate("detect_sky: the horizon");
  // Per row, the columns [x_begin, x_end) above the horizon (a line: one interval per row).
  auto above = [&](int y, int& x_begin, int& x_end) {
    x_begin = 0;
    x_end = w;
    if (horizon == nullptr) return;
    // a·x + b·y + c ≤ 0 on the interval.
    const double rest = horizon->b * y + horizon->c;
    if (horizon->a == 0) {
      if (horizon->below(0, y)) x_end = 0;
      return;
    }
    const double x0 = -rest / horizon->a;  // a·x0 + rest = 0
    auto is_below = [&](int x) { return horizon->below(x, y); };
    // The interval from x0, then its ends settled on the predicate itself (x0 is rounded).
    if (horizon->a > 0) {
      x_end = static_cast<int>(std::clamp(std::floor(x0) + 1.0, 0.0, static_cast<double>(w)));
      while (x_end > 0 && is_below(x_end - 1)) --x_end;
      while (x_end < w && !is_below(x_end)) ++x_end;
    } else {
      x_begin = static_cast<int>(std::clamp(std::ceil(x0), 0.0, static_cast<double>(w)));
      while (x_begin < w && is_below(x_begin)) ++x_begin;
      while (x_begin > 0 && !is_below(x_begin - 1)) --x_begin;
    }
  };
  auto candidate = [&](const std::uint8_t* gr, const std::uint8_t* up, int x) {
    if (gr[x] <= bright || std::abs(gr[x] - gr[x - 1]) >= texture) return false;
    return !edge_bounded || up == nullptr || std::abs(gr[x] - up[x]) < texture;
  };

  if (!config.require_top_connected && !edge_bounded) {
    int set = 0;
    for (int y = 0; y < h; ++y) {
      std::int16_t* d = depth.row(y);
      const std::uint8_t* gr = g.ptr<std::uint8_t>(y);
      int x_begin, x_end;
      above(y, x_begin, x_end);
      for (int x = std::max(1, x_begin); x < x_end; ++x) {
        if (d[x] < 0 && candidate(gr, nullptr, x)) {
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
    const std::uint8_t* up = y > 0 ? g.ptr<std::uint8_t>(y - 1) : nullptr;
    std::uint8_t* m = ws.mask.ptr<std::uint8_t>(y);
    int x_begin, x_end;
    above(y, x_begin, x_end);
    x_begin = std::max(1, x_begin);
    std::fill(m, m + w, std::uint8_t{0});
    // Only invalid pixels can be sky: blocks of 16 depths with none negative (their OR is not
    // negative; a loop the compiler vectorises) are skipped, which is most of a matched image.
    for (int x0 = x_begin; x0 < x_end; x0 += 16) {
      const int x1 = std::min(x0 + 16, x_end);
      int any = 0;
      for (int x = x0; x < x1; ++x) any |= d[x];
      if (any >= 0) continue;
      for (int x = x0; x < x1; ++x) m[x] = (d[x] < 0 && candidate(gr, up, x)) ? 1 : 0;
    }
  }
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  if (ws.stack.capacity() < n) ws.stack.reserve(n);
  ws.stack.clear();
  // A scan-line flood fill of the candidates (mask 1) 4-connected to row 0: a seed grows to its
  // whole run in the row, which is set to sky (mask 2) at once, and seeds the runs it touches in
  // the rows above and below. A queued seed is marked 3 (1 and 3 both have bit 0 set: still to
  // fill), so that no pixel is queued twice and the stack never holds more than w·h entries.
  int set = 0;
  auto seed_runs = [&](int y, int l, int r) {  // queue the first pixel of each run of 1 in [l, r]
    std::uint8_t* m = ws.mask.ptr<std::uint8_t>(y);
    for (int x = l; x <= r; ++x) {
      if (m[x] == 1 && (x == l || (m[x - 1] & 1) == 0)) {
        m[x] = 3;
        ws.stack.push_back(y * w + x);
      }
    }
  };
  if (config.rule == SkyRule::kEvidence) return detail::evidence_regions(depth, config, ws);
  seed_runs(0, 0, w - 1);
  while (!ws.stack.empty()) {
    const std::int32_t i = ws.stack.back();
    ws.stack.pop_back();
    const int x = i % w;
    const int y = i / w;
    std::uint8_t* m = ws.mask.ptr<std::uint8_t>(y);
    if (m[x] == 2) continue;  // filled by a run queued earlier
    int l = x, r = x;
    while (l > 0 && (m[l - 1] & 1) != 0) --l;
    while (r + 1 < w && (m[r + 1] & 1) != 0) ++r;
    std::int16_t* d = depth.row(y);
    for (int k = l; k <= r; ++k) {
      m[k] = 2;
      d[k] = DepthImage::kInfinity;
    }
    set += r - l + 1;
    if (y > 0) seed_runs(y - 1, l, r);
    if (y + 1 < h) seed_runs(y + 1, l, r);
  }
  return set;
}

/// Convenience overload with a temporary workspace (allocates; not for a per-frame loop).
inline int detect_sky(DepthImage& depth, const cv::Mat& left, const SkyDetectorConfig& config = {},
                      const SkyHorizon* horizon = nullptr) {
  SkyDetectorWorkspace ws;
  return detect_sky(depth, left, config, ws, horizon);
}

}  // namespace depthavoid
