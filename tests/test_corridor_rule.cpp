// Tests of the corridor rule passed once per frame (corridor.hpp: CorridorConfig, CorridorRay,
// test_corridor(pyramid, geometry, rule, ray, slices, on_cell)):
//
//  1. The rule + ray overload decides as the CorridorQuery overload does, field for field, in
//     both models, and visits the same cells.
//  2. It refuses slices made for another z_near or τ (the query overload computes its own).
//  3. AvoiderConfig::corridor() gathers the avoider's fields; the defaults of AvoiderConfig,
//     CorridorQuery and CorridorConfig agree; query_for() gives the radius the avoider tested.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::AvoiderConfig;
using depthavoid::CorridorConfig;
using depthavoid::CorridorModel;
using depthavoid::CorridorQuery;
using depthavoid::CorridorRay;
using depthavoid::CorridorResult;
using depthavoid::CorridorSlices;
using depthavoid::DepthImage;
using depthavoid::DisparityPyramid;
using depthavoid::StereoGeometry;
using Rng = std::mt19937_64;

constexpr double kPi = 3.14159265358979323846;
double uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

StereoGeometry camera() { return StereoGeometry::from_fov(320, 240, 64.0 * kPi / 180.0, 0.30); }

/// Trunks at random depths on a far background, with invalid and sky patches.
DepthImage scene(const StereoGeometry& g, Rng& rng) {
  DepthImage d(g.width, g.height, depthavoid::test::code_of_depth(g, 80.0));
  for (int k = 0; k < 12; ++k) {
    const int x0 = static_cast<int>(uniform(rng, 0, g.width - 10)), w = static_cast<int>(uniform(rng, 3, 30));
    const int kind = static_cast<int>(uniform(rng, 0, 3));
    const std::int16_t v = kind == 0   ? DepthImage::kInvalid
                           : kind == 1 ? DepthImage::kInfinity
                                       : depthavoid::test::code_of_depth(g, uniform(rng, 3.0, 60.0));
    for (int y = 0; y < g.height; ++y) {
      for (int x = x0; x < std::min(g.width, x0 + w); ++x) d.at(x, y) = v;
    }
  }
  return d;
}

struct Visit {
  int level, i, j;
  depthavoid::CellOutcome outcome;
  bool operator==(const Visit& o) const { return level == o.level && i == o.i && j == o.j && outcome == o.outcome; }
};

TEST(CorridorRule, RuleAndRayDecideAsTheQuery) {
  const StereoGeometry g = camera();
  Rng rng = depthavoid::test::rng(11);
  int free = 0, blocked = 0, unseen = 0;
  for (int n = 0; n < 40; ++n) {
    const DepthImage depth = scene(g, rng);
    DisparityPyramid pyramid;
    pyramid.build(depth, 5);
    for (int k = 0; k < 25; ++k) {
      CorridorQuery q;
      q.x_px = uniform(rng, -20, g.width + 20);
      q.y_px = uniform(rng, -20, g.height + 20);
      q.radius_m = uniform(rng, 0.2, 2.5);
      q.decision_distance_m = uniform(rng, 3.0, 50.0);
      q.model = uniform(rng, 0, 1) < 0.3 ? CorridorModel::kPaper : CorridorModel::kSafe;
      q.near_distance_m = uniform(rng, 2.0, 8.0);
      q.max_unseen_fraction = uniform(rng, 0.0, 0.3);
      q.allow_outside_image = uniform(rng, 0, 1) < 0.3;
      std::vector<Visit> by_query, by_rule;
      const CorridorResult a =
          depthavoid::test_corridor(pyramid, g, q, [&](int l, int i, int j, depthavoid::CellOutcome o) {
            by_query.push_back({l, i, j, o});
          });
      const CorridorConfig rule{q.model, 99.0, 999.0, q.near_distance_m, q.max_unseen_fraction, q.allow_outside_image};
      const CorridorRay ray{q.x_px, q.y_px, q.radius_m, q.decision_distance_m};
      const CorridorResult b =
          depthavoid::test_corridor(pyramid, g, rule, ray, CorridorSlices(q.near_distance_m, q.decision_distance_m),
                                    [&](int l, int i, int j, depthavoid::CellOutcome o) {
                                      by_rule.push_back({l, i, j, o});
                                    });
      EXPECT_EQ(a.free, b.free);
      EXPECT_EQ(a.obstacle_distance_m, b.obstacle_distance_m);
      EXPECT_EQ(a.evidence, b.evidence);
      EXPECT_EQ(a.unseen_fraction, b.unseen_fraction);
      EXPECT_EQ(a.leaves_image, b.leaves_image);
      EXPECT_EQ(a.seen, b.seen);
      EXPECT_EQ(a.cells_visited, b.cells_visited);
      EXPECT_TRUE(by_query == by_rule);
      (a.free ? free : !a.seen ? unseen : blocked) += 1;
    }
  }
  EXPECT_GT(free, 50);
  EXPECT_GT(blocked, 50);
  EXPECT_GT(unseen, 50);
}

TEST(CorridorRule, SlicesOfOtherDistancesAreRefused) {
  const StereoGeometry g = camera();
  Rng rng = depthavoid::test::rng(12);
  DisparityPyramid pyramid;
  pyramid.build(scene(g, rng), 5);
  const CorridorConfig rule;  // safe model, z_near 5 m
  const CorridorRay ray{160, 120, 1.5, 30.0};
  const auto none = [](int, int, int, depthavoid::CellOutcome) {};
  EXPECT_NO_THROW(depthavoid::test_corridor(pyramid, g, rule, ray, CorridorSlices(5.0, 30.0), none));
  depthavoid::test::expect_error(
      [&] { depthavoid::test_corridor(pyramid, g, rule, ray, CorridorSlices(5.0, 31.0), none); },
      {"slices", "tau = 31"});
  depthavoid::test::expect_error(
      [&] { depthavoid::test_corridor(pyramid, g, rule, ray, CorridorSlices(4.0, 30.0), none); },
      {"slices", "z_near = 4"});
  depthavoid::test::expect_error([&] { depthavoid::test_corridor(pyramid, g, rule, ray, CorridorSlices(), none); },
                                 {"slices"});
  // The paper model reads no slices.
  CorridorConfig paper = rule;
  paper.model = CorridorModel::kPaper;
  EXPECT_NO_THROW(depthavoid::test_corridor(pyramid, g, paper, ray, CorridorSlices(), none));
  // The ray and the rule are checked.
  depthavoid::test::expect_error(
      [&] {
        depthavoid::test_corridor(pyramid, g, rule, CorridorRay{160, 120, -1.0, 30.0}, CorridorSlices(5.0, 30.0), none);
      },
      {"radius_m", "-1"});
  CorridorConfig bad = rule;
  bad.max_unseen_fraction = 2.0;
  depthavoid::test::expect_error(
      [&] { depthavoid::test_corridor(pyramid, g, bad, ray, CorridorSlices(5.0, 30.0), none); },
      {"max_unseen_fraction", "2"});
}

TEST(CorridorRule, OneSetOfDefaults) {
  const AvoiderConfig a;
  const CorridorConfig c;
  const CorridorQuery q;
  EXPECT_EQ(a.corridor.model, c.model);
  EXPECT_EQ(a.corridor.radius_m, c.radius_m);
  EXPECT_EQ(a.corridor.decision_distance_m, c.decision_distance_m);
  EXPECT_EQ(a.corridor.near_distance_m, c.near_distance_m);
  EXPECT_EQ(a.corridor.max_unseen_fraction, c.max_unseen_fraction);
  EXPECT_EQ(a.corridor.allow_outside_image, c.allow_outside_image);
  EXPECT_EQ(q.model, c.model);
  EXPECT_EQ(q.radius_m, c.radius_m);
  EXPECT_EQ(q.decision_distance_m, c.decision_distance_m);
  EXPECT_EQ(q.near_distance_m, c.near_distance_m);
  EXPECT_EQ(q.max_unseen_fraction, c.max_unseen_fraction);
  EXPECT_EQ(q.allow_outside_image, c.allow_outside_image);
}

// CorridorConfig::validate names the struct and the first field out of range; the defaults pass.
TEST(CorridorRule, TheRuleIsValidated) {
  EXPECT_NO_THROW(CorridorConfig{}.validate());
  CorridorConfig c;
  c.radius_m = -1.0;
  depthavoid::test::expect_error([&] { c.validate(); }, {"CorridorConfig.radius_m", "-1", ">= 0 m"});
  c = CorridorConfig{};
  c.decision_distance_m = 0.0;
  depthavoid::test::expect_error([&] { c.validate(); }, {"CorridorConfig.decision_distance_m", "> 0 m"});
  c = CorridorConfig{};
  c.near_distance_m = std::numeric_limits<double>::infinity();
  depthavoid::test::expect_error([&] { c.validate("AvoiderConfig"); }, {"AvoiderConfig.near_distance_m"});
  c = CorridorConfig{};
  c.max_unseen_fraction = 1.5;
  depthavoid::test::expect_error([&] { c.validate(); }, {"CorridorConfig.max_unseen_fraction", "out of range"});
}

TEST(CorridorRule, AvoiderTestsWithItsRuleAndQueryFor) {
  AvoiderConfig a;
  a.corridor.model = CorridorModel::kSafe;
  a.corridor.radius_m = 1.25;
  a.corridor.decision_distance_m = 25.0;
  a.selection.target_distance_m = 20.0;
  a.corridor.near_distance_m = 6.0;
  a.corridor.max_unseen_fraction = 0.1;
  a.corridor.allow_outside_image = true;

  // Every corridor the avoider tested had query_for's radius, τ, and verdict.
  const StereoGeometry g = camera();
  Rng rng = depthavoid::test::rng(13);
  a.stages.tracker.enabled = false;
  depthavoid::ObstacleAvoider avoider(g, a);
  depthavoid::Frame f;
  f.depth = scene(g, rng);
  f.left = depthavoid::test::noise_image(g.width, g.height, 3);
  f.v_cam = Eigen::Vector3d(1.0, 0.0, 3.0);
  const depthavoid::Decision d = avoider.process(f);
  ASSERT_FALSE(avoider.tested_corridors().empty());
  EXPECT_GT(d.decision_distance_m, a.corridor.decision_distance_m - 1e-12);
  for (const depthavoid::TestedCorridor& t : avoider.tested_corridors()) {
    const CorridorQuery q = avoider.query_for(t.x_px, t.y_px);
    EXPECT_EQ(q.radius_m, t.radius_m);
    EXPECT_GE(q.radius_m, a.corridor.radius_m);  // widened by the path offset (about 0 on the velocity's ray)
    EXPECT_EQ(q.decision_distance_m, d.decision_distance_m);
    EXPECT_EQ(q.near_distance_m, 6.0);
    const CorridorResult r = depthavoid::test_corridor(avoider.pyramid(), g, q);
    EXPECT_EQ(r.free, t.free);
    EXPECT_EQ(r.seen, t.seen);
  }
}

}  // namespace
