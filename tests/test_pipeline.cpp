// Tests of core/pipeline.hpp: PipelinedRunner's queue policy (the oldest frame dropped, the newest
// processed), order and counts under random speeds, errors carried to run()'s caller, stop() and
// the destructor, and decisions equal to a sequential loop's.
//
// No assertion depends on timing: where a count or an index is asserted, the fake camera and the
// callbacks wait for each other (Progress below) so that one interleaving is forced; the random
// sleeps only shake the schedule where order and sums are asserted, which hold whatever it is.
// Every wait has a deadlock guard (an exception after 120 s) so that a bug fails instead of
// hanging.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/pipeline.hpp"
#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
#include "test_support.hpp"

namespace {

using namespace depthavoid;

constexpr double kPi = 3.14159265358979323846;
constexpr double kFramePeriodS = 0.1;
constexpr std::size_t kEndless = std::numeric_limits<std::size_t>::max();

std::size_t index_of(double timestamp_s) { return static_cast<std::size_t>(std::lround(timestamp_s / kFramePeriodS)); }

/// A counter that only grows, which threads wait on: "frame i has reached this point".
class Progress {
 public:
  void reach(std::size_t value) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      value_ = std::max(value_, value);
    }
    changed_.notify_all();
  }
  /// Waits until the counter is at least `value`; throws after the deadlock guard's time.
  void wait_for(std::size_t value, const std::string& what) const {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!changed_.wait_for(lock, std::chrono::seconds(120), [&] { return value_ >= value; })) {
      throw std::runtime_error("test deadlock guard: waited for " + what);
    }
  }
  std::size_t value() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return value_;
  }

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::size_t value_ = 0;
};

StereoGeometry small_geometry() { return StereoGeometry::from_fov(160, 120, 64.0 * kPi / 180.0, 0.3); }

/// A camera whose frame i has timestamp 0.1·i, a wall 20 m away and a textured left image.
/// `before(i)` runs at the start of next() for frame i, on the camera thread: it may wait (a
/// slow or gated matcher), sleep or throw. `count` frames, or kEndless.
class ScriptedCamera : public StereoCamera {
 public:
  ScriptedCamera(std::size_t count, std::function<void(std::size_t)> before = {})
      : geometry_(small_geometry()), count_(count), before_(std::move(before)) {
    left_ = test::noise_image(geometry_.width, geometry_.height, 7);
    depth_ = DepthImage(geometry_.width, geometry_.height, test::code_of_depth(geometry_, 20.0));
  }
  const StereoGeometry& geometry() const override { return geometry_; }
  bool next(StereoFrame& frame) override {
    const std::size_t i = index_;
    if (i >= count_) return false;
    if (before_) before_(i);
    ++index_;
    frame.left = left_;
    frame.depth = depth_;
    frame.timestamp_s = kFramePeriodS * static_cast<double>(i);
    return true;
  }
  /// Frames handed out so far.
  std::size_t yielded() const { return index_; }

 private:
  StereoGeometry geometry_;
  std::size_t count_;
  std::function<void(std::size_t)> before_;
  cv::Mat left_;
  DepthImage depth_;
  std::size_t index_ = 0;
};

struct Delivered {
  PipelineFrameInfo info;
  Decision decision;
};

void expect_counts_add_up(const PipelineStats& s) {
  EXPECT_EQ(s.produced, s.processed + s.dropped)
      << "produced " << s.produced << ", processed " << s.processed << ", dropped " << s.dropped;
}

void expect_in_order(const std::vector<Delivered>& delivered) {
  for (std::size_t k = 1; k < delivered.size(); ++k) {
    EXPECT_LT(delivered[k - 1].info.index, delivered[k].info.index) << "decision " << k;
    EXPECT_LT(delivered[k - 1].info.timestamp_s, delivered[k].info.timestamp_s) << "decision " << k;
    EXPECT_EQ(delivered[k].decision.timestamp_s, delivered[k].info.timestamp_s) << "decision " << k;
  }
}

std::vector<std::size_t> indices(const std::vector<Delivered>& delivered) {
  std::vector<std::size_t> out;
  for (const Delivered& d : delivered) out.push_back(d.info.index);
  return out;
}

// ---- config
// --------------------------------------------------------------------------------------

TEST(PipelineConfig, CapacityBelowOneIsRefused) {
  ScriptedCamera camera(0);
  ObstacleAvoider avoider(camera.geometry());
  PipelineConfig config;
  config.queue_capacity = 0;
  test::expect_error([&] { PipelinedRunner runner(camera, avoider, config); },
                     {"PipelineConfig.queue_capacity", "0", ">= 1"});
  config.queue_capacity = 1;
  config.policy = static_cast<QueuePolicy>(7);
  test::expect_error([&] { config.validate(); }, {"PipelineConfig.policy", "7"});
  EXPECT_EQ(PipelineConfig{}.queue_capacity, 1);
  EXPECT_EQ(PipelineConfig{}.policy, QueuePolicy::kDropOldest);
  EXPECT_STREQ(to_string(QueuePolicy::kDropOldest), "drop_oldest");
  EXPECT_STREQ(to_string(QueuePolicy::kWait), "wait");
}

TEST(PipelinedRunner, AnEmptyStreamProducesNothing) {
  ScriptedCamera camera(0);
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  std::size_t calls = 0;
  const PipelineStats s = runner.run([&](const PipelineFrameInfo&, const Decision&) { ++calls; });
  EXPECT_EQ(s.produced, 0u);
  EXPECT_EQ(s.processed, 0u);
  EXPECT_EQ(s.dropped, 0u);
  EXPECT_EQ(calls, 0u);
}

// ---- the queue policy
// ----------------------------------------------------------------------------

// The avoider is held on frame 0 until the camera has yielded `kDrops + capacity` more frames;
// the camera is then held until the avoider has caught up. The first kDrops of those frames
// must be dropped (the oldest), the `capacity` newest processed in order, then every later one.
class DropOldest : public ::testing::TestWithParam<int> {};

TEST_P(DropOldest, TheOldestWaitingFramesAreDroppedAndTheNewestProcessed) {
  const int capacity = GetParam();
  constexpr std::size_t kDrops = 2;
  const std::size_t held = 1 + kDrops + static_cast<std::size_t>(capacity);  // next(held) waits
  const std::size_t count = held + 3;

  Progress entered;  // i + 1: next() has been entered for frame i
  Progress built;    // i + 1: the builder has run for frame i (it was taken from the queue)
  Progress decided;  // i + 1: the decision of frame i was delivered
  ScriptedCamera camera(count, [&](std::size_t i) {
    entered.reach(i + 1);
    if (i == 1) built.wait_for(1, "the avoider to take frame 0");
    if (i >= held) decided.wait_for(i, "the decision of frame " + std::to_string(i - 1));
  });
  ObstacleAvoider avoider(camera.geometry());
  PipelineConfig config;
  config.queue_capacity = capacity;
  PipelinedRunner runner(camera, avoider, config);

  std::vector<Delivered> delivered;
  const PipelineStats s = runner.run(
      [&](const StereoFrame& camera_frame, Frame&) {
        const std::size_t i = index_of(camera_frame.timestamp_s);
        built.reach(i + 1);
        // A slow process() on frame 0: the camera goes on meanwhile, up to next(held).
        if (i == 0) entered.wait_for(held + 1, "the camera to reach frame " + std::to_string(held));
      },
      [&](const PipelineFrameInfo& info, const Decision& decision) {
        delivered.push_back({info, decision});
        decided.reach(info.index + 1);
      });

  std::vector<std::size_t> expected{0};
  for (std::size_t i = 1 + kDrops; i < count; ++i) expected.push_back(i);
  EXPECT_EQ(indices(delivered), expected);
  expect_in_order(delivered);
  EXPECT_EQ(s.produced, count);
  EXPECT_EQ(s.dropped, kDrops);
  EXPECT_EQ(s.processed, count - kDrops);
  expect_counts_add_up(s);
  const PipelineStats after = runner.stats();
  EXPECT_EQ(after.produced, s.produced);
  EXPECT_EQ(after.processed, s.processed);
  EXPECT_EQ(after.dropped, s.dropped);
}

INSTANTIATE_TEST_SUITE_P(Capacities, DropOldest, ::testing::Values(1, 2, 3));

// With capacity 1 the avoider skips to the newest frame every time it was slow. Frames come in
// blocks of three: the avoider is slow on frame 3k (it waits until the camera has entered
// next(3k + 3), so that 3k + 1 and 3k + 2 were both queued, one after the other), and the camera
// waits before 3k + 1 and 3k + 3 until the avoider has taken the frame before. So 3k + 1 is
// always pushed out by 3k + 2, which is then processed: the newest, never the older one.
TEST(PipelinedRunner, WithCapacityOneTheAvoiderSkipsToTheNewestFrameEveryTime) {
  constexpr std::size_t kCount = 31;  // 3·10 + 1: the last frame starts a block of its own
  Progress entered, built;
  ScriptedCamera camera(kCount, [&](std::size_t i) {
    entered.reach(i + 1);
    if (i > 0 && i % 3 != 2) built.wait_for(i, "the avoider to take frame " + std::to_string(i - 1));
  });
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  std::vector<Delivered> delivered;
  const PipelineStats s = runner.run(
      [&](const StereoFrame& camera_frame, Frame&) {
        const std::size_t i = index_of(camera_frame.timestamp_s);
        built.reach(i + 1);
        if (i % 3 == 0 && i + 3 < kCount)
          entered.wait_for(i + 4, "the camera to enter next(" + std::to_string(i + 3) + ")");
      },
      [&](const PipelineFrameInfo& info, const Decision& decision) {
        delivered.push_back({info, decision});
      });
  std::vector<std::size_t> expected;
  for (std::size_t i = 0; i < kCount; ++i) {
    if (i % 3 != 1) expected.push_back(i);
  }
  EXPECT_EQ(indices(delivered), expected);
  expect_in_order(delivered);
  EXPECT_EQ(s.produced, kCount);
  EXPECT_EQ(s.dropped, kCount / 3);
  EXPECT_EQ(s.processed, expected.size());
  expect_counts_add_up(s);
}

// ---- order and counts under random speeds
// ---------------------------------------------------------

struct SpeedCase {
  int capacity;
  QueuePolicy policy;
};

class RandomSpeeds : public ::testing::TestWithParam<SpeedCase> {};

TEST_P(RandomSpeeds, DecisionsComeInOrderAndTheCountsAddUp) {
  const SpeedCase c = GetParam();
  constexpr std::size_t kCount = 60;
  auto gen = test::rng(static_cast<std::uint64_t>(1000 + 10 * c.capacity + static_cast<int>(c.policy)));
  std::mt19937 camera_rng(static_cast<unsigned>(gen())), process_rng(static_cast<unsigned>(gen()));
  std::uniform_int_distribution<int> camera_us(0, 3000), process_us(0, 5000);
  ScriptedCamera camera(kCount, [&](std::size_t) {
    std::this_thread::sleep_for(std::chrono::microseconds(camera_us(camera_rng)));  // a slow matcher
  });
  ObstacleAvoider avoider(camera.geometry());
  PipelineConfig config;
  config.queue_capacity = c.capacity;
  config.policy = c.policy;
  PipelinedRunner runner(camera, avoider, config);
  std::vector<Delivered> delivered;
  const PipelineStats s = runner.run(
      [&](const StereoFrame&, Frame& frame) {
        frame.v_cam = Eigen::Vector3d(0, 0, 2);
        std::this_thread::sleep_for(std::chrono::microseconds(process_us(process_rng)));  // a slow process()
      },
      [&](const PipelineFrameInfo& info, const Decision& decision) {
        delivered.push_back({info, decision});
      });

  expect_in_order(delivered);
  EXPECT_EQ(s.produced, kCount);
  EXPECT_EQ(s.processed, delivered.size());
  expect_counts_add_up(s);
  ASSERT_FALSE(delivered.empty());
  EXPECT_EQ(delivered.back().info.index, kCount - 1);  // the newest frame is never dropped
  for (const Delivered& d : delivered) EXPECT_EQ(index_of(d.info.timestamp_s), d.info.index);
  if (c.policy == QueuePolicy::kWait) {
    EXPECT_EQ(s.dropped, 0u);
    std::vector<std::size_t> all(kCount);
    for (std::size_t i = 0; i < kCount; ++i) all[i] = i;
    EXPECT_EQ(indices(delivered), all);
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, RandomSpeeds,
                         ::testing::Values(SpeedCase{1, QueuePolicy::kDropOldest},
                                           SpeedCase{2, QueuePolicy::kDropOldest},
                                           SpeedCase{4, QueuePolicy::kDropOldest}, SpeedCase{1, QueuePolicy::kWait},
                                           SpeedCase{3, QueuePolicy::kWait}));

// kWait with a fast camera and an avoider held on frame 0: the camera waits for room instead of
// dropping, so the queue never holds more than `capacity` frames and every frame is processed.
TEST(PipelinedRunner, WaitPolicyHoldsTheCameraInsteadOfDropping) {
  constexpr std::size_t kCount = 12;
  constexpr int kCapacity = 2;
  Progress entered;
  ScriptedCamera camera(kCount, [&](std::size_t i) { entered.reach(i + 1); });
  ObstacleAvoider avoider(camera.geometry());
  PipelineConfig config;
  config.queue_capacity = kCapacity;
  config.policy = QueuePolicy::kWait;
  PipelinedRunner runner(camera, avoider, config);
  std::vector<Delivered> delivered;
  std::size_t max_ahead = 0;
  const PipelineStats s = runner.run(
      [&](const StereoFrame& camera_frame, Frame&) {
        const std::size_t i = index_of(camera_frame.timestamp_s);
        // The camera fills the queue and then waits: next(i + kCapacity + 1) is entered (frames
        // i + 1 … i + kCapacity queued, frame i + kCapacity + 1 being made), no later one.
        if (i + kCapacity + 1 < kCount) entered.wait_for(i + kCapacity + 2, "the camera to fill the queue");
        max_ahead = std::max(max_ahead, entered.value() - (i + 1));
      },
      [&](const PipelineFrameInfo& info, const Decision& decision) {
        delivered.push_back({info, decision});
      });
  EXPECT_EQ(s.produced, kCount);
  EXPECT_EQ(s.processed, kCount);
  EXPECT_EQ(s.dropped, 0u);
  EXPECT_EQ(delivered.size(), kCount);
  expect_in_order(delivered);
  // Taken: frame i; queued at most i+1 … i+kCapacity; in next(): i+kCapacity+1; no further.
  EXPECT_LE(max_ahead, static_cast<std::size_t>(kCapacity) + 1);
}

// ---- errors
// ----------------------------------------------------------------------------------------

// The camera yields frames 0–2 and then throws: the three decisions are delivered first (as a
// sequential loop would), then run() rethrows the camera's exception, of its own type.
TEST(PipelinedRunner, ACameraErrorReachesRunsCallerAfterTheFramesBeforeIt) {
  Progress built;
  ScriptedCamera camera(kEndless, [&](std::size_t i) {
    if (i > 0) built.wait_for(i, "the avoider to take frame " + std::to_string(i - 1));
    if (i == 3) throw Error("matcher failed on frame 3");
  });
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  std::vector<std::size_t> decided;
  const std::string message = test::error_message([&] {
    runner.run([&](const StereoFrame& f, Frame&) { built.reach(index_of(f.timestamp_s) + 1); },
               [&](const PipelineFrameInfo& info, const Decision&) { decided.push_back(info.index); });
  });
  EXPECT_EQ(message, "depthavoid: matcher failed on frame 3");
  EXPECT_EQ(decided, (std::vector<std::size_t>{0, 1, 2}));
  const PipelineStats s = runner.stats();
  EXPECT_EQ(s.produced, 3u);
  EXPECT_EQ(s.processed, 3u);
  EXPECT_EQ(s.dropped, 0u);
}

TEST(PipelinedRunner, AnyCameraExceptionTypeIsCarried) {
  ScriptedCamera camera(kEndless, [](std::size_t) { throw std::runtime_error("no device"); });
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  try {
    runner.run(PipelinedRunner::DecisionHandler());
    ADD_FAILURE() << "run() did not throw";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "no device");
  }
  EXPECT_EQ(runner.stats().produced, 0u);
  // The runner is usable again: the next run meets the same error.
  EXPECT_THROW(runner.run(PipelinedRunner::DecisionHandler()), std::runtime_error);
}

// process() refuses frame 2 (its size is not the geometry's): run() stops the endless camera,
// joins it and rethrows the avoider's Error.
TEST(PipelinedRunner, AProcessErrorStopsTheRunAndIsRethrown) {
  ScriptedCamera camera(kEndless, [](std::size_t) { std::this_thread::sleep_for(std::chrono::microseconds(200)); });
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  std::vector<std::size_t> decided;
  const cv::Mat small_left = test::noise_image(80, 60, 3);
  const DepthImage small_depth(80, 60, 100);
  const std::string message = test::error_message([&] {
    runner.run(
        [&](const StereoFrame&, Frame& frame) {
          if (decided.size() == 2) {
            frame.left = small_left;
            frame.depth = small_depth;
          }
        },
        [&](const PipelineFrameInfo& info, const Decision&) { decided.push_back(info.index); });
  });
  test::expect_error_naming(message, "80");
  EXPECT_EQ(decided.size(), 2u);
  const PipelineStats s = runner.stats();
  EXPECT_EQ(s.processed, 3u);  // the refused frame was handed to process()
  expect_counts_add_up(s);
}

TEST(PipelinedRunner, ADecisionCallbackExceptionIsRethrown) {
  ScriptedCamera camera(kEndless);
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  std::size_t calls = 0;
  try {
    runner.run([&](const PipelineFrameInfo&, const Decision&) {
      if (++calls == 4) throw std::logic_error("flight controller gone");
    });
    ADD_FAILURE() << "run() did not throw";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "flight controller gone");
  }
  EXPECT_EQ(calls, 4u);
  expect_counts_add_up(runner.stats());
}

TEST(PipelinedRunner, ASecondRunWhileOneIsActiveIsAnError) {
  ScriptedCamera camera(5);
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  const std::string message = test::error_message([&] {
    runner.run([&](const PipelineFrameInfo&, const Decision&) { runner.run(PipelinedRunner::DecisionHandler()); });
  });
  test::expect_error_naming(message, "already active");
  expect_counts_add_up(runner.stats());
}

// ---- stop and shutdown
// -------------------------------------------------------------------------------

// An endless, free-running camera (it drops frames at will): stop() in the callback of the
// fifth decision ends the run; that decision is the last one. A second run goes on from there.
TEST(PipelinedRunner, StopFromTheDecisionCallbackEndsTheRun) {
  ScriptedCamera camera(kEndless, [](std::size_t) { std::this_thread::sleep_for(std::chrono::microseconds(100)); });
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  for (int run = 0; run < 2; ++run) {
    std::vector<Delivered> delivered;
    const PipelineStats s = runner.run([&](const PipelineFrameInfo& info, const Decision& decision) {
      delivered.push_back({info, decision});
      if (delivered.size() == 5) runner.stop();
    });
    EXPECT_EQ(delivered.size(), 5u) << "run " << run;
    EXPECT_EQ(s.processed, 5u) << "run " << run;
    expect_counts_add_up(s);
    expect_in_order(delivered);
  }
  EXPECT_GE(camera.yielded(), 10u);
}

// stop() from another thread while the camera is blocked inside next(): run() returns once that
// next() has returned, and its frame (made after the stop) is dropped.
TEST(PipelinedRunner, StopFromAnotherThreadWaitsForTheCamerasCurrentFrame) {
  Progress entered, decided, stopped;
  ScriptedCamera camera(kEndless, [&](std::size_t i) {
    entered.reach(i + 1);
    if (i == 1) stopped.wait_for(1, "stop()");  // a camera waiting for its next exposure
  });
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  std::thread stopper([&] {
    try {
      decided.wait_for(1, "the first decision");
      entered.wait_for(2, "the camera to enter next(1)");
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
    }
    runner.stop();
    stopped.reach(1);
  });
  const PipelineStats s = runner.run([&](const PipelineFrameInfo&, const Decision&) { decided.reach(1); });
  stopper.join();
  EXPECT_EQ(s.produced, 2u);
  EXPECT_EQ(s.processed, 1u);
  EXPECT_EQ(s.dropped, 1u);
}

TEST(PipelinedRunner, AStopBeforeRunEndsTheNextRunAtOnce) {
  ScriptedCamera camera(4);
  ObstacleAvoider avoider(camera.geometry());
  PipelinedRunner runner(camera, avoider);
  runner.stop();
  std::size_t calls = 0;
  auto count = [&](const PipelineFrameInfo&, const Decision&) { ++calls; };
  PipelineStats s = runner.run(count);
  EXPECT_EQ(s.produced, 0u);
  EXPECT_EQ(camera.yielded(), 0u);
  // The stop was used up by that run: the next one runs the stream to its end.
  PipelineConfig lossless;
  lossless.policy = QueuePolicy::kWait;
  PipelinedRunner lossless_runner(camera, avoider, lossless);
  s = lossless_runner.run(count);
  EXPECT_EQ(s.produced, 4u);
  EXPECT_EQ(s.processed, 4u);
  EXPECT_EQ(calls, 4u);
  s = runner.run(count);  // the stream has ended
  EXPECT_EQ(s.produced, 0u);
}

// Destroying the runner while run() is active on another thread stops the run and waits for it.
TEST(PipelinedRunner, TheDestructorStopsARunOnAnotherThread) {
  ScriptedCamera camera(kEndless, [](std::size_t) { std::this_thread::sleep_for(std::chrono::microseconds(300)); });
  ObstacleAvoider avoider(camera.geometry());
  auto runner = std::make_unique<PipelinedRunner>(camera, avoider);
  PipelinedRunner* raw = runner.get();
  Progress decided;
  std::atomic<bool> returned{false};
  PipelineStats s;
  std::thread t([&] {
    s = raw->run([&](const PipelineFrameInfo& info, const Decision&) { decided.reach(info.index + 1); });
    returned.store(true);
  });
  try {
    decided.wait_for(3, "three decisions");
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  runner.reset();  // stops the run and waits for it
  t.join();
  EXPECT_TRUE(returned.load());
  EXPECT_GE(s.processed, 1u);
  expect_counts_add_up(s);
}

// A runner destroyed without a run, or after one, joins nothing and hangs on nothing.
TEST(PipelinedRunner, TheDestructorAfterARunIsQuiet) {
  ScriptedCamera camera(3);
  ObstacleAvoider avoider(camera.geometry());
  { PipelinedRunner unused(camera, avoider); }
  {
    PipelinedRunner runner(camera, avoider);
    EXPECT_EQ(runner.run(PipelinedRunner::DecisionHandler()).produced, 3u);
  }
}

// ---- the same decisions as a sequential loop
// ----------------------------------------------------------

/// The Motorcycle pair, resized to (320 + 2·count)×240, as a camera that runs a StereoMatcher in
/// next(): frame i is the 320×240 window at x = 2·i (the scene drifts left), so that the tracker
/// and the ring search have something to do.
class MotorcycleCamera : public StereoCamera {
 public:
  MotorcycleCamera(std::size_t count, std::function<void(std::size_t)> before = {})
      : geometry_(geometry_of(count)), matcher_(geometry_), count_(count), before_(std::move(before)) {
    const cv::Size size(full_width(count), 240);
    cv::resize(test::read_image("middlebury2014-motorcycle/left.png"), left_, size, 0, 0, cv::INTER_AREA);
    cv::resize(test::read_image("middlebury2014-motorcycle/right.png"), right_, size, 0, 0, cv::INTER_AREA);
  }
  static int full_width(std::size_t count) { return 320 + 2 * static_cast<int>(count); }
  static StereoGeometry geometry_of(std::size_t count) {
    StereoGeometry g = read_middlebury_calibration(test::data_path("middlebury2014-motorcycle/calib.txt"))
                           .scaled(full_width(count), 240);
    g.width = 320;
    return g;
  }
  const StereoGeometry& geometry() const override { return geometry_; }
  const StereoMatcher& matcher() const { return matcher_; }
  bool next(StereoFrame& frame) override {
    const std::size_t i = index_;
    if (i >= count_) return false;
    if (before_) before_(i);
    ++index_;
    const cv::Rect window(static_cast<int>(2 * i), 0, 320, 240);
    frame.left = left_(window).clone();
    frame.depth = matcher_.compute(frame.left, right_(window).clone());
    frame.timestamp_s = kFramePeriodS * static_cast<double>(i);
    return true;
  }

 private:
  StereoGeometry geometry_;
  StereoMatcher matcher_;
  std::size_t count_;
  std::function<void(std::size_t)> before_;
  cv::Mat left_, right_;
  std::size_t index_ = 0;
};

AvoiderConfig motorcycle_config(const StereoMatcher& matcher) {
  FileConfig file;
  read_config(std::string(DEPTHAVOID_SOURCE_DIR) + "/examples/config/motorcycle.yaml", file);
  file.avoider.unseen_columns.left = matcher.unmatched_columns().left;
  file.avoider.unseen_columns.right = matcher.unmatched_columns().right;
  return file.avoider;
}

/// The vehicle's part of frame i: a slow robot (at most 0.2 m/s, motorcycle.yaml allows 1 m/s),
/// at rest first, then changing its direction every three frames.
void vehicle_state(const StereoFrame& camera_frame, Frame& frame) {
  const std::size_t i = index_of(camera_frame.timestamp_s);
  static const Eigen::Vector3d kVelocities[] = {
      {0.0, 0.0, 0.0}, {-0.06, -0.02, 0.2}, {0.0, 0.0, 0.2}, {0.08, -0.1, 0.18}};
  frame.v_cam = kVelocities[(i / 3) % 4];
}

void expect_same_vector(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    if (std::isnan(a[k]) && std::isnan(b[k])) continue;
    EXPECT_EQ(a[k], b[k]) << what << "[" << k << "]";
  }
}

/// Every field of two decisions but the timings.
void expect_same_decision(const Decision& a, const Decision& b, std::size_t frame) {
  const std::string at = " (frame " + std::to_string(frame) + ")";
  EXPECT_EQ(a.source, b.source) << to_string(a.source) << " vs " << to_string(b.source) << at;
  expect_same_vector(a.pixel, b.pixel, "pixel" + at);
  expect_same_vector(a.target_cam, b.target_cam, "target_cam" + at);
  expect_same_vector(a.target_vehicle, b.target_vehicle, "target_vehicle" + at);
  EXPECT_EQ(a.free_distance_m, b.free_distance_m) << at;
  EXPECT_EQ(a.yaw_hint, b.yaw_hint) << at;
  EXPECT_EQ(a.decision_distance_m, b.decision_distance_m) << at;
  EXPECT_EQ(a.goal_clamped, b.goal_clamped) << at;
  EXPECT_EQ(a.goal_behind, b.goal_behind) << at;
  EXPECT_EQ(a.timestamp_s, b.timestamp_s) << at;
  EXPECT_EQ(a.frames_gap, b.frames_gap) << at;
  EXPECT_EQ(a.stale_frame, b.stale_frame) << at;
  EXPECT_EQ(a.frame_age_s, b.frame_age_s) << at;
  EXPECT_EQ(a.counts.specks_removed, b.counts.specks_removed) << at;
  EXPECT_EQ(a.counts.sky_pixels, b.counts.sky_pixels) << at;
  EXPECT_EQ(a.counts.dark_cells, b.counts.dark_cells) << at;
  EXPECT_EQ(a.counts.candidates, b.counts.candidates) << at;
  EXPECT_EQ(a.counts.corridors_tested, b.counts.corridors_tested) << at;
  EXPECT_EQ(a.counts.corridors_unseen, b.counts.corridors_unseen) << at;
  EXPECT_EQ(a.counts.corridors_remembered, b.counts.corridors_remembered) << at;
  EXPECT_EQ(a.counts.remembered_points, b.counts.remembered_points) << at;
  EXPECT_EQ(a.counts.cells_visited, b.counts.cells_visited) << at;
}

// A consumer that keeps up: the camera matches frame i while the avoider processes frame i − 1
// (next(i) waits only until frame i − 1 has left the queue), so nothing is dropped, and every
// decision is the one a sequential loop (next, then process) makes with a fresh avoider.
TEST(PipelinedRunner, AFastConsumerDropsNothingAndDecidesAsASequentialLoop) {
  constexpr std::size_t kCount = 10;

  std::vector<Decision> sequential;
  {
    MotorcycleCamera camera(kCount);
    ObstacleAvoider avoider(camera.geometry(), motorcycle_config(camera.matcher()));
    StereoFrame camera_frame;
    while (camera.next(camera_frame)) {
      Frame frame(camera_frame);
      vehicle_state(camera_frame, frame);
      sequential.push_back(avoider.process(frame));
    }
  }
  ASSERT_EQ(sequential.size(), kCount);

  Progress built;
  MotorcycleCamera camera(kCount, [&](std::size_t i) {
    if (i > 0) built.wait_for(i, "the avoider to take frame " + std::to_string(i - 1));
  });
  ObstacleAvoider avoider(camera.geometry(), motorcycle_config(camera.matcher()));
  PipelinedRunner runner(camera, avoider);
  std::vector<Delivered> delivered;
  const PipelineStats s = runner.run(
      [&](const StereoFrame& camera_frame, Frame& frame) {
        vehicle_state(camera_frame, frame);
        built.reach(index_of(camera_frame.timestamp_s) + 1);
      },
      [&](const PipelineFrameInfo& info, const Decision& decision) {
        delivered.push_back({info, decision});
      });

  EXPECT_EQ(s.produced, kCount);
  EXPECT_EQ(s.processed, kCount);
  EXPECT_EQ(s.dropped, 0u);
  ASSERT_EQ(delivered.size(), kCount);
  std::vector<int> sources;
  for (std::size_t i = 0; i < kCount; ++i) {
    EXPECT_EQ(delivered[i].info.index, i);
    expect_same_decision(delivered[i].decision, sequential[i], i);
    sources.push_back(static_cast<int>(sequential[i].source));
  }
  // The sequence takes at least three decision steps (quadtree, tracked, ring, hover when this
  // was written): the comparison covers the state carried between frames, not one repeated path.
  std::sort(sources.begin(), sources.end());
  EXPECT_GE(std::unique(sources.begin(), sources.end()) - sources.begin(), 3);
}

}  // namespace
