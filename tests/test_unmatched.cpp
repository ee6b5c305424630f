// Why a pixel has no depth (explain_unmatched, stages.unmatched): occlusion shadows show the
// background, runs beyond the matcher's range are an obstacle at its nearest depth, the rest is
// unknown. Unit cases on single rows, then the avoider: an unmatched pillar nearer than z_near
// beside the velocity's ray (issue 23, case 5) and an occlusion shadow that hid a free corridor.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/core/unmatched.hpp"
#include "test_support.hpp"

namespace {

using namespace depthavoid;

constexpr std::int16_t kInv = DepthImage::kInvalid;

/// One row of raw codes as a 1-row depth image.
DepthImage row_image(const std::vector<std::int16_t>& codes) {
  DepthImage d(static_cast<int>(codes.size()), 1, kInv);
  for (size_t k = 0; k < codes.size(); ++k) d.at(static_cast<int>(k), 0) = codes[k];
  return d;
}

std::vector<std::int16_t> row_of(const DepthImage& d) {
  std::vector<std::int16_t> v;
  for (int x = 0; x < d.width(); ++x) v.push_back(d.at(x, 0));
  return v;
}

std::int16_t px(double disparity) { return static_cast<std::int16_t>(16.0 * disparity); }

// Background at 4 px, a near surface at 10 px, and between them a 6 px run: exactly the shadow
// of the step. Filled with the background.
TEST(Unmatched, AnOcclusionShadowLeftOfANearEdgeShowsTheBackground) {
  std::vector<std::int16_t> codes(20, px(4));
  for (int x = 12; x < 20; ++x) codes[static_cast<size_t>(x)] = px(10);
  for (int x = 6; x < 12; ++x) codes[static_cast<size_t>(x)] = kInv;
  DepthImage d = row_image(codes);
  const UnmatchedCounts c = explain_unmatched(d, cv::Mat(), UnmatchedConfig{});
  EXPECT_EQ(c.occlusion, 6);
  EXPECT_EQ(c.too_near, 0);
  EXPECT_EQ(c.unknown, 0);
  for (int x = 6; x < 12; ++x) EXPECT_EQ(d.at(x, 0), px(4)) << x;
}

// The mirror image (near on the left, far on the right) is no occlusion shadow of the left image;
// a run wider than the step plus the slack is none either. Both stay unknown without the range.
TEST(Unmatched, NoShadowRightOfANearEdgeOrWiderThanTheStep) {
  std::vector<std::int16_t> mirrored(20, px(10));
  for (int x = 12; x < 20; ++x) mirrored[static_cast<size_t>(x)] = px(4);
  for (int x = 6; x < 12; ++x) mirrored[static_cast<size_t>(x)] = kInv;
  DepthImage a = row_image(mirrored);
  UnmatchedCounts c = explain_unmatched(a, cv::Mat(), UnmatchedConfig{});
  EXPECT_EQ(c.occlusion, 0);
  EXPECT_EQ(c.unknown, 6);
  EXPECT_EQ(row_of(a), mirrored);

  std::vector<std::int16_t> wide(30, px(4));
  for (int x = 20; x < 30; ++x) wide[static_cast<size_t>(x)] = px(10);
  for (int x = 11; x < 20; ++x) wide[static_cast<size_t>(x)] = kInv;  // 9 px > 6 + 2
  DepthImage b = row_image(wide);
  c = explain_unmatched(b, cv::Mat(), UnmatchedConfig{});
  EXPECT_EQ(c.occlusion, 0);
  EXPECT_EQ(c.unknown, 9);
  UnmatchedConfig slack;
  slack.occlusion_slack_px = 3.0;  // 9 <= 6 + 3
  c = explain_unmatched(b, cv::Mat(), slack);
  EXPECT_EQ(c.occlusion, 9);
}

// The matcher measures up to 20 px. A textured run beside a background at 4 px that is at least
// as wide as a too-near object's own shadow (20 − 4 − 2 = 14 px) is an obstacle at 20 px; a
// narrower one, a textureless one, one between sky and sky, and any run while the range is
// unknown stay unknown.
TEST(Unmatched, ARunBeyondTheMatchersRangeIsAnObstacleAtItsNearestDepth) {
  const int w = 60;
  cv::Mat textured(1, w, CV_8UC1), flat(1, w, CV_8UC1, cv::Scalar(120));
  for (int x = 0; x < w; ++x) textured.at<std::uint8_t>(0, x) = static_cast<std::uint8_t>((x * 37) % 256);
  auto scene = [&](int run, std::int16_t left, std::int16_t right) {
    std::vector<std::int16_t> codes(static_cast<size_t>(w), left);
    for (int x = 10 + run; x < w; ++x) codes[static_cast<size_t>(x)] = right;
    for (int x = 10; x < 10 + run; ++x) codes[static_cast<size_t>(x)] = kInv;
    return row_image(codes);
  };
  UnmatchedConfig known;
  known.max_disparity_px = 20.0;
  DepthImage d = scene(14, px(4), px(4));
  UnmatchedCounts c = explain_unmatched(d, textured, known);
  EXPECT_EQ(c.too_near, 14);
  for (int x = 10; x < 24; ++x) EXPECT_EQ(d.at(x, 0), px(20)) << x;

  d = scene(13, px(4), px(4));
  EXPECT_EQ(explain_unmatched(d, textured, known).unknown, 13);
  d = scene(14, px(4), px(4));
  EXPECT_EQ(explain_unmatched(d, flat, known).unknown, 14);
  d = scene(30, 0, 0);  // sky on both sides (the far ground at the horizon looks like this)
  EXPECT_EQ(explain_unmatched(d, textured, known).unknown, 30);
  d = scene(30, 0, px(4));  // sky on the left, a surface on the right: the full shadow bound
  EXPECT_EQ(explain_unmatched(d, textured, known).too_near, 30);
  d = scene(17, 0, px(4));  // narrower than 20 − 0 − 2
  EXPECT_EQ(explain_unmatched(d, textured, known).unknown, 17);
  d = scene(14, px(4), px(4));
  EXPECT_EQ(explain_unmatched(d, textured, UnmatchedConfig{}).unknown, 14);  // range unknown
  d = scene(14, px(4), px(4));
  EXPECT_EQ(explain_unmatched(d, cv::Mat(), known).too_near, 14);  // no image: counted as textured
}

// Columns outside [first, last] (the matcher's blind band) are left alone and bound the runs as
// the image border does.
TEST(Unmatched, TheBlindColumnsAreLeftAlone) {
  std::vector<std::int16_t> codes(20, kInv);
  for (int x = 8; x < 20; ++x) codes[static_cast<size_t>(x)] = px(4);
  DepthImage d = row_image(codes);
  UnmatchedConfig known;
  known.max_disparity_px = 5.0;
  // Columns 4..7 start at the band: their left neighbour is unknown, so they are not too near
  // although 4 px >= 5 − 0 − 2 (the blind band of a depth file without configured blind columns
  // looks exactly like this run).
  UnmatchedCounts c = explain_unmatched(d, cv::Mat(), known, 4, 19);
  EXPECT_EQ(c.too_near, 0);
  EXPECT_EQ(c.unknown, 4);
  for (int x = 0; x < 8; ++x) EXPECT_EQ(d.at(x, 0), kInv) << x;
  // The band's columns are not counted; a run that starts one column right of the band's edge,
  // beside a measured pixel, is.
  d.at(4, 0) = px(4);
  c = explain_unmatched(d, cv::Mat(), known, 4, 19);
  EXPECT_EQ(c.too_near, 3);  // 3 px >= 5 − 4 − 2
  EXPECT_EQ(c.unknown, 0);
  for (int x = 0; x < 4; ++x) EXPECT_EQ(d.at(x, 0), kInv) << x;
  for (int x = 5; x < 8; ++x) EXPECT_EQ(d.at(x, 0), px(5)) << x;
}

TEST(Unmatched, BadInputIsRefused) {
  DepthImage d(8, 4, kInv);
  test::expect_error([&] { explain_unmatched(d, cv::Mat(3, 8, CV_8UC1), UnmatchedConfig{}); }, {"8x4"});
  test::expect_error([&] { explain_unmatched(d, cv::Mat(4, 8, CV_16SC1), UnmatchedConfig{}); }, {"8-bit"});
  UnmatchedConfig bad;
  bad.max_disparity_px = -1.0;
  test::expect_error([&] { explain_unmatched(d, cv::Mat(), bad); }, {"max_disparity_px", "-1"});
  bad = UnmatchedConfig{};
  bad.occlusion_slack_px = 2000.0;
  test::expect_error([&] { bad.validate(); }, {"occlusion_slack_px", "2000"});
  bad = UnmatchedConfig{};
  bad.min_texture = 300.0;
  test::expect_error([&] { bad.validate(); }, {"min_texture", "300"});
  AvoiderConfig config;
  config.stages.unmatched.max_disparity_px = 5000.0;
  test::expect_error([&] { config.validate(); }, {"stages.unmatched.max_disparity_px", "5000"});
}

// ---- the avoider ---------------------------------------------------------------------------------

// Issue 23, case 5: an unmatched pillar 2.5 m ahead, 1.1–1.4 m right of the axis, in front of a
// wall at 40 m. The matcher measures up to 51 px (nothing nearer than 3.01 m on the paper's rig at
// 640×480, b·f = 153.6 px·m), so the pillar (61 px) and its occlusion shadow (61 − 4 = 58 px left of
// it) are invalid. No depth slice of the velocity's corridor (z_near = 5 m, r = 1.5 m) reaches
// them: the rule of one frame's slices called it free. Explained as beyond the matcher's range
// they are an obstacle at 3.01 m, 1.32 m from the axis: blocked.
TEST(Unmatched, AnUnmatchedPillarNearerThanZNearBlocksTheVelocityCorridor) {
  const StereoGeometry g = test::paper_rig(640, 480);
  ASSERT_NEAR(g.bf(), 153.6, 0.2);
  const std::int16_t wall = test::code_of_depth(g, 40.0);
  const auto column = [&](double x_m, double z_m) { return g.cx_px + g.focal_px * x_m / z_m; };
  const int pillar0 = static_cast<int>(column(1.1, 2.5)), pillar1 = static_cast<int>(column(1.4, 2.5));
  const double pillar_px = g.disparity_from_depth(2.5);
  const int shadow0 = pillar0 - static_cast<int>(pillar_px - DepthImage::disparity_px(wall));
  DepthImage depth(640, 480, wall);
  for (int y = 0; y < 480; ++y) {
    for (int x = shadow0; x <= pillar1; ++x) depth.at(x, y) = kInv;
  }
  Frame f;
  f.left = test::noise_image(640, 480, 3);
  f.depth = depth;
  f.v_cam = Eigen::Vector3d(0.0, 0.0, 2.0);
  AvoiderConfig config;
  config.stages.tracker.enabled = false;
  config.stages.sky.enabled = false;
  config.stages.unmatched.max_disparity_px = 51.0;
  const double z_min = g.depth_from_disparity(51.0);
  ASSERT_GT(z_min, 2.5);
  ASSERT_LT(z_min * (1.1 / 2.5), config.corridor.radius_m);  // the pillar's ray at z_min is inside

  // The premise, as the safe model decided before: without the causes the corridor is free and
  // no corridor was refused as unseen.
  AvoiderConfig before = config;
  before.stages.unmatched.enabled = false;
  ObstacleAvoider old(g, before);
  const Decision d_old = old.process(f);
  EXPECT_EQ(d_old.source, DecisionSource::kVelocity);
  EXPECT_EQ(d_old.counts.corridors_unseen, 0);

  ObstacleAvoider avoider(g, config);
  const Decision d = avoider.process(f);
  EXPECT_EQ(d.counts.too_near_pixels, 480 * (pillar1 - shadow0 + 1));
  ASSERT_FALSE(avoider.tested_corridors().empty());
  const TestedCorridor& velocity = avoider.tested_corridors().front();
  ASSERT_EQ(velocity.step, DecisionSource::kVelocity);
  EXPECT_FALSE(velocity.free);
  EXPECT_NE(d.source, DecisionSource::kVelocity);
  // The ray itself: blocked at the matcher's nearest depth.
  const CorridorResult res =
      test_corridor(avoider.pyramid(), g, avoider.config().corridor, avoider.query_for(g.cx_px, g.cy_px));
  EXPECT_FALSE(res.free);
  EXPECT_NEAR(res.obstacle_distance_m, z_min, 1e-6);
  // The paper model keeps the paper's rule.
  AvoiderConfig paper = config;
  paper.corridor.model = CorridorModel::kPaper;
  ObstacleAvoider p(g, paper);
  EXPECT_EQ(p.process(f).counts.too_near_pixels, 0);
}

// A box edge at 10 m right of the ray, a wall at 40 m: the box's occlusion shadow (15.4 − 3.8 =
// 11.6 px, 12 invalid columns) lies inside the corridor's z_near slice (6.5 % of it) while the box
// stays outside the cylinder. Unexplained, the shadow made the corridor unseen; as background it
// is seen and free.
TEST(Unmatched, AnOcclusionShadowNoLongerHidesAFreeCorridor) {
  const StereoGeometry g = test::paper_rig(640, 480);
  const std::int16_t wall = test::code_of_depth(g, 40.0), box = test::code_of_depth(g, 10.0);
  const int edge = static_cast<int>(g.cx_px + g.focal_px * 1.09 / 10.0) + 1;
  DepthImage depth(640, 480, wall);
  for (int y = 0; y < 480; ++y) {
    for (int x = edge; x < 640; ++x) depth.at(x, y) = box;
    for (int x = edge - 12; x < edge; ++x) depth.at(x, y) = kInv;
  }
  CorridorConfig rule;
  rule.radius_m = 1.0;
  const CorridorQuery q{g.cx_px, g.cy_px, rule.radius_m, rule.decision_distance_m};
  const CorridorResult raw = test_corridor_brute_force(depth, g, rule, q);
  ASSERT_FALSE(raw.seen);  // the premise
  // Nothing in the cylinder before the wall.
  ASSERT_GT(nearest_obstacle_in_cylinder_brute_force(depth, g, q.x_px, q.y_px, q.radius_m), 39.0);
  DepthImage explained = depth;
  const UnmatchedCounts c = explain_unmatched(explained, test::noise_image(640, 480, 4), UnmatchedConfig{});
  EXPECT_EQ(c.occlusion, 12 * 480);
  const CorridorResult brute = test_corridor_brute_force(explained, g, rule, q);
  EXPECT_TRUE(brute.seen);
  EXPECT_TRUE(brute.free);
  const DisparityPyramid pyramid(explained, 5);
  EXPECT_TRUE(test_corridor(pyramid, g, rule, q).free);
}

}  // namespace
