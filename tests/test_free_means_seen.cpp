// Tests of the safe corridor model, "free means seen" (docs/algorithm.md):
//
//  1. The pyramid's coverage table against a direct count.
//  2. The exact cross-section: the library's quadratic form against the cylinder in 3-D, and the
//     corner obstacle at 0.95 r that eq. 10 misses.
//  3. The pyramid search against the brute-force reference (exact cylinder over every pixel,
//     out-of-image and invalid positions counted per depth slice) on random cases: never free
//     where the reference is not, and the same distance when both are free.
//  4. The path onto a new ray: path_offset_m against a step-by-step integration of the vehicle.
//  5. Hand-built cases through the avoider: the image border, the matcher's blind band, an
//     all-invalid corridor, the curved-path trunk, the target on a wall at 30.35 m, τ raised
//     to the stopping distance, the sticky hover hint, the out-of-view goal, and validation.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/flight_path.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/sim/renderer.hpp"
#include "depthavoid/sim/scene.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::AvoiderConfig;
using depthavoid::CorridorConfig;
using depthavoid::CorridorModel;
using depthavoid::CorridorQuery;
using depthavoid::CorridorResult;
using depthavoid::Decision;
using depthavoid::DecisionSource;
using depthavoid::DepthImage;
using depthavoid::DisparityPyramid;
using depthavoid::Frame;
using depthavoid::ObstacleAvoider;
using depthavoid::StereoGeometry;
using depthavoid::VehicleLimits;
using depthavoid::YawHint;
using Rng = std::mt19937_64;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
constexpr std::int16_t kSky = DepthImage::kInfinity;
constexpr std::int16_t kInvalid = DepthImage::kInvalid;

double deg(double a) { return a * kPi / 180.0; }
double uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
int uniform_int(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
bool chance(Rng& rng, double p) { return std::bernoulli_distribution(p)(rng); }

/// The paper's camera (64° horizontal, b = 0.30 m).
StereoGeometry paper_camera(int w, int h) { return StereoGeometry::from_fov(w, h, deg(64.0), 0.30); }

std::int16_t d_of(const StereoGeometry& g, double z) {
  return static_cast<std::int16_t>(std::lround(16.0 * g.bf() / z));
}
double z_of(const StereoGeometry& g, std::int16_t d) { return depthavoid::detail::depth_of(d, g); }

CorridorQuery safe_query(double x, double y, double r, double tau) {
  CorridorQuery q;
  q.x_px = x;
  q.y_px = y;
  q.radius_m = r;
  q.decision_distance_m = tau;
  return q;
}

cv::Mat texture(int w, int h, std::uint64_t seed) {
  cv::Mat m(h, w, CV_8UC1);
  cv::RNG r(seed);
  r.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

Frame frame_of(const DepthImage& depth, const Eigen::Vector3d& v, std::optional<Eigen::Vector3d> goal = std::nullopt) {
  Frame f;
  f.left = texture(depth.width(), depth.height(), 7);  // textured: sky detection never fires
  f.depth = depth;
  f.v_cam = v;
  f.goal_direction_cam = goal;
  return f;
}

// =============================================================================================
// 1. The coverage table
// =============================================================================================

TEST(CoverageTable, CountsTheValidPixelsOfEveryBlockRectangle) {
  Rng rng = depthavoid::test::rng(91);
  for (int image = 0; image < 200; ++image) {
    const int w = uniform_int(rng, 1, 70), h = uniform_int(rng, 1, 50);
    DepthImage depth(w, h);
    const double p_invalid = uniform(rng, 0.0, 1.0);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        depth.at(x, y) = chance(rng, p_invalid) ? kInvalid : static_cast<std::int16_t>(uniform_int(rng, 0, 300));
    const DisparityPyramid pyramid(depth, uniform_int(rng, 0, 5));
    ASSERT_EQ(pyramid.coverage_width(), (w + 1) / 2);
    ASSERT_EQ(pyramid.coverage_height(), (h + 1) / 2);
    for (int k = 0; k < 20; ++k) {
      const int bx0 = uniform_int(rng, 0, pyramid.coverage_width() - 1);
      const int bx1 = uniform_int(rng, bx0, pyramid.coverage_width() - 1);
      const int by0 = uniform_int(rng, 0, pyramid.coverage_height() - 1);
      const int by1 = uniform_int(rng, by0, pyramid.coverage_height() - 1);
      int expected = 0;
      for (int y = 2 * by0; y <= std::min(2 * by1 + 1, h - 1); ++y)
        for (int x = 2 * bx0; x <= std::min(2 * bx1 + 1, w - 1); ++x) expected += depth.at(x, y) >= 0;
      ASSERT_EQ(pyramid.valid_in_blocks(bx0, by0, bx1, by1), expected)
          << w << "x" << h << " top " << pyramid.top_level() << " blocks " << bx0 << ".." << bx1 << " x " << by0 << ".."
          << by1;
    }
  }
}

// =============================================================================================
// 2. The exact cross-section
// =============================================================================================

// The quadratic form the pyramid search uses, written out from the cylinder |P × u| ≤ r, must
// agree with the 3-D distance for every pixel that is not within rounding of the boundary.
TEST(SafeCrossSection, QuadraticFormIsTheCylinder) {
  Rng rng = depthavoid::test::rng(92);
  int inside = 0, outside = 0;
  for (int k = 0; k < 20000; ++k) {
    const int w = uniform_int(rng, 40, 1280), h = uniform_int(rng, 30, 960);
    const StereoGeometry g = StereoGeometry::from_fov(w, h, deg(uniform(rng, 30.0, 150.0)), 0.3);
    const double xp = uniform(rng, -0.3 * w, 1.3 * w), yp = uniform(rng, -0.3 * h, 1.3 * h);
    const double r = uniform(rng, 0.1, 5.0), z = uniform(rng, 1.0, 80.0);
    const double reach = 2.0 * g.focal_px * r / z * (1.0 + std::hypot(xp - g.cx_px, yp - g.cy_px) / g.focal_px);
    const double x = xp + uniform(rng, -reach, reach), y = yp + uniform(rng, -reach, reach);
    const depthavoid::CorridorQuadric quad = depthavoid::corridor_quadric(g, xp, yp, CorridorModel::kSafe);
    const double form = quad(x - xp, y - yp) / ((r / z) * (r / z));
    const Eigen::Vector3d u = g.point_from_pixel(xp, yp, 1.0).normalized();
    const Eigen::Vector3d p = g.point_from_pixel(x, y, z);
    const double dist = (p - p.dot(u) * u).norm() / r;  // written independently of the library
    if (std::abs(dist * dist - 1.0) < 1e-9) continue;
    EXPECT_EQ(form <= 1.0, dist <= 1.0) << "form " << form << " distance/r " << dist;
    EXPECT_NEAR(form, dist * dist, 1e-9 * std::max(1.0, form));
    (dist <= 1.0 ? inside : outside) += 1;
  }
  EXPECT_GT(inside, 1000);
  EXPECT_GT(outside, 1000);
}

// An obstacle 0.95 r from the axis of a ray near the image corner, on the radial line through
// the principal point: inside the cylinder, but outside eq. 10's axis-aligned ellipse (about
// 0.91 of the cylinder there).
TEST(SafeCrossSection, CornerObstacleAt095RadiusBlocksOnlyTheSafeModel) {
  const StereoGeometry g = paper_camera(320, 240);
  const double xp = 30.0, yp = 25.0, r = 1.5, z_target = 15.0;
  const Eigen::Vector3d u = g.point_from_pixel(xp, yp, 1.0).normalized();
  // In the plane of depth Z a radial offset s from the axis point is s·cos θ from the axis
  // (cos θ = u_z), so s = 0.95 r / cos θ puts the point 0.95 r from it.
  const Eigen::Vector3d axis_point = g.point_from_pixel(xp, yp, z_target);
  const Eigen::Vector2d radial = Eigen::Vector2d(xp - g.cx_px, yp - g.cy_px).normalized();
  const double s = -0.95 * r / u.z();  // inward, so that the pixel stays in the image
  const Eigen::Vector3d p(axis_point.x() + s * radial.x(), axis_point.y() + s * radial.y(), z_target);
  const Eigen::Vector2d px = g.pixel_from_point(p);
  const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
  ASSERT_TRUE(x >= 0 && y >= 0 && x < g.width && y < g.height) << x << ", " << y;
  DepthImage depth(g.width, g.height, kSky);
  depth.at(x, y) = d_of(g, z_target);
  const double z = z_of(g, depth.at(x, y));
  // The pixel as encoded is inside the cylinder and outside eq. 10's ellipse.
  const Eigen::Vector3d q = g.point_from_pixel(x, y, z);
  const double dist = (q - q.dot(u) * u).norm();
  ASSERT_GT(dist, 0.9 * r);
  ASSERT_LT(dist, r);
  const Eigen::Vector2d axes = depthavoid::corridor_ellipse_px(g, xp, yp, r, z);
  ASSERT_GT(std::pow((x - xp) / axes.x(), 2) + std::pow((y - yp) / axes.y(), 2), 1.0);

  const DisparityPyramid pyramid(depth, 5);
  const CorridorQuery query = safe_query(xp, yp, r, 30.0);
  CorridorConfig safe;
  safe.allow_outside_image = true;  // the corner corridor leaves the image: isolate the geometry
  safe.max_unseen_fraction = 1.0;
  CorridorConfig paper = safe;
  paper.model = CorridorModel::kPaper;
  for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, safe, query),
                                    depthavoid::test_corridor_brute_force(depth, g, safe, query)}) {
    EXPECT_FALSE(res.free);
    EXPECT_DOUBLE_EQ(res.obstacle_distance_m, z);
  }
  for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, paper, query),
                                    depthavoid::test_corridor_brute_force(depth, g, paper, query)}) {
    EXPECT_TRUE(res.free);
    EXPECT_EQ(res.obstacle_distance_m, kInf);
  }
}

// =============================================================================================
// 3. The pyramid search against the brute force
// =============================================================================================

struct RandomCase {
  DepthImage depth;
  StereoGeometry g;
  int top = 0;
};

/// Random depth images with the structures that matter here: far background, sky, invalid
/// holes and bands, near blobs, and noise.
RandomCase random_case(Rng& rng) {
  RandomCase c;
  const int w = uniform_int(rng, 8, 96), h = uniform_int(rng, 6, 72);
  c.g = StereoGeometry::from_fov(w, h, deg(uniform(rng, 40.0, 120.0)), uniform(rng, 0.05, 0.5));
  c.g.cx_px += uniform(rng, -0.1, 0.1) * w;
  c.g.cy_px += uniform(rng, -0.1, 0.1) * h;
  if (chance(rng, 0.2)) c.g.doffs_px = uniform(rng, 0.0, 4.0);
  c.depth = DepthImage(w, h, chance(rng, 0.3) ? kSky : d_of(c.g, uniform(rng, 20.0, 200.0)));
  const int blobs = uniform_int(rng, 0, 8);
  for (int b = 0; b < blobs; ++b) {
    const int x0 = uniform_int(rng, -4, w - 1), y0 = uniform_int(rng, -4, h - 1);
    const int x1 = x0 + uniform_int(rng, 1, std::max(2, w / 2)), y1 = y0 + uniform_int(rng, 1, std::max(2, h / 2));
    const int kind = uniform_int(rng, 0, 3);
    const std::int16_t v = kind == 0   ? kInvalid
                           : kind == 1 ? kSky
                                       : std::max<std::int16_t>(1, d_of(c.g, uniform(rng, 2.0, 60.0)));
    for (int y = std::max(0, y0); y < std::min(h, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(w, x1); ++x) c.depth.at(x, y) = v;
  }
  if (chance(rng, 0.3)) {  // a matcher's blind band
    const int band = uniform_int(rng, 1, w / 3 + 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < band; ++x) c.depth.at(x, y) = kInvalid;
  }
  const double noise = chance(rng, 0.5) ? uniform(rng, 0.0, 0.2) : 0.0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (chance(rng, noise)) c.depth.at(x, y) = chance(rng, 0.5) ? kInvalid : d_of(c.g, uniform(rng, 3.0, 100.0));
  c.top = uniform_int(rng, 0, 6);
  return c;
}

/// True when some obstacle pixel lies within rounding (1e-9 r) of the cylinder's surface at a
/// depth ≤ τ: then the two implementations may legitimately disagree on it.
bool boundary_tie(const DepthImage& depth, const StereoGeometry& g, const CorridorQuery& q) {
  const Eigen::Vector3d u = g.point_from_pixel(q.x_px, q.y_px, 1.0).normalized();
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      if (depth.at(x, y) <= 0) continue;
      const double z = z_of(g, depth.at(x, y));
      const Eigen::Vector3d p = g.point_from_pixel(x, y, z);
      if (std::abs((p - p.dot(u) * u).norm() - q.radius_m) <= 1e-9 * std::max(1.0, q.radius_m)) return true;
    }
  return false;
}

TEST(SafeEquivalence, PyramidIsTheBruteForceOrMoreConservative) {
  Rng rng = depthavoid::test::rng(93);
  const int total = depthavoid::test::case_count(10000);
  int cases = 0, both_free = 0, brute_free = 0, refused_extra = 0, unseen = 0, blocked = 0, ties = 0, failures = 0;
  double extra_share_sum = 0;
  while (cases < total && failures < 10) {
    const RandomCase c = random_case(rng);
    const DisparityPyramid pyramid(c.depth, c.top);
    for (int k = 0; k < 6 && cases < total; ++k) {
      const int w = c.g.width, h = c.g.height;
      CorridorConfig rule;
      CorridorQuery q = safe_query(uniform(rng, -0.2 * w, 1.2 * w), uniform(rng, -0.2 * h, 1.2 * h),
                                   uniform(rng, 0.05, 2.0), std::exp(uniform(rng, std::log(3.0), std::log(120.0))));
      // z_near such that the nearest slice spans at most about 50 px (the brute force enumerates it).
      const double reach_at_1m = c.g.focal_px * q.radius_m * 3.0;
      rule.near_distance_m = std::max(reach_at_1m / 50.0, uniform(rng, 0.2, 1.2) * q.decision_distance_m);
      const double limits[] = {0.0, 0.02, 0.05, 0.2, 0.5, 1.0};
      rule.max_unseen_fraction = limits[uniform_int(rng, 0, 5)];
      rule.allow_outside_image = chance(rng, 0.3);
      const CorridorResult fast = depthavoid::test_corridor(pyramid, c.g, rule, q);
      const CorridorResult ref = depthavoid::test_corridor_brute_force(c.depth, c.g, rule, q);
      ++cases;
      if (ref.free) ++brute_free;
      if (!ref.seen) ++unseen;
      if (ref.seen && !ref.free) ++blocked;
      std::ostringstream err;
      if (fast.seen && fast.unseen_fraction < ref.unseen_fraction - 1e-12) err << "unseen share below the reference; ";
      if (!fast.seen && !(fast.unseen_fraction > rule.max_unseen_fraction) &&
          !(fast.leaves_image && !rule.allow_outside_image))
        err << "not seen without a reason; ";
      if (ref.leaves_image && !fast.leaves_image) err << "leaves the image but the pyramid says not; ";
      if (fast.seen && !ref.seen) err << "seen where the reference is not; ";
      if (fast.free && ref.free && fast.obstacle_distance_m != ref.obstacle_distance_m)
        err << "free distance differs; ";
      if (fast.free && !ref.free && ref.seen) err << "free where the reference is blocked; ";
      if (fast.seen && !fast.free &&
          !(fast.obstacle_distance_m <= q.decision_distance_m && fast.obstacle_distance_m >= ref.obstacle_distance_m))
        err << "blocked distance not an obstacle <= tau; ";
      if (ref.free && fast.free) ++both_free;
      if (ref.free && !fast.free) {
        ++refused_extra;
        extra_share_sum += fast.unseen_fraction - ref.unseen_fraction;
      }
      if (err.str().empty()) continue;
      if (boundary_tie(c.depth, c.g, q) && fast.seen == ref.seen) {
        ++ties;
        continue;
      }
      ++failures;
      ADD_FAILURE() << err.str() << " case " << cases << ": " << w << "x" << h << " f " << c.g.focal_px << " ray ("
                    << q.x_px << ", " << q.y_px << ") r " << q.radius_m << " tau " << q.decision_distance_m << " near "
                    << rule.near_distance_m << " max unseen " << rule.max_unseen_fraction << " outside "
                    << rule.allow_outside_image << " | fast free " << fast.free << " seen " << fast.seen << " unseen "
                    << fast.unseen_fraction << " obstacle " << fast.obstacle_distance_m << " | ref free " << ref.free
                    << " seen " << ref.seen << " unseen " << ref.unseen_fraction << " obstacle "
                    << ref.obstacle_distance_m;
    }
  }
  std::cout << "[ safe equivalence ] " << cases << " cases: " << brute_free << " free by the reference (" << both_free
            << " also by the pyramid, " << refused_extra << " refused by its conservative "
            << "coverage bound, mean excess share " << (refused_extra ? extra_share_sum / refused_extra : 0.0) << "), "
            << blocked << " blocked, " << unseen << " unseen, " << ties << " boundary ties\n";
  RecordProperty("cases", cases);
  RecordProperty("refused_extra", refused_extra);
  EXPECT_EQ(failures, 0);
  EXPECT_GE(cases, total);
  // Each outcome is well represented (blocked is the rarest: about 8 % since slices without a
  // pixel position count as unseen, which the thin corridors of the smallest cameras often are).
  EXPECT_GT(brute_free, total / 10);
  EXPECT_GT(blocked, total / 20);
  EXPECT_GT(unseen, total / 10);
  // The bound is conservative, not useless: it refuses few corridors that are free.
  EXPECT_LT(refused_extra, brute_free / 10);
}

// The avoider computes the depth slices once per frame and passes them to every test: the result
// is the same as with the slices computed per test, and slices made for another z_near than the
// rule's are refused (an Error, not a silent recomputation).
TEST(SafeEquivalence, SlicesGivenOnceAreTheSlicesComputedPerTest) {
  Rng rng = depthavoid::test::rng(94);
  const int total = depthavoid::test::case_count(3000);
  int cases = 0, differ = 0, several_slices = 0;
  const auto none = [](int, int, int, depthavoid::CellOutcome) {};
  while (cases < total) {
    const RandomCase c = random_case(rng);
    const DisparityPyramid pyramid(c.depth, c.top);
    for (int k = 0; k < 6 && cases < total; ++k, ++cases) {
      const int w = c.g.width, h = c.g.height;
      CorridorConfig rule;
      CorridorQuery q = safe_query(uniform(rng, -0.2 * w, 1.2 * w), uniform(rng, -0.2 * h, 1.2 * h),
                                   uniform(rng, 0.05, 2.0), std::exp(uniform(rng, std::log(3.0), std::log(120.0))));
      rule.near_distance_m = uniform(rng, 0.05, 1.2) * q.decision_distance_m;
      rule.max_unseen_fraction = uniform(rng, 0.0, 0.3);
      rule.allow_outside_image = chance(rng, 0.3);
      const depthavoid::CorridorSlices own(rule.near_distance_m, q.decision_distance_m);
      const depthavoid::CorridorSlices other(0.5 * rule.near_distance_m, q.decision_distance_m);
      if (own.count > 1) ++several_slices;
      // They hold what corridor_slices gives for these distances.
      std::array<double, depthavoid::kMaxCorridorSlices> depths{}, weights{};
      const int n = depthavoid::corridor_slices(rule.near_distance_m, q.decision_distance_m, depths, weights);
      ASSERT_EQ(own.count, n);
      for (size_t s = 0; s < static_cast<size_t>(n); ++s) {
        ASSERT_EQ(own.depths[s], depths[s]) << s;
        ASSERT_EQ(own.weights[s], weights[s]) << s;
      }
      ASSERT_TRUE(own.matches(rule, q));
      ASSERT_FALSE(other.matches(rule, q));
      const CorridorResult per_test = depthavoid::test_corridor(pyramid, c.g, rule, q);
      // Slices of another z_near are refused (the frame's slices must be the rule's).
      if (rule.model == CorridorModel::kSafe) {
        EXPECT_THROW((void)depthavoid::test_corridor(pyramid, c.g, rule, q, other, none), depthavoid::Error);
      }
      for (const depthavoid::CorridorSlices* given : {&own}) {
        const CorridorResult r = depthavoid::test_corridor(pyramid, c.g, rule, q, *given, none);
        const bool same = r.free == per_test.free && r.seen == per_test.seen && r.evidence == per_test.evidence &&
                          r.leaves_image == per_test.leaves_image && r.unseen_fraction == per_test.unseen_fraction &&
                          r.obstacle_distance_m == per_test.obstacle_distance_m &&
                          r.cells_visited == per_test.cells_visited;
        if (!same && ++differ <= 5) {
          ADD_FAILURE() << "case " << cases << (given == &own ? " (own slices)" : " (other slices)") << ": free "
                        << r.free << "/" << per_test.free << " seen " << r.seen << "/" << per_test.seen << " unseen "
                        << r.unseen_fraction << "/" << per_test.unseen_fraction;
        }
      }
    }
  }
  EXPECT_EQ(differ, 0);
  EXPECT_GT(several_slices, total / 2);
}

/// A far wall at 80 m on the paper's camera at 320×240 with `count` square invalid holes of
/// 1 … `side` px at random places.
DepthImage wall_with_holes(const StereoGeometry& g, Rng& rng, int count, int side) {
  DepthImage depth(320, 240, d_of(g, 80.0));
  for (int k = 0; k < count; ++k) {
    const int x = uniform_int(rng, 0, 320 - side), y = uniform_int(rng, 0, 240 - side), s = uniform_int(rng, 1, side);
    for (int yy = y; yy < y + s; ++yy)
      for (int xx = x; xx < x + s; ++xx) depth.at(xx, yy) = kInvalid;
  }
  return depth;
}

// The paper's camera at 320×240 on a plain scene: the fast coverage bound is tight there.
TEST(SafeEquivalence, CoverageBoundOnThePaperCamera) {
  const StereoGeometry g = paper_camera(320, 240);
  Rng rng = depthavoid::test::rng(94);
  const DepthImage depth = wall_with_holes(g, rng, 60, 6);
  const DisparityPyramid pyramid(depth, 5);
  double worst_excess = 0;
  for (int k = 0; k < 200; ++k) {
    CorridorConfig rule;
    CorridorQuery q = safe_query(uniform(rng, 60, 260), uniform(rng, 60, 180), 1.5, 30.0);
    rule.near_distance_m = 8.0;
    rule.max_unseen_fraction = 1.0;
    const CorridorResult fast = depthavoid::test_corridor(pyramid, g, rule, q);
    const CorridorResult ref = depthavoid::test_corridor_brute_force(depth, g, rule, q);
    ASSERT_GE(fast.unseen_fraction, ref.unseen_fraction - 1e-12);
    worst_excess = std::max(worst_excess, fast.unseen_fraction - ref.unseen_fraction);
  }
  std::cout << "[ coverage bound ] largest excess of the pyramid's unseen share over the reference: " << worst_excess
            << "\n";
  EXPECT_LT(worst_excess, 0.1);
}

// The exact share that refines the bound where it cannot decide: slice by slice, never below
// the brute force's share and within one position of it, on a camera tilted off its principal
// point (the cross term) and at slices that leave the image.
TEST(SafeEquivalence, ExactRowShareIsTheBruteForceShare) {
  const StereoGeometry g = paper_camera(320, 240);
  Rng rng = depthavoid::test::rng(95);
  const DepthImage depth = wall_with_holes(g, rng, 80, 9);
  const DisparityPyramid pyramid(depth, 5);
  int compared = 0;
  for (int k = 0; k < 300; ++k) {
    const double xp = uniform(rng, -20, 340), yp = uniform(rng, -20, 260);
    const double r = uniform(rng, 0.2, 2.0), z = uniform(rng, 3.0, 40.0);
    const depthavoid::CorridorQuadric quad = depthavoid::corridor_quadric(g, xp, yp, CorridorModel::kSafe);
    const double exact = depthavoid::detail::slice_unseen_exact(pyramid, quad, xp, yp, (r / z) * (r / z));
    const depthavoid::SliceCoverage ref = depthavoid::slice_coverage_brute_force(depth, g, xp, yp, r, z);
    ASSERT_GE(exact, ref.unseen_fraction() - 1e-12) << xp << " " << yp << " " << r << " " << z;
    if (ref.positions > 0) {
      EXPECT_LE(exact, ref.unseen_fraction() + 1.0 / ref.positions + 1e-12) << xp << " " << yp << " " << r << " " << z;
      ++compared;
    }
  }
  EXPECT_GT(compared, 250);
}

// The search with the exact share decides "seen" as the reference does where the bound alone
// refused: on holes that cover a few percent of the cross-sections, at the default 5 %.
TEST(SafeEquivalence, ThePyramidSearchSeesWhatTheReferenceSees) {
  const StereoGeometry g = paper_camera(320, 240);
  Rng rng = depthavoid::test::rng(96);
  const DepthImage depth = wall_with_holes(g, rng, 120, 7);
  const DisparityPyramid pyramid(depth, 5);
  CorridorConfig rule;
  rule.near_distance_m = 8.0;
  int seen = 0, differ = 0;
  for (int k = 0; k < 300; ++k) {
    const CorridorQuery q = safe_query(uniform(rng, 60, 260), uniform(rng, 60, 180), 1.5, 30.0);
    const CorridorResult fast = depthavoid::test_corridor(pyramid, g, rule, q);
    const CorridorResult ref = depthavoid::test_corridor_brute_force(depth, g, rule, q);
    ASSERT_TRUE(!fast.seen || ref.seen) << q.x_px << " " << q.y_px;  // never seen where the reference is not
    seen += ref.seen ? 1 : 0;
    differ += fast.seen != ref.seen ? 1 : 0;
  }
  EXPECT_GT(seen, 30);
  EXPECT_LT(seen, 270);
  EXPECT_EQ(differ, 0);
}

// =============================================================================================
// 4. The path onto a new ray
// =============================================================================================

/// Flies the vehicle model step by step: the velocity held for the latency, then moved toward
/// v_max·u by at most a·dt per step. Returns the largest distance of the path from the ray's
/// line and the largest backward excursion along it (m).
std::array<double, 2> fly_path(const VehicleLimits& lim, const Eigen::Vector3d& v0, const Eigen::Vector3d& u) {
  const double dt = 1e-4;
  Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = v0;
  const Eigen::Vector3d v1 = lim.max_speed_mps * u;
  double off = 0, back = 0;
  for (double t = 0; t < lim.latency_s + 2.0 * (v1 - v0).norm() / lim.max_acceleration_mps2 + 0.5; t += dt) {
    if (t >= lim.latency_s) {
      Eigen::Vector3d dv = v1 - v;
      const double m = lim.max_acceleration_mps2 * dt;
      if (dv.norm() > m) dv *= m / dv.norm();
      p += (v + 0.5 * dv) * dt;  // exact for a constant acceleration over the step
      v += dv;
    } else {
      p += v * dt;
    }
    off = std::max(off, (p - p.dot(u) * u).norm());
    back = std::max(back, -p.dot(u));
  }
  return {off, back};
}

TEST(FlightPath, OffsetBoundsTheFlownPathAndIsTight) {
  Rng rng = depthavoid::test::rng(95);
  for (int k = 0; k < 300; ++k) {
    VehicleLimits lim;
    lim.max_speed_mps = uniform(rng, 1.0, 8.0);
    lim.max_acceleration_mps2 = uniform(rng, 0.5, 5.0);
    lim.latency_s = chance(rng, 0.2) ? 0.0 : uniform(rng, 0.0, 0.4);
    const Eigen::Vector3d v0 =
        Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -0.3, 0.3), uniform(rng, -0.3, 1)).normalized() *
        uniform(rng, 0.0, lim.max_speed_mps);
    const Eigen::Vector3d u = Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -0.5, 0.5), 1.0).normalized();
    const double bound = depthavoid::path_offset_m(lim, v0, u);
    const std::array<double, 2> flown = fly_path(lim, v0, u);
    SCOPED_TRACE("v0 (" + std::to_string(v0.x()) + ", " + std::to_string(v0.y()) + ", " + std::to_string(v0.z()) + ")");
    EXPECT_LE(flown[0], bound + 1e-3);
    if (v0.dot(u) >= 0) {
      EXPECT_NEAR(flown[0], bound, 2e-3 * std::max(1.0, bound));  // exact: the offset at the end of the turn
    } else {
      EXPECT_LE(flown[0] + flown[1], bound + 2e-3);
    }
  }
  // The paper's vehicle: 5 m/s, 2 m/s², a new ray 30° away: the path ends 1.6 m beside the ray
  // without latency (12.5 m · sin 30° · sin 15°), more than the 1.5 m corridor radius.
  VehicleLimits lim;
  lim.latency_s = 0;
  const Eigen::Vector3d u(std::sin(deg(30)), 0, std::cos(deg(30)));
  EXPECT_NEAR(depthavoid::path_offset_m(lim, {0, 0, 5}, u), 12.5 * 0.5 * std::sin(deg(15)), 1e-12);
  EXPECT_DOUBLE_EQ(depthavoid::path_offset_m(lim, {0, 0, 5}, {0, 0, 3}), 0.0);
  EXPECT_DOUBLE_EQ(depthavoid::path_offset_m(lim, {0, 0, 0}, u), 0.0);
  EXPECT_DOUBLE_EQ(depthavoid::stopping_distance_m(lim, 5.0, 1.5), 6.25 + 1.5);
}

// =============================================================================================
// 5. Hand-built cases through the corridor test and the avoider
// =============================================================================================

// A quadtree pick near the border of a 320×240 image: 28–46 % of its width unseen at 5–25 m.
TEST(FreeMeansSeen, CorridorAtTheImageBorderIsNotFree) {
  const StereoGeometry g = paper_camera(320, 240);
  const DepthImage depth(320, 240, d_of(g, 100.0));
  const DisparityPyramid pyramid(depth, 5);
  CorridorConfig rule;
  CorridorQuery q = safe_query(15.5, 239.5, 1.5, 30.0);
  for (const CorridorResult& r :
       {depthavoid::test_corridor(pyramid, g, rule, q), depthavoid::test_corridor_brute_force(depth, g, rule, q)}) {
    EXPECT_FALSE(r.free);
    EXPECT_FALSE(r.seen);
    EXPECT_TRUE(r.leaves_image);
    EXPECT_GT(r.unseen_fraction, 0.25);
  }
  rule.model = CorridorModel::kPaper;
  EXPECT_TRUE(depthavoid::test_corridor(pyramid, g, rule, q).free);  // the paper frees it
  // The same ray in the middle of the image is free in both models.
  q = safe_query(159.5, 119.5, 1.5, 30.0);
  for (const CorridorModel model : {CorridorModel::kSafe, CorridorModel::kPaper}) {
    rule.model = model;
    EXPECT_TRUE(depthavoid::test_corridor(pyramid, g, rule, q).free);
    EXPECT_TRUE(depthavoid::test_corridor_brute_force(depth, g, rule, q).free);
  }
}

// All invalid but the ray pixel, which is far: the paper frees it (evidence), the safe model not.
TEST(FreeMeansSeen, CorridorSeenOnlyThroughInvalidPixelsIsNotFree) {
  const StereoGeometry g = paper_camera(320, 240);
  DepthImage depth(320, 240, kInvalid);
  depth.at(160, 120) = d_of(g, 200.0);
  const DisparityPyramid pyramid(depth, 5);
  CorridorConfig rule;
  CorridorQuery q = safe_query(160, 120, 1.5, 30.0);
  const CorridorResult safe = depthavoid::test_corridor(pyramid, g, rule, q);
  EXPECT_FALSE(safe.free);
  EXPECT_FALSE(safe.seen);
  EXPECT_GT(safe.unseen_fraction, 0.99);
  rule.model = CorridorModel::kPaper;
  EXPECT_TRUE(depthavoid::test_corridor(pyramid, g, rule, q).free);
}

// The matcher's blind band: with the band's columns configured, a corridor over it is unseen
// even when the depth image has (made-up) far values there; without, it is free.
TEST(FreeMeansSeen, MatcherBlindBandIsUnseen) {
  const StereoGeometry g = paper_camera(320, 240);
  const DepthImage depth(320, 240, d_of(g, 100.0));
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  // The velocity's ray 80 px left of the centre: its z_near cross-section (77 px half-width)
  // reaches into the first 48 columns.
  const Eigen::Vector3d v = g.point_from_pixel(80.0, 119.5, 5.0);
  {
    ObstacleAvoider a(g, c);
    const Decision d = a.process(frame_of(depth, v));
    EXPECT_EQ(d.source, DecisionSource::kVelocity);
  }
  c.unseen_columns.left = 48;
  ObstacleAvoider a(g, c);
  const Decision d = a.process(frame_of(depth, v));
  EXPECT_NE(d.source, DecisionSource::kVelocity);
  ASSERT_FALSE(a.tested_corridors().empty());
  EXPECT_EQ(a.tested_corridors().front().step, DecisionSource::kVelocity);
  EXPECT_FALSE(a.tested_corridors().front().seen);
  EXPECT_GT(a.tested_corridors().front().unseen_fraction, c.corridor.max_unseen_fraction);
  for (int y = 0; y < 240; ++y) {
    ASSERT_LT(a.filtered_depth().at(0, y), 0);
    ASSERT_LT(a.filtered_depth().at(47, y), 0);
    ASSERT_GE(a.filtered_depth().at(48, y), 0);
  }
  // The chosen corridor (if any) keeps its cross-section off the band.
  if (!d.hover()) {
    EXPECT_GT(d.pixel.x(), 48.0);
  }
}

// A wall straight ahead at 30.35 m with τ = 30 m: free, but the target stops r before it.
TEST(FreeMeansSeen, TargetStopsTheRadiusShortOfTheWall) {
  const StereoGeometry g = paper_camera(320, 240);
  const DepthImage depth(320, 240, d_of(g, 30.35));
  const double z_wall = z_of(g, d_of(g, 30.35));
  AvoiderConfig c;
  ObstacleAvoider a(g, c);
  const Decision d = a.process(frame_of(depth, {0, 0, 1}));
  ASSERT_EQ(d.source, DecisionSource::kVelocity);
  EXPECT_DOUBLE_EQ(d.free_distance_m, z_wall);
  EXPECT_NEAR(d.target_cam.z(), z_wall - c.corridor.radius_m, 1e-9);
  EXPECT_LT(d.target_cam.norm(), z_wall - c.corridor.radius_m + 1e-6);
  c.corridor.model = CorridorModel::kPaper;
  ObstacleAvoider p(g, c);
  EXPECT_NEAR(p.process(frame_of(depth, {0, 0, 1})).target_cam.z(), 30.0, 1e-9);
  // A target beyond τ is refused: no obstacle was looked for there.
  c.selection.target_distance_m = 31.0;
  depthavoid::test::expect_error([&] { c.validate(); }, {"target_distance_m", "31", "30"});
}

// τ is raised to the stopping distance: at 10 m/s with 1 m/s² and 0.5 s of latency the vehicle
// needs 50 + 5 + 1.5 m, so a wall at 45 m blocks although it is beyond the configured 30 m.
TEST(FreeMeansSeen, DecisionDistanceCoversTheStoppingDistance) {
  const StereoGeometry g = paper_camera(320, 240);
  const DepthImage depth(320, 240, d_of(g, 45.0));
  AvoiderConfig c;
  c.vehicle.max_speed_mps = 10.0;
  c.vehicle.max_acceleration_mps2 = 1.0;
  c.vehicle.latency_s = 0.5;
  c.stages.tracker.enabled = false;
  ObstacleAvoider a(g, c);
  const Decision slow = a.process(frame_of(depth, {0, 0, 2}));
  EXPECT_EQ(slow.source, DecisionSource::kVelocity);
  EXPECT_DOUBLE_EQ(slow.decision_distance_m, 30.0);
  const Decision fast = a.process(frame_of(depth, {0, 0, 10}));
  EXPECT_DOUBLE_EQ(fast.decision_distance_m, 56.5);
  EXPECT_TRUE(fast.hover());
  // The paper model keeps τ = 30 m.
  c.corridor.model = CorridorModel::kPaper;
  ObstacleAvoider p(g, c);
  EXPECT_EQ(p.process(frame_of(depth, {0, 0, 10})).source, DecisionSource::kVelocity);
}

// The vehicle flies 5 m/s along the optical axis toward a wall; the first corridor clear of
// the wall lies about 27° to the right, but a pole stands on the outside of the turn onto it:
// outside that straight corridor, inside the path the vehicle would sweep. The paper takes the
// ray; the safe model does not (it finds another or hovers), and whatever it takes keeps the
// pole out of the swept path.
TEST(FreeMeansSeen, CurvedPathOntoANewRayMustBeFree) {
  namespace sim = depthavoid::sim;
  const StereoGeometry g = StereoGeometry::from_fov(320, 240, deg(120.0), 0.30);
  sim::Scene scene;
  // Camera at the origin looking along world +x (level camera, yaw 0), 5 m up.
  // The wall: 12 m ahead, from 30 m left to 12·tan 20° = 4.4 m right of the axis.
  sim::Box wall;
  wall.min_corner = {12.0, -4.37, 0.0};
  wall.max_corner = {12.5, 30.0, 20.0};
  scene.boxes.push_back(wall);
  // The pole: 10 m ahead, 2.45 m right (world y = −2.45), radius 0.1 m.
  sim::Cylinder pole;
  pole.centre_xy = {10.0, -2.45};
  pole.radius_m = 0.1;
  scene.cylinders.push_back(pole);
  sim::RenderConfig rc;
  sim::Renderer renderer(scene, g, rc);
  const sim::CameraPose pose = sim::level_camera({0, 0, 5}, 0.0);
  DepthImage depth;
  cv::Mat left;
  renderer.render_left(pose, depth, left);
  const Eigen::Vector3d v_cam(0, 0, 5);
  const Eigen::Matrix3d R_cam_world = pose.R_world_cam.transpose();
  const Eigen::Vector3d pole_cam = R_cam_world * (Eigen::Vector3d(10.0, -2.45, 5.0) - pose.t_world_cam);

  AvoiderConfig paper;
  paper.corridor.model = CorridorModel::kPaper;
  paper.stages.tracker.enabled = false;
  ObstacleAvoider pa(g, paper);
  Frame f;
  f.left = left;
  f.depth = depth;
  f.v_cam = v_cam;
  const Decision dp = pa.process(f);
  ASSERT_FALSE(dp.hover());
  ASSERT_NE(dp.source, DecisionSource::kVelocity);
  const Eigen::Vector3d u_paper = dp.target_cam.normalized();
  // The pole is outside the paper's straight corridor but inside the swept path.
  const double pole_from_ray = (pole_cam - pole_cam.dot(u_paper) * u_paper).norm();
  EXPECT_GT(pole_from_ray, paper.corridor.radius_m);
  // Distance from the pole to the flown path, sampled.
  auto pole_to_path = [&](const Eigen::Vector3d& u) {
    const VehicleLimits& lim = paper.vehicle;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = v_cam;
    double best = kInf;
    for (double t = 0; t < 6.0; t += 1e-3) {
      if (t >= lim.latency_s) {
        Eigen::Vector3d dv = lim.max_speed_mps * u - v;
        const double m = lim.max_acceleration_mps2 * 1e-3;
        if (dv.norm() > m) dv *= m / dv.norm();
        v += dv;
      }
      p += v * 1e-3;
      best = std::min(best, (p - pole_cam).norm());
    }
    return best;
  };
  EXPECT_LT(pole_to_path(u_paper), paper.corridor.radius_m);

  AvoiderConfig safe;
  safe.stages.tracker.enabled = false;
  ObstacleAvoider sa(g, safe);
  const Decision ds = sa.process(f);
  if (!ds.hover()) {
    const Eigen::Vector3d u = ds.target_cam.normalized();
    EXPECT_GT(pole_to_path(u), safe.corridor.radius_m);
  }
  // The paper's ray is refused by the safe model because of the swept path: its straight
  // corridor of radius r is free, the one widened by the path offset is not.
  CorridorConfig rule;
  CorridorQuery q = safe_query(dp.pixel.x(), dp.pixel.y(), safe.corridor.radius_m, ds.decision_distance_m);
  rule.near_distance_m = safe.corridor.near_distance_m;
  rule.max_unseen_fraction = 1.0;  // the geometry alone
  rule.allow_outside_image = true;
  EXPECT_TRUE(depthavoid::test_corridor(sa.pyramid(), g, rule, q).free);
  q.radius_m += depthavoid::path_offset_m(safe.vehicle, v_cam, u_paper);
  EXPECT_GT(q.radius_m, pole_from_ray);
  EXPECT_FALSE(depthavoid::test_corridor(sa.pyramid(), g, rule, q).free);
  EXPECT_FALSE(depthavoid::test_corridor_brute_force(sa.filtered_depth(), g, rule, q).free);
  std::cout << "[ curved path ] paper: " << depthavoid::to_string(dp.source) << " at "
            << std::atan2(u_paper.x(), u_paper.z()) * 180 / kPi << " deg, pole " << pole_from_ray << " m from its ray, "
            << pole_to_path(u_paper) << " m from its path; safe: " << depthavoid::to_string(ds.source) << "\n";
}

// The dead end is symmetric: without hysteresis the hint flips with every frame. While the
// avoider keeps hovering, the first hint holds.
TEST(FreeMeansSeen, HoverHintIsStickyWhileHovering) {
  const StereoGeometry g = paper_camera(160, 120);
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  ObstacleAvoider a(g, c);
  // Near walls everywhere, a far strip on the left first, then on the right.
  DepthImage left_open(160, 120, d_of(g, 5.0)), right_open(160, 120, d_of(g, 5.0));
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 20; ++x) {
      left_open.at(x, y) = d_of(g, 100.0);
      right_open.at(159 - x, y) = d_of(g, 100.0);
    }
  const Decision d1 = a.process(frame_of(left_open, {0, 0, 0}));
  ASSERT_TRUE(d1.hover());
  EXPECT_EQ(d1.yaw_hint, YawHint::kLeft);
  const Decision d2 = a.process(frame_of(right_open, {0, 0, 0}));
  ASSERT_TRUE(d2.hover());
  EXPECT_EQ(d2.yaw_hint, YawHint::kLeft);  // held
  // A fresh avoider (or one that flew in between) reads the scene anew.
  ObstacleAvoider b(g, c);
  EXPECT_EQ(b.process(frame_of(right_open, {0, 0, 0})).yaw_hint, YawHint::kRight);
  a.reset();
  EXPECT_EQ(a.process(frame_of(right_open, {0, 0, 0})).yaw_hint, YawHint::kRight);
}

// A goal outside the image: the safe model tests the nearest observable ray toward it (the
// planner's carrot, moved into the library) and says so; the paper model skips the step.
TEST(FreeMeansSeen, GoalOutOfViewIsClampedToAnObservableRay) {
  const StereoGeometry g = paper_camera(320, 240);
  const DepthImage depth(320, 240, d_of(g, 100.0));
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  ObstacleAvoider a(g, c);
  const Eigen::Vector3d goal(10, 0, 1);  // 84° to the right
  const Decision d = a.process(frame_of(depth, {0, 0, 0}, goal));
  ASSERT_EQ(d.source, DecisionSource::kGoal);
  EXPECT_TRUE(d.goal_clamped);
  EXPECT_GT(d.pixel.x(), 159.5 + 40.0);  // toward the goal …
  EXPECT_NEAR(d.pixel.y(), 119.5, 1e-9);
  // … as far as the cross-section at z_near stays in the image.
  const Eigen::Vector2d half =
      depthavoid::corridor_ellipse_px(g, d.pixel.x(), d.pixel.y(), c.corridor.radius_m, c.corridor.near_distance_m);
  EXPECT_LT(d.pixel.x() + half.x(), 320.0);  // no pixel position x ≥ 320 inside
  EXPECT_GT(d.pixel.x() + half.x(), 319.0);
  c.corridor.model = CorridorModel::kPaper;
  ObstacleAvoider p(g, c);
  EXPECT_NE(p.process(frame_of(depth, {0, 0, 0}, goal)).source, DecisionSource::kGoal);
  // A goal behind the camera turns toward its side.
  const Decision behind = a.process(frame_of(depth, {0, 0, 0}, Eigen::Vector3d(-1, 0, -5)));
  ASSERT_EQ(behind.source, DecisionSource::kGoal);
  EXPECT_LT(behind.pixel.x(), 159.5 - 40.0);
}

TEST(FreeMeansSeen, NewFieldsAreValidated) {
  const StereoGeometry g = paper_camera(160, 120);
  auto bad = [&](auto mutate, std::initializer_list<std::string> words) {
    AvoiderConfig c;
    mutate(c);
    depthavoid::test::expect_error([&] { ObstacleAvoider a(g, c); }, words);
  };
  bad([](AvoiderConfig& c) { c.corridor.near_distance_m = 0; }, {"near_distance_m"});
  bad([](AvoiderConfig& c) { c.corridor.max_unseen_fraction = 1.5; }, {"max_unseen_fraction", "1.5"});
  bad([](AvoiderConfig& c) { c.vehicle.max_speed_mps = 0; }, {"max_speed_mps"});
  bad([](AvoiderConfig& c) { c.vehicle.max_acceleration_mps2 = -1; }, {"max_acceleration_mps2"});
  bad([](AvoiderConfig& c) { c.vehicle.latency_s = -0.1; }, {"latency_s"});
  bad([](AvoiderConfig& c) { c.unseen_columns.left = -1; }, {"unseen_columns.left"});
  bad(
      [](AvoiderConfig& c) {
        c.unseen_columns.left = 100;
        c.unseen_columns.right = 61;
      },
      {"unseen_columns.left", "161", "160"});
  bad([](AvoiderConfig& c) { c.corridor.model = static_cast<CorridorModel>(7); }, {"corridor.model"});
  CorridorConfig rule;
  rule.near_distance_m = -1;
  depthavoid::test::expect_error([&] { rule.validate(); }, {"CorridorConfig.near_distance_m"});
  rule = CorridorConfig{};
  rule.max_unseen_fraction = -0.1;
  depthavoid::test::expect_error([&] { rule.validate(); }, {"CorridorConfig.max_unseen_fraction"});
}

}  // namespace

namespace {

// The config file carries the new fields: names, units, the model as a word; bad values name
// the key.
TEST(FreeMeansSeen, ConfigFileReadsAndRejectsTheNewKeys) {
  depthavoid::test::TempDir dir;
  const std::string path = dir.file("safe.yaml");
  {
    std::ofstream out(path);
    out << "corridor:\n  model: paper\n  near_distance_m: 7.5\n  max_unseen_fraction: 0.1\n  allow_outside_image: 1\n"
           "vehicle:\n  max_speed_mps: 3\n  max_acceleration_mps2: 1.5\n  latency_s: 0.25\n"
           "unseen_columns:\n  left: 40\n  right: 2\nmatcher:\n  min_texture: 2.5\n";
  }
  depthavoid::FileConfig c;
  depthavoid::read_config(path, c);
  EXPECT_EQ(c.avoider.corridor.model, CorridorModel::kPaper);
  EXPECT_DOUBLE_EQ(c.avoider.corridor.near_distance_m, 7.5);
  EXPECT_DOUBLE_EQ(c.avoider.corridor.max_unseen_fraction, 0.1);
  EXPECT_TRUE(c.avoider.corridor.allow_outside_image);
  EXPECT_DOUBLE_EQ(c.avoider.vehicle.max_speed_mps, 3.0);
  EXPECT_DOUBLE_EQ(c.avoider.vehicle.max_acceleration_mps2, 1.5);
  EXPECT_DOUBLE_EQ(c.avoider.vehicle.latency_s, 0.25);
  EXPECT_EQ(c.avoider.unseen_columns.left, 40);
  EXPECT_EQ(c.avoider.unseen_columns.right, 2);
  EXPECT_DOUBLE_EQ(c.matcher.min_texture, 2.5);
  // Written out and read back: the same config.
  const std::string again = dir.file("again.yaml");
  {
    std::ofstream out(again);
    out << depthavoid::config_to_yaml(c);
  }
  depthavoid::FileConfig d;
  depthavoid::read_config(again, d);
  EXPECT_EQ(depthavoid::config_to_yaml(d), depthavoid::config_to_yaml(c));
  const std::string bad = dir.file("bad.yaml");
  {
    std::ofstream out(bad);
    out << "corridor:\n  model: careful\n";
  }
  depthavoid::FileConfig e;
  depthavoid::test::expect_error([&] { depthavoid::read_config(bad, e); }, {"corridor.model", "safe or paper"});
}

}  // namespace

namespace {

// Radii, distances and ray positions far beyond any real use are still valid input: the safe
// search must neither crash nor overflow (the sanitizer build checks float-to-int conversions)
// and must never free a corridor whose cross-section leaves the image.
TEST(SafeEquivalence, ExtremeQueriesStayDefined) {
  const StereoGeometry g = paper_camera(64, 48);
  DepthImage depth(64, 48, d_of(g, 50.0));
  for (int x = 0; x < 10; ++x) depth.at(x, 20) = kInvalid;
  const DisparityPyramid pyramid(depth, 3);
  int cases = 0;
  for (const double r : {0.0, 1e-9, 1.5, 1e6, 1e200}) {
    for (const double x : {-1e12, -5.0, 31.5, 70.0, 1e12}) {
      for (const double tau : {1e-6, 30.0, 1e300}) {
        for (const double near : {1e-300, 1e-3, 5.0, 1e300}) {
          for (const bool outside : {false, true}) {
            CorridorConfig rule;
            CorridorQuery q = safe_query(x, 23.5, r, tau);
            rule.near_distance_m = near;
            rule.allow_outside_image = outside;
            const CorridorResult res = depthavoid::test_corridor(pyramid, g, rule, q);
            ++cases;
            EXPECT_TRUE(res.unseen_fraction >= 0.0 && res.unseen_fraction <= 1.0) << res.unseen_fraction;
            EXPECT_FALSE(res.free && !outside && res.leaves_image);
            EXPECT_FALSE(res.free && !res.seen);
          }
        }
      }
    }
  }
  EXPECT_EQ(cases, 5 * 5 * 3 * 4 * 2);
  std::array<double, depthavoid::kMaxCorridorSlices> z{}, w{};
  EXPECT_EQ(depthavoid::corridor_slices(1e-300, 1e300, z, w), depthavoid::kMaxCorridorSlices);
  EXPECT_EQ(depthavoid::corridor_slices(5.0, 30.0, z, w), 6);
  EXPECT_DOUBLE_EQ(z[0], 5.0);
  EXPECT_DOUBLE_EQ(z[5], 30.0);
  double sum = 0;
  for (int k = 0; k < 6; ++k) sum += w[static_cast<size_t>(k)];
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_EQ(depthavoid::corridor_slices(40.0, 30.0, z, w), 1);
  EXPECT_DOUBLE_EQ(z[0], 30.0);
}

}  // namespace
