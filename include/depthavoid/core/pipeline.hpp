#pragma once
// PipelinedRunner — stereo matching of frame n+1 while the avoider decides on frame n
// (docs/pipeline.md).
//
// Run one after the other on one thread, a frame costs matching + process(): SGBM takes
// 30–60 ms at 640×480 and process() about 1–2 ms more, so the chain runs at 1 / (matching +
// processing). A PipelinedRunner calls the camera's next() (for a stereo camera: the matcher) on
// a thread of its own, and ObstacleAvoider::process() on the thread that calls run(), so that
// the two overlap: on two free cores the chain runs at 1 / max(matching, processing).
//
// Between the two threads a bounded queue holds the frames that wait for the avoider. When the
// camera yields a frame and the queue is full, the oldest waiting frame is dropped
// (QueuePolicy::kDropOldest, the default): the avoider never falls behind the camera, and with a
// capacity of 1 (the default) the frame it takes is always the newest one there is. A dropped
// frame is never processed; decisions come in the camera's order.
//
// Threads: the camera is used only by the runner's camera thread while run() is active, the
// avoider and both callbacks only by the thread that called run() (the avoider's accessors, such
// as filtered_depth(), may be read in the decision callback: they are of that decision's frame).
// Neither needs to be thread-safe; neither may be used elsewhere during run(). stop() and stats()
// may be called from any thread. Part of depthavoid::core (std::thread; no other dependency).

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>

#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_camera.hpp"

namespace depthavoid {

/// What the camera thread does with a new frame when the queue is full.
enum class QueuePolicy {
  /// Drop the oldest waiting frame to make room: the avoider keeps up with the camera (live).
  kDropOldest,
  /// Wait until the avoider has taken a frame: nothing is dropped, the avoider may fall behind
  /// the camera by up to queue_capacity frames (recorded sequences, where only the order counts).
  kWait,
};
const char* to_string(QueuePolicy policy);

struct PipelineConfig {
  /// Frames that may wait between the camera and the avoider (≥ 1). 1: the avoider always gets
  /// the newest frame; more absorb a slow process() now and then, at the cost of deciding on
  /// older frames.
  int queue_capacity = 1;
  QueuePolicy policy = QueuePolicy::kDropOldest;

  /// Throws Error for a capacity < 1 or an unknown policy.
  void validate() const;
};

/// The frame a decision is of.
struct PipelineFrameInfo {
  /// Its position in the camera's stream during this run (0: the first frame next() yielded).
  /// Indices missing between two decisions are frames that were dropped.
  std::size_t index = 0;
  double timestamp_s = 0.0;  ///< StereoFrame::timestamp_s (s)
};

/// Frame counts of a run. Once run() has returned: produced = processed + dropped.
struct PipelineStats {
  std::size_t produced = 0;   ///< frames the camera yielded (next() returned true)
  std::size_t processed = 0;  ///< frames handed to ObstacleAvoider::process()
  /// Frames never processed: pushed out of a full queue by a newer one (kDropOldest), or still
  /// waiting when the run was stopped or process() threw.
  std::size_t dropped = 0;
};

/// Runs a StereoCamera and an ObstacleAvoider as a two-stage pipeline (see the top of this file).
///
///   PipelinedRunner runner(camera, avoider);            // capacity 1, drop the oldest
///   runner.run([&](const StereoFrame& camera_frame, Frame& frame) {
///                frame.v_vehicle = velocity_at(camera_frame.timestamp_s);  // the vehicle's part
///              },
///              [&](const PipelineFrameInfo& info, const Decision& decision) { send(decision); });
///
/// The runner holds references: the camera and the avoider must outlive it.
class PipelinedRunner {
 public:
  /// Adds the vehicle's part (velocity, attitude, pose, goal, now_s) to `frame`, which arrives
  /// as Frame(camera_frame). Called on run()'s thread, just before process(), for the frames
  /// that are processed only.
  using FrameBuilder = std::function<void(const StereoFrame& camera_frame, Frame& frame)>;
  /// Receives each decision, on run()'s thread, right after process().
  using DecisionHandler = std::function<void(const PipelineFrameInfo& info, const Decision& decision)>;

  /// Throws Error for an invalid config.
  PipelinedRunner(StereoCamera& camera, ObstacleAvoider& avoider, const PipelineConfig& config = {});
  /// Stops a run in progress on another thread and waits until run() has returned (so not from
  /// run()'s own callbacks, which would wait for themselves).
  ~PipelinedRunner();
  PipelinedRunner(const PipelinedRunner&) = delete;
  PipelinedRunner& operator=(const PipelinedRunner&) = delete;

  /// Runs until the camera's stream ends (the frames still waiting are processed first) or
  /// stop() is called (the frames still waiting are dropped), and returns the counts. Blocks;
  /// the camera thread is joined before it returns or throws, whatever happened.
  ///
  /// Exceptions: one thrown by the camera's next() is rethrown here, after the frames the
  /// camera yielded before it have been processed, as a sequential loop would have done. One
  /// thrown by process() or a callback stops the run and is rethrown here (a later camera error
  /// of the same run is then discarded). Throws Error when a run is already active. Either
  /// callback may be empty: no vehicle state (Frame(camera_frame) as it is), decisions ignored.
  /// run() may be called again after it returned: the camera goes on from where it was.
  PipelineStats run(const FrameBuilder& build_frame, const DecisionHandler& on_decision);
  PipelineStats run(const DecisionHandler& on_decision) { return run(FrameBuilder(), on_decision); }

  /// Ends the run: no decision is delivered after the one whose callback calls stop() (or after
  /// the current one, from another thread). Returns at once; run() returns once the camera's
  /// current next() has returned (a camera blocked in next() is not interrupted). A stop()
  /// while no run is active ends the next run() at once (it returns without a frame).
  /// Thread-safe.
  void stop();

  /// The counts of the run in progress so far, or of the last one. Thread-safe.
  PipelineStats stats() const;

  const PipelineConfig& config() const { return config_; }

 private:
  struct Item {
    StereoFrame frame;
    std::size_t index = 0;
  };
  void camera_loop();
  void process_loop(const FrameBuilder& build_frame, const DecisionHandler& on_decision);

  StereoCamera& camera_;
  ObstacleAvoider& avoider_;
  PipelineConfig config_;

  mutable std::mutex mutex_;
  std::condition_variable changed_;  // any of the state below changed
  std::deque<Item> queue_;
  PipelineStats stats_;
  bool running_ = false;         // a run() is active
  bool stop_requested_ = false;  // cleared when a run() returns
  bool camera_done_ = false;     // the camera thread has ended (stream end, stop, error)
  std::exception_ptr camera_error_;
};

}  // namespace depthavoid
