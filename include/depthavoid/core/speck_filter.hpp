#pragma once
// remove_specks — speck removal by segmentation (paper §3.3.1, eq. 5, Fig. 6).
//
// Valid pixels (d ≥ 0) are segmented: two neighbouring valid pixels belong to one segment when
// |d1 − d2| < max_difference. Every segment smaller than min_segment_size pixels is set invalid.
// Done line by line from the top-left corner with label merging (union–find), as the paper
// describes, in O(pixels), but labelling runs instead of pixels: a run is a maximal horizontal
// sequence of valid pixels each similar to its left neighbour, so it lies in one segment. A run
// is joined to each overlapping run of the row above (columns within ±1 for kEight, equal for
// kFour) that is not yet in its segment and has a similar neighbouring pixel pair with it. Run
// lengths are summed into the roots; pass 2 overwrites the runs of the specks.
//
// Reference facts (tested): with Connectivity::kEight it equals a plain flood fill on any input;
// with Connectivity::kFour, max_difference = k + 1 and min_segment_size = s + 1 it equals
// cv::filterSpeckles(img, −16, s, k) on any image whose only negative value is −16.

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <utility>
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
    const size_t w = static_cast<size_t>(width);
    const size_t h = static_cast<size_t>(height);
    const size_t n = w * h;
    if (state_.size() < w + kPad) state_.resize(w + kPad);
    if (row_first_.size() < h + 1) row_first_.resize(h + 1);
    if (parent_.size() < n) {
      first_.resize(n);
      last_.resize(n);
      parent_.resize(n);
    }
  }

 private:
  template <Connectivity C>
  friend int remove_specks_impl(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&);
  static constexpr size_t kPad = 8;  // state_ is read 8 bytes at a time, up to index width + 7
  // A run is a maximal horizontal sequence of valid pixels in which each pixel is similar to its
  // left neighbour; runs are numbered in raster order and are the elements of the union–find.
  std::vector<std::uint8_t> state_;       // per pixel of the current row: 0 invalid, 1 starts a
                                          // run, 2 continues the run of its left neighbour; + 4
                                          // when it may join a run of the row above
  std::vector<std::int32_t> row_first_;   // index of the first run of each row, then the total
  std::vector<std::int32_t> first_;       // per run: first column
  std::vector<std::int32_t> last_;        // per run: last column (inclusive)
  std::vector<std::int32_t> parent_;      // per run: parent (< run) or, at a root, −(pixels of
                                          // the segment)
};

namespace detail {

/// Root of run a; parent[i] < 0 marks a root. Path halving keeps the trees flat.
inline std::int32_t find_root(std::int32_t* parent, std::int32_t a) {
  while (parent[a] >= 0) {
    const std::int32_t p = parent[a];
    if (parent[p] < 0) return p;
    parent[a] = parent[p];
    a = parent[p];
  }
  return a;
}

/// Joins two different roots: the smaller index becomes the root (so parent[i] < i always
/// holds) and takes the size of both.
inline std::int32_t unite_roots(std::int32_t* parent, std::int32_t a, std::int32_t b) {
  if (b < a) std::swap(a, b);
  parent[a] += parent[b];
  parent[b] = a;
  return a;
}

/// Index of the first byte ≥ from that is not 0 (an invalid pixel); state[] must hold a nonzero
/// byte at or after `from`, and be readable 8 bytes past it.
inline int skip_invalid(const std::uint8_t* state, int from) {
  std::uint64_t word;
  std::memcpy(&word, state + from, sizeof word);
  while (word == 0) {
    from += 8;
    std::memcpy(&word, state + from, sizeof word);
  }
  while (state[from] == 0) ++from;
  return from;
}

/// Index of the first byte ≥ from that does not continue a run (low two bits ≠ 2); ORs the
/// bytes it passes into `seen`. Same requirements as skip_invalid.
inline int skip_run(const std::uint8_t* state, int from, std::uint8_t& seen) {
  constexpr std::uint64_t kLow = 0x0303030303030303ull;
  constexpr std::uint64_t kTwo = 0x0202020202020202ull;
  std::uint64_t word;
  std::uint64_t acc = 0;
  std::memcpy(&word, state + from, sizeof word);
  while ((word & kLow) == kTwo) {
    acc |= word;
    from += 8;
    std::memcpy(&word, state + from, sizeof word);
  }
  if (acc != 0) {
    acc |= acc >> 32;
    acc |= acc >> 16;
    acc |= acc >> 8;
    seen = static_cast<std::uint8_t>(seen | (acc & 0xFF));
  }
  while ((state[from] & 3) == 2) seen = static_cast<std::uint8_t>(seen | state[from++]);
  return from;
}

/// Whether some pixel of row d in [a, b] and some pixel of row up in [c, e] are neighbours
/// (columns equal, or for kEight within ±1) with |Δd| ≤ km1. Both ranges hold valid pixels only.
template <Connectivity C>
inline bool runs_touch(const std::int16_t* d, int a, int b, const std::int16_t* up, int c, int e,
                       int km1) {
  auto similar = [km1](int u, int v) { return std::abs(u - v) <= km1; };
  if (C == Connectivity::kFour) {
    const int hi = std::min(b, e);
    for (int x = std::max(a, c); x <= hi; ++x) {
      if (similar(d[x], up[x])) return true;
    }
    return false;
  } else {
    // Column pairs (x, x') with |x − x'| ≤ 1, x in [a, b], x' in [c, e]: vertical ones first
    // (the likely ones), then the diagonals.
    const int lo = std::max(a, c);
    const int hi = std::min(b, e);
    for (int x = lo; x <= hi; ++x) {
      if (similar(d[x], up[x])) return true;
    }
    // x' = x − 1: x in [max(a, c + 1), min(b, e + 1)].
    const int hl = std::min(b, e + 1);
    for (int x = std::max(a, c + 1); x <= hl; ++x) {
      if (similar(d[x], up[x - 1])) return true;
    }
    // x' = x + 1: x in [max(a, c − 1), min(b, e − 1)].
    const int hr = std::min(b, e - 1);
    for (int x = std::max(a, c - 1); x <= hr; ++x) {
      if (similar(d[x], up[x + 1])) return true;
    }
    return false;
  }
}

}  // namespace detail

template <Connectivity C>
int remove_specks_impl(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& ws) {
  const int w = depth.width();
  const int h = depth.height();
  ws.reserve(w, h);
  std::uint8_t* state = ws.state_.data();
  std::int32_t* row_first = ws.row_first_.data();
  std::int32_t* first = ws.first_.data();
  std::int32_t* last = ws.last_.data();
  std::int32_t* parent = ws.parent_.data();
  // Similar: |Δd| < max_difference, i.e. |Δd| ≤ km1 (km1 = −1 … 32767; fits int16).
  const int km1 = config.max_difference - 1;
  const std::int16_t km1_16 = static_cast<std::int16_t>(km1);
  // Sentinels after the row: not 0 and not 2, so both byte scans stop at column w.
  std::memset(state + w, 1, SpeckFilterWorkspace::kPad);
  // How far a run of the row above may lie left/right of a run and still touch it.
  constexpr int reach = C == Connectivity::kEight ? 1 : 0;
  constexpr int kContact = 4;  // state bit: similar to a pixel of the row above

  std::int32_t n = 0;  // runs so far
  // Pass 1: runs, row by row; each run is joined to the overlapping runs of the row above that
  // have a similar neighbouring pixel pair and are not yet in its segment.
  for (int y = 0; y < h; ++y) {
    const std::int16_t* d = depth.row(y);
    const std::int16_t* up = y > 0 ? depth.row(y - 1) : nullptr;
    // Per pixel: 0 invalid, else 1, plus 1 when similar to its left neighbour, plus kContact
    // when similar to a neighbour above (up-left, up, up-right for kEight; up for kFour). For
    // two valid (≥ 0) values the difference fits int16, so the vectorisable 16-bit arithmetic
    // is exact where it counts; an invalid neighbour never passes the (v ≥ 0) test.
    // (Branch-free integer arithmetic, so that the loops below vectorise.)
    auto sim = [km1_16](std::int16_t a, std::int16_t b) -> int {
      const std::int16_t diff = static_cast<std::int16_t>(a - b);
      const std::int16_t neg = static_cast<std::int16_t>(b - a);
      return static_cast<int>(b >= 0) & static_cast<int>(std::max(diff, neg) <= km1_16);
    };
    auto code = [](std::int16_t a, int link, int contact) {
      return static_cast<std::uint8_t>(static_cast<int>(a >= 0) * (1 + link + kContact * contact));
    };
    // The contact bits only let runs without any similar pixel above skip the search for joins;
    // they cost more than they save unless runs are short, so they are computed only after a
    // row whose runs averaged fewer than 8 columns (noise). Otherwise the bit is set on every
    // valid pixel of rows after the first (0 on the first row: nothing above).
    const bool short_runs_above = y > 0 && (n - row_first[y - 1]) * 8 > w;
    if (!short_runs_above) {
      const int contact = y > 0 ? 1 : 0;
      state[0] = code(d[0], 0, contact);
      for (int x = 1; x < w; ++x) {
        state[x] = code(d[x], sim(d[x], d[x - 1]), contact);
      }
    } else if (C == Connectivity::kFour || w == 1) {
      state[0] = code(d[0], 0, sim(d[0], up[0]));
      for (int x = 1; x < w; ++x) {
        state[x] = code(d[x], sim(d[x], d[x - 1]), sim(d[x], up[x]));
      }
    } else {
      state[0] = code(d[0], 0, sim(d[0], up[0]) | sim(d[0], up[1]));
      for (int x = 1; x < w - 1; ++x) {
        const std::int16_t a = d[x];
        state[x] = code(a, sim(a, d[x - 1]), sim(a, up[x - 1]) | sim(a, up[x]) | sim(a, up[x + 1]));
      }
      const int x = w - 1;
      state[x] = code(d[x], sim(d[x], d[x - 1]), sim(d[x], up[x - 1]) | sim(d[x], up[x]));
    }
    row_first[y] = n;
    std::int32_t q = y > 0 ? row_first[y - 1] : 0;  // first run above that may still touch
    const std::int32_t q_end = n;
    int x = 0;
    for (;;) {
      x = detail::skip_invalid(state, x);
      if (x >= w) break;
      const int a = x;
      std::uint8_t seen = state[a];
      x = detail::skip_run(state, x + 1, seen);
      const int b = x - 1;
      const std::int32_t r = n++;
      first[r] = a;
      last[r] = b;
      parent[r] = -(b - a + 1);
      if ((seen & kContact) == 0) continue;  // no pixel of the run is similar to one above
      while (q < q_end && last[q] + reach < a) ++q;
      std::int32_t root = r;
      for (std::int32_t k = q; k < q_end && first[k] <= b + reach; ++k) {
        const std::int32_t rk = detail::find_root(parent, k);
        if (rk == root) continue;
        if (detail::runs_touch<C>(d, a, b, up, first[k], last[k], km1)) {
          root = detail::unite_roots(parent, root, rk);
        }
      }
    }
  }
  row_first[h] = n;
  // Flatten: parent[i] < i, so one ascending sweep makes every run point at its root.
  for (std::int32_t i = 0; i < n; ++i) {
    const std::int32_t p = parent[i];
    if (p >= 0 && parent[p] >= 0) parent[i] = parent[p];
  }
  // Pass 2: invalidate the runs of the specks.
  const std::int32_t min_size = config.min_segment_size;
  int removed = 0;
  for (int y = 0; y < h; ++y) {
    std::int16_t* d = depth.row(y);
    for (std::int32_t r = row_first[y]; r < row_first[y + 1]; ++r) {
      const std::int32_t root = parent[r] < 0 ? r : parent[r];
      if (-parent[root] < min_size) {
        std::fill(d + first[r], d + last[r] + 1, DepthImage::kInvalid);
        removed += last[r] - first[r] + 1;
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
