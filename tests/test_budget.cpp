// The per-frame budget (AvoiderConfig::max_corridor_tests, max_selection_us): the constructed
// worst case (every candidate blocked, as many dark cells as the quadtree gives) stops at the
// budget and hovers; a budget-limited decision is a tested corridor that the brute force finds
// free, or a hover; a budget that is not reached changes nothing.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "test_support.hpp"

namespace {

using namespace depthavoid;

StereoGeometry rig(int w, int h) { return depthavoid::test::paper_rig(w, h); }

std::int16_t d_of(const StereoGeometry& g, double z_m) {
  return static_cast<std::int16_t>(std::lround(16.0 * g.bf() / z_m));
}

cv::Mat texture(int w, int h, std::uint64_t seed) { return depthavoid::test::textured_image(w, h, seed); }

/// The worst case: a far background (80 m, beyond τ) behind 1 px wide vertical lines at 10 m,
/// every `spacing` columns. Each 8×8 cell holds a line in its left half, so its two right 4×4
/// cells are dark and its left ones are not: (w/8)·(h/8)·2 dark cells at quadtree level 2, and
/// every corridor (77 px wide at 10 m for r = 1.5 m) meets a line. The lines are 480 px long,
/// so speck removal keeps them.
DepthImage comb(const StereoGeometry& g, int spacing = 8) {
  DepthImage depth(g.width, g.height, d_of(g, 80.0));
  for (int y = 0; y < g.height; ++y) {
    std::int16_t* row = depth.row(y);
    for (int x = 0; x < g.width; x += spacing) row[x] = d_of(g, 10.0);
  }
  return depth;
}

Frame frame_of(const cv::Mat& left, const DepthImage& depth, const Eigen::Vector3d& v) {
  Frame f;
  f.left = left;
  f.depth = depth;
  f.v_cam = v;
  return f;
}

/// The library's brute force on the avoider's filtered depth, with the query process() ran.
CorridorResult brute(const ObstacleAvoider& a, double x, double y) {
  return test_corridor_brute_force(a.filtered_depth(), a.geometry(), a.query_for(x, y));
}

TEST(Budget, WorstCaseStopsAtTheBudgetAndHovers) {
  const StereoGeometry g = rig(640, 480);
  const cv::Mat left = texture(640, 480, 7);
  const DepthImage depth = comb(g);
  AvoiderConfig unlimited;
  unlimited.selection.budget.max_corridor_tests = 0;
  ObstacleAvoider all(g, unlimited);
  const Decision u = all.process(frame_of(left, depth, {0, 0, 5}));
  ASSERT_TRUE(u.hover());
  EXPECT_FALSE(u.budget_exhausted);
  EXPECT_EQ(u.counts.dark_cells, 80 * 60 * 2);
  EXPECT_EQ(u.counts.corridors_tested, 1 + u.counts.dark_cells);  // the velocity, then every cell
  for (const TestedCorridor& t : all.tested_corridors()) ASSERT_FALSE(t.free);
  // A sample of the candidates by the brute force: blocked (or unseen) indeed.
  for (size_t i = 0; i < all.tested_corridors().size(); i += 397) {
    const TestedCorridor& t = all.tested_corridors()[i];
    EXPECT_FALSE(brute(all, t.x_px, t.y_px).free) << "(" << t.x_px << ", " << t.y_px << ")";
  }

  const AvoiderConfig defaults;
  ASSERT_GT(defaults.selection.budget.max_corridor_tests, 0);
  ASSERT_LT(defaults.selection.budget.max_corridor_tests, u.counts.corridors_tested);
  ObstacleAvoider limited(g, defaults);
  const Decision d = limited.process(frame_of(left, depth, {0, 0, 5}));
  EXPECT_TRUE(d.hover());
  EXPECT_TRUE(d.budget_exhausted);
  EXPECT_EQ(d.counts.corridors_tested, defaults.selection.budget.max_corridor_tests);
  EXPECT_EQ(d.counts.dark_cells, u.counts.dark_cells);
  EXPECT_EQ(d.target_vehicle, Eigen::Vector3d::Zero());
  // The same corridors as the unlimited search, in the same order, up to the budget.
  ASSERT_EQ(limited.tested_corridors().size(), static_cast<size_t>(defaults.selection.budget.max_corridor_tests));
  for (size_t i = 0; i < limited.tested_corridors().size(); ++i) {
    ASSERT_EQ(limited.tested_corridors()[i].x_px, all.tested_corridors()[i].x_px) << i;
    ASSERT_EQ(limited.tested_corridors()[i].y_px, all.tested_corridors()[i].y_px) << i;
  }
  // With the speck filter off, isolated near points give three dark cells of four.
  DepthImage points(g.width, g.height, d_of(g, 80.0));
  for (int y = 0; y < g.height; y += 8) {
    for (int x = 0; x < g.width; x += 8) points.row(y)[x] = d_of(g, 10.0);
  }
  AvoiderConfig no_specks = defaults;
  no_specks.stages.speck.enabled = false;
  ObstacleAvoider p(g, no_specks);
  const Decision dp = p.process(frame_of(left, points, {0, 0, 5}));
  EXPECT_EQ(dp.counts.dark_cells, 80 * 60 * 3);
  EXPECT_TRUE(dp.hover());
  EXPECT_TRUE(dp.budget_exhausted);
  EXPECT_EQ(dp.counts.corridors_tested, defaults.selection.budget.max_corridor_tests);
}

/// A random scene: a background beyond τ, near boxes over most of it, sometimes a hole.
DepthImage random_scene(std::mt19937_64& rng, const StereoGeometry& g) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  DepthImage depth(g.width, g.height, d_of(g, 40.0 + 80.0 * u(rng)));
  const int boxes = 3 + static_cast<int>(u(rng) * 20);
  for (int k = 0; k < boxes; ++k) {
    const int x0 = static_cast<int>(u(rng) * g.width), y0 = static_cast<int>(u(rng) * g.height);
    const int bw = 2 + static_cast<int>(u(rng) * g.width / 3), bh = 2 + static_cast<int>(u(rng) * g.height / 2);
    const cv::Rect r = cv::Rect(x0, y0, bw, bh) & cv::Rect(0, 0, g.width, g.height);
    depth.mat()(r).setTo(u(rng) < 0.1 ? DepthImage::kInvalid : d_of(g, 6.0 + 30.0 * u(rng)));
  }
  return depth;
}

TEST(Budget, LimitedDecisionIsATestedFreeCorridorOrHoverAndAnUnreachedBudgetChangesNothing) {
  std::mt19937_64 rng = test::rng(0xB0D6E7);
  const int n = test::case_count(150);
  int limited = 0, limited_found = 0, limited_hover = 0, unchanged = 0;
  for (int i = 0; i < n; ++i) {
    const int w = 96 + 16 * static_cast<int>(rng() % 5), h = 72 + 12 * static_cast<int>(rng() % 5);
    const StereoGeometry g = rig(w, h);
    AvoiderConfig base;
    base.corridor.model = rng() % 3 == 0 ? CorridorModel::kPaper : CorridorModel::kSafe;
    base.corridor.decision_distance_m = 20.0 + static_cast<double>(rng() % 20);
    base.selection.target_distance_m = base.corridor.decision_distance_m;
    base.corridor.radius_m = 0.5 + 0.1 * static_cast<double>(rng() % 10);
    base.selection.budget.max_corridor_tests = 0;
    // With c_z < 0 (far corridors preferred) the lower bound of a candidate's cost is below its
    // cost, so the search goes on after the first free corridor: a budget can stop it there,
    // with a corridor found and better ones untested.
    if (rng() % 3 != 0) {
      base.selection.cost.distance_per_m = -0.02 - 0.01 * static_cast<double>(rng() % 5);
      base.selection.cost.distance_cap_m = 100.0;
    }
    const cv::Mat left = texture(w, h, rng());
    const DepthImage depth = random_scene(rng, g);
    const Eigen::Vector3d v(0.3 * (static_cast<double>(rng() % 7) - 3.0), 0.0, 4.0);
    ObstacleAvoider reference(g, base);
    const Decision ref = reference.process(frame_of(left, depth, v));
    ASSERT_FALSE(ref.budget_exhausted);
    const int k = ref.counts.corridors_tested;
    SCOPED_TRACE("case " + std::to_string(i) + ": " + std::to_string(k) + " tests unlimited, " + to_string(ref.source));
    for (const int budget : {1, 2, 3, k / 4, k / 2, k - 1, k, k + 1, 10 * k + 5}) {
      if (budget < 1) continue;
      AvoiderConfig c = base;
      c.selection.budget.max_corridor_tests = budget;
      ObstacleAvoider a(g, c);
      const Decision d = a.process(frame_of(left, depth, v));
      if (budget >= k) {
        // Not reached: the very same decision.
        ++unchanged;
        EXPECT_FALSE(d.budget_exhausted) << budget;
        EXPECT_EQ(d.counts.corridors_tested, k);
        ASSERT_EQ(d.source, ref.source) << budget;
        if (!d.hover()) {
          EXPECT_EQ(d.pixel, ref.pixel);
          EXPECT_EQ(d.free_distance_m, ref.free_distance_m);
          EXPECT_EQ(d.target_vehicle, ref.target_vehicle);
        }
        continue;
      }
      ++limited;
      EXPECT_TRUE(d.budget_exhausted) << budget;
      EXPECT_EQ(d.counts.corridors_tested, budget);
      EXPECT_LE(a.tested_corridors().size(), static_cast<size_t>(budget));
      if (d.hover()) {
        ++limited_hover;
        for (const TestedCorridor& t : a.tested_corridors()) EXPECT_FALSE(t.free);
        continue;
      }
      ++limited_found;
      // Never an untested target: the chosen ray is one of the corridors tested, found free,
      // and the brute force on the same depth and query agrees.
      const auto tested = std::find_if(
          a.tested_corridors().begin(), a.tested_corridors().end(),
          [&](const TestedCorridor& t) { return t.x_px == d.pixel.x() && t.y_px == d.pixel.y() && t.free; });
      EXPECT_NE(tested, a.tested_corridors().end()) << "untested target (" << d.pixel.x() << ", " << d.pixel.y() << ")";
      const CorridorResult bf = brute(a, d.pixel.x(), d.pixel.y());
      EXPECT_TRUE(bf.free) << "(" << d.pixel.x() << ", " << d.pixel.y() << ") budget " << budget;
      EXPECT_TRUE(d.target_vehicle.allFinite());
      EXPECT_GT(d.free_distance_m, a.query_for(d.pixel.x(), d.pixel.y()).decision_distance_m);
    }
    if (::testing::Test::HasFailure()) return;
  }
  std::printf("  %d budget-limited decisions (%d a tested free corridor, %d hover), %d unchanged\n", limited,
              limited_found, limited_hover, unchanged);
  // Both outcomes of a spent budget happened, so both were checked.
  EXPECT_GT(limited_found, 0);
  EXPECT_GT(limited_hover, 0);
}

TEST(Budget, TimeBudgetStopsTheSearchToo) {
  const StereoGeometry g = rig(320, 240);
  AvoiderConfig c;
  c.selection.budget.max_corridor_tests = 0;
  c.selection.budget.max_selection_us = 1e-3;  // 1 ns: spent before the first test
  ObstacleAvoider a(g, c);
  const Decision d = a.process(frame_of(texture(320, 240, 3), comb(g), {0, 0, 5}));
  EXPECT_TRUE(d.hover());
  EXPECT_TRUE(d.budget_exhausted);
  EXPECT_EQ(d.counts.corridors_tested, 0);
  // A generous one is not reached on a free frame.
  c.selection.budget.max_selection_us = 1e6;
  ObstacleAvoider b(g, c);
  const DepthImage open(320, 240, d_of(g, 80.0));
  const Decision e = b.process(frame_of(texture(320, 240, 3), open, {0, 0, 5}));
  EXPECT_EQ(e.source, DecisionSource::kVelocity);
  EXPECT_FALSE(e.budget_exhausted);
}

// test_all_candidates (test every candidate, no early stop) still honours the budget: stopped a
// few tests after the point where the early stop would have ended, it has already found the
// argmin, so it decides as the early-stopping search, and says the budget was spent.
TEST(Budget, AppliesWithTestAllCandidates) {
  const StereoGeometry g = rig(640, 480);
  DepthImage depth(640, 480, d_of(g, 80.0));  // open beyond τ, but a near box on the axis
  for (int y = 230; y < 250; ++y) {
    for (int x = 310; x < 330; ++x) depth.row(y)[x] = d_of(g, 8.0);
  }
  const cv::Mat left = texture(640, 480, 11);
  AvoiderConfig c;
  c.corridor.radius_m = 0.5;  // most corridors beside the box are seen and free
  c.selection.budget.max_corridor_tests = 0;
  c.selection.test_all_candidates = true;
  ObstacleAvoider all(g, c);
  const Decision d_all = all.process(frame_of(left, depth, {0, 0, 1}));
  c.selection.test_all_candidates = false;
  ObstacleAvoider early(g, c);
  const Decision d_early = early.process(frame_of(left, depth, {0, 0, 1}));
  ASSERT_EQ(d_all.source, DecisionSource::kQuadtree);
  ASSERT_EQ(d_early.source, DecisionSource::kQuadtree);
  ASSERT_EQ(d_all.pixel, d_early.pixel);  // the early stop keeps the argmin
  const int k = d_early.counts.corridors_tested;
  ASSERT_FALSE(d_all.budget_exhausted);
  ASSERT_EQ(d_all.counts.corridors_tested, 1 + d_all.counts.dark_cells);  // velocity + every cell
  ASSERT_LT(k + 5, d_all.counts.corridors_tested);

  c.selection.test_all_candidates = true;
  c.selection.budget.max_corridor_tests = k + 5;
  ObstacleAvoider limited(g, c);
  const Decision d = limited.process(frame_of(left, depth, {0, 0, 1}));
  EXPECT_TRUE(d.budget_exhausted);
  EXPECT_EQ(d.counts.corridors_tested, k + 5);
  EXPECT_EQ(d.source, DecisionSource::kQuadtree);
  EXPECT_EQ(d.pixel, d_early.pixel);
  EXPECT_EQ(d.target_vehicle, d_early.target_vehicle);
}

TEST(Budget, ValidationNamesTheField) {
  AvoiderConfig c;
  c.selection.budget.max_corridor_tests = -1;
  test::expect_error([&] { c.validate(); }, {"max_corridor_tests", "-1"});
  c.selection.budget.max_corridor_tests = (1 << 24) + 1;
  test::expect_error([&] { c.validate(); }, {"max_corridor_tests"});
  c = AvoiderConfig{};
  c.selection.budget.max_selection_us = -1;
  test::expect_error([&] { c.validate(); }, {"max_selection_us"});
  c.selection.budget.max_selection_us = std::nan("");
  test::expect_error([&] { c.validate(); }, {"max_selection_us"});
  c.selection.budget.max_selection_us = 2e7;
  test::expect_error([&] { c.validate(); }, {"max_selection_us"});
}

}  // namespace
