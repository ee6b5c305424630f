#pragma once
// Quadtree search for dark regions (paper §4.3.1, Fig. 10).
//
// Between max_level and min_level of the disparity pyramid, a cell is dark when all its valid
// points are farther than the decision distance τ: its largest d is 0 (sky, infinitely far), or
// positive with depth Z(d) > τ. A cell holding only invalid pixels is not dark (no evidence).
// A dark cell's descendants are not visited; a non-dark cell is split down to min_level. Every
// dark cell gives one candidate, the centre of the square it covers (clamped into the image).

#include <algorithm>
#include <cstdint>
#include <vector>

#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/selectors/candidate.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

struct QuadtreeConfig {
  int max_level = 5;  ///< pyramid level where the search starts (cells of 2^max_level px)
  int min_level = 2;  ///< finest level searched; bounds the number of candidates

  void validate(int pyramid_top_level) const {
    detail::require_in_range("QuadtreeConfig.max_level", max_level, 0, pyramid_top_level);
    detail::require_in_range("QuadtreeConfig.min_level", min_level, 0, max_level);
  }
};

/// True when a cell of largest value d lies entirely beyond τ (§4.3.1).
inline bool is_dark(std::int16_t d, const StereoGeometry& g, double decision_distance_m) {
  if (d < 0) return false;
  if (d == 0) return true;
  return g.depth_from_disparity(DepthImage::disparity_px(d)) > decision_distance_m;
}

/// The largest raw value d ≥ 0 with is_dark(d): is_dark holds exactly for 0 ≤ d ≤ dark_limit
/// (the depth of d falls as d grows, and +inf where d/16 + doffs ≤ 0 lies below the rest), so a
/// search compares integers instead of dividing per cell. Found by bisection on is_dark itself.
inline std::int16_t dark_limit(const StereoGeometry& g, double decision_distance_m) {
  constexpr int kMax = 32767;
  if (is_dark(static_cast<std::int16_t>(kMax), g, decision_distance_m)) return static_cast<std::int16_t>(kMax);
  int lo = 0, hi = kMax;  // is_dark(lo), !is_dark(hi)
  while (hi - lo > 1) {
    const int mid = lo + (hi - lo) / 2;
    (is_dark(static_cast<std::int16_t>(mid), g, decision_distance_m) ? lo : hi) = mid;
  }
  return static_cast<std::int16_t>(lo);
}

/// The most candidates quadtree_candidates can give for this pyramid and config (every cell of
/// min_level): reserve this much once to search without allocating.
inline size_t max_quadtree_candidates(const DisparityPyramid& pyramid, const QuadtreeConfig& config) {
  return static_cast<size_t>(pyramid.width(config.min_level)) * static_cast<size_t>(pyramid.height(config.min_level));
}

/// Appends the dark cells' centres to `out` (cleared first). Allocates only when `out` has less
/// capacity than max_quadtree_candidates().
inline void quadtree_candidates(const DisparityPyramid& pyramid, const StereoGeometry& g, double decision_distance_m,
                                const QuadtreeConfig& config, std::vector<Candidate>& out) {
  config.validate(pyramid.top_level());
  out.clear();
  const double max_x = pyramid.image_width() - 1, max_y = pyramid.image_height() - 1;
  const std::int16_t dark = dark_limit(g, decision_distance_m);
  // Depth-first over the quadtree, with an explicit fixed-size stack (≤ 3 per level + 4).
  struct Cell {
    int level, i, j;
  };
  Cell stack[4 * (DisparityPyramid::kMaxTopLevel + 1) + 4];
  for (int j = 0; j < pyramid.height(config.max_level); ++j) {
    for (int i = 0; i < pyramid.width(config.max_level); ++i) {
      int size = 0;
      stack[size++] = {config.max_level, i, j};
      while (size > 0) {
        const Cell c = stack[--size];
        const std::int16_t d = pyramid.at(c.level, c.i, c.j);
        if (d < 0) continue;  // only invalid (or padding) below: no candidate, nothing to find
        if (d <= dark) {      // is_dark(d, g, decision_distance_m)
          const double side = static_cast<double>(1 << c.level);
          const double cx = std::min(c.i * side + 0.5 * (side - 1.0), max_x);
          const double cy = std::min(c.j * side + 0.5 * (side - 1.0), max_y);
          out.push_back({cx, cy, c.level});
          continue;
        }
        if (c.level == config.min_level) continue;
        // Children pushed in reverse so they pop in row-major order.
        for (int k = 3; k >= 0; --k) stack[size++] = {c.level - 1, 2 * c.i + (k & 1), 2 * c.j + (k >> 1)};
      }
    }
  }
}

}  // namespace depthavoid
