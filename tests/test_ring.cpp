// Tests of core/selectors/ring.hpp: the ring search around a previous target (paper §4.3.3,
// eq. 16–17, Fig. 11) against a direct enumeration of the two equations.
//
//   step 1 (eq. 16): x_t − x ≡ 0 mod d1 ∧ y_t − y ≡ 0 mod d1 ∧ (x_t − x)² + (y_t − y)² ≤ r1²
//   step 2 (eq. 17): x_t − x ≡ 0 mod d2 ∧ y_t − y ≡ 0 mod d2 ∧ r1² < (x_t − x)² + (y_t − y)² ≤ r2²
//
// Candidates off the image (pixel centres 0..w−1 with half a pixel of border, x in [−0.5, w−0.5))
// are dropped.

#include "depthavoid/core/selectors/ring.hpp"  // first: the header must compile on its own

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "test_support.hpp"

namespace {

using depthavoid::Candidate;
using depthavoid::Error;
using depthavoid::RingConfig;
using depthavoid::RingPattern;

using Point = std::pair<double, double>;
using Offset = std::pair<int, int>;

using depthavoid::test::error_message;
using depthavoid::test::expect_error;

/// True when (dx, dy) satisfies eq. 16 (step 1) or eq. 17 (step 2) of `config`.
bool in_step(const RingConfig& config, int step, int dx, int dy) {
  const double rr = static_cast<double>(dx) * dx + static_cast<double>(dy) * dy;
  const double r1 = config.step1_radius_px, r2 = config.step2_radius_px;
  if (step == 1) {
    const int d = config.step1_spacing_px;
    return dx % d == 0 && dy % d == 0 && rr <= r1 * r1;
  }
  const int d = config.step2_spacing_px;
  return dx % d == 0 && dy % d == 0 && r1 * r1 < rr && rr <= r2 * r2;
}

/// Every integer offset in a box well beyond the outer radius that satisfies the step's equation.
std::set<Offset> reference_offsets(const RingConfig& config, int step) {
  const double outer = step == 1 ? config.step1_radius_px : config.step2_radius_px;
  const int box =
      static_cast<int>(std::ceil(outer)) + 2 * std::max(config.step1_spacing_px, config.step2_spacing_px) + 3;
  std::set<Offset> out;
  for (int dy = -box; dy <= box; ++dy)
    for (int dx = -box; dx <= box; ++dx)
      if (in_step(config, step, dx, dy)) out.insert({dx, dy});
  return out;
}

/// Reference candidates around a (sub-pixel) centre: centre + every offset of the box that
/// satisfies the equation, kept when on the image.
std::set<Point> reference_candidates(const RingConfig& config, int step, double x, double y, int w, int h) {
  std::set<Point> out;
  for (const Offset& o : reference_offsets(config, step)) {
    const double cx = x + o.first, cy = y + o.second;
    if (cx >= -0.5 && cx < w - 0.5 && cy >= -0.5 && cy < h - 0.5) out.insert({cx, cy});
  }
  return out;
}

std::set<Offset> offsets_of(const RingPattern& pattern, int step) {
  std::set<Offset> out;
  for (const Candidate& c : pattern.offsets(step)) {
    const int dx = static_cast<int>(c.x_px), dy = static_cast<int>(c.y_px);
    EXPECT_EQ(static_cast<double>(dx), c.x_px);
    EXPECT_EQ(static_cast<double>(dy), c.y_px);
    out.insert({dx, dy});
  }
  EXPECT_EQ(out.size(), pattern.offsets(step).size()) << "duplicate offsets in step " << step;
  return out;
}

double squared_norm(const Candidate& c) { return c.x_px * c.x_px + c.y_px * c.y_px; }

/// Checks the pattern's offsets of both steps against eq. 16/17 and their invariants.
void check_pattern(const RingPattern& pattern) {
  const RingConfig& config = pattern.config();
  for (int step : {1, 2}) {
    EXPECT_EQ(offsets_of(pattern, step), reference_offsets(config, step))
        << "step " << step << " d1=" << config.step1_spacing_px << " d2=" << config.step2_spacing_px
        << " r1=" << config.step1_radius_px << " r2=" << config.step2_radius_px;
    const auto& offsets = pattern.offsets(step);
    for (size_t k = 1; k < offsets.size(); ++k) {
      EXPECT_LE(squared_norm(offsets[k - 1]), squared_norm(offsets[k])) << "not sorted by distance, step " << step;
    }
  }
  // Step 1 always holds the centre, first.
  ASSERT_FALSE(pattern.offsets(1).empty());
  EXPECT_EQ(pattern.offsets(1).front().x_px, 0.0);
  EXPECT_EQ(pattern.offsets(1).front().y_px, 0.0);
  // The steps are disjoint (r1² < · in step 2 vs · ≤ r1² in step 1).
  const std::set<Offset> s1 = offsets_of(pattern, 1), s2 = offsets_of(pattern, 2);
  for (const Offset& o : s2) EXPECT_EQ(s1.count(o), 0u) << o.first << "," << o.second;
}

/// Checks candidates() for one centre and image against the reference; returns how many.
size_t check_candidates(const RingPattern& pattern, int step, double x, double y, int w, int h) {
  std::vector<Candidate> out{{-1e9, -1e9, 7}};  // junk that must be cleared
  pattern.candidates(step, x, y, w, h, out);
  std::set<Point> got;
  for (const Candidate& c : out) {
    EXPECT_EQ(c.level, step);
    got.insert({c.x_px, c.y_px});
  }
  EXPECT_EQ(got.size(), out.size()) << "duplicate candidates";
  EXPECT_EQ(got, reference_candidates(pattern.config(), step, x, y, w, h))
      << "step " << step << " centre (" << x << ", " << y << ") image " << w << "x" << h;
  // Nearest first, as the pattern.
  for (size_t k = 1; k < out.size(); ++k) {
    const double a = (out[k - 1].x_px - x) * (out[k - 1].x_px - x) + (out[k - 1].y_px - y) * (out[k - 1].y_px - y);
    const double b = (out[k].x_px - x) * (out[k].x_px - x) + (out[k].y_px - y) * (out[k].y_px - y);
    EXPECT_LE(a, b + 1e-9);
  }
  return out.size();
}

// ---- Fig. 11 ---------------------------------------------------------------------------------

// Fig. 11 (d1 = 2, d2 = 4, r1 = 5, r2 = 19), even coordinates only (one character per 2 px in x
// and y; odd rows and columns hold no candidates). X the centre, o step 1, # step 2.
//
//   counted by hand: step 1 = (2a, 2b) with 4(a² + b²) ≤ 25, i.e. a² + b² ≤ 6: the 5×5 grid
//   a, b ∈ [−2, 2] without its 4 corners (a² + b² = 8) → 21 pixels.
//   step 2 = (4a, 4b) with 25 < 16(a² + b²) ≤ 361, i.e. 2 ≤ a² + b² ≤ 22. Lattice points with
//   a² + b² ≤ 22: a = 0: 9, a = ±1: 2·9, a = ±2: 2·9, a = ±3: 2·7, a = ±4: 2·5 → 69; minus the
//   5 with a² + b² ≤ 1 → 64 pixels. (4, 0) is in step 1 (16 ≤ 25), (4, 4) in step 2 (32 > 25).
//
//        x = -16             0              16
// y = -16    . . . . # . # . # . # . # . . . .
// y = -14    . . . . . . . . . . . . . . . . .
// y = -12    . . # . # . # . # . # . # . # . .
// y = -10    . . . . . . . . . . . . . . . . .
// y =  -8    # . # . # . # . # . # . # . # . #
// y =  -6    . . . . . . . . . . . . . . . . .
// y =  -4    # . # . # . # o o o # . # . # . #
// y =  -2    . . . . . . o o o o o . . . . . .
// y =   0    # . # . # . o o X o o . # . # . #
// y =   2    . . . . . . o o o o o . . . . . .
// y =   4    # . # . # . # o o o # . # . # . #
// y =   6    . . . . . . . . . . . . . . . . .
// y =   8    # . # . # . # . # . # . # . # . #
// y =  10    . . . . . . . . . . . . . . . . .
// y =  12    . . # . # . # . # . # . # . # . .
// y =  14    . . . . . . . . . . . . . . . . .
// y =  16    . . . . # . # . # . # . # . . . .
//
// (row y = ±16: 5, ±12: 7, ±8: 9, ±4: 8, 0: 6 → 10 + 14 + 18 + 16 + 6 = 64.)

RingConfig fig11() {
  RingConfig c;
  c.step1_spacing_px = 2;
  c.step2_spacing_px = 4;
  c.step1_radius_px = 5.0;
  c.step2_radius_px = 19.0;
  return c;
}

TEST(RingPattern, DefaultsAreFig11) {
  const RingConfig c;
  EXPECT_EQ(c.step1_spacing_px, 2);
  EXPECT_EQ(c.step2_spacing_px, 4);
  EXPECT_EQ(c.step1_radius_px, 5.0);
  EXPECT_EQ(c.step2_radius_px, 19.0);
  const RingPattern p;
  EXPECT_EQ(p.offsets(1).size(), 21u);
  EXPECT_EQ(p.offsets(2).size(), 64u);
}

TEST(RingPattern, Fig11MatchesEquations16And17) {
  const RingPattern p(fig11());
  check_pattern(p);
  // The counts derived by hand above, and by enumeration of the equations.
  EXPECT_EQ(p.offsets(1).size(), 21u);
  EXPECT_EQ(p.offsets(2).size(), 64u);
  EXPECT_EQ(reference_offsets(fig11(), 1).size(), 21u);
  EXPECT_EQ(reference_offsets(fig11(), 2).size(), 64u);
  // The picture, row by row (count per even row y of both steps together).
  const std::set<Offset> s1 = offsets_of(p, 1), s2 = offsets_of(p, 2);
  auto row_count = [](const std::set<Offset>& s, int y) {
    return std::count_if(s.begin(), s.end(), [y](const Offset& o) { return o.second == y; });
  };
  EXPECT_EQ(row_count(s1, 0), 5);
  EXPECT_EQ(row_count(s1, 2), 5);
  EXPECT_EQ(row_count(s1, -4), 3);
  EXPECT_EQ(row_count(s1, 6), 0);
  EXPECT_EQ(row_count(s2, 0), 6);
  EXPECT_EQ(row_count(s2, -4), 8);
  EXPECT_EQ(row_count(s2, 8), 9);
  EXPECT_EQ(row_count(s2, -12), 7);
  EXPECT_EQ(row_count(s2, 16), 5);
  EXPECT_EQ(row_count(s2, 20), 0);
  EXPECT_EQ(row_count(s2, 2), 0);
  // Individual pixels on and around the circles.
  EXPECT_EQ(s1.count({0, 0}), 1u);
  EXPECT_EQ(s1.count({4, 0}), 1u);  // 16 ≤ 25
  EXPECT_EQ(s1.count({4, 2}), 1u);  // 20 ≤ 25
  EXPECT_EQ(s1.count({4, 4}), 0u);  // 32 > 25 ...
  EXPECT_EQ(s2.count({4, 4}), 1u);  // ... so step 2
  EXPECT_EQ(s2.count({4, 0}), 0u);  // already step 1
  EXPECT_EQ(s1.count({3, 4}), 0u);  // on the r1 circle but odd
  EXPECT_EQ(s1.count({1, 0}), 0u);
  EXPECT_EQ(s2.count({16, 8}), 1u);  // 320 ≤ 361
  EXPECT_EQ(s2.count({-16, -8}), 1u);
  EXPECT_EQ(s2.count({16, 12}), 0u);  // 400 > 361
  EXPECT_EQ(s2.count({12, 12}), 1u);  // 288
  EXPECT_EQ(s2.count({0, -16}), 1u);
  EXPECT_EQ(s2.count({0, 20}), 0u);
  EXPECT_EQ(s2.count({2, 8}), 0u);  // not a multiple of d2
  // Around a centre deep inside a large image nothing is dropped.
  EXPECT_EQ(check_candidates(p, 1, 100, 80, 200, 160), 21u);
  EXPECT_EQ(check_candidates(p, 2, 100, 80, 200, 160), 64u);
}

TEST(RingPattern, Fig11AtTheImageCorner) {
  const RingPattern p(fig11());
  // Centre (0, 0) of a 40×30 image: only the quadrant dx, dy ≥ 0 survives.
  // Step 1: (2a, 2b), a, b ∈ {0, 1, 2}, a² + b² ≤ 6: all 9 but (2, 2) → 8.
  EXPECT_EQ(check_candidates(p, 1, 0, 0, 40, 30), 8u);
  // Step 2: (4a, 4b), a, b ≥ 0, 2 ≤ a² + b² ≤ 22, 4b ≤ 29 (b ≤ 7 anyway): a = 0: b ∈ 2..4 (3);
  // a = 1: b ∈ 1..4 (4); a = 2: b ∈ 0..4 (5); a = 3: b ∈ 0..3 (4); a = 4: b ∈ 0..2 (3) → 19.
  EXPECT_EQ(check_candidates(p, 2, 0, 0, 40, 30), 19u);
  // Step 2 around (0, 0) of a 9×9 image: also 4a, 4b ≤ 8: (4,4), (8,0), (8,4), (0,8), (4,8),
  // (8,8) → 6.
  EXPECT_EQ(check_candidates(p, 2, 0, 0, 9, 9), 6u);
}

// ---- random parameters -------------------------------------------------------------------------

RingConfig random_config(std::mt19937_64& rng) {
  std::uniform_int_distribution<int> spacing(1, 9), coin(0, 3);
  std::uniform_real_distribution<double> r1(0.0, 20.0), extra(0.0, 30.0);
  RingConfig c;
  c.step1_spacing_px = spacing(rng);
  c.step2_spacing_px = spacing(rng);
  c.step1_radius_px = r1(rng);
  if (coin(rng) == 0) c.step1_radius_px = std::floor(c.step1_radius_px);  // integer radii hit lattice points
  c.step2_radius_px = c.step1_radius_px + extra(rng);
  const int pick = coin(rng);
  if (pick == 0) c.step2_radius_px = std::floor(c.step2_radius_px);
  if (pick == 1 && coin(rng) == 0) c.step2_radius_px = c.step1_radius_px;  // empty step 2
  if (c.step2_radius_px < c.step1_radius_px) c.step2_radius_px = c.step1_radius_px;
  return c;
}

TEST(RingPattern, RandomParametersMatchTheEquations) {
  auto rng = depthavoid::test::rng(0x4196);
  for (int c = 0; c < depthavoid::test::case_count(300); ++c) {
    const RingConfig config = random_config(rng);
    const RingPattern p(config);
    check_pattern(p);
    if (config.step2_radius_px == config.step1_radius_px) {
      EXPECT_TRUE(p.offsets(2).empty());
    }
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(RingPattern, RandomCentresNearTheBordersDropOffImageCandidates) {
  auto rng = depthavoid::test::rng(0x4197);
  std::uniform_int_distribution<int> size(1, 60), coin(0, 3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  size_t total = 0, dropped_somewhere = 0;
  for (int c = 0; c < depthavoid::test::case_count(300); ++c) {
    const RingPattern p(random_config(rng));
    const int w = size(rng), h = size(rng);
    for (int k = 0; k < 8; ++k) {
      // A centre on the image (pixel centres, half a pixel of border), often near a border,
      // integer or sub-pixel.
      auto coordinate = [&](int n) {
        double v = -0.5 + unit(rng) * n;  // [−0.5, n − 0.5)
        switch (coin(rng)) {
          case 0: v = std::min(-0.5 + 3.0 * unit(rng), n - 0.5 - 1e-9); break;   // near 0
          case 1: v = std::max(n - 0.5 - 3.0 * (1.0 - unit(rng)), -0.5); break;  // near the far end
          default: break;
        }
        if (coin(rng) == 0) v = std::min(std::max(std::round(v), 0.0), n - 1.0);  // integer
        return v;
      };
      const double x = coordinate(w), y = coordinate(h);
      for (int step : {1, 2}) {
        const size_t n = check_candidates(p, step, x, y, w, h);
        total += n;
        dropped_somewhere += n < p.offsets(step).size();
      }
    }
    if (::testing::Test::HasFailure()) return;
  }
  EXPECT_GT(total, 1000u);
  EXPECT_GT(dropped_somewhere, 100u);  // the border cases were exercised
}

TEST(RingPattern, IntegerCentresEqualEquation16OverTheImagePixels) {
  // Eq. 16/17 read literally: every pixel (x_t, y_t) of the image with x_t − x ≡ 0 mod d etc.
  auto rng = depthavoid::test::rng(0x4198);
  std::uniform_int_distribution<int> size(1, 70);
  for (int c = 0; c < depthavoid::test::case_count(200); ++c) {
    const RingConfig config = random_config(rng);
    const RingPattern p(config);
    const int w = size(rng), h = size(rng);
    const int x = std::uniform_int_distribution<int>(0, w - 1)(rng);
    const int y = std::uniform_int_distribution<int>(0, h - 1)(rng);
    for (int step : {1, 2}) {
      std::set<Point> expected;
      for (int yt = 0; yt < h; ++yt)
        for (int xt = 0; xt < w; ++xt)
          if (in_step(config, step, xt - x, yt - y)) expected.insert({xt, yt});
      std::vector<Candidate> out;
      p.candidates(step, x, y, w, h, out);
      std::set<Point> got;
      for (const Candidate& cand : out) got.insert({cand.x_px, cand.y_px});
      EXPECT_EQ(got, expected) << "step " << step << " centre " << x << "," << y << " image " << w << "x" << h;
    }
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(RingPattern, SubPixelCentresShiftAllCandidates) {
  const RingPattern p(fig11());
  std::vector<Candidate> base, shifted;
  for (int step : {1, 2}) {
    p.candidates(step, 50, 40, 120, 90, base);
    p.candidates(step, 50.3, 39.75, 120, 90, shifted);
    ASSERT_EQ(base.size(), p.offsets(step).size());
    ASSERT_EQ(shifted.size(), base.size());
    for (size_t k = 0; k < base.size(); ++k) {
      EXPECT_NEAR(shifted[k].x_px, base[k].x_px + 0.3, 1e-12);
      EXPECT_NEAR(shifted[k].y_px, base[k].y_px - 0.25, 1e-12);
      EXPECT_EQ(shifted[k].level, step);
    }
  }
  // The centre candidate is the centre itself, sub-pixel.
  p.candidates(1, 17.125, 3.5, 40, 30, shifted);
  ASSERT_FALSE(shifted.empty());
  EXPECT_EQ(shifted.front().x_px, 17.125);
  EXPECT_EQ(shifted.front().y_px, 3.5);
}

TEST(RingPattern, ImageBorderIsHalfAPixelOut) {
  // The 4-neighbourhood plus the centre: d1 = 1, r1 = 1.
  RingConfig c;
  c.step1_spacing_px = 1;
  c.step1_radius_px = 1.0;
  c.step2_radius_px = 1.0;
  const RingPattern p(c);
  ASSERT_EQ(p.offsets(1).size(), 5u);
  EXPECT_TRUE(p.offsets(2).empty());
  // x − 1 = −0.6 and y − 1 = −0.6 are off the image, −0.5 is on it.
  EXPECT_EQ(check_candidates(p, 1, 0.4, 0.4, 10, 10), 3u);
  EXPECT_EQ(check_candidates(p, 1, 0.5, 0.5, 10, 10), 5u);
  EXPECT_EQ(check_candidates(p, 1, 0.5, 0.4, 10, 10), 4u);
  // Right/bottom border: x + 1 = 9.5 = w − 0.5 is off, 9.4 is on.
  EXPECT_EQ(check_candidates(p, 1, 8.5, 5.0, 10, 10), 4u);
  EXPECT_EQ(check_candidates(p, 1, 8.4, 5.0, 10, 10), 5u);
  EXPECT_EQ(check_candidates(p, 1, 5.0, 8.5, 10, 10), 4u);
  // A 1×1 image keeps only the centre.
  EXPECT_EQ(check_candidates(p, 1, 0.0, 0.0, 1, 1), 1u);
  std::vector<Candidate> out;
  p.candidates(1, 0.0, 0.0, 1, 1, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].x_px, 0.0);
  EXPECT_EQ(out[0].y_px, 0.0);
  EXPECT_EQ(out[0].level, 1);
  // A centre that is itself off the image (never the facade's case) keeps only what is on it.
  EXPECT_EQ(check_candidates(p, 1, -1.0, 4.0, 10, 10), 1u);
  EXPECT_EQ(check_candidates(p, 1, -2.0, 4.0, 10, 10), 0u);
}

TEST(RingPattern, EdgeRadii) {
  RingConfig c;
  c.step1_radius_px = 0.0;  // step 1: the centre only
  c.step2_radius_px = 0.0;  // step 2: empty (0 < · ≤ 0)
  RingPattern p(c);
  check_pattern(p);
  EXPECT_EQ(p.offsets(1).size(), 1u);
  EXPECT_TRUE(p.offsets(2).empty());
  // r1 = 0: step 2 holds every multiple of d2 within r2 except the centre.
  c.step2_spacing_px = 1;
  c.step2_radius_px = 1.0;
  p = RingPattern(c);
  check_pattern(p);
  EXPECT_EQ(p.offsets(2).size(), 4u);
  // A spacing larger than the radius: step 1 is the centre alone, step 2 may be empty.
  c.step1_spacing_px = 7;
  c.step1_radius_px = 6.9;
  c.step2_spacing_px = 8;
  c.step2_radius_px = 7.9;
  p = RingPattern(c);
  check_pattern(p);
  EXPECT_EQ(p.offsets(1).size(), 1u);
  EXPECT_TRUE(p.offsets(2).empty());
  c.step2_radius_px = 8.0;  // (±8, 0), (0, ±8)
  p = RingPattern(c);
  check_pattern(p);
  EXPECT_EQ(p.offsets(2).size(), 4u);
}

TEST(RingPattern, CandidatesReuseTheOutputBuffer) {
  const RingPattern p(fig11());
  std::vector<Candidate> out;
  out.reserve(std::max(p.offsets(1).size(), p.offsets(2).size()));
  const Candidate* data = out.data();
  for (int k = 0; k < 20; ++k) {
    p.candidates(1 + k % 2, 3.0 * k, 2.0 * k, 64, 48, out);
    EXPECT_EQ(out.data(), data);
  }
}

// ---- validation ------------------------------------------------------------------------------

TEST(RingConfig, ValidationNamesTheField) {
  auto with = [](auto change) {
    RingConfig c;
    change(c);
    return c;
  };
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  expect_error([&] { RingPattern p(with([](RingConfig& c) { c.step1_spacing_px = 0; })); },
               {"RingConfig.step1_spacing_px", "0"});
  expect_error([&] { RingPattern p(with([](RingConfig& c) { c.step2_spacing_px = 0; })); },
               {"RingConfig.step2_spacing_px", "0"});
  expect_error([&] { RingPattern p(with([](RingConfig& c) { c.step1_spacing_px = -2; })); },
               {"RingConfig.step1_spacing_px", "-2"});
  expect_error([&] { RingPattern p(with([](RingConfig& c) { c.step2_radius_px = 4.0; })); },
               {"RingConfig.step2_radius_px", "4"});  // r2 < r1 = 5
  expect_error(
      [&] {
        RingPattern p(with([](RingConfig& c) {
          c.step1_radius_px = 10.0;
          c.step2_radius_px = 9.5;
        }));
      },
      {"RingConfig.step2_radius_px", "9.5", "10"});
  expect_error([&] { RingPattern p(with([](RingConfig& c) { c.step1_radius_px = -1.0; })); },
               {"RingConfig.step1_radius_px", "-1"});
  expect_error([&] { RingPattern p(with([](RingConfig& c) { c.step1_radius_px = nan; })); },
               {"RingConfig.step1_radius_px"});
  expect_error([&] { RingPattern p(with([](RingConfig& c) { c.step2_radius_px = nan; })); },
               {"RingConfig.step2_radius_px"});
  expect_error([&] { with([](RingConfig& c) { c.step2_spacing_px = 0; }).validate(); },
               {"RingConfig.step2_spacing_px"});
  // Legal edges.
  EXPECT_NO_THROW(with([](RingConfig& c) { c.step1_spacing_px = 1; }).validate());
  EXPECT_NO_THROW(with([](RingConfig& c) { c.step2_radius_px = 5.0; }).validate());  // r2 == r1
  EXPECT_NO_THROW(with([](RingConfig& c) {
                    c.step1_radius_px = 0.0;
                    c.step2_radius_px = 0.0;
                  }).validate());
}

}  // namespace
