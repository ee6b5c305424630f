#pragma once
// Searching near a previous target (paper §4.3.3, eq. 16–17, Fig. 11).
//
// Step 1: pixels whose offset (dx, dy) from the previous target is a multiple of d1 in both
// coordinates with dx² + dy² ≤ r1². Step 2 (only when step 1 found no free corridor): multiples of
// d2 with r1² < dx² + dy² ≤ r2². Fig. 11: d1 = 2, d2 = 4, r1 = 5, r2 = 19.

#include <algorithm>
#include <vector>

#include "depthavoid/core/error.hpp"
#include "depthavoid/core/selectors/candidate.hpp"

namespace depthavoid {

struct RingConfig {
  int step1_spacing_px = 2;       ///< d1 (px)
  int step2_spacing_px = 4;       ///< d2 (px)
  double step1_radius_px = 5.0;   ///< r1 (px)
  double step2_radius_px = 19.0;  ///< r2 (px)

  /// A step reaches at most this many spacings from the centre (⌊r/d⌋ ≤ 64): it looks at no
  /// more than (2·64 + 1)² = 16 641 grid points and keeps fewer (those within the circle), so a
  /// config cannot make the pattern, or the corridor tests of a frame, large. Fig. 11 reaches 2
  /// and 4.
  static constexpr int kMaxReach = 64;

  void validate() const {
    detail::require_in_range("RingConfig.step1_spacing_px", step1_spacing_px, 1, 1024, " px");
    detail::require_in_range("RingConfig.step2_spacing_px", step2_spacing_px, 1, 1024, " px");
    detail::require_in_range("RingConfig.step1_radius_px", step1_radius_px, 0.0, 4096.0, " px");
    detail::require_in_range("RingConfig.step2_radius_px", step2_radius_px, step1_radius_px, 4096.0, " px");
    require_reach("step1", step1_radius_px, step1_spacing_px);
    require_reach("step2", step2_radius_px, step2_spacing_px);
  }

 private:
  static void require_reach(const char* step, double radius_px, int spacing_px) {
    const int reach = static_cast<int>(radius_px) / spacing_px;  // radius in [0, 4096]: no overflow
    if (reach > kMaxReach) {
      detail::fail("RingConfig.", step, "_radius_px / ", step, "_spacing_px = ", radius_px, " / ", spacing_px,
                   " px reaches ", reach, " spacings from the centre; at most ", kMaxReach,
                   " (a larger spacing or a smaller radius)");
    }
  }
};

/// The offsets of one step, precomputed once per config (eq. 16 for step 1, eq. 17 for step 2),
/// sorted by distance from the centre.
class RingPattern {
 public:
  RingPattern() : RingPattern(RingConfig{}) {}
  explicit RingPattern(const RingConfig& config) : config_(config) {
    config.validate();
    fill(step1_, config.step1_spacing_px, -1.0, config.step1_radius_px);
    fill(step2_, config.step2_spacing_px, config.step1_radius_px, config.step2_radius_px);
  }

  const RingConfig& config() const { return config_; }
  /// Offsets (dx, dy) of step 1 or 2, as Candidates relative to (0, 0).
  const std::vector<Candidate>& offsets(int step) const { return step == 1 ? step1_ : step2_; }

  /// Candidates of `step` around (x, y) that fall on the image (pixel centres 0..w−1, 0..h−1),
  /// written to `out` (cleared first; allocates only when out has less capacity than the step).
  void candidates(int step, double x_px, double y_px, int width, int height, std::vector<Candidate>& out) const {
    out.clear();
    for (const Candidate& o : offsets(step)) {
      const double x = x_px + o.x_px, y = y_px + o.y_px;
      if (x >= -0.5 && y >= -0.5 && x < width - 0.5 && y < height - 0.5) out.push_back({x, y, step});
    }
  }

 private:
  // Multiples of `spacing` with inner² < dx² + dy² ≤ outer² (inner < 0: the centre included).
  static void fill(std::vector<Candidate>& out, int spacing, double inner, double outer) {
    const int reach = static_cast<int>(outer) / spacing * spacing;
    for (int dy = -reach; dy <= reach; dy += spacing) {
      for (int dx = -reach; dx <= reach; dx += spacing) {
        const double r2 = static_cast<double>(dx) * dx + static_cast<double>(dy) * dy;
        if (r2 <= outer * outer && (inner < 0 || r2 > inner * inner)) out.push_back({double(dx), double(dy), 0});
      }
    }
    std::stable_sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) {
      return a.x_px * a.x_px + a.y_px * a.y_px < b.x_px * b.x_px + b.y_px * b.y_px;
    });
  }

  RingConfig config_;
  std::vector<Candidate> step1_, step2_;
};

}  // namespace depthavoid
