// DisparityPyramid (paper §4.2) against a direct block maximum of the padded depth image.

#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::DepthImage;
using depthavoid::DisparityPyramid;
using Rng = std::mt19937_64;

int uniform(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
bool chance(Rng& rng, double p) { return std::bernoulli_distribution(p)(rng); }

/// Level-k cell (i, j) directly: the maximum over the level-0 pixels x in [i·2^k, i·2^k + 2^k − 1],
/// y likewise, of the depth image padded with −16 (a pixel outside the image counts as −16).
std::int16_t reference_cell(const cv::Mat& depth, int k, int i, int j) {
  const long long unit = 1LL << k;
  int best = INT_MIN;
  for (long long y = j * unit; y < (j + 1) * unit; ++y) {
    for (long long x = i * unit; x < (i + 1) * unit; ++x) {
      const int v = (x < depth.cols && y < depth.rows)
                        ? depth.at<std::int16_t>(static_cast<int>(y), static_cast<int>(x))
                        : DepthImage::kInvalid;
      best = std::max(best, v);
    }
  }
  return static_cast<std::int16_t>(best);
}

int padded(int size, int top_level) {
  const long long unit = 1LL << top_level;
  return static_cast<int>((size + unit - 1) / unit * unit);
}

/// max_value() against the image maximum; kept apart from the level checks so that a mismatch
/// there does not hide the level results. Returns "" when equal.
std::string max_value_mismatch(const DisparityPyramid& p, const cv::Mat& depth, const std::string& what) {
  double hi = 0;
  cv::minMaxLoc(depth, nullptr, &hi);
  if (static_cast<int>(p.max_value()) == static_cast<int>(hi)) return "";
  std::ostringstream out;
  out << what << ": max_value() = " << p.max_value() << " but the image max is " << hi;
  return out.str();
}

/// Tallies max_value() mismatches over many cases and reports them once.
struct MaxValueTally {
  int cases = 0;
  int mismatches = 0;
  std::string first;
  void add(const DisparityPyramid& p, const cv::Mat& depth, const std::string& what) {
    ++cases;
    const std::string m = max_value_mismatch(p, depth, what);
    if (m.empty()) return;
    if (mismatches++ == 0) first = m;
  }
  ~MaxValueTally() {
    EXPECT_EQ(mismatches, 0) << "max_value() differs from the image max in " << mismatches << " of " << cases
                             << " cases; first: " << first;
  }
};

/// Checks every level of `p` against the reference built from `depth` with `top_level`.
void check_pyramid(const DisparityPyramid& p, const cv::Mat& depth, int top_level, const std::string& what) {
  ASSERT_FALSE(p.empty()) << what;
  ASSERT_EQ(p.top_level(), top_level) << what;
  ASSERT_EQ(p.image_width(), depth.cols) << what;
  ASSERT_EQ(p.image_height(), depth.rows) << what;
  double hi = 0;
  cv::minMaxLoc(depth, nullptr, &hi);
  const int pw = padded(depth.cols, top_level);
  const int ph = padded(depth.rows, top_level);
  for (int k = 0; k <= top_level; ++k) {
    const cv::Mat& level = p.level(k);
    ASSERT_EQ(level.type(), CV_16SC1) << what << " level " << k;
    ASSERT_EQ(level.cols, pw >> k) << what << " level " << k;
    ASSERT_EQ(level.rows, ph >> k) << what << " level " << k;
    ASSERT_EQ(p.width(k), pw >> k) << what << " level " << k;
    ASSERT_EQ(p.height(k), ph >> k) << what << " level " << k;
    for (int j = 0; j < level.rows; ++j) {
      for (int i = 0; i < level.cols; ++i) {
        const std::int16_t want = reference_cell(depth, k, i, j);
        ASSERT_EQ(p.at(k, i, j), want) << what << " level " << k << " cell (" << i << ", " << j << ")";
        ASSERT_EQ(level.at<std::int16_t>(j, i), want) << what << " level " << k << " cell (" << i << ", " << j << ")";
      }
    }
  }
  // The top level's maximum is the image maximum unless only padding (−16) beats it.
  double top_hi = 0;
  cv::minMaxLoc(p.level(top_level), nullptr, &top_hi);
  const bool has_padding = pw != depth.cols || ph != depth.rows;
  ASSERT_EQ(static_cast<int>(top_hi), has_padding ? std::max(static_cast<int>(hi), -16) : static_cast<int>(hi)) << what;
}

cv::Size random_size(Rng& rng, int top_level) {
  const int unit = 1 << top_level;
  switch (uniform(rng, 0, 8)) {
    case 0: return {1, 1};
    case 1: return {uniform(rng, 1, 300), 1};
    case 2: return {1, uniform(rng, 1, 300)};
    case 3: return {unit * uniform(rng, 1, 4), unit * uniform(rng, 1, 3)};                       // multiples of 2^n
    case 4: return {unit * uniform(rng, 1, 3) + 1, std::max(1, unit * uniform(rng, 1, 3) - 1)};  // just off
    case 5: return {2 * uniform(rng, 0, 60) + 1, 2 * uniform(rng, 0, 40) + 1};                   // odd sizes
    default: return {uniform(rng, 1, 200), uniform(rng, 1, 150)};
  }
}

cv::Mat random_depth(Rng& rng, cv::Size size) {
  static const int kSpecial[] = {-32768, -32767, -1000, -17, -16, -16, -15, -1, 0, 0, 1, 16, 1000, 32766, 32767};
  cv::Mat d(size, CV_16SC1);
  const int kind = uniform(rng, 0, 5);
  if (kind == 0) {  // all very negative: padding (−16) wins wherever it exists
    d.setTo(chance(rng, 0.5) ? -32768 : -17);
    if (chance(rng, 0.5)) {
      for (int y = 0; y < d.rows; ++y)
        for (int x = 0; x < d.cols; ++x)
          d.at<std::int16_t>(y, x) = static_cast<std::int16_t>(uniform(rng, -32768, -17));
    }
  } else if (kind == 1) {  // constant
    d.setTo(kSpecial[uniform(rng, 0, static_cast<int>(std::size(kSpecial)) - 1)]);
  } else if (kind == 2) {  // full int16 range
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x < d.cols; ++x)
        d.at<std::int16_t>(y, x) = static_cast<std::int16_t>(uniform(rng, -32768, 32767));
  } else {  // mostly invalid / sky with sparse disparities, special values mixed in
    const double p_valid = std::vector<double>{0.01, 0.1, 0.5}[static_cast<size_t>(uniform(rng, 0, 2))];
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        int v;
        if (chance(rng, p_valid)) {
          v = uniform(rng, 1, 2000);
        } else if (chance(rng, 0.3)) {
          v = kSpecial[uniform(rng, 0, static_cast<int>(std::size(kSpecial)) - 1)];
        } else {
          v = chance(rng, 0.5) ? -16 : 0;
        }
        d.at<std::int16_t>(y, x) = static_cast<std::int16_t>(v);
      }
    }
  }
  return d;
}

TEST(DisparityPyramid, ReferenceSanity) {
  // 3x1 image, top level 1: padded to 4x2.
  const cv::Mat d = (cv::Mat_<std::int16_t>(1, 3) << -32768, 5, -17);
  EXPECT_EQ(reference_cell(d, 0, 0, 0), -32768);
  EXPECT_EQ(reference_cell(d, 0, 3, 0), -16);
  EXPECT_EQ(reference_cell(d, 1, 0, 0), 5);
  EXPECT_EQ(reference_cell(d, 1, 1, 0), -16);  // -17 and three padding pixels
  EXPECT_EQ(padded(3, 1), 4);
  EXPECT_EQ(padded(1, 0), 1);
  EXPECT_EQ(padded(129, 7), 256);
}

TEST(DisparityPyramid, HandWritten) {
  // 5x3, top level 2: padded to 8x4; level 1 is 4x2, level 2 is 2x1.
  const cv::Mat d = (cv::Mat_<std::int16_t>(3, 5) << -16, 0, -16, -16, 3,  //
                     -16, -16, -16, -16, -16,                              //
                     7, -32768, 0, 9, -20);
  const DisparityPyramid p(DepthImage(d), 2);
  ASSERT_EQ(p.width(1), 4);
  ASSERT_EQ(p.height(1), 2);
  ASSERT_EQ(p.width(2), 2);
  ASSERT_EQ(p.height(2), 1);
  EXPECT_EQ(p.at(1, 0, 0), 0);    // {-16, 0, -16, -16}: sky beats invalid
  EXPECT_EQ(p.at(1, 1, 0), -16);  // all invalid
  EXPECT_EQ(p.at(1, 2, 0), 3);
  EXPECT_EQ(p.at(1, 3, 0), -16);  // padding only
  EXPECT_EQ(p.at(1, 0, 1), 7);
  EXPECT_EQ(p.at(1, 1, 1), 9);
  EXPECT_EQ(p.at(1, 2, 1), -16);  // -20 and padding
  EXPECT_EQ(p.at(2, 0, 0), 9);
  EXPECT_EQ(p.at(2, 1, 0), 3);
  EXPECT_EQ(p.max_value(), 9);
  EXPECT_EQ(p.level(0).at<std::int16_t>(2, 4), -20);  // level 0 keeps the image's own values
  EXPECT_EQ(p.level(0).at<std::int16_t>(3, 7), -16);
}

TEST(DisparityPyramid, EveryLevelEqualsBlockMaximumRandom) {
  Rng rng = depthavoid::test::rng(301);
  const int cases = depthavoid::test::case_count(400);
  MaxValueTally tally;
  for (int c = 0; c < cases; ++c) {
    const int top_level = c % 8;  // every top level 0..7 equally often
    const cv::Size size = random_size(rng, top_level);
    const cv::Mat d = random_depth(rng, size);
    std::ostringstream what;
    what << "case " << c << ": " << size << " top level " << top_level;
    const DisparityPyramid p(DepthImage(d.clone()), top_level);
    check_pyramid(p, d, top_level, what.str());
    if (HasFatalFailure()) return;
    tally.add(p, d, what.str());
  }
}

TEST(DisparityPyramid, RoiViewIsRead) {
  // A depth image that is a view into a larger one (row stride larger than its width).
  Rng rng = depthavoid::test::rng(302);
  MaxValueTally tally;
  for (int c = 0; c < 30; ++c) {
    const cv::Mat parent = random_depth(rng, {120, 90});
    const cv::Rect roi(uniform(rng, 0, 50), uniform(rng, 0, 40), uniform(rng, 1, 70), uniform(rng, 1, 50));
    const int top_level = uniform(rng, 0, 7);
    const DisparityPyramid p(DepthImage(parent(roi)), top_level);
    check_pyramid(p, parent(roi).clone(), top_level, "roi");
    if (HasFatalFailure()) return;
    tally.add(p, parent(roi).clone(), "roi");
  }
}

TEST(DisparityPyramid, MaxValueIsImageMaximum) {
  const struct {
    cv::Mat d;
    int want;
  } cases[] = {
      {cv::Mat(4, 4, CV_16SC1, cv::Scalar(0)), 0},
      {cv::Mat(3, 5, CV_16SC1, cv::Scalar(-16)), -16},
      {cv::Mat(1, 1, CV_16SC1, cv::Scalar(32767)), 32767},
      {(cv::Mat_<std::int16_t>(2, 3) << -16, 0, 31, 30, -1, 0), 31},
      // All invalid but below −16: the largest d of the image is −17 / −32768, the padding
      // does not belong to the image.
      {cv::Mat(3, 3, CV_16SC1, cv::Scalar(-17)), -17},
      {cv::Mat(4, 4, CV_16SC1, cv::Scalar(-32768)), -32768},
  };
  for (const auto& c : cases) {
    for (int top_level : {0, 2}) {
      const DisparityPyramid p(DepthImage(c.d), top_level);
      EXPECT_EQ(p.max_value(), c.want) << c.d.size() << " top level " << top_level;
    }
  }
}

TEST(DisparityPyramid, RebuildForOtherSizesAndLevelCounts) {
  Rng rng = depthavoid::test::rng(303);
  DisparityPyramid p;
  EXPECT_TRUE(p.empty());
  MaxValueTally tally;
  const struct {
    cv::Size size;
    int top_level;
  } steps[] = {
      {{160, 120}, 5}, {{13, 9}, 2},  {{1, 1}, 0},     {{320, 240}, 7}, {{320, 240}, 7}, {{300, 1}, 3},
      {{64, 64}, 6},   {{5, 200}, 1}, {{640, 480}, 4}, {{7, 7}, 7},     {{160, 120}, 5}, {{2, 3}, 9},
  };
  for (int round = 0; round < 3; ++round) {
    for (const auto& s : steps) {
      const cv::Mat d = random_depth(rng, s.size);
      p.build(DepthImage(d.clone()), s.top_level);
      std::ostringstream what;
      what << "round " << round << " rebuild " << s.size << " top level " << s.top_level;
      check_pyramid(p, d, s.top_level, what.str());
      if (HasFatalFailure()) return;
      tally.add(p, d, what.str());
    }
  }
}

TEST(DisparityPyramid, RebuildAtSameSizeKeepsBuffers) {
  Rng rng = depthavoid::test::rng(304);
  const cv::Size size(97, 55);
  DisparityPyramid p(DepthImage(random_depth(rng, size)), 4);
  MaxValueTally tally;
  std::vector<const void*> buffers;
  for (int k = 0; k <= 4; ++k) buffers.push_back(p.level(k).data);
  for (int frame = 0; frame < 5; ++frame) {
    const cv::Mat d = random_depth(rng, size);
    p.build(DepthImage(d.clone()), 4);
    check_pyramid(p, d, 4, "same size");
    tally.add(p, d, "same size");
    for (int k = 0; k <= 4; ++k) EXPECT_EQ(static_cast<const void*>(p.level(k).data), buffers[static_cast<size_t>(k)]);
  }
}

TEST(DisparityPyramid, SgbmOutput) {
  for (const char* folder : depthavoid::test::kPairs) {
    const DepthImage d = depthavoid::test::sgbm_of_pair(folder, {320, 240});
    for (int top_level : {0, 3, 5, 7}) {
      const DisparityPyramid p(d, top_level);
      check_pyramid(p, d.mat(), top_level, folder);
      EXPECT_EQ(max_value_mismatch(p, d.mat(), folder), "");
    }
  }
}

// ---- errors ------------------------------------------------------------------------------------

using depthavoid::test::error_message;
using depthavoid::test::expect_error_naming;

TEST(DisparityPyramid, BadInputThrows) {
  const DepthImage d(16, 8, 5);
  for (int bad : {-1, -100, 13, 31, 32, INT_MIN, INT_MAX}) {
    const std::string m = error_message([&] { DisparityPyramid p(d, bad); });
    expect_error_naming(m, "top_level");
    expect_error_naming(m, std::to_string(bad));
    DisparityPyramid p;
    expect_error_naming(error_message([&] { p.build(d, bad); }), "top_level");
  }
  EXPECT_NO_THROW(DisparityPyramid(d, 0));
  EXPECT_NO_THROW(DisparityPyramid(d, DisparityPyramid::kMaxTopLevel));
  const DepthImage empty;
  expect_error_naming(error_message([&] { DisparityPyramid p(empty, 2); }), "empty");
  DepthImage replaced(16, 8);
  replaced.mat() = cv::Mat(8, 16, CV_32FC1, cv::Scalar(1));
  expect_error_naming(error_message([&] { DisparityPyramid p(replaced, 2); }), "CV_16SC1");
  // A failed rebuild of a built pyramid: the error is reported (the old contents are not relied
  // on).
  DisparityPyramid built(d, 3);
  EXPECT_THROW(built.build(empty, 3), depthavoid::Error);
}

}  // namespace
