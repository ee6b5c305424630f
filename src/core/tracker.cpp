// TargetTracker (selectors/tracker.hpp): pyramidal Lucas–Kanade on the left images.

#include "depthavoid/core/selectors/tracker.hpp"

#include <opencv2/video/tracking.hpp>

namespace depthavoid {

void TargetTracker::push_frame(const cv::Mat& gray) {
  if (gray.empty()) detail::fail("TargetTracker::push_frame: the image is empty");
  if (gray.type() != CV_8UC1) {
    detail::fail("TargetTracker::push_frame: expected an 8-bit one-channel image, got type ", gray.type());
  }
  if (has_current_ && !current_.empty() && current_[0].size() != gray.size()) {
    detail::fail("TargetTracker::push_frame: image size changed from ", current_[0].cols, "x",
                 current_[0].rows, " to ", gray.cols, "x", gray.rows, " (call reset() first)");
  }
  std::swap(previous_, current_);
  has_previous_ = has_current_;
  const cv::Size window(config_.window_px, config_.window_px);
  // tryReuseInputImage = false: level 0 is a copy, never a view of the caller's memory (a
  // driver's reused buffer would otherwise change the previous frame under the tracker). The
  // levels' buffers are reused from frame to frame.
  cv::buildOpticalFlowPyramid(gray, current_, window, config_.pyramid_levels, /*withDerivatives=*/true,
                              cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, /*tryReuseInputImage=*/false);
  has_current_ = true;
}

std::optional<Eigen::Vector2d> TargetTracker::track(const Eigen::Vector2d& previous_px) const {
  if (!has_previous_ || !has_current_) return std::nullopt;
  const cv::Size size = current_[0].size();
  const cv::Size window(config_.window_px, config_.window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  config_.max_iterations, config_.epsilon_px);
  std::vector<cv::Point2f> from{cv::Point2f(static_cast<float>(previous_px.x()),
                                            static_cast<float>(previous_px.y()))};
  std::vector<cv::Point2f> to;
  std::vector<unsigned char> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(previous_, current_, from, to, status, error, window,
                           config_.pyramid_levels, criteria);
  auto inside = [&](const cv::Point2f& p) {
    return p.x >= 0 && p.y >= 0 && double(p.x) <= size.width - 1 && double(p.y) <= size.height - 1;
  };
  if (status.empty() || status[0] == 0 || !inside(to[0])) return std::nullopt;
  if (config_.max_forward_backward_error_px > 0) {
    std::vector<cv::Point2f> back;
    cv::calcOpticalFlowPyrLK(current_, previous_, to, back, status, error, window,
                             config_.pyramid_levels, criteria);
    if (status.empty() || status[0] == 0) return std::nullopt;
    const double dx = back[0].x - from[0].x, dy = back[0].y - from[0].y;
    if (dx * dx + dy * dy > config_.max_forward_backward_error_px * config_.max_forward_backward_error_px) {
      return std::nullopt;
    }
  }
  return Eigen::Vector2d(to[0].x, to[0].y);
}

}  // namespace depthavoid
