// Tests of selectors/tracker.hpp (src/tracker.cpp): target tracking by pyramidal Lucas–Kanade
// (paper §4.3.2, eq. 15) — known sub-pixel shifts of textured images, points that leave the
// view, no previous frame, textureless images, the real RubberWhale pair forward and back, and
// input errors.

#include "depthavoid/core/selectors/tracker.hpp"  // first: the header must compile on its own

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <initializer_list>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "test_support.hpp"

namespace {

using depthavoid::Error;
using depthavoid::TargetTracker;
using depthavoid::TrackerConfig;
using Eigen::Vector2d;

using depthavoid::test::error_message;
using depthavoid::test::expect_error;

/// A smooth random texture (CV_32F, values spread over 0..255): Gaussian-blurred uniform noise.
cv::Mat smooth_texture(std::uint64_t salt, int w, int h, double sigma = 2.0) {
  auto rng = depthavoid::test::rng(salt);
  std::uniform_real_distribution<float> u(0.0f, 255.0f);
  cv::Mat noise(h, w, CV_32F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) noise.at<float>(y, x) = u(rng);
  cv::Mat smooth;
  cv::GaussianBlur(noise, smooth, cv::Size(), sigma);
  cv::normalize(smooth, smooth, 10.0, 245.0, cv::NORM_MINMAX);
  return smooth;
}

/// `image` moved by (dx, dy): the content at p is at p + (dx, dy) afterwards.
cv::Mat shifted(const cv::Mat& image, double dx, double dy, int interpolation = cv::INTER_CUBIC) {
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::Mat out;
  cv::warpAffine(image, out, m, image.size(), interpolation, cv::BORDER_REFLECT_101);
  return out;
}

cv::Mat to_gray8(const cv::Mat& m) {
  cv::Mat out;
  m.convertTo(out, CV_8U);
  return out;
}

/// A pair of frames of size w×h cut out of the middle of a larger image, the second shifted by
/// (dx, dy): no border effects of the shift inside the frames.
std::pair<cv::Mat, cv::Mat> shifted_pair(const cv::Mat& big, int margin, double dx, double dy,
                                         int interpolation = cv::INTER_CUBIC) {
  const cv::Rect roi(margin, margin, big.cols - 2 * margin, big.rows - 2 * margin);
  const cv::Mat moved = shifted(big, dx, dy, interpolation);
  return {to_gray8(big(roi).clone()), to_gray8(moved(roi).clone())};
}

TargetTracker tracker_of(const cv::Mat& first, const cv::Mat& second, const TrackerConfig& config = {}) {
  TargetTracker t(config);
  t.push_frame(first);
  t.push_frame(second);
  return t;
}

// ---- known shifts ----------------------------------------------------------------------------

constexpr int kW = 320, kH = 240, kMargin = 40;

/// Tracks a grid of interior points and checks each lands within `tolerance` of p + (dx, dy).
void expect_shift_recovered(const TargetTracker& t, double dx, double dy, double tolerance) {
  for (int y = 50; y <= kH - 50; y += 35) {
    for (int x = 50; x <= kW - 50; x += 44) {
      const Vector2d p(x + 0.37, y - 0.21);  // sub-pixel start points too
      const std::optional<Vector2d> q = t.track(p);
      ASSERT_TRUE(q.has_value()) << "lost (" << p.transpose() << ") shift " << dx << "," << dy;
      EXPECT_NEAR(q->x(), p.x() + dx, tolerance) << "p = " << p.transpose() << " shift " << dx << "," << dy;
      EXPECT_NEAR(q->y(), p.y() + dy, tolerance) << "p = " << p.transpose() << " shift " << dx << "," << dy;
    }
  }
}

TEST(TargetTracker, RecoversAKnownSubPixelShift) {
  const cv::Mat big = smooth_texture(0x7AC0, kW + 2 * kMargin, kH + 2 * kMargin);
  const auto [a, b] = shifted_pair(big, kMargin, 2.3, -1.7);
  ASSERT_EQ(a.size(), cv::Size(kW, kH));
  const TargetTracker t = tracker_of(a, b);
  ASSERT_TRUE(t.has_previous());
  expect_shift_recovered(t, 2.3, -1.7, 0.1);
  // Zero shift: the same frame twice tracks every point onto itself.
  const TargetTracker still = tracker_of(a, a);
  const std::optional<Vector2d> q = still.track({123.4, 98.7});
  ASSERT_TRUE(q.has_value());
  EXPECT_NEAR(q->x(), 123.4, 0.01);
  EXPECT_NEAR(q->y(), 98.7, 0.01);
}

// A camera driver that hands out views into one reused buffer: each frame is an ROI of the same
// memory, overwritten by the next. The tracker must not keep a reference to it: the 2 px shift
// between the frames must still read as 2 px after the buffer holds the second frame (it read
// as 0 px when the image pyramid reused the caller's ROI as its level 0: the argument meant to
// switch that off had been passed as withDerivatives).
TEST(TargetTracker, IndependentOfTheCallersReusedBuffer) {
  const cv::Mat big = smooth_texture(0x7ACA, kW + 2 * kMargin, kH + 2 * kMargin);
  const auto [a, b] = shifted_pair(big, kMargin, 2.0, 0.0);
  cv::Mat driver(kH + 64, kW + 64, CV_8UC1, cv::Scalar(0));  // the driver's buffer, with a border
  cv::Mat view = driver(cv::Rect(32, 32, kW, kH));
  TargetTracker t;
  a.copyTo(view);
  t.push_frame(view);
  b.copyTo(view);  // the driver writes the next frame into the same memory
  t.push_frame(view);
  expect_shift_recovered(t, 2.0, 0.0, 0.1);
}

TEST(TargetTracker, RecoversRandomShiftsUpToEightPixels) {
  const cv::Mat big = smooth_texture(0x7AC1, kW + 2 * kMargin, kH + 2 * kMargin);
  auto rng = depthavoid::test::rng(0x7AC2);
  std::uniform_real_distribution<double> s(-8.0, 8.0);
  for (int c = 0; c < depthavoid::test::case_count(12); ++c) {
    const double dx = s(rng), dy = s(rng);
    const auto [a, b] = shifted_pair(big, kMargin, dx, dy, c % 2 == 0 ? cv::INTER_CUBIC : cv::INTER_LINEAR);
    expect_shift_recovered(tracker_of(a, b), dx, dy, 0.1);
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(TargetTracker, RecoversAShiftOfTheRubberWhaleImage) {
  // The real image, shifted by (2.3, −1.7) with cubic interpolation, at its strongest corners.
  const cv::Mat whale = depthavoid::test::read_image("middlebury-flow-rubberwhale/rubberwhale1.png");
  cv::Mat whale_f;
  whale.convertTo(whale_f, CV_32F);
  constexpr int margin = 30;
  const auto [a, b] = shifted_pair(whale_f, margin, 2.3, -1.7);
  std::vector<cv::Point2f> corners;
  cv::Mat mask = cv::Mat::zeros(a.size(), CV_8U);
  mask(cv::Rect(25, 25, a.cols - 50, a.rows - 50)).setTo(255);
  cv::goodFeaturesToTrack(a, corners, 25, 0.05, 20.0, mask);
  ASSERT_GE(corners.size(), 15u);
  const TargetTracker t = tracker_of(a, b);
  for (const cv::Point2f& c : corners) {
    const std::optional<Vector2d> q = t.track({c.x, c.y});
    ASSERT_TRUE(q.has_value()) << c;
    EXPECT_NEAR(q->x(), c.x + 2.3, 0.1) << c;
    EXPECT_NEAR(q->y(), c.y - 1.7, 0.1) << c;
  }
}

// ---- lost tracks -----------------------------------------------------------------------------

TEST(TargetTracker, APointMovedOutOfViewIsLost) {
  const cv::Mat big = smooth_texture(0x7AC3, kW + 2 * kMargin, kH + 2 * kMargin);
  struct Case {
    double x, y, dx, dy;
  };
  // Points 5–6 px inside a border, moved 12 px across it: their content is off the frame.
  const Case cases[] = {
      {kW - 6.0, 120.0, 12.0, 0.0},  // out on the right
      {5.0, 120.0, -12.0, 0.0},      // left
      {160.0, 5.0, 0.0, -12.0},      // top
      {160.0, kH - 6.0, 0.0, 12.0},  // bottom
      {kW - 6.0, kH - 6.0, 10.0, 9.0},  // bottom-right corner
  };
  for (const Case& c : cases) {
    const auto [a, b] = shifted_pair(big, kMargin, c.dx, c.dy);
    const TargetTracker t = tracker_of(a, b);
    EXPECT_FALSE(t.track({c.x, c.y}).has_value()) << "(" << c.x << ", " << c.y << ") moved by (" << c.dx << ", "
                                                  << c.dy << ") is still tracked";
    // The frames themselves are fine: an interior point follows the same shift.
    const std::optional<Vector2d> q = t.track({160.0, 120.0});
    ASSERT_TRUE(q.has_value());
    EXPECT_NEAR(q->x(), 160.0 + c.dx, 0.1);
    EXPECT_NEAR(q->y(), 120.0 + c.dy, 0.1);
    // A point that starts outside the frame is never tracked.
    EXPECT_FALSE(t.track({-30.0, 120.0}).has_value());
    EXPECT_FALSE(t.track({160.0, kH + 40.0}).has_value());
  }
}

TEST(TargetTracker, NoPreviousFrameGivesNothing) {
  const cv::Mat big = smooth_texture(0x7AC4, kW, kH);
  const cv::Mat a = to_gray8(big);
  TargetTracker t;
  EXPECT_FALSE(t.has_previous());
  EXPECT_FALSE(t.track({100, 100}).has_value());  // no frame at all
  t.push_frame(a);
  EXPECT_FALSE(t.has_previous());
  EXPECT_FALSE(t.track({100, 100}).has_value());  // one frame
  t.push_frame(a);
  EXPECT_TRUE(t.has_previous());
  EXPECT_TRUE(t.track({100, 100}).has_value());
  t.reset();
  EXPECT_FALSE(t.has_previous());
  EXPECT_FALSE(t.track({100, 100}).has_value());  // forgotten
  t.push_frame(a);
  EXPECT_FALSE(t.track({100, 100}).has_value());  // one frame after the reset
  t.push_frame(a);
  EXPECT_TRUE(t.track({100, 100}).has_value());
}

TEST(TargetTracker, TexturelessImageIsLost) {
  // A constant image has no gradient: Lucas–Kanade's 2×2 gradient matrix is zero, its smallest
  // eigenvalue is below OpenCV's minEigThreshold and the flow fails (status 0) — lost, whatever
  // the forward–backward setting.
  const cv::Mat flat(kH, kW, CV_8U, cv::Scalar(128));
  const cv::Mat flat2(kH, kW, CV_8U, cv::Scalar(140));
  for (double fb : {1.0, 0.0}) {
    TrackerConfig config;
    config.max_forward_backward_error_px = fb;
    for (const cv::Mat& second : {flat, flat2}) {
      const TargetTracker t = tracker_of(flat, second, config);
      for (const Vector2d& p : {Vector2d(160, 120), Vector2d(10.5, 200.25), Vector2d(0, 0)}) {
        EXPECT_FALSE(t.track(p).has_value()) << "fb " << fb << " p " << p.transpose();
      }
    }
  }
  // A textured image with one large flat patch: a point in the middle of the patch (farther from
  // any texture than the window reaches) is lost too, one on the texture is tracked.
  cv::Mat textured = to_gray8(smooth_texture(0x7AC5, kW, kH));
  textured(cv::Rect(100, 60, 120, 120)).setTo(90);
  const TargetTracker t = tracker_of(textured, textured);
  EXPECT_FALSE(t.track({160, 120}).has_value());
  EXPECT_TRUE(t.track({40, 40}).has_value());
}

TEST(TargetTracker, ForwardBackwardCheckOffStillTracks) {
  const cv::Mat big = smooth_texture(0x7AC6, kW + 2 * kMargin, kH + 2 * kMargin);
  const auto [a, b] = shifted_pair(big, kMargin, -3.6, 4.1);
  TrackerConfig config;
  config.max_forward_backward_error_px = 0.0;  // switched off
  expect_shift_recovered(tracker_of(a, b, config), -3.6, 4.1, 0.1);
  config.max_forward_backward_error_px = -1.0;
  expect_shift_recovered(tracker_of(a, b, config), -3.6, 4.1, 0.1);
}

TEST(TargetTracker, TinyImagesDoNotThrow) {
  // Images smaller than the window and than the pyramid asks for: OpenCV builds fewer levels;
  // the tracker must neither throw nor report a point off the image.
  for (int s : {1, 2, 3, 5, 8, 13, 21, 30}) {
    cv::Mat a = to_gray8(smooth_texture(0x7AC9 + static_cast<std::uint64_t>(s), s, s, 1.0));
    TargetTracker t;
    ASSERT_NO_THROW(t.push_frame(a));
    ASSERT_NO_THROW(t.push_frame(a));
    std::optional<Vector2d> q;
    ASSERT_NO_THROW(q = t.track({0.5 * (s - 1), 0.5 * (s - 1)}));
    if (q) {
      EXPECT_GE(q->x(), 0.0);
      EXPECT_GE(q->y(), 0.0);
      EXPECT_LE(q->x(), s - 1.0);
      EXPECT_LE(q->y(), s - 1.0);
    }
  }
}

// ---- the real RubberWhale pair ---------------------------------------------------------------

TEST(TargetTracker, RubberWhaleForwardThenBackwardReturns) {
  const cv::Mat f1 = depthavoid::test::read_image("middlebury-flow-rubberwhale/rubberwhale1.png");
  const cv::Mat f2 = depthavoid::test::read_image("middlebury-flow-rubberwhale/rubberwhale2.png");
  ASSERT_EQ(f1.size(), f2.size());
  ASSERT_EQ(f1.type(), CV_8UC1);
  std::vector<cv::Point2f> corners;
  cv::Mat mask = cv::Mat::zeros(f1.size(), CV_8U);
  mask(cv::Rect(30, 30, f1.cols - 60, f1.rows - 60)).setTo(255);
  cv::goodFeaturesToTrack(f1, corners, 40, 0.02, 15.0, mask);
  ASSERT_GE(corners.size(), 30u);
  const TargetTracker forward = tracker_of(f1, f2);
  const TargetTracker backward = tracker_of(f2, f1);
  size_t returned = 0;
  for (const cv::Point2f& c : corners) {
    const Vector2d p(c.x, c.y);
    const std::optional<Vector2d> q = forward.track(p);
    if (!q) continue;  // an occluded corner may be lost; most are not (below)
    EXPECT_LT((*q - p).norm(), 15.0) << "implausible motion at " << p.transpose();
    const std::optional<Vector2d> back = backward.track(*q);
    ASSERT_TRUE(back.has_value()) << "forward track " << q->transpose() << " of " << p.transpose()
                                  << " is lost backwards";
    EXPECT_LT((*back - p).norm(), 0.5) << "start " << p.transpose() << " forward " << q->transpose() << " back "
                                       << back->transpose();
    ++returned;
  }
  EXPECT_GE(returned, corners.size() * 9 / 10) << returned << " of " << corners.size();
  // Some of the scene moves: the pair is not identical.
  EXPECT_GT(cv::norm(f1, f2, cv::NORM_L1), 0.0);
}

// ---- errors ----------------------------------------------------------------------------------

TEST(TargetTracker, BadInputThrows) {
  const cv::Mat good = to_gray8(smooth_texture(0x7AC7, kW, kH));
  TargetTracker t;
  expect_error([&] { t.push_frame(cv::Mat(kH, kW, CV_8UC3, cv::Scalar(1, 2, 3))); },
               {"TargetTracker::push_frame", "8-bit one-channel", std::to_string(CV_8UC3)});
  expect_error([&] { t.push_frame(cv::Mat(kH, kW, CV_16U, cv::Scalar(1000))); },
               {"TargetTracker::push_frame", std::to_string(CV_16U)});
  expect_error([&] { t.push_frame(cv::Mat(kH, kW, CV_32F, cv::Scalar(0.5))); }, {"TargetTracker::push_frame"});
  expect_error([&] { t.push_frame(cv::Mat()); }, {"TargetTracker::push_frame", "empty"});
  EXPECT_FALSE(t.has_previous());
  // A size change without reset().
  t.push_frame(good);
  cv::Mat smaller;
  cv::resize(good, smaller, cv::Size(kW / 2, kH / 2));
  expect_error([&] { t.push_frame(smaller); },
               {"TargetTracker::push_frame", "320x240", "160x120", "reset()"});
  // The failed calls changed nothing: the next good frame pairs with the first.
  t.push_frame(good);
  ASSERT_TRUE(t.has_previous());
  const std::optional<Vector2d> q = t.track({100.5, 80.5});
  ASSERT_TRUE(q.has_value());
  EXPECT_NEAR(q->x(), 100.5, 0.01);
  EXPECT_NEAR(q->y(), 80.5, 0.01);
  expect_error([&] { t.push_frame(smaller); }, {"image size changed"});
  expect_error([&] { t.push_frame(cv::Mat(kH, kW, CV_8UC3)); }, {"TargetTracker::push_frame"});
  // After reset() a new size is fine.
  t.reset();
  EXPECT_NO_THROW(t.push_frame(smaller));
  EXPECT_NO_THROW(t.push_frame(smaller));
  EXPECT_TRUE(t.track({80.0, 60.0}).has_value());
  // A non-continuous view (ROI) of the right type is accepted.
  cv::Mat wide = to_gray8(smooth_texture(0x7AC8, kW / 2 + 20, kH / 2));
  EXPECT_NO_THROW(t.push_frame(wide(cv::Rect(10, 0, kW / 2, kH / 2))));
}

TEST(TrackerConfig, ValidationNamesTheField) {
  auto with = [](auto change) {
    TrackerConfig c;
    change(c);
    return c;
  };
  expect_error([&] { TargetTracker t(with([](TrackerConfig& c) { c.window_px = 2; })); },
               {"TrackerConfig.window_px", "2"});
  expect_error([&] { TargetTracker t(with([](TrackerConfig& c) { c.pyramid_levels = -1; })); },
               {"TrackerConfig.pyramid_levels", "-1"});
  expect_error([&] { TargetTracker t(with([](TrackerConfig& c) { c.max_iterations = 0; })); },
               {"TrackerConfig.max_iterations"});
  expect_error([&] { TargetTracker t(with([](TrackerConfig& c) { c.epsilon_px = 0.0; })); },
               {"TrackerConfig.epsilon_px"});
  expect_error([&] {
    TargetTracker t(with([](TrackerConfig& c) { c.max_forward_backward_error_px = std::nan(""); }));
  }, {"TrackerConfig.max_forward_backward_error_px"});
  EXPECT_NO_THROW(TargetTracker t(with([](TrackerConfig& c) { c.pyramid_levels = 0; })));
}

}  // namespace
