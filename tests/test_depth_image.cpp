// Tests of depth_image.hpp: the d = 16·δ encoding, every conversion in and out, and every file
// format (PFM, KITTI 16-bit PNG, .dimg), including the bundled Middlebury ground truth and bad input.

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::DepthImage;
using depthavoid::Error;
using depthavoid::load_depth_image;
using depthavoid::read_dimg;
using depthavoid::save_depth_image;
using depthavoid::StereoGeometry;
using depthavoid::write_dimg;
namespace fs = std::filesystem;

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

// ---- helpers -----------------------------------------------------------------------------------

using depthavoid::test::error_message;
using depthavoid::test::expect_error;

using depthavoid::test::TempDir;

std::vector<unsigned char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::uint32_t float_bits(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

/// Number of pixels where two CV_16SC1 images differ.
int count_differences(const cv::Mat& a, const cv::Mat& b) {
  EXPECT_EQ(a.size(), b.size());
  EXPECT_EQ(a.type(), b.type());
  if (a.size() != b.size() || a.type() != b.type()) return -1;
  return cv::countNonZero(a != b);
}

/// Random raw d image: a mix of the library's invalid −16, other negatives, 0 (infinitely far) and
/// positive disparities up to max_d.
DepthImage random_depth(std::mt19937_64& gen, int width, int height, int max_d = 32767, bool other_negatives = true) {
  DepthImage out(width, height);
  std::uniform_int_distribution<int> kind(0, 9), positive(1, max_d), negative(-32768, -1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const int k = kind(gen);
      int d;
      if (k == 0) {
        d = DepthImage::kInvalid;
      } else if (k == 1) {
        d = DepthImage::kInfinity;
      } else if (k == 2 && other_negatives) {
        d = negative(gen);
      } else {
        d = positive(gen);
      }
      out.at(x, y) = static_cast<std::int16_t>(d);
    }
  }
  // Make sure the corners hold one of each special value.
  out.at(0, 0) = DepthImage::kInvalid;
  out.at(width - 1, 0) = DepthImage::kInfinity;
  out.at(0, height - 1) = static_cast<std::int16_t>(max_d);
  out.at(width - 1, height - 1) = 1;
  return out;
}

cv::Size random_size(std::mt19937_64& gen) {
  std::uniform_int_distribution<int> side(1, 97);
  return {side(gen), side(gen)};
}

/// Independent PFM parser: header "Pf|PF <w> <h> <scale>" and one white-space byte, then rows
/// bottom-up, little endian when scale < 0. Returns the image top-down as CV_32FC1.
cv::Mat parse_pfm_bytes(const std::vector<unsigned char>& bytes) {
  std::size_t pos = 0;
  auto token = [&]() {
    while (pos < bytes.size() && std::isspace(bytes[pos])) ++pos;
    std::string t;
    while (pos < bytes.size() && !std::isspace(bytes[pos])) t += static_cast<char>(bytes[pos++]);
    return t;
  };
  const std::string magic = token();
  EXPECT_EQ(magic, "Pf");
  const int w = std::stoi(token());
  const int h = std::stoi(token());
  const double scale = std::stod(token());
  ++pos;  // exactly one white-space byte
  EXPECT_EQ(bytes.size() - pos, static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4u);
  cv::Mat out(h, w, CV_32FC1, cv::Scalar(0));
  for (int file_row = 0; file_row < h; ++file_row) {
    const int y = h - 1 - file_row;
    for (int x = 0; x < w; ++x) {
      const std::size_t o =
          pos + (static_cast<std::size_t>(file_row) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)) * 4u;
      if (o + 4 > bytes.size()) return out;
      std::uint32_t u = 0;
      for (int i = 0; i < 4; ++i) {
        const std::uint32_t byte = bytes[o + static_cast<std::size_t>(i)];
        u |= scale < 0 ? byte << (8 * i) : byte << (8 * (3 - i));
      }
      float f;
      std::memcpy(&f, &u, 4);
      out.at<float>(y, x) = f;
    }
  }
  return out;
}

/// Bytes of a PFM written by the test itself, in either endianness.
std::vector<unsigned char> make_pfm_bytes(const cv::Mat& image, bool little_endian, const std::string& scale_text) {
  std::string header =
      "Pf\n" + std::to_string(image.cols) + " " + std::to_string(image.rows) + "\n" + scale_text + "\n";
  std::vector<unsigned char> bytes(header.begin(), header.end());
  for (int y = image.rows - 1; y >= 0; --y) {
    for (int x = 0; x < image.cols; ++x) {
      const std::uint32_t u = float_bits(image.at<float>(y, x));
      for (int i = 0; i < 4; ++i) {
        const int shift = little_endian ? 8 * i : 8 * (3 - i);
        bytes.push_back(static_cast<unsigned char>((u >> shift) & 0xffu));
      }
    }
  }
  return bytes;
}

/// Median of |a − b| over pixels finite in a and valid (≥ 0) in the SGBM image.
double median_abs_difference(const cv::Mat& gt, const DepthImage& sgbm) {
  std::vector<double> diffs;
  for (int y = 0; y < gt.rows; ++y) {
    for (int x = 0; x < gt.cols; ++x) {
      const float g = gt.at<float>(y, x);
      const std::int16_t d = sgbm.at(x, y);
      if (std::isfinite(g) && d > 0) diffs.push_back(std::abs(g - DepthImage::disparity_px(d)));
    }
  }
  EXPECT_GT(diffs.size(), static_cast<std::size_t>(gt.total() / 3));
  if (diffs.empty()) return std::numeric_limits<double>::infinity();
  auto mid = diffs.begin() + static_cast<std::ptrdiff_t>(diffs.size() / 2);
  std::nth_element(diffs.begin(), mid, diffs.end());
  return *mid;
}

StereoGeometry middlebury_geometry() {
  return depthavoid::read_middlebury_calibration(depthavoid::test::data_path("middlebury2014-motorcycle/calib.txt"));
}

// ---- encoding ----------------------------------------------------------------------------------

TEST(DepthImageEncoding, ConstantsAndPredicates) {
  EXPECT_EQ(DepthImage::kInvalid, -16);
  EXPECT_EQ(DepthImage::kInfinity, 0);
  EXPECT_EQ(DepthImage::kSubpixel, 16);
  EXPECT_FALSE(DepthImage::is_valid(-16));
  EXPECT_FALSE(DepthImage::is_valid(-1));
  EXPECT_FALSE(DepthImage::is_valid(-32768));
  EXPECT_TRUE(DepthImage::is_valid(0));
  EXPECT_TRUE(DepthImage::is_infinitely_far(0));
  EXPECT_FALSE(DepthImage::is_infinitely_far(1));
  EXPECT_DOUBLE_EQ(DepthImage::disparity_px(24), 1.5);
  EXPECT_DOUBLE_EQ(DepthImage::disparity_px(32767), 2047.9375);

  const DepthImage filled(7, 5);
  EXPECT_EQ(filled.width(), 7);
  EXPECT_EQ(filled.height(), 5);
  EXPECT_EQ(filled.mat().type(), CV_16SC1);
  EXPECT_EQ(cv::countNonZero(filled.mat() != DepthImage::kInvalid), 0);
  const DepthImage sky(3, 2, DepthImage::kInfinity);
  EXPECT_EQ(cv::countNonZero(sky.mat()), 0);
  EXPECT_TRUE(DepthImage().empty());

  // Copies share, clone() does not.
  DepthImage a(4, 4, 100);
  DepthImage shared = a;
  DepthImage deep = a.clone();
  a.at(1, 2) = 7;
  EXPECT_EQ(shared.at(1, 2), 7);
  EXPECT_EQ(deep.at(1, 2), 100);
  EXPECT_EQ(a.row(2)[1], 7);
}

// ---- float disparity ---------------------------------------------------------------------------

TEST(DepthImageDisparity, SixteenthsRoundTripExactly) {
  auto gen = depthavoid::test::rng(201);
  const int n = depthavoid::test::case_count(40);
  for (int i = 0; i < n; ++i) {
    const cv::Size size = random_size(gen);
    const DepthImage original = random_depth(gen, size.width, size.height, 32767, false);
    const cv::Mat disparity = original.to_disparity();
    ASSERT_EQ(disparity.type(), CV_32FC1);
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const std::int16_t d = original.at(x, y);
        const float v = disparity.at<float>(y, x);
        if (d < 0) {
          EXPECT_EQ(v, kInf);
        } else {
          EXPECT_EQ(v, static_cast<float>(d) / 16.0f);  // exact: 1/16 multiples below 2048
        }
      }
    }
    // Float and double input.
    EXPECT_EQ(count_differences(DepthImage::from_disparity(disparity).mat(), original.mat()), 0);
    cv::Mat d64;
    disparity.convertTo(d64, CV_64F);
    EXPECT_EQ(count_differences(DepthImage::from_disparity(d64).mat(), original.mat()), 0);
    // A different invalid marker: NaN (also invalid) and −1 (negative: invalid).
    EXPECT_EQ(count_differences(DepthImage::from_disparity(original.to_disparity(kNaN)).mat(), original.mat()), 0);
    EXPECT_EQ(count_differences(DepthImage::from_disparity(original.to_disparity(-1.0f)).mat(), original.mat()), 0);
  }
}

TEST(DepthImageDisparity, InvalidAndInfinitelyFarAreKeptApart) {
  const DepthImage d = DepthImage::from_disparity((cv::Mat_<float>(1, 4) << 0.0f, kInf, 0.0625f, 2047.9375f));
  EXPECT_EQ(d.at(0, 0), 0);
  EXPECT_EQ(d.at(1, 0), -16);
  EXPECT_EQ(d.at(2, 0), 1);
  EXPECT_EQ(d.at(3, 0), 32767);
  const cv::Mat back = d.to_disparity();
  EXPECT_EQ(back.at<float>(0, 0), 0.0f);
  EXPECT_EQ(back.at<float>(0, 1), kInf);
  // Other negative raw values are invalid too and come out as the invalid marker.
  DepthImage raw(3, 1);
  raw.at(0, 0) = -1;
  raw.at(1, 0) = -32768;
  raw.at(2, 0) = -16;
  const cv::Mat r = raw.to_disparity(-7.0f);
  for (int x = 0; x < 3; ++x) EXPECT_EQ(r.at<float>(0, x), -7.0f);
}

TEST(DepthImageDisparity, NonMultiplesRoundToNearestSixteenth) {
  auto gen = depthavoid::test::rng(202);
  std::uniform_real_distribution<double> disparity(0.0, 2047.9);
  const int rows = depthavoid::test::case_count(200);
  const int cols = 100;
  cv::Mat f(rows, cols, CV_32FC1), d(rows, cols, CV_64FC1);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const double v = disparity(gen);
      d.at<double>(y, x) = v;
      f.at<float>(y, x) = static_cast<float>(v);
    }
  }
  const DepthImage from_f = DepthImage::from_disparity(f);
  const DepthImage from_d = DepthImage::from_disparity(d);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const double vf = static_cast<double>(f.at<float>(y, x));
      const double vd = d.at<double>(y, x);
      EXPECT_EQ(from_f.at(x, y), static_cast<int>(std::lround(vf * 16.0))) << vf;
      EXPECT_EQ(from_d.at(x, y), static_cast<int>(std::lround(vd * 16.0))) << vd;
      EXPECT_LE(std::abs(DepthImage::disparity_px(from_d.at(x, y)) - vd), 1.0 / 32.0);
    }
  }
  // Hand-picked cases: halves round away from zero, tiny values become 0 (infinitely far).
  const DepthImage h = DepthImage::from_disparity(
      (cv::Mat_<double>(1, 7) << 1.0 / 32.0, 3.0 / 32.0, 0.03, 0.0001, 10.03, 10.0 - 0.01, 1.5));
  EXPECT_EQ(h.at(0, 0), 1);
  EXPECT_EQ(h.at(1, 0), 2);
  EXPECT_EQ(h.at(2, 0), 0);
  EXPECT_EQ(h.at(3, 0), 0);
  EXPECT_EQ(h.at(4, 0), 160);
  EXPECT_EQ(h.at(5, 0), 160);
  EXPECT_EQ(h.at(6, 0), 24);
}

TEST(DepthImageDisparity, NonFiniteAndNegativeBecomeInvalid) {
  const double dnan = std::numeric_limits<double>::quiet_NaN();
  const double dinf = std::numeric_limits<double>::infinity();
  const cv::Mat f = (cv::Mat_<float>(1, 7) << kNaN, kInf, -kInf, -0.001f, -1.0f, -2048.0f, 5.0f);
  const cv::Mat d = (cv::Mat_<double>(1, 7) << dnan, dinf, -dinf, -0.001, -1.0, -1e300, 5.0);
  for (const cv::Mat& m : {f, d}) {
    const DepthImage out = DepthImage::from_disparity(m);
    for (int x = 0; x < 6; ++x) EXPECT_EQ(out.at(x, 0), DepthImage::kInvalid) << x;
    EXPECT_EQ(out.at(6, 0), 80);
  }
}

TEST(DepthImageDisparity, TooLargeForInt16Throws) {
  for (const double v : {2048.0, 2047.97, 4000.0, 1e30}) {
    SCOPED_TRACE(v);
    cv::Mat m(3, 4, CV_64FC1, cv::Scalar(1.0));
    m.at<double>(2, 1) = v;
    expect_error([&] { DepthImage::from_disparity(m); }, {"from_disparity", "(1, 2)", "2047.9375"});
    cv::Mat f;
    m.convertTo(f, CV_32F);
    expect_error([&] { DepthImage::from_disparity(f); }, {"from_disparity", "(1, 2)"});
  }
  // The largest encodable value and what rounds down to it still work.
  EXPECT_EQ(DepthImage::from_disparity((cv::Mat_<double>(1, 2) << 2047.9375, 2047.96)).at(1, 0), 32767);
}

TEST(DepthImageDisparity, RoiInputIsConverted) {
  cv::Mat big(10, 12, CV_32FC1, cv::Scalar(3.0f));
  big(cv::Rect(2, 3, 5, 4)).setTo(1.25f);
  big.at<float>(3, 2) = kInf;
  const DepthImage d = DepthImage::from_disparity(big(cv::Rect(2, 3, 5, 4)));
  EXPECT_EQ(d.width(), 5);
  EXPECT_EQ(d.height(), 4);
  EXPECT_EQ(d.at(0, 0), -16);
  EXPECT_EQ(d.at(4, 3), 20);
}

// ---- matcher output ----------------------------------------------------------------------------

TEST(DepthImageMatcher, MinDisparityZeroSharesThePixels) {
  auto gen = depthavoid::test::rng(203);
  const DepthImage src = random_depth(gen, 40, 30);
  const cv::Mat m = src.mat();
  const DepthImage d = DepthImage::from_matcher(m);
  EXPECT_EQ(d.mat().data, m.data);
  EXPECT_EQ(count_differences(d.mat(), m), 0);
  // An ROI is shared too.
  const cv::Mat roi = m(cv::Rect(3, 4, 10, 12));
  EXPECT_EQ(DepthImage::from_matcher(roi, 0).mat().data, roi.data);
  // The raw constructor shares as well.
  EXPECT_EQ(DepthImage(m).mat().data, m.data);
}

TEST(DepthImageMatcher, PositiveMinDisparityMapsNoMatchToInvalid) {
  auto gen = depthavoid::test::rng(204);
  for (const int min_disparity : {1, 4, 16, 100}) {
    SCOPED_TRACE(min_disparity);
    const int no_match = (min_disparity - 1) * 16;
    DepthImage src = random_depth(gen, 33, 21);
    std::uniform_int_distribution<int> valid(min_disparity * 16, 32767);
    for (int y = 0; y < src.height(); ++y) {
      for (int x = 0; x < src.width(); ++x) {
        if (src.at(x, y) == DepthImage::kInvalid) src.at(x, y) = static_cast<std::int16_t>(no_match);
        if (x % 3 == 0) src.at(x, y) = static_cast<std::int16_t>(valid(gen));
      }
    }
    const cv::Mat before = src.mat().clone();
    const DepthImage d = DepthImage::from_matcher(src.mat(), min_disparity);
    EXPECT_NE(d.mat().data, src.mat().data);
    EXPECT_EQ(count_differences(src.mat(), before), 0) << "input must not change";
    int mapped = 0;
    for (int y = 0; y < src.height(); ++y) {
      for (int x = 0; x < src.width(); ++x) {
        const int in = src.at(x, y);
        if (in < min_disparity * 16) {
          EXPECT_EQ(d.at(x, y), DepthImage::kInvalid) << in;
          mapped += in == no_match;
        } else {
          EXPECT_EQ(d.at(x, y), in);
        }
      }
    }
    EXPECT_GT(mapped, 0);
  }
  // Negative min_disparity: the no-match value and negative disparities become invalid.
  const DepthImage neg = DepthImage::from_matcher((cv::Mat_<std::int16_t>(1, 4) << -64, -20, 0, 5), -3);
  EXPECT_EQ(neg.at(0, 0), -16);
  EXPECT_EQ(neg.at(1, 0), -16);
  EXPECT_EQ(neg.at(2, 0), 0);
  EXPECT_EQ(neg.at(3, 0), 5);
  // doffs ≠ 0: a match at δ = 0 is a finite depth, d = 1 (nearest side), in a copy; invalid and
  // positive values as they were; a non-finite doffs is refused.
  const cv::Mat raw0 = (cv::Mat_<std::int16_t>(1, 5) << -16, 0, 1, 40, 0);
  const DepthImage with_doffs = DepthImage::from_matcher(raw0, 0, 3.5);
  EXPECT_EQ(with_doffs.mat().at<std::int16_t>(0, 0), -16);
  EXPECT_EQ(with_doffs.mat().at<std::int16_t>(0, 1), 1);
  EXPECT_EQ(with_doffs.mat().at<std::int16_t>(0, 2), 1);
  EXPECT_EQ(with_doffs.mat().at<std::int16_t>(0, 3), 40);
  EXPECT_EQ(with_doffs.mat().at<std::int16_t>(0, 4), 1);
  EXPECT_EQ(raw0.at<std::int16_t>(0, 1), 0);  // the input is unchanged
  EXPECT_EQ(DepthImage::from_matcher(raw0, 0, 0.0).mat().at<std::int16_t>(0, 1), 0);
  expect_error([&] { (void)DepthImage::from_matcher(raw0, 0, std::nan("")); }, {"doffs_px", "finite"});
}

TEST(DepthImageMatcher, RealSgbmWithMinDisparity) {
  cv::Mat left = depthavoid::test::read_image("middlebury2003-cones/left.png");
  cv::Mat right = depthavoid::test::read_image("middlebury2003-cones/right.png");
  const int min_disparity = 4;
  auto sgbm = cv::StereoSGBM::create(min_disparity, 48, 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 2);
  cv::Mat raw;
  sgbm->compute(left, right, raw);
  ASSERT_EQ(raw.type(), CV_16SC1);
  const int no_match = (min_disparity - 1) * 16;
  int no_match_count = 0;
  for (int y = 0; y < raw.rows; ++y) {
    for (int x = 0; x < raw.cols; ++x) {
      const int v = raw.at<std::int16_t>(y, x);
      ASSERT_TRUE(v == no_match || v >= min_disparity * 16) << v;
      no_match_count += v == no_match;
    }
  }
  ASSERT_GT(no_match_count, 0);
  const DepthImage d = DepthImage::from_matcher(raw, min_disparity);
  EXPECT_EQ(cv::countNonZero(d.mat() == DepthImage::kInvalid), no_match_count);
  EXPECT_EQ(cv::countNonZero(d.mat() < 0), no_match_count);
}

// ---- PFM ---------------------------------------------------------------------------------------

TEST(DepthImagePfm, SaveLoadRoundTrip) {
  TempDir dir;
  auto gen = depthavoid::test::rng(205);
  const int n = depthavoid::test::case_count(20);
  for (int i = 0; i < n; ++i) {
    const cv::Size size = random_size(gen);
    const DepthImage original = random_depth(gen, size.width, size.height);
    const std::string path = dir.file("d" + std::to_string(i) + (i % 2 ? ".pfm" : ".PFM"));
    save_depth_image(path, original);
    // The file, parsed independently: invalid is +inf, 0 is 0, d > 0 is exactly d / 16.
    const std::vector<unsigned char> bytes = read_bytes(path);
    const std::string expected_header =
        "Pf\n" + std::to_string(size.width) + " " + std::to_string(size.height) + "\n-1\n";
    ASSERT_GE(bytes.size(), expected_header.size());
    EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(expected_header.size())),
              expected_header);
    const cv::Mat parsed = parse_pfm_bytes(bytes);
    const cv::Mat read = depthavoid::read_pfm(path);
    ASSERT_EQ(read.type(), CV_32FC1);
    ASSERT_EQ(read.size(), size);
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const std::int16_t d = original.at(x, y);
        const float expected = d < 0 ? kInf : static_cast<float>(d) / 16.0f;
        EXPECT_EQ(float_bits(parsed.at<float>(y, x)), float_bits(expected)) << x << "," << y;
        EXPECT_EQ(float_bits(read.at<float>(y, x)), float_bits(expected)) << x << "," << y;
      }
    }
    // Loading gives back every valid d; every negative d becomes the library's −16.
    const DepthImage loaded = load_depth_image(path);
    cv::Mat expected = original.mat().clone();
    expected.setTo(DepthImage::kInvalid, original.mat() < 0);
    EXPECT_EQ(count_differences(loaded.mat(), expected), 0);
  }
}

TEST(DepthImagePfm, ArbitraryFloatsRoundTripBitExactly) {
  TempDir dir;
  auto gen = depthavoid::test::rng(206);
  std::uniform_int_distribution<std::uint32_t> bits;
  cv::Mat image(17, 23, CV_32FC1);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      std::uint32_t u = bits(gen);
      if ((u & 0x7f800000u) == 0x7f800000u) u &= 0xbfffffffu;  // no NaN payloads to compare
      std::memcpy(&image.at<float>(y, x), &u, 4);
    }
  }
  image.at<float>(0, 0) = kInf;
  image.at<float>(0, 1) = -kInf;
  image.at<float>(0, 2) = -0.0f;
  const std::string path = dir.file("floats.pfm");
  depthavoid::write_pfm(path, image);
  const cv::Mat back = depthavoid::read_pfm(path);
  ASSERT_EQ(back.size(), image.size());
  EXPECT_EQ(std::memcmp(back.data, image.data, image.total() * 4), 0);
  // NaN survives as NaN.
  image.at<float>(5, 5) = kNaN;
  depthavoid::write_pfm(path, image);
  EXPECT_TRUE(std::isnan(depthavoid::read_pfm(path).at<float>(5, 5)));
}

TEST(DepthImagePfm, ReadsBothEndiannessesAndBottomUpRows) {
  TempDir dir;
  cv::Mat image(3, 4, CV_32FC1);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) image.at<float>(y, x) = static_cast<float>(10 * y + x) + 0.5f;
  image.at<float>(1, 2) = kInf;
  for (const bool little : {true, false}) {
    for (const std::string scale : {"1", "1.0", "0.003922", "255"}) {
      SCOPED_TRACE(std::string(little ? "little " : "big ") + scale);
      const std::string path = dir.file("e.pfm");
      write_bytes(path, make_pfm_bytes(image, little, little ? "-" + scale : scale));
      const cv::Mat back = depthavoid::read_pfm(path);
      ASSERT_EQ(back.size(), image.size());
      EXPECT_EQ(std::memcmp(back.data, image.data, image.total() * 4), 0);
      EXPECT_EQ(back.at<float>(0, 0), 0.5f);   // top-left (last row in the file)
      EXPECT_EQ(back.at<float>(2, 3), 23.5f);  // bottom-right (first row in the file)
      const DepthImage d = load_depth_image(path);
      EXPECT_EQ(d.at(0, 0), 8);
      EXPECT_EQ(d.at(3, 2), 23 * 16 + 8);
      EXPECT_EQ(d.at(2, 1), DepthImage::kInvalid);
    }
  }
}

TEST(DepthImagePfm, MiddleburyMotorcycleGroundTruthOrientation) {
  const std::string path = depthavoid::test::data_path("middlebury2014-motorcycle/gt_disp.pfm");
  const cv::Mat gt = depthavoid::read_pfm(path);
  ASSERT_EQ(gt.cols, 741);
  ASSERT_EQ(gt.rows, 497);
  // Known pixels, from the bytes of the file parsed here.
  const cv::Mat parsed = parse_pfm_bytes(read_bytes(path));
  ASSERT_EQ(parsed.size(), gt.size());
  for (const cv::Point p : {cv::Point(0, 0), cv::Point(10, 10), cv::Point(100, 20), cv::Point(370, 250),
                            cv::Point(700, 480), cv::Point(5, 496)}) {
    EXPECT_EQ(float_bits(gt.at<float>(p)), float_bits(parsed.at<float>(p))) << p;
  }
  // The whole image agrees bit for bit.
  EXPECT_EQ(std::memcmp(gt.data, parsed.data, gt.total() * 4), 0);
  // Values read off the file once with a separate script (top-down pixel coordinates).
  EXPECT_NEAR(gt.at<float>(0, 0), 11.3639f, 1e-4);
  EXPECT_NEAR(gt.at<float>(496, 5), 59.5028f, 1e-4);
  // Top of the image is far (small disparity), bottom (the floor in front) is near.
  EXPECT_LT(gt.at<float>(0, 0), 20.0f);
  EXPECT_GT(gt.at<float>(496, 5), 50.0f);

  const DepthImage d = load_depth_image(path);
  ASSERT_EQ(d.size(), gt.size());
  int invalid = 0;
  for (int y = 0; y < gt.rows; ++y) {
    for (int x = 0; x < gt.cols; ++x) {
      const float v = gt.at<float>(y, x);
      if (std::isfinite(v)) {
        ASSERT_EQ(d.at(x, y), static_cast<int>(std::lround(static_cast<double>(v) * 16.0)));
      } else {
        ASSERT_EQ(d.at(x, y), DepthImage::kInvalid);
        ++invalid;
      }
    }
  }
  EXPECT_GT(invalid, 0);       // the file does have unknown (+inf) pixels
  EXPECT_EQ(d.at(0, 0), 182);  // round(16 * 11.3639)

  // Structural check of the orientation: SGBM on the pair agrees with the ground truth as read,
  // not with the ground truth flipped upside down.
  const DepthImage sgbm = depthavoid::test::sgbm_of_pair("middlebury2014-motorcycle");
  ASSERT_EQ(sgbm.size(), gt.size());
  cv::Mat flipped;
  cv::flip(gt, flipped, 0);
  const double as_read = median_abs_difference(gt, sgbm);
  const double upside_down = median_abs_difference(flipped, sgbm);
  EXPECT_LT(as_read, 2.0);
  EXPECT_GT(upside_down, 4.0 * as_read + 2.0);
  RecordProperty("median_abs_diff_as_read", std::to_string(as_read));
  RecordProperty("median_abs_diff_flipped", std::to_string(upside_down));
}

TEST(DepthImagePfm, MiddleburyAloeGroundTruthOrientation) {
  const std::string path = depthavoid::test::data_path("middlebury2006-aloe/gt_disp.pfm");
  const cv::Mat gt = depthavoid::read_pfm(path);
  ASSERT_EQ(gt.cols, 641);
  ASSERT_EQ(gt.rows, 555);
  const cv::Mat parsed = parse_pfm_bytes(read_bytes(path));
  EXPECT_EQ(std::memcmp(gt.data, parsed.data, gt.total() * 4), 0);
  EXPECT_EQ(gt.at<float>(0, 0), 22.0f);
  EXPECT_EQ(gt.at<float>(554, 5), 76.5f);
  const cv::Mat left = depthavoid::test::read_image("middlebury2006-aloe/left.png");
  ASSERT_EQ(left.size(), gt.size());

  const DepthImage sgbm = depthavoid::test::sgbm_of_pair("middlebury2006-aloe", {}, 112);
  cv::Mat flipped;
  cv::flip(gt, flipped, 0);
  const double as_read = median_abs_difference(gt, sgbm);
  const double upside_down = median_abs_difference(flipped, sgbm);
  EXPECT_LT(as_read, 2.0);
  EXPECT_GT(upside_down, 4.0 * as_read + 2.0);
  RecordProperty("median_abs_diff_as_read", std::to_string(as_read));
  RecordProperty("median_abs_diff_flipped", std::to_string(upside_down));
}

// ---- KITTI 16-bit PNG --------------------------------------------------------------------------

TEST(DepthImageKitti, PngRoundTrip) {
  TempDir dir;
  auto gen = depthavoid::test::rng(207);
  const int n = depthavoid::test::case_count(20);
  for (int i = 0; i < n; ++i) {
    const cv::Size size = random_size(gen);
    const DepthImage original = random_depth(gen, size.width, size.height, 4095);
    const std::string path = dir.file("k" + std::to_string(i) + ".png");
    save_depth_image(path, original);
    const cv::Mat png = cv::imread(path, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(png.type(), CV_16UC1);
    ASSERT_EQ(png.size(), size);
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const int d = original.at(x, y);
        const int v = png.at<std::uint16_t>(y, x);
        if (d < 0) {
          EXPECT_EQ(v, 0);
        } else if (d == 0) {
          EXPECT_EQ(v, 1);  // infinitely far: δ = 1/256 px, the smallest non-zero KITTI value
        } else {
          EXPECT_EQ(v, 16 * d);  // v = 256·δ
        }
      }
    }
    cv::Mat expected = original.mat().clone();
    expected.setTo(DepthImage::kInvalid, original.mat() < 0);
    EXPECT_EQ(count_differences(load_depth_image(path).mat(), expected), 0);
    EXPECT_EQ(count_differences(DepthImage::from_kitti(original.to_kitti()).mat(), expected), 0);
  }
}

TEST(DepthImageKitti, FromKittiRoundsToSixteenths) {
  // Every 16-bit value once: v = 256·y + x.
  cv::Mat v(256, 256, CV_16UC1);
  for (int i = 0; i < 65536; ++i) v.at<std::uint16_t>(i / 256, i % 256) = static_cast<std::uint16_t>(i);
  const DepthImage d = DepthImage::from_kitti(v);
  auto at = [&](int value) { return static_cast<int>(d.at(value % 256, value / 256)); };
  EXPECT_EQ(at(0), DepthImage::kInvalid);
  for (int i = 1; i < 65536; ++i) {
    // d = 16·δ = v / 16, to nearest, halves up.
    const int expected = static_cast<int>(std::floor(i / 16.0 + 0.5));
    ASSERT_EQ(at(i), expected) << "v = " << i;
  }
  EXPECT_EQ(at(1), 0);
  EXPECT_EQ(at(7), 0);
  EXPECT_EQ(at(8), 1);
  EXPECT_EQ(at(256), 16);  // δ = 1 px
  EXPECT_EQ(at(65535), 4096);
}

TEST(DepthImageKitti, TooLargeDisparityThrows) {
  TempDir dir;
  DepthImage d(5, 4, 100);
  d.at(0, 0) = 4095;
  EXPECT_EQ(d.to_kitti().at<std::uint16_t>(0, 0), 65520);
  for (const int too_large : {4096, 10000, 32767}) {
    d.at(3, 2) = static_cast<std::int16_t>(too_large);
    expect_error([&] { (void)d.to_kitti(); }, {"to_kitti", std::to_string(too_large), "(3, 2)"});
    const std::string path = dir.file("big.png");
    expect_error([&] { save_depth_image(path, d); }, {std::to_string(too_large)});
    EXPECT_FALSE(fs::exists(path));
  }
}

// ---- metric depth ------------------------------------------------------------------------------

std::vector<StereoGeometry> test_geometries() {
  StereoGeometry paper = StereoGeometry::from_fov(64, 48, 64.0 * kPi / 180.0, 0.30);
  StereoGeometry middlebury = middlebury_geometry().scaled(64, 48);
  middlebury.doffs_px = 32.778;  // keep the dataset's offset at this size for a strong test
  StereoGeometry wide = paper;
  wide.baseline_m = 1.5;
  wide.focal_px = 1800;
  wide.doffs_px = 3.25;
  return {paper, middlebury, wide};
}

TEST(DepthImageMetric, ToMetricDepthIsEquation3) {
  auto gen = depthavoid::test::rng(208);
  for (const StereoGeometry& g : test_geometries()) {
    SCOPED_TRACE(g.doffs_px);
    const DepthImage d = random_depth(gen, g.width, g.height);
    const cv::Mat z = d.to_metric_depth(g);
    ASSERT_EQ(z.type(), CV_32FC1);
    ASSERT_EQ(z.size(), d.size());
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) {
        const int raw = d.at(x, y);
        const float v = z.at<float>(y, x);
        if (raw < 0) {
          EXPECT_TRUE(std::isnan(v)) << raw;
        } else if (raw == 0) {
          EXPECT_EQ(v, kInf) << "d == 0 is infinitely far whatever doffs is";
        } else {
          const double expected = g.baseline_m * g.focal_px / (raw / 16.0 + g.doffs_px);
          EXPECT_NEAR(v, expected, 1e-6 * expected) << raw;
        }
      }
    }
  }
}

TEST(DepthImageMetric, MetresRoundTrip) {
  auto gen = depthavoid::test::rng(209);
  const int n = depthavoid::test::case_count(10);
  for (int i = 0; i < n; ++i) {
    for (const StereoGeometry& g : test_geometries()) {
      SCOPED_TRACE(g.doffs_px);
      const DepthImage d = random_depth(gen, g.width, g.height);
      const DepthImage back = DepthImage::from_metric_depth(d.to_metric_depth(g), g);
      cv::Mat expected = d.mat().clone();
      expected.setTo(DepthImage::kInvalid, d.mat() < 0);
      EXPECT_EQ(count_differences(back.mat(), expected), 0);
    }
  }
}

/// The rule of a metric conversion, checked on its result alone: d is the code of the depth
/// rounded toward the nearer side (one code less would mean a depth beyond Z), 32767 for a Z
/// nearer than the encoding holds, 0 when the disparity is ≤ 0. Tolerance: the input's own
/// precision (float: 1e-7 relative; here 1e-6).
void expect_metric_rule(double z, int d, const StereoGeometry& g, const std::string& where) {
  const auto depth_of_code = [&](double code) {
    const double s = code / 16.0 + g.doffs_px;
    return s > 0 ? g.bf() / s : std::numeric_limits<double>::infinity();
  };
  ASSERT_GE(d, 0) << where;
  ASSERT_LE(d, 32767) << where;
  if (d == 32767) {
    EXPECT_LE(z, depth_of_code(32766) * (1 + 1e-6)) << where << ": clamped, so nearer than the encoding holds";
    return;
  }
  // Never farther than Z: the code's depth is at most Z.
  EXPECT_LE(depth_of_code(d), z * (1 + 1e-6)) << where << " d = " << d;
  // Tight: one code less would read farther than Z (or d is 0).
  if (d > 0) {
    EXPECT_GT(depth_of_code(d - 1), z * (1 - 1e-6)) << where << " d = " << d;
  }
}

TEST(DepthImageMetric, FromMetresRoundsTowardTheNearerSide) {
  auto gen = depthavoid::test::rng(210);
  for (const StereoGeometry& g : test_geometries()) {
    SCOPED_TRACE(g.doffs_px);
    // Depths from half the nearest encodable one (clamped) to far beyond the farthest finite one.
    const double z_near = g.bf() / (2047.9375 + g.doffs_px);
    // Written as the nearest code 32767: nearer than the depth of code 32766.
    const double z_nearest_code = g.bf() / (32766.0 / 16.0 + g.doffs_px);
    std::uniform_real_distribution<double> log_z(std::log(0.5 * z_near), std::log(10000.0));
    cv::Mat z(g.height, g.width, CV_32FC1);
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) z.at<float>(y, x) = static_cast<float>(std::exp(log_z(gen)));
    const float specials[] = {kNaN, 0.0f, -1.0f, -kInf, kInf, -0.0f};
    for (int i = 0; i < 6; ++i) z.at<float>(1, i) = specials[i];
    depthavoid::MetricDepthCounts counts;
    const DepthImage d = DepthImage::from_metric_depth(z, g, {}, &counts);
    long nearer = 0, far = 0;
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) {
        if (y == 1 && x < 6) continue;
        const double zm = static_cast<double>(z.at<float>(y, x));
        expect_metric_rule(zm, d.at(x, y), g, "Z = " + std::to_string(zm));
        nearer += zm < z_nearest_code ? 1 : 0;
        far += d.at(x, y) == 0 ? 1 : 0;
      }
    }
    EXPECT_EQ(d.at(0, 1), DepthImage::kInvalid);  // NaN
    EXPECT_EQ(d.at(1, 1), DepthImage::kInvalid);  // 0
    EXPECT_EQ(d.at(2, 1), DepthImage::kInvalid);  // negative
    EXPECT_EQ(d.at(3, 1), DepthImage::kInvalid);  // −inf
    EXPECT_EQ(d.at(4, 1), 0);                     // +inf: infinitely far
    EXPECT_EQ(d.at(5, 1), DepthImage::kInvalid);  // −0
    EXPECT_GT(nearer, 0);
    EXPECT_EQ(counts.clamped_near, nearer);  // clamped and counted, not refused
    EXPECT_EQ(counts.invalid, 5);
    EXPECT_EQ(counts.infinitely_far, far + 1);
  }
  // The case of the report: a wall at 29.5 m with f = 385 px, b = 0.05 m reads at most 29.5 m
  // (rounding to nearest gave 30.8 m, so that τ = 30 m saw it free).
  StereoGeometry g = StereoGeometry::from_fov(64, 48, 1.0, 0.05);
  g.focal_px = 385.0;
  const DepthImage wall = DepthImage::from_metric_depth(cv::Mat(48, 64, CV_32FC1, cv::Scalar(29.5f)), g);
  EXPECT_LE(g.depth_from_disparity(wall.at(3, 3) / 16.0), 29.5);
  EXPECT_GT(g.depth_from_disparity(wall.at(3, 3) / 16.0), 25.0);
  // An infinity code for float input.
  depthavoid::MetricDepthOptions o;
  o.infinity_code = 0.0;
  cv::Mat coded(48, 64, CV_32FC1, cv::Scalar(3.0f));
  coded.at<float>(2, 2) = 0.0f;
  EXPECT_EQ(DepthImage::from_metric_depth(coded, g, o).at(2, 2), 0);
  EXPECT_EQ(DepthImage::from_metric_depth(coded, g).at(2, 2), DepthImage::kInvalid);
}

TEST(DepthImageMetric, FromMillimetres) {
  for (const StereoGeometry& g : test_geometries()) {
    SCOPED_TRACE(g.doffs_px);
    cv::Mat mm(g.height, g.width, CV_16UC1);
    // Every millimetre value cycling through the image, from 1 mm (nearer than encodable) up.
    int value = 1;
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) {
        mm.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(value);
        value = value >= 65535 - 37 ? 1 : value + 37;
      }
    }
    mm.at<std::uint16_t>(0, 0) = 0;
    mm.at<std::uint16_t>(0, 1) = 65535;
    depthavoid::MetricDepthCounts counts;
    const DepthImage d = DepthImage::from_metric_depth(mm, g, {}, &counts);
    const double z_nearest_code = g.bf() / (32766.0 / 16.0 + g.doffs_px);  // nearer: written as 32767
    long nearer = 0;
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) {
        const int v = mm.at<std::uint16_t>(y, x);
        if (v == 0) {
          EXPECT_EQ(d.at(x, y), DepthImage::kInvalid);
          continue;
        }
        expect_metric_rule(v / 1000.0, d.at(x, y), g, std::to_string(v) + " mm");
        nearer += v / 1000.0 < z_nearest_code ? 1 : 0;
      }
    }
    EXPECT_EQ(counts.invalid, 1);
    EXPECT_EQ(counts.clamped_near, nearer);
    EXPECT_GT(nearer, 0);
    // 65535 is 65.5 m unless it is the sensor's code for "beyond range".
    if (g.bf() / 65.535 - g.doffs_px > 1.0 / 16) {
      EXPECT_GT(d.at(1, 0), 0);
    }
    depthavoid::MetricDepthOptions o;
    o.infinity_code = 65535;
    EXPECT_EQ(DepthImage::from_metric_depth(mm, g, o).at(1, 0), 0);
    // Another unit: counts of 0.1 mm read as ten times nearer.
    o = {};
    o.metres_per_count = 1e-4;
    const DepthImage tenth = DepthImage::from_metric_depth(mm, g, o);
    expect_metric_rule(mm.at<std::uint16_t>(3, 3) * 1e-4, tenth.at(3, 3), g, "0.1 mm counts");
  }
  // The real Middlebury geometry: 193.001 mm · 999.421 px / Z − 32.778 px, rounded up.
  const StereoGeometry m = middlebury_geometry();
  cv::Mat mm(m.height, m.width, CV_16UC1, cv::Scalar(2000));
  mm.at<std::uint16_t>(7, 9) = 3000;
  const DepthImage d = DepthImage::from_metric_depth(mm, m);
  EXPECT_EQ(d.at(0, 0), static_cast<int>(std::ceil((193.001 * 999.421 / 2000.0 - 32.778) * 16.0)));
  EXPECT_EQ(d.at(9, 7), static_cast<int>(std::ceil((193.001 * 999.421 / 3000.0 - 32.778) * 16.0)));
  // Beyond bf / doffs (about 5.9 m) the disparity would be negative: infinitely far.
  mm.at<std::uint16_t>(0, 0) = 6000;
  EXPECT_EQ(DepthImage::from_metric_depth(mm, m).at(0, 0), 0);
}

// The converter writes into the caller's image: the same buffer frame after frame, reallocated
// only for another size; bad options are named.
TEST(DepthImageMetric, ConverterWritesIntoTheCallersImage) {
  const StereoGeometry g = StereoGeometry::from_fov(64, 48, 1.1, 0.3);
  const depthavoid::MetricDepthConverter converter(g);
  DepthImage out(64, 48);
  const std::int16_t* buffer = out.row(0);
  converter.convert(cv::Mat(48, 64, CV_32FC1, cv::Scalar(4.0f)), out);
  converter.convert(cv::Mat(48, 64, CV_16UC1, cv::Scalar(4000)), out);
  EXPECT_EQ(out.row(0), buffer);
  EXPECT_EQ(out.at(5, 5), DepthImage::from_metric_depth(cv::Mat(48, 64, CV_16UC1, cv::Scalar(4000)), g).at(5, 5));
  DepthImage empty;
  converter.convert(cv::Mat(48, 64, CV_16UC1, cv::Scalar(4000)), empty);
  EXPECT_EQ(empty.width(), 64);
  depthavoid::MetricDepthOptions bad;
  bad.metres_per_count = 0;
  expect_error([&] { depthavoid::MetricDepthConverter(g, bad); }, {"metres_per_count"});
  bad = {};
  bad.infinity_code = std::numeric_limits<double>::infinity();
  expect_error([&] { depthavoid::MetricDepthConverter(g, bad); }, {"infinity_code"});
  expect_error([&] { converter.convert(cv::Mat(48, 64, CV_8UC1, cv::Scalar(4)), out); }, {"CV_32FC1", "CV_16UC1"});
}

TEST(DepthImageMetric, SizeMismatchWithGeometryThrows) {
  const StereoGeometry g = StereoGeometry::from_fov(64, 48, 1.1, 0.3);
  const cv::Mat z(48, 63, CV_32FC1, cv::Scalar(5.0f));
  expect_error([&] { DepthImage::from_metric_depth(z, g); }, {"from_metric_depth", "63x48", "64x48"});
  const cv::Mat mm(47, 64, CV_16UC1, cv::Scalar(5000));
  expect_error([&] { DepthImage::from_metric_depth(mm, g); }, {"from_metric_depth", "64x47", "64x48"});
  const DepthImage d(32, 24, 100);
  expect_error([&] { (void)d.to_metric_depth(g); }, {"to_metric_depth", "32x24", "64x48"});
  // An invalid geometry is rejected too.
  StereoGeometry bad = g;
  bad.focal_px = 0;
  expect_error([&] { DepthImage::from_metric_depth(cv::Mat(48, 64, CV_32FC1, cv::Scalar(1.0f)), bad); }, {"focal_px"});
  expect_error([&] { (void)DepthImage(64, 48, 100).to_metric_depth(bad); }, {"focal_px"});
}

// ---- .dimg -------------------------------------------------------------------------------------

TEST(DepthImageDimg, EveryInt16ValueSurvives) {
  TempDir dir;
  auto gen = depthavoid::test::rng(211);
  std::vector<int> values(65536);
  std::iota(values.begin(), values.end(), -32768);
  std::shuffle(values.begin(), values.end(), gen);
  DepthImage all(256, 256);
  for (int i = 0; i < 65536; ++i)
    all.at(i % 256, i / 256) = static_cast<std::int16_t>(values[static_cast<std::size_t>(i)]);
  const std::string path = dir.file("all.dimg");
  save_depth_image(path, all);
  const DepthImage back = load_depth_image(path);
  EXPECT_EQ(count_differences(back.mat(), all.mat()), 0);
  EXPECT_EQ(read_dimg(path).mat().type(), CV_16SC1);

  // The file, parsed independently: header line, then little-endian int16, row-major.
  const std::vector<unsigned char> bytes = read_bytes(path);
  const std::string header = "DEPTHAVOID-DIMG 1 256 256\n";
  ASSERT_EQ(bytes.size(), header.size() + 65536u * 2u);
  EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(header.size())), header);
  for (int i = 0; i < 65536; i += 97) {
    const std::size_t o = header.size() + 2u * static_cast<std::size_t>(i);
    const auto u = static_cast<std::uint16_t>(bytes[o] | (bytes[o + 1] << 8));
    std::int16_t v;
    std::memcpy(&v, &u, 2);
    EXPECT_EQ(v, values[static_cast<std::size_t>(i)]);
  }
}

TEST(DepthImageDimg, RandomImagesKeepInvalidOtherNegativesAndZeroApart) {
  TempDir dir;
  auto gen = depthavoid::test::rng(212);
  const int n = depthavoid::test::case_count(30);
  for (int i = 0; i < n; ++i) {
    const cv::Size size = random_size(gen) + cv::Size(1, 1);
    DepthImage d = random_depth(gen, size.width, size.height);
    d.at(0, 0) = -16;
    d.at(size.width - 1, 0) = 0;
    d.at(0, size.height - 1) = -1;
    const std::string path = dir.file("r" + std::to_string(i) + ".dimg");
    write_dimg(path, d);
    const DepthImage back = read_dimg(path);
    ASSERT_EQ(back.size(), d.size());
    EXPECT_EQ(count_differences(back.mat(), d.mat()), 0);
    EXPECT_EQ(back.at(0, 0), -16);
    EXPECT_EQ(back.at(0, size.height - 1), -1);
    EXPECT_EQ(back.at(size.width - 1, 0), 0);
  }
  // An ROI is written as its own pixels.
  DepthImage big(20, 10, 5);
  big.mat()(cv::Rect(2, 3, 4, 5)).setTo(-3);
  big.at(2, 3) = 0;
  const DepthImage roi(big.mat()(cv::Rect(2, 3, 4, 5)));
  const std::string path = dir.file("roi.dimg");
  save_depth_image(path, roi);
  EXPECT_EQ(count_differences(load_depth_image(path).mat(), roi.mat()), 0);
}

// ---- bad input ---------------------------------------------------------------------------------

TEST(DepthImageErrors, WrongTypesAndChannels) {
  const cv::Mat s16c2(4, 4, CV_16SC2, cv::Scalar::all(0));
  const cv::Mat u16(4, 4, CV_16UC1, cv::Scalar(0));
  const cv::Mat u16c3(4, 4, CV_16UC3, cv::Scalar::all(0));
  const cv::Mat f32(4, 4, CV_32FC1, cv::Scalar(1));
  const cv::Mat f32c2(4, 4, CV_32FC2, cv::Scalar::all(1));
  const cv::Mat f64(4, 4, CV_64FC1, cv::Scalar(1));
  const cv::Mat u8(4, 4, CV_8UC1, cv::Scalar(0));
  const cv::Mat u8c3(4, 4, CV_8UC3, cv::Scalar::all(0));
  const cv::Mat s32(4, 4, CV_32SC1, cv::Scalar(0));

  for (const cv::Mat& m : {s16c2, u16, f32, u8, u8c3, s32}) {
    SCOPED_TRACE(cv::typeToString(m.type()));
    expect_error([&] { DepthImage{m}; }, {"DepthImage", "CV_16SC1", cv::typeToString(m.type())});
    expect_error([&] { DepthImage::from_matcher(m); }, {"from_matcher", "CV_16SC1", cv::typeToString(m.type())});
    expect_error([&] { DepthImage::from_matcher(m, 3); }, {"from_matcher", "CV_16SC1"});
  }
  for (const cv::Mat& m : {f32c2, u16, u8, s32, s16c2}) {
    SCOPED_TRACE(cv::typeToString(m.type()));
    expect_error([&] { DepthImage::from_disparity(m); }, {"from_disparity", "CV_32FC1", cv::typeToString(m.type())});
  }
  const StereoGeometry g = StereoGeometry::from_fov(4, 4, 1.0, 0.3);
  for (const cv::Mat& m : {f64, f32c2, u16c3, u8, s16c2}) {
    SCOPED_TRACE(cv::typeToString(m.type()));
    expect_error([&] { DepthImage::from_metric_depth(m, g); },
                 {"from_metric_depth", "CV_32FC1", "CV_16UC1", cv::typeToString(m.type())});
  }
  for (const cv::Mat& m : {u16c3, s16c2, f32, u8}) {
    SCOPED_TRACE(cv::typeToString(m.type()));
    expect_error([&] { DepthImage::from_kitti(m); }, {"from_kitti", "CV_16UC1", cv::typeToString(m.type())});
  }
  for (const cv::Mat& m : {f64, u16, s16c2}) {
    expect_error([&] { depthavoid::write_pfm("unused.pfm", m); }, {"write_pfm", "CV_32FC1"});
  }
  expect_error([] { DepthImage::from_matcher(cv::Mat(2, 2, CV_16SC1, cv::Scalar(0)), 5000); },
               {"min_disparity", "5000"});
  // The pixels of a DepthImage replaced by something else through mat(): conversions refuse.
  DepthImage spoiled(4, 4);
  spoiled.mat() = u8;
  expect_error([&] { (void)spoiled.to_disparity(); }, {"CV_16SC1", "CV_8UC1"});
  expect_error([&] { (void)spoiled.to_kitti(); }, {"CV_16SC1", "CV_8UC1"});
  expect_error([&] { (void)spoiled.to_metric_depth(g); }, {"CV_16SC1", "CV_8UC1"});
  expect_error([&] { save_depth_image("unused.dimg", spoiled); }, {"CV_16SC1", "CV_8UC1"});
}

TEST(DepthImageErrors, EmptyImages) {
  const cv::Mat empty;
  const StereoGeometry g = StereoGeometry::from_fov(4, 4, 1.0, 0.3);
  expect_error([&] { DepthImage{empty}; }, {"empty"});
  expect_error([&] { DepthImage::from_matcher(empty); }, {"from_matcher", "empty"});
  expect_error([&] { DepthImage::from_disparity(empty); }, {"from_disparity", "empty"});
  expect_error([&] { DepthImage::from_disparity(cv::Mat(0, 5, CV_32FC1)); }, {"empty"});
  expect_error([&] { DepthImage::from_metric_depth(empty, g); }, {"from_metric_depth", "empty"});
  expect_error([&] { DepthImage::from_kitti(empty); }, {"from_kitti", "empty"});
  expect_error([&] { depthavoid::write_pfm("unused.pfm", empty); }, {"write_pfm", "empty"});
  const DepthImage none;
  expect_error([&] { (void)none.to_disparity(); }, {"to_disparity", "empty"});
  expect_error([&] { (void)none.to_kitti(); }, {"to_kitti", "empty"});
  expect_error([&] { (void)none.to_metric_depth(g); }, {"to_metric_depth", "empty"});
  expect_error([&] { save_depth_image("unused.pfm", none); }, {"save", "empty"});
  expect_error([&] { write_dimg("unused.dimg", none); }, {"write_dimg", "empty"});
  expect_error([] { DepthImage(0, 5); }, {"width"});
  expect_error([] { DepthImage(5, -1); }, {"height"});
}

TEST(DepthImageErrors, BadPfmFiles) {
  TempDir dir;
  const std::string good = dir.file("good.pfm");
  save_depth_image(good, DepthImage(9, 7, 40));
  const std::vector<unsigned char> bytes = read_bytes(good);

  // Truncated data: cut the file at several places inside the pixels.
  for (const std::size_t keep : {bytes.size() - 1, bytes.size() - 4 * 9, bytes.size() / 2,
                                 static_cast<std::size_t>(std::string("Pf\n9 7\n-1\n").size())}) {
    SCOPED_TRACE(keep);
    const std::string path = dir.file("cut.pfm");
    write_bytes(path, std::vector<unsigned char>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(keep)));
    expect_error([&] { depthavoid::read_pfm(path); }, {path, "truncated"});
    expect_error([&] { load_depth_image(path); }, {path, "truncated"});
  }
  // Truncated inside the header.
  for (const std::string& text : {std::string("Pf\n9"), std::string("Pf\n9 7"), std::string("Pf"), std::string("")}) {
    SCOPED_TRACE(text);
    const std::string path = dir.file("header.pfm");
    write_text(path, text);
    expect_error([&] { depthavoid::read_pfm(path); }, {path});
  }
  // Malformed headers.
  for (const std::string& header :
       {std::string("Pf\nabc 7\n-1\n"), std::string("Pf\n9 x\n-1\n"), std::string("Pf\n9 7\nscale\n"),
        std::string("Pf\n-9 7\n-1\n"), std::string("Pf\n9 0\n-1\n"), std::string("Pf\n9 7\n0\n"),
        std::string("Pf\n99999 7\n-1\n")}) {
    SCOPED_TRACE(header);
    const std::string path = dir.file("bad.pfm");
    std::vector<unsigned char> b(header.begin(), header.end());
    b.resize(b.size() + 9 * 7 * 4, 0);
    write_bytes(path, b);
    expect_error([&] { depthavoid::read_pfm(path); }, {path, "malformed PFM header"});
  }
  // Not a PFM at all, and a colour PFM.
  {
    const std::string path = dir.file("p5.pfm");
    write_text(path, "P5\n9 7\n255\n");
    expect_error([&] { load_depth_image(path); }, {path, "not a PFM"});
    const std::string colour = dir.file("colour.pfm");
    std::vector<unsigned char> b = bytes;
    b[1] = 'F';  // "PF": three channels
    write_bytes(colour, b);
    expect_error([&] { depthavoid::read_pfm(colour); }, {colour, "colour", "PF"});
    expect_error([&] { load_depth_image(colour); }, {colour, "colour"});
  }
}

TEST(DepthImageErrors, BadDimgFiles) {
  TempDir dir;
  const std::string good = dir.file("good.dimg");
  save_depth_image(good, DepthImage(9, 7, 40));
  const std::vector<unsigned char> bytes = read_bytes(good);
  const std::size_t header_size = std::string("DEPTHAVOID-DIMG 1 9 7\n").size();
  ASSERT_EQ(bytes.size(), header_size + 9u * 7u * 2u);
  for (const std::size_t keep : {bytes.size() - 1, bytes.size() - 18, header_size + 1, header_size}) {
    SCOPED_TRACE(keep);
    const std::string path = dir.file("cut.dimg");
    write_bytes(path, std::vector<unsigned char>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(keep)));
    expect_error([&] { read_dimg(path); }, {path, "truncated"});
    expect_error([&] { load_depth_image(path); }, {path, "truncated"});
  }
  struct Case {
    std::string header;
    std::string fragment;
  };
  const Case cases[] = {
      {"DEPTHAVOID-DIMG 1 abc 7\n", "malformed"},
      {"DEPTHAVOID-DIMG 1 9\n", "malformed"},
      {"DEPTHAVOID-DIMG 1 0 7\n", "malformed"},
      {"DEPTHAVOID-DIMG 1 9 -7\n", "malformed"},
      {"DEPTHAVOID-DIMG 1 99999 7\n", "malformed"},
      {"DEPTHAVOID-DIMG 2 9 7\n", "version 2"},
      {"DEPTHAVOID-DIMG x 9 7\n", "version"},
      {"DEPTHAVOID-IMG 1 9 7\n", "not a .dimg"},
      {"Pf\n9 7\n-1\n", "not a .dimg"},
      {"", "empty"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.header);
    const std::string path = dir.file("bad.dimg");
    std::vector<unsigned char> b(c.header.begin(), c.header.end());
    if (!b.empty()) b.resize(b.size() + 9 * 7 * 2, 0);
    write_bytes(path, b);
    expect_error([&] { read_dimg(path); }, {path, c.fragment});
  }
}

TEST(DepthImageErrors, BadPngFiles) {
  TempDir dir;
  auto gen = depthavoid::test::rng(213);
  const std::string good = dir.file("good.png");
  save_depth_image(good, random_depth(gen, 64, 48, 4095));
  const std::vector<unsigned char> bytes = read_bytes(good);
  ASSERT_GT(bytes.size(), 100u);
  for (const std::size_t keep : {bytes.size() / 2, std::size_t{40}, std::size_t{8}, std::size_t{0}}) {
    SCOPED_TRACE(keep);
    const std::string path = dir.file("cut.png");
    write_bytes(path, std::vector<unsigned char>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(keep)));
    expect_error([&] { load_depth_image(path); }, {path, "PNG"});
  }
  {
    const std::string path = dir.file("garbage.png");
    std::vector<unsigned char> garbage(1000);
    std::uniform_int_distribution<int> byte(0, 255);
    for (auto& b : garbage) b = static_cast<unsigned char>(byte(gen));
    write_bytes(path, garbage);
    expect_error([&] { load_depth_image(path); }, {path, "PNG"});
  }
  // A readable PNG that is not KITTI 16-bit: the 8-bit Middlebury 2003 ground truth.
  expect_error([] { load_depth_image(depthavoid::test::data_path("middlebury2003-cones/gt_disp.png")); },
               {"from_kitti", "CV_16UC1", "CV_8UC1"});
}

TEST(DepthImageErrors, UnknownExtensionsAndMissingFiles) {
  TempDir dir;
  const DepthImage d(4, 3, 16);
  for (const std::string name : {"depth.txt", "depth.jpg", "depth", "dir.pfm/depth", "depth.pfm.bak"}) {
    SCOPED_TRACE(name);
    const std::string path = dir.file(name);
    expect_error([&] { load_depth_image(path); }, {"load", path, "extension"});
    expect_error([&] { save_depth_image(path, d); }, {"save", path, "extension"});
  }
  EXPECT_FALSE(fs::exists(dir.file("depth.txt")));
  for (const std::string name : {"missing.pfm", "missing.png", "missing.dimg", "missing.PNG"}) {
    SCOPED_TRACE(name);
    const std::string path = dir.file(name);
    expect_error([&] { load_depth_image(path); }, {path, "cannot open"});
  }
  const std::string missing = dir.file("missing.pfm");
  expect_error([&] { depthavoid::read_pfm(missing); }, {missing});
  expect_error([&] { read_dimg(dir.file("missing.dimg")); }, {dir.file("missing.dimg")});
  // Writing into a directory that does not exist.
  for (const std::string name : {"no/such/dir/d.pfm", "no/such/dir/d.dimg", "no/such/dir/d.png"}) {
    SCOPED_TRACE(name);
    const std::string path = dir.file(name);
    expect_error([&] { save_depth_image(path, d); }, {path});
  }
  // Upper-case extensions are recognised.
  save_depth_image(dir.file("upper.DIMG"), d);
  EXPECT_EQ(count_differences(load_depth_image(dir.file("upper.DIMG")).mat(), d.mat()), 0);
  save_depth_image(dir.file("upper.PNG"), d);
  EXPECT_EQ(count_differences(load_depth_image(dir.file("upper.PNG")).mat(), d.mat()), 0);
}

}  // namespace
