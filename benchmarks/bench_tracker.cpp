// TargetTracker (§4.3.2, eq. 15): the project's own pyramidal Lucas–Kanade beside OpenCV's
// (cv::buildOpticalFlowPyramid + cv::calcOpticalFlowPyrLK, as the tracker used before), at
// 640×480 and 320×240, on the same work per frame: one new frame's pyramid and one point tracked
// forward and back (the forward–backward check of the defaults: 21 px window, 3 levels above the
// image, 30 iterations, ε = 0.01 px).
//
// The frames are the motorcycle pair's left image and the same image moved by (2.3, −1.7) px
// (cubic interpolation), pushed in turn, so that every iteration tracks the centre pixel across
// that shift, one way or the other. Both sides reuse their pyramid buffers. Variants:
//   push_track/<size>  push_frame + track: what ObstacleAvoider::process() spends on tracking
//   push/<size>        the pyramid of one frame alone
//   track/<size>       one point forward and back between two fixed frames
// "opencv" runs with OpenCV's default thread count (counter opencv_threads), "opencv_1thread" with
// cv::setNumThreads(1); the project's tracker is single-threaded. Times are wall-clock (real
// time), since OpenCV may use other threads.

#include <array>
#include <cmath>
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "bench_common.hpp"
#include "depthavoid/core/selectors/tracker.hpp"

namespace {

using namespace depthavoid;
using namespace depthavoid::bench;

constexpr double kShiftX = 2.3, kShiftY = -1.7;

/// The two frames at one size: the left image and the same moved by (kShiftX, kShiftY).
const std::array<cv::Mat, 2>& frames(int w, int h) {
  static std::map<std::pair<int, int>, std::array<cv::Mat, 2>> cache;
  auto it = cache.find({w, h});
  if (it != cache.end()) return it->second;
  const cv::Mat& a = motorcycle_pair(w, h).left_gray;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, kShiftX, 0, 1, kShiftY);
  cv::Mat b;
  cv::warpAffine(a, b, m, a.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  return cache.emplace(std::make_pair(w, h), std::array<cv::Mat, 2>{a, b}).first->second;
}

Eigen::Vector2d centre(int w, int h) { return {0.5 * (w - 1), 0.5 * (h - 1)}; }

/// The same work with OpenCV's video module: the former TargetTracker.
class OpenCvTracker {
 public:
  explicit OpenCvTracker(const TrackerConfig& config) : config_(config) {}

  void push_frame(const cv::Mat& gray) {
    std::swap(previous_, current_);
    cv::buildOpticalFlowPyramid(gray, current_, window(), config_.pyramid_levels, true, cv::BORDER_REFLECT_101,
                                cv::BORDER_CONSTANT, false);
  }

  /// Forward and back, with the same checks as TargetTracker; writes the forward track.
  bool track(const Eigen::Vector2d& p, Eigen::Vector2d& out) {
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, config_.max_iterations,
                                    config_.epsilon_px);
    from_.assign(1, cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())));
    cv::calcOpticalFlowPyrLK(previous_, current_, from_, to_, status_, error_, window(), config_.pyramid_levels,
                             criteria);
    const cv::Size size = current_[0].size();
    if (status_.empty() || status_[0] == 0 || to_[0].x < 0 || to_[0].y < 0 ||
        to_[0].x > static_cast<float>(size.width - 1) || to_[0].y > static_cast<float>(size.height - 1)) {
      return false;
    }
    cv::calcOpticalFlowPyrLK(current_, previous_, to_, back_, status_, error_, window(), config_.pyramid_levels,
                             criteria);
    if (status_.empty() || status_[0] == 0) return false;
    const double dx = back_[0].x - from_[0].x, dy = back_[0].y - from_[0].y;
    const double limit = config_.max_forward_backward_error_px;
    if (dx * dx + dy * dy > limit * limit) return false;
    out = {to_[0].x, to_[0].y};
    return true;
  }

 private:
  cv::Size window() const { return {config_.window_px, config_.window_px}; }
  TrackerConfig config_;
  std::vector<cv::Mat> previous_, current_;
  std::vector<cv::Point2f> from_, to_, back_;
  std::vector<unsigned char> status_;
  std::vector<float> error_;
};

/// Checks, before timing, that a side tracks the centre across the shift within 0.1 px.
void expect_tracked(bool ok, const Eigen::Vector2d& q, const Eigen::Vector2d& p, double sign, const std::string& what) {
  if (!ok || std::abs(q.x() - p.x() - sign * kShiftX) > 0.1 || std::abs(q.y() - p.y() - sign * kShiftY) > 0.1) {
    setup_failure(what + ": the centre is not tracked across the shift");
  }
}

enum class Work { kPushTrack, kPush, kTrack };

void bench_ours(benchmark::State& state, int w, int h, Work work) {
  const std::array<cv::Mat, 2>& f = frames(w, h);
  const Eigen::Vector2d p = centre(w, h);
  TargetTracker tracker;
  tracker.push_frame(f[0]);
  tracker.push_frame(f[1]);  // sized
  std::optional<Eigen::Vector2d> q = tracker.track(p);
  expect_tracked(q.has_value(), q.value_or(Eigen::Vector2d::Zero()), p, 1.0, "TargetTracker");
  std::size_t k = 0;
  for (auto _ : state) {
    if (work != Work::kTrack) tracker.push_frame(f[k++ & 1]);
    if (work != Work::kPush) {
      q = tracker.track(p);
      benchmark::DoNotOptimize(q);
    }
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}

void bench_opencv(benchmark::State& state, int w, int h, Work work, int threads) {
  const int threads_before = cv::getNumThreads();
  if (threads > 0) cv::setNumThreads(threads);
  const std::array<cv::Mat, 2>& f = frames(w, h);
  const Eigen::Vector2d p = centre(w, h);
  OpenCvTracker tracker{TrackerConfig{}};
  tracker.push_frame(f[0]);
  tracker.push_frame(f[1]);
  Eigen::Vector2d q;
  expect_tracked(tracker.track(p, q), q, p, 1.0, "cv::calcOpticalFlowPyrLK");
  std::size_t k = 0;
  for (auto _ : state) {
    if (work != Work::kTrack) tracker.push_frame(f[k++ & 1]);
    if (work != Work::kPush) {
      const bool ok = tracker.track(p, q);
      benchmark::DoNotOptimize(ok);
      benchmark::DoNotOptimize(q);
    }
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["opencv_threads"] = cv::getNumThreads();
  cv::setNumThreads(threads_before);
}

void register_all() {
  const std::pair<Work, const char*> works[] = {
      {Work::kPushTrack, "push_track"}, {Work::kPush, "push"}, {Work::kTrack, "track"}};
  for (const ImageSize& s : kSizes) {
    const int w = s.width, h = s.height;
    if (w < 320) continue;  // 640×480 and 320×240
    const std::string size = size_name(w, h);
    for (const auto& [work, name] : works) {
      const std::string suffix = std::string(name) + "/" + size;
      add_benchmark("tracker/ours/" + suffix, bench_ours, w, h, work)->UseRealTime();
      add_benchmark("tracker/opencv/" + suffix, bench_opencv, w, h, work, 0)->UseRealTime();
      add_benchmark("tracker/opencv_1thread/" + suffix, bench_opencv, w, h, work, 1)->UseRealTime();
    }
  }
}

}  // namespace

int main(int argc, char** argv) { return run_benchmarks(argc, argv, register_all); }
