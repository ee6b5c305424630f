// remove_specks (paper §3.3.1, eq. 5) against an independent flood fill and cv::filterSpeckles.

#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::Connectivity;
using depthavoid::DepthImage;
using depthavoid::SpeckFilterWorkspace;

// This file holds remove_specks to the paper's rule (the flood fill, cv::filterSpeckles): its
// config with SpeckRule::kPaper. The obstacle-size rule is tested in test_clean_evidence.cpp.
struct SpeckFilterConfig : depthavoid::SpeckFilterConfig {
  SpeckFilterConfig() { rule = depthavoid::SpeckRule::kPaper; }
};

// ---- the reference: a plain stack flood fill, written from the definition ------------------

/// Segments the valid pixels (d >= 0) of `in`, 8- or 4-connected, joined when
/// |d1 - d2| < max_difference; every segment with fewer than min_segment_size pixels becomes -16.
/// Invalid pixels (any d < 0) are left as they are.
cv::Mat reference_remove_specks(const cv::Mat& in, int max_difference, int min_segment_size, bool eight_connected) {
  cv::Mat out = in.clone();
  const int w = in.cols;
  const int h = in.rows;
  std::vector<int> segment(static_cast<size_t>(w) * static_cast<size_t>(h), -1);
  std::vector<std::pair<int, int>> stack;
  std::vector<std::pair<int, int>> members;
  int next_segment = 0;
  for (int y0 = 0; y0 < h; ++y0) {
    for (int x0 = 0; x0 < w; ++x0) {
      const size_t i0 = static_cast<size_t>(y0) * static_cast<size_t>(w) + static_cast<size_t>(x0);
      if (in.at<std::int16_t>(y0, x0) < 0 || segment[i0] >= 0) continue;
      const int id = next_segment++;
      segment[i0] = id;
      stack.assign(1, {x0, y0});
      members.clear();
      while (!stack.empty()) {
        const auto [x, y] = stack.back();
        stack.pop_back();
        members.emplace_back(x, y);
        const int v = in.at<std::int16_t>(y, x);
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            if (dx == 0 && dy == 0) continue;
            if (!eight_connected && dx != 0 && dy != 0) continue;
            const int nx = x + dx;
            const int ny = y + dy;
            if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
            const int u = in.at<std::int16_t>(ny, nx);
            if (u < 0) continue;
            const size_t j = static_cast<size_t>(ny) * static_cast<size_t>(w) + static_cast<size_t>(nx);
            if (segment[j] >= 0) continue;
            if (std::abs(v - u) >= max_difference) continue;
            segment[j] = id;
            stack.emplace_back(nx, ny);
          }
        }
      }
      if (static_cast<long long>(members.size()) < static_cast<long long>(min_segment_size)) {
        for (const auto& [x, y] : members) out.at<std::int16_t>(y, x) = DepthImage::kInvalid;
      }
    }
  }
  return out;
}

int count_changed(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::compare(a, b, diff, cv::CMP_NE);
  return cv::countNonZero(diff);
}

bool mats_equal(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && count_changed(a, b) == 0;
}

/// First differing pixel, for failure messages.
std::string first_difference(const cv::Mat& got, const cv::Mat& want) {
  if (got.size() != want.size()) return "sizes differ";
  std::ostringstream out;
  for (int y = 0; y < got.rows; ++y) {
    for (int x = 0; x < got.cols; ++x) {
      if (got.at<std::int16_t>(y, x) != want.at<std::int16_t>(y, x)) {
        out << "first difference at (x=" << x << ", y=" << y << "): got " << got.at<std::int16_t>(y, x) << ", want "
            << want.at<std::int16_t>(y, x) << "; " << count_changed(got, want) << " pixels differ";
        return out.str();
      }
    }
  }
  return "equal";
}

// ---- random images ----------------------------------------------------------------------------

using Rng = std::mt19937_64;

int uniform(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
bool chance(Rng& rng, double p) { return std::bernoulli_distribution(p)(rng); }

std::int16_t to_d(int v) { return static_cast<std::int16_t>(std::clamp(v, -32768, 32767)); }

/// An invalid value: mostly -16, sometimes another negative (unless only_minus16).
std::int16_t random_invalid(Rng& rng, bool only_minus16) {
  if (only_minus16) return DepthImage::kInvalid;
  static const int kValues[] = {-16, -16, -16, -1, -2, -15, -17, -32, -32768, -1000};
  return to_d(kValues[uniform(rng, 0, static_cast<int>(std::size(kValues)) - 1)]);
}

cv::Size random_size(Rng& rng) {
  switch (uniform(rng, 0, 9)) {
    case 0: return {1, 1};
    case 1: return {uniform(rng, 1, 300), 1};
    case 2: return {1, uniform(rng, 1, 300)};
    case 3: return {uniform(rng, 1, 4), uniform(rng, 1, 4)};
    case 4: return {uniform(rng, 40, 160), uniform(rng, 30, 120)};
    default: return {uniform(rng, 2, 64), uniform(rng, 2, 64)};
  }
}

/// Random depth image: all invalid, all equal, random noise or piecewise-constant blobs.
cv::Mat random_depth(Rng& rng, cv::Size size, bool only_minus16) {
  cv::Mat m(size, CV_16SC1);
  const int kind = uniform(rng, 0, 9);
  auto fill_invalid_sprinkle = [&](double p) {
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x)
        if (chance(rng, p)) m.at<std::int16_t>(y, x) = random_invalid(rng, only_minus16);
  };
  if (kind == 0) {  // all invalid
    if (chance(rng, 0.5)) {
      m.setTo(random_invalid(rng, only_minus16));
    } else {
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x) m.at<std::int16_t>(y, x) = random_invalid(rng, only_minus16);
    }
  } else if (kind == 1) {  // all equal, valid
    static const int kValues[] = {0, 0, 1, 16, 500, 32767};
    m.setTo(to_d(kValues[uniform(rng, 0, 5)]));
    if (chance(rng, 0.3)) fill_invalid_sprinkle(0.05);
  } else if (kind <= 3) {  // random noise
    const int lo = chance(rng, 0.3) ? 0 : uniform(rng, 0, 1000);
    const int span = std::vector<int>{2, 8, 32, 100, 400, 32767}[static_cast<size_t>(uniform(rng, 0, 5))];
    const double p_invalid = std::vector<double>{0.0, 0.1, 0.3, 0.6}[static_cast<size_t>(uniform(rng, 0, 3))];
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x)
        m.at<std::int16_t>(y, x) =
            chance(rng, p_invalid) ? random_invalid(rng, only_minus16) : to_d(lo + uniform(rng, 0, span));
  } else {  // piecewise-constant blobs over a background
    const bool invalid_background = chance(rng, 0.3);
    const std::int16_t background = invalid_background ? random_invalid(rng, only_minus16) : to_d(uniform(rng, 0, 200));
    m.setTo(background);
    if (!invalid_background && chance(rng, 0.5)) {  // slowly varying background
      const int gx = uniform(rng, -3, 3);
      const int gy = uniform(rng, -3, 3);
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x) m.at<std::int16_t>(y, x) = to_d(std::max(0, background + gx * x + gy * y));
    }
    const int blobs = uniform(rng, 1, 25);
    for (int b = 0; b < blobs; ++b) {
      const int cx = uniform(rng, 0, m.cols - 1);
      const int cy = uniform(rng, 0, m.rows - 1);
      const int rx = uniform(rng, 0, std::max(1, m.cols / 3));
      const int ry = uniform(rng, 0, std::max(1, m.rows / 3));
      const bool disc = chance(rng, 0.5);
      const bool blob_invalid = chance(rng, 0.2);
      const std::int16_t value =
          blob_invalid ? random_invalid(rng, only_minus16) : to_d(uniform(rng, 0, 600) * (chance(rng, 0.1) ? 50 : 1));
      const int slope_x = chance(rng, 0.5) ? uniform(rng, -4, 4) : 0;
      const int slope_y = chance(rng, 0.5) ? uniform(rng, -4, 4) : 0;
      for (int y = std::max(0, cy - ry); y <= std::min(m.rows - 1, cy + ry); ++y) {
        for (int x = std::max(0, cx - rx); x <= std::min(m.cols - 1, cx + rx); ++x) {
          if (disc) {
            const double ex = rx > 0 ? static_cast<double>(x - cx) / rx : 0.0;
            const double ey = ry > 0 ? static_cast<double>(y - cy) / ry : 0.0;
            if (ex * ex + ey * ey > 1.0) continue;
          }
          m.at<std::int16_t>(y, x) =
              blob_invalid ? value : to_d(std::max(0, value + slope_x * (x - cx) + slope_y * (y - cy)));
        }
      }
    }
    if (chance(rng, 0.5)) {  // small specks of noise
      const double p = std::vector<double>{0.01, 0.05, 0.2}[static_cast<size_t>(uniform(rng, 0, 2))];
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x)
          if (chance(rng, p)) {
            m.at<std::int16_t>(y, x) =
                chance(rng, 0.3) ? random_invalid(rng, only_minus16) : to_d(uniform(rng, 0, 2000));
          }
    }
  }
  return m;
}

SpeckFilterConfig random_config(Rng& rng, Connectivity connectivity) {
  SpeckFilterConfig c;
  c.connectivity = connectivity;
  c.max_difference =
      chance(rng, 0.1) ? std::vector<int>{0, 1, 32768}[static_cast<size_t>(uniform(rng, 0, 2))] : uniform(rng, 0, 100);
  c.min_segment_size = chance(rng, 0.1) ? std::vector<int>{0, 1, 2, 1 << 28}[static_cast<size_t>(uniform(rng, 0, 3))]
                                        : uniform(rng, 0, 200);
  return c;
}

std::string describe(const cv::Mat& m, const SpeckFilterConfig& c, int case_index) {
  std::ostringstream out;
  out << "case " << case_index << ": " << m.cols << "x" << m.rows << ", max_difference " << c.max_difference
      << ", min_segment_size " << c.min_segment_size << ", connectivity " << static_cast<int>(c.connectivity);
  return out.str();
}

void check_against_reference(Connectivity connectivity, std::uint64_t salt, int cases) {
  Rng rng = depthavoid::test::rng(salt);
  SpeckFilterWorkspace shared_workspace;  // also exercises reuse over many sizes
  for (int i = 0; i < cases; ++i) {
    const cv::Mat input = random_depth(rng, random_size(rng), false);
    const SpeckFilterConfig config = random_config(rng, connectivity);
    const cv::Mat want = reference_remove_specks(input, config.max_difference, config.min_segment_size,
                                                 connectivity == Connectivity::kEight);
    DepthImage depth(input.clone());
    const int removed = chance(rng, 0.5) ? depthavoid::remove_specks(depth, config, shared_workspace)
                                         : depthavoid::remove_specks(depth, config);
    ASSERT_TRUE(mats_equal(depth.mat(), want))
        << describe(input, config, i) << ": " << first_difference(depth.mat(), want);
    ASSERT_EQ(removed, count_changed(input, depth.mat())) << describe(input, config, i);
  }
}

// ---- flood-fill reference ----------------------------------------------------------------------

TEST(SpeckFilter, ReferenceSanity) {
  //   0   0   9 -16
  // -16   5   5   0
  cv::Mat in = (cv::Mat_<std::int16_t>(2, 4) << 0, 0, 9, -16,  //
                -16, 5, 5, 0);
  // max_difference 3, 8-connected: segments {(0,0),(1,0)}, {(2,0)}, {(1,1),(2,1)}, {(3,1)}; the
  // pixel (3,1) = 0 touches (2,0) = 9 and (2,1) = 5, both differ by >= 3, so it is alone.
  cv::Mat out = reference_remove_specks(in, 3, 2, true);
  cv::Mat want = (cv::Mat_<std::int16_t>(2, 4) << 0, 0, -16, -16,  //
                  -16, 5, 5, -16);
  EXPECT_TRUE(mats_equal(out, want)) << first_difference(out, want);
  // 8-connectivity joins diagonal neighbours, 4-connectivity does not.
  cv::Mat diag = (cv::Mat_<std::int16_t>(2, 2) << 7, -16, -16, 7);
  EXPECT_TRUE(mats_equal(reference_remove_specks(diag, 1, 2, true), diag));
  EXPECT_EQ(cv::countNonZero(reference_remove_specks(diag, 1, 2, false) == -16), 4);
}

TEST(SpeckFilter, EightConnectedEqualsFloodFill) {
  check_against_reference(Connectivity::kEight, 101, depthavoid::test::case_count(1000));
}

TEST(SpeckFilter, FourConnectedEqualsFloodFill) {
  check_against_reference(Connectivity::kFour, 102, depthavoid::test::case_count(1000));
}

TEST(SpeckFilter, HandWrittenCases) {
  // A diagonal chain is one segment with 8-connectivity and single pixels with 4.
  cv::Mat chain = (cv::Mat_<std::int16_t>(3, 3) << 50, -16, -16,  //
                   -16, 51, -16,                                  //
                   -16, -16, 52);
  {
    DepthImage d(chain.clone());
    SpeckFilterConfig c;
    c.max_difference = 2;
    c.min_segment_size = 3;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 0);
    EXPECT_TRUE(mats_equal(d.mat(), chain));
    c.connectivity = Connectivity::kFour;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 3);
    EXPECT_EQ(cv::countNonZero(d.mat() == -16), 9);
  }
  // |d1 - d2| < max_difference is strict: a difference equal to max_difference separates.
  {
    cv::Mat row = (cv::Mat_<std::int16_t>(1, 2) << 10, 14);
    DepthImage d(row.clone());
    SpeckFilterConfig c;
    c.max_difference = 4;
    c.min_segment_size = 2;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 2);
    DepthImage e(row.clone());
    c.max_difference = 5;
    EXPECT_EQ(depthavoid::remove_specks(e, c), 0);
  }
  // Other negative values are invalid, never joined and never rewritten; 0 is valid.
  {
    cv::Mat m = (cv::Mat_<std::int16_t>(1, 5) << -32768, 0, -1, 0, -16);
    DepthImage d(m.clone());
    SpeckFilterConfig c;
    c.max_difference = 100;
    c.min_segment_size = 2;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 2);
    cv::Mat want = (cv::Mat_<std::int16_t>(1, 5) << -32768, -16, -1, -16, -16);
    EXPECT_TRUE(mats_equal(d.mat(), want)) << first_difference(d.mat(), want);
  }
  // min_segment_size 0 keeps everything; max_difference 0 makes every pixel its own segment.
  {
    cv::Mat m(5, 7, CV_16SC1, cv::Scalar(3));
    DepthImage d(m.clone());
    SpeckFilterConfig c;
    c.max_difference = 0;
    c.min_segment_size = 0;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 0);
    c.min_segment_size = 1;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 0);
    c.min_segment_size = 2;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 35);
  }
  // A U shape whose two arms meet only at the bottom: the label merge must join them.
  {
    cv::Mat u = (cv::Mat_<std::int16_t>(3, 5) << 5, -16, 5, -16, 5,  //
                 5, -16, 5, -16, 5,                                  //
                 5, 5, 5, 5, 5);
    DepthImage d(u.clone());
    SpeckFilterConfig c;
    c.max_difference = 1;
    c.min_segment_size = 11;
    c.connectivity = Connectivity::kFour;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 0);
    c.min_segment_size = 12;
    EXPECT_EQ(depthavoid::remove_specks(d, c), 11);
  }
}

// ---- cv::filterSpeckles
// --------------------------------------------------------------------------

/// Returns the number of pixels both removed (-1 after a failure).
int expect_equals_filter_speckles(const cv::Mat& input, int k, int s, const std::string& what) {
  cv::Mat want = input.clone();
  cv::filterSpeckles(want, -16, s, k);
  SpeckFilterConfig config;
  config.connectivity = Connectivity::kFour;
  config.max_difference = k + 1;
  config.min_segment_size = s + 1;
  DepthImage depth(input.clone());
  const int removed = depthavoid::remove_specks(depth, config);
  EXPECT_TRUE(mats_equal(depth.mat(), want))
      << what << " k=" << k << " s=" << s << ": " << first_difference(depth.mat(), want);
  EXPECT_EQ(removed, count_changed(input, want)) << what << " k=" << k << " s=" << s;
  return ::testing::Test::HasFailure() ? -1 : removed;
}

TEST(SpeckFilter, FourConnectedEqualsCvFilterSpecklesRandom) {
  Rng rng = depthavoid::test::rng(103);
  const int cases = depthavoid::test::case_count(400);
  for (int i = 0; i < cases; ++i) {
    const cv::Mat input = random_depth(rng, random_size(rng), true);
    const int k = uniform(rng, 0, 100);
    const int s = chance(rng, 0.1) ? uniform(rng, 0, 2) : uniform(rng, 0, 200);
    std::ostringstream what;
    what << "case " << i << " " << input.cols << "x" << input.rows;
    ASSERT_GE(expect_equals_filter_speckles(input, k, s, what.str()), 0);
  }
}

class SgbmPairs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!images().empty()) return;
    for (const char* folder : depthavoid::test::kPairs) {
      images().emplace_back(std::string(folder) + " full", depthavoid::test::sgbm_of_pair(folder).mat());
      images().emplace_back(std::string(folder) + " 320x240", depthavoid::test::sgbm_of_pair(folder, {320, 240}).mat());
    }
  }
  static std::vector<std::pair<std::string, cv::Mat>>& images() {
    static std::vector<std::pair<std::string, cv::Mat>> cache;
    return cache;
  }
};

TEST_F(SgbmPairs, FourConnectedEqualsCvFilterSpeckles) {
  // SGBM already ran cv::filterSpeckles(-16, 100, 32) inside, so only (k, s) that are stricter
  // than that remove anything; the list has both kinds.
  const std::pair<int, int> ks[] = {{0, 0},    {0, 10},   {1, 50},    {15, 100}, {16, 100},
                                    {31, 200}, {32, 400}, {64, 1000}, {8, 3000}, {100, 20000}};
  for (const auto& [name, mat] : images()) {
    int configs_that_remove = 0;
    // The matcher writes -16 for "no match" and d >= 0 elsewhere: the premise of the equality.
    double lo = 0;
    cv::minMaxLoc(mat, &lo);
    ASSERT_GE(lo, -16.0) << name;
    ASSERT_EQ(cv::countNonZero(mat < 0), cv::countNonZero(mat == -16)) << name;
    for (const auto& [k, s] : ks) {
      const int removed = expect_equals_filter_speckles(mat, k, s, name);
      ASSERT_GE(removed, 0);
      configs_that_remove += removed > 0;
    }
    EXPECT_GE(configs_that_remove, 5) << name;
  }
}

TEST_F(SgbmPairs, EightConnectedEqualsFloodFill) {
  const std::pair<int, int> configs[] = {{1, 50}, {16, 100}, {16, 1000}, {32, 300}, {48, 5000}};
  SpeckFilterWorkspace ws;
  for (const auto& [name, mat] : images()) {
    int configs_that_remove = 0;
    for (const auto& [max_difference, min_size] : configs) {
      SpeckFilterConfig c;
      c.max_difference = max_difference;
      c.min_segment_size = min_size;
      const cv::Mat want = reference_remove_specks(mat, max_difference, min_size, true);
      DepthImage depth(mat.clone());
      const int removed = depthavoid::remove_specks(depth, c, ws);
      ASSERT_TRUE(mats_equal(depth.mat(), want)) << name << ": " << first_difference(depth.mat(), want);
      ASSERT_EQ(removed, count_changed(mat, want)) << name;
      configs_that_remove += removed > 0;
    }
    EXPECT_GE(configs_that_remove, 3) << name;
  }
}

// ---- workspace reuse
// -----------------------------------------------------------------------------

TEST(SpeckFilter, WorkspaceReuseSameSize) {
  Rng rng = depthavoid::test::rng(104);
  for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
    SpeckFilterWorkspace ws;
    SpeckFilterConfig c;
    c.connectivity = connectivity;
    c.max_difference = 20;
    c.min_segment_size = 30;
    const cv::Size size(97, 61);
    for (int frame = 0; frame < 20; ++frame) {
      const cv::Mat input = random_depth(rng, size, false);
      DepthImage reused(input.clone());
      DepthImage fresh(input.clone());
      SpeckFilterWorkspace fresh_ws;
      const int a = depthavoid::remove_specks(reused, c, ws);
      const int b = depthavoid::remove_specks(fresh, c, fresh_ws);
      ASSERT_EQ(a, b) << "frame " << frame;
      ASSERT_TRUE(mats_equal(reused.mat(), fresh.mat())) << "frame " << frame;
      // Running the same input through the used workspace again gives the same result.
      DepthImage again(input.clone());
      ASSERT_EQ(depthavoid::remove_specks(again, c, ws), a) << "frame " << frame;
      ASSERT_TRUE(mats_equal(again.mat(), fresh.mat())) << "frame " << frame;
    }
  }
}

TEST(SpeckFilter, WorkspaceReuseLargeThenSmall) {
  Rng rng = depthavoid::test::rng(105);
  SpeckFilterWorkspace ws;
  SpeckFilterConfig c;
  c.max_difference = 24;
  c.min_segment_size = 40;
  // A large, mostly connected image first: many labels and parents left in the workspace.
  const cv::Mat large = random_depth(rng, {400, 300}, false);
  DepthImage big(large.clone());
  depthavoid::remove_specks(big, c, ws);
  ASSERT_TRUE(mats_equal(big.mat(), reference_remove_specks(large, 24, 40, true)));
  const cv::Size smaller[] = {{13, 7}, {1, 1}, {300, 1}, {1, 250}, {399, 299}, {64, 64}, {2, 200}};
  for (int round = 0; round < 3; ++round) {
    for (const cv::Size& size : smaller) {
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        c.connectivity = connectivity;
        const cv::Mat input = random_depth(rng, size, false);
        DepthImage depth(input.clone());
        const int removed = depthavoid::remove_specks(depth, c, ws);
        const cv::Mat want = reference_remove_specks(input, 24, 40, connectivity == Connectivity::kEight);
        ASSERT_TRUE(mats_equal(depth.mat(), want)) << size << ": " << first_difference(depth.mat(), want);
        ASSERT_EQ(removed, count_changed(input, want)) << size;
      }
    }
  }
}

TEST(SpeckFilter, WorksOnRoiViews) {
  // A DepthImage sharing a sub-rectangle of a larger image (non-continuous rows).
  Rng rng = depthavoid::test::rng(106);
  for (int i = 0; i < 20; ++i) {
    cv::Mat parent = random_depth(rng, {80, 60}, false);
    const cv::Mat original = parent.clone();
    const cv::Rect roi(uniform(rng, 0, 30), uniform(rng, 0, 20), uniform(rng, 1, 50), uniform(rng, 1, 40));
    SpeckFilterConfig c;
    c.max_difference = uniform(rng, 0, 60);
    c.min_segment_size = uniform(rng, 0, 80);
    const cv::Mat want = reference_remove_specks(original(roi), c.max_difference, c.min_segment_size, true);
    DepthImage view(parent(roi));
    depthavoid::remove_specks(view, c);
    ASSERT_TRUE(mats_equal(parent(roi), want)) << roi;
    // Outside the ROI nothing changed.
    cv::Mat outside = parent.clone();
    original(roi).copyTo(outside(roi));
    ASSERT_TRUE(mats_equal(outside, original)) << roi;
  }
}

// ---- run-based labelling: cases aimed at the runs and their joins ------------------------------

/// Runs remove_specks on a copy of `input` and checks it against the flood fill; returns the
/// number of pixels it removed (-1 after a failure).
int expect_equals_reference(const cv::Mat& input, const SpeckFilterConfig& c, const std::string& what,
                            SpeckFilterWorkspace* ws = nullptr) {
  const cv::Mat want =
      reference_remove_specks(input, c.max_difference, c.min_segment_size, c.connectivity == Connectivity::kEight);
  DepthImage depth(input.clone());
  const int removed = ws != nullptr ? depthavoid::remove_specks(depth, c, *ws) : depthavoid::remove_specks(depth, c);
  EXPECT_TRUE(mats_equal(depth.mat(), want))
      << what << " (" << describe(input, c, 0) << "): " << first_difference(depth.mat(), want);
  EXPECT_EQ(removed, count_changed(input, want)) << what;
  return ::testing::Test::HasFailure() ? -1 : removed;
}

SpeckFilterConfig make_config(int max_difference, int min_segment_size, Connectivity connectivity) {
  SpeckFilterConfig c;
  c.max_difference = max_difference;
  c.min_segment_size = min_segment_size;
  c.connectivity = connectivity;
  return c;
}

TEST(SpeckFilterRuns, RunsTouchingOnlyDiagonally) {
  // Two runs of length n, one above the other, shifted so that only one corner pair is adjacent.
  for (int n : {1, 2, 3, 8, 9, 40}) {
    for (bool up_left : {false, true}) {
      cv::Mat m(2, 2 * n, CV_16SC1, cv::Scalar(-16));
      for (int x = 0; x < n; ++x) {
        m.at<std::int16_t>(up_left ? 0 : 1, x) = 7;
        m.at<std::int16_t>(up_left ? 1 : 0, n + x) = 8;
      }
      const std::string what = "n=" + std::to_string(n) + (up_left ? " up-left" : " up-right");
      // 8-connected: one segment of 2n; 4-connected: two of n.
      EXPECT_EQ(expect_equals_reference(m, make_config(2, 2 * n, Connectivity::kEight), what), 0);
      EXPECT_EQ(expect_equals_reference(m, make_config(2, 2 * n + 1, Connectivity::kEight), what), 2 * n);
      EXPECT_EQ(expect_equals_reference(m, make_config(2, n + 1, Connectivity::kFour), what), 2 * n);
      EXPECT_EQ(expect_equals_reference(m, make_config(2, n, Connectivity::kFour), what), 0);
      // Adjacent but not similar: |7 - 8| = 1 is not < 1.
      EXPECT_EQ(expect_equals_reference(m, make_config(1, n + 1, Connectivity::kEight), what), 2 * n);
    }
  }
}

TEST(SpeckFilterRuns, LongOverlapWithASingleSimilarPair) {
  // Two rows, each one run; of all their vertical and diagonal pixel pairs only those at the
  // bottom pixel j are similar (max_difference 10): for kinds 1 and 2 exactly one diagonal pair.
  // Without that join the rows are two segments, so the result shows whether it was found.
  //   kind 0, vertical:  top 100 ... 100;          bottom 111 ... 111 105 111 ... 111 (105 at j)
  //   kind 1, up-left:   top 100 ... 100 -16 ...;  bottom 111 ... 105 (at j) -16 ..., top ends at j-1
  //   kind 2, up-right:  top 100 ... 105 (at j+1) -16 ...; bottom 111 ... 111 (ends at j) -16 ...
  for (int w : {2, 3, 7, 8, 9, 16, 17, 64, 65, 200}) {
    for (int kind = 0; kind < 3; ++kind) {
      for (int j = kind == 1 ? 1 : 0; j < (kind == 2 ? w - 1 : w); ++j) {
        cv::Mat m(2, w, CV_16SC1, cv::Scalar(-16));
        int top = 0, bottom = 0;  // pixels of each row
        if (kind == 0) {
          for (int x = 0; x < w; ++x) {
            m.at<std::int16_t>(0, x) = 100;
            m.at<std::int16_t>(1, x) = x == j ? 105 : 111;
          }
          top = bottom = w;
        } else if (kind == 1) {
          for (int x = 0; x < j; ++x) m.at<std::int16_t>(0, x) = 100;
          for (int x = 0; x <= j; ++x) m.at<std::int16_t>(1, x) = x == j ? 105 : 111;
          top = j;
          bottom = j + 1;
        } else {
          for (int x = 0; x <= j + 1; ++x) m.at<std::int16_t>(0, x) = x == j + 1 ? 105 : 100;
          for (int x = 0; x <= j; ++x) m.at<std::int16_t>(1, x) = 111;
          top = j + 2;
          bottom = j + 1;
        }
        const std::string what = "w=" + std::to_string(w) + " kind=" + std::to_string(kind) + " j=" + std::to_string(j);
        const int both = top + bottom;
        ASSERT_EQ(expect_equals_reference(m, make_config(10, both, Connectivity::kEight), what), 0);
        ASSERT_EQ(expect_equals_reference(m, make_config(10, both + 1, Connectivity::kEight), what), both);
        // With 4-connectivity only the vertical kind joins (a 105 in the middle of the bottom row
        // also joins its neighbours at |105 - 111| < 10).
        const int four =
            expect_equals_reference(m, make_config(10, std::max(top, bottom) + 1, Connectivity::kFour), what);
        ASSERT_EQ(four, kind == 0 ? 0 : both) << what;
      }
    }
  }
}

TEST(SpeckFilterRuns, ManyRunsAboveOneRunBelow) {
  // The bottom run spans runs above that are separated by invalid pixels or by steps >= k, each
  // joined through a different column; with and without the joins all being similar.
  for (int w : {5, 16, 33, 100}) {
    for (int step : {1, 2, 3, 5}) {
      cv::Mat m(3, w, CV_16SC1, cv::Scalar(50));
      for (int x = 0; x < w; ++x) {
        if (x % step == step - 1) m.at<std::int16_t>(0, x) = -16;
        if (x % (step + 1) == 0) m.at<std::int16_t>(0, x) = 500;  // dissimilar pixels
        if (x % 7 == 3) m.at<std::int16_t>(1, x) = 300;           // breaks in the middle row
      }
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        for (int s : {0, 2, w, 2 * w, 3 * w}) {
          const std::string what = "w=" + std::to_string(w) + " step=" + std::to_string(step);
          ASSERT_GE(expect_equals_reference(m, make_config(10, s, connectivity), what), 0);
        }
      }
    }
  }
}

TEST(SpeckFilterRuns, SegmentThatIsOneLongRow) {
  // A single row of w pixels whose values drift (each step 3 < 4): one segment although its ends
  // differ by far more than max_difference; as row 0, as a middle row and as the last row.
  for (int w : {1, 2, 7, 8, 9, 63, 64, 65, 640}) {
    for (int row : {0, 1, 2}) {
      cv::Mat m(3, w, CV_16SC1, cv::Scalar(-16));
      for (int x = 0; x < w; ++x) m.at<std::int16_t>(row, x) = static_cast<std::int16_t>(3 * x);
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        const std::string what = "w=" + std::to_string(w) + " row=" + std::to_string(row);
        EXPECT_EQ(expect_equals_reference(m, make_config(4, w, connectivity), what), 0);
        EXPECT_EQ(expect_equals_reference(m, make_config(4, w + 1, connectivity), what), w);
        // Steps equal to max_difference separate every pixel.
        EXPECT_EQ(expect_equals_reference(m, make_config(3, 2, connectivity), what), w);
      }
    }
  }
}

TEST(SpeckFilterRuns, ExtremeValuesAndDifferences) {
  // 0 next to 32767: |Δd| = 32767 is similar only for max_difference 32768; next to invalid
  // values (-32768, -1) nothing joins, whatever max_difference is.
  cv::Mat m = (cv::Mat_<std::int16_t>(3, 6) << 0, 32767, -32768, 32767, -1, 0,  //
               32767, 0, 32767, -32768, 0, 32767,                               //
               -1, 32767, 0, 0, -32768, 32767);
  for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
    for (int k : {0, 1, 32766, 32767, 32768}) {
      for (int s : {0, 1, 2, 3, 6, 13, 14}) {
        ASSERT_GE(expect_equals_reference(m, make_config(k, s, connectivity),
                                          "k=" + std::to_string(k) + " s=" + std::to_string(s)),
                  0);
      }
    }
  }
  // All 13 valid pixels form one segment with max_difference 32768 (8-connected), and the
  // pixels 0 and 32767 are never similar below it.
  EXPECT_EQ(expect_equals_reference(m, make_config(32768, 13, Connectivity::kEight), "one"), 0);
  EXPECT_EQ(expect_equals_reference(m, make_config(32768, 14, Connectivity::kEight), "one"), 13);
  EXPECT_EQ(expect_equals_reference(m, make_config(32767, 3, Connectivity::kEight), "k-1"), 2);
}

TEST(SpeckFilterRuns, ThinImages) {
  // 1 px wide or high, against the flood fill, for many widths and parameters.
  Rng rng = depthavoid::test::rng(107);
  SpeckFilterWorkspace ws;
  for (int len : {1, 2, 3, 7, 8, 9, 15, 16, 17, 31, 32, 33, 100, 641}) {
    for (bool tall : {false, true}) {
      for (int trial = 0; trial < 4; ++trial) {
        const cv::Mat input = random_depth(rng, tall ? cv::Size(1, len) : cv::Size(len, 1), false);
        for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
          for (int k : {0, 1, 20, 32768}) {
            for (int s : {0, 1, 2, 5, len, len + 1}) {
              ASSERT_GE(
                  expect_equals_reference(input, make_config(k, s, connectivity), "len=" + std::to_string(len), &ws),
                  0);
            }
          }
        }
      }
    }
  }
}

TEST(SpeckFilterRuns, ExhaustiveTinyImages) {
  // Every 2x4 and 4x2 image over {-16, 0, 1, 2} with max_difference 2 (0 ~ 1 ~ 2 but 0 !~ 2),
  // and every 3x3 image over {-16, 0, 2} with max_difference 1 (only equal values similar) and
  // 3 (all similar), each with several min_segment_size: every local arrangement of runs, joins
  // and gaps.
  SpeckFilterWorkspace ws;
  struct Shape {
    int rows, cols;
    std::vector<std::int16_t> values;
    std::vector<int> max_differences;
  };
  const Shape shapes[] = {{2, 4, {-16, 0, 1, 2}, {2}}, {4, 2, {-16, 0, 1, 2}, {2}}, {3, 3, {-16, 0, 2}, {1, 3}}};
  for (const Shape& shape : shapes) {
    const int cells = shape.rows * shape.cols;
    const int base = static_cast<int>(shape.values.size());
    long long images = 1;
    for (int i = 0; i < cells; ++i) images *= base;
    for (long long code = 0; code < images; ++code) {
      cv::Mat m(shape.rows, shape.cols, CV_16SC1);
      long long c = code;
      for (int i = 0; i < cells; ++i, c /= base) {
        m.at<std::int16_t>(i / shape.cols, i % shape.cols) = shape.values[static_cast<size_t>(c % base)];
      }
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        for (int k : shape.max_differences) {
          for (int s : {2, 3, 5}) {
            ASSERT_GE(expect_equals_reference(m, make_config(k, s, connectivity), "code " + std::to_string(code), &ws),
                      0);
          }
        }
      }
    }
  }
}

TEST(SpeckFilterRuns, RandomImagesAllParameterCombinations) {
  // Several sizes (widths around the 8-byte steps of the run scan), each image with
  // max_difference from 0 to more than any |Δd| and min_segment_size from 0 to more than the
  // image, both connectivities, one workspace for all.
  Rng rng = depthavoid::test::rng(108);
  SpeckFilterWorkspace ws;
  const cv::Size sizes[] = {{1, 1},  {2, 2},   {7, 5},   {8, 8},   {9, 3},    {15, 17}, {16, 1},
                            {1, 16}, {17, 40}, {64, 48}, {65, 33}, {100, 75}, {3, 90},  {160, 120}};
  const int images_per_size = std::max(1, depthavoid::test::case_count(3));
  for (const cv::Size& size : sizes) {
    for (int i = 0; i < images_per_size; ++i) {
      const cv::Mat input = random_depth(rng, size, false);
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        for (int k : {0, 1, 2, 5, 17, 32, 100, 1000, 32767, 32768}) {
          for (int s : {0, 1, 2, 3, 10, 100, size.area(), size.area() + 1, 1 << 28}) {
            std::ostringstream what;
            what << size << " image " << i;
            ASSERT_GE(expect_equals_reference(input, make_config(k, s, connectivity), what.str(), &ws), 0);
          }
        }
      }
    }
  }
}

TEST(SpeckFilterRuns, StripesAndCheckerboards) {
  // Patterns that make every run length 1 (noise-like worst case) or join only through
  // diagonals: checkerboards of similar/dissimilar values, vertical stripes, staircases.
  for (const cv::Size& size : {cv::Size(1, 1), cv::Size(8, 8), cv::Size(17, 9), cv::Size(64, 3)}) {
    cv::Mat checker(size, CV_16SC1), stripes(size, CV_16SC1), stairs(size, CV_16SC1);
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        checker.at<std::int16_t>(y, x) = (x + y) % 2 == 0 ? 10 : -16;
        stripes.at<std::int16_t>(y, x) = x % 2 == 0 ? 10 : 100;
        stairs.at<std::int16_t>(y, x) = static_cast<std::int16_t>(((x + 2 * y) % 5) * 10);
      }
    }
    for (const cv::Mat* m : {&checker, &stripes, &stairs}) {
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        for (int k : {0, 5, 11, 21, 41, 91, 32768}) {
          for (int s : {0, 2, 3, size.height, size.area() / 2 + 1, size.area() + 1}) {
            ASSERT_GE(expect_equals_reference(*m, make_config(k, s, connectivity), "pattern"), 0);
          }
        }
      }
    }
  }
}

// ---- the two labellings (runs, pixels) and the per-frame choice between them -----------------

using depthavoid::detail::SpeckPath;

constexpr SpeckPath kAllPaths[] = {SpeckPath::kRuns, SpeckPath::kPixels, SpeckPath::kAuto};

const char* path_name(SpeckPath path) {
  switch (path) {
    case SpeckPath::kRuns: return "runs";
    case SpeckPath::kPixels: return "pixels";
    case SpeckPath::kAuto: return "auto";
  }
  return "?";
}

/// As expect_equals_reference, on one path.
int expect_path_equals_reference(const cv::Mat& input, const SpeckFilterConfig& c, SpeckPath path,
                                 const std::string& what, SpeckFilterWorkspace& ws,
                                 const cv::Mat* reference = nullptr) {
  const cv::Mat want = reference != nullptr ? *reference
                                            : reference_remove_specks(input, c.max_difference, c.min_segment_size,
                                                                      c.connectivity == Connectivity::kEight);
  DepthImage depth(input.clone());
  const int removed = depthavoid::detail::remove_specks_with(depth, c, ws, path);
  EXPECT_TRUE(mats_equal(depth.mat(), want)) << what << " on the " << path_name(path) << " path ("
                                             << describe(input, c, 0) << "): " << first_difference(depth.mat(), want);
  EXPECT_EQ(removed, count_changed(input, want)) << what << " on the " << path_name(path) << " path";
  return ::testing::Test::HasFailure() ? -1 : removed;
}

/// check_against_reference on one path; one workspace for all cases and paths.
void check_path_against_reference(Connectivity connectivity, SpeckPath path, std::uint64_t salt, int cases) {
  Rng rng = depthavoid::test::rng(salt);
  SpeckFilterWorkspace ws;
  for (int i = 0; i < cases; ++i) {
    const cv::Mat input = random_depth(rng, random_size(rng), false);
    const SpeckFilterConfig config = random_config(rng, connectivity);
    std::ostringstream what;
    what << "case " << i;
    ASSERT_GE(expect_path_equals_reference(input, config, path, what.str(), ws), 0);
  }
}

TEST(SpeckFilterPaths, EightConnectedRunsPathEqualsFloodFill) {
  check_path_against_reference(Connectivity::kEight, SpeckPath::kRuns, 201, depthavoid::test::case_count(1000));
}

TEST(SpeckFilterPaths, EightConnectedPixelsPathEqualsFloodFill) {
  check_path_against_reference(Connectivity::kEight, SpeckPath::kPixels, 202, depthavoid::test::case_count(1000));
}

TEST(SpeckFilterPaths, EightConnectedAutoPathEqualsFloodFill) {
  check_path_against_reference(Connectivity::kEight, SpeckPath::kAuto, 203, depthavoid::test::case_count(1000));
}

TEST(SpeckFilterPaths, FourConnectedRunsPathEqualsFloodFill) {
  check_path_against_reference(Connectivity::kFour, SpeckPath::kRuns, 204, depthavoid::test::case_count(1000));
}

TEST(SpeckFilterPaths, FourConnectedPixelsPathEqualsFloodFill) {
  check_path_against_reference(Connectivity::kFour, SpeckPath::kPixels, 205, depthavoid::test::case_count(1000));
}

TEST(SpeckFilterPaths, FourConnectedAutoPathEqualsFloodFill) {
  check_path_against_reference(Connectivity::kFour, SpeckPath::kAuto, 206, depthavoid::test::case_count(1000));
}

/// d = 30 everywhere except 1-px vertical lines d = 245 at x = 0, period, 2·period, ….
cv::Mat comb_image(cv::Size size, int period) {
  cv::Mat m(size, CV_16SC1, cv::Scalar(30));
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; x += period) m.at<std::int16_t>(y, x) = 245;
  }
  return m;
}

/// Every pixel uniform in [lo, hi] (lo < 0: some invalid pixels of any negative value).
cv::Mat noise_image(Rng& rng, cv::Size size, int lo, int hi) {
  cv::Mat m(size, CV_16SC1);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) m.at<std::int16_t>(y, x) = to_d(uniform(rng, lo, hi));
  }
  return m;
}

TEST(SpeckFilterPaths, CombImages) {
  // The short-run worst case of the run labelling: lines of 1 px (a segment of `height` px
  // each) between runs of period − 1 px, at sizes around the default min_segment_size.
  SpeckFilterWorkspace ws;
  for (const cv::Size& size :
       {cv::Size(640, 480), cv::Size(160, 120), cv::Size(33, 99), cv::Size(17, 100), cv::Size(9, 101)}) {
    for (int period : {2, 3, 8, 16, 64}) {
      const cv::Mat input = comb_image(size, period);
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        for (const auto& [k, s] : {std::pair<int, int>{32, 100}, {216, 100}, {32, 1000}}) {
          const cv::Mat want = reference_remove_specks(input, k, s, connectivity == Connectivity::kEight);
          for (SpeckPath path : kAllPaths) {
            std::ostringstream what;
            what << size << " comb, period " << period;
            ASSERT_GE(expect_path_equals_reference(input, make_config(k, s, connectivity), path, what.str(), ws, &want),
                      0);
          }
        }
      }
    }
  }
  // With the defaults the 480-px lines and the 30-valued runs between them all stay.
  DepthImage depth(comb_image({640, 480}, 8));
  EXPECT_EQ(depthavoid::remove_specks(depth, SpeckFilterConfig{}, ws), 0);
}

TEST(SpeckFilterPaths, NoiseImages) {
  // Uniform noise: runs of about one pixel; spans chosen so that segments are single pixels
  // (0 … 2000), small clusters (0 … 80) or large ones (0 … 40), with and without invalid pixels.
  Rng rng = depthavoid::test::rng(207);
  SpeckFilterWorkspace ws;
  for (const cv::Size& size : {cv::Size(640, 480), cv::Size(160, 120), cv::Size(31, 7)}) {
    for (const auto& [lo, hi] : {std::pair<int, int>{0, 2000}, {0, 80}, {0, 40}, {-20, 60}}) {
      const cv::Mat input = noise_image(rng, size, lo, hi);
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        for (const auto& [k, s] : {std::pair<int, int>{32, 100}, {8, 10}, {100, 5000}}) {
          const cv::Mat want = reference_remove_specks(input, k, s, connectivity == Connectivity::kEight);
          for (SpeckPath path : kAllPaths) {
            std::ostringstream what;
            what << size << " noise " << lo << " … " << hi;
            ASSERT_GE(expect_path_equals_reference(input, make_config(k, s, connectivity), path, what.str(), ws, &want),
                      0);
          }
        }
      }
    }
  }
}

TEST(SpeckFilterPaths, RandomImagesAllParametersBothPaths) {
  // The sizes and parameter grid of RandomImagesAllParameterCombinations, thinned, on each
  // forced path, alternating paths on one workspace (neither path may rely on the other's
  // leftovers).
  Rng rng = depthavoid::test::rng(208);
  SpeckFilterWorkspace ws;
  const cv::Size sizes[] = {{1, 1},  {2, 2},  {7, 5},   {8, 8},   {9, 3},  {15, 17},
                            {16, 1}, {1, 16}, {17, 40}, {65, 33}, {3, 90}, {100, 75}};
  const int images_per_size = std::max(1, depthavoid::test::case_count(2));
  for (const cv::Size& size : sizes) {
    for (int i = 0; i < images_per_size; ++i) {
      const cv::Mat input = random_depth(rng, size, false);
      for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
        for (int k : {0, 1, 5, 32, 1000, 32768}) {
          for (int s : {0, 1, 3, 100, size.area(), size.area() + 1}) {
            for (SpeckPath path : {SpeckPath::kPixels, SpeckPath::kRuns}) {
              std::ostringstream what;
              what << size << " image " << i;
              ASSERT_GE(expect_path_equals_reference(input, make_config(k, s, connectivity), path, what.str(), ws), 0);
            }
          }
        }
      }
    }
  }
}

TEST(SpeckFilterPaths, ChoiceFollowsTheRuns) {
  // Only the time depends on the choice, but the choice should be the faster path: pixels for
  // noise and short runs, runs for long ones and for smooth images.
  using depthavoid::detail::choose_speck_path;
  Rng rng = depthavoid::test::rng(209);
  EXPECT_EQ(choose_speck_path(DepthImage(comb_image({640, 480}, 2)), 32), SpeckPath::kPixels);
  EXPECT_EQ(choose_speck_path(DepthImage(comb_image({640, 480}, 8)), 32), SpeckPath::kPixels);
  EXPECT_EQ(choose_speck_path(DepthImage(comb_image({640, 480}, 64)), 32), SpeckPath::kRuns);
  EXPECT_EQ(choose_speck_path(DepthImage(noise_image(rng, {640, 480}, -16, 2000)), 32), SpeckPath::kPixels);
  EXPECT_EQ(choose_speck_path(DepthImage(cv::Mat(480, 640, CV_16SC1, cv::Scalar(100))), 32), SpeckPath::kRuns);
  // All invalid: nothing to label, runs (no run at all) are the cheaper path.
  EXPECT_EQ(choose_speck_path(DepthImage(cv::Mat(480, 640, CV_16SC1, cv::Scalar(-16))), 32), SpeckPath::kRuns);
  // max_difference 0 (nothing similar): every valid pixel is a run of its own.
  EXPECT_EQ(choose_speck_path(DepthImage(cv::Mat(120, 160, CV_16SC1, cv::Scalar(100))), 0), SpeckPath::kPixels);
  // Images lower than the 16 sampled rows sample every row.
  EXPECT_EQ(choose_speck_path(DepthImage(cv::Mat(3, 640, CV_16SC1, cv::Scalar(5))), 32), SpeckPath::kRuns);
}

TEST_F(SgbmPairs, BothPathsEqualFloodFill) {
  SpeckFilterWorkspace ws;
  for (const auto& [name, mat] : images()) {
    for (Connectivity connectivity : {Connectivity::kEight, Connectivity::kFour}) {
      for (SpeckPath path : {SpeckPath::kPixels, SpeckPath::kRuns}) {
        ASSERT_GE(expect_path_equals_reference(mat, make_config(32, 300, connectivity), path, name, ws), 0);
      }
    }
    EXPECT_EQ(depthavoid::detail::choose_speck_path(DepthImage(mat), 32), SpeckPath::kRuns) << name;
  }
}

// ---- errors
// --------------------------------------------------------------------------------------

using depthavoid::test::error_message;
using depthavoid::test::expect_error_naming;

TEST(SpeckFilter, BadConfigThrowsNamingTheField) {
  const cv::Mat input(10, 10, CV_16SC1, cv::Scalar(100));
  for (int bad : {-1, -16, INT_MIN, 32769, 100000, INT_MAX}) {
    DepthImage depth(input.clone());
    SpeckFilterConfig c;
    c.max_difference = bad;
    SpeckFilterWorkspace ws;
    const std::string message = error_message([&] { depthavoid::remove_specks(depth, c, ws); });
    expect_error_naming(message, "max_difference");
    expect_error_naming(message, std::to_string(bad));
    EXPECT_TRUE(mats_equal(depth.mat(), input)) << "a rejected call must not touch the image";
    expect_error_naming(error_message([&] { c.validate(); }), "max_difference");
  }
  for (int bad : {-1, INT_MIN, (1 << 28) + 1, INT_MAX}) {
    DepthImage depth(input.clone());
    SpeckFilterConfig c;
    c.min_segment_size = bad;
    const std::string message = error_message([&] { depthavoid::remove_specks(depth, c); });
    expect_error_naming(message, "min_segment_size");
    expect_error_naming(message, std::to_string(bad));
    EXPECT_TRUE(mats_equal(depth.mat(), input));
  }
  for (int bad : {0, 1, 5, 9, -4}) {
    DepthImage depth(input.clone());
    SpeckFilterConfig c;
    c.connectivity = static_cast<Connectivity>(bad);
    expect_error_naming(error_message([&] { depthavoid::remove_specks(depth, c); }), "connectivity");
  }
  // The bounds themselves are accepted.
  for (const auto& [k, s] : {std::pair<int, int>{0, 0}, {32768, 1 << 28}}) {
    DepthImage depth(input.clone());
    SpeckFilterConfig c;
    c.max_difference = k;
    c.min_segment_size = s;
    EXPECT_NO_THROW(depthavoid::remove_specks(depth, c));
  }
}

TEST(SpeckFilter, WrongMatTypeIsRejected) {
  const struct {
    cv::Mat mat;
    const char* name;
  } bad[] = {
      {cv::Mat(4, 4, CV_32FC1, cv::Scalar(1)), "CV_32F"},
      {cv::Mat(4, 4, CV_16SC2, cv::Scalar(1, 1)), "CV_16SC2"},
      {cv::Mat(4, 4, CV_16UC1, cv::Scalar(1)), "CV_16U"},
      {cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)), "CV_8U"},
      {cv::Mat(4, 4, CV_32SC1, cv::Scalar(1)), "CV_32S"},
      {cv::Mat(), "empty"},
      {cv::Mat(0, 5, CV_16SC1), "empty 0x5"},
  };
  for (const auto& b : bad) {
    const std::string message = error_message([&] { DepthImage d(b.mat); });
    EXPECT_EQ(message.rfind("depthavoid: ", 0), 0u) << b.name << ": " << message;
    EXPECT_NE(message.find("DepthImage"), std::string::npos) << b.name << ": " << message;
    if (!b.mat.empty()) {
      EXPECT_NE(message.find("CV_16SC1"), std::string::npos) << b.name << ": " << message;
    } else {
      EXPECT_NE(message.find("empty"), std::string::npos) << b.name << ": " << message;
    }
  }
  // remove_specks itself rejects a DepthImage whose matrix was replaced, or an empty one.
  DepthImage empty;
  expect_error_naming(error_message([&] { depthavoid::remove_specks(empty, SpeckFilterConfig{}); }), "empty");
  DepthImage replaced(4, 4);
  replaced.mat() = cv::Mat(4, 4, CV_32FC1, cv::Scalar(1));
  expect_error_naming(error_message([&] { depthavoid::remove_specks(replaced, SpeckFilterConfig{}); }), "CV_16SC1");
}

}  // namespace
