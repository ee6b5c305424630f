// StereoMatcher, the consistency checks and the rectification check (stereo_matcher.hpp).

#include "depthavoid/stereo/stereo_matcher.hpp"

#include "depthavoid/core/obstacle_avoider.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace depthavoid {

namespace {

// v rounded up to a multiple of 16, at least 16; a v beyond 2^20 (or NaN) gives 2^20 + 16, more than
// any matcher takes, without converting an out-of-range double to int.
int round_up_16(double v) {
  if (!(v <= 1048576.0)) return 1048576 + 16;
  if (v < 16.0) return 16;
  return static_cast<int>(std::ceil(v / 16.0)) * 16;
}

cv::Mat to_gray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

}  // namespace

void StereoMatcherConfig::validate() const {
  if (!(nearest_distance_m >= 0) || !std::isfinite(nearest_distance_m)) {
    detail::fail("StereoMatcherConfig.nearest_distance_m = ", nearest_distance_m, " must be finite and >= 0 m");
  }
  detail::require_in_range("StereoMatcherConfig.nearest_distance_m", nearest_distance_m, 0.0, 1000.0, " m");
  detail::require_in_range("StereoMatcherConfig.num_disparities", num_disparities, 0, 1024, " px");
  if (num_disparities % 16 != 0) {
    detail::fail("StereoMatcherConfig.num_disparities = ", num_disparities, " must be a multiple of 16");
  }
  detail::require_in_range("StereoMatcherConfig.min_disparity", min_disparity, -1024, 1024, " px");
  detail::require_in_range("StereoMatcherConfig.block_size", block_size, 0, 255, " px");
  if (block_size != 0 && block_size % 2 == 0) {
    detail::fail("StereoMatcherConfig.block_size = ", block_size, " must be odd");
  }
  if (algorithm == MatcherAlgorithm::kBM && block_size != 0 && block_size < 5) {
    detail::fail("StereoMatcherConfig.block_size = ", block_size, " must be >= 5 for BM");
  }
  detail::require_in_range("StereoMatcherConfig.p1", p1, 0, 1 << 20);
  detail::require_in_range("StereoMatcherConfig.p2", p2, 0, 1 << 20);
  if (p1 != 0 && p2 != 0 && p2 <= p1) detail::fail("StereoMatcherConfig.p2 = ", p2, " must be > p1 = ", p1);
  detail::require_in_range("StereoMatcherConfig.disp12_max_diff", disp12_max_diff, -1, 1024, " px");
  detail::require_in_range("StereoMatcherConfig.pre_filter_cap", pre_filter_cap, 1, 63);
  detail::require_in_range("StereoMatcherConfig.uniqueness_ratio", uniqueness_ratio, 0, 100, " %");
  detail::require_in_range("StereoMatcherConfig.speckle_window_size", speckle_window_size, 0, 1 << 20, " px");
  detail::require_in_range("StereoMatcherConfig.speckle_range", speckle_range, 0, 1024);
  detail::require_in_range("StereoMatcherConfig.bm_texture_threshold", bm_texture_threshold, 0, 1 << 20);
  detail::require_in_range("StereoMatcherConfig.disparity_sigma_px", disparity_sigma_px, 0.0,
                           CorridorConfig::kMaxDisparitySigmaPx, " px");
  detail::require_in_range("StereoMatcherConfig.min_texture", min_texture, 0.0, 255.0, " gray levels");
  if (!std::isfinite(lr_max_difference_px)) {
    detail::fail("StereoMatcherConfig.lr_max_difference_px = ", lr_max_difference_px, " must be finite (<= 0: off)");
  }
  if (lr_max_difference_px > 2048.0) {
    detail::fail("StereoMatcherConfig.lr_max_difference_px = ", lr_max_difference_px,
                 " px is above 2048 px, more than any disparity (<= 0: off)");
  }
}

StereoMatcherConfig StereoMatcherConfig::resolved(const StereoGeometry& g) const {
  validate();
  g.validate();
  StereoMatcherConfig c = *this;
  if (c.num_disparities == 0) {
    c.num_disparities = c.nearest_distance_m > 0
                            ? round_up_16(g.disparity_from_depth(c.nearest_distance_m) - c.min_disparity)
                            : round_up_16(g.width / 8.0);
  }
  if (c.block_size == 0) {
    const bool bm = c.algorithm == MatcherAlgorithm::kBM;
    c.block_size = g.width <= 200 ? (bm ? 7 : 3) : g.width <= 800 ? (bm ? 11 : 5) : (bm ? 15 : 7);
  }
  if (c.p1 == 0) c.p1 = 8 * c.block_size * c.block_size;
  if (c.p2 == 0) c.p2 = 32 * c.block_size * c.block_size;
  if (c.num_disparities > 1024) {
    detail::fail("StereoMatcherConfig: nearest_distance_m = ", nearest_distance_m, " m needs ", c.num_disparities,
                 " disparities, more than the 1024 supported");
  }
  return c;
}

StereoMatcher::UnmatchedColumns StereoMatcher::unmatched_columns() const {
  // Measured on real pairs (tests/test_stereo_matcher.cpp): SGBM's first match is in column
  // numDisparities + minDisparity, BM's half a block − 1 later; BM's last is half a block in.
  const int half_block = config_.algorithm == MatcherAlgorithm::kBM ? config_.block_size / 2 : 0;
  UnmatchedColumns c;
  c.left =
      std::clamp(config_.num_disparities + config_.min_disparity + std::max(0, half_block - 1), 0, geometry_.width);
  c.right = std::clamp(half_block, 0, geometry_.width - c.left);
  return c;
}

struct StereoMatcher::Impl {
  cv::Ptr<cv::StereoMatcher> matcher;
  cv::Mat left_gray, right_gray, disparity;
  cv::Mat left_mirror, right_mirror, right_disparity_mirror, right_disparity;  // the left–right check
};

StereoMatcher::StereoMatcher(const StereoGeometry& geometry, const StereoMatcherConfig& config)
    : geometry_(geometry), config_(config.resolved(geometry)), impl_(std::make_unique<Impl>()) {
  const StereoMatcherConfig& c = config_;
  if (c.algorithm == MatcherAlgorithm::kSGBM) {
    impl_->matcher =
        cv::StereoSGBM::create(c.min_disparity, c.num_disparities, c.block_size, c.p1, c.p2, c.disp12_max_diff,
                               c.pre_filter_cap, c.uniqueness_ratio, c.speckle_window_size, c.speckle_range,
                               c.sgbm_full_dp ? cv::StereoSGBM::MODE_HH : cv::StereoSGBM::MODE_SGBM);
  } else {
    auto bm = cv::StereoBM::create(c.num_disparities, c.block_size);
    bm->setMinDisparity(c.min_disparity);
    bm->setDisp12MaxDiff(c.disp12_max_diff);
    bm->setPreFilterCap(c.pre_filter_cap);
    bm->setUniquenessRatio(c.uniqueness_ratio);
    bm->setSpeckleWindowSize(c.speckle_window_size);
    bm->setSpeckleRange(c.speckle_range);
    bm->setTextureThreshold(c.bm_texture_threshold);
    impl_->matcher = bm;
  }
}

StereoMatcher::~StereoMatcher() = default;
StereoMatcher::StereoMatcher(StereoMatcher&&) noexcept = default;
StereoMatcher& StereoMatcher::operator=(StereoMatcher&&) noexcept = default;

DepthImage StereoMatcher::compute(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty() || right.empty()) detail::fail("StereoMatcher::compute: an image of the pair is empty");
  if (left.size() != right.size()) {
    detail::fail("StereoMatcher::compute: the left image is ", left.cols, "x", left.rows, " but the right image is ",
                 right.cols, "x", right.rows);
  }
  if (left.cols != geometry_.width || left.rows != geometry_.height) {
    detail::fail("StereoMatcher::compute: the images are ", left.cols, "x", left.rows, " but the calibration is for ",
                 geometry_.width, "x", geometry_.height);
  }
  if (left.depth() != CV_8U || right.depth() != CV_8U) {
    detail::fail("StereoMatcher::compute: expected 8-bit images");
  }
  const cv::Mat* l = &left;
  const cv::Mat* r = &right;
  if (left.channels() != 1) {
    cv::cvtColor(left, impl_->left_gray, left.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    l = &impl_->left_gray;
  }
  if (right.channels() != 1) {
    cv::cvtColor(right, impl_->right_gray, right.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    r = &impl_->right_gray;
  }
  cv::Mat disparity;  // a new buffer per frame: the DepthImage shares it with the caller
  impl_->matcher->compute(*l, *r, disparity);
  // The same rules as DepthImage::from_matcher, in place on this frame's own buffer.
  DepthImage depth(disparity);
  DepthImage::apply_matcher_rules(depth, config_.min_disparity, geometry_.doffs_px);
  removed_ = {};
  if (config_.lr_max_difference_px > 0) {
    // The right image as reference: both mirrored, the right one matched against the left one;
    // mirrored back, its disparity δ_R(x_R) points to x_R + δ_R in the left image.
    cv::flip(*l, impl_->left_mirror, 1);
    cv::flip(*r, impl_->right_mirror, 1);
    impl_->matcher->compute(impl_->right_mirror, impl_->left_mirror, impl_->right_disparity_mirror);
    cv::flip(impl_->right_disparity_mirror, impl_->right_disparity, 1);
    DepthImage right_depth(impl_->right_disparity);
    DepthImage::apply_matcher_rules(right_depth, config_.min_disparity, 0.0);
    // The right map's blind columns are at its right border (the mirror of the left's).
    removed_.left_right =
        invalidate_left_right_inconsistent(depth, right_depth, config_.lr_max_difference_px, unmatched_columns().left);
  }
  if (config_.min_texture > 0) {
    removed_.weak_texture = invalidate_weak_texture(depth, *l, config_.block_size, config_.min_texture);
  }
  return depth;
}

int invalidate_left_right_inconsistent(DepthImage& left_depth, const DepthImage& right_depth, double max_difference_px,
                                       int right_blind_columns) {
  DepthImage::check_raw(left_depth.mat(), "invalidate_left_right_inconsistent: left_depth");
  DepthImage::check_raw(right_depth.mat(), "invalidate_left_right_inconsistent: right_depth");
  if (left_depth.size() != right_depth.size()) {
    detail::fail("invalidate_left_right_inconsistent: the left map is ", left_depth.width(), "x", left_depth.height(),
                 " but the right map is ", right_depth.width(), "x", right_depth.height());
  }
  if (!(max_difference_px >= 0) || !std::isfinite(max_difference_px)) {
    detail::fail("invalidate_left_right_inconsistent: max_difference_px = ", max_difference_px,
                 " must be finite and >= 0");
  }
  const int w = left_depth.width();
  const int checkable = w - std::clamp(right_blind_columns, 0, w);
  const double tolerance = max_difference_px * DepthImage::kSubpixel;
  int removed = 0;
  for (int y = 0; y < left_depth.height(); ++y) {
    std::int16_t* L = left_depth.row(y);
    const std::int16_t* R = right_depth.row(y);
    for (int x = 0; x < w; ++x) {
      const std::int16_t d = L[x];
      if (d < 0) continue;
      // x_R = x − δ, rounded to the nearest column.
      const int xr = x - (d + DepthImage::kSubpixel / 2) / DepthImage::kSubpixel;
      if (xr >= checkable) continue;  // the right map cannot say
      if (xr < 0 || R[xr] < 0 || std::abs(static_cast<int>(R[xr]) - d) > tolerance) {
        L[x] = DepthImage::kInvalid;
        ++removed;
      }
    }
  }
  return removed;
}

int invalidate_weak_texture(DepthImage& depth, const cv::Mat& left, int window, double min_texture) {
  if (window < 1 || window % 2 == 0)
    detail::fail("invalidate_weak_texture: window = ", window, " must be odd and >= 1");
  if (!(min_texture >= 0) || !std::isfinite(min_texture)) {
    detail::fail("invalidate_weak_texture: min_texture = ", min_texture, " must be finite and >= 0");
  }
  DepthImage::check_raw(depth.mat(), "invalidate_weak_texture: depth");
  if (left.empty() || left.size() != depth.size() || left.depth() != CV_8U ||
      (left.channels() != 1 && left.channels() != 3 && left.channels() != 4)) {
    detail::fail("invalidate_weak_texture: the left image must be 8-bit gray, BGR or BGRA of the depth image's size ",
                 depth.width(), "x", depth.height());
  }
  const cv::Mat gray = to_gray(left);
  // |g(x+1) − g(x−1)| / 2 per pixel (0 in the first and last column), then its block mean.
  cv::Mat gradient(gray.size(), CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < gray.rows; ++y) {
    const std::uint8_t* g = gray.ptr<std::uint8_t>(y);
    float* o = gradient.ptr<float>(y);
    for (int x = 1; x + 1 < gray.cols; ++x) o[x] = 0.5f * static_cast<float>(std::abs(int(g[x + 1]) - int(g[x - 1])));
  }
  cv::Mat mean;
  cv::blur(gradient, mean, cv::Size(window, window), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  int count = 0;
  const float limit = static_cast<float>(min_texture);
  for (int y = 0; y < depth.height(); ++y) {
    std::int16_t* row = depth.row(y);
    const float* m = mean.ptr<float>(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (row[x] >= 0 && m[x] < limit) {
        row[x] = DepthImage::kInvalid;
        ++count;
      }
    }
  }
  return count;
}

double vertical_disparity_px(const cv::Mat& left, const cv::Mat& right) {
  const cv::Mat l = to_gray(left), r = to_gray(right);
  std::vector<cv::Point2f> corners, moved;
  cv::goodFeaturesToTrack(l, corners, 400, 0.01, 8);
  if (corners.size() < 10) return std::numeric_limits<double>::quiet_NaN();
  std::vector<unsigned char> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(l, r, corners, moved, status, error, cv::Size(21, 21), 5);
  std::vector<double> dy;
  for (size_t i = 0; i < corners.size(); ++i) {
    if (status[i] != 0) dy.push_back(static_cast<double>(moved[i].y - corners[i].y));
  }
  if (dy.size() < 10) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(dy.begin(), dy.begin() + static_cast<long>(dy.size() / 2), dy.end());
  return dy[dy.size() / 2];
}

void check_rectified_pair(const cv::Mat& left, const cv::Mat& right, double max_vertical_px) {
  if (left.empty() || right.empty()) detail::fail("stereo pair: an image is empty");
  if (left.size() != right.size()) {
    detail::fail("stereo pair: the left image is ", left.cols, "x", left.rows, " but the right image is ", right.cols,
                 "x", right.rows);
  }
  const double dy = vertical_disparity_px(left, right);
  if (std::isfinite(dy) && std::abs(dy) > max_vertical_px) {
    detail::fail("stereo pair is not rectified: features are ", dy, " px apart vertically (at most ", max_vertical_px,
                 " px expected); rectify it with a stereo calibration first");
  }
}

AvoiderConfig with_matcher(AvoiderConfig config, const StereoMatcher& matcher) {
  const StereoMatcher::UnmatchedColumns band = matcher.unmatched_columns();
  config.unseen_columns.left = std::max(config.unseen_columns.left, band.left);
  config.unseen_columns.right = std::max(config.unseen_columns.right, band.right);
  // The largest disparity the matcher can output: nearer than its depth, pixels are unmatched.
  const StereoMatcherConfig& m = matcher.config();
  const double largest = m.min_disparity + m.num_disparities - 1;
  if (m.num_disparities > 0 && largest > 0) config.stages.unmatched.max_disparity_px = largest;
  config.corridor.disparity_sigma_px =
      std::max(config.corridor.disparity_sigma_px, matcher.config().disparity_sigma_px);
  return config;
}

}  // namespace depthavoid
