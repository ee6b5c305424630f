// Tests of core/selectors/quadtree.hpp: the quadtree search for dark regions (paper §4.3.1,
// Fig. 10) against a direct, per-cell definition written here.
//
// Reference (independent of the library's depth-first descent and of DisparityPyramid): the
// value of a level-L cell (i, j) is the largest d of the depth-image pixels it covers,
// x in [i·2^L, i·2^L + 2^L − 1] ∩ [0, w − 1], y likewise (−16 when it covers none: padding).
// A cell is dark when d == 0, or d > 0 with b·f/(d/16 + doffs) > τ (d < 0 never). A level-L
// cell, L in [min_level, max_level], is a candidate iff
//   it is dark, AND
//   no ancestor at levels L+1..max_level is dark (a dark cell's descendants are not visited), AND
//   every ancestor has value ≥ 0 (a cell holding only invalid pixels is not split).
// (The last condition is implied by the cell being dark — an ancestor's value is the maximum over
// a superset — but it is the rule the search states, so the reference states it too.)
// The candidate is the centre of the square, i·2^L + (2^L − 1)/2, clamped to w − 1 (y: h − 1).

#include "depthavoid/core/selectors/quadtree.hpp"  // first: the header must compile on its own

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::Candidate;
using depthavoid::DepthImage;
using depthavoid::DisparityPyramid;
using depthavoid::Error;
using depthavoid::QuadtreeConfig;
using depthavoid::StereoGeometry;

constexpr double kPi = 3.14159265358979323846;
using Key = std::tuple<int, double, double>;  // (level, centre x, centre y)

using depthavoid::test::error_message;
using depthavoid::test::expect_error;

/// Largest d of the image pixels covered by level-`level` cell (i, j); −16 when none (padding).
int cell_value(const DepthImage& depth, int level, int i, int j) {
  const int side = 1 << level;
  const int x0 = i * side, y0 = j * side;
  const int x1 = std::min(x0 + side, depth.width()), y1 = std::min(y0 + side, depth.height());
  int best = DepthImage::kInvalid;
  bool any = false;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      best = any ? std::max(best, int(depth.at(x, y))) : int(depth.at(x, y));
      any = true;
    }
  return best;
}

/// §4.3.1's darkness written out: sky, or every valid point (the nearest one, d) beyond τ.
bool dark(int d, const StereoGeometry& g, double tau) {
  if (d < 0) return false;
  if (d == 0) return true;
  const double s = d / 16.0 + g.doffs_px;
  const double depth_m = s > 0 ? g.baseline_m * g.focal_px / s : std::numeric_limits<double>::infinity();
  return depth_m > tau;
}

std::set<Key> reference_candidates(const DepthImage& depth, const StereoGeometry& g, double tau, int min_level,
                                   int max_level) {
  std::set<Key> out;
  const int w = depth.width(), h = depth.height();
  for (int level = min_level; level <= max_level; ++level) {
    const int side = 1 << level;
    // Cells wholly in the padding have value −16: never candidates, so the image's cells suffice.
    const int nx = (w + side - 1) / side, ny = (h + side - 1) / side;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (!dark(cell_value(depth, level, i, j), g, tau)) continue;
        bool ok = true;
        for (int up = level + 1; up <= max_level && ok; ++up) {
          const int shift = up - level;
          const int v = cell_value(depth, up, i >> shift, j >> shift);
          if (dark(v, g, tau) || v < 0) ok = false;
        }
        if (!ok) continue;
        const double cx = std::min(i * side + (side - 1) / 2.0, w - 1.0);
        const double cy = std::min(j * side + (side - 1) / 2.0, h - 1.0);
        out.insert({level, cx, cy});
      }
    }
  }
  return out;
}

std::set<Key> library_candidates(const DisparityPyramid& pyramid, const StereoGeometry& g, double tau,
                                 const QuadtreeConfig& config, std::vector<Candidate>* raw = nullptr) {
  std::vector<Candidate> out;
  depthavoid::quadtree_candidates(pyramid, g, tau, config, out);
  std::set<Key> keys;
  for (const Candidate& c : out) keys.insert({c.level, c.x_px, c.y_px});
  EXPECT_EQ(keys.size(), out.size()) << "duplicate candidates";
  EXPECT_LE(out.size(), depthavoid::max_quadtree_candidates(pyramid, config));
  if (raw != nullptr) *raw = out;
  return keys;
}

StereoGeometry geometry_for(int w, int h, double doffs = 0.0) {
  StereoGeometry g = StereoGeometry::from_fov(w, h, 64.0 * kPi / 180.0, 0.30);
  g.doffs_px = doffs;
  return g;
}

/// d of depth Z for this geometry (rounded to the 1/16 px grid).
std::int16_t d_of_depth(const StereoGeometry& g, double depth_m) {
  return static_cast<std::int16_t>(std::lround(16.0 * g.disparity_from_depth(depth_m)));
}

// ---- dark_limit --------------------------------------------------------------------------------

// The search compares d with dark_limit() instead of computing a depth per cell: that is the
// same as §4.3.1's darkness for every raw value, on geometries with and without a disparity
// offset (a negative one makes the smallest d infinitely far), and for τ from all-dark to none.
TEST(Quadtree, DarkLimitSplitsEveryRawValueAsTheDefinition) {
  for (const double doffs : {0.0, 37.25, -30.0, -3000.0, 4000.0}) {
    const StereoGeometry g = geometry_for(640, 480, doffs);
    for (const double tau : {1e-6, 0.05, 0.5, 3.0, 30.0, 30.000001, 1e3, 1e9}) {
      const std::int16_t limit = depthavoid::dark_limit(g, tau);
      int mismatches = 0;
      for (int d = 0; d <= 32767; ++d) {
        if ((d <= limit) != dark(d, g, tau)) ++mismatches;
      }
      EXPECT_EQ(mismatches, 0) << "doffs " << doffs << " tau " << tau << " limit " << limit;
      EXPECT_TRUE(dark(limit, g, tau));
      if (limit < 32767) {
        EXPECT_FALSE(dark(limit + 1, g, tau));
      }
    }
  }
  // At τ = 30 m on this rig the limit is the largest d whose depth exceeds 30 m (a hand check:
  // b·f / 30 m in 1/16 px, rounded down or one below when the quotient is exact).
  const StereoGeometry g = geometry_for(640, 480);
  const double d_tau = 16.0 * g.baseline_m * g.focal_px / 30.0;
  const std::int16_t limit = depthavoid::dark_limit(g, 30.0);
  EXPECT_GE(limit, static_cast<int>(std::ceil(d_tau)) - 1);
  EXPECT_LE(limit, static_cast<int>(std::floor(d_tau)));
}

// ---- random images ---------------------------------------------------------------------------

/// A random depth image of sky, invalid, near and far rectangles over a background, plus
/// isolated pixels of any kind. "near"/"far" are relative to the threshold disparity d_tau.
DepthImage random_depth(std::mt19937_64& rng, int w, int h, int d_tau) {
  std::uniform_int_distribution<int> kind_of(0, 4), any(0, 1 << 20);
  auto value = [&](int kind) -> std::int16_t {
    switch (kind) {
      case 0: return 0;  // sky
      case 1: {          // invalid: mostly −16, sometimes other negatives
        const int r = any(rng) % 8;
        return static_cast<std::int16_t>(r == 0 ? -1 : r == 1 ? -32768 : r == 2 ? -17 : -16);
      }
      case 2: return static_cast<std::int16_t>(std::max(1, d_tau - 1 - any(rng) % std::max(1, d_tau)));  // far
      case 3: return static_cast<std::int16_t>(std::min(32767, d_tau + any(rng) % 400));  // near (or at τ)
      default: return static_cast<std::int16_t>(d_tau + any(rng) % 3 - 1);                // right at the threshold
    }
  };
  DepthImage depth(w, h, value(kind_of(rng)));
  const int rects = std::uniform_int_distribution<int>(0, 12)(rng);
  for (int r = 0; r < rects; ++r) {
    const int x0 = any(rng) % w, y0 = any(rng) % h;
    const int x1 = std::min(w, x0 + 1 + any(rng) % w), y1 = std::min(h, y0 + 1 + any(rng) % h);
    const int kind = kind_of(rng);
    const bool textured = any(rng) % 3 == 0;  // values vary inside the rectangle
    const std::int16_t v = value(kind);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) depth.at(x, y) = textured ? value(kind) : v;
  }
  // Specks.
  const int specks = any(rng) % (w * h / 8 + 1);
  for (int s = 0; s < specks; ++s) depth.at(any(rng) % w, any(rng) % h) = value(kind_of(rng));
  return depth;
}

TEST(Quadtree, RandomImagesEqualTheDirectDefinition) {
  auto rng = depthavoid::test::rng(0x0AD7EE);
  std::uniform_int_distribution<int> width(1, 170), height(1, 130), top_of(0, 7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  size_t total = 0, cases_with_candidates = 0, cases_with_levels = 0;
  for (int c = 0; c < depthavoid::test::case_count(400); ++c) {
    const int w = width(rng), h = height(rng);
    const double doffs = unit(rng) < 0.3 ? 40.0 * unit(rng) : 0.0;
    const StereoGeometry g = geometry_for(w, h, doffs);
    // τ between 0.5 m and 200 m (log-uniform); its threshold disparity sets "near" and "far".
    double tau = 0.5 * std::pow(400.0, unit(rng));
    const int d_tau = std::max(1, std::min(30000, static_cast<int>(std::lround(16.0 * g.disparity_from_depth(tau)))));
    // Sometimes τ is exactly the depth of d_tau, which the images hold: ties (Z == τ is not dark).
    const double tau_of_d = g.depth_from_disparity(DepthImage::disparity_px(static_cast<std::int16_t>(d_tau)));
    if (unit(rng) < 0.3 && std::isfinite(tau_of_d)) tau = tau_of_d;
    const DepthImage depth = random_depth(rng, w, h, d_tau);
    const int top = top_of(rng);
    const DisparityPyramid pyramid(depth, top);
    QuadtreeConfig config;
    config.max_level = std::uniform_int_distribution<int>(0, top)(rng);
    config.min_level = std::uniform_int_distribution<int>(0, config.max_level)(rng);
    const std::set<Key> expected = reference_candidates(depth, g, tau, config.min_level, config.max_level);
    std::vector<Candidate> raw;
    const std::set<Key> got = library_candidates(pyramid, g, tau, config, &raw);
    EXPECT_EQ(got, expected) << "case " << c << ": " << w << "x" << h << " top " << top << " levels "
                             << config.min_level << ".." << config.max_level << " tau " << tau << " doffs " << doffs;
    // Centres lie on the image, on the half-pixel grid of their level.
    for (const Candidate& cand : raw) {
      EXPECT_GE(cand.level, config.min_level);
      EXPECT_LE(cand.level, config.max_level);
      EXPECT_GE(cand.x_px, 0.0);
      EXPECT_GE(cand.y_px, 0.0);
      EXPECT_LE(cand.x_px, w - 1.0);
      EXPECT_LE(cand.y_px, h - 1.0);
    }
    total += got.size();
    cases_with_candidates += !got.empty();
    std::set<int> levels;
    for (const Key& k : got) levels.insert(std::get<0>(k));
    cases_with_levels += levels.size() > 1;
    if (::testing::Test::HasFailure()) return;
  }
  // The generator produced real work: many candidates, often at more than one level.
  EXPECT_GT(total, 2000u);
  EXPECT_GT(cases_with_candidates, 200u);
  EXPECT_GT(cases_with_levels, 50u);
}

TEST(Quadtree, RealDepthImageEqualsTheDirectDefinition) {
  // An SGBM depth image of a bundled pair: real structure, many invalid pixels.
  const DepthImage depth = depthavoid::test::sgbm_of_pair("middlebury2003-cones", {225, 187});
  const StereoGeometry g = geometry_for(depth.width(), depth.height());
  const DisparityPyramid pyramid(depth, 6);
  size_t total = 0;
  for (double tau : {0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 1e6}) {
    for (int max_level = 0; max_level <= 6; ++max_level) {
      for (int min_level = 0; min_level <= max_level; ++min_level) {
        QuadtreeConfig config;
        config.max_level = max_level;
        config.min_level = min_level;
        const std::set<Key> got = library_candidates(pyramid, g, tau, config);
        EXPECT_EQ(got, reference_candidates(depth, g, tau, min_level, max_level))
            << "tau " << tau << " levels " << min_level << ".." << max_level;
        total += got.size();
      }
    }
  }
  EXPECT_GT(total, 100u);
}

// ---- hand cases ------------------------------------------------------------------------------

TEST(Quadtree, AllSkyGivesExactlyTheMaxLevelCells) {
  // 100×70, max level 4 (16 px cells): ceil(100/16) = 7 by ceil(70/16) = 5 cells; the last
  // column's centre 6·16 + 7.5 = 103.5 clamps to 99, the last row's 4·16 + 7.5 = 71.5 to 69.
  const DepthImage sky(100, 70, 0);
  const StereoGeometry g = geometry_for(100, 70);
  const DisparityPyramid pyramid(sky, 6);  // the pyramid goes higher than the search starts
  QuadtreeConfig config;
  config.max_level = 4;
  config.min_level = 1;
  std::set<Key> expected;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 7; ++i) expected.insert({4, std::min(16 * i + 7.5, 99.0), std::min(16 * j + 7.5, 69.0)});
  ASSERT_EQ(expected.size(), 35u);
  EXPECT_EQ(library_candidates(pyramid, g, 30.0, config), expected);
  EXPECT_TRUE(expected.count({4, 99.0, 69.0}));
  EXPECT_TRUE(expected.count({4, 7.5, 7.5}));
  // Far but not sky (every point beyond τ) is dark as well.
  const DepthImage far(100, 70, d_of_depth(g, 60.0));
  EXPECT_EQ(library_candidates(DisparityPyramid(far, 6), g, 30.0, config), expected);
  // 5×3 with max level 2: two cells, centres (1.5, 1.5) and (min(5.5, 4), min(1.5, 2)).
  QuadtreeConfig small;
  small.max_level = 2;
  small.min_level = 0;
  EXPECT_EQ(library_candidates(DisparityPyramid(DepthImage(5, 3, 0), 2), geometry_for(5, 3), 30.0, small),
            (std::set<Key>{{2, 1.5, 1.5}, {2, 4.0, 1.5}}));
  // 1×1: one cell at every level; the centre clamps to (0, 0).
  EXPECT_EQ(library_candidates(DisparityPyramid(DepthImage(1, 1, 0), 3), geometry_for(1, 1), 30.0, small),
            (std::set<Key>{{2, 0.0, 0.0}}));
}

TEST(Quadtree, NearWallAndAllInvalidGiveNone) {
  const StereoGeometry g = geometry_for(97, 61);
  QuadtreeConfig config;
  config.max_level = 5;
  config.min_level = 0;
  const DepthImage wall(97, 61, d_of_depth(g, 3.0));  // 3 m, τ = 30 m
  EXPECT_TRUE(library_candidates(DisparityPyramid(wall, 5), g, 30.0, config).empty());
  // A wall with a single sky pixel: dark only at level 0, found there.
  DepthImage holed = wall.clone();
  holed.at(40, 20) = 0;
  EXPECT_EQ(library_candidates(DisparityPyramid(holed, 5), g, 30.0, config), (std::set<Key>{{0, 40.0, 20.0}}));
  config.min_level = 1;
  EXPECT_TRUE(library_candidates(DisparityPyramid(holed, 5), g, 30.0, config).empty());
  // Only invalid: no evidence, no candidate.
  const DepthImage invalid(97, 61, DepthImage::kInvalid);
  config.min_level = 0;
  EXPECT_TRUE(library_candidates(DisparityPyramid(invalid, 5), g, 30.0, config).empty());
  // Exactly at τ is not beyond it: a wall at the disparity of τ is not dark; one step farther is.
  const double bf = g.baseline_m * g.focal_px;
  const std::int16_t d = 160;  // δ = 10 px
  const double at_tau = bf / 10.0;
  const DepthImage at(97, 61, d);
  EXPECT_TRUE(library_candidates(DisparityPyramid(at, 5), g, at_tau, config).empty());
  EXPECT_EQ(library_candidates(DisparityPyramid(at, 5), g, at_tau * 0.999, config).size(), 4u * 2u);
}

TEST(Quadtree, HandCraftedScene) {
  // 8×8 image, quadrants of 4×4 (max level 2):
  //   top-left     all sky                                → one level-2 candidate (1.5, 1.5)
  //   top-right    near wall, but the 2×2 block x 6–7, y 0–1 far → level-1 candidate (6.5, 0.5)
  //   bottom-left  all invalid                            → nothing (not split)
  //   bottom-right near wall with one sky pixel at (7, 7) → only at level 0: (7, 7)
  const StereoGeometry g = geometry_for(8, 8);
  // At 8 px wide f ≈ 6.4 px, b·f ≈ 1.92 m·px: d = 1 (δ = 1/16 px) is ≈ 30.7 m, beyond τ = 30 m.
  const std::int16_t near_d = d_of_depth(g, 2.0), far_d = 1;
  ASSERT_GT(g.depth_from_disparity(DepthImage::disparity_px(far_d)), 30.0);
  ASSERT_LT(g.depth_from_disparity(DepthImage::disparity_px(near_d)), 30.0);
  ASSERT_GT(g.depth_from_disparity(DepthImage::disparity_px(near_d)), 1.0);
  DepthImage depth(8, 8, 0);
  for (int y = 0; y < 4; ++y)
    for (int x = 4; x < 8; ++x) depth.at(x, y) = (x >= 6 && y <= 1) ? far_d : near_d;
  for (int y = 4; y < 8; ++y)
    for (int x = 0; x < 4; ++x) depth.at(x, y) = DepthImage::kInvalid;
  for (int y = 4; y < 8; ++y)
    for (int x = 4; x < 8; ++x) depth.at(x, y) = near_d;
  depth.at(7, 7) = 0;
  const DisparityPyramid pyramid(depth, 3);
  QuadtreeConfig config;
  config.max_level = 2;
  config.min_level = 1;
  EXPECT_EQ(library_candidates(pyramid, g, 30.0, config), (std::set<Key>{{2, 1.5, 1.5}, {1, 6.5, 0.5}}));
  config.min_level = 0;
  EXPECT_EQ(library_candidates(pyramid, g, 30.0, config), (std::set<Key>{{2, 1.5, 1.5}, {1, 6.5, 0.5}, {0, 7.0, 7.0}}));
  // Starting at level 3 (the whole image is one cell, not dark): the same cells.
  config.max_level = 3;
  EXPECT_EQ(library_candidates(pyramid, g, 30.0, config), (std::set<Key>{{2, 1.5, 1.5}, {1, 6.5, 0.5}, {0, 7.0, 7.0}}));
  // min = max = 2: only the sky quadrant.
  config.max_level = 2;
  config.min_level = 2;
  EXPECT_EQ(library_candidates(pyramid, g, 30.0, config), (std::set<Key>{{2, 1.5, 1.5}}));
  // τ = 1 m: the 2 m wall is far now: every quadrant but the invalid one is dark at level 2.
  config.min_level = 0;
  EXPECT_EQ(library_candidates(pyramid, g, 1.0, config), (std::set<Key>{{2, 1.5, 1.5}, {2, 5.5, 1.5}, {2, 5.5, 5.5}}));
  EXPECT_EQ(library_candidates(pyramid, g, 1.0, config), reference_candidates(depth, g, 1.0, 0, 2));
}

TEST(Quadtree, MaxCandidatesBoundsTheCountAndAvoidsAllocation) {
  // 64×32, top 5: min level 2 has 16×8 = 128 cells. All sky with min = max = 2 fills the bound.
  const DepthImage sky(64, 32, 0);
  const StereoGeometry g = geometry_for(64, 32);
  const DisparityPyramid pyramid(sky, 5);
  QuadtreeConfig config;
  config.max_level = 2;
  config.min_level = 2;
  EXPECT_EQ(depthavoid::max_quadtree_candidates(pyramid, config), 128u);
  std::vector<Candidate> out;
  depthavoid::quadtree_candidates(pyramid, g, 30.0, config, out);
  EXPECT_EQ(out.size(), 128u);
  // Random images never exceed the bound; with the bound reserved nothing is reallocated and
  // `out` is cleared first.
  auto rng = depthavoid::test::rng(0x0AD7EF);
  std::uniform_int_distribution<int> width(1, 120), height(1, 90), top_of(0, 6);
  for (int c = 0; c < depthavoid::test::case_count(200); ++c) {
    const int w = width(rng), h = height(rng);
    const StereoGeometry gc = geometry_for(w, h);
    const DepthImage depth = random_depth(rng, w, h, d_of_depth(gc, 30.0));
    const int top = top_of(rng);
    const DisparityPyramid p(depth, top);
    QuadtreeConfig cfg;
    cfg.max_level = std::uniform_int_distribution<int>(0, top)(rng);
    cfg.min_level = std::uniform_int_distribution<int>(0, cfg.max_level)(rng);
    const size_t bound = depthavoid::max_quadtree_candidates(p, cfg);
    std::vector<Candidate> buffer(3, Candidate{-1.0, -1.0, 99});
    buffer.reserve(bound);
    const Candidate* data = buffer.data();
    depthavoid::quadtree_candidates(p, gc, 30.0, cfg, buffer);
    EXPECT_LE(buffer.size(), bound);
    EXPECT_EQ(buffer.data(), data);
    for (const Candidate& cand : buffer) EXPECT_NE(cand.level, 99);
  }
}

// ---- validation ------------------------------------------------------------------------------

TEST(Quadtree, ConfigValidationNamesTheField) {
  const DepthImage sky(40, 30, 0);
  const StereoGeometry g = geometry_for(40, 30);
  const DisparityPyramid pyramid(sky, 3);
  std::vector<Candidate> out;
  auto run = [&](int min_level, int max_level) {
    QuadtreeConfig config;
    config.min_level = min_level;
    config.max_level = max_level;
    depthavoid::quadtree_candidates(pyramid, g, 30.0, config, out);
  };
  expect_error([&] { run(3, 2); }, {"QuadtreeConfig.min_level", "3"});       // min > max
  expect_error([&] { run(0, 4); }, {"QuadtreeConfig.max_level", "4", "3"});  // above the pyramid top
  expect_error([&] { run(-1, 2); }, {"QuadtreeConfig.min_level", "-1"});
  expect_error([&] { run(0, -1); }, {"QuadtreeConfig.max_level", "-1"});
  QuadtreeConfig config;
  config.min_level = 3;
  config.max_level = 1;
  expect_error([&] { config.validate(5); }, {"QuadtreeConfig.min_level"});
  config.min_level = 0;
  config.max_level = 6;
  expect_error([&] { config.validate(5); }, {"QuadtreeConfig.max_level", "6"});
  // The defaults (5..2) need a pyramid of at least 5 levels.
  expect_error([&] { QuadtreeConfig{}.validate(4); }, {"QuadtreeConfig.max_level"});
  EXPECT_NO_THROW(QuadtreeConfig{}.validate(5));
  EXPECT_NO_THROW(run(3, 3));
  EXPECT_NO_THROW(run(0, 0));
}

}  // namespace
