// Tests of cost.hpp: the spherical angles of eq. 14, the angle difference of eq. 13 and the cost
// K of eq. 12 (paper §4.3.1), with hand-computed values, and CostWeights::validate().
//
// Camera frame (docs/usage.md): x right, y down, z forward. Azimuth α_x = atan2(X, Z) is positive to
// the right, elevation α_y = atan2(Y, √(X² + Z²)) is positive downwards.

#include "depthavoid/core/cost.hpp"  // first: the header must compile on its own

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <limits>
#include <random>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "depthavoid/core/stereo_geometry.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::angle_difference;
using depthavoid::cost;
using depthavoid::CostWeights;
using depthavoid::direction_angles;
using depthavoid::direction_cost;
using depthavoid::DirectionAngles;
using depthavoid::distance_cost;
using depthavoid::Error;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTol = 1e-12;
const double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

using depthavoid::test::error_message;
using depthavoid::test::expect_error;

void expect_angles(const Vector3d& p, double azimuth, double elevation) {
  const DirectionAngles a = direction_angles(p);
  EXPECT_NEAR(a.azimuth_rad, azimuth, kTol) << "p = " << p.transpose();
  EXPECT_NEAR(a.elevation_rad, elevation, kTol) << "p = " << p.transpose();
}

// ---- eq. 14 ----------------------------------------------------------------------------------

TEST(DirectionAngles, HandComputedDirections) {
  // Straight ahead: atan2(0, 1) = 0, atan2(0, 1) = 0.
  expect_angles({0, 0, 1}, 0.0, 0.0);
  // (1, 0, 1): azimuth atan2(1, 1) = π/4 (to the right), elevation atan2(0, √2) = 0.
  expect_angles({1, 0, 1}, kPi / 4, 0.0);
  // (−1, 0, 1): azimuth −π/4 (to the left).
  expect_angles({-1, 0, 1}, -kPi / 4, 0.0);
  // (0, 1, 1): azimuth atan2(0, 1) = 0, elevation atan2(1, √(0 + 1)) = π/4 — positive is DOWN.
  expect_angles({0, 1, 1}, 0.0, kPi / 4);
  // (0, −1, 1): elevation −π/4 (up).
  expect_angles({0, -1, 1}, 0.0, -kPi / 4);
  // (1, 1, 1): azimuth atan2(1, 1) = π/4; elevation atan2(1, √2) = atan(1/√2) ≈ 0.6154797.
  expect_angles({1, 1, 1}, kPi / 4, std::atan(1.0 / std::sqrt(2.0)));
  EXPECT_NEAR(direction_angles({1, 1, 1}).elevation_rad, 0.6154797086703873, 1e-12);
  // (√3, 0, 1): azimuth atan(√3) = π/3.
  expect_angles({std::sqrt(3.0), 0, 1}, kPi / 3, 0.0);
  // Sideways: (1, 0, 0) azimuth atan2(1, 0) = π/2; (0, 1, 0) elevation atan2(1, 0) = π/2.
  expect_angles({1, 0, 0}, kPi / 2, 0.0);
  expect_angles({0, 1, 0}, 0.0, kPi / 2);
  // Behind the camera: (1, 0, −1) azimuth atan2(1, −1) = 3π/4.
  expect_angles({1, 0, -1}, 3 * kPi / 4, 0.0);
  // (3, 4, 12) (|p| = 13): azimuth atan2(3, 12), elevation atan2(4, √(9 + 144)) = atan2(4, √153).
  expect_angles({3, 4, 12}, std::atan2(3.0, 12.0), std::atan2(4.0, std::sqrt(153.0)));
}

TEST(DirectionAngles, IndependentOfTheLengthOfTheVector) {
  auto rng = depthavoid::test::rng(0xC0571);
  std::uniform_real_distribution<double> u(-5.0, 5.0), scale(1e-3, 1e3);
  for (int c = 0; c < depthavoid::test::case_count(500); ++c) {
    const Vector3d p(u(rng), u(rng), std::abs(u(rng)) + 0.1);
    const double s = scale(rng);
    const DirectionAngles a = direction_angles(p), b = direction_angles(s * p);
    EXPECT_NEAR(a.azimuth_rad, b.azimuth_rad, 1e-12);
    EXPECT_NEAR(a.elevation_rad, b.elevation_rad, 1e-12);
    // Eq. 14 written out once more: tan α_x = X / Z, sin α_y = Y / |p|.
    EXPECT_NEAR(std::tan(a.azimuth_rad), p.x() / p.z(), 1e-9 * (1 + std::abs(p.x() / p.z())));
    EXPECT_NEAR(std::sin(a.elevation_rad), p.y() / p.norm(), 1e-12);
  }
}

TEST(DirectionAngles, OfPixelRaysFollowThePinholeModel) {
  // The ray of pixel (x, y) has X/Z = (x − cx)/f and Y/Z = (y − cy)/f (eq. 9), so
  // α_x = atan((x − cx)/f) and α_y = atan2((y − cy)/f, √(1 + ((x − cx)/f)²)).
  const auto g = depthavoid::StereoGeometry::from_fov(640, 480, 64.0 * kPi / 180.0, 0.30);
  for (const auto& px : {std::pair<double, double>{0, 0}, {319.5, 239.5}, {639, 479}, {100, 400}}) {
    const double u = (px.first - g.cx_px) / g.focal_px, v = (px.second - g.cy_px) / g.focal_px;
    const DirectionAngles a = direction_angles(g.point_from_pixel(px.first, px.second, 7.0));
    EXPECT_NEAR(a.azimuth_rad, std::atan(u), 1e-12);
    EXPECT_NEAR(a.elevation_rad, std::atan2(v, std::sqrt(1 + u * u)), 1e-12);
  }
  // The image corner at 64° horizontal FOV: the left edge (x = −0.5) is at azimuth −32°.
  const DirectionAngles edge = direction_angles(g.point_from_pixel(-0.5, g.cy_px, 1.0));
  EXPECT_NEAR(edge.azimuth_rad, -32.0 * kPi / 180.0, 1e-12);
  EXPECT_NEAR(edge.elevation_rad, 0.0, 1e-12);
}

// ---- eq. 13 ----------------------------------------------------------------------------------

TEST(AngleDifference, HandComputedValues) {
  EXPECT_NEAR(angle_difference(0.0, 0.0), 0.0, kTol);
  EXPECT_NEAR(angle_difference(0.1, 0.3), 0.2, kTol);
  EXPECT_NEAR(angle_difference(0.3, 0.1), 0.2, kTol);
  EXPECT_NEAR(angle_difference(-0.4, 0.5), 0.9, kTol);
  EXPECT_NEAR(angle_difference(kPi / 2, -kPi / 2), kPi, kTol);
  // Wrap: 3.1 and −3.1 are 6.2 apart the long way, 2π − 6.2 ≈ 0.0831853 the short way.
  EXPECT_NEAR(angle_difference(3.1, -3.1), 2 * kPi - 6.2, kTol);
  EXPECT_NEAR(angle_difference(-3.1, 3.1), 2 * kPi - 6.2, kTol);
  // Just over π apart: π + 0.1 → π − 0.1.
  EXPECT_NEAR(angle_difference(kPi / 2 + 0.05, -kPi / 2 - 0.05), kPi - 0.1, 1e-12);
  // Full turns do not count: 7 − 0 = 7 = 2π + 0.71681…
  EXPECT_NEAR(angle_difference(7.0, 0.0), 7.0 - 2 * kPi, kTol);
  EXPECT_NEAR(angle_difference(0.25 + 4 * kPi, 0.0), 0.25, 1e-12);
}

TEST(AngleDifference, RandomAnglesAreSymmetricWrappedAndInZeroPi) {
  auto rng = depthavoid::test::rng(0xA9D1F);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (int c = 0; c < depthavoid::test::case_count(2000); ++c) {
    const double a = u(rng), b = u(rng);
    const double d = angle_difference(a, b);
    EXPECT_GE(d, 0.0);
    EXPECT_LE(d, kPi + 1e-12);
    EXPECT_NEAR(d, angle_difference(b, a), 1e-12);
    // The same as the smallest |a − b − 2πk| over the integers k.
    double best = kInf;
    for (int k = -5; k <= 5; ++k) best = std::min(best, std::abs(a - b - 2 * kPi * k));
    EXPECT_NEAR(d, best, 1e-9) << a << " " << b;
    // For two directions in front of the camera (|α| < π/2) it is eq. 13's plain |a − b|.
    const double fa = std::fmod(a, kPi / 2), fb = std::fmod(b, kPi / 2);
    EXPECT_NEAR(angle_difference(fa, fb), std::abs(fa - fb), 1e-12);
  }
}

// ---- the bounded atan2 of the candidate order --------------------------------------------------

// The avoider orders candidates by a lower bound of their cost computed with atan2_bounded; the
// order is exact only if its error stays within kAtan2BoundedError. Checked against std::atan2
// over whole turns (every 10⁻⁴ rad, so the octant boundaries and the reduction's switch at
// tan(π/8) are crossed from both sides), on the axes and the diagonals exactly, at tiny and huge
// magnitudes, and with the error asserted ten times below the bound the order relies on.
TEST(BoundedAtan2, WithinItsBoundOverWholeTurns) {
  using depthavoid::detail::atan2_bounded;
  using depthavoid::detail::kAtan2BoundedError;
  double worst = 0;
  for (const double radius : {1e-300, 1e-8, 1.0, 3.7, 1e8, 1e300}) {
    for (int k = -31416; k <= 31416; ++k) {
      const double angle = k * 1e-4;
      const double y = radius * std::sin(angle), x = radius * std::cos(angle);
      worst = std::max(worst, std::abs(atan2_bounded(y, x) - std::atan2(y, x)));
    }
  }
  for (const double v : {1e-310, 1e-5, 1.0, 2.5e7}) {
    for (const auto& [y, x] : {std::pair{0.0, v},
                               {v, 0.0},
                               {-v, 0.0},
                               {0.0, -v},
                               {v, v},
                               {-v, v},
                               {v, -v},
                               {-v, -v},
                               {v * 0.41421356237309503, v},
                               {v, v * 0.41421356237309503}}) {
      worst = std::max(worst, std::abs(atan2_bounded(y, x) - std::atan2(y, x)));
    }
  }
  EXPECT_LE(worst, kAtan2BoundedError / 10) << "largest error " << worst;
  EXPECT_GT(worst, 0.0) << "an exact atan2 would not need the bound";
  // Where it falls back: the origin (with its signed zeros), infinities and NaN, as std::atan2.
  for (const auto& [y, x] :
       {std::pair{0.0, 0.0}, {-0.0, 0.0}, {0.0, -0.0}, {-0.0, -0.0}, {1.0, kInf}, {kInf, -kInf}, {-kInf, 2.0}}) {
    EXPECT_EQ(atan2_bounded(y, x), std::atan2(y, x)) << y << ", " << x;
  }
  EXPECT_TRUE(std::isnan(atan2_bounded(kNaN, 1.0)));
  EXPECT_TRUE(std::isnan(atan2_bounded(1.0, kNaN)));
}

TEST(BoundedAtan2, DirectionAnglesWithinTwiceTheBound) {
  using depthavoid::detail::direction_angles_bounded;
  using depthavoid::detail::kAtan2BoundedError;
  auto rng = depthavoid::test::rng(0xB0B0);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int c = 0; c < depthavoid::test::case_count(20000); ++c) {
    const Vector3d p(u(rng), u(rng), u(rng));
    const DirectionAngles exact = direction_angles(p), bounded = direction_angles_bounded(p);
    EXPECT_LE(std::abs(exact.azimuth_rad - bounded.azimuth_rad), 2 * kAtan2BoundedError) << p.transpose();
    EXPECT_LE(std::abs(exact.elevation_rad - bounded.elevation_rad), 2 * kAtan2BoundedError) << p.transpose();
  }
}

// ---- eq. 12 ----------------------------------------------------------------------------------

TEST(Cost, DefaultWeightsAreThePapers) {
  const CostWeights w;
  EXPECT_EQ(w.distance_per_m, 0.0);  // c_z = 0 (§4.3.1, last paragraph)
  EXPECT_EQ(w.azimuth_per_rad, 1.0);
  EXPECT_EQ(w.elevation_per_rad, 1.0);
  EXPECT_GT(w.distance_cap_m, 0.0);
  EXPECT_NO_THROW(w.validate());
}

TEST(Cost, HandComputedWithDefaultWeights) {
  const CostWeights w;
  const Vector3d ahead(0, 0, 1);
  // Same direction as the reference: K = 0 whatever the distance (c_z = 0).
  EXPECT_NEAR(cost(w, 10.0, ahead, ahead), 0.0, kTol);
  EXPECT_NEAR(cost(w, kInf, ahead, ahead), 0.0, kTol);  // 0·min(∞, cap) = 0, not NaN
  // (1, 0, 1) against straight ahead: Δα_x = π/4, Δα_y = 0 → K = π/4.
  EXPECT_NEAR(cost(w, 25.0, {1, 0, 1}, ahead), kPi / 4, kTol);
  // (0, 1, 1): Δα_x = 0, Δα_y = π/4 → K = π/4.
  EXPECT_NEAR(cost(w, 25.0, {0, 1, 1}, ahead), kPi / 4, kTol);
  // (1, 1, 1): K = π/4 + atan(1/√2) ≈ 0.785398 + 0.615480 = 1.400878.
  EXPECT_NEAR(cost(w, 25.0, {1, 1, 1}, ahead), kPi / 4 + std::atan(1 / std::sqrt(2.0)), kTol);
  EXPECT_NEAR(cost(w, 25.0, {1, 1, 1}, ahead), 1.4008778721, 1e-9);
  // Against a reference that is not straight ahead: (−1, 0, 1) vs (1, 0, 1): Δα_x = π/2.
  EXPECT_NEAR(cost(w, 25.0, {-1, 0, 1}, {1, 0, 1}), kPi / 2, kTol);
  // (1, 0, 1) vs (0, −1, 1): Δα_x = π/4, Δα_y = |0 − (−π/4)| = π/4 → K = π/2.
  EXPECT_NEAR(cost(w, 25.0, {1, 0, 1}, {0, -1, 1}), kPi / 2, kTol);
  // The parts: direction_cost + distance_cost.
  EXPECT_NEAR(direction_cost(w, direction_angles({1, 1, 1}), direction_angles(ahead)),
              kPi / 4 + std::atan(1 / std::sqrt(2.0)), kTol);
  EXPECT_EQ(distance_cost(w, 42.0), 0.0);
}

TEST(Cost, HeadingAndAltitudeWeighting) {
  // Two candidates that turn by the same angle θ = 0.3 rad: A changes heading (azimuth θ),
  // B changes altitude (elevation θ). Reference: straight ahead.
  const double theta = 0.3, t = std::tan(theta);
  const Vector3d ahead(0, 0, 1), a(t, 0, 1), b(0, t, 1);
  CostWeights w;
  // Defaults: a tie, K = θ for both.
  EXPECT_NEAR(cost(w, 50, a, ahead), theta, kTol);
  EXPECT_NEAR(cost(w, 50, b, ahead), theta, kTol);
  // c_x = 2, c_y = 0.5: a change of altitude is cheaper. K_A = 2θ = 0.6, K_B = θ/2 = 0.15: B wins.
  w.azimuth_per_rad = 2.0;
  w.elevation_per_rad = 0.5;
  ASSERT_NO_THROW(w.validate());
  EXPECT_NEAR(cost(w, 50, a, ahead), 0.6, kTol);
  EXPECT_NEAR(cost(w, 50, b, ahead), 0.15, kTol);
  EXPECT_LT(cost(w, 50, b, ahead), cost(w, 50, a, ahead));
  // Even a larger change of altitude (2θ) beats the heading change: K = 0.5·0.6 = 0.3 < 0.6.
  const Vector3d b2(0, std::tan(2 * theta), 1);
  EXPECT_NEAR(cost(w, 50, b2, ahead), 0.3, kTol);
  EXPECT_LT(cost(w, 50, b2, ahead), cost(w, 50, a, ahead));
  // The other way round (c_x = 0.5, c_y = 2): keeping the altitude wins, A beats B.
  std::swap(w.azimuth_per_rad, w.elevation_per_rad);
  EXPECT_NEAR(cost(w, 50, a, ahead), 0.15, kTol);
  EXPECT_NEAR(cost(w, 50, b, ahead), 0.6, kTol);
  EXPECT_LT(cost(w, 50, a, ahead), cost(w, 50, b, ahead));
  // c_y = 0: any change of altitude is free.
  w.elevation_per_rad = 0.0;
  EXPECT_NEAR(cost(w, 50, {0, 5, 1}, ahead), 0.0, kTol);
}

TEST(Cost, NegativeDistanceWeightPrefersTheLongerCorridor) {
  const Vector3d ahead(0, 0, 1);
  // A: straight ahead, free for 20 m. B: 0.2 rad to the right, free for 60 m.
  const Vector3d a = ahead, b(std::tan(0.2), 0, 1);
  CostWeights w;
  // c_z = 0 (paper): only the change of direction counts, A (K = 0) beats B (K = 0.2).
  EXPECT_LT(cost(w, 20, a, ahead), cost(w, 60, b, ahead));
  // c_z = −0.1 /m: K_A = −2, K_B = −6 + 0.2 = −5.8, B wins.
  w.distance_per_m = -0.1;
  ASSERT_NO_THROW(w.validate());
  EXPECT_NEAR(cost(w, 20, a, ahead), -2.0, kTol);
  EXPECT_NEAR(cost(w, 60, b, ahead), -5.8, kTol);
  EXPECT_LT(cost(w, 60, b, ahead), cost(w, 20, a, ahead));
  // The same direction: the farther one always wins.
  EXPECT_LT(cost(w, 30.5, a, ahead), cost(w, 30.0, a, ahead));
}

TEST(Cost, DistanceCapCapsInfinity) {
  CostWeights w;
  w.distance_per_m = -1.0;
  w.distance_cap_m = 50.0;
  EXPECT_EQ(distance_cost(w, 30.0), -30.0);
  EXPECT_EQ(distance_cost(w, 50.0), -50.0);
  EXPECT_EQ(distance_cost(w, 80.0), -50.0);
  EXPECT_EQ(distance_cost(w, kInf), -50.0);  // no obstacle at all: Z = +∞ → capped, finite
  const Vector3d ahead(0, 0, 1);
  EXPECT_EQ(cost(w, kInf, ahead, ahead), -50.0);
  EXPECT_TRUE(std::isfinite(cost(w, kInf, {1, 1, 1}, ahead)));
  EXPECT_NEAR(cost(w, kInf, {1, 0, 1}, ahead), -50.0 + kPi / 4, kTol);
  // Beyond the cap distance no longer separates candidates: the direction decides.
  EXPECT_LT(cost(w, 60, ahead, ahead), cost(w, kInf, {0.1, 0, 1}, ahead));
  // Positive c_z (prefer near, an odd choice but legal) with the default cap of 100 m.
  CostWeights p;
  p.distance_per_m = 0.5;
  EXPECT_EQ(distance_cost(p, kInf), 0.5 * p.distance_cap_m);
}

// ---- validation ------------------------------------------------------------------------------

TEST(CostWeights, ValidateNamesTheField) {
  auto with = [](auto change) {
    CostWeights w;
    change(w);
    return w;
  };
  expect_error([&] { with([](CostWeights& w) { w.distance_per_m = kNaN; }).validate(); },
               {"CostWeights.distance_per_m", "finite"});
  expect_error([&] { with([](CostWeights& w) { w.distance_per_m = -kInf; }).validate(); },
               {"CostWeights.distance_per_m"});
  expect_error([&] { with([](CostWeights& w) { w.azimuth_per_rad = kNaN; }).validate(); },
               {"CostWeights.azimuth_per_rad"});
  expect_error([&] { with([](CostWeights& w) { w.elevation_per_rad = kNaN; }).validate(); },
               {"CostWeights.elevation_per_rad"});
  expect_error([&] { with([](CostWeights& w) { w.azimuth_per_rad = -0.5; }).validate(); },
               {"CostWeights.azimuth_per_rad", "-0.5", ">= 0"});
  expect_error([&] { with([](CostWeights& w) { w.elevation_per_rad = -1.0; }).validate(); },
               {"CostWeights.elevation_per_rad", "-1", ">= 0"});
  expect_error([&] { with([](CostWeights& w) { w.azimuth_per_rad = kInf; }).validate(); },
               {"CostWeights.azimuth_per_rad"});
  expect_error([&] { with([](CostWeights& w) { w.distance_cap_m = 0.0; }).validate(); },
               {"CostWeights.distance_cap_m", "> 0"});
  expect_error([&] { with([](CostWeights& w) { w.distance_cap_m = -3.0; }).validate(); },
               {"CostWeights.distance_cap_m", "-3"});
  expect_error([&] { with([](CostWeights& w) { w.distance_cap_m = kInf; }).validate(); },
               {"CostWeights.distance_cap_m"});
  expect_error([&] { with([](CostWeights& w) { w.distance_cap_m = kNaN; }).validate(); },
               {"CostWeights.distance_cap_m"});
  // Legal edge values.
  EXPECT_NO_THROW(with([](CostWeights& w) { w.azimuth_per_rad = 0.0; }).validate());
  EXPECT_NO_THROW(with([](CostWeights& w) { w.elevation_per_rad = 0.0; }).validate());
  EXPECT_NO_THROW(with([](CostWeights& w) { w.distance_per_m = -5.0; }).validate());
  EXPECT_NO_THROW(with([](CostWeights& w) { w.distance_cap_m = 1e-6; }).validate());
}

}  // namespace
