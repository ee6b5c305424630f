#pragma once
// remove_specks — speck removal by segmentation (paper §3.3.1, eq. 5, Fig. 6).
//
// Valid pixels (d ≥ 0) are segmented: two neighbouring valid pixels belong to one segment when
// |d1 − d2| < max_difference. Every segment smaller than min_segment_size pixels is set invalid.
// Done line by line from the top-left corner with label merging (union–find), as the paper
// describes, in O(pixels).
//
// Reference facts (tested): with Connectivity::kEight it equals a plain flood fill on any input;
// with Connectivity::kFour, max_difference = k + 1 and min_segment_size = s + 1 it equals
// cv::filterSpeckles(img, −16, s, k) on any image whose only negative value is −16.

#include <cstdint>
#include <cstdlib>
#include <vector>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"

namespace depthavoid {

/// Which neighbours are compared: the paper's eight, or four (as cv::filterSpeckles).
enum class Connectivity { kFour = 4, kEight = 8 };

/// Parameters of remove_specks. The paper gives no values; the defaults suit SGBM output at
/// 320×240 … 640×480 (docs/tuning.md).
struct SpeckFilterConfig {
  int max_difference = 32;      ///< raw d units (16 = 1 px of disparity); similar when |Δd| < this
  int min_segment_size = 100;   ///< px; segments with fewer pixels become invalid
  Connectivity connectivity = Connectivity::kEight;

  void validate() const {
    detail::require_in_range("SpeckFilterConfig.max_difference", max_difference, 0, 32768,
                             " (raw d units)");
    detail::require_in_range("SpeckFilterConfig.min_segment_size", min_segment_size, 0, 1 << 28,
                             " px");
    if (connectivity != Connectivity::kFour && connectivity != Connectivity::kEight) {
      detail::fail("SpeckFilterConfig.connectivity = ", static_cast<int>(connectivity),
                   " must be 4 or 8");
    }
  }
};

/// Scratch memory of remove_specks, reused between frames: after the first frame of a size,
/// further frames of that size (or smaller) allocate nothing. Not shareable between threads.
class SpeckFilterWorkspace {
 public:
  void reserve(int width, int height) {
    const size_t n = static_cast<size_t>(width) * static_cast<size_t>(height);
    if (labels_.size() < n) labels_.resize(n);
    if (parent_.size() < n) {
      parent_.resize(n);
      count_.resize(n);
      remove_.resize(n);
    }
  }

 private:
  template <Connectivity C>
  friend int remove_specks_impl(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&);
  std::vector<std::int32_t> labels_;  // provisional label per pixel, −1 for invalid
  std::vector<std::int32_t> parent_;  // union–find forest over provisional labels; parent ≤ label
  std::vector<std::int32_t> count_;   // pixels per provisional label, then per root
  std::vector<std::uint8_t> remove_;  // per provisional label: its segment is a speck
};

namespace detail {

inline std::int32_t find_root(std::int32_t* parent, std::int32_t a) {
  while (parent[a] != a) {
    parent[a] = parent[parent[a]];  // path halving
    a = parent[a];
  }
  return a;
}

// Joins the sets of a and b; the smaller label becomes the root, so parent[i] ≤ i always holds.
inline std::int32_t merge(std::int32_t* parent, std::int32_t a, std::int32_t b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a < b) {
    parent[b] = a;
    return a;
  }
  parent[a] = b;
  return b;
}

}  // namespace detail

template <Connectivity C>
int remove_specks_impl(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& ws) {
  const int w = depth.width();
  const int h = depth.height();
  ws.reserve(w, h);
  std::int32_t* labels = ws.labels_.data();
  std::int32_t* parent = ws.parent_.data();
  std::int32_t* count = ws.count_.data();
  const int k = config.max_difference;
  std::int32_t next = 0;

  auto similar = [k](int a, int b) { return b >= 0 && std::abs(a - b) < k; };
  // Pass 1: provisional labels, line by line (Fig. 6). A pixel takes the label of the first
  // similar earlier neighbour and merges the labels of the others.
  for (int y = 0; y < h; ++y) {
    const std::int16_t* d = depth.row(y);
    const std::int16_t* up = y > 0 ? depth.row(y - 1) : nullptr;
    std::int32_t* lab = labels + static_cast<size_t>(y) * w;
    const std::int32_t* lab_up = y > 0 ? lab - w : nullptr;
    for (int x = 0; x < w; ++x) {
      const int v = d[x];
      if (v < 0) {
        lab[x] = -1;
        continue;
      }
      std::int32_t l = -1;
      auto join = [&](std::int32_t m) {
        if (l < 0) {
          l = m;
        } else if (l != m) {
          l = detail::merge(parent, l, m);
        }
      };
      if (x > 0 && similar(v, d[x - 1])) l = lab[x - 1];
      // A neighbour that already carries this pixel's label cannot change anything, so its
      // label is compared before its disparity (most neighbours inside a segment are such).
      // An invalid neighbour has label −1 and is skipped too once the pixel has a label.
      if (up != nullptr) {
        if (C == Connectivity::kEight && x > 0 && lab_up[x - 1] != l && similar(v, up[x - 1])) join(lab_up[x - 1]);
        if (lab_up[x] != l && similar(v, up[x])) join(lab_up[x]);
        if (C == Connectivity::kEight && x + 1 < w && lab_up[x + 1] != l && similar(v, up[x + 1])) {
          join(lab_up[x + 1]);
        }
      }
      if (l < 0) {
        l = next++;
        parent[l] = l;
        count[l] = 0;
      }
      lab[x] = l;
      ++count[l];
    }
  }
  // Flatten: parent[i] ≤ i, so one ascending sweep makes every entry point at its root; sum the
  // provisional counts into their roots (roots never send, so the order is irrelevant).
  for (std::int32_t i = 0; i < next; ++i) {
    parent[i] = parent[parent[i]];
    if (parent[i] != i) count[parent[i]] += count[i];
  }
  std::uint8_t* remove = ws.remove_.data();
  const std::int32_t min_size = config.min_segment_size;
  for (std::int32_t i = 0; i < next; ++i) remove[i] = count[parent[i]] < min_size ? 1 : 0;
  // Pass 2: invalidate the specks.
  int removed = 0;
  for (int y = 0; y < h; ++y) {
    std::int16_t* d = depth.row(y);
    const std::int32_t* lab = labels + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      if (lab[x] >= 0 && remove[lab[x]]) {
        d[x] = DepthImage::kInvalid;
        ++removed;
      }
    }
  }
  return removed;
}

/// Removes specks in place; returns the number of pixels set invalid. Throws Error for a bad
/// config or a depth image that is not CV_16SC1.
inline int remove_specks(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& workspace) {
  config.validate();
  DepthImage::check_raw(depth.mat(), "remove_specks: depth");
  return config.connectivity == Connectivity::kEight
             ? remove_specks_impl<Connectivity::kEight>(depth, config, workspace)
             : remove_specks_impl<Connectivity::kFour>(depth, config, workspace);
}

/// Convenience overload with a temporary workspace (allocates; not for a per-frame loop).
inline int remove_specks(DepthImage& depth, const SpeckFilterConfig& config = {}) {
  SpeckFilterWorkspace workspace;
  return remove_specks(depth, config, workspace);
}

}  // namespace depthavoid
