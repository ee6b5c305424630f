// Tests of the flight corridor (paper §4.2, eq. 9–11, and its three speed-ups).
//
//  1. Hand-computed geometry: the expected values come from the formulas of eq. 9–11 written out
//     here, never from the library's brute force.
//  2. Equivalence of the pyramid search and the brute force on random and real depth images.
//  3. The speed-ups are on: counts of visited cells (not timings, STYLE habit 8).
//  4. A const pyramid read from two threads.
//  5. Bad input throws depthavoid::Error.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iomanip>
#include <iostream>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::CorridorQuery;
using depthavoid::CorridorResult;
using depthavoid::DepthImage;
using depthavoid::DisparityPyramid;
using depthavoid::StereoGeometry;
using depthavoid::write_dimg;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
constexpr std::int16_t kSky = DepthImage::kInfinity;
constexpr std::int16_t kInvalid = DepthImage::kInvalid;

double deg(double a) { return a * kPi / 180.0; }

/// The paper's rig (§2) at 640×480: 64° horizontal field of view, b = 0.30 m.
StereoGeometry paper_rig() { return StereoGeometry::from_fov(640, 480, deg(64.0), 0.30); }

StereoGeometry motorcycle_calibration() {
  return depthavoid::read_middlebury_calibration(depthavoid::test::data_path("middlebury2014-motorcycle/calib.txt"));
}

// The paper's rule (eq. 10 and its evidence rule): every test of this file.
const depthavoid::CorridorConfig kPaperRule = [] {
  depthavoid::CorridorConfig c;
  c.model = depthavoid::CorridorModel::kPaper;
  return c;
}();

CorridorQuery query(double x, double y, double radius_m, double decision_distance_m) {
  return {x, y, radius_m, decision_distance_m};
}

/// Eq. 3 written out: Z = b·f / (d/16 + doffs).
double depth_by_hand(const StereoGeometry& g, std::int16_t d) {
  return g.baseline_m * g.focal_px / (d / 16.0 + g.doffs_px);
}

/// Raw d of depth Z (m), rounded to the 1/16 px grid.
std::int16_t d_of_depth(const StereoGeometry& g, double depth_m) {
  return static_cast<std::int16_t>(std::lround(16.0 * (g.baseline_m * g.focal_px / depth_m - g.doffs_px)));
}

/// Eq. 11, left-hand side, in metres: the point of pixel (x, y) at depth Z against the ray of
/// (xp, yp) at the same depth (eq. 9), semi-axes of eq. 10. Inside the corridor when ≤ 1.
double eq11_value(const StereoGeometry& g, double xp, double yp, double radius_m, double x, double y, double z) {
  const double f = g.focal_px;
  const double ax = std::sqrt(f * f + (xp - g.cx_px) * (xp - g.cx_px)) * radius_m / f;
  const double ay = std::sqrt(f * f + (yp - g.cy_px) * (yp - g.cy_px)) * radius_m / f;
  const double dX = z * (x - g.cx_px) / f - z * (xp - g.cx_px) / f;
  const double dY = z * (y - g.cy_px) / f - z * (yp - g.cy_px) / f;
  const double tx = dX == 0.0 ? 0.0 : dX * dX / (ax * ax);
  const double ty = dY == 0.0 ? 0.0 : dY * dY / (ay * ay);
  return tx + ty;
}

std::string describe(const CorridorResult& r) {
  std::ostringstream s;
  s << std::setprecision(17) << "{free=" << r.free << " evidence=" << r.evidence
    << " distance=" << r.obstacle_distance_m << " cells=" << r.cells_visited << "}";
  return s.str();
}

std::string describe(const CorridorQuery& q) {
  std::ostringstream s;
  s << std::setprecision(17) << "{ray=(" << q.x_px << ", " << q.y_px << ") r=" << q.radius_m
    << " tau=" << q.decision_distance_m << "}";
  return s.str();
}

std::string describe(const StereoGeometry& g) {
  std::ostringstream s;
  s << std::setprecision(17) << "{f=" << g.focal_px << " c=(" << g.cx_px << ", " << g.cy_px << ") b=" << g.baseline_m
    << " doffs=" << g.doffs_px << " " << g.width << "x" << g.height << "}";
  return s.str();
}

// =============================================================================================
// 1. Hand-computed geometry
// =============================================================================================

/// Checks one single-obstacle image for one radius against the expected inside/outside, with
/// τ below the obstacle (free either way) and above it (blocked when inside), through the pyramid
/// at several top levels and both brute-force entry points.
void expect_single_obstacle(const DepthImage& depth, const StereoGeometry& g,
                            const std::vector<DisparityPyramid>& pyramids, double xp, double yp, double radius_m,
                            double obstacle_depth_m, bool inside, const std::string& context) {
  SCOPED_TRACE(context);
  const double expected_nearest = inside ? obstacle_depth_m : kInf;
  EXPECT_EQ(depthavoid::nearest_obstacle_brute_force(depth, g, xp, yp, radius_m), expected_nearest);
  for (const double tau : {0.5 * obstacle_depth_m, 2.0 * obstacle_depth_m}) {
    const CorridorQuery q = query(xp, yp, radius_m, tau);
    const bool expect_free = !inside || tau < obstacle_depth_m;
    std::vector<CorridorResult> results{depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q)};
    for (const DisparityPyramid& p : pyramids) results.push_back(depthavoid::test_corridor(p, g, kPaperRule, q));
    for (size_t k = 0; k < results.size(); ++k) {
      const CorridorResult& r = results[k];
      SCOPED_TRACE(
          (k == 0 ? std::string("brute force") : "pyramid top level " + std::to_string(pyramids[k - 1].top_level())) +
          " " + describe(q) + " -> " + describe(r));
      EXPECT_EQ(r.free, expect_free);
      EXPECT_TRUE(r.evidence);  // the ray pixel is sky: valid
      // The only obstacle is the single pixel, so even a blocked result names its exact depth.
      EXPECT_DOUBLE_EQ(r.obstacle_distance_m, expected_nearest);
    }
  }
}

// A single obstacle pixel just inside and just outside the ellipse of eq. 11, off-centre rays
// (so that ax ≠ ay, eq. 10), on both axes and on diagonals.
TEST(CorridorGeometry, SinglePixelJustInsideAndOutsideTheEllipse) {
  const StereoGeometry g = paper_rig();
  const double f = g.focal_px;
  struct Ray {
    double x, y;
  };
  // (500, 100): ax > ay; (330, 45): ay > ax; sub-pixel rays too. Every offset below stays inside
  // the image for each of them.
  const Ray rays[] = {{500.0, 100.0}, {500.3, 100.7}, {330.0, 45.0}, {60.25, 430.5}};
  const std::array<std::array<int, 2>, 6> offsets = {{{40, 0}, {-40, 0}, {0, 40}, {0, -40}, {30, 25}, {-28, 33}}};
  for (const Ray& ray : rays) {
    const double Ax = f * f + (ray.x - g.cx_px) * (ray.x - g.cx_px);  // eq. 10 squared, ·f²/r²
    const double Ay = f * f + (ray.y - g.cy_px) * (ray.y - g.cy_px);
    for (const auto& off : offsets) {
      const int px = static_cast<int>(std::lround(ray.x)) + off[0];
      const int py = static_cast<int>(std::lround(ray.y)) + off[1];
      const double dx = px - ray.x, dy = py - ray.y;  // pixel offset from the ray
      for (const std::int16_t d : {std::int16_t{160}, std::int16_t{1000}}) {
        DepthImage depth(g.width, g.height, kSky);
        depth.at(px, py) = d;
        std::vector<DisparityPyramid> pyramids;
        for (const int top : {0, 3, 7}) pyramids.emplace_back(depth, top);
        const double z = depth_by_hand(g, d);
        // Pixel-space semi-axes at depth Z: sx = r·√(f² + (xp − cx)²)/Z, sy likewise. The pixel
        // is on the ellipse when (dx/sx)² + (dy/sy)² = 1, i.e. at this radius:
        const double r_boundary = z * std::sqrt(dx * dx / Ax + dy * dy / Ay);
        for (const double eps : {1e-3, 1e-7}) {
          for (const bool inside : {true, false}) {
            const double r = r_boundary * (inside ? 1.0 + eps : 1.0 - eps);
            const double sx = r * std::sqrt(Ax) / z, sy = r * std::sqrt(Ay) / z;
            const double v = dx * dx / (sx * sx) + dy * dy / (sy * sy);
            ASSERT_EQ(v <= 1.0, inside);  // the hand computation itself
            // ... and eq. 11 in metres agrees with the pixel-space form.
            ASSERT_EQ(eq11_value(g, ray.x, ray.y, r, px, py, z) <= 1.0, inside);
            std::ostringstream ctx;
            ctx << "ray (" << ray.x << ", " << ray.y << ") pixel (" << px << ", " << py << ") d=" << d << " eps=" << eps
                << (inside ? " inside" : " outside") << " sx=" << sx << " sy=" << sy;
            expect_single_obstacle(depth, g, pyramids, ray.x, ray.y, r, z, inside, ctx.str());
          }
        }
      }
    }
  }
}

// Off the optical axis the ellipse is not a circle: with one radius the pixel 40 px away along
// the long axis is inside while the pixel 40 px away along the short axis is outside.
TEST(CorridorGeometry, SemiAxesDifferOffCentre) {
  const StereoGeometry g = paper_rig();
  const double f = g.focal_px;
  const std::int16_t d = 160;
  const double z = depth_by_hand(g, d);
  const int offset = 40;
  struct Case {
    double xp, yp;
    bool x_is_long;
  };
  for (const Case c : {Case{500, 100, true}, Case{330, 45, false}}) {
    const double Ax = f * f + (c.xp - g.cx_px) * (c.xp - g.cx_px);
    const double Ay = f * f + (c.yp - g.cy_px) * (c.yp - g.cy_px);
    const double long_axis2 = c.x_is_long ? Ax : Ay;
    // The long semi-axis is 0.5 % longer than the offset.
    const double r = 1.005 * offset * z / std::sqrt(long_axis2);
    const double sx = r * std::sqrt(Ax) / z, sy = r * std::sqrt(Ay) / z;
    ASSERT_GT(c.x_is_long ? sx : sy, offset);
    ASSERT_LT(c.x_is_long ? sy : sx, offset);  // the short one is shorter than the offset
    for (const bool along_x : {true, false}) {
      DepthImage depth(g.width, g.height, kSky);
      const int px = static_cast<int>(c.xp) + (along_x ? offset : 0);
      const int py = static_cast<int>(c.yp) + (along_x ? 0 : offset);
      depth.at(px, py) = d;
      const bool inside = along_x == c.x_is_long;
      std::vector<DisparityPyramid> pyramids;
      for (const int top : {0, 4, 7}) pyramids.emplace_back(depth, top);
      std::ostringstream ctx;
      ctx << "ray (" << c.xp << ", " << c.yp << ") pixel (" << px << ", " << py << ") sx=" << sx << " sy=" << sy;
      expect_single_obstacle(depth, g, pyramids, c.xp, c.yp, r, z, inside, ctx.str());
    }
  }
}

// A wall at 20 m: blocked for τ = 30 m, free for τ = 15 m with the wall's (quantised) depth.
// r = 0 is the ray alone: it meets the wall only when it passes exactly through a pixel centre.
TEST(CorridorGeometry, WallAtTwentyMetres) {
  const StereoGeometry g = paper_rig();
  const std::int16_t d = static_cast<std::int16_t>(std::lround(16.0 * g.baseline_m * g.focal_px / 20.0));
  const double z = depth_by_hand(g, d);
  ASSERT_NEAR(z, 20.0, 0.1);
  const DepthImage depth(g.width, g.height, d);
  const DisparityPyramid pyramid(depth, 6);
  for (const auto& ray : std::vector<std::array<double, 2>>{
           {319.5, 239.5}, {320, 240}, {0, 0}, {639, 479}, {100.25, 400.75}, {-0.5, -0.5}}) {
    for (const double r : {0.0, 0.5, 1.5, 10.0}) {
      const bool on_centre = ray[0] == std::floor(ray[0]) && ray[1] == std::floor(ray[1]);
      const bool sees_wall = r > 0 || on_centre;
      const CorridorQuery blocked_q = query(ray[0], ray[1], r, 30.0);
      const CorridorQuery free_q = query(ray[0], ray[1], r, 15.0);
      SCOPED_TRACE(describe(blocked_q));
      for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, blocked_q),
                                        depthavoid::test_corridor_brute_force(depth, g, kPaperRule, blocked_q)}) {
        EXPECT_EQ(res.free, !sees_wall) << describe(res);
        EXPECT_TRUE(res.evidence);
        EXPECT_DOUBLE_EQ(res.obstacle_distance_m, sees_wall ? z : kInf);  // all at the wall
      }
      for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, free_q),
                                        depthavoid::test_corridor_brute_force(depth, g, kPaperRule, free_q)}) {
        EXPECT_TRUE(res.free) << describe(res);
        EXPECT_TRUE(res.evidence);
        EXPECT_DOUBLE_EQ(res.obstacle_distance_m, sees_wall ? z : kInf);
      }
    }
  }
}

// A round hole in a wall at 10 m, wider than the corridor: free at its centre (behind it sky, or a
// far wall at 200 m), blocked near the rim. A hole narrower than the corridor blocks.
TEST(CorridorGeometry, HoleInAWall) {
  const StereoGeometry g = paper_rig();
  const double f = g.focal_px;
  const std::int16_t wall = d_of_depth(g, 10.0);
  const std::int16_t far_wall = d_of_depth(g, 200.0);
  const double z_wall = depth_by_hand(g, wall), z_far = depth_by_hand(g, far_wall);
  const double r = 1.5;
  const double xc = g.cx_px, yc = g.cy_px;     // the hole's centre, on the optical axis
  const double semi_at_wall = r * f / z_wall;  // ≈ 77 px at the centre (Ax = Ay = f² there)
  for (const double hole_radius_px : {150.0, 0.6 * semi_at_wall}) {
    for (const std::int16_t behind : {kSky, far_wall}) {
      DepthImage depth(g.width, g.height, wall);
      for (int y = 0; y < g.height; ++y)
        for (int x = 0; x < g.width; ++x)
          if (std::hypot(x - xc, y - yc) < hole_radius_px) depth.at(x, y) = behind;
      const DisparityPyramid pyramid(depth, 7);
      const bool wide = hole_radius_px > semi_at_wall;
      SCOPED_TRACE("hole radius " + std::to_string(hole_radius_px) + " px, behind d=" + std::to_string(behind));
      // Centre: the nearest wall pixel is hole_radius_px away.
      {
        const CorridorQuery q = query(xc, yc, r, 30.0);
        const CorridorResult p = depthavoid::test_corridor(pyramid, g, kPaperRule, q);
        const CorridorResult b = depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q);
        for (const CorridorResult& res : {p, b}) {
          EXPECT_EQ(res.free, wide) << describe(res);
          EXPECT_TRUE(res.evidence);
          if (wide) {
            // The far wall behind the hole fills the corridor's 3.8 px ellipse at 200 m.
            EXPECT_DOUBLE_EQ(res.obstacle_distance_m, behind == kSky ? kInf : z_far);
          } else {
            EXPECT_DOUBLE_EQ(res.obstacle_distance_m, z_wall);
          }
        }
      }
      // Near the rim (ray half a semi-axis inside the hole's edge): the wall is inside.
      if (wide) {
        for (const double angle : {0.0, 0.5 * kPi, 1.25 * kPi}) {
          const double rho = hole_radius_px - 0.5 * semi_at_wall;
          const CorridorQuery q = query(xc + rho * std::cos(angle), yc + rho * std::sin(angle), r, 30.0);
          for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, q),
                                            depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q)}) {
            EXPECT_FALSE(res.free) << describe(q) << describe(res);
            EXPECT_DOUBLE_EQ(res.obstacle_distance_m, z_wall);
          }
        }
      }
    }
  }
}

// Sky (d = 0) is infinitely far: never an obstacle, but valid evidence.
TEST(CorridorGeometry, SkyNeverBlocksAndIsEvidence) {
  const StereoGeometry g = paper_rig();
  const DepthImage sky(g.width, g.height, kSky);
  const DisparityPyramid pyramid(sky, 7);
  for (const double r : {0.0, 1.5, 1e4}) {
    for (const double tau : {1e-3, 30.0, 1e9}) {
      const CorridorQuery q = query(200.5, 300.25, r, tau);
      for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, q),
                                        depthavoid::test_corridor_brute_force(sky, g, kPaperRule, q)}) {
        EXPECT_TRUE(res.free) << describe(q) << describe(res);
        EXPECT_TRUE(res.evidence);
        EXPECT_EQ(res.obstacle_distance_m, kInf);
      }
    }
  }
  // Sky mixed with invalid pixels, the ray on sky: still free at any τ.
  DepthImage mixed(g.width, g.height, kSky);
  std::mt19937_64 rng = depthavoid::test::rng(11);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      if (rng() % 3 == 0) mixed.at(x, y) = kInvalid;
  mixed.at(320, 240) = kSky;
  const DisparityPyramid mixed_pyramid(mixed, 5);
  const CorridorQuery q = query(320, 240, 3.0, 1e9);
  for (const CorridorResult& res : {depthavoid::test_corridor(mixed_pyramid, g, kPaperRule, q),
                                    depthavoid::test_corridor_brute_force(mixed, g, kPaperRule, q)}) {
    EXPECT_TRUE(res.free) << describe(res);
    EXPECT_EQ(res.obstacle_distance_m, kInf);
  }
}

// No valid pixel at all: never free, whatever the radius and τ (§4.2: no information).
TEST(CorridorGeometry, AllInvalidIsNeverFree) {
  const StereoGeometry g = paper_rig();
  const DepthImage invalid(g.width, g.height, kInvalid);
  const DisparityPyramid pyramid(invalid, 7);
  for (const double r : {0.0, 1.5, 1e4}) {
    for (const double tau : {1e-3, 30.0}) {
      const CorridorQuery q = query(319.5, 239.5, r, tau);
      for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, q),
                                        depthavoid::test_corridor_brute_force(invalid, g, kPaperRule, q)}) {
        EXPECT_FALSE(res.free) << describe(res);
        EXPECT_FALSE(res.evidence);
        EXPECT_EQ(res.obstacle_distance_m, kInf);
      }
    }
  }
}

// The ray pixel itself is invalid, but the corridor holds a far obstacle beyond τ: the obstacle
// is the evidence, the corridor is free. Moved out of the corridor, nothing is left: not free.
TEST(CorridorGeometry, EvidenceFromAnObstacleWhenTheRayPixelIsInvalid) {
  const StereoGeometry g = paper_rig();
  const std::int16_t far = d_of_depth(g, 200.0);
  const double z = depth_by_hand(g, far);
  const double r = 1.5;
  const double semi = r * g.focal_px / z;  // ≈ 3.8 px near the centre
  const int xp = 320, yp = 240;
  for (const int patch_offset : {2, 12}) {
    DepthImage depth(g.width, g.height, kInvalid);
    for (int y = yp; y < yp + 3; ++y)
      for (int x = xp + patch_offset; x < xp + patch_offset + 3; ++x) depth.at(x, y) = far;
    const bool inside = patch_offset < semi;
    const DisparityPyramid pyramid(depth, 7);
    const CorridorQuery q = query(xp, yp, r, 30.0);
    for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, q),
                                      depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q)}) {
      SCOPED_TRACE("patch offset " + std::to_string(patch_offset) + " " + describe(res));
      EXPECT_EQ(res.free, inside);
      EXPECT_EQ(res.evidence, inside);
      EXPECT_DOUBLE_EQ(res.obstacle_distance_m, inside ? z : kInf);
    }
  }
}

// The ray pixel is the pixel holding (xp, yp), centres 0..w−1 with half a pixel of border
// (StereoGeometry::contains). Outside the image it gives no evidence.
TEST(CorridorGeometry, RayPixelOutsideTheImage) {
  const StereoGeometry g = paper_rig();
  const DepthImage sky(g.width, g.height, kSky);
  const DisparityPyramid pyramid(sky, 7);  // padded to 640×512: rows 480.. are padding
  struct Ray {
    double x, y;
    bool on_image;
  };
  for (const Ray ray : {Ray{-0.5, -0.5, true}, Ray{639.49, 479.49, true}, Ray{-0.51, 10, false}, Ray{639.5, 10, false},
                        Ray{10, 479.5, false}, Ray{300, 500, false}, Ray{-3, -3, false}, Ray{700, 100, false}}) {
    ASSERT_EQ(g.contains(ray.x, ray.y), ray.on_image);
    const CorridorQuery q = query(ray.x, ray.y, 1.5, 30.0);
    for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, q),
                                      depthavoid::test_corridor_brute_force(sky, g, kPaperRule, q)}) {
      SCOPED_TRACE(describe(q) + " " + describe(res));
      EXPECT_EQ(res.free, ray.on_image);
      EXPECT_EQ(res.evidence, ray.on_image);
      EXPECT_EQ(res.obstacle_distance_m, kInf);
    }
  }
  // Outside the image but with a far obstacle inside the corridor: free, by that evidence.
  DepthImage depth = sky.clone();
  const std::int16_t far = d_of_depth(g, 200.0);
  depth.at(0, 10) = far;
  const DisparityPyramid p2(depth, 7);
  const CorridorQuery q = query(-1.0, 10.0, 1.5, 30.0);
  for (const CorridorResult& res : {depthavoid::test_corridor(p2, g, kPaperRule, q),
                                    depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q)}) {
    EXPECT_TRUE(res.free) << describe(res);
    EXPECT_TRUE(res.evidence);
    EXPECT_DOUBLE_EQ(res.obstacle_distance_m, depth_by_hand(g, far));
  }
}

// doffs ≠ 0 (Middlebury 2014): every distance is Z = b·f / (d/16 + doffs), and the ellipse is
// that of this Z.
TEST(CorridorGeometry, DisparityOffsetEntersTheDepth) {
  const StereoGeometry g = motorcycle_calibration();
  ASSERT_GT(g.doffs_px, 30.0);
  const double bf = g.baseline_m * g.focal_px;
  // A wall at δ = 40 px: Z = b·f/(40 + doffs) ≈ 2.65 m (it would be ≈ 4.8 m without doffs).
  const std::int16_t d = 16 * 40;
  const double z = bf / (40.0 + g.doffs_px);
  ASSERT_LT(z, 0.7 * bf / 40.0);
  const DepthImage wall(g.width, g.height, d);
  const DisparityPyramid pyramid(wall, 5);
  for (const double tau : {0.99 * z, 1.01 * z, 3.0}) {
    const CorridorQuery q = query(600, 80, 0.1, tau);
    for (const CorridorResult& res : {depthavoid::test_corridor(pyramid, g, kPaperRule, q),
                                      depthavoid::test_corridor_brute_force(wall, g, kPaperRule, q)}) {
      SCOPED_TRACE(describe(q) + " " + describe(res));
      EXPECT_EQ(res.free, tau < z);
      EXPECT_DOUBLE_EQ(res.obstacle_distance_m, z);
    }
  }
  // A single pixel just inside / just outside the ellipse at that Z.
  const double f = g.focal_px;
  const double xp = 600.5, yp = 80.25;
  const double Ax = f * f + (xp - g.cx_px) * (xp - g.cx_px);
  const double Ay = f * f + (yp - g.cy_px) * (yp - g.cy_px);
  const std::int16_t d1 = 16 * 20 + 5;
  const double z1 = bf / (d1 / 16.0 + g.doffs_px);
  DepthImage depth(g.width, g.height, kSky);
  const int px = 630, py = 60;
  depth.at(px, py) = d1;
  std::vector<DisparityPyramid> pyramids;
  for (const int top : {0, 3, 6}) pyramids.emplace_back(depth, top);
  const double dx = px - xp, dy = py - yp;
  const double r_boundary = z1 * std::sqrt(dx * dx / Ax + dy * dy / Ay);
  for (const bool inside : {true, false}) {
    const double r = r_boundary * (inside ? 1.0 + 1e-4 : 1.0 - 1e-4);
    expect_single_obstacle(depth, g, pyramids, xp, yp, r, z1, inside, inside ? "doffs, inside" : "doffs, outside");
  }
}

// =============================================================================================
// 2. Equivalence: the pyramid search against the brute force
// =============================================================================================

/// Random depth images: noise, piecewise-planar scenes, few discrete levels, discs; sky zeros
/// and invalid holes sprinkled in.
class SceneGenerator {
 public:
  explicit SceneGenerator(std::mt19937_64& rng) : rng_(rng) {}

  int uniform_int(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  double log_uniform(double lo, double hi) { return std::exp(uniform(std::log(lo), std::log(hi))); }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }

  cv::Size random_size(bool allow_large) {
    const int kind = uniform_int(0, 99);
    if (allow_large && kind < 3) return {uniform_int(150, 640), uniform_int(100, 480)};
    if (kind < 8) {
      const cv::Size special[] = {{1, 1},   {1, 2}, {2, 1},   {3, 200},  {200, 3}, {1, 90},
                                  {120, 1}, {2, 2}, {64, 64}, {128, 64}, {33, 17}, {127, 129}};
      return special[uniform_int(0, static_cast<int>(std::size(special)) - 1)];
    }
    if (kind < 20) return {uniform_int(1, 12), uniform_int(1, 12)};
    return {uniform_int(1, 120), uniform_int(1, 90)};
  }

  std::int16_t random_d(int max_d) { return static_cast<std::int16_t>(uniform_int(1, std::max(1, max_d))); }

  DepthImage random_image(cv::Size size) {
    const int w = size.width, h = size.height;
    const int max_d_choices[] = {16, 64, 256, 1024, 4096, 32767};
    const int max_d = max_d_choices[uniform_int(0, 5)];
    DepthImage img(w, h, kSky);
    const int kind = uniform_int(0, 4);
    if (kind == 0) {  // noise
      const double p_invalid = uniform(0.0, 0.5), p_sky = uniform(0.0, 0.5);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) img.at(x, y) = pixel_noise(p_invalid, p_sky, max_d);
    } else if (kind == 1) {  // piecewise planar
      fill_plane(img, 0, 0, w, h, max_d);
      const int planes = uniform_int(0, 6);
      for (int k = 0; k < planes; ++k) {
        const int x0 = uniform_int(0, w - 1), y0 = uniform_int(0, h - 1);
        fill_plane(img, x0, y0, uniform_int(x0 + 1, w), uniform_int(y0 + 1, h), max_d);
      }
    } else if (kind == 2) {  // few levels: many equal disparities (ties for speed-up 1)
      const std::int16_t levels[] = {kInvalid, kSky, random_d(max_d), random_d(max_d), random_d(max_d)};
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) img.at(x, y) = levels[uniform_int(0, 4)];
    } else if (kind == 3) {  // discs of constant disparity on sky or invalid
      img.mat().setTo(chance(0.5) ? kSky : kInvalid);
      const int discs = uniform_int(1, 8);
      for (int k = 0; k < discs; ++k) {
        const double xc = uniform(-5, w + 5), yc = uniform(-5, h + 5);
        const double rad = uniform(0.3, std::max(w, h));
        const std::int16_t v = chance(0.1) ? kSky : random_d(max_d);
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x)
            if (std::hypot(x - xc, y - yc) < rad) img.at(x, y) = v;
      }
    } else {  // constant, possibly with a few specks
      img.mat().setTo(chance(0.3) ? kSky : random_d(max_d));
      const int specks = uniform_int(0, 5);
      for (int k = 0; k < specks; ++k)
        img.at(uniform_int(0, w - 1), uniform_int(0, h - 1)) = pixel_noise(0.3, 0.3, max_d);
    }
    // Sky zeros and invalid holes.
    const int holes = uniform_int(0, 4);
    for (int k = 0; k < holes; ++k) {
      const int x0 = uniform_int(0, w - 1), y0 = uniform_int(0, h - 1);
      const int x1 = std::min(w, x0 + uniform_int(1, std::max(1, w / 3)));
      const int y1 = std::min(h, y0 + uniform_int(1, std::max(1, h / 3)));
      const std::int16_t v = chance(0.5) ? kSky : static_cast<std::int16_t>(-uniform_int(1, 32768));
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) img.at(x, y) = v;
    }
    return img;
  }

  StereoGeometry random_geometry(cv::Size size) {
    StereoGeometry g;
    g.width = size.width;
    g.height = size.height;
    g.focal_px = log_uniform(2.0, 3000.0);
    const double extent = std::max(size.width, size.height);
    g.cx_px = chance(0.3) ? 0.5 * (size.width - 1) : uniform(-extent, 2 * extent);
    g.cy_px = chance(0.3) ? 0.5 * (size.height - 1) : uniform(-extent, 2 * extent);
    g.baseline_m = log_uniform(0.01, 2.0);
    g.doffs_px = chance(0.5) ? 0.0 : (chance(0.2) ? uniform_int(1, 300) : log_uniform(1e-3, 300.0));
    g.validate();
    return g;
  }

  /// Ray positions: anywhere, corners, integer pixels, cell centres, the padding, just outside.
  std::array<double, 2> random_ray(const StereoGeometry& g, int padded_w, int padded_h) {
    const double w = g.width, h = g.height;
    switch (uniform_int(0, 5)) {
      case 0: {
        const std::array<std::array<double, 2>, 8> corners = {{{0, 0},
                                                               {w - 1, 0},
                                                               {0, h - 1},
                                                               {w - 1, h - 1},
                                                               {-0.5, -0.5},
                                                               {w - 0.5, h - 0.5},
                                                               {w - 0.5 - 1e-9, -0.5},
                                                               {0.5 * (w - 1), 0.5 * (h - 1)}}};
        return corners[static_cast<size_t>(uniform_int(0, 7))];
      }
      case 1:
        return {static_cast<double>(uniform_int(0, g.width - 1)), static_cast<double>(uniform_int(0, g.height - 1))};
      case 2: {  // a cell centre of some level
        const int side = 1 << uniform_int(0, 7);
        return {uniform_int(0, padded_w / side + 1) * side + 0.5 * (side - 1),
                uniform_int(0, padded_h / side + 1) * side + 0.5 * (side - 1)};
      }
      case 3:  // on the padding or slightly outside the image
        return {uniform(-3.0, padded_w + 3.0), uniform(h - 0.5, padded_h + 3.0)};
      default: return {uniform(-3.0, w + 2.0), uniform(-3.0, h + 2.0)};
    }
  }

 private:
  std::int16_t pixel_noise(double p_invalid, double p_sky, int max_d) {
    const double u = uniform(0.0, 1.0);
    if (u < p_invalid) return chance(0.8) ? kInvalid : static_cast<std::int16_t>(-uniform_int(1, 32768));
    if (u < p_invalid + p_sky) return kSky;
    return random_d(max_d);
  }

  /// d = a + bx·x + by·y on [x0, x1) × [y0, y1); values ≤ 0 become sky or invalid.
  void fill_plane(DepthImage& img, int x0, int y0, int x1, int y1, int max_d) {
    const double a = uniform(-0.2 * max_d, max_d);
    const double slope = max_d / std::max(1.0, static_cast<double>(std::max(img.width(), img.height())));
    const double bx = uniform(-slope, slope), by = uniform(-slope, slope);
    const std::int16_t below = chance(0.5) ? kSky : kInvalid;
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        const double v = std::round(a + bx * (x - x0) + by * (y - y0));
        img.at(x, y) = v < 1 ? below : static_cast<std::int16_t>(std::min(v, 32767.0));
      }
    }
  }

  std::mt19937_64& rng_;
};

/// Depth range of the image's obstacles (d > 0): {nearest, farthest}, or {1, 1} when none.
std::array<double, 2> depth_range(const DepthImage& img, const StereoGeometry& g) {
  std::int16_t lo = std::numeric_limits<std::int16_t>::max(), hi = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const std::int16_t d = img.at(x, y);
      if (d > 0) lo = std::min(lo, d), hi = std::max(hi, d);
    }
  if (hi == 0) return {1.0, 1.0};
  return {depthavoid::detail::depth_of(hi, g), depthavoid::detail::depth_of(lo, g)};
}

/// True when some obstacle pixel at exactly depth z is inside the corridor (eq. 11 literally).
bool has_obstacle_at(const DepthImage& img, const StereoGeometry& g, const CorridorQuery& q, double z) {
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const std::int16_t d = img.at(x, y);
      if (d > 0 && depthavoid::detail::depth_of(d, g) == z && eq11_value(g, q.x_px, q.y_px, q.radius_m, x, y, z) <= 1.0)
        return true;
    }
  return false;
}

/// The brute force is eq. 9–11 literally (metres); the pyramid uses the pixel-space form
/// (x − xp)²/Ax + (y − yp)²/Ay ≤ (r/Z)². Both are exact in real arithmetic, so they can only
/// differ for a point within rounding (~1e-15 relative) of the ellipse boundary. When a mismatch
/// is seen, this decides whether such a boundary tie explains it: the pyramid's answer must be
/// the brute force's answer with some near-boundary pixels (|eq. 11 − 1| < 1e-12) counted in or
/// out. Anything else is a genuine mismatch.
bool explained_by_boundary_tie(const DepthImage& img, const StereoGeometry& g, const CorridorQuery& q,
                               const CorridorResult& pyr, std::string& note) {
  const double window = 1e-12;
  double z_strict = kInf, z_loose = kInf;  // nearest with near-boundary pixels out / in
  int near_boundary = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const std::int16_t d = img.at(x, y);
      if (d <= 0) continue;
      const double z = depthavoid::detail::depth_of(d, g);
      const double v = eq11_value(g, q.x_px, q.y_px, q.radius_m, x, y, z);
      if (v <= 1.0 + window) z_loose = std::min(z_loose, z);
      if (v <= 1.0 - window) z_strict = std::min(z_strict, z);
      if (std::abs(v - 1.0) <= window) {
        ++near_boundary;
        std::ostringstream s;
        s << std::setprecision(17) << " pixel (" << x << ", " << y << ") d=" << d << " eq11-1=" << v - 1.0 << ";";
        note += s.str();
      }
    }
  if (near_boundary == 0 || z_loose == z_strict) return false;
  const bool ray_valid = depthavoid::detail::ray_pixel_valid(img, q.x_px, q.y_px);
  if (pyr.free) {
    return pyr.obstacle_distance_m >= z_loose && pyr.obstacle_distance_m <= z_strict &&
           pyr.obstacle_distance_m > q.decision_distance_m && (ray_valid || std::isfinite(pyr.obstacle_distance_m));
  }
  if (!pyr.evidence) return !ray_valid && z_strict == kInf;
  return z_loose <= q.decision_distance_m && pyr.obstacle_distance_m <= q.decision_distance_m;
}

/// Compares one query; returns "" when they agree, else what differs.
std::string compare(const DepthImage& img, const StereoGeometry& g, const CorridorQuery& q, const CorridorResult& pyr,
                    const CorridorResult& brute) {
  std::ostringstream err;
  if (pyr.free != brute.free) err << "free differs; ";
  if (pyr.evidence != brute.evidence) err << "evidence differs; ";
  if (brute.free && pyr.free && !(pyr.obstacle_distance_m == brute.obstacle_distance_m)) {
    err << "free distance differs; ";
  }
  if (!pyr.free && pyr.evidence) {
    // Blocked: an obstacle at or nearer than τ, which is a real obstacle inside the corridor
    // (so no nearer than the nearest one).
    if (!(pyr.obstacle_distance_m <= q.decision_distance_m)) err << "blocked distance > tau; ";
    if (!(pyr.obstacle_distance_m >= brute.obstacle_distance_m)) err << "blocked distance < nearest; ";
    if (err.str().empty() && !has_obstacle_at(img, g, q, pyr.obstacle_distance_m))
      err << "blocked distance is no obstacle inside the corridor; ";
  }
  if (!pyr.evidence && pyr.obstacle_distance_m != kInf) err << "no evidence but finite distance; ";
  if (pyr.cells_visited < 0) err << "negative cells_visited; ";
  return err.str();
}

/// Runs queries on one image through a pyramid and the brute force, counting ties and failures.
struct EquivalenceStats {
  int cases = 0, free = 0, blocked = 0, no_evidence = 0, ties = 0, failures = 0;
};

void check_equivalence(const DepthImage& img, const StereoGeometry& g, const DisparityPyramid& pyramid,
                       const CorridorQuery& q, EquivalenceStats& stats, const std::string& context) {
  const CorridorResult pyr = depthavoid::test_corridor(pyramid, g, kPaperRule, q);
  const CorridorResult brute = depthavoid::test_corridor_brute_force(img, g, kPaperRule, q);
  ++stats.cases;
  if (brute.free)
    ++stats.free;
  else if (brute.evidence)
    ++stats.blocked;
  else
    ++stats.no_evidence;
  const std::string err = compare(img, g, q, pyr, brute);
  if (err.empty()) return;
  std::string note;
  if (explained_by_boundary_tie(img, g, q, pyr, note)) {
    ++stats.ties;
    std::cout << "[ boundary tie ] " << context << " " << describe(q) << " pyramid " << describe(pyr) << " brute "
              << describe(brute) << " near-boundary:" << note << "\n";
    return;
  }
  ++stats.failures;
  if (stats.failures <= 10) {
    std::string dump = testing::TempDir() + "corridor_mismatch_" + std::to_string(stats.failures) + ".dimg";
    write_dimg(dump, img);
    ADD_FAILURE() << err << "\n  " << context << "\n  geometry " << describe(g) << "\n  query " << describe(q)
                  << "\n  pyramid (top " << pyramid.top_level() << ") " << describe(pyr) << "\n  brute   "
                  << describe(brute) << "\n  image written to " << dump;
  }
}

TEST(CorridorEquivalence, RandomImagesGeometriesAndRays) {
  std::mt19937_64 rng = depthavoid::test::rng(2);
  SceneGenerator gen(rng);
  const int total = depthavoid::test::case_count(10000);
  EquivalenceStats stats;
  DisparityPyramid reused;  // rebuilt at every size and level: exercises build() reuse
  int image_index = 0;
  while (stats.cases < total && stats.failures < 10) {
    const cv::Size size = gen.random_size(/*allow_large=*/true);
    const DepthImage img = gen.random_image(size);
    const StereoGeometry g = gen.random_geometry(size);
    const int top = gen.chance(0.03) ? gen.uniform_int(8, 10) : gen.uniform_int(0, 7);
    reused.build(img, top);
    const DisparityPyramid fresh(img, gen.uniform_int(0, 7));
    const std::array<double, 2> range = depth_range(img, g);
    // Radius: 0, or up to an ellipse wider than the image at the nearest point (r·f/Z > w + h).
    const double r_cover = range[0] * (size.width + size.height) / g.focal_px;
    const int queries = size.area() > 20000 ? 4 : 8;
    for (int k = 0; k < queries && stats.cases < total; ++k) {
      const std::array<double, 2> ray = gen.random_ray(g, reused.width(0), reused.height(0));
      const double r = gen.chance(0.05) ? 0.0 : gen.log_uniform(1e-4 * r_cover, 3.0 * r_cover);
      double tau = gen.log_uniform(0.5 * range[0], 2.0 * range[1]);
      if (gen.chance(0.1)) {
        // τ exactly at an obstacle's depth: "at or nearer than τ" blocks.
        const std::int16_t d = img.at(gen.uniform_int(0, size.width - 1), gen.uniform_int(0, size.height - 1));
        if (d > 0) tau = depthavoid::detail::depth_of(d, g);
      }
      const CorridorQuery q = query(ray[0], ray[1], r, tau);
      const std::string context = "image " + std::to_string(image_index) + " (" + std::to_string(size.width) + "x" +
                                  std::to_string(size.height) + ") query " + std::to_string(k) + " seed " +
                                  std::to_string(depthavoid::test::base_seed());
      check_equivalence(img, g, k % 2 == 0 ? reused : fresh, q, stats, context);
    }
    ++image_index;
  }
  std::cout << "[ corridor equivalence ] " << stats.cases << " cases on " << image_index << " images: " << stats.free
            << " free, " << stats.blocked << " blocked, " << stats.no_evidence << " without evidence, " << stats.ties
            << " boundary ties\n";
  RecordProperty("cases", stats.cases);
  RecordProperty("boundary_ties", stats.ties);
  EXPECT_EQ(stats.failures, 0);
  EXPECT_GE(stats.cases, total);
  // Every outcome occurs often enough to be tested.
  EXPECT_GT(stats.free, total / 10);
  EXPECT_GT(stats.blocked, total / 10);
  EXPECT_GT(stats.no_evidence, total / 100);
}

// Radii and ray positions far beyond any real use are still valid input and must still agree.
TEST(CorridorEquivalence, ExtremeRadiiAndRayPositions) {
  std::mt19937_64 rng = depthavoid::test::rng(3);
  SceneGenerator gen(rng);
  EquivalenceStats stats;
  for (int image = 0; image < 40; ++image) {
    const cv::Size size = gen.random_size(false);
    const DepthImage img = gen.random_image(size);
    const StereoGeometry g = gen.random_geometry(size);
    const DisparityPyramid pyramid(img, gen.uniform_int(0, 7));
    for (const double r : {0.0, 1e-6, 1e4, 1e8, 1e12, 1e20, 1e100, 1e300}) {
      for (const double x : {-1e12, -1e6, 0.5 * (size.width - 1), 1e6, 1e12}) {
        for (const double y : {-1e6, 0.0, 1e9}) {
          const std::array<double, 2> range = depth_range(img, g);
          for (const double tau : {0.5 * range[0], 2.0 * range[1]}) {
            check_equivalence(img, g, pyramid, query(x, y, r, tau), stats, "extreme, image " + std::to_string(image));
          }
        }
      }
    }
  }
  EXPECT_EQ(stats.failures, 0);
}

/// The Middlebury pairs through SGBM and remove_specks, at 320×240 and full size.
TEST(CorridorEquivalence, MiddleburySgbm) {
  for (const char* folder : depthavoid::test::kPairs) {
    for (const cv::Size size : {cv::Size(320, 240), cv::Size()}) {
      DepthImage depth = depthavoid::test::sgbm_of_pair(folder, size);
      depthavoid::SpeckFilterConfig paper_specks;
      paper_specks.rule = depthavoid::SpeckRule::kPaper;
      depthavoid::remove_specks(depth, paper_specks);
      const int w = depth.width(), h = depth.height();
      const StereoGeometry g = std::string(folder) == "middlebury2014-motorcycle"
                                   ? motorcycle_calibration().scaled(w, h)
                                   : StereoGeometry::from_fov(w, h, deg(60.0), 0.16);
      // τ at quantiles of the depths, r at 4 px and 25 px of the median depth.
      std::vector<double> depths;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          if (depth.at(x, y) > 0) depths.push_back(depthavoid::detail::depth_of(depth.at(x, y), g));
      ASSERT_GT(depths.size(), static_cast<size_t>(w * h / 4)) << folder;
      std::sort(depths.begin(), depths.end());
      auto quantile = [&](double p) { return depths[static_cast<size_t>(p * static_cast<double>(depths.size() - 1))]; };
      const double z_median = quantile(0.5);
      const int top = 6;
      const DisparityPyramid pyramid(depth, top);
      EquivalenceStats stats;
      const bool full = size.area() == 0;
      const int nx = full ? 7 : 9, ny = full ? 5 : 7;
      for (int iy = 0; iy < ny; ++iy) {
        for (int ix = 0; ix < nx; ++ix) {
          const double x = ix * (w - 1.0) / (nx - 1) + (ix % 2 == 1 ? 0.37 : 0.0);
          const double y = iy * (h - 1.0) / (ny - 1) + (iy % 3 == 1 ? 0.5 : 0.0);
          for (const double r_px : {4.0, 25.0}) {
            for (const double p : {0.1, 0.5, 0.9}) {
              const CorridorQuery q = query(x, y, r_px * z_median / g.focal_px, quantile(p));
              check_equivalence(depth, g, pyramid, q, stats,
                                std::string(folder) + " " + std::to_string(w) + "x" + std::to_string(h));
            }
          }
        }
      }
      SCOPED_TRACE(std::string(folder) + " " + std::to_string(w) + "x" + std::to_string(h));
      std::cout << "[ middlebury ] " << folder << " " << w << "x" << h << ": " << stats.cases << " cases, "
                << stats.free << " free, " << stats.blocked << " blocked, " << stats.no_evidence
                << " without evidence, " << stats.ties << " boundary ties\n";
      EXPECT_EQ(stats.failures, 0);
      EXPECT_GT(stats.free, 0);
      EXPECT_GT(stats.blocked, 0);
    }
  }
}

// =============================================================================================
// 3. The speed-ups are on (cells visited, not time)
// =============================================================================================

/// 640×480: sky above the horizon, a far noisy field below it (120–600 m), a pole at 8 m on the
/// left and a box at 12 m on the right.
DepthImage far_field_scene(const StereoGeometry& g, std::mt19937_64& rng) {
  DepthImage depth(g.width, g.height, kSky);
  std::uniform_int_distribution<int> far(d_of_depth(g, 600.0), d_of_depth(g, 120.0));
  for (int y = g.height / 2; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) depth.at(x, y) = static_cast<std::int16_t>(far(rng));
  const std::int16_t pole = d_of_depth(g, 8.0), box = d_of_depth(g, 12.0);
  for (int y = 150; y < g.height; ++y)
    for (int x = 100; x < 130; ++x) depth.at(x, y) = pole;
  for (int y = 300; y < 400; ++y)
    for (int x = 500; x < 560; ++x) depth.at(x, y) = box;
  return depth;
}

TEST(CorridorSpeedUps, FewCellsOnAFarFieldScene) {
  const StereoGeometry g = paper_rig();
  std::mt19937_64 rng = depthavoid::test::rng(4);
  const DepthImage depth = far_field_scene(g, rng);
  const int pixels = g.width * g.height;
  const DisparityPyramid pyramid(depth, 7);
  const DisparityPyramid flat(depth, 0);  // no pyramid: level 0 only

  // A free corridor straight ahead, clear of the pole (190 px away, its ellipse ≈ 96 px) and the
  // box: its nearest obstacle is the far field.
  const CorridorQuery ahead = query(320, 240, 1.5, 30.0);
  const CorridorResult free_result = depthavoid::test_corridor(pyramid, g, kPaperRule, ahead);
  const CorridorResult brute = depthavoid::test_corridor_brute_force(depth, g, kPaperRule, ahead);
  ASSERT_TRUE(free_result.free) << describe(free_result);
  ASSERT_EQ(free_result.obstacle_distance_m, brute.obstacle_distance_m);
  EXPECT_GT(free_result.obstacle_distance_m, 100.0);
  std::cout << "[ speed-up 3 ] far field, free ahead: top 7 " << describe(free_result) << "\n";
  // Speed-up 3: the search starts at the top and splits only where the ellipse curve crosses.
  EXPECT_LT(free_result.cells_visited, pixels / 50) << describe(free_result);
  const CorridorResult flat_result = depthavoid::test_corridor(flat, g, kPaperRule, ahead);
  EXPECT_EQ(flat_result.obstacle_distance_m, free_result.obstacle_distance_m);
  EXPECT_LT(5 * free_result.cells_visited, flat_result.cells_visited)
      << "top level 7: " << free_result.cells_visited << ", level 0 only: " << flat_result.cells_visited;

  // A blocked ray beside the pole: speed-up 2 stops at the first obstacle within τ.
  const CorridorQuery beside = query(140, 300, 1.5, 30.0);
  const CorridorResult blocked = depthavoid::test_corridor(pyramid, g, kPaperRule, beside);
  ASSERT_FALSE(blocked.free) << describe(blocked);
  std::cout << "[ speed-up 2 ] far field, blocked beside the pole: " << describe(blocked) << "\n";
  EXPECT_LE(blocked.obstacle_distance_m, 30.0);
  EXPECT_LT(blocked.cells_visited, 60) << describe(blocked);

  // The brute force visits every pixel, the pyramid a tiny fraction.
  for (const CorridorQuery& q : {ahead, beside}) {
    const CorridorResult p = depthavoid::test_corridor(pyramid, g, kPaperRule, q);
    const CorridorResult b = depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q);
    EXPECT_EQ(b.cells_visited, pixels);
    EXPECT_LT(100 * p.cells_visited, b.cells_visited) << describe(q) << describe(p);
  }
}

/// 640×480, a slanted surface (like the ground): 12 m at the top row, 6 m at the bottom row, so
/// that every row of top cells holds a nearer obstacle than the row above it.
DepthImage slanted_scene(const StereoGeometry& g) {
  DepthImage depth(g.width, g.height, kSky);
  const double d_top = d_of_depth(g, 12.0), d_bottom = d_of_depth(g, 6.0);
  for (int y = 0; y < g.height; ++y) {
    const auto d = static_cast<std::int16_t>(std::lround(d_top + (d_bottom - d_top) * y / (g.height - 1.0)));
    for (int x = 0; x < g.width; ++x) depth.at(x, y) = d;
  }
  return depth;
}

/// 640×480 of noise: every pixel a random disparity of 12–25 m.
DepthImage noisy_near_scene(const StereoGeometry& g, std::mt19937_64& rng) {
  DepthImage depth(g.width, g.height, kSky);
  std::uniform_int_distribution<int> near(d_of_depth(g, 25.0), d_of_depth(g, 12.0));
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) depth.at(x, y) = static_cast<std::int16_t>(near(rng));
  return depth;
}

// Speed-up 2: on the slanted surface the search meets nearer obstacles row after row of top
// cells. With τ = 30 m (everything blocks) it stops at the first; with τ = 5 m (nothing
// blocks) it has to go on to the nearest.
TEST(CorridorSpeedUps, EarlyStopAtTheFirstObstacleWithinTau) {
  const StereoGeometry g = paper_rig();
  const DepthImage depth = slanted_scene(g);
  const DisparityPyramid pyramid(depth, 5);
  const CorridorResult blocked = depthavoid::test_corridor(pyramid, g, kPaperRule, query(320, 240, 1.5, 30.0));
  const CorridorQuery passing = query(320, 240, 1.5, 5.0);
  const CorridorResult full = depthavoid::test_corridor(pyramid, g, kPaperRule, passing);
  ASSERT_FALSE(blocked.free);
  ASSERT_TRUE(full.free);
  ASSERT_EQ(full.obstacle_distance_m,
            depthavoid::test_corridor_brute_force(depth, g, kPaperRule, passing).obstacle_distance_m);
  std::cout << "[ speed-up 2 ] blocked " << describe(blocked) << ", free " << describe(full) << "\n";
  EXPECT_LT(blocked.cells_visited, 40) << describe(blocked);
  EXPECT_LT(4 * blocked.cells_visited, full.cells_visited)
      << "blocked " << describe(blocked) << " free " << describe(full);
}

// Speed-up 1: in noise every cell holds an obstacle, but once the nearest so far is known the
// cells that cannot be nearer are skipped without being split. The ellipse of the far end of the
// noise holds ≈ π·sx·sy ≈ 3·10⁴ pixels; the free search visits a few of them.
TEST(CorridorSpeedUps, SkipsCellsThatCannotBeNearer) {
  const StereoGeometry g = paper_rig();
  std::mt19937_64 rng = depthavoid::test::rng(5);
  const DepthImage depth = noisy_near_scene(g, rng);
  for (const int top : {4, 7}) {
    const DisparityPyramid pyramid(depth, top);
    const CorridorQuery passing = query(320, 240, 1.5, 5.0);
    const CorridorResult full = depthavoid::test_corridor(pyramid, g, kPaperRule, passing);
    ASSERT_TRUE(full.free);
    ASSERT_EQ(full.obstacle_distance_m,
              depthavoid::test_corridor_brute_force(depth, g, kPaperRule, passing).obstacle_distance_m);
    std::cout << "[ speed-up 1 ] top " << top << " free " << describe(full) << "\n";
    EXPECT_LT(full.cells_visited, 300) << describe(full);
  }
}

// =============================================================================================
// 4. Thread safety: one const pyramid, two threads
// =============================================================================================

TEST(CorridorThreads, TwoThreadsOnOneConstPyramid) {
  std::mt19937_64 rng = depthavoid::test::rng(6);
  SceneGenerator gen(rng);
  const cv::Size size(320, 240);
  DepthImage img = gen.random_image(size);
  const StereoGeometry g = StereoGeometry::from_fov(size.width, size.height, deg(64.0), 0.3);
  const DisparityPyramid pyramid(img, 6);
  const std::array<double, 2> range = depth_range(img, g);
  std::vector<CorridorQuery> queries;
  for (int k = 0; k < 4000; ++k) {
    const std::array<double, 2> ray = gen.random_ray(g, pyramid.width(0), pyramid.height(0));
    queries.push_back(
        query(ray[0], ray[1], gen.log_uniform(0.01, 20.0), gen.log_uniform(0.5 * range[0], 2.0 * range[1])));
  }
  std::vector<CorridorResult> sequential;
  for (const CorridorQuery& q : queries) sequential.push_back(depthavoid::test_corridor(pyramid, g, kPaperRule, q));

  const DisparityPyramid& shared = pyramid;
  std::vector<CorridorResult> a(queries.size()), b(queries.size());
  auto run = [&](std::vector<CorridorResult>& out, bool reverse) {
    for (size_t n = 0; n < queries.size(); ++n) {
      const size_t k = reverse ? queries.size() - 1 - n : n;
      out[k] = depthavoid::test_corridor(shared, g, kPaperRule, queries[k]);
    }
  };
  std::thread t1(run, std::ref(a), false);
  std::thread t2(run, std::ref(b), true);
  t1.join();
  t2.join();
  int mismatches = 0;
  for (size_t k = 0; k < queries.size(); ++k) {
    for (const CorridorResult* r : {&a[k], &b[k]}) {
      const bool same = r->free == sequential[k].free && r->evidence == sequential[k].evidence &&
                        r->obstacle_distance_m == sequential[k].obstacle_distance_m &&
                        r->cells_visited == sequential[k].cells_visited;
      if (!same && ++mismatches <= 5)
        ADD_FAILURE() << describe(queries[k]) << " threaded " << describe(*r) << " sequential "
                      << describe(sequential[k]);
    }
  }
  EXPECT_EQ(mismatches, 0);
}

// =============================================================================================
// 5. Bad input
// =============================================================================================

TEST(CorridorBadInput, InvalidQueriesThrow) {
  const StereoGeometry g = StereoGeometry::from_fov(64, 48, deg(64.0), 0.3);
  const DepthImage depth(64, 48, 100);
  const DisparityPyramid pyramid(depth, 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const CorridorQuery bad[] = {query(nan, 10, 1.5, 30),   query(10, nan, 1.5, 30), query(kInf, 10, 1.5, 30),
                               query(10, -kInf, 1.5, 30), query(10, 10, -1.0, 30), query(10, 10, -1e-300, 30),
                               query(10, 10, nan, 30),    query(10, 10, kInf, 30), query(10, 10, 1.5, 0.0),
                               query(10, 10, 1.5, -5.0),  query(10, 10, 1.5, nan), query(10, 10, 1.5, kInf)};
  for (const CorridorQuery& q : bad) {
    SCOPED_TRACE(describe(q));
    EXPECT_THROW(q.validate(), depthavoid::Error);
    EXPECT_THROW(depthavoid::test_corridor(pyramid, g, kPaperRule, q), depthavoid::Error);
    EXPECT_THROW(depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q), depthavoid::Error);
  }
  try {
    depthavoid::test_corridor(pyramid, g, kPaperRule, query(10, 10, -1.0, 30));
    ADD_FAILURE() << "no exception";
  } catch (const depthavoid::Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("depthavoid:", 0), 0u) << what;
    EXPECT_NE(what.find("radius_m"), std::string::npos) << what;
  }
  // Valid edge values do not throw.
  EXPECT_NO_THROW(depthavoid::test_corridor(pyramid, g, kPaperRule, query(-100, 1e6, 0.0, 1e-9)));
}

TEST(CorridorBadInput, PyramidMustMatchTheGeometryAndBeBuilt) {
  const StereoGeometry g = StereoGeometry::from_fov(64, 48, deg(64.0), 0.3);
  const CorridorQuery q = query(10, 10, 1.5, 30);
  for (const cv::Size other : {cv::Size(48, 64), cv::Size(63, 48), cv::Size(64, 49), cv::Size(128, 96)}) {
    const DisparityPyramid pyramid(DepthImage(other.width, other.height, 100), 3);
    EXPECT_THROW(depthavoid::test_corridor(pyramid, g, kPaperRule, q), depthavoid::Error)
        << other.width << "x" << other.height;
  }
  // Same padded size (64×48 and 60×45 both pad to 64×48 at level 4) is still another image.
  const DisparityPyramid padded_same(DepthImage(60, 45, 100), 4);
  EXPECT_THROW(depthavoid::test_corridor(padded_same, g, kPaperRule, q), depthavoid::Error);
  const DisparityPyramid unbuilt;
  EXPECT_THROW(depthavoid::test_corridor(unbuilt, g, kPaperRule, q), depthavoid::Error);
}

}  // namespace

// The cell visitor sees exactly the cells the search counts, and the search's verdict follows
// from what it saw: a blocked corridor ends on an inside cell at or nearer than τ.
TEST(CorridorVisitor, SeesEveryVisitedCell) {
  auto rng = depthavoid::test::rng(0xC311);
  const depthavoid::StereoGeometry g = depthavoid::StereoGeometry::from_fov(96, 72, 1.1, 0.3);
  std::uniform_int_distribution<int> value(-16, 600);
  std::uniform_real_distribution<double> px(0.0, 95.0), py(0.0, 71.0), radius(0.05, 3.0), tau(1.0, 60.0);
  for (int k = 0; k < depthavoid::test::case_count(300); ++k) {
    depthavoid::DepthImage depth(96, 72);
    for (int y = 0; y < 72; ++y)
      for (int x = 0; x < 96; ++x) depth.at(x, y) = static_cast<std::int16_t>(value(rng) * ((x / 16 + y / 16) % 3));
    const depthavoid::DisparityPyramid pyramid(depth, 4);
    const depthavoid::CorridorQuery q{px(rng), py(rng), radius(rng), tau(rng)};
    int seen = 0, inside = 0;
    double last_inside_m = 0;
    const auto r =
        depthavoid::test_corridor(pyramid, g, kPaperRule, q, [&](int level, int i, int j, depthavoid::CellOutcome o) {
          ++seen;
          if (o == depthavoid::CellOutcome::kInside) {
            ++inside;
            last_inside_m = g.depth_from_disparity(pyramid.at(level, i, j) / 16.0);
          }
        });
    ASSERT_EQ(seen, r.cells_visited) << "case " << k;
    if (!r.free && std::isfinite(r.obstacle_distance_m)) {
      ASSERT_GT(inside, 0);
      ASSERT_LE(last_inside_m, q.decision_distance_m);
      ASSERT_EQ(last_inside_m, r.obstacle_distance_m);
    }
    EXPECT_EQ(depthavoid::test_corridor(pyramid, g, kPaperRule, q).free, r.free);
  }
}
