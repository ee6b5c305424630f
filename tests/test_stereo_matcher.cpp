// StereoMatcher and the image-pair sequence: derived parameters, the d = 0 rule with doffs, and
// rectification of raw pairs inside a sequence.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/stereo/calibration.hpp"
#include "depthavoid/stereo/image_pair_sequence.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace depthavoid;
using depthavoid::test::expect_error;

namespace {

int count_value(const DepthImage& d, std::int16_t v) {
  int n = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x) n += d.at(x, y) == v;
  return n;
}

// ---- the left–right check ---------------------------------------------------------------------

// By hand: a left pixel at x with δ keeps its match when the right map at x − δ agrees within the
// tolerance; disagreeing, unmatched or off-image right pixels invalidate it; right pixels in the
// right map's blind columns cannot check and leave it. The reference is the rule written out.
TEST(LeftRightCheck, InvalidatesWhatTheRightImageDisagreesWith) {
  cv::RNG rng(17);
  const int w = 64, h = 8, blind = 10;
  DepthImage left(w, h), right(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      left.at(x, y) =
          rng.uniform(0, 5) == 0 ? DepthImage::kInvalid : static_cast<std::int16_t>(rng.uniform(0, 16 * 20));
      right.at(x, y) =
          rng.uniform(0, 6) == 0 ? DepthImage::kInvalid : static_cast<std::int16_t>(rng.uniform(0, 16 * 20));
    }
  // Make a third of the valid left pixels consistent on purpose.
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; x += 3)
      if (left.at(x, y) >= 0) {
        const int xr = x - (left.at(x, y) + 8) / 16;
        if (xr >= 0) right.at(xr, y) = static_cast<std::int16_t>(left.at(x, y) + rng.uniform(-12, 13));
      }
  const double tolerance_px = 1.0;
  DepthImage expected = left.clone();
  int expected_removed = 0, kept_checked = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int d = left.at(x, y);
      if (d < 0) continue;
      const int xr = x - static_cast<int>(std::floor(d / 16.0 + 0.5));  // δ to the nearest column, halves up
      if (xr >= w - blind) continue;
      if (xr < 0 || right.at(xr, y) < 0 || std::abs(right.at(xr, y) - d) > 16 * tolerance_px) {
        expected.at(x, y) = DepthImage::kInvalid;
        ++expected_removed;
      } else {
        ++kept_checked;
      }
    }
  DepthImage checked = left.clone();
  EXPECT_EQ(invalidate_left_right_inconsistent(checked, right, tolerance_px, blind), expected_removed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) ASSERT_EQ(checked.at(x, y), expected.at(x, y)) << x << ", " << y;
  EXPECT_GT(expected_removed, 20);
  EXPECT_GT(kept_checked, 20);
  expect_error([&] { invalidate_left_right_inconsistent(checked, DepthImage(w - 1, h), 1.0, 0); }, {"right map"});
  expect_error([&] { invalidate_left_right_inconsistent(checked, right, -1.0, 0); }, {"max_difference_px"});
  StereoMatcherConfig c;
  c.lr_max_difference_px = std::nan("");
  expect_error([&] { c.validate(); }, {"lr_max_difference_px"});
  StereoMatcherConfig sigma;
  sigma.disparity_sigma_px = 16.5;
  expect_error([&] { sigma.validate(); }, {"StereoMatcherConfig.disparity_sigma_px", "16.5"});
}

struct BadPixels {
  long with_truth = 0, valid = 0, bad = 0, good = 0;
  double bad_share() const { return valid > 0 ? static_cast<double>(bad) / static_cast<double>(valid) : 0.0; }
};

/// Ground truth of a bundled pair, in px (NaN where unknown).
cv::Mat truth_of(const std::string& folder) {
  if (folder == "middlebury2003-cones") {
    const cv::Mat png = test::read_image(folder + "/gt_disp.png", cv::IMREAD_UNCHANGED);
    cv::Mat t(png.size(), CV_32FC1);
    for (int y = 0; y < png.rows; ++y)
      for (int x = 0; x < png.cols; ++x) {
        const int v = png.at<std::uint8_t>(y, x);
        t.at<float>(y, x) = v == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(v / 4.0);
      }
    return t;
  }
  cv::Mat t = read_pfm(test::data_path(folder + "/gt_disp.pfm"));
  for (float& v : cv::Mat_<float>(t))
    if (!std::isfinite(v)) v = std::numeric_limits<float>::quiet_NaN();
  return t;
}

/// Pixels with ground truth, right of the blind band: how many the matcher kept (valid), and of
/// those how many are more than 3 px off (bad) or within (good).
BadPixels bad_pixels(const DepthImage& d, const cv::Mat& truth, int band) {
  BadPixels b;
  for (int y = 0; y < d.height(); ++y)
    for (int x = band; x < d.width(); ++x) {
      const float t = truth.at<float>(y, x);
      if (std::isnan(t)) continue;
      ++b.with_truth;
      if (d.at(x, y) < 0) continue;
      ++b.valid;
      (std::abs(d.at(x, y) / 16.0 - t) > 3.0 ? b.bad : b.good) += 1;
    }
  return b;
}

/// Sky pixels (d = 0) where the ground truth has a surface, right of the blind band.
long sky_on_surfaces(const DepthImage& d, const cv::Mat& truth, int band) {
  long n = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = band; x < d.width(); ++x) n += d.at(x, y) == 0 && !std::isnan(truth.at<float>(y, x));
  return n;
}

/// The avoider's cleaning (speck removal, sky detection) of a copy of a matcher's output.
DepthImage cleaned(const DepthImage& raw, const cv::Mat& left, const SkyDetectorConfig& sky) {
  DepthImage d = raw.clone();
  SpeckFilterConfig paper_specks;  // no geometry here: the paper's rule
  paper_specks.rule = SpeckRule::kPaper;
  remove_specks(d, paper_specks);
  detect_sky(d, left, sky);
  return d;
}

// On the bundled Middlebury pairs with their ground truth: the left–right check removes wrong
// matches (the share of kept pixels more than 3 px off falls on every pair, and most of what it
// removes was wrong); the texture check (the outdoor start, min_texture 1) removes true pixels on
// smooth surfaces; and the cleaned depth of the defaults (edge-bounded sky rule) turns less true
// surface into sky than the paper's settings (the paper's rule). Prints the figures of
// docs/performance.md.
TEST(ConfidenceChecks, OnTheBundledPairsAgainstTheGroundTruth) {
  std::printf(
      "[ confidence ] pair: wrong share of kept (kept / with truth), matcher output | cleaned (sky on true "
      "surfaces)\n");
  for (const char* folder : test::kPairs) {
    const cv::Mat left = test::read_image(std::string(folder) + "/left.png");
    const cv::Mat right = test::read_image(std::string(folder) + "/right.png");
    const cv::Mat truth = truth_of(folder);
    ASSERT_EQ(truth.size(), left.size()) << folder;
    const StereoGeometry g = StereoGeometry::from_fov(left.cols, left.rows, 1.0, 0.1);
    StereoMatcherConfig plain;
    plain.num_disparities = 128;  // the pairs' disparities stay below
    plain.min_texture = 0.0;      // the matcher's output as it is (the paper)
    StereoMatcherConfig texture = plain, lr = plain, both = plain;
    texture.min_texture = both.min_texture = StereoMatcherConfig::outdoor_sky().min_texture;  // 1
    lr.lr_max_difference_px = both.lr_max_difference_px = 1.0;
    StereoMatcher m_plain(g, plain), m_lr(g, lr), m_texture(g, texture), m_both(g, both);
    const int band = m_plain.unmatched_columns().left;
    const DepthImage d_plain = m_plain.compute(left, right), d_texture = m_texture.compute(left, right);
    const DepthImage d_lr = m_lr.compute(left, right), d_both = m_both.compute(left, right);
    const BadPixels p = bad_pixels(d_plain, truth, band), t = bad_pixels(d_texture, truth, band);
    const BadPixels l = bad_pixels(d_lr, truth, band), b = bad_pixels(d_both, truth, band);
    EXPECT_GT(m_lr.last_removed().left_right, 0) << folder;
    EXPECT_EQ(m_plain.last_removed().left_right, 0) << folder;
    EXPECT_EQ(m_plain.last_removed().weak_texture, 0) << folder;
    EXPECT_GT(m_texture.last_removed().weak_texture, 0) << folder;
    EXPECT_LT(l.bad_share(), p.bad_share()) << folder;
    EXPECT_LT(l.bad, p.bad) << folder;
    EXPECT_GT(p.bad - l.bad, p.good - l.good) << folder << ": the check removed more good matches than bad ones";
    EXPECT_LE(t.valid, p.valid) << folder;

    std::printf(
        "[ confidence ] %s: matcher %.2f %% (%ld / %ld) -> texture %.2f %% (%ld) | lr %.2f %% (%ld) | both %.2f %% "
        "(%ld); "
        "good removed: texture %ld, lr %ld, both %ld\n",
        folder, 100 * p.bad_share(), p.valid, p.with_truth, 100 * t.bad_share(), t.valid, 100 * l.bad_share(), l.valid,
        100 * b.bad_share(), b.valid, p.good - t.good, p.good - l.good, p.good - b.good);

    // Cleaned: the paper's settings (no check, the paper's sky rule), the defaults (no check,
    // the edge-bounded rule), the defaults with the LR check, and the outdoor start (texture
    // check, edge-bounded rule).
    SkyDetectorConfig paper_sky;
    paper_sky.rule = SkyRule::kPaper;
    const DepthImage c_paper = cleaned(d_plain, left, paper_sky);
    const DepthImage c_default = cleaned(d_plain, left, SkyDetectorConfig{});
    const DepthImage c_lr = cleaned(d_lr, left, SkyDetectorConfig{});
    const DepthImage c_outdoor = cleaned(d_texture, left, SkyDetectorConfig{});
    const BadPixels cp = bad_pixels(c_paper, truth, band), cd = bad_pixels(c_default, truth, band);
    const BadPixels cl = bad_pixels(c_lr, truth, band), co = bad_pixels(c_outdoor, truth, band);
    const long sky_paper = sky_on_surfaces(c_paper, truth, band), sky_default = sky_on_surfaces(c_default, truth, band);
    const long sky_lr = sky_on_surfaces(c_lr, truth, band), sky_outdoor = sky_on_surfaces(c_outdoor, truth, band);
    // The edge-bounded rule turns less true surface into sky than the paper's, and the wrong
    // share of the cleaned depth is no larger for it; the LR check lowers it further.
    EXPECT_LT(sky_default, sky_paper) << folder;
    EXPECT_LE(cd.bad_share(), cp.bad_share()) << folder;
    EXPECT_LT(cl.bad_share(), cd.bad_share()) << folder;
    std::printf(
        "[ confidence ] %s: cleaned (kept; sky on true surfaces): paper settings %.2f %% (%ld; %ld) -> defaults %.2f "
        "%% "
        "(%ld; %ld) -> defaults + lr %.2f %% (%ld; %ld); outdoor start (texture 1) %.2f %% (%ld; %ld)\n",
        folder, 100 * cp.bad_share(), cp.valid, sky_paper, 100 * cd.bad_share(), cd.valid, sky_default,
        100 * cl.bad_share(), cl.valid, sky_lr, 100 * co.bad_share(), co.valid, sky_outdoor);
  }
}

}  // namespace

TEST(StereoMatcherConfig, DerivesDisparitiesBlockAndPenalties) {
  const StereoGeometry g = StereoGeometry::from_fov(640, 480, 64.0 * 3.14159265358979 / 180.0, 0.30);
  const StereoMatcherConfig by_width = StereoMatcherConfig{}.resolved(g);
  EXPECT_EQ(by_width.num_disparities, 80);  // 640 / 8
  EXPECT_EQ(by_width.block_size, 5);
  EXPECT_EQ(by_width.p1, 8 * 25);
  EXPECT_EQ(by_width.p2, 32 * 25);
  StereoMatcherConfig near;
  near.nearest_distance_m = 2.0;  // b·f / Z = 0.3 · 512.1 / 2 = 76.8 px → 80
  EXPECT_EQ(near.resolved(g).num_disparities, 80);
  near.nearest_distance_m = 1.0;  // 153.6 px → 160
  EXPECT_EQ(near.resolved(g).num_disparities, 160);
  StereoMatcherConfig odd;
  odd.block_size = 4;
  expect_error([&] { odd.resolved(g); }, {"block_size", "odd"});
  StereoMatcherConfig not16;
  not16.num_disparities = 50;
  expect_error([&] { not16.validate(); }, {"num_disparities", "multiple of 16"});
}

// With doffs ≠ 0 a match at δ = 0 is a finite depth, which d = 0 (infinitely far) would hide:
// the matcher writes d = 1 there; with doffs = 0 it keeps d = 0.
TEST(StereoMatcher, ZeroDisparityStaysAnObstacleWhenDoffsIsNonZero) {
  const cv::Mat left = test::read_image("middlebury2014-motorcycle/left.png");
  // A pair whose right image equals the left: every textured match is at δ = 0.
  StereoGeometry g = read_middlebury_calibration(test::data_path("middlebury2014-motorcycle/calib.txt"));
  StereoMatcherConfig c;
  c.num_disparities = 16;
  StereoMatcher with_doffs(g, c);
  const DepthImage a = with_doffs.compute(left, left);
  EXPECT_EQ(count_value(a, 0), 0);
  EXPECT_GT(count_value(a, 1), a.width() * a.height() / 4);
  const double doffs = g.doffs_px;
  g.doffs_px = 0.0;
  StereoMatcher without(g, c);
  const DepthImage b = without.compute(left, left);
  EXPECT_GT(count_value(b, 0), b.width() * b.height() / 4);
  EXPECT_EQ(count_value(a, 1), count_value(b, 0) + count_value(b, 1));
  // One rule: DepthImage::from_matcher with the geometry's doffs turns the doffs-free output
  // into exactly what compute() gives with doffs, and leaves its input as it was.
  const cv::Mat b_before = b.mat().clone();
  const DepthImage converted = DepthImage::from_matcher(b.mat(), 0, doffs);
  EXPECT_EQ(cv::norm(converted.mat(), a.mat(), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(b.mat(), b_before, cv::NORM_INF), 0.0);
  EXPECT_NE(converted.mat().data, b.mat().data);
}

// A sequence of raw pairs with an OpenCV stereo calibration is rectified before matching: each
// frame equals rectify + match done by hand.
TEST(ImagePairSequence, RectifiesRawPairsWithTheCalibration) {
  const fs::path dir = fs::temp_directory_path() / ("depthavoid_test_sequence_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "left");
  fs::create_directories(dir / "right");
  cv::Mat left = test::read_image("middlebury2014-motorcycle/left.png");
  cv::Mat right = test::read_image("middlebury2014-motorcycle/right.png");
  cv::resize(left, left, {320, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(right, right, {320, 240}, 0, 0, cv::INTER_AREA);
  for (int i = 0; i < 2; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%04d.png", i);
    cv::imwrite((dir / "left" / name).string(), left);
    cv::imwrite((dir / "right" / name).string(), right);
  }
  // Two cameras f = 430 px, 0.19 m apart, the right one turned by 1° about y.
  const fs::path calib = dir / "stereo.yaml";
  {
    cv::FileStorage fs(calib.string(), cv::FileStorage::WRITE);
    const cv::Mat M = (cv::Mat_<double>(3, 3) << 430, 0, 160, 0, 430, 120, 0, 0, 1);
    const cv::Mat D = cv::Mat::zeros(1, 5, CV_64F);
    cv::Mat R;
    cv::Rodrigues(cv::Vec3d(0, 0.0175, 0), R);
    const cv::Mat T = (cv::Mat_<double>(3, 1) << -0.19, 0, 0);
    fs << "M1" << M << "D1" << D << "M2" << M << "D2" << D << "R" << R << "T" << T << "image_width" << 320
       << "image_height" << 240;
  }
  const Calibration c = load_calibration(calib.string(), {320, 240});
  ASSERT_TRUE(c.rectifier.has_value());
  ImagePairSequence sequence(dir.string(), c.geometry, {}, 10.0, c.rectifier);
  ASSERT_EQ(sequence.size(), 2u);
  StereoFrame frame;
  ASSERT_TRUE(sequence.next(frame));
  cv::Mat l, r;
  c.rectifier->rectify(left, right, l, r);
  StereoMatcher matcher(c.geometry);
  const DepthImage expected = matcher.compute(l, r);
  EXPECT_EQ(cv::norm(frame.depth.mat(), expected.mat(), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(frame.left, l, cv::NORM_INF), 0.0);
  // Without the rectifier the frames differ: the maps were really applied.
  ImagePairSequence raw(dir.string(), c.geometry);
  StereoFrame unrectified;
  ASSERT_TRUE(raw.next(unrectified));
  EXPECT_GT(cv::norm(unrectified.left, l, cv::NORM_L1), 0.0);
  fs::remove_all(dir);
}

// The blind columns the matcher reports (for AvoiderConfig::unseen_left/right_columns) hold no
// match in its output, and the first column after them does hold matches: SGBM and BM on a
// real pair at two sizes.
// with_matcher: each side the larger of the config's blind columns and the matcher's, the larger
// of the two disparity uncertainties; nothing else of the config changes.
TEST(StereoMatcher, WithMatcherKeepsTheLargerBandPerSideAndTheLargerSigma) {
  const StereoGeometry g = StereoGeometry::from_fov(320, 240, 1.0, 0.16);
  for (const MatcherAlgorithm algorithm : {MatcherAlgorithm::kSGBM, MatcherAlgorithm::kBM}) {
    StereoMatcherConfig mc;
    mc.algorithm = algorithm;
    mc.disparity_sigma_px = 0.5;
    const StereoMatcher m(g, mc);
    const StereoMatcher::UnmatchedColumns band = m.unmatched_columns();
    ASSERT_GT(band.left, 1);
    depthavoid::AvoiderConfig c;
    c.unseen_columns.left = band.left - 1;    // narrower than the matcher's: widened
    c.unseen_columns.right = band.right + 7;  // wider: kept
    c.corridor.decision_distance_m = 17.0;
    const depthavoid::AvoiderConfig out = depthavoid::with_matcher(c, m);
    EXPECT_EQ(out.unseen_columns.left, band.left);
    EXPECT_EQ(out.unseen_columns.right, band.right + 7);
    EXPECT_EQ(out.corridor.decision_distance_m, 17.0);
    EXPECT_EQ(out.corridor.disparity_sigma_px, mc.disparity_sigma_px);  // the config's 0: the matcher's
    EXPECT_EQ(c.unseen_columns.left, band.left - 1);                    // the argument is a copy
    c.corridor.disparity_sigma_px = 2.0;                                // larger than the matcher's: kept
    EXPECT_EQ(depthavoid::with_matcher(c, m).corridor.disparity_sigma_px, 2.0);
  }
}

// The matcher's range: its largest disparity, min_disparity + num_disparities − 1, replaces the
// config's (a fact of the matcher, not a bound to widen).
TEST(StereoMatcher, WithMatcherGivesTheMatchersLargestDisparity) {
  const StereoGeometry g = StereoGeometry::from_fov(320, 240, 1.0, 0.16);
  StereoMatcherConfig mc;
  mc.num_disparities = 64;
  mc.min_disparity = 2;
  const StereoMatcher m(g, mc);
  depthavoid::AvoiderConfig c;
  EXPECT_EQ(depthavoid::with_matcher(c, m).stages.unmatched.max_disparity_px, 65.0);
  c.stages.unmatched.max_disparity_px = 200.0;
  EXPECT_EQ(depthavoid::with_matcher(c, m).stages.unmatched.max_disparity_px, 65.0);
}

TEST(StereoMatcher, UnmatchedColumnsAreTheColumnsWithoutMatches) {
  const cv::Mat left_full = test::read_image("middlebury2003-cones/left.png");
  const cv::Mat right_full = test::read_image("middlebury2003-cones/right.png");
  for (const cv::Size size : {cv::Size(320, 240), cv::Size(450, 375)}) {
    cv::Mat left, right;
    cv::resize(left_full, left, size, 0, 0, cv::INTER_AREA);
    cv::resize(right_full, right, size, 0, 0, cv::INTER_AREA);
    const StereoGeometry g = StereoGeometry::from_fov(size.width, size.height, 1.0, 0.16);
    for (const MatcherAlgorithm algorithm : {MatcherAlgorithm::kSGBM, MatcherAlgorithm::kBM}) {
      StereoMatcherConfig c;
      c.algorithm = algorithm;
      StereoMatcher m(g, c);
      const DepthImage d = m.compute(left, right);
      const StereoMatcher::UnmatchedColumns band = m.unmatched_columns();
      SCOPED_TRACE(std::string(algorithm == MatcherAlgorithm::kBM ? "BM " : "SGBM ") + std::to_string(size.width));
      const StereoMatcherConfig& rc = m.config();
      EXPECT_EQ(band.left, rc.num_disparities + rc.min_disparity +
                               (algorithm == MatcherAlgorithm::kBM ? rc.block_size / 2 - 1 : 0));
      auto valid_in_column = [&](int x) {
        int n = 0;
        for (int y = 0; y < d.height(); ++y) n += d.at(x, y) >= 0;
        return n;
      };
      for (int x = 0; x < band.left; ++x) ASSERT_EQ(valid_in_column(x), 0) << "column " << x << " of " << band.left;
      for (int x = d.width() - band.right; x < d.width(); ++x) ASSERT_EQ(valid_in_column(x), 0) << "column " << x;
      // Right after the band the matches begin (a few columns in, most rows have one).
      EXPECT_GT(valid_in_column(band.left), 0);
      EXPECT_GT(valid_in_column(d.width() - 1 - band.right), 0);
      EXPECT_GT(valid_in_column(band.left + 3), d.height() / 4);
    }
  }
}

// The texture check invalidates matches in flat regions (a clear sky) and keeps them where the
// left image has texture; the block mean is computed here by hand.
TEST(StereoMatcher, WeakTextureBecomesInvalid) {
  cv::Mat left(60, 80, CV_8UC1, cv::Scalar(220));  // flat bright top half: "sky"
  cv::RNG rng(5);
  cv::Mat textured(30, 80, CV_8UC1);
  rng.fill(textured, cv::RNG::UNIFORM, 0, 256);
  textured.copyTo(left(cv::Rect(0, 30, 80, 30)));
  DepthImage depth(80, 60, 40);  // every pixel "matched" at 2.5 px
  const int window = 5;
  const double min_texture = 2.0;
  DepthImage expected = depth.clone();
  int expected_count = 0;
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) {
      double sum = 0;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const int yy = std::clamp(y + dy, 0, 59), xx = std::clamp(x + dx, 0, 79);
          if (xx == 0 || xx == 79) continue;  // the gradient is 0 in the first and last column
          sum += 0.5 * std::abs(int(left.at<std::uint8_t>(yy, xx + 1)) - int(left.at<std::uint8_t>(yy, xx - 1)));
        }
      if (sum / 25.0 < min_texture) {
        expected.at(x, y) = DepthImage::kInvalid;
        ++expected_count;
      }
    }
  const int count = invalidate_weak_texture(depth, left, window, min_texture);
  EXPECT_EQ(count, expected_count);
  EXPECT_GT(count, 80 * 25);  // the flat half, less the rows next to the texture
  EXPECT_LT(count, 80 * 30 + 1);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) ASSERT_EQ(depth.at(x, y), expected.at(x, y)) << x << ", " << y;
  // Bad input.
  expect_error([&] { invalidate_weak_texture(depth, left, 4, 1.0); }, {"window", "odd"});
  expect_error([&] { invalidate_weak_texture(depth, left(cv::Rect(0, 0, 40, 60)), 5, 1.0); }, {"left image"});
  expect_error([&] { invalidate_weak_texture(depth, left, 5, -1.0); }, {"min_texture"});
  StereoMatcherConfig c;
  c.min_texture = 300;
  expect_error([&] { c.validate(); }, {"min_texture", "300"});
  // Through StereoMatcher::compute: the right image is the left one shifted by 4 px; with the
  // check on, nothing in the flat top half (away from the texture) keeps a match.
  cv::Mat right(60, 80, CV_8UC1, cv::Scalar(220));
  left(cv::Rect(4, 0, 76, 60)).copyTo(right(cv::Rect(0, 0, 76, 60)));
  const StereoGeometry g = StereoGeometry::from_fov(80, 60, 1.0, 0.1);
  StereoMatcherConfig off;
  off.num_disparities = 16;
  off.block_size = 5;
  StereoMatcherConfig on = off;
  on.min_texture = min_texture;
  const DepthImage plain = StereoMatcher(g, off).compute(left, right);
  StereoMatcher on_matcher(g, on);
  const DepthImage checked = on_matcher.compute(left, right);
  // What compute() reports it removed is what it removed (the texture check only).
  EXPECT_EQ(on_matcher.last_removed().weak_texture,
            cv::countNonZero(plain.mat() >= 0) - cv::countNonZero(checked.mat() >= 0));
  EXPECT_GT(on_matcher.last_removed().weak_texture, 0);
  EXPECT_EQ(on_matcher.last_removed().left_right, 0);
  int flat_valid_plain = 0, flat_valid_checked = 0;
  for (int y = 0; y < 24; ++y)
    for (int x = 20; x < 76; ++x) {
      flat_valid_plain += plain.at(x, y) >= 0;
      flat_valid_checked += checked.at(x, y) >= 0;
    }
  EXPECT_EQ(flat_valid_checked, 0);
  // Where the texture is, the check keeps what the plain matcher found.
  for (int y = 36; y < 60; ++y)
    for (int x = 20; x < 76; ++x)
      if (plain.at(x, y) >= 0) {
        ASSERT_EQ(checked.at(x, y), plain.at(x, y)) << x << ", " << y;
      }
  std::cout << "[ texture ] flat region: " << flat_valid_plain << " matches without the check, 0 with it\n";
}
