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
// Runs pay off when they are long (SGBM output: ~75 px on average); when they are short (noise,
// thin stripes, many small dissimilar segments) labelling pixels directly is up to 2× faster.
// So both are kept and each frame picks one from a cheap, vectorised count of the run starts
// and of the dissimilar vertical pairs on 16 sampled rows (detail::choose_speck_path). Both give
// exactly the same output, so the choice never changes the result, only the time.
//
// Reference facts (tested): with Connectivity::kEight it equals a plain flood fill on any input;
// with Connectivity::kFour, max_difference = k + 1 and min_segment_size = s + 1 it equals
// cv::filterSpeckles(img, −16, s, k) on any image whose only negative value is −16.
//
// That is the paper's rule (SpeckRule::kPaper). It removes every segment below the pixel count at
// every depth, real obstacles too: 9×9 px is 0.09 m at 5 m but 0.5 m at 29 m (640×480), and a
// noisy pole whose disparity alternates from row to row is cut into segments of one row.
// SpeckRule::kObstacleSize (not the default yet: it keeps SGBM's far specks too, see the
// SpeckFilterConfig::rule) takes back what the paper's rule removed where it may be an
// obstacle: the removed pixels are grouped into clusters (removed pixels within 2 px of each other,
// Chebyshev, with |Δd| < max_difference: a pole of alternating disparity is two clusters, one per
// disparity), and a cluster is restored when it holds min_segment_size pixels or when its metric
// extent — the larger side of its bounding box (px) × Z / f at its farthest disparity, i.e.
// size_px · b / (δ + doffs) — is at least min_obstacle_size_m. What still goes are clusters smaller
// than both bounds: an isolated 1–3 px speck of near disparity (3 px at 2 m are 1.2 cm at f = 512
// px). An obstacle smaller than min_obstacle_size_m in both directions and of fewer than
// min_segment_size pixels can still be removed: that is the bound a user chooses.

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <vector>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// Which neighbours are compared: the paper's eight, or four (as cv::filterSpeckles).
enum class Connectivity { kFour = 4, kEight = 8 };

/// kPaper (the default): every segment below min_segment_size pixels goes (§3.3.1).
/// kObstacleSize: of those, the clusters that may be an obstacle of min_obstacle_size_m are kept
/// (see the top of the file); needs the StereoGeometry.
enum class SpeckRule { kPaper, kObstacleSize };
const char* to_string(SpeckRule rule);

/// Parameters of remove_specks. The paper gives no values; the defaults suit SGBM output at
/// 320×240 … 640×480 (docs/tuning.md).
struct SpeckFilterConfig {
  /// Largest min_obstacle_size_m (m).
  static constexpr double kMaxObstacleSizeM = 100.0;
  /// ObstacleAvoider runs the filter (remove_specks itself does not read this).
  bool enabled = true;
  int max_difference = 32;     ///< raw d units (16 = 1 px of disparity); similar when |Δd| < this
  int min_segment_size = 100;  ///< px; segments with fewer pixels become invalid
  Connectivity connectivity = Connectivity::kEight;
  /// See SpeckRule. kPaper (the paper's filter) is the default: kObstacleSize keeps real
  /// obstacles the paper's filter erases, but also SGBM's far specks, which make the simulator's
  /// SGBM flights hover and the development pairs' false free corridors rise (docs/tuning.md).
  SpeckRule rule = SpeckRule::kPaper;
  /// m, kObstacleSize: a removed cluster whose extent at its depth (size_px · Z / f) is at least
  /// this is kept; (0, kMaxObstacleSizeM].
  double min_obstacle_size_m = 0.05;
  /// px, kObstacleSize: a removed cluster is kept for its metric size only when it holds at least
  /// this many pixels (fewer are the matcher's noise at any depth: 1 px is 5 cm at 13 m at
  /// f = 256 px); 1 … 2^28.
  int min_obstacle_pixels = 4;

  void validate() const {
    detail::require_in_range("SpeckFilterConfig.max_difference", max_difference, 0, 32768, " (raw d units)");
    detail::require_in_range("SpeckFilterConfig.min_segment_size", min_segment_size, 0, 1 << 28, " px");
    if (connectivity != Connectivity::kFour && connectivity != Connectivity::kEight) {
      detail::fail("SpeckFilterConfig.connectivity = ", static_cast<int>(connectivity), " must be 4 or 8");
    }
    if (rule != SpeckRule::kPaper && rule != SpeckRule::kObstacleSize) {
      detail::fail("SpeckFilterConfig.rule = ", static_cast<int>(rule), " is not a SpeckRule");
    }
    if (!(min_obstacle_size_m > 0.0 && min_obstacle_size_m <= kMaxObstacleSizeM)) {
      detail::fail("SpeckFilterConfig.min_obstacle_size_m = ", min_obstacle_size_m, " m is out of range (0 m, ",
                   kMaxObstacleSizeM, " m]");
    }
    detail::require_in_range("SpeckFilterConfig.min_obstacle_pixels", min_obstacle_pixels, 1, 1 << 28, " px");
  }
};

class SpeckFilterWorkspace;

namespace detail {
template <Connectivity C>
int remove_specks_runs(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&);
template <Connectivity C>
int remove_specks_pixels(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&);
int remove_specks_obstacle_size(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&, const StereoGeometry&);
}  // namespace detail

/// Scratch memory of remove_specks, reused between frames: after the first frame of a size,
/// further frames of that size (or smaller) allocate nothing. Not shareable between threads.
class SpeckFilterWorkspace {
 public:
  /// Sizes everything both rules need for width × height (SpeckRule::kObstacleSize: the input's
  /// copy and the clusters too, 30 bytes per pixel more than the paper's rule).
  void reserve(int width, int height) {
    reserve_paper(width, height);
    const size_t n = static_cast<size_t>(width) * static_cast<size_t>(height);
    if (original_.size() < n) original_.resize(n);
    if (clusters_.size() < n) clusters_.resize(n);
  }
  /// Sizes what SpeckRule::kPaper needs only.
  void reserve_paper(int width, int height) {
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
  friend int detail::remove_specks_runs(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&);
  template <Connectivity C>
  friend int detail::remove_specks_pixels(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&);
  friend int detail::remove_specks_obstacle_size(DepthImage&, const SpeckFilterConfig&, SpeckFilterWorkspace&,
                                                 const StereoGeometry&);
  struct Cluster {
    std::int32_t parent;  // union–find: parent ≤ index
    std::int32_t count;   // pixels (at the root, after the sweep)
    std::int32_t x0, x1, y0, y1;
    std::int32_t d_min;  // raw d, the farthest pixel
  };
  static constexpr size_t kPad = 8;  // state_ is read 8 bytes at a time, up to index width + 7
  // A run is a maximal horizontal sequence of valid pixels in which each pixel is similar to its
  // left neighbour; runs are numbered in raster order and are the elements of the union–find.
  std::vector<std::uint8_t> state_;      // per pixel of the current row: 0 invalid, 1 starts a
                                         // run, 2 continues the run of its left neighbour; + 4
                                         // when it may join a run of the row above
  std::vector<std::int32_t> row_first_;  // index of the first run of each row, then the total
  std::vector<std::int32_t> first_;      // per run: first column (per-pixel path: the
                                         // provisional label of each pixel, −1 invalid)
  std::vector<std::int32_t> last_;       // per run: last column, inclusive (per-pixel path:
                                         // pixels per label, then per label 1 = speck)
  std::vector<std::int32_t> parent_;     // per run: parent (< run) or, at a root, −(pixels of
                                         // the segment) (per-pixel path: parent ≤ label)
  std::vector<std::int16_t> original_;   // kObstacleSize: the input, before the paper's rule
  std::vector<Cluster> clusters_;        // kObstacleSize: the clusters of removed pixels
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
inline bool runs_touch(const std::int16_t* d, int a, int b, const std::int16_t* up, int c, int e, int km1) {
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

/// The run labelling (see the top of the file); fastest when runs are long.
template <Connectivity C>
int remove_specks_runs(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& ws) {
  const int w = depth.width();
  const int h = depth.height();
  ws.reserve_paper(w, h);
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

/// The per-pixel labelling: every valid pixel takes the label of the first similar earlier
/// neighbour and merges the labels of the others (Fig. 6). Fastest when runs are short.
template <Connectivity C>
int remove_specks_pixels(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& ws) {
  const int w = depth.width();
  const int h = depth.height();
  ws.reserve_paper(w, h);
  std::int32_t* labels = ws.first_.data();
  std::int32_t* count = ws.last_.data();
  std::int32_t* parent = ws.parent_.data();
  const int k = config.max_difference;
  std::int32_t next = 0;

  auto similar = [k](int a, int b) { return b >= 0 && std::abs(a - b) < k; };
  auto find = [parent](std::int32_t a) {
    while (parent[a] != a) {
      parent[a] = parent[parent[a]];  // path halving
      a = parent[a];
    }
    return a;
  };
  // Joins the sets of a and b; the smaller label becomes the root, so parent[i] ≤ i.
  auto merge = [parent, &find](std::int32_t a, std::int32_t b) {
    a = find(a);
    b = find(b);
    if (a < b) {
      parent[b] = a;
      return a;
    }
    parent[a] = b;
    return b;
  };
  for (int y = 0; y < h; ++y) {
    const std::int16_t* d = depth.row(y);
    const std::int16_t* up = y > 0 ? depth.row(y - 1) : nullptr;
    std::int32_t* lab = labels + static_cast<size_t>(y) * static_cast<size_t>(w);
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
          l = merge(l, m);
        }
      };
      if (x > 0 && similar(v, d[x - 1])) l = lab[x - 1];
      // A neighbour that already carries this pixel's label cannot change anything, so its
      // label is compared before its disparity (most neighbours inside a segment are such).
      // An invalid neighbour has label −1 and is skipped too once the pixel has a label.
      if (up != nullptr) {
        if (C == Connectivity::kEight && x > 0 && lab_up[x - 1] != l && similar(v, up[x - 1])) {
          join(lab_up[x - 1]);
        }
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
  // count[i] becomes "label i is in a speck": descending, so that a root (parent[i] ≤ i) is
  // overwritten only after every label of its segment has read its size.
  const std::int32_t min_size = config.min_segment_size;
  for (std::int32_t i = next - 1; i >= 0; --i) count[i] = count[parent[i]] < min_size ? 1 : 0;
  // Pass 2: invalidate the specks.
  int removed = 0;
  for (int y = 0; y < h; ++y) {
    std::int16_t* d = depth.row(y);
    const std::int32_t* lab = labels + static_cast<size_t>(y) * static_cast<size_t>(w);
    for (int x = 0; x < w; ++x) {
      if (lab[x] >= 0 && count[lab[x]] != 0) {
        d[x] = DepthImage::kInvalid;
        ++removed;
      }
    }
  }
  return removed;
}

/// Which labelling remove_specks uses; kAuto (the public functions) picks one per frame.
enum class SpeckPath { kAuto, kRuns, kPixels };

/// The path kAuto takes for this image, from counts on up to 16 evenly spaced rows (one
/// vectorised pass over them): valid pixels, run starts (valid pixels not similar to their left
/// neighbour) and broken pixels (valid, above them a valid pixel that is not similar). The run
/// path costs about 6 pixel steps per run plus about one per broken pixel more than the pixel
/// path does (its joins scan the whole overlap of two dissimilar runs): measured on combs,
/// noise, random runs and SGBM output. Only the time depends on the choice, never the output.
inline SpeckPath choose_speck_path(const DepthImage& depth, int max_difference) {
  constexpr int kSampleRows = 16;
  constexpr std::int64_t kRunCost = 6;
  const int w = depth.width();
  const int h = depth.height();
  if (w <= 0 || h <= 0) return SpeckPath::kRuns;
  const int rows = std::min(h, kSampleRows);
  const std::int16_t km1 = static_cast<std::int16_t>(max_difference - 1);
  // Whether b is valid and similar to a (a valid); as in remove_specks_runs, exact where it counts.
  auto sim = [km1](std::int16_t a, std::int16_t b) -> int {
    const std::int16_t diff = static_cast<std::int16_t>(a - b);
    const std::int16_t neg = static_cast<std::int16_t>(b - a);
    return static_cast<int>(b >= 0) & static_cast<int>(std::max(diff, neg) <= km1);
  };
  std::int64_t valid = 0;
  std::int64_t starts = 0;
  std::int64_t broken = 0;
  for (int i = 0; i < rows; ++i) {
    const int y = static_cast<int>((2 * i + 1) * static_cast<std::int64_t>(h) / (2 * rows));
    const std::int16_t* d = depth.row(y);
    int v = d[0] >= 0 ? 1 : 0;
    int s = v;
    for (int x = 1; x < w; ++x) {
      const int ok = static_cast<int>(d[x] >= 0);
      v += ok;
      s += ok & (sim(d[x], d[x - 1]) ^ 1);
    }
    if (y > 0) {
      const std::int16_t* up = depth.row(y - 1);
      int b = 0;
      for (int x = 0; x < w; ++x) {
        b += static_cast<int>(d[x] >= 0) & static_cast<int>(up[x] >= 0) & (sim(d[x], up[x]) ^ 1);
      }
      broken += b;
    }
    valid += v;
    starts += s;
  }
  return kRunCost * starts + broken <= valid ? SpeckPath::kRuns : SpeckPath::kPixels;
}

/// remove_specks on a chosen path, without validating (tests force each path through this).
template <Connectivity C>
int remove_specks_path(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& ws, SpeckPath path) {
  if (path == SpeckPath::kAuto) path = choose_speck_path(depth, config.max_difference);
  return path == SpeckPath::kRuns ? remove_specks_runs<C>(depth, config, ws)
                                  : remove_specks_pixels<C>(depth, config, ws);
}

/// remove_specks with the labelling forced (kRuns, kPixels) or chosen (kAuto): for tests and
/// benchmarks. The output is the same whichever path runs.
inline int remove_specks_with(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& workspace,
                              SpeckPath path) {
  config.validate();
  DepthImage::check_raw(depth.mat(), "remove_specks: depth");
  return config.connectivity == Connectivity::kEight
             ? remove_specks_path<Connectivity::kEight>(depth, config, workspace, path)
             : remove_specks_path<Connectivity::kFour>(depth, config, workspace, path);
}

/// SpeckRule::kObstacleSize (validated): the paper's rule, then the clusters of removed pixels that
/// may be obstacles restored (the top of the file). Returns the pixels set invalid.
inline int remove_specks_obstacle_size(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& ws,
                                       const StereoGeometry& geometry) {
  const int w = depth.width();
  const int h = depth.height();
  ws.reserve(w, h);
  for (int y = 0; y < h; ++y) {
    std::memcpy(ws.original_.data() + static_cast<size_t>(y) * static_cast<size_t>(w), depth.row(y),
                static_cast<size_t>(w) * sizeof(std::int16_t));
  }
  const int removed = remove_specks_with(depth, config, ws, SpeckPath::kAuto);
  if (removed == 0) return 0;
  std::int32_t* label = ws.first_.data();  // per pixel: its cluster, −1 not removed
  SpeckFilterWorkspace::Cluster* cl = ws.clusters_.data();
  const std::int16_t* orig = ws.original_.data();
  const int k = config.max_difference;
  std::int32_t n = 0;
  auto find = [cl](std::int32_t a) {
    while (cl[a].parent != a) {
      cl[a].parent = cl[cl[a].parent].parent;  // path halving
      a = cl[a].parent;
    }
    return a;
  };
  // Pass 1: label the removed pixels (valid in the input, invalid now), joining each to the
  // earlier removed pixels within 2 px (Chebyshev) of similar disparity.
  for (int y = 0; y < h; ++y) {
    const std::int16_t* d = depth.row(y);
    const std::int16_t* o = orig + static_cast<size_t>(y) * static_cast<size_t>(w);
    std::int32_t* lab = label + static_cast<size_t>(y) * static_cast<size_t>(w);
    for (int x = 0; x < w; ++x) {
      if (o[x] < 0 || d[x] >= 0) {
        lab[x] = -1;
        continue;
      }
      const int v = o[x];
      std::int32_t l = -1;
      for (int dy = -2; dy <= 0; ++dy) {
        const int yy = y + dy;
        if (yy < 0) continue;
        const std::int16_t* oo = orig + static_cast<size_t>(yy) * static_cast<size_t>(w);
        const std::int32_t* ll = label + static_cast<size_t>(yy) * static_cast<size_t>(w);
        const int x_hi = dy == 0 ? x - 1 : std::min(w - 1, x + 2);
        for (int xx = std::max(0, x - 2); xx <= x_hi; ++xx) {
          if (ll[xx] < 0 || std::abs(v - oo[xx]) >= k) continue;
          std::int32_t m = find(ll[xx]);
          if (l < 0) {
            l = m;
          } else if (m != l) {
            // The smaller index becomes the root, so that parent ≤ index.
            if (m < l) std::swap(l, m);
            cl[m].parent = l;
          }
        }
      }
      if (l < 0) {
        l = n++;
        cl[l] = {l, 0, x, x, y, y, v};
      }
      lab[x] = l;
      SpeckFilterWorkspace::Cluster& c = cl[l];
      ++c.count;
      c.x0 = std::min(c.x0, x);
      c.x1 = std::max(c.x1, x);
      c.y1 = y;
      c.d_min = std::min(c.d_min, v);
    }
  }
  if (n == 0) return removed;
  // Merge each cluster's statistics into its root (ascending: parent ≤ index, so the root's own
  // parent pointer is final before any member reads it).
  for (std::int32_t i = 0; i < n; ++i) {
    const std::int32_t r = find(i);
    cl[i].parent = r;
    if (r == i) continue;
    SpeckFilterWorkspace::Cluster& root = cl[r];
    const SpeckFilterWorkspace::Cluster& c = cl[i];
    root.count += c.count;
    root.x0 = std::min(root.x0, c.x0);
    root.x1 = std::max(root.x1, c.x1);
    root.y0 = std::min(root.y0, c.y0);
    root.y1 = std::max(root.y1, c.y1);
    root.d_min = std::min(root.d_min, c.d_min);
  }
  // A root's count becomes 1 when the cluster is kept, 0 when it goes.
  const double b = geometry.baseline_m;
  const double doffs = geometry.doffs_px;
  for (std::int32_t i = 0; i < n; ++i) {
    SpeckFilterWorkspace::Cluster& c = cl[i];
    if (c.parent != i) continue;
    const double size_px = static_cast<double>(std::max(c.x1 - c.x0, c.y1 - c.y0) + 1);
    const double s = c.d_min / static_cast<double>(DepthImage::kSubpixel) + doffs;  // δ + doffs
    // extent = size_px · Z / f = size_px · b / (δ + doffs); at or beyond infinity: kept.
    const bool keep =
        c.count >= config.min_segment_size ||
        (c.count >= config.min_obstacle_pixels && (!(s > 0) || size_px * b >= config.min_obstacle_size_m * s));
    c.count = keep ? 1 : 0;
  }
  // Pass 2: restore the kept clusters.
  int restored = 0;
  for (int y = 0; y < h; ++y) {
    std::int16_t* d = depth.row(y);
    const std::int16_t* o = orig + static_cast<size_t>(y) * static_cast<size_t>(w);
    const std::int32_t* lab = label + static_cast<size_t>(y) * static_cast<size_t>(w);
    for (int x = 0; x < w; ++x) {
      if (lab[x] >= 0 && cl[cl[lab[x]].parent].count != 0) {
        d[x] = o[x];
        ++restored;
      }
    }
  }
  return removed - restored;
}

}  // namespace detail

inline const char* to_string(SpeckRule rule) {
  switch (rule) {
    case SpeckRule::kPaper: return "paper";
    case SpeckRule::kObstacleSize: return "obstacle_size";
  }
  return "unknown";
}

/// Removes specks in place by config.rule; returns the number of pixels set invalid. Throws Error
/// for a bad config or geometry, or a depth image that is not CV_16SC1. The geometry gives the
/// metric size of kObstacleSize (its baseline and doffs; the focal length cancels).
inline int remove_specks(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& workspace,
                         const StereoGeometry& geometry) {
  config.validate();
  DepthImage::check_raw(depth.mat(), "remove_specks: depth");
  if (config.rule == SpeckRule::kPaper) {
    return detail::remove_specks_with(depth, config, workspace, detail::SpeckPath::kAuto);
  }
  geometry.validate();
  return detail::remove_specks_obstacle_size(depth, config, workspace, geometry);
}

/// Removes specks in place without a geometry: SpeckRule::kPaper only (kObstacleSize, the
/// default, measures in metres: an Error names the way out). Returns the pixels set invalid.
inline int remove_specks(DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace& workspace) {
  if (config.rule != SpeckRule::kPaper) {
    config.validate();
    DepthImage::check_raw(depth.mat(), "remove_specks: depth");
    detail::fail("remove_specks: SpeckFilterConfig.rule = ", to_string(config.rule),
                 " measures segments in metres and needs the StereoGeometry (pass it, or set rule = "
                 "SpeckRule::kPaper for the paper's filter)");
  }
  return detail::remove_specks_with(depth, config, workspace, detail::SpeckPath::kAuto);
}

/// Convenience overloads with a temporary workspace (allocate; not for a per-frame loop).
inline int remove_specks(DepthImage& depth, const SpeckFilterConfig& config, const StereoGeometry& geometry) {
  SpeckFilterWorkspace workspace;
  return remove_specks(depth, config, workspace, geometry);
}
inline int remove_specks(DepthImage& depth, const SpeckFilterConfig& config) {
  SpeckFilterWorkspace workspace;
  return remove_specks(depth, config, workspace);
}

}  // namespace depthavoid
