// Tests of the goal steering functions (selectors/goal.hpp; docs/algorithm.md, step 0):
//
//  1. The paper model's goal pixel is the direct projection of the goal's direction.
//  2. footprint_observable against the cross-section sampled in 3-D (points of the cylinder on
//     the z_near plane, projected), not the bounding-box formula it uses.
//  3. The safe model: a goal in view with an observable footprint is its own pixel; a goal out of
//     view gives a clamped pixel on the segment toward it whose footprint is observable and which
//     lies within a pixel of the boundary that a dense walk along the segment finds.
//  4. The arc rule's range against L = max(r, D·sin α / sin β) with the angles from acos, and
//     the arcs it bounds.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include <Eigen/Geometry>

#include "depthavoid/core/selectors/goal.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::CorridorModel;
using depthavoid::GoalPixel;
using depthavoid::GoalSearchConfig;
using depthavoid::StereoGeometry;

constexpr double kPi = 3.14159265358979323846;
double deg(double a) { return a * kPi / 180.0; }

StereoGeometry camera() { return depthavoid::test::paper_rig(320, 240); }

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Eigen::Vector3d random_direction(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  while (!(v.norm() > 1e-3)) v = Eigen::Vector3d(n(rng), n(rng), n(rng));
  return v;
}

/// The pinhole projection, written out (not StereoGeometry's).
Eigen::Vector2d project(const StereoGeometry& g, const Eigen::Vector3d& p) {
  return {g.cx_px + g.focal_px * p.x() / p.z(), g.cy_px + g.focal_px * p.y() / p.z()};
}

bool on_image(const StereoGeometry& g, const Eigen::Vector2d& p) {
  return p.x() >= -0.5 && p.y() >= -0.5 && p.x() < g.width - 0.5 && p.y() < g.height - 0.5;
}

/// The bounding box (px: x_min, x_max, y_min, y_max) of the corridor's cross-section at depth
/// z: points of the cylinder of radius r around the ray of pixel (x, y) whose z is `z`, projected,
/// sampled around the cylinder.
Eigen::Vector4d sampled_box(const StereoGeometry& g, double x, double y, double r, double z) {
  const Eigen::Vector3d u = Eigen::Vector3d((x - g.cx_px) / g.focal_px, (y - g.cy_px) / g.focal_px, 1.0).normalized();
  const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
  Eigen::Vector4d box(std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                      std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity());
  constexpr int kSamples = 20000;
  for (int k = 0; k < kSamples; ++k) {
    const double th = 2.0 * kPi * k / kSamples;
    const Eigen::Vector3d off = r * (std::cos(th) * e1 + std::sin(th) * e2);
    const Eigen::Vector3d p = ((z - off.z()) / u.z()) * u + off;  // on the cylinder, p.z() = z
    const Eigen::Vector2d px = project(g, p);
    box[0] = std::min(box[0], px.x());
    box[1] = std::max(box[1], px.x());
    box[2] = std::min(box[2], px.y());
    box[3] = std::max(box[3], px.y());
  }
  return box;
}

double distance_to_integer(double v) { return std::abs(v - std::round(v)); }

// ---- 1. the paper model ----------------------------------------------------------------------

TEST(Goal, PaperModelReturnsTheDirectProjection) {
  const StereoGeometry g = camera();
  GoalSearchConfig c;
  c.model = CorridorModel::kPaper;
  std::mt19937_64 rng = depthavoid::test::rng(1);
  int in_view = 0, out_of_view = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d dir = random_direction(rng);
    int radius_calls = 0;
    const auto radius = [&](double, double) {
      ++radius_calls;
      return 1.5;
    };
    const std::optional<GoalPixel> got = depthavoid::goal_pixel(g, c, dir, radius);
    EXPECT_EQ(radius_calls, 0);  // the paper model has no footprint rule
    if (dir.z() > 0 && on_image(g, project(g, dir))) {
      ++in_view;
      ASSERT_TRUE(got.has_value()) << dir.transpose();
      EXPECT_NEAR((got->pixel - project(g, dir)).norm(), 0.0, 1e-9);
      EXPECT_FALSE(got->clamped);
    } else {
      ++out_of_view;
      EXPECT_FALSE(got.has_value()) << dir.transpose();
    }
  }
  EXPECT_GT(in_view, 100);
  EXPECT_GT(out_of_view, 100);
}

TEST(Goal, PixelOfDirection) {
  const StereoGeometry g = camera();
  EXPECT_FALSE(depthavoid::pixel_of_direction(g, {0.0, 0.0, -1.0}).has_value());
  EXPECT_FALSE(depthavoid::pixel_of_direction(g, {1.0, 0.0, 0.0}).has_value());
  const Eigen::Vector3d ahead(0.1, -0.05, 1.0);
  ASSERT_TRUE(depthavoid::pixel_of_direction(g, ahead).has_value());
  EXPECT_NEAR((*depthavoid::pixel_of_direction(g, ahead) - project(g, ahead)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((*depthavoid::pixel_of_direction(g, 7.0 * ahead) - project(g, ahead)).norm(), 0.0, 1e-9);
}

// ---- 2. the footprint ------------------------------------------------------------------------

TEST(Goal, FootprintObservableMatchesTheSampledCrossSection) {
  const StereoGeometry g = camera();
  std::mt19937_64 rng = depthavoid::test::rng(2);
  int observable = 0, not_observable = 0, compared = 0;
  for (int i = 0; i < 3000; ++i) {
    GoalSearchConfig c;
    c.near_distance_m = uniform(rng, 2.0, 12.0);
    c.unseen_left_columns = std::uniform_int_distribution<int>(0, 20)(rng);
    c.unseen_right_columns = std::uniform_int_distribution<int>(0, 20)(rng);
    const double x = uniform(rng, -0.2 * g.width, 1.2 * g.width), y = uniform(rng, -0.2 * g.height, 1.2 * g.height);
    const double r = uniform(rng, 0.1, 3.0);
    const Eigen::Vector4d box = sampled_box(g, x, y, r, c.near_distance_m);
    // Integer pixel positions are what the rule counts: skip boxes whose edges the sampling
    // cannot place on the right side of an integer.
    if (distance_to_integer(box[0]) < 1e-4 || distance_to_integer(box[1]) < 1e-4 ||
        distance_to_integer(box[2]) < 1e-4 || distance_to_integer(box[3]) < 1e-4) {
      continue;
    }
    ++compared;
    const bool expected = std::ceil(box[0]) >= c.unseen_left_columns &&
                          std::floor(box[1]) <= g.width - 1 - c.unseen_right_columns && std::ceil(box[2]) >= 0 &&
                          std::floor(box[3]) <= g.height - 1;
    (expected ? observable : not_observable) += 1;
    EXPECT_EQ(depthavoid::footprint_observable(g, c, x, y, r), expected)
        << "ray (" << x << ", " << y << ") r " << r << " z_near " << c.near_distance_m << " box " << box.transpose()
        << " blind " << c.unseen_left_columns << " / " << c.unseen_right_columns;
  }
  EXPECT_GT(compared, 2500);
  EXPECT_GT(observable, 200);
  EXPECT_GT(not_observable, 200);
}

TEST(Goal, BlindColumnsNarrowTheObservableRange) {
  const StereoGeometry g = camera();
  const GoalSearchConfig open;
  GoalSearchConfig blind;
  blind.unseen_left_columns = 16;
  const double r = 1.0, step = 0.25;
  // The first observable ray from the left on the centre row: its footprint's left edge (from the
  // sampled box) is right of the last unseen column, the previous ray's is not.
  for (const GoalSearchConfig& c : {open, blind}) {
    double x = 0.0;
    while (x < g.cx_px && !depthavoid::footprint_observable(g, c, x, g.cy_px, r)) x += step;
    ASSERT_GT(x, 0.0);
    ASSERT_LT(x, g.cx_px);
    const double last_unseen = c.unseen_left_columns - 1.0;
    EXPECT_GT(sampled_box(g, x, g.cy_px, r, c.near_distance_m)[0], last_unseen);
    EXPECT_LE(sampled_box(g, x - step, g.cy_px, r, c.near_distance_m)[0], last_unseen + 1e-6);
  }
}

// ---- 3. the goal pixel of the safe model -------------------------------------------------------

/// Where goal_pixel's segment ends, computed here: the projection, moved in to 4 f from the
/// centre, or 4 f out to the side for a goal beside or behind.
Eigen::Vector2d expected_far(const StereoGeometry& g, const Eigen::Vector3d& dir) {
  const Eigen::Vector2d centre(g.cx_px, g.cy_px);
  if (!(dir.z() > 1e-6 * dir.norm())) return centre + Eigen::Vector2d((dir.x() >= 0 ? 4.0 : -4.0) * g.focal_px, 0.0);
  const Eigen::Vector2d p = project(g, dir);
  const double reach = (p - centre).norm();
  return reach > 4.0 * g.focal_px ? Eigen::Vector2d(centre + (p - centre) * (4.0 * g.focal_px / reach)) : p;
}

TEST(Goal, FarPointOfTheSegment) {
  const StereoGeometry g = camera();
  std::mt19937_64 rng = depthavoid::test::rng(3);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d dir = random_direction(rng);
    const Eigen::Vector2d far = depthavoid::goal_far_point(g, dir);
    EXPECT_NEAR((far - expected_far(g, dir)).norm(), 0.0, 1e-9 * g.focal_px) << dir.transpose();
    EXPECT_LE((far - Eigen::Vector2d(g.cx_px, g.cy_px)).norm(), 4.0 * g.focal_px * (1 + 1e-12));
  }
}

TEST(Goal, GoalInViewIsItsOwnPixel) {
  const StereoGeometry g = camera();
  const GoalSearchConfig c;
  const Eigen::Vector3d dir(0.05, 0.02, 1.0);
  const std::optional<GoalPixel> got = depthavoid::goal_pixel(g, c, dir, [](double, double) { return 1.5; });
  ASSERT_TRUE(got.has_value());
  EXPECT_FALSE(got->clamped);
  EXPECT_NEAR((got->pixel - project(g, dir)).norm(), 0.0, 1e-9);
}

TEST(Goal, ClampedPixelIsObservableAndOnTheBoundary) {
  const StereoGeometry g = camera();
  const Eigen::Vector2d centre(g.cx_px, g.cy_px);
  std::mt19937_64 rng = depthavoid::test::rng(4);
  int clamped = 0;
  for (int i = 0; i < 400; ++i) {
    GoalSearchConfig c;
    c.near_distance_m = uniform(rng, 5.0, 10.0);
    c.unseen_left_columns = std::uniform_int_distribution<int>(0, 12)(rng);
    // A radius that grows away from the centre, as the path offset does for a ray off the heading.
    const double r0 = uniform(rng, 0.5, 1.5), growth = uniform(rng, 0.0, 0.01);
    const auto radius = [&](double x, double y) { return r0 + growth * std::hypot(x - centre.x(), y - centre.y()); };
    const Eigen::Vector3d dir = random_direction(rng);
    const std::optional<GoalPixel> got = depthavoid::goal_pixel(g, c, dir, radius);
    ASSERT_TRUE(depthavoid::footprint_observable(g, c, centre.x(), centre.y(), radius(centre.x(), centre.y())));
    ASSERT_TRUE(got.has_value());
    const Eigen::Vector2d far = expected_far(g, dir);
    if (!got->clamped) {
      // Its own ray: in view, and observable.
      EXPECT_GT(dir.z(), 0.0);
      EXPECT_NEAR((got->pixel - project(g, dir)).norm(), 0.0, 1e-9);
      EXPECT_TRUE(depthavoid::footprint_observable(g, c, got->pixel.x(), got->pixel.y(),
                                                   radius(got->pixel.x(), got->pixel.y())));
      continue;
    }
    ++clamped;
    const Eigen::Vector2d p = got->pixel;
    EXPECT_TRUE(depthavoid::footprint_observable(g, c, p.x(), p.y(), radius(p.x(), p.y())));
    // On the segment from the centre toward the far point.
    const Eigen::Vector2d seg = far - centre;
    const double t = (p - centre).dot(seg) / seg.squaredNorm();
    EXPECT_GE(t, 0.0);
    EXPECT_LE(t, 1.0);
    EXPECT_NEAR((centre + t * seg - p).norm(), 0.0, 1e-6);
    // A dense walk (0.05 px steps) from the centre to the first unobservable point.
    const double step = 0.05 / seg.norm();
    double s = 0.0;
    while (s + step <= 1.0) {
      const Eigen::Vector2d q = centre + (s + step) * seg;
      if (!depthavoid::footprint_observable(g, c, q.x(), q.y(), radius(q.x(), q.y()))) break;
      s += step;
    }
    EXPECT_LT(((centre + s * seg) - p).norm(), 1.0) << "dir " << dir.transpose() << " got " << p.transpose();
  }
  EXPECT_GT(clamped, 200);
}

TEST(Goal, NoObservableCorridorGivesNoPixel) {
  const StereoGeometry g = camera();
  const GoalSearchConfig c;
  // r = 20 m at z_near = 5 m: the footprint is wider than the image everywhere.
  const auto huge = [](double, double) { return 20.0; };
  EXPECT_FALSE(depthavoid::goal_pixel(g, c, Eigen::Vector3d(0.0, 0.0, 1.0), huge).has_value());
  EXPECT_FALSE(depthavoid::goal_pixel(g, c, Eigen::Vector3d(1.0, 0.0, 0.0), huge).has_value());
}

TEST(Goal, GoalBehindIsClampedTowardItsSide) {
  const StereoGeometry g = camera();
  const GoalSearchConfig c;
  const auto radius = [](double, double) { return 1.5; };
  for (const double side : {-1.0, 1.0}) {
    const std::optional<GoalPixel> got = depthavoid::goal_pixel(g, c, Eigen::Vector3d(side, 0.3, -1.0), radius);
    ASSERT_TRUE(got.has_value());
    EXPECT_TRUE(got->clamped);
    EXPECT_EQ(got->pixel.y(), g.cy_px);  // the side point is on the centre row
    EXPECT_GT(side * (got->pixel.x() - g.cx_px), 10.0);
  }
}

// ---- 4. the arc rule -------------------------------------------------------------------------

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
}

TEST(Goal, ArcRuleAgainstTheFormula) {
  std::mt19937_64 rng = depthavoid::test::rng(5);
  int capped = 0, at_least_r = 0, uncapped = 0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d heading = random_direction(rng), ray = random_direction(rng), goal = random_direction(rng);
    const double D = uniform(rng, 1.0, 100.0), r = uniform(rng, 0.5, 3.0);
    const double alpha = angle_between(heading, ray), beta = angle_between(heading, goal);
    const double sin_a = std::sin(alpha), sin_b = beta >= kPi / 2 ? 1.0 : std::sin(beta);
    if (std::abs(sin_a - sin_b) < 1e-9 || std::abs(beta - kPi / 2) < 1e-9) continue;  // ties
    const double L = depthavoid::goal_max_range_m(heading, ray, goal, D, r);
    if (!(sin_a < sin_b)) {
      EXPECT_EQ(L, std::numeric_limits<double>::infinity());
      ++uncapped;
      continue;
    }
    const double expected = std::max(r, D * sin_a / sin_b);
    EXPECT_NEAR(L, expected, 1e-9 * expected) << "alpha " << alpha << " beta " << beta;
    if (expected > r) {
      ++capped;
      // The pure-pursuit arc onto the target, L / (2 sin α), is as wide as the arc through the
      // goal, D / (2 sin β): no wider, and no narrower than needed.
      EXPECT_NEAR(L / (2.0 * sin_a), D / (2.0 * sin_b), 1e-9 * D / sin_b);
    } else {
      ++at_least_r;
    }
  }
  EXPECT_GT(capped, 500);
  EXPECT_GT(at_least_r, 50);
  EXPECT_GT(uncapped, 500);
}

TEST(Goal, ArcRuleTakesAGoalAbeamOrBehindAsSinBetaOne) {
  const Eigen::Vector3d heading(0.0, 0.0, 1.0);
  const Eigen::Vector3d ray(std::sin(deg(30.0)), 0.0, std::cos(deg(30.0)));
  // Abeam: sin β = 1 either way; behind at 150°: sin β would be ½, but it counts as 1.
  EXPECT_NEAR(depthavoid::goal_max_range_m(heading, ray, {1.0, 0.0, 0.0}, 40.0, 1.0), 20.0, 1e-9);
  EXPECT_NEAR(depthavoid::goal_max_range_m(heading, ray, {std::sin(deg(150.0)), 0.0, std::cos(deg(150.0))}, 40.0, 1.0),
              20.0, 1e-9);
  // Ahead at 60°: L = 40 · ½ / (√3/2).
  EXPECT_NEAR(depthavoid::goal_max_range_m(heading, ray, {std::sin(deg(60.0)), 0.0, std::cos(deg(60.0))}, 40.0, 1.0),
              40.0 * 0.5 / std::sqrt(0.75), 1e-9);
  // The ray turns further than the goal: no cap.
  EXPECT_EQ(depthavoid::goal_max_range_m(heading, ray, {std::sin(deg(20.0)), 0.0, std::cos(deg(20.0))}, 40.0, 1.0),
            std::numeric_limits<double>::infinity());
  // Lengths do not matter.
  EXPECT_NEAR(depthavoid::goal_max_range_m(3.0 * heading, 0.2 * ray, {5.0, 0.0, 0.0}, 40.0, 1.0), 20.0, 1e-9);
}

}  // namespace
