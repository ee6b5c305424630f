// detect_sky (paper §3.3.2, eq. 6-8) against the rule written out pixel by pixel.

#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::DepthImage;
using depthavoid::SkyDetectorConfig;
using depthavoid::SkyDetectorWorkspace;
using Rng = std::mt19937_64;

int uniform(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
bool chance(Rng& rng, double p) { return std::bernoulli_distribution(p)(rng); }

// ---- the reference -----------------------------------------------------------------------------

cv::Mat gray_reference(const cv::Mat& left) {
  if (left.channels() == 1) return left;
  cv::Mat gray;
  cv::cvtColor(left, gray, left.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  return gray;
}

/// Eq. 6-8 per pixel: 1 where d < 0, |g(x,y) - g(x-1,y)| < texture, g(x,y) > brightness, x >= 1;
/// with `vertical` (the edge-bounded rule) also |g(x,y) - g(x,y-1)| < texture for y >= 1; with
/// a horizon, 0 wherever a·x + b·y + c > 0.
cv::Mat rule_mask(const cv::Mat& depth, const cv::Mat& gray, int texture, int brightness, bool vertical = false,
                  const depthavoid::SkyHorizon* horizon = nullptr) {
  cv::Mat mask(depth.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 1; x < depth.cols; ++x) {
      const int d = depth.at<std::int16_t>(y, x);
      const int g = gray.at<std::uint8_t>(y, x);
      const int g_left = gray.at<std::uint8_t>(y, x - 1);
      const bool eq6 = d < 0;
      const bool eq7 = std::abs(g - g_left) < texture;
      const bool eq8 = g > brightness;
      const bool up = !vertical || y == 0 || std::abs(g - gray.at<std::uint8_t>(y - 1, x)) < texture;
      const bool above = horizon == nullptr || !(horizon->a * x + horizon->b * y + horizon->c > 0);
      mask.at<std::uint8_t>(y, x) = (eq6 && eq7 && eq8 && up && above) ? 1 : 0;
    }
  }
  return mask;
}

/// Keeps the 4-connected components of `mask` that contain a row-0 pixel (cv::connectedComponents).
cv::Mat top_connected(const cv::Mat& mask) {
  cv::Mat labels;
  cv::connectedComponents(mask, labels, 4, CV_32S);
  std::set<int> touching;
  for (int x = 0; x < mask.cols; ++x) {
    if (mask.at<std::uint8_t>(0, x) != 0) touching.insert(labels.at<int>(0, x));
  }
  cv::Mat kept(mask.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x)
      if (mask.at<std::uint8_t>(y, x) != 0 && touching.count(labels.at<int>(y, x)) > 0) kept.at<std::uint8_t>(y, x) = 1;
  return kept;
}

cv::Mat apply_mask(const cv::Mat& depth, const cv::Mat& mask) {
  cv::Mat out = depth.clone();
  out.setTo(0, mask);
  return out;
}

int count_changed(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::compare(a, b, diff, cv::CMP_NE);
  return cv::countNonZero(diff);
}

std::string first_difference(const cv::Mat& got, const cv::Mat& want) {
  if (got.size() != want.size()) return "sizes differ";
  std::ostringstream out;
  for (int y = 0; y < got.rows; ++y)
    for (int x = 0; x < got.cols; ++x)
      if (got.at<std::int16_t>(y, x) != want.at<std::int16_t>(y, x)) {
        out << "first difference at (x=" << x << ", y=" << y << "): got " << got.at<std::int16_t>(y, x) << ", want "
            << want.at<std::int16_t>(y, x) << "; " << count_changed(got, want) << " differ";
        return out.str();
      }
  return "equal";
}

// ---- random inputs ------------------------------------------------------------------------------

cv::Size random_size(Rng& rng) {
  switch (uniform(rng, 0, 7)) {
    case 0: return {1, 1};
    case 1: return {uniform(rng, 1, 200), 1};
    case 2: return {1, uniform(rng, 1, 200)};
    case 3: return {uniform(rng, 2, 5), uniform(rng, 2, 5)};
    case 4: return {uniform(rng, 100, 200), uniform(rng, 60, 150)};
    default: return {uniform(rng, 2, 80), uniform(rng, 2, 60)};
  }
}

/// Depth with invalid regions (various negatives), sky (0) and disparities.
cv::Mat random_depth(Rng& rng, cv::Size size) {
  static const int kValues[] = {-16, -16, -16, -1, -32768, -17, 0, 0, 1, 16, 200, 32767};
  cv::Mat d(size, CV_16SC1);
  const double p_invalid = std::vector<double>{0.2, 0.5, 0.8, 1.0}[static_cast<size_t>(uniform(rng, 0, 3))];
  if (chance(rng, 0.5)) {  // per-pixel
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x < d.cols; ++x)
        d.at<std::int16_t>(y, x) = static_cast<std::int16_t>(chance(rng, p_invalid) ? kValues[uniform(rng, 0, 5)]
                                                                                    : kValues[uniform(rng, 6, 11)]);
  } else {  // blocks
    d.setTo(static_cast<std::int16_t>(kValues[uniform(rng, 0, 11)]));
    const int blocks = uniform(rng, 1, 12);
    for (int b = 0; b < blocks; ++b) {
      const int x0 = uniform(rng, 0, d.cols - 1);
      const int y0 = uniform(rng, 0, d.rows - 1);
      const cv::Rect r(x0, y0, uniform(rng, 1, d.cols - x0), uniform(rng, 1, d.rows - y0));
      d(r).setTo(static_cast<std::int16_t>(chance(rng, p_invalid) ? kValues[uniform(rng, 0, 5)]
                                                                  : kValues[uniform(rng, 6, 11)]));
    }
  }
  return d;
}

/// 8-bit image with `channels` channels: smooth bright regions, gradients, noise.
cv::Mat random_left(Rng& rng, cv::Size size, int channels) {
  cv::Mat g(size, CV_8UC(channels));
  const int kind = uniform(rng, 0, 3);
  const int n = static_cast<int>(g.total()) * channels;
  std::uint8_t* p = g.ptr<std::uint8_t>(0);  // freshly allocated: continuous
  if (kind == 0) {                           // noise
    for (int i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(uniform(rng, 0, 255));
  } else if (kind == 1) {  // small noise around a level
    const int level = uniform(rng, 0, 255);
    const int spread = uniform(rng, 0, 8);
    for (int i = 0; i < n; ++i) p[i] = cv::saturate_cast<std::uint8_t>(level + uniform(rng, -spread, spread));
  } else {  // blocks of constant value plus a horizontal gradient
    g.setTo(cv::Scalar::all(uniform(rng, 0, 255)));
    const int blocks = uniform(rng, 1, 10);
    for (int b = 0; b < blocks; ++b) {
      const int x0 = uniform(rng, 0, g.cols - 1);
      const int y0 = uniform(rng, 0, g.rows - 1);
      const cv::Rect r(x0, y0, uniform(rng, 1, g.cols - x0), uniform(rng, 1, g.rows - y0));
      cv::Scalar v;
      for (int c = 0; c < 4; ++c) v[c] = uniform(rng, 100, 255);
      g(r).setTo(v);
    }
    if (kind == 3) {
      const int step = uniform(rng, 0, 6);
      for (int y = 0; y < g.rows; ++y)
        for (int x = 0; x < g.cols; ++x)
          for (int c = 0; c < channels; ++c) {
            std::uint8_t& v = g.ptr<std::uint8_t>(y)[x * channels + c];
            v = cv::saturate_cast<std::uint8_t>(v + ((x * step) % 64) - 32);
          }
    }
  }
  return g;
}

SkyDetectorConfig random_config(Rng& rng) {
  SkyDetectorConfig c;
  c.rule = depthavoid::SkyRule::kPaper;  // the edge-bounded rule where a test asks for it
  c.texture_threshold =
      chance(rng, 0.1) ? std::vector<int>{0, 1, 256}[static_cast<size_t>(uniform(rng, 0, 2))] : uniform(rng, 0, 40);
  c.brightness_threshold = chance(rng, 0.1) ? std::vector<int>{-1, 0, 254, 255}[static_cast<size_t>(uniform(rng, 0, 3))]
                                            : uniform(rng, 0, 255);
  return c;
}

void run_random(std::uint64_t salt, int cases, bool require_top, bool edge_bounded = false, bool with_horizon = false) {
  Rng rng = depthavoid::test::rng(salt);
  SkyDetectorWorkspace shared;
  long long total_set = 0;
  long long total_rule = 0;
  for (int i = 0; i < cases; ++i) {
    const cv::Size size = random_size(rng);
    const int channels = std::vector<int>{1, 1, 3, 3, 4}[static_cast<size_t>(uniform(rng, 0, 4))];
    const cv::Mat depth0 = random_depth(rng, size);
    cv::Mat left = random_left(rng, size, channels);
    if (chance(rng, 0.2)) {  // a view into a larger image: rows are not contiguous
      cv::Mat parent = random_left(rng, {size.width + 7, size.height + 3}, channels);
      const cv::Rect roi(uniform(rng, 0, 7), uniform(rng, 0, 3), size.width, size.height);
      left.copyTo(parent(roi));
      left = parent(roi);
    }
    SkyDetectorConfig c = random_config(rng);
    c.require_top_connected = require_top;
    if (edge_bounded) c.rule = depthavoid::SkyRule::kEdgeBounded;
    // A random line: any slope, through the image or not; rows and gravity alike.
    depthavoid::SkyHorizon line;
    if (with_horizon) {
      if (chance(rng, 0.3)) {
        line = depthavoid::SkyHorizon::from_row(uniform(rng, -2, size.height + 2));
      } else {
        line = {std::uniform_real_distribution<double>(-1, 1)(rng), std::uniform_real_distribution<double>(-1, 1)(rng),
                0};
        line.c = -(line.a * uniform(rng, 0, size.width) + line.b * uniform(rng, 0, size.height));
      }
    }
    const depthavoid::SkyHorizon* horizon = with_horizon ? &line : nullptr;

    cv::Mat mask =
        rule_mask(depth0, gray_reference(left), c.texture_threshold, c.brightness_threshold, edge_bounded, horizon);
    total_rule += cv::countNonZero(mask);
    if (require_top || edge_bounded) mask = top_connected(mask);
    const cv::Mat want = apply_mask(depth0, mask);

    DepthImage depth(depth0.clone());
    const int set = chance(rng, 0.5) ? depthavoid::detect_sky(depth, left, c, shared, horizon)
                                     : depthavoid::detect_sky(depth, left, c, horizon);
    std::ostringstream what;
    what << "case " << i << ": " << size << " channels " << channels << " texture " << c.texture_threshold
         << " brightness " << c.brightness_threshold;
    ASSERT_EQ(count_changed(depth.mat(), want), 0) << what.str() << ": " << first_difference(depth.mat(), want);
    ASSERT_EQ(set, cv::countNonZero(mask)) << what.str();
    ASSERT_EQ(set, count_changed(depth0, depth.mat())) << what.str();  // every pixel set was < 0
    total_set += set;
  }
  // The generator must make the rule fire (and, with the option, filter) often enough to matter.
  EXPECT_GT(total_set, 1000);
  if (require_top || edge_bounded) {
    EXPECT_LT(total_set, total_rule);
  }
}

// ---- eq. 6-8 -----------------------------------------------------------------------------------

TEST(SkyDetector, EqualsPixelRuleRandom) { run_random(201, depthavoid::test::case_count(1000), false); }

TEST(SkyDetector, TopConnectedEqualsComponentReferenceRandom) {
  run_random(202, depthavoid::test::case_count(1000), true);
}

// The edge-bounded rule (texture in both directions, top-connected) and the horizon, each
// against the rule written per pixel and cv::connectedComponents.
TEST(SkyDetector, EdgeBoundedEqualsItsReferenceRandom) {
  run_random(203, depthavoid::test::case_count(1000), false, true);
}

TEST(SkyDetector, HorizonEqualsItsReferenceRandom) {
  run_random(204, depthavoid::test::case_count(500), false, false, true);
  run_random(205, depthavoid::test::case_count(500), true, false, true);
  run_random(206, depthavoid::test::case_count(500), false, true, true);
}

// The three surfaces the paper's rule takes for sky, each an image with its depth (textureless,
// so a matcher leaves it invalid): none becomes sky with the edge-bounded rule.
TEST(SkyDetector, EdgeBoundedKeepsBrightSurfaces) {
  using depthavoid::SkyRule;
  SkyDetectorConfig paper, edge;
  paper.rule = SkyRule::kPaper;
  edge.rule = SkyRule::kEdgeBounded;
  const int w = 120, h = 90;
  // (a) A bright wall (200) under a bright sky (225), both flat and invalid.
  cv::Mat wall_left(h, w, CV_8UC1, cv::Scalar(225));
  wall_left(cv::Rect(0, 40, w, h - 40)).setTo(200);
  {
    DepthImage d(w, h), e(w, h);
    depthavoid::detect_sky(d, wall_left, paper);
    SkyDetectorConfig top = paper;
    top.require_top_connected = true;
    DepthImage t(w, h);
    depthavoid::detect_sky(t, wall_left, top);
    depthavoid::detect_sky(e, wall_left, edge);
    EXPECT_EQ(d.at(60, 70), 0);                     // the paper's rule: the wall is "infinitely far"
    EXPECT_EQ(t.at(60, 70), 0);                     // top-connected too: the flat wall joins the flat sky
    EXPECT_EQ(e.at(60, 70), DepthImage::kInvalid);  // the edge at row 40 bounds the sky
    EXPECT_EQ(e.at(60, 20), 0);                     // the sky itself still is
    for (int x = 1; x < w; ++x) ASSERT_LT(e.at(x, 40), 0) << x;
  }
  // (b) A white board (245) indoors: textured surroundings with valid depth, the board invalid.
  cv::Mat room(h, w, CV_8UC1);
  cv::RNG rng(3);
  rng.fill(room, cv::RNG::UNIFORM, 0, 160);
  room(cv::Rect(40, 30, 40, 30)).setTo(245);
  {
    DepthImage d(w, h, 300), e(w, h, 300);
    for (int y = 30; y < 60; ++y)
      for (int x = 40; x < 80; ++x) d.at(x, y) = e.at(x, y) = DepthImage::kInvalid;
    EXPECT_GT(depthavoid::detect_sky(d, room, paper), 0);
    EXPECT_EQ(d.at(60, 45), 0);
    EXPECT_EQ(depthavoid::detect_sky(e, room, edge), 0);
  }
  // (c) A sunlit road (210) below a textured tree line (valid) under the sky: the road is not
  // connected to the sky; and with the horizon given, even the paper's rule leaves it.
  cv::Mat road(h, w, CV_8UC1, cv::Scalar(230));
  cv::Mat trees = road(cv::Rect(0, 30, w, 20));
  rng.fill(trees, cv::RNG::UNIFORM, 0, 120);
  road(cv::Rect(0, 50, w, h - 50)).setTo(210);
  {
    DepthImage d(w, h), e(w, h);
    for (int y = 30; y < 50; ++y)
      for (int x = 0; x < w; ++x) d.at(x, y) = e.at(x, y) = 200;  // the trees are matched
    DepthImage p = d.clone();
    depthavoid::detect_sky(d, road, paper);
    EXPECT_EQ(d.at(60, 70), 0);  // the paper's rule: the road is sky
    depthavoid::detect_sky(e, road, edge);
    EXPECT_EQ(e.at(60, 70), DepthImage::kInvalid);
    EXPECT_EQ(e.at(60, 10), 0);
    const depthavoid::SkyHorizon horizon = depthavoid::SkyHorizon::from_row(45);
    depthavoid::detect_sky(p, road, paper, &horizon);
    EXPECT_EQ(p.at(60, 70), DepthImage::kInvalid);
    EXPECT_EQ(p.at(60, 10), 0);
  }
}

// The horizon from gravity: a level camera's horizon is the row through cy; pitched down by θ
// it moves up by f·tan θ; rolled, it is a tilted line.
TEST(SkyDetector, HorizonFromGravity) {
  const depthavoid::StereoGeometry g = depthavoid::StereoGeometry::from_fov(160, 120, 1.0, 0.3);
  const auto level = depthavoid::SkyHorizon::from_gravity(Eigen::Vector3d(0, 1, 0), g);
  EXPECT_FALSE(level.below(10, g.cy_px - 0.5));
  EXPECT_TRUE(level.below(10, g.cy_px + 0.5));
  const double theta = 0.2;  // pitched down: gravity tilts toward +z in the camera frame
  const auto pitched = depthavoid::SkyHorizon::from_gravity(Eigen::Vector3d(0, std::cos(theta), std::sin(theta)), g);
  const double row = g.cy_px - g.focal_px * std::tan(theta);
  EXPECT_FALSE(pitched.below(80, row - 0.5));
  EXPECT_TRUE(pitched.below(80, row + 0.5));
  const auto rolled = depthavoid::SkyHorizon::from_gravity(Eigen::Vector3d(std::sin(0.3), std::cos(0.3), 0), g);
  EXPECT_TRUE(rolled.below(150, g.cy_px));  // the right side dips below
  EXPECT_FALSE(rolled.below(10, g.cy_px));
  depthavoid::test::expect_error([&] { (void)depthavoid::SkyHorizon::from_gravity(Eigen::Vector3d::Zero(), g); },
                                 {"gravity"});
  const depthavoid::SkyHorizon broken{std::nan(""), 1.0, 0.0};
  DepthImage d(160, 120);
  const cv::Mat left(120, 160, CV_8UC1, cv::Scalar(200));
  depthavoid::test::expect_error([&] { (void)depthavoid::detect_sky(d, left, SkyDetectorConfig{}, &broken); },
                                 {"horizon", "finite"});
}

TEST(SkyDetector, HandWrittenRule) {
  // x:    0    1    2    3       4    5
  // g:  200  200  203  210     100  100
  // d:  -16   -1  -16  -16  -32768    7
  cv::Mat g = (cv::Mat_<std::uint8_t>(1, 6) << 200, 200, 203, 210, 100, 100);
  cv::Mat d = (cv::Mat_<std::int16_t>(1, 6) << -16, -1, -16, -16, -32768, 7);
  DepthImage depth(d.clone());
  SkyDetectorConfig c;
  c.rule = depthavoid::SkyRule::kPaper;
  c.texture_threshold = 4;       // |200-200| = 0, |203-200| = 3 pass; |210-203| = 7 fails
  c.brightness_threshold = 150;  // 100 fails
  EXPECT_EQ(depthavoid::detect_sky(depth, g, c), 2);
  const cv::Mat want = (cv::Mat_<std::int16_t>(1, 6) << -16, 0, 0, -16, -32768, 7);
  EXPECT_EQ(count_changed(depth.mat(), want), 0) << first_difference(depth.mat(), want);
  // Strict inequalities: texture difference == threshold and g == brightness both fail.
  cv::Mat g2 = (cv::Mat_<std::uint8_t>(1, 3) << 150, 154, 151);
  DepthImage d2(cv::Mat(1, 3, CV_16SC1, cv::Scalar(-16)));
  c.texture_threshold = 4;
  c.brightness_threshold = 150;
  EXPECT_EQ(depthavoid::detect_sky(d2, g2, c), 1);  // x=1: |4| not < 4; x=2: |3| < 4 and 151 > 150
  EXPECT_EQ(d2.at(2, 0), 0);
  c.brightness_threshold = 151;
  DepthImage d3(cv::Mat(1, 3, CV_16SC1, cv::Scalar(-16)));
  EXPECT_EQ(depthavoid::detect_sky(d3, g2, c), 0);
  // texture_threshold 0 disables the rule; brightness -1 with texture 256 marks every invalid
  // pixel outside column 0.
  DepthImage d4(cv::Mat(3, 4, CV_16SC1, cv::Scalar(-16)));
  c.texture_threshold = 0;
  c.brightness_threshold = -1;
  EXPECT_EQ(depthavoid::detect_sky(d4, cv::Mat(3, 4, CV_8UC1, cv::Scalar(0)), c), 0);
  c.texture_threshold = 256;
  EXPECT_EQ(depthavoid::detect_sky(d4, cv::Mat(3, 4, CV_8UC1, cv::Scalar(0)), c), 9);
  for (int y = 0; y < 3; ++y) EXPECT_EQ(d4.at(0, y), -16);
}

TEST(SkyDetector, WorkspaceReuseAcrossSizesAndModes) {
  Rng rng = depthavoid::test::rng(203);
  SkyDetectorWorkspace ws;
  const cv::Size sizes[] = {{160, 120}, {17, 9}, {160, 120}, {1, 1}, {320, 240}, {5, 200}};
  for (int round = 0; round < 4; ++round) {
    for (const cv::Size& size : sizes) {
      for (int channels : {1, 3}) {
        for (bool top : {false, true}) {
          const cv::Mat depth0 = random_depth(rng, size);
          const cv::Mat left = random_left(rng, size, channels);
          SkyDetectorConfig c = random_config(rng);
          c.require_top_connected = top;
          cv::Mat mask = rule_mask(depth0, gray_reference(left), c.texture_threshold, c.brightness_threshold);
          if (top) mask = top_connected(mask);
          DepthImage depth(depth0.clone());
          ASSERT_EQ(depthavoid::detect_sky(depth, left, c, ws), cv::countNonZero(mask)) << size;
          ASSERT_EQ(count_changed(depth.mat(), apply_mask(depth0, mask)), 0) << size;
        }
      }
    }
  }
}

// ---- require_top_connected ----------------------------------------------------------------------

TEST(SkyDetector, TopConnectedKeepsOnlyRegionsTouchingRowZero) {
  // A dark, textured image with two identical bright, flat, invalid blocks: A touches row 0, B
  // does not. All other pixels are valid.
  const cv::Size size(60, 40);
  Rng rng = depthavoid::test::rng(204);
  cv::Mat left(size, CV_8UC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) left.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(uniform(rng, 0, 60));
  cv::Mat d(size, CV_16SC1, cv::Scalar(80));
  const cv::Rect a(5, 0, 12, 10);
  const cv::Rect b(30, 20, 12, 10);
  for (const cv::Rect& r : {a, b}) {
    left(r).setTo(230);
    d(r).setTo(-16);
  }
  SkyDetectorConfig c;
  c.rule = depthavoid::SkyRule::kPaper;  // the paper's rule with the top-connected option
  c.texture_threshold = 4;
  c.brightness_threshold = 150;
  // Each block: columns r.x+1 .. r.x+11 pass eq. 7 (its left column borders the dark image).
  const int per_block = (a.width - 1) * a.height;

  DepthImage plain(d.clone());
  EXPECT_EQ(depthavoid::detect_sky(plain, left, c), 2 * per_block);
  EXPECT_EQ(plain.at(a.x + 5, a.y + 5), 0);
  EXPECT_EQ(plain.at(b.x + 5, b.y + 5), 0);

  c.require_top_connected = true;
  DepthImage top(d.clone());
  EXPECT_EQ(depthavoid::detect_sky(top, left, c), per_block);
  for (int y = a.y; y < a.y + a.height; ++y)
    for (int x = a.x + 1; x < a.x + a.width; ++x) ASSERT_EQ(top.at(x, y), 0) << x << "," << y;
  for (int y = 0; y < a.height; ++y) EXPECT_EQ(top.at(a.x, y), -16);  // its textured left edge
  for (int y = b.y; y < b.y + b.height; ++y)
    for (int x = b.x; x < b.x + b.width; ++x) ASSERT_EQ(top.at(x, y), -16) << x << "," << y;

  // Join B to A through a one-pixel-wide 4-connected path of candidates: both are kept.
  cv::Mat left2 = left.clone();
  cv::Mat d2 = d.clone();
  for (int y = 5; y <= 25; ++y) {  // vertical bar at x = 16 (inside A's columns) down to row 25
    left2.at<std::uint8_t>(y, 16) = 230;
    left2.at<std::uint8_t>(y, 15) = 230;  // so that eq. 7 holds at x = 16
    d2.at<std::int16_t>(y, 16) = -16;
  }
  for (int x = 16; x <= 30; ++x) {  // horizontal bar at y = 25 into B
    left2.at<std::uint8_t>(25, x) = 230;
    d2.at<std::int16_t>(25, x) = -16;
  }
  const cv::Mat mask = top_connected(rule_mask(d2, left2, 4, 150));
  DepthImage joined(d2.clone());
  EXPECT_EQ(depthavoid::detect_sky(joined, left2, c), cv::countNonZero(mask));
  EXPECT_EQ(count_changed(joined.mat(), apply_mask(d2, mask)), 0);
  EXPECT_EQ(joined.at(b.x + 5, b.y + 5), 0);

  // A diagonal-only contact does not connect (4-connectivity).
  cv::Mat left3(4, 4, CV_8UC1, cv::Scalar(200));
  cv::Mat d3 = (cv::Mat_<std::int16_t>(4, 4) << 5, -16, 5, 5,  //
                5, 5, -16, 5,                                  //
                5, 5, 5, 5,                                    //
                5, 5, 5, 5);
  DepthImage diag(d3.clone());
  EXPECT_EQ(depthavoid::detect_sky(diag, left3, c), 1);
  EXPECT_EQ(diag.at(1, 0), 0);
  EXPECT_EQ(diag.at(2, 1), -16);
}

TEST(SkyDetector, TopConnectedIgnoresColumnZero) {
  // Column 0 is never a candidate, so it cannot carry connectivity to the top row.
  cv::Mat left(5, 3, CV_8UC1, cv::Scalar(220));
  cv::Mat d(5, 3, CV_16SC1, cv::Scalar(10));
  for (int y = 0; y < 5; ++y) d.at<std::int16_t>(y, 0) = -16;  // invalid column 0, bright and flat
  d.at<std::int16_t>(4, 1) = -16;                              // a candidate touching column 0 only
  SkyDetectorConfig c;
  c.rule = depthavoid::SkyRule::kPaper;
  c.require_top_connected = true;
  DepthImage depth(d.clone());
  EXPECT_EQ(depthavoid::detect_sky(depth, left, c), 0);
  c.require_top_connected = false;
  EXPECT_EQ(depthavoid::detect_sky(depth, left, c), 1);
}

// ---- errors ------------------------------------------------------------------------------------

using depthavoid::test::error_message;
using depthavoid::test::expect_error_naming;

TEST(SkyDetector, BadInputThrows) {
  const cv::Mat d0(20, 30, CV_16SC1, cv::Scalar(-16));
  const cv::Mat left(20, 30, CV_8UC1, cv::Scalar(200));
  SkyDetectorWorkspace ws;
  auto call = [&](const cv::Mat& l, const SkyDetectorConfig& c) {
    return error_message([&] {
      DepthImage depth(d0.clone());
      depthavoid::detect_sky(depth, l, c, ws);
    });
  };
  const SkyDetectorConfig ok;
  // Left image of another size: both sizes are named.
  for (const cv::Size& s : {cv::Size(31, 20), cv::Size(30, 19), cv::Size(20, 30), cv::Size(1, 1)}) {
    const std::string m = call(cv::Mat(s, CV_8UC1, cv::Scalar(200)), ok);
    expect_error_naming(m, "detect_sky");
    expect_error_naming(m, std::to_string(s.width) + "x" + std::to_string(s.height));
    expect_error_naming(m, "30x20");
  }
  expect_error_naming(call(cv::Mat(20, 31, CV_8UC3), ok), "31x20");
  // Empty left image.
  expect_error_naming(call(cv::Mat(), ok), "empty");
  // Not 8-bit (16-bit gray, 16-bit colour, float) or an unsupported channel count.
  for (int type : {CV_16UC1, CV_16SC1, CV_16UC3, CV_32FC1, CV_8SC1, CV_8UC2}) {
    const std::string m = call(cv::Mat(20, 30, type, cv::Scalar::all(0)), ok);
    expect_error_naming(m, "8-bit");
  }
  // Thresholds out of range name the field and the value.
  for (int bad : {-1, -100, 257, 1000, INT_MIN, INT_MAX}) {
    SkyDetectorConfig c;
    c.texture_threshold = bad;
    const std::string m = call(left, c);
    expect_error_naming(m, "texture_threshold");
    expect_error_naming(m, std::to_string(bad));
  }
  for (int bad : {-2, -1000, 256, 300, INT_MIN, INT_MAX}) {
    SkyDetectorConfig c;
    c.brightness_threshold = bad;
    const std::string m = call(left, c);
    expect_error_naming(m, "brightness_threshold");
    expect_error_naming(m, std::to_string(bad));
  }
  // A rejected call leaves the depth image untouched.
  DepthImage depth(d0.clone());
  SkyDetectorConfig bad;
  bad.texture_threshold = -1;
  EXPECT_THROW(depthavoid::detect_sky(depth, left, bad), depthavoid::Error);
  EXPECT_THROW(depthavoid::detect_sky(depth, cv::Mat(5, 5, CV_8UC1, cv::Scalar(200)), ok), depthavoid::Error);
  EXPECT_EQ(count_changed(depth.mat(), d0), 0);
  // A depth image that is empty or not CV_16SC1.
  DepthImage empty;
  expect_error_naming(error_message([&] { depthavoid::detect_sky(empty, left); }), "empty");
  DepthImage replaced(30, 20);
  replaced.mat() = cv::Mat(20, 30, CV_32FC1, cv::Scalar(-1));
  expect_error_naming(error_message([&] { depthavoid::detect_sky(replaced, left); }), "CV_16SC1");
}

}  // namespace

// The gray conversion of colour left images equals cv::cvtColor bit for bit, for every colour.
TEST(SkyDetector, GrayConversionEqualsCvtColor) {
  cv::Mat all(256 * 256, 256, CV_8UC3);
  for (int r = 0; r < all.rows; ++r) {
    for (int c = 0; c < 256; ++c) {
      all.at<cv::Vec3b>(r, c) =
          cv::Vec3b(static_cast<uchar>(c), static_cast<uchar>(r % 256), static_cast<uchar>(r / 256));
    }
  }
  for (const int code : {cv::COLOR_BGR2GRAY, cv::COLOR_BGRA2GRAY}) {
    cv::Mat input = all;
    if (code == cv::COLOR_BGRA2GRAY) cv::cvtColor(all, input, cv::COLOR_BGR2BGRA);
    cv::Mat expected, converted;
    cv::cvtColor(input, expected, code);
    const cv::Mat& gray = depthavoid::detail::gray_of(input, input.size(), converted, "test");
    EXPECT_EQ(cv::countNonZero(expected != gray), 0);
  }
}
