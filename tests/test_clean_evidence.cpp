// What the cleaning stage may take away (issue 23, cases 6 and 7): constructions in which an
// earlier default turned an obstacle into free space, each through ObstacleAvoider::process(),
// with the corridor through the obstacle asserted not free.
//   - sky only with positive evidence (SkyRule::kEvidence, not the default yet): a bright, textureless, unmatched
//     pole that touches the top row is not sky, with or without a horizon;
//   - speck removal keeps obstacles (SpeckRule::kObstacleSize, not the default yet): a segment of
//     at least min_obstacle_size_m at its depth is kept, and segments whose disparity alternates
//     from row to row are joined first;
// and the other side of both: isolated specks of wrong near disparity still go, real sky is
// still sky.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/config_io.hpp"
#include "test_support.hpp"

namespace {

using namespace depthavoid;

constexpr double kBackgroundM = 60.0;  // beyond the default τ (30 m): never an obstacle

struct Scene {
  StereoGeometry g;
  Frame frame;
  Scene(int w, int h) : g(test::paper_rig(w, h)) {
    frame.left = test::noise_image(w, h, 17);
    frame.depth = DepthImage(w, h, test::code_of_depth(g, kBackgroundM));
    frame.v_cam = Eigen::Vector3d(0.0, 0.0, 2.0);  // toward the image centre
  }
  int cx() const { return static_cast<int>(std::lround(g.cx_px)); }
  int cy() const { return static_cast<int>(std::lround(g.cy_px)); }
  /// Pixels [x0, x0 + w) × [y0, y0 + h) at depth z_m.
  void object(int x0, int y0, int w, int h, double z_m) {
    for (int y = y0; y < y0 + h; ++y) {
      for (int x = x0; x < x0 + w; ++x) frame.depth.at(x, y) = test::code_of_depth(g, z_m);
    }
  }
  /// A bright, flat, unmatched region: what the sky rule looks at.
  void bright_unmatched(int x0, int y0, int w, int h) {
    for (int y = y0; y < y0 + h; ++y) {
      for (int x = x0; x < x0 + w; ++x) {
        frame.depth.at(x, y) = DepthImage::kInvalid;
        frame.left.at<std::uint8_t>(y, x) = 230;
      }
    }
  }
};

AvoiderConfig base_config() {
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  return c;
}

/// Case 6 is fixed by SkyRule::kEvidence, which is not the default yet: in a forest the sky
/// between trunks is narrow and enclosed, and the simulator's SGBM flights hover with it.
AvoiderConfig evidence_sky_config() {
  AvoiderConfig c = base_config();
  c.stages.sky.rule = SkyRule::kEvidence;
  return c;
}

/// Case 7 is fixed by SpeckRule::kObstacleSize, which is not the default yet: it also keeps the
/// far specks of SGBM that make the simulator's SGBM flights hover (docs/tuning.md).
AvoiderConfig obstacle_size_config() {
  AvoiderConfig c = base_config();
  c.stages.speck.rule = SpeckRule::kObstacleSize;
  return c;
}

struct VelocityResult {
  bool tested = false;
  bool free = false;
  Decision decision;
};

/// The velocity step's corridor (the first tested) of one frame.
VelocityResult velocity_corridor(const StereoGeometry& g, const AvoiderConfig& config, const Frame& frame) {
  ObstacleAvoider avoider(g, config);
  VelocityResult r;
  r.decision = avoider.process(frame);
  const auto& tested = avoider.tested_corridors();
  r.tested = !tested.empty() && tested.front().step == DecisionSource::kVelocity;
  r.free = r.tested && tested.front().free;
  return r;
}

/// Expects the velocity corridor not free with the default config, and (the premise: the object
/// does block it) not free with the cleaning stage switched off.
void expect_blocked(const Scene& s, const AvoiderConfig& config = base_config()) {
  AvoiderConfig raw = config;
  raw.stages.speck.enabled = false;
  raw.stages.sky.enabled = false;
  const VelocityResult premise = velocity_corridor(s.g, raw, s.frame);
  ASSERT_TRUE(premise.tested);
  ASSERT_FALSE(premise.free) << "the construction does not block the corridor";
  const VelocityResult r = velocity_corridor(s.g, config, s.frame);
  ASSERT_TRUE(r.tested);
  EXPECT_FALSE(r.free) << "specks removed " << r.decision.counts.specks_removed << ", sky px "
                       << r.decision.counts.sky_pixels;
  EXPECT_NE(r.decision.source, DecisionSource::kVelocity);
}

// ---- case 6: sky that is sky ------------------------------------------------------------------

// A white pole w_m wide, 8 m ahead, from the top row to the bottom one: bright, flat, unmatched,
// the background measured at 60 m on both sides. The old default rule made all of it sky.
Scene white_pole(double w_m) {
  Scene s(640, 480);
  const int w = static_cast<int>(std::lround(w_m * s.g.focal_px / 8.0));
  s.bright_unmatched(s.cx() - w / 2, 0, w, 480);
  return s;
}

TEST(CleanEvidence, AWhitePole02mAt8mIsNotSky) { expect_blocked(white_pole(0.2), evidence_sky_config()); }

TEST(CleanEvidence, AWhitePole06mAt8mIsNotSky) { expect_blocked(white_pole(0.6), evidence_sky_config()); }

// With the horizon at row 440 (the camera pitched up) the whole corridor lies above it: the horizon
// alone does not tell the pole from sky.
TEST(CleanEvidence, AWhitePole02mAt8mIsNotSkyAboveAHorizonRow) {
  Scene s = white_pole(0.2);
  s.frame.horizon = SkyHorizon::from_row(440.0);
  expect_blocked(s, evidence_sky_config());
}

TEST(CleanEvidence, AWhitePole06mAt8mIsNotSkyAboveAHorizonRow) {
  Scene s = white_pole(0.6);
  s.frame.horizon = SkyHorizon::from_row(440.0);
  expect_blocked(s, evidence_sky_config());
}

// ---- case 7: speck removal that keeps obstacles -----------------------------------------------

// 9×9 px (81 px, below the 100 px of min_segment_size) at 5 m (0.09 m) and at 29 m (0.51 m), at
// 640×480, on the velocity's ray.
TEST(CleanEvidence, A9x9ObjectAt5mIsKept) {
  Scene s(640, 480);
  s.object(s.cx() - 4, s.cy() - 4, 9, 9, 5.0);
  expect_blocked(s, obstacle_size_config());
}

TEST(CleanEvidence, A9x9ObjectAt29mIsKept) {
  Scene s(640, 480);
  s.object(s.cx() - 4, s.cy() - 4, 9, 9, 29.0);
  expect_blocked(s, obstacle_size_config());
}

// A pole 1 px wide, 99 px tall, 10 m ahead.
TEST(CleanEvidence, A1x99PoleIsKept) {
  Scene s(640, 480);
  s.object(s.cx(), s.cy() - 49, 1, 99, 10.0);
  expect_blocked(s, obstacle_size_config());
}

// 9×11 px at 15 m at 320×240: 0.53 × 0.64 m. A corridor of r = 3 m to τ = 16 m (z_near 10 m, so
// that it fits into the image): the object's 99 px are 1.4 % of its last slice, within the
// unseen allowance once removed.
TEST(CleanEvidence, A9x11ObjectAt15mAt320x240IsKept) {
  Scene s(320, 240);
  s.object(s.cx() - 4, s.cy() - 5, 9, 11, 15.0);
  AvoiderConfig c = obstacle_size_config();
  c.corridor.radius_m = 3.0;
  c.corridor.decision_distance_m = 16.0;
  c.corridor.near_distance_m = 10.0;
  c.selection.target_distance_m = 16.0;
  expect_blocked(s, c);
}

// A pole 2 px wide and 400 px tall at 10 m whose disparity alternates by 2.6 px from row to row
// (more than max_difference's 2 px): every row is a segment of its own, 2 px. τ = 12 m: the pole's
// pixels are 2 % of the last slice, within the unseen allowance once removed.
TEST(CleanEvidence, AnAlternating2x400PoleIsKept) {
  Scene s(640, 480);
  const double d = s.g.disparity_from_depth(10.0);
  for (int y = 40; y < 440; ++y) {
    const double dy = (y % 2 == 0) ? d : d + 2.6;
    for (int x = s.cx(); x < s.cx() + 2; ++x) {
      s.frame.depth.at(x, y) = static_cast<std::int16_t>(std::lround(DepthImage::kSubpixel * dy));
    }
  }
  AvoiderConfig c = obstacle_size_config();
  c.corridor.decision_distance_m = 12.0;
  c.selection.target_distance_m = 12.0;
  expect_blocked(s, c);
}

// ---- what must still go, and what is still sky -----------------------------------------------

// Isolated specks of 1-3 px at a wrong near disparity (1.5 m) on the measured background: they
// block the velocity's corridor without the filter and must not with it.
TEST(CleanEvidence, IsolatedNearSpecksAreStillRemoved) {
  Scene s(640, 480);
  int n = 0;
  for (int y = 100; y < 400; y += 23) {
    for (int x = 150; x < 500; x += 29, ++n) s.object(x, y, 1 + n % 3, 1 + (n / 3) % 2, 1.5);
  }
  AvoiderConfig raw = base_config();
  raw.stages.speck.enabled = false;
  ASSERT_FALSE(velocity_corridor(s.g, raw, s.frame).free) << "the specks do not block the corridor";
  for (const AvoiderConfig& c : {base_config(), obstacle_size_config()}) {
    const VelocityResult r = velocity_corridor(s.g, c, s.frame);
    ASSERT_TRUE(r.tested);
    EXPECT_TRUE(r.free) << to_string(c.stages.speck.rule);
    EXPECT_EQ(r.decision.source, DecisionSource::kVelocity);
    EXPECT_GT(r.decision.counts.specks_removed, 0);
  }
}

// A bright, flat, unmatched region across the whole top third of the image, nothing measured
// beside it (it reaches both borders): sky, and a corridor into it is free.
TEST(CleanEvidence, RealSkyIsStillSky) {
  Scene s(640, 480);
  s.bright_unmatched(0, 0, 640, 160);
  AvoiderConfig c = evidence_sky_config();
  c.corridor.radius_m = 0.5;  // 51 px at z_near: a corridor at row 80 stays inside the sky
  // The velocity toward pixel (320, 80).
  s.frame.v_cam = 2.0 * s.g.ray_direction(320.0, 80.0);
  const VelocityResult r = velocity_corridor(s.g, c, s.frame);
  ASSERT_TRUE(r.tested);
  EXPECT_EQ(r.decision.counts.sky_pixels, 639 * 160);  // column 0 is never sky
  EXPECT_TRUE(r.free);
  // With a horizon below it, likewise.
  s.frame.horizon = SkyHorizon::from_row(200.0);
  const VelocityResult h = velocity_corridor(s.g, c, s.frame);
  EXPECT_EQ(h.decision.counts.sky_pixels, 639 * 160);
  EXPECT_TRUE(h.free);
}

// ---- the paper's behaviour stays available ---------------------------------------------------

// SpeckRule::kPaper removes the 9×9 object at 29 m as the paper does, and both older sky rules
// take the pole for sky: the corridor through each is free again.
TEST(CleanEvidence, ThePapersRulesAreStillThere) {
  Scene object(640, 480);
  object.object(object.cx() - 4, object.cy() - 4, 9, 9, 29.0);
  AvoiderConfig paper_specks = base_config();
  paper_specks.stages.speck.rule = SpeckRule::kPaper;
  const VelocityResult o = velocity_corridor(object.g, paper_specks, object.frame);
  EXPECT_TRUE(o.free);
  EXPECT_EQ(o.decision.counts.specks_removed, 81);

  const Scene pole = white_pole(0.6);
  for (const SkyRule rule : {SkyRule::kPaper, SkyRule::kEdgeBounded}) {
    AvoiderConfig c = base_config();
    c.stages.sky.rule = rule;
    const VelocityResult r = velocity_corridor(pole.g, c, pole.frame);
    EXPECT_TRUE(r.free) << to_string(rule);
    EXPECT_GT(r.decision.counts.sky_pixels, 17000) << to_string(rule);
  }
}

// The same cluster rule on its own: a speck of 4 px at 2 m goes, 4 px far enough away to be
// min_obstacle_size_m wide stay, 3 px at that depth go (fewer than min_obstacle_pixels), and
// without the geometry the rule is refused.
TEST(CleanEvidence, RemoveSpecksMeasuresClustersInMetres) {
  const StereoGeometry g = test::paper_rig(640, 480);
  SpeckFilterConfig c;
  c.rule = SpeckRule::kObstacleSize;
  DepthImage d(640, 480, DepthImage::kInvalid);
  for (int x = 100; x < 104; ++x) d.at(x, 100) = test::code_of_depth(g, 2.0);  // 4 px: 1.6 cm
  // 4 px at the depth where they are 0.06 m wide (> 0.05 m), and 3 px there.
  const double z = 0.06 * g.focal_px / 4.0;
  for (int x = 300; x < 304; ++x) d.at(x, 100) = test::code_of_depth(g, z);
  for (int x = 400; x < 403; ++x) d.at(x, 100) = test::code_of_depth(g, z);
  DepthImage paper = d.clone();
  SpeckFilterWorkspace ws;
  EXPECT_EQ(remove_specks(d, c, ws, g), 7);
  EXPECT_LT(d.at(101, 100), 0);
  EXPECT_GT(d.at(301, 100), 0);
  EXPECT_LT(d.at(401, 100), 0);
  c.rule = SpeckRule::kPaper;
  EXPECT_EQ(remove_specks(paper, c, ws, g), 11);
  DepthImage again = paper.clone();
  SpeckFilterConfig obstacle_size;
  obstacle_size.rule = SpeckRule::kObstacleSize;
  test::expect_error([&] { remove_specks(again, obstacle_size); },
                     {"SpeckFilterConfig.rule = obstacle_size", "StereoGeometry", "SpeckRule::kPaper"});
}

// ---- the new keys: read, written and refused out of range ---------------------------------------

TEST(CleanEvidence, TheNewKeysAreValidatedWithARangeError) {
  SpeckFilterConfig speck;
  for (const double bad : {0.0, -0.1, 100.5, std::nan("")}) {
    speck.min_obstacle_size_m = bad;
    test::expect_error([&] { speck.validate(); }, {"SpeckFilterConfig.min_obstacle_size_m", "out of range"});
  }
  speck = {};
  speck.min_obstacle_pixels = 0;
  test::expect_error([&] { speck.validate(); }, {"SpeckFilterConfig.min_obstacle_pixels", "out of range [1 px"});
  SkyDetectorConfig sky;
  sky.min_top_width_fraction = 1.5;
  test::expect_error([&] { sky.validate(); }, {"SkyDetectorConfig.min_top_width_fraction", "out of range [0, 1]"});
  sky = {};
  sky.max_enclosed_fraction = -0.25;
  test::expect_error([&] { sky.validate(); }, {"SkyDetectorConfig.max_enclosed_fraction", "out of range [0, 1]"});

  test::TempDir dir;
  auto refused = [&](const std::string& yaml, std::initializer_list<std::string> fragments) {
    const std::string path = dir.file("bad.yaml");
    {
      std::ofstream out(path);
      out << yaml;
    }
    AvoiderConfig c;
    test::expect_error([&] { read_config(path, c); }, fragments);
  };
  refused("stages:\n  speck:\n    min_obstacle_size_m: 0\n", {"min_obstacle_size_m", "out of range"});
  refused("stages:\n  speck:\n    min_obstacle_pixels: 0\n", {"min_obstacle_pixels", "out of range"});
  refused("stages:\n  speck:\n    rule: pixels\n", {"stages.speck.rule", "paper or obstacle_size"});
  refused("stages:\n  sky:\n    min_top_width_fraction: 2\n", {"min_top_width_fraction", "out of range"});
  refused("stages:\n  sky:\n    max_enclosed_fraction: -1\n", {"max_enclosed_fraction", "out of range"});
  refused("stages:\n  sky:\n    rule: blue\n", {"stages.sky.rule", "paper, edge_bounded or evidence"});
  // And they read.
  const std::string path = dir.file("good.yaml");
  {
    std::ofstream out(path);
    out << "stages:\n  speck:\n    rule: paper\n    min_obstacle_size_m: 0.2\n  sky:\n    rule: evidence\n"
           "    min_top_width_fraction: 0.5\n    max_enclosed_fraction: 0.75\n";
  }
  AvoiderConfig c;
  read_config(path, c);
  EXPECT_EQ(c.stages.speck.rule, SpeckRule::kPaper);
  EXPECT_EQ(c.stages.speck.min_obstacle_size_m, 0.2);
  EXPECT_EQ(c.stages.sky.rule, SkyRule::kEvidence);
  EXPECT_EQ(c.stages.sky.min_top_width_fraction, 0.5);
  EXPECT_EQ(c.stages.sky.max_enclosed_fraction, 0.75);
}

}  // namespace
