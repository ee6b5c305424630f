// Tests of the corridor evaluation against ground truth (core/evaluation.hpp, docs/evaluate.md) and of
// `depthavoid evaluate`.
//
//  1. Synthetic scenes with a known answer, computed here from the geometry (never from the
//     library's code): a wall nearer than τ blocks every ray; a wall beyond τ leaves every ray
//     free, observable where the z_near cross-section fits into the image; a thin pole blocks
//     exactly the rays whose cylinder it enters (the distance between two lines); sparse ground
//     truth makes nothing observable.
//  2. The reference's cross-sections against a count over every pixel position.
//  3. The counting of outcomes, recall and false free on a handmade case; the miss causes.
//  4. The picture; bad input throws depthavoid::Error.
//  5. The command on the bundled Middlebury pair, and its bad inputs (exit 2, one line).

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/evaluation.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/viz/evaluation_view.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using depthavoid::CorridorCounts;
using depthavoid::CorridorModel;
using depthavoid::CorridorSlices;
using depthavoid::DepthImage;
using depthavoid::DepthQuality;
using depthavoid::EvaluationConfig;
using depthavoid::GroundTruthCorridor;
using depthavoid::GroundTruthCorridors;
using depthavoid::LibraryCorridor;
using depthavoid::PairEvaluation;
using depthavoid::RayCause;
using depthavoid::RayOutcome;
using depthavoid::StereoGeometry;

constexpr double kTau = 12.0;    // m
constexpr double kRadius = 1.0;  // m
constexpr double kNear = 5.0;    // m: the default config's z_near (the tests leave the config as it is)

StereoGeometry rig() { return depthavoid::test::paper_rig(160, 120); }

// A scene as the library gets it (depth codes) and as the ground truth has it (the same, in px).
struct Scene {
  StereoGeometry g = rig();
  cv::Mat codes = cv::Mat(g.height, g.width, CV_16SC1, cv::Scalar(DepthImage::kInvalid));
  cv::Mat truth() const {
    cv::Mat t(codes.size(), CV_32FC1);
    for (int y = 0; y < codes.rows; ++y) {
      for (int x = 0; x < codes.cols; ++x) {
        const std::int16_t d = codes.at<std::int16_t>(y, x);
        t.at<float>(y, x) = d > 0 ? static_cast<float>(d / 16.0) : std::numeric_limits<float>::infinity();
      }
    }
    return t;
  }
  // Depth (m) of a code as the ground truth holds it.
  double depth_of(std::int16_t d) const { return g.bf() / (d / 16.0); }
  depthavoid::Frame frame() const {
    depthavoid::Frame f;
    f.left = depthavoid::test::textured_image(g.width, g.height, 7);
    f.depth = DepthImage(codes.clone());
    return f;
  }
};

EvaluationConfig evaluation_config(int step = 8) {
  EvaluationConfig e;
  e.ray_step_px = step;
  e.decision_distance_m = kTau;
  e.radius_m = kRadius;
  return e;
}

PairEvaluation evaluate(const Scene& s, const cv::Mat& truth, const EvaluationConfig& e = evaluation_config()) {
  return depthavoid::evaluate_corridors(s.g, depthavoid::AvoiderConfig{}, s.frame(), truth, e);
}

Eigen::Vector3d direction(const StereoGeometry& g, double x, double y) {
  return Eigen::Vector3d(x - g.cx_px, y - g.cy_px, g.focal_px).normalized();
}

// Where the z_near cross-section of a ray surely lies inside the image, surely leaves it, or
// either. The plane z = Z cuts the cylinder in an ellipse with semi-axes r and r/u_z, f/Z px per m
// in the image: it reaches between f·r/Z and f·r/(Z·u_z) px from the ray pixel in every direction.
enum class Fit { kInside, kLeaves, kEither };
Fit fit_of(const StereoGeometry& g, int x, int y) {
  const double uz = direction(g, x, y).z();
  const double lo = g.focal_px * kRadius / kNear, hi = lo / uz;
  const double border =
      std::min({static_cast<double>(x), static_cast<double>(y), g.width - 1.0 - x, g.height - 1.0 - y});
  if (border > hi + 1.0) return Fit::kInside;
  if (border < lo - 1.0) return Fit::kLeaves;
  return Fit::kEither;
}

size_t ray_index(const PairEvaluation& e, int x, int y) {
  for (size_t i = 0; i < e.rays.size(); ++i) {
    if (e.rays[i].x_px == x && e.rays[i].y_px == y) return i;
  }
  ADD_FAILURE() << "no ray at (" << x << ", " << y << ")";
  return 0;
}

// ---- 1. synthetic scenes -----------------------------------------------------------------------

TEST(EvaluationScenes, AWallNearerThanTauBlocksEveryRay) {
  Scene s;
  const std::int16_t wall = depthavoid::test::code_of_depth(s.g, 8.0);
  s.codes.setTo(wall);
  const PairEvaluation e = evaluate(s, s.truth());
  ASSERT_EQ(e.rays.size(), 20u * 15u);  // x = 4, 12, ..., 156; y = 4, ..., 116
  for (const auto& ray : e.rays) {
    EXPECT_TRUE(ray.truth.blocked) << ray.x_px << "," << ray.y_px;
    EXPECT_NEAR(ray.truth.obstacle_distance_m, s.depth_of(wall), 1e-9);
  }
  ASSERT_EQ(e.models.size(), 2u);
  for (const auto& m : e.models) {
    EXPECT_EQ(m.counts.truth_blocked, 300) << to_string(m.model);
    EXPECT_EQ(m.counts.count(RayOutcome::kBlocked), 300) << to_string(m.model);
    EXPECT_EQ(m.counts.library_free(), 0) << to_string(m.model);
    EXPECT_EQ(m.counts.truth_free_observable, 0);
    EXPECT_TRUE(std::isnan(m.counts.recall()));
  }
}

TEST(EvaluationScenes, AWallBeyondTauIsFreeAndObservableWhereTheCorridorFits) {
  Scene s;
  s.codes.setTo(depthavoid::test::code_of_depth(s.g, 20.0));
  const PairEvaluation e = evaluate(s, s.truth());
  int inside = 0, leaves = 0;
  for (size_t i = 0; i < e.rays.size(); ++i) {
    const auto& ray = e.rays[i];
    EXPECT_FALSE(ray.truth.blocked);
    const Fit fit = fit_of(s.g, ray.x_px, ray.y_px);
    if (fit == Fit::kInside) {
      ++inside;
      EXPECT_TRUE(ray.truth.observable) << ray.x_px << "," << ray.y_px;
      EXPECT_EQ(ray.truth.measured_fraction, 1.0);
      // Perfect depth: the safe model finds it free too.
      EXPECT_EQ(e.models[0].rays[i].outcome, RayOutcome::kFree) << ray.x_px << "," << ray.y_px;
    } else if (fit == Fit::kLeaves) {
      ++leaves;
      EXPECT_TRUE(ray.truth.leaves_image) << ray.x_px << "," << ray.y_px;
      EXPECT_FALSE(ray.truth.observable);
    }
  }
  EXPECT_GT(inside, 20);
  EXPECT_GT(leaves, 100);
  const CorridorCounts& safe = e.models[0].counts;
  const CorridorCounts& paper = e.models[1].counts;
  EXPECT_EQ(safe.false_free(), 0);
  EXPECT_EQ(safe.count(RayOutcome::kFreeUnjudged), 0);  // the safe model is free only where observed
  EXPECT_GE(safe.recall(), static_cast<double>(inside) / safe.truth_free_observable);
  // The paper model: every ray is free (valid ray pixel, nothing within τ).
  EXPECT_EQ(paper.library_free(), static_cast<int>(e.rays.size()));
  EXPECT_EQ(paper.recall(), 1.0);
}

TEST(EvaluationScenes, AThinPoleBlocksExactlyTheRaysWhoseCylinderItEnters) {
  Scene s;
  s.codes.setTo(depthavoid::test::code_of_depth(s.g, 30.0));
  const std::int16_t pole = depthavoid::test::code_of_depth(s.g, 8.0);
  const int columns[] = {101, 102};
  for (int x : columns) s.codes.col(x).setTo(pole);
  const PairEvaluation e = evaluate(s, s.truth(), evaluation_config(4));
  // The pole is a set of vertical lines X = X0, Z = Z0. The distance of a vertical line from the
  // ray's line t·u is that between two lines, |(X0, 0, Z0)·(u × e_y)| / |u × e_y| =
  // |Z0·u_x − X0·u_z| / √(u_x² + u_z²), reached at Y = u_y·(u·p0)/(1 − u_y²) on the pole. The
  // pole's pixels are Z0/f apart along it: the nearest is at most half that farther.
  const double z0 = s.depth_of(pole), spacing = z0 / s.g.focal_px;
  const double y_top = z0 * (0 - s.g.cy_px) / s.g.focal_px, y_bottom = z0 * (s.g.height - 1 - s.g.cy_px) / s.g.focal_px;
  int blocked = 0, free = 0, skipped = 0;
  for (size_t i = 0; i < e.rays.size(); ++i) {
    const auto& ray = e.rays[i];
    const Eigen::Vector3d u = direction(s.g, ray.x_px, ray.y_px);
    double nearest = std::numeric_limits<double>::infinity();
    bool on_pole = true;
    for (int x : columns) {
      const double x0 = z0 * (x - s.g.cx_px) / s.g.focal_px;
      const double d = std::abs(z0 * u.x() - x0 * u.z()) / std::hypot(u.x(), u.z());
      const double y_closest = u.y() * (u.x() * x0 + u.z() * z0) / (1.0 - u.y() * u.y());
      if (d < nearest) nearest = d, on_pole = y_closest > y_top + spacing && y_closest < y_bottom - spacing;
    }
    if (!on_pole) {
      ++skipped;
      continue;
    }
    const bool expect_blocked = std::hypot(nearest, spacing / 2) < kRadius - 1e-9;
    const bool expect_free = nearest > kRadius + 1e-9;
    if (!expect_blocked && !expect_free) {
      ++skipped;
      continue;
    }
    EXPECT_EQ(ray.truth.blocked, expect_blocked) << ray.x_px << "," << ray.y_px << ": " << nearest << " m";
    if (expect_blocked) {
      ++blocked;
      EXPECT_NEAR(ray.truth.obstacle_distance_m, z0, 1e-9);
      EXPECT_TRUE(ray.truth.obstacle_x_px == 101 || ray.truth.obstacle_x_px == 102);
      EXPECT_FALSE(e.models[0].rays[i].free) << "safe " << ray.x_px << "," << ray.y_px;
      // Eq. 10's ellipse holds every point whose offset from the ray's point at its depth is at
      // most r; a point at distance ρ from the ray's line is offset by at most ρ/u_z.
      if (std::hypot(nearest, spacing / 2) < kRadius * u.z()) {
        EXPECT_FALSE(e.models[1].rays[i].free) << "paper " << ray.x_px << "," << ray.y_px;
      }
    } else {
      ++free;
    }
  }
  EXPECT_GT(blocked, 50);
  EXPECT_GT(free, 500);
  EXPECT_LT(skipped, static_cast<int>(e.rays.size()) / 4);
  // The safe model on exact depth: never free where the ground truth is blocked.
  EXPECT_EQ(e.models[0].counts.false_free(), 0);
}

TEST(EvaluationScenes, SparseGroundTruthIsNotObservable) {
  Scene s;
  s.codes.setTo(depthavoid::test::code_of_depth(s.g, 20.0));
  // A quarter of the columns measured (LiDAR-like): not observable, though free; the library (whose
  // depth is dense) finds free corridors that the ground truth cannot judge.
  cv::Mat sparse = s.truth();
  for (int x = 0; x < sparse.cols; ++x) {
    if (x % 4 != 0) sparse.col(x).setTo(std::numeric_limits<float>::infinity());
  }
  const PairEvaluation e = evaluate(s, sparse);
  for (const auto& ray : e.rays) {
    EXPECT_FALSE(ray.truth.blocked);
    EXPECT_FALSE(ray.truth.observable);
    if (fit_of(s.g, ray.x_px, ray.y_px) == Fit::kInside) {
      EXPECT_NEAR(ray.truth.measured_fraction, 0.25, 0.05);
    }
  }
  EXPECT_EQ(e.models[0].counts.truth_free_observable, 0);
  EXPECT_GT(e.models[0].counts.count(RayOutcome::kFreeUnjudged), 20);
  EXPECT_EQ(e.models[0].counts.count(RayOutcome::kFree), 0);
  EXPECT_TRUE(std::isnan(e.models[0].counts.recall()));

  // One column in twenty missing: 95 % measured, observable as the dense one.
  cv::Mat dense = s.truth();
  for (int x = 0; x < dense.cols; x += 20) dense.col(x).setTo(0.0f);  // 0: no ground truth either
  const PairEvaluation d = evaluate(s, dense);
  for (const auto& ray : d.rays) {
    if (fit_of(s.g, ray.x_px, ray.y_px) == Fit::kInside) {
      EXPECT_TRUE(ray.truth.observable) << ray.x_px << "," << ray.y_px;
      EXPECT_NEAR(ray.truth.measured_fraction, 0.95, 0.04);
    }
  }

  // A sparse wall nearer than τ still blocks every ray: the brute force finds its points.
  s.codes.setTo(depthavoid::test::code_of_depth(s.g, 8.0));
  cv::Mat near = s.truth();
  for (int x = 0; x < near.cols; ++x) {
    if (x % 4 != 0) near.col(x).setTo(-1.0f);
  }
  for (const auto& ray : evaluate(s, near).rays) EXPECT_TRUE(ray.truth.blocked) << ray.x_px << "," << ray.y_px;
}

// ---- 2. the cross-sections against every pixel position ---------------------------------------

TEST(EvaluationReference, MeasuredSharesEqualACountOverEveryPosition) {
  auto rng = depthavoid::test::rng(2301);
  const StereoGeometry g = rig();
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < depthavoid::test::case_count(12); ++trial) {
    // Random ground truth with holes, random ray, radius and slices.
    cv::Mat truth(g.height, g.width, CV_32FC1);
    const double hole = 0.3 * unit(rng);
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) {
        truth.at<float>(y, x) =
            unit(rng) < hole ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(1.0 + 20.0 * unit(rng));
      }
    }
    const GroundTruthCorridors reference(truth, g);
    const int xp = static_cast<int>(20 + unit(rng) * 120), yp = static_cast<int>(15 + unit(rng) * 90);
    const double r = 0.2 + 0.8 * unit(rng), near = 3.0 + 3.0 * unit(rng), tau = near * (1.5 + 3.0 * unit(rng));
    const CorridorSlices slices(near, tau);
    const GroundTruthCorridor t = reference.test(xp, yp, r, slices, 0.0);
    // Every position of a box around the ray pixel, the cylinder test |P × u| ≤ r written out.
    const Eigen::Vector3d u = direction(g, xp, yp);
    double share = 1.0;
    bool leaves = false;
    for (int k = 0; k < slices.count && !leaves; ++k) {
      const double z = slices.depths[static_cast<size_t>(k)];
      const int reach = static_cast<int>(g.focal_px * r / (z * u.z())) + 3;
      long positions = 0, measured = 0;
      for (int y = yp - reach; y <= yp + reach; ++y) {
        for (int x = xp - reach; x <= xp + reach; ++x) {
          const Eigen::Vector3d p = g.point_from_pixel(x, y, z);
          if (p.cross(u).norm() > r) continue;
          ++positions;
          if (x < 0 || y < 0 || x >= g.width || y >= g.height) {
            leaves = true;
          } else if (std::isfinite(truth.at<float>(y, x))) {
            ++measured;
          }
        }
      }
      share = leaves ? 0.0 : std::min(share, static_cast<double>(measured) / static_cast<double>(positions));
    }
    EXPECT_EQ(t.leaves_image, leaves) << "trial " << trial;
    EXPECT_NEAR(t.measured_fraction, share, 1e-12) << "trial " << trial;
  }
}

// ---- 3. counting and causes ------------------------------------------------------------------

TEST(EvaluationCounts, OutcomesRecallAndFalseFreeOfAHandmadeCase) {
  auto truth = [](bool blocked, bool observable) {
    GroundTruthCorridor t;
    t.blocked = blocked;
    t.observable = observable;
    return t;
  };
  auto library = [](bool free) {
    LibraryCorridor l;
    l.free = free;
    return l;
  };
  // (blocked, observable, library free): 3 free-observable rays of which 2 found, 2 blocked rays of
  // which 1 falsely free, 2 unjudged rays of which 1 free; a blocked, observable ray is blocked.
  const std::array<std::array<bool, 3>, 8> rays = {{{false, true, true},
                                                    {false, true, true},
                                                    {false, true, false},
                                                    {true, true, true},
                                                    {true, false, false},
                                                    {true, true, false},
                                                    {false, false, true},
                                                    {false, false, false}}};
  CorridorCounts c;
  for (const auto& r : rays) c.add(truth(r[0], r[1]), library(r[2]));
  EXPECT_EQ(c.rays, 8);
  EXPECT_EQ(c.truth_blocked, 3);
  EXPECT_EQ(c.truth_free_observable, 3);
  EXPECT_EQ(c.count(RayOutcome::kFree), 2);
  EXPECT_EQ(c.count(RayOutcome::kMissed), 1);
  EXPECT_EQ(c.false_free(), 1);
  EXPECT_EQ(c.count(RayOutcome::kBlocked), 2);
  EXPECT_EQ(c.count(RayOutcome::kFreeUnjudged), 1);
  EXPECT_EQ(c.count(RayOutcome::kNotFreeUnjudged), 1);
  EXPECT_EQ(c.library_free(), 4);
  EXPECT_DOUBLE_EQ(c.recall(), 2.0 / 3.0);
  CorridorCounts twice = c;
  twice += c;
  EXPECT_EQ(twice.rays, 16);
  EXPECT_EQ(twice.false_free(), 2);
  EXPECT_DOUBLE_EQ(twice.recall(), 2.0 / 3.0);
  EXPECT_EQ(depthavoid::classify(truth(true, true), true), RayOutcome::kFalseFree);
  EXPECT_EQ(depthavoid::classify(truth(false, true), false), RayOutcome::kMissed);
}

TEST(EvaluationCounts, MissCausesNameTheUnseenPixels) {
  Scene s;
  const std::int16_t wall = depthavoid::test::code_of_depth(s.g, 20.0);
  s.codes.setTo(wall);
  const cv::Mat truth = s.truth();  // dense and free: every ray that fits is free and observable
  // The library's depth: a blind band of 24 columns, an unmatched block around (84, 60) and a
  // block of isolated disparities (all removed by speck removal) around (124, 60), at 2 m or nearer
  // (1.6 cm per pixel: below SpeckFilterConfig::min_obstacle_size_m).
  const std::int16_t near = depthavoid::test::code_of_depth(s.g, 2.0);
  s.codes.colRange(0, 24).setTo(DepthImage::kInvalid);
  s.codes(cv::Rect(69, 45, 30, 30)).setTo(DepthImage::kInvalid);
  for (int y = 45; y < 75; ++y) {
    for (int x = 109; x < 139; ++x) {
      s.codes.at<std::int16_t>(y, x) = static_cast<std::int16_t>(near + 48 * ((x % 3) + 3 * (y % 3)));
    }
  }
  const PairEvaluation e = evaluate(s, truth);
  EXPECT_EQ(e.blind_left_columns, 24);
  EXPECT_EQ(e.blind_right_columns, 0);
  const struct {
    int x, y;
    RayCause cause;
  } expected[] = {{36, 60, RayCause::kBlindColumns}, {84, 60, RayCause::kInvalid}, {124, 60, RayCause::kSpecks}};
  for (const auto& x : expected) {
    const size_t i = ray_index(e, x.x, x.y);
    ASSERT_TRUE(e.rays[i].truth.free_observable()) << x.x;
    const LibraryCorridor& safe = e.models[0].rays[i];
    EXPECT_EQ(safe.outcome, RayOutcome::kMissed) << x.x;
    EXPECT_EQ(safe.cause, x.cause) << x.x << ": " << to_string(safe.cause);
    EXPECT_EQ(safe.unseen_slice, 0) << x.x;
  }
  const CorridorCounts& c = e.models[0].counts;
  EXPECT_EQ(c.false_free(), 0);
  EXPECT_GT(c.missed(RayCause::kBlindColumns), 0);
  EXPECT_GT(c.missed(RayCause::kInvalid), 0);
  EXPECT_GT(c.missed(RayCause::kSpecks), 0);
  EXPECT_GE(c.missed_unseen_near, 3);
  EXPECT_LE(c.missed_unseen_near, c.count(RayOutcome::kMissed));
  // The paper model sees the invalid pixels as free space: its misses are its evidence rule.
  for (const auto& l : e.models[1].rays) {
    if (l.outcome == RayOutcome::kMissed) {
      EXPECT_EQ(l.cause, RayCause::kNoEvidence);
    }
  }
}

// ---- 4. the picture and bad input ---------------------------------------------------------------

// The depth figures of a handmade case: 6 ground-truth pixels, of which the depth gets 2 right
// (within 1 px), 1 wrong, 1 invalid and 2 set to sky by the sky rule (one of them where the ground
// truth is 0.5 px: not false sky); one more sky pixel without ground truth; a 0 already in the
// frame's depth is no sky.
TEST(EvaluationDepth, DensityBadPixelsAndFalseSkyOfAHandmadeCase) {
  DepthImage raw(4, 2, DepthImage::kInvalid);
  cv::Mat truth(2, 4, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  DepthImage cleaned = raw.clone();
  auto set = [&](int x, int y, double gt, std::int16_t r, std::int16_t c) {
    truth.at<float>(y, x) = static_cast<float>(gt);
    raw.at(x, y) = r;
    cleaned.at(x, y) = c;
  };
  set(0, 0, 10.0, 160, 160);                                    // right
  set(1, 0, 10.0, 170, 170);                                    // 0.625 px off: right
  set(2, 0, 10.0, 200, 200);                                    // 2.5 px off: bad
  set(3, 0, 10.0, DepthImage::kInvalid, DepthImage::kInvalid);  // invalid
  set(0, 1, 5.0, DepthImage::kInvalid, DepthImage::kInfinity);  // false sky
  set(1, 1, 0.5, DepthImage::kInvalid, DepthImage::kInfinity);  // sky where the GT is far: not false
  cleaned.at(2, 1) = DepthImage::kInfinity;                     // sky without ground truth
  raw.at(3, 1) = DepthImage::kInfinity;                         // a 0 of the frame itself
  cleaned.at(3, 1) = DepthImage::kInfinity;
  const DepthQuality q = depth_quality(raw, cleaned, truth);
  EXPECT_EQ(q.ground_truth, 6);
  EXPECT_EQ(q.valid, 3);
  EXPECT_EQ(q.bad, 1);
  EXPECT_DOUBLE_EQ(q.density(), 0.5);
  EXPECT_DOUBLE_EQ(q.bad_rate(), 1.0 / 6.0);
  EXPECT_EQ(q.sky, 3);
  EXPECT_EQ(q.sky_on_ground_truth, 2);
  EXPECT_EQ(q.false_sky, 1);
  // The raw image against itself: no sky.
  const DepthQuality r = depth_quality(raw, raw, truth);
  EXPECT_EQ(r.sky, 0);
  EXPECT_EQ(r.valid, 3);
  // Mismatched sizes are refused.
  depthavoid::test::expect_error([&] { depth_quality(raw, DepthImage(3, 2), truth); }, {"depth_quality", "one size"});
  // No ground truth: NaN rates.
  const DepthQuality none = depth_quality(raw, cleaned, cv::Mat(2, 4, CV_32FC1, cv::Scalar(0)));
  EXPECT_TRUE(std::isnan(none.density()));
  EXPECT_TRUE(std::isnan(none.bad_rate()));
}

TEST(EvaluationView, DrawsTheRaysWithALegendBelow) {
  Scene s;
  s.codes.setTo(depthavoid::test::code_of_depth(s.g, 20.0));
  const PairEvaluation e = evaluate(s, s.truth());
  const cv::Mat left = s.frame().left;
  for (size_t m = 0; m < e.models.size(); ++m) {
    const cv::Mat picture = depthavoid::render_evaluation(left, e, m);
    EXPECT_EQ(picture.type(), CV_8UC3);
    EXPECT_EQ(picture.cols, s.g.width);
    EXPECT_GT(picture.rows, s.g.height);
    // A free ray is drawn green.
    const cv::Vec3b centre = picture.at<cv::Vec3b>(60, 84);
    EXPECT_GT(centre[1], 150);
    EXPECT_LT(centre[2], 120);
  }
  depthavoid::test::expect_error([&] { depthavoid::render_evaluation(left, e, 2); }, {"model 2"});
  depthavoid::test::expect_error([&] { depthavoid::render_evaluation(left(cv::Rect(0, 0, 80, 60)), e, 0); },
                                 {"80x60", "160x120"});
}

TEST(EvaluationErrors, BadInputThrowsErrorNamingIt) {
  Scene s;
  s.codes.setTo(depthavoid::test::code_of_depth(s.g, 20.0));
  const cv::Mat truth = s.truth();
  using depthavoid::test::expect_error;
  expect_error([&] { GroundTruthCorridors(truth(cv::Rect(0, 0, 100, 80)).clone(), s.g); }, {"100x80", "160x120"});
  expect_error([&] { GroundTruthCorridors(cv::Mat(s.g.height, s.g.width, CV_16UC1, cv::Scalar(0)), s.g); },
               {"CV_32FC1"});
  expect_error([&] { evaluate(s, truth(cv::Rect(0, 0, 100, 80)).clone()); }, {"ground truth", "100x80"});
  auto with = [](auto change) {
    EvaluationConfig e = evaluation_config();
    change(e);
    return e;
  };
  expect_error([&] { evaluate(s, truth, with([](EvaluationConfig& e) { e.ray_step_px = 0; })); }, {"ray_step_px"});
  expect_error([&] { evaluate(s, truth, with([](EvaluationConfig& e) { e.min_measured_fraction = 1.5; })); },
               {"min_measured_fraction"});
  expect_error([&] { evaluate(s, truth, with([](EvaluationConfig& e) { e.decision_distance_m = -1.0; })); },
               {"decision_distance_m", "-1"});
  expect_error([&] { evaluate(s, truth, with([](EvaluationConfig& e) { e.radius_m = 0.0; })); }, {"radius_m"});
  expect_error([&] { evaluate(s, truth, with([](EvaluationConfig& e) { e.models.clear(); })); }, {"models"});
  expect_error(
      [&] {
        evaluate(s, truth, with([](EvaluationConfig& e) { e.models = {CorridorModel::kSafe, CorridorModel::kSafe}; }));
      },
      {"twice"});
  depthavoid::Frame small = s.frame();
  small.depth = DepthImage(80, 60);
  expect_error([&] { depthavoid::evaluate_corridors(s.g, {}, small, truth, evaluation_config()); }, {"80x60"});
}

// ---- 5. the command -----------------------------------------------------------------------------

#ifdef DEPTHAVOID_CLI_PATH

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct CliRun {
  int code = -1;
  std::string out, err, command;
};

CliRun run_cli(const depthavoid::test::TempDir& dir, const std::vector<std::string>& args) {
  static int counter = 0;
  const std::string out = dir.file("stdout_" + std::to_string(counter)),
                    err = dir.file("stderr_" + std::to_string(counter));
  ++counter;
  CliRun r;
  r.command = shell_quote(DEPTHAVOID_CLI_PATH);
  for (const std::string& a : args) r.command += " " + shell_quote(a);
  const int status =
      std::system((r.command + " > " + shell_quote(out) + " 2> " + shell_quote(err) + " < /dev/null").c_str());
  r.code = status == -1 ? -1 : WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

std::string describe(const CliRun& r) {
  return r.command + "\nexit " + std::to_string(r.code) + "\nstdout: " + r.out + "\nstderr: " + r.err;
}

std::vector<std::string> motorcycle_args(const std::string& out) {
  const std::string d = depthavoid::test::data_path("middlebury2014-motorcycle/");
  return {"evaluate",
          "--left",
          d + "left.png",
          "--right",
          d + "right.png",
          "--gt",
          d + "gt_disp.pfm",
          "--calib",
          d + "calib.txt",
          "--tau",
          "2.3",
          "--radius",
          "0.12",
          "--step",
          "32",
          "--out",
          out};
}

TEST(EvaluateCommand, RunsOnTheBundledMiddleburyPairAndWritesItsFiles) {
  depthavoid::test::TempDir dir;
  const fs::path out = dir.path() / "out";
  const CliRun r = run_cli(dir, motorcycle_args(out.string()));
  ASSERT_EQ(r.code, 0) << describe(r);
  EXPECT_NE(r.out.find("safe"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("paper"), std::string::npos) << r.out;
  for (const char* name : {"evaluation.json", "rays.csv", "evaluation_safe.png", "evaluation_paper.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out / name)) << name;
  }
  for (const auto& entry : fs::directory_iterator(out)) {
    EXPECT_EQ(entry.path().string().find(".partial"), std::string::npos) << entry.path();
  }
  const nlohmann::json j = nlohmann::json::parse(read_text(out / "evaluation.json"));
  EXPECT_EQ(j["image"]["width"], 741);
  EXPECT_EQ(j["corridor"]["decision_distance_m"], 2.3);
  EXPECT_EQ(j["corridor"]["radius_m"], 0.12);
  ASSERT_EQ(j["models"].size(), 2u);
  const int rays = ((741 - 16 + 31) / 32) * ((497 - 16 + 31) / 32);
  ASSERT_TRUE(j.contains("raw_depth"));
  EXPECT_GT(j["raw_depth"]["ground_truth_pixels"].get<long>(), 0);
  for (const auto& m : j["models"]) {
    ASSERT_TRUE(m.contains("cleaned_depth")) << m;
    const auto& q = m["cleaned_depth"];
    EXPECT_EQ(q["ground_truth_pixels"], j["raw_depth"]["ground_truth_pixels"]);
    EXPECT_LE(q["bad"].get<long>(), q["valid"].get<long>());
    EXPECT_LE(q["false_sky"].get<long>(), q["sky_on_ground_truth"].get<long>());
    EXPECT_NEAR(q["density"].get<double>(), q["valid"].get<double>() / q["ground_truth_pixels"].get<double>(), 1e-12);
    EXPECT_EQ(q["bad_disparity_px"], 1.0);
    EXPECT_EQ(q["false_sky_disparity_px"], 1.0);
    EXPECT_EQ(m["rays"], rays) << m;
    EXPECT_EQ(m["library_free"].get<int>(),
              m["free"].get<int>() + m["false_free"].get<int>() + m["free_unjudged"].get<int>());
  }
  // One header line and one line per ray.
  const std::string csv = read_text(out / "rays.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), rays + 1);

  // The safe model alone.
  std::vector<std::string> args = motorcycle_args((dir.path() / "safe").string());
  args.insert(args.end(), {"--model", "safe"});
  const CliRun safe = run_cli(dir, args);
  ASSERT_EQ(safe.code, 0) << describe(safe);
  EXPECT_TRUE(fs::is_regular_file(dir.path() / "safe" / "evaluation_safe.png"));
  EXPECT_FALSE(fs::exists(dir.path() / "safe" / "evaluation_paper.png"));
}

TEST(EvaluateCommand, ReadsADepthImageInsteadOfAPair) {
  // The ground truth as the depth image: the library gets perfect depth.
  depthavoid::test::TempDir dir;
  const std::string d = depthavoid::test::data_path("middlebury2014-motorcycle/");
  const CliRun r = run_cli(
      dir, {"evaluate", "--depth", d + "gt_disp.pfm", "--left", d + "left.png", "--gt", d + "gt_disp.pfm", "--calib",
            d + "calib.txt", "--tau", "2.3", "--radius", "0.12", "--step", "32", "--out", dir.file("out")});
  ASSERT_EQ(r.code, 0) << describe(r);
  const nlohmann::json j = nlohmann::json::parse(read_text(dir.path() / "out" / "evaluation.json"));
  EXPECT_GT(j["models"][0]["free"].get<int>(), 0) << j;
}

// A bad input ends with exit 2 and one "depthavoid: error:" line naming the problem, no output.
void expect_refused(const depthavoid::test::TempDir& dir, const std::vector<std::string>& args,
                    std::initializer_list<std::string> fragments) {
  const CliRun r = run_cli(dir, args);
  EXPECT_EQ(r.code, 2) << describe(r);
  EXPECT_EQ(r.err.rfind("depthavoid: error: ", 0), 0u) << describe(r);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << describe(r);
  for (const std::string& f : fragments) EXPECT_NE(r.err.find(f), std::string::npos) << f << "\n" << describe(r);
  EXPECT_FALSE(fs::exists(dir.path() / "out" / "evaluation.json")) << describe(r);
}

TEST(EvaluateCommand, BadInputsExitTwoWithAMessage) {
  depthavoid::test::TempDir dir;
  const std::string out = dir.file("out");
  auto replaced = [&](const std::string& option, const std::string& value) {
    std::vector<std::string> args = motorcycle_args(out);
    for (size_t i = 0; i + 1 < args.size(); ++i) {
      if (args[i] == option) args[i + 1] = value;
    }
    return args;
  };
  // Ground truth of another size.
  const std::string small = dir.file("small.pfm");
  depthavoid::write_pfm(small, cv::Mat(80, 100, CV_32FC1, cv::Scalar(10.0f)));
  expect_refused(dir, replaced("--gt", small), {"ground truth", "100x80", "741x497"});
  // Missing files.
  expect_refused(dir, replaced("--gt", dir.file("missing.pfm")), {"missing.pfm", "no such file"});
  expect_refused(dir, replaced("--left", dir.file("missing.png")), {"missing.png"});
  expect_refused(dir, replaced("--calib", dir.file("missing.txt")), {"missing.txt"});
  // Bad options.
  expect_refused(dir, replaced("--tau", "-3"), {"decision_distance_m", "-3"});
  expect_refused(dir, replaced("--radius", "0"), {"radius_m"});
  expect_refused(dir, replaced("--step", "0"), {"ray_step_px"});
  std::vector<std::string> model = motorcycle_args(out);
  model.insert(model.end(), {"--model", "fast"});
  expect_refused(dir, model, {"--model", "fast"});
  std::vector<std::string> both = motorcycle_args(out);
  both.insert(both.end(), {"--depth", depthavoid::test::data_path("middlebury2014-motorcycle/gt_disp.pfm")});
  expect_refused(dir, both, {"--depth"});
}

#endif  // DEPTHAVOID_CLI_PATH

}  // namespace
