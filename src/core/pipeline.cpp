// PipelinedRunner (pipeline.hpp): the camera on a thread of its own, process() on run()'s.
//
// One mutex guards the queue, the counts and the flags; one condition variable announces every
// change of them (waiters re-check their own predicate), which is cheap at frame rates. Counts
// change only under the mutex, so that produced = processed + dropped + queued at every moment.

#include "depthavoid/core/pipeline.hpp"

#include <thread>
#include <utility>

namespace depthavoid {

const char* to_string(QueuePolicy policy) {
  switch (policy) {
    case QueuePolicy::kDropOldest: return "drop_oldest";
    case QueuePolicy::kWait: return "wait";
  }
  return "?";
}

void PipelineConfig::validate() const {
  if (queue_capacity < 1) {
    detail::fail("PipelineConfig.queue_capacity = ", queue_capacity, " must be >= 1");
  }
  if (policy != QueuePolicy::kDropOldest && policy != QueuePolicy::kWait) {
    detail::fail("PipelineConfig.policy = ", static_cast<int>(policy), " is not a QueuePolicy");
  }
}

PipelinedRunner::PipelinedRunner(StereoCamera& camera, ObstacleAvoider& avoider, const PipelineConfig& config)
    : camera_(camera), avoider_(avoider), config_(config) {
  config_.validate();
}

PipelinedRunner::~PipelinedRunner() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!running_) return;
  stop_requested_ = true;
  changed_.notify_all();
  // run() touches no member after it has cleared running_ (under the mutex).
  changed_.wait(lock, [this] { return !running_; });
}

void PipelinedRunner::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_requested_ = true;
  }
  changed_.notify_all();
}

PipelineStats PipelinedRunner::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

PipelineStats PipelinedRunner::run(const FrameBuilder& build_frame, const DecisionHandler& on_decision) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (running_) detail::fail("PipelinedRunner::run: a run is already active (one at a time)");
    running_ = true;
    stats_ = PipelineStats{};
    queue_.clear();
    camera_done_ = false;
    camera_error_ = nullptr;
    // stop_requested_ is left as it is: a stop() before this run ends it at once.
  }

  std::exception_ptr process_error;
  std::thread camera_thread;
  try {
    camera_thread = std::thread(&PipelinedRunner::camera_loop, this);
  } catch (...) {
    process_error = std::current_exception();  // no thread: nothing ran
  }
  if (camera_thread.joinable()) {
    try {
      process_loop(build_frame, on_decision);
    } catch (...) {
      process_error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_requested_ = true;  // ends the camera thread (after its current next())
    }
    changed_.notify_all();
    camera_thread.join();
  }

  PipelineStats result;
  std::exception_ptr camera_error;
  std::deque<Item> left_over;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.dropped += queue_.size();  // waiting when the run stopped: never processed
    left_over.swap(queue_);
    result = stats_;
    camera_error = camera_error_;
    camera_error_ = nullptr;
    stop_requested_ = false;
    running_ = false;
    changed_.notify_all();  // the destructor may be waiting for this
  }
  // From here on no member is touched: the runner may already be destroyed.
  if (process_error) std::rethrow_exception(process_error);
  if (camera_error) std::rethrow_exception(camera_error);
  return result;
}

void PipelinedRunner::camera_loop() {
  const auto capacity = static_cast<std::size_t>(config_.queue_capacity);
  try {
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stop_requested_) break;
      }
      StereoFrame frame;
      if (!camera_.next(frame)) break;  // the matcher runs here, outside the lock

      Item dropped;  // released outside the lock
      {
        std::unique_lock<std::mutex> lock(mutex_);
        const std::size_t index = stats_.produced++;
        if (stop_requested_) {
          ++stats_.dropped;
          break;
        }
        if (queue_.size() >= capacity) {
          if (config_.policy == QueuePolicy::kDropOldest) {
            dropped = std::move(queue_.front());
            queue_.pop_front();
            ++stats_.dropped;
          } else {
            changed_.wait(lock, [&] { return stop_requested_ || queue_.size() < capacity; });
            if (stop_requested_) {
              ++stats_.dropped;
              break;
            }
          }
        }
        queue_.push_back(Item{std::move(frame), index});
      }
      changed_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    camera_error_ = std::current_exception();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    camera_done_ = true;
  }
  changed_.notify_all();
}

void PipelinedRunner::process_loop(const FrameBuilder& build_frame, const DecisionHandler& on_decision) {
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [this] { return stop_requested_ || !queue_.empty() || camera_done_; });
      if (stop_requested_ || queue_.empty()) return;  // stopped, or the stream ended and is drained
      item = std::move(queue_.front());
      queue_.pop_front();
      ++stats_.processed;
    }
    changed_.notify_all();  // room in the queue (QueuePolicy::kWait)

    Frame frame(item.frame);
    if (build_frame) build_frame(item.frame, frame);
    const Decision decision = avoider_.process(frame);
    if (on_decision) on_decision(PipelineFrameInfo{item.index, item.frame.timestamp_s}, decision);
  }
}

}  // namespace depthavoid
