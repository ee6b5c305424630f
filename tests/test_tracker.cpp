// Tests of core/selectors/tracker.hpp (src/core/tracker.cpp): target tracking by pyramidal
// Lucas–Kanade (paper §4.3.2, eq. 15) — known sub-pixel shifts of textured images, points that
// leave the view, no previous frame, textureless images, the real RubberWhale pair forward and
// back, and input errors; and the project's own Lucas–Kanade against OpenCV's
// cv::calcOpticalFlowPyrLK (the tracker's former implementation, kept here as the reference):
// the same tracks to a few thousandths of a pixel and the same lost points, on known shifts of
// real and random images, on the real pair under other settings, and on textureless,
// low-contrast, out-of-view and tiny frames. The figures are printed.

#include "depthavoid/core/selectors/tracker.hpp"  // first: the header must compile on its own

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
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
#include <opencv2/video/tracking.hpp>  // the reference of the comparison only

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
      {kW - 6.0, 120.0, 12.0, 0.0},     // out on the right
      {5.0, 120.0, -12.0, 0.0},         // left
      {160.0, 5.0, 0.0, -12.0},         // top
      {160.0, kH - 6.0, 0.0, 12.0},     // bottom
      {kW - 6.0, kH - 6.0, 10.0, 9.0},  // bottom-right corner
  };
  for (const Case& c : cases) {
    const auto [a, b] = shifted_pair(big, kMargin, c.dx, c.dy);
    const TargetTracker t = tracker_of(a, b);
    EXPECT_FALSE(t.track({c.x, c.y}).has_value())
        << "(" << c.x << ", " << c.y << ") moved by (" << c.dx << ", " << c.dy << ") is still tracked";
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

// ---- agreement with OpenCV's calcOpticalFlowPyrLK -------------------------------------------

/// The tracker as it was on OpenCV's video module (cv::buildOpticalFlowPyramid with its
/// derivatives, cv::calcOpticalFlowPyrLK forward and back, the same checks): the reference the
/// project's own Lucas–Kanade is compared with.
class OpenCvTracker {
 public:
  explicit OpenCvTracker(const TrackerConfig& config = {}) : config_(config) {}

  void push_frame(const cv::Mat& gray) {
    std::swap(previous_, current_);
    has_previous_ = has_current_;
    cv::buildOpticalFlowPyramid(gray, current_, window(), config_.pyramid_levels,
                                /*withDerivatives=*/true, cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT,
                                /*tryReuseInputImage=*/false);
    has_current_ = true;
  }

  std::optional<Vector2d> track(const Vector2d& previous_px) const {
    if (!has_previous_ || !has_current_) return std::nullopt;
    const cv::Size size = current_[0].size();
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, config_.max_iterations,
                                    config_.epsilon_px);
    std::vector<cv::Point2f> from{
        cv::Point2f(static_cast<float>(previous_px.x()), static_cast<float>(previous_px.y()))};
    std::vector<cv::Point2f> to, back;
    std::vector<unsigned char> status;
    std::vector<float> error;
    cv::calcOpticalFlowPyrLK(previous_, current_, from, to, status, error, window(), config_.pyramid_levels, criteria);
    auto inside = [&](const cv::Point2f& q) {
      return q.x >= 0 && q.y >= 0 && double(q.x) <= size.width - 1 && double(q.y) <= size.height - 1;
    };
    if (status.empty() || status[0] == 0 || !inside(to[0])) return std::nullopt;
    if (config_.max_forward_backward_error_px > 0) {
      cv::calcOpticalFlowPyrLK(current_, previous_, to, back, status, error, window(), config_.pyramid_levels,
                               criteria);
      if (status.empty() || status[0] == 0) return std::nullopt;
      const double dx = back[0].x - from[0].x, dy = back[0].y - from[0].y;
      const double limit = config_.max_forward_backward_error_px;
      if (dx * dx + dy * dy > limit * limit) return std::nullopt;
    }
    return Vector2d(to[0].x, to[0].y);
  }

 private:
  cv::Size window() const { return {config_.window_px, config_.window_px}; }
  TrackerConfig config_;
  std::vector<cv::Mat> previous_, current_;
  bool has_previous_ = false;
  bool has_current_ = false;
};

/// Both trackers on the same pairs of frames, over many points: how often they agree on lost or
/// tracked, how far apart their tracks are, and (for a known shift) how far each is from it.
struct Comparison {
  int both = 0, only_ours = 0, only_opencv = 0, neither = 0;
  std::vector<double> apart;                     // |ours − OpenCV| px, where both track
  std::vector<double> ours_error, opencv_error;  // |track − truth| px, where both track

  void add(const std::optional<Vector2d>& ours, const std::optional<Vector2d>& opencv,
           const std::optional<Vector2d>& truth = std::nullopt) {
    if (ours && opencv) {
      ++both;
      apart.push_back((*ours - *opencv).norm());
      if (truth) {
        ours_error.push_back((*ours - *truth).norm());
        opencv_error.push_back((*opencv - *truth).norm());
      }
    } else if (ours) {
      ++only_ours;
    } else if (opencv) {
      ++only_opencv;
    } else {
      ++neither;
    }
  }
  void add(const Comparison& c) {
    both += c.both;
    only_ours += c.only_ours;
    only_opencv += c.only_opencv;
    neither += c.neither;
    apart.insert(apart.end(), c.apart.begin(), c.apart.end());
    ours_error.insert(ours_error.end(), c.ours_error.begin(), c.ours_error.end());
    opencv_error.insert(opencv_error.end(), c.opencv_error.begin(), c.opencv_error.end());
  }
  int total() const { return both + only_ours + only_opencv + neither; }
  int disagreements() const { return only_ours + only_opencv; }

  static double quantile(std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  }
  static double max(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

  /// One line of figures (printed by the tests, for the record).
  void print(const std::string& what) const {
    std::printf(
        "  %-32s %5d points: both track %5d, only ours %2d, only OpenCV %2d, neither %4d | "
        "|ours-OpenCV| median %.4f p99 %.4f max %.4f px (%d > 0.2 px)",
        what.c_str(), total(), both, only_ours, only_opencv, neither, quantile(apart, 0.5), quantile(apart, 0.99),
        max(apart), far_apart());
    if (!ours_error.empty()) {
      std::printf(" | error median ours %.4f OpenCV %.4f, p95 ours %.4f OpenCV %.4f", quantile(ours_error, 0.5),
                  quantile(opencv_error, 0.5), quantile(ours_error, 0.95), quantile(opencv_error, 0.95));
    }
    std::printf("\n");
  }

  /// Tracks farther than 0.2 px from OpenCV's.
  int far_apart() const {
    return static_cast<int>(std::count_if(apart.begin(), apart.end(), [](double d) { return d > 0.2; }));
  }

  /// The agreement asked of the project's tracker: tracks a few thousandths of a pixel from
  /// OpenCV's (median ≤ 0.01 px, 99 % ≤ 0.05 px, none beyond 0.2 px but for a fraction
  /// `max_far` of them) and lost where OpenCV's is lost, but for a fraction `max_disagreement`
  /// of the points (windows at the edge of a threshold).
  void expect_agreement(const std::string& what, double max_disagreement = 0.01, double max_far = 0.0) const {
    EXPECT_LE(quantile(apart, 0.5), 0.01) << what;
    EXPECT_LE(quantile(apart, 0.99), 0.05) << what;
    EXPECT_LE(far_apart(), max_far * both)
        << what << ": " << far_apart() << " of " << both << " tracks farther than 0.2 px apart, max " << max(apart);
    EXPECT_LE(disagreements(), max_disagreement * total())
        << what << ": only ours " << only_ours << ", only OpenCV " << only_opencv << " of " << total();
  }
};

/// Both trackers, each fed the same two frames.
struct BothTrackers {
  TargetTracker ours;
  OpenCvTracker opencv;
  BothTrackers(const cv::Mat& a, const cv::Mat& b, const TrackerConfig& config = {}) : ours(config), opencv(config) {
    for (const cv::Mat* f : {&a, &b}) {
      ours.push_frame(*f);
      opencv.push_frame(*f);
    }
  }
  void add(Comparison& c, const Vector2d& p, const std::optional<Vector2d>& truth = std::nullopt) const {
    c.add(ours.track(p), opencv.track(p), truth);
  }
};

/// Every point of a grid over the whole frame (step px, sub-pixel offsets) with both trackers.
Comparison compare_on_grid(const BothTrackers& t, cv::Size size, int step,
                           const std::function<std::optional<Vector2d>(const Vector2d&)>& truth) {
  Comparison c;
  for (int y = step / 2; y < size.height; y += step) {
    for (int x = step / 2; x < size.width; x += step) {
      const Vector2d p(x + 0.31, y - 0.17);
      t.add(c, p, truth(p));
    }
  }
  return c;
}

TEST(TargetTrackerAgainstOpenCV, KnownShiftsOfTheRubberWhaleImageAndRandomTextures) {
  // The real RubberWhale image and three random textures (fine to coarse), each moved by
  // sub-pixel and multi-pixel shifts (cubic interpolation), tracked from every point of a grid
  // over the whole frame: textured and flat windows, and near the borders windows whose content
  // leaves the frame.
  const cv::Mat whale = depthavoid::test::read_image("middlebury-flow-rubberwhale/rubberwhale1.png");
  cv::Mat whale_f;
  whale.convertTo(whale_f, CV_32F);
  struct Source {
    std::string name;
    cv::Mat image;  // CV_32F
  };
  std::vector<Source> sources{{"rubberwhale", whale_f}};
  for (int k = 0; k < 3; ++k) {
    const double sigma = 1.0 + 1.5 * k;
    char name[32];
    std::snprintf(name, sizeof name, "texture sigma %.1f", sigma);
    sources.push_back(
        {name, smooth_texture(0x7AD0 + static_cast<std::uint64_t>(k), kW + 2 * kMargin, kH + 2 * kMargin, sigma)});
  }
  const std::pair<double, double> shifts[] = {{0.25, -0.4}, {0.5, 0.5}, {2.3, -1.7},
                                              {-5.6, 3.2},  {7.1, 6.4}, {-11.5, -9.75}};
  Comparison all;
  for (const Source& src : sources) {
    for (const auto& [dx, dy] : shifts) {
      const auto [a, b] = shifted_pair(src.image, kMargin, dx, dy);
      // The truth, where the window's content stays in the frame.
      const Vector2d shift(dx, dy);
      const int w = a.cols, h = a.rows;
      auto truth = [&](const Vector2d& p) -> std::optional<Vector2d> {
        const Vector2d q = p + shift;
        if (q.x() < 12 || q.y() < 12 || q.x() > w - 13 || q.y() > h - 13) return std::nullopt;
        return q;
      };
      const Comparison c = compare_on_grid(BothTrackers(a, b), a.size(), 9, truth);
      char what[80];
      std::snprintf(what, sizeof what, "%s (%+.2f, %+.2f)", src.name.c_str(), dx, dy);
      c.print(what);
      c.expect_agreement(what);
      // Both recover the shift: as closely as each other, and most points within 0.1 px (the
      // rest are flat or repeating windows of the real image).
      EXPECT_LE(Comparison::quantile(c.ours_error, 0.5), 0.1) << what;
      EXPECT_LE(Comparison::quantile(c.ours_error, 0.5), Comparison::quantile(c.opencv_error, 0.5) + 0.005) << what;
      EXPECT_LE(Comparison::quantile(c.ours_error, 0.95), Comparison::quantile(c.opencv_error, 0.95) + 0.01) << what;
      all.add(c);
    }
  }
  all.print("all");
  all.expect_agreement("all", 0.002);
  EXPECT_GE(all.both, 25000);
}

TEST(TargetTrackerAgainstOpenCV, TheRealRubberWhalePairUnderOtherSettings) {
  // The two RubberWhale frames (real motion, occlusions): every point of a grid, under the
  // defaults and under other windows, pyramid depths, iteration limits and tolerances, with and
  // without the forward–backward check.
  const cv::Mat f1 = depthavoid::test::read_image("middlebury-flow-rubberwhale/rubberwhale1.png");
  const cv::Mat f2 = depthavoid::test::read_image("middlebury-flow-rubberwhale/rubberwhale2.png");
  struct Setting {
    const char* name;
    std::function<void(TrackerConfig&)> change;
  };
  const Setting settings[] = {
      {"defaults", [](TrackerConfig&) {}},
      {"window 7", [](TrackerConfig& c) { c.window_px = 7; }},
      {"window 16 (even)", [](TrackerConfig& c) { c.window_px = 16; }},
      {"window 31, 5 levels",
       [](TrackerConfig& c) {
         c.window_px = 31;
         c.pyramid_levels = 5;
       }},
      {"no pyramid", [](TrackerConfig& c) { c.pyramid_levels = 0; }},
      {"3 iterations", [](TrackerConfig& c) { c.max_iterations = 3; }},
      {"epsilon 0.1", [](TrackerConfig& c) { c.epsilon_px = 0.1; }},
      {"no forward-backward check", [](TrackerConfig& c) { c.max_forward_backward_error_px = 0; }},
      {"forward-backward 0.1 px", [](TrackerConfig& c) { c.max_forward_backward_error_px = 0.1; }},
  };
  auto no_truth = [](const Vector2d&) -> std::optional<Vector2d> { return std::nullopt; };
  for (const Setting& setting : settings) {
    TrackerConfig config;
    setting.change(config);
    const Comparison c = compare_on_grid(BothTrackers(f1, f2, config), f1.size(), 9, no_truth);
    c.print(setting.name);
    // A few windows of the real images are so ill-conditioned that the iteration has not
    // converged after max_iterations (30): there the two stop at different points, up to 0.5 px
    // apart in a 7 px window (with 300 iterations they meet again). The forward-backward
    // threshold of 0.1 px cuts through many tracks that end near it: a few more points differ.
    c.expect_agreement(setting.name, config.max_forward_backward_error_px == 0.1 ? 0.02 : 0.01, 0.005);
    EXPECT_GE(c.both, c.total() / 2) << setting.name;
  }
}

TEST(TargetTrackerAgainstOpenCV, LostWhereOpenCVIsLost) {
  // Textureless: constant frames (one brighter) lose every point in both.
  {
    const cv::Mat flat(kH, kW, CV_8U, cv::Scalar(128)), flat2(kH, kW, CV_8U, cv::Scalar(140));
    Comparison c;
    for (const cv::Mat* second : {&flat, &flat2}) {
      const BothTrackers t(flat, *second);
      for (int y = -10; y < kH + 10; y += 10) {
        for (int x = -10; x < kW + 10; x += 10) t.add(c, {x + 0.5, y + 0.25});
      }
    }
    c.print("constant frames");
    EXPECT_EQ(c.both + c.only_ours + c.only_opencv, 0);
  }
  // Low contrast, around the smallest-eigenvalue threshold: a texture of a few grey levels.
  // Both must call the same windows textureless, but for those at the threshold's edge.
  {
    const cv::Mat tex = smooth_texture(0x7AE0, kW, kH, 2.0);  // 10 … 245
    Comparison all;
    for (double amplitude : {1.0, 3.0, 3.5, 4.0, 4.5, 5.0, 6.0}) {
      cv::Mat low;
      tex.convertTo(low, CV_8U, amplitude / 117.5, 128.0 - 127.5 * amplitude / 117.5);
      const Comparison c = compare_on_grid(BothTrackers(low, low), low.size(), 8,
                                           [](const Vector2d&) { return std::optional<Vector2d>(); });
      char what[48];
      std::snprintf(what, sizeof what, "contrast +-%.1f grey levels", amplitude);
      c.print(what);
      all.add(c);
    }
    all.print("low contrast, all");
    all.expect_agreement("low contrast", 0.01);
    EXPECT_GT(all.neither, all.total() / 10);  // the threshold was reached
    EXPECT_GT(all.both, all.total() / 10);
  }
  // Out of view: points starting off the frame at every distance, and points whose content
  // moves out across each border.
  {
    const cv::Mat big = smooth_texture(0x7AE1, kW + 2 * kMargin, kH + 2 * kMargin);
    Comparison c;
    for (const auto& [dx, dy] :
         {std::pair<double, double>{12.0, 0.0}, {-12.0, 0.0}, {0.0, 12.0}, {0.0, -12.0}, {9.5, -10.25}, {-3.0, 2.0}}) {
      const auto [a, b] = shifted_pair(big, kMargin, dx, dy);
      const BothTrackers t(a, b);
      for (double d :
           {-40.0, -25.0, -12.0, -8.0, -4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0}) {
        for (double along = 10.5; along < kH; along += 23.0) {
          t.add(c, {d, along});
          t.add(c, {kW - 1 - d, along});
        }
        for (double along = 10.5; along < kW; along += 23.0) {
          t.add(c, {along, d});
          t.add(c, {along, kH - 1 - d});
        }
      }
    }
    c.print("borders, on and off the frame");
    // The points that differ lie on the frame's edge and are tracked onto it (e.g. y = 0 to
    // y = 0): the last digit decides whether the track is inside the frame.
    c.expect_agreement("borders", 0.02);
    EXPECT_GT(c.neither, 0);
    // Points more than a window off the frame are lost in both.
    for (const Vector2d& p : {Vector2d(-40, 100), Vector2d(kW + 39.0, 100), Vector2d(100, -40)}) {
      const BothTrackers t(to_gray8(big(cv::Rect(0, 0, kW, kH))), to_gray8(big(cv::Rect(0, 0, kW, kH))));
      EXPECT_FALSE(t.ours.track(p).has_value()) << p.transpose();
      EXPECT_FALSE(t.opencv.track(p).has_value()) << p.transpose();
    }
  }
  // Tiny frames (fewer pyramid levels, windows larger than the frame).
  {
    Comparison c;
    for (int s = 1; s <= 48; s += (s < 8 ? 1 : 5)) {
      const cv::Mat big = smooth_texture(0x7AE2 + static_cast<std::uint64_t>(s), s + 8, s + 8, 1.0);
      const auto [a, b] = shifted_pair(big, 4, 0.6, -0.3);
      const BothTrackers t(a, b);
      for (double y = 0; y < s; y += std::max(1.0, s / 5.0)) {
        for (double x = 0; x < s; x += std::max(1.0, s / 5.0)) t.add(c, {x + 0.25, y + 0.4});
      }
    }
    c.print("tiny frames 1x1 ... 48x48");
    c.expect_agreement("tiny frames", 0.03);
  }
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
  expect_error([&] { t.push_frame(smaller); }, {"TargetTracker::push_frame", "320x240", "160x120", "reset()"});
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
  expect_error([&] { TargetTracker t(with([](TrackerConfig& c) { c.max_forward_backward_error_px = std::nan(""); })); },
               {"TrackerConfig.max_forward_backward_error_px"});
  EXPECT_NO_THROW(TargetTracker t(with([](TrackerConfig& c) { c.pyramid_levels = 0; })));
}

}  // namespace
