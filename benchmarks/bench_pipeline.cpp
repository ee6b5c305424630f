// Frames per second of the stereo chain (docs/pipeline.md): matching + ObstacleAvoider::process()
// one after the other on one thread, beside the PipelinedRunner (matching of frame n+1 on the
// camera thread while process() runs on frame n), the matcher alone and process() alone, for
// SGBM and BM at 320×240 and 640×480.
//
// Input: the bundled Middlebury Motorcycle pair resized (INTER_AREA) to the size, the
// Middlebury calibration scaled to it (bench_common.hpp), the config of
// examples/config/motorcycle.yaml (an indoor scene 2–5 m deep: τ = 3 m, r = 0.1 m, safe model)
// with the matcher's blind columns, the vehicle at rest. The matcher is StereoMatcher with the
// default StereoMatcherConfig resolved for the geometry (SGBM or BM).
//
// The camera (MatchingReplayCamera) replays that pair kFramesPerRun times and runs the matcher
// in next(), as ImagePairSequence does with files. One iteration of the sequential and the
// pipelined benchmarks is one run of the whole stream from a rewound camera and a reset avoider:
//   matcher/<algo>/<size>                    StereoMatcher::compute alone, one frame per iteration
//   process/<algo>/<size>                    ObstacleAvoider::process alone on that matcher's
//                                            depth (the same frame again), one frame per iteration;
//                                            the label is its decision step
//   sequential/<algo>/<size>                 next() then process(), frame after frame, one thread
//   pipelined/<algo>/<size>/<policy>/q<cap>  PipelinedRunner::run, queue capacity cap, policy
//                                            drop_oldest (the default) or wait (nothing dropped)
//   paired/<algo>/<size>                     matcher, process, sequential, pipelined drop_oldest
//                                            q1 and wait q2 interleaved in each iteration, for a
//                                            fair comparison on a loaded machine
//   device/<size>/wait_<ms>ms                a camera whose matcher is a device (next() waits
//                                            ms, using no core, for a depth image matched
//                                            beforehand): sequential beside pipelined, paired
// Counters: fps = decisions per second of wall-clock time (all benchmarks UseRealTime, since two
// threads run); for the pipelined runs also camera_fps (frames the camera yielded per second)
// and dropped_pct (share of them dropped); for paired, each way's fps, the speedup of pipelined
// over sequential and the ideal one. OpenCV runs on one thread per caller
// (cv::setNumThreads(1) in main), as in bench_avoider: the matcher on one core, process() on the
// other.

#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <string>
#include <thread>
#include <tuple>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench_common.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/pipeline.hpp"
#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"

namespace {

using namespace depthavoid;
using namespace depthavoid::bench;

constexpr std::size_t kFramesPerRun = 16;
constexpr double kCameraFps = 30.0;  // timestamps only; the camera runs as fast as it matches

const char* algorithm_name(MatcherAlgorithm a) { return a == MatcherAlgorithm::kSGBM ? "sgbm" : "bm"; }

struct Chain {
  StereoGeometry geometry;
  cv::Mat left, right;  ///< CV_8UC1
  StereoMatcherConfig matcher;
  AvoiderConfig avoider;
};

Chain chain(int w, int h, MatcherAlgorithm algorithm) {
  Chain c;
  c.geometry = motorcycle_geometry(w, h);
  const StereoPair& pair = motorcycle_pair(w, h);
  c.left = pair.left_gray;
  c.right = pair.right_gray;
  FileConfig file;
  try {
    read_config(data_path("../config/motorcycle.yaml"), file);
  } catch (const Error& e) {
    setup_failure(e.what());
  }
  c.matcher = file.matcher;
  c.matcher.algorithm = algorithm;
  c.avoider = file.avoider;
  const StereoMatcher::UnmatchedColumns blind = StereoMatcher(c.geometry, c.matcher).unmatched_columns();
  c.avoider.unseen_columns.left = blind.left;
  c.avoider.unseen_columns.right = blind.right;
  return c;
}

/// Replays one rectified pair `frames` times, matching it in every next().
class MatchingReplayCamera : public StereoCamera {
 public:
  MatchingReplayCamera(const Chain& c, std::size_t frames)
      : geometry_(c.geometry), matcher_(c.geometry, c.matcher), left_(c.left), right_(c.right), frames_(frames) {}
  const StereoGeometry& geometry() const override { return geometry_; }
  bool next(StereoFrame& frame) override {
    if (index_ >= frames_) return false;
    frame.depth = matcher_.compute(left_, right_);
    frame.left = left_;
    frame.timestamp_s = static_cast<double>(index_) / kCameraFps;
    ++index_;
    return true;
  }
  void rewind() { index_ = 0; }
  StereoMatcher& matcher() { return matcher_; }

 private:
  StereoGeometry geometry_;
  StereoMatcher matcher_;
  cv::Mat left_, right_;
  std::size_t frames_;
  std::size_t index_ = 0;
};

void set_fps(benchmark::State& state, double frames) {
  state.counters["fps"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
}

void bench_matcher(benchmark::State& state, int w, int h, MatcherAlgorithm algorithm) {
  const Chain c = chain(w, h, algorithm);
  StereoMatcher matcher(c.geometry, c.matcher);
  DepthImage depth = matcher.compute(c.left, c.right);  // sizes OpenCV's buffers
  for (auto _ : state) {
    depth = matcher.compute(c.left, c.right);
    benchmark::DoNotOptimize(depth.mat().data);
  }
  set_fps(state, static_cast<double>(state.iterations()));
}

void bench_process(benchmark::State& state, int w, int h, MatcherAlgorithm algorithm) {
  const Chain c = chain(w, h, algorithm);
  MatchingReplayCamera camera(c, 1);
  StereoFrame camera_frame;
  camera.next(camera_frame);
  ObstacleAvoider avoider(c.geometry, c.avoider);
  const Frame frame(camera_frame);
  Decision d;
  for (int k = 0; k < 3; ++k) d = avoider.process(frame);  // warm-up: sizes the buffers
  for (auto _ : state) {
    d = avoider.process(frame);
    benchmark::DoNotOptimize(d.free_distance_m);
  }
  set_fps(state, static_cast<double>(state.iterations()));
  state.SetLabel(to_string(d.source));  // the steady decision step
}

void bench_sequential(benchmark::State& state, int w, int h, MatcherAlgorithm algorithm) {
  const Chain c = chain(w, h, algorithm);
  MatchingReplayCamera camera(c, kFramesPerRun);
  ObstacleAvoider avoider(c.geometry, c.avoider);
  double frames = 0;
  for (auto _ : state) {
    camera.rewind();
    avoider.reset();
    StereoFrame camera_frame;
    while (camera.next(camera_frame)) {
      const Decision d = avoider.process(Frame(camera_frame));
      benchmark::DoNotOptimize(d.free_distance_m);
      frames += 1;
    }
  }
  set_fps(state, frames);
}

void bench_pipelined(benchmark::State& state, int w, int h, MatcherAlgorithm algorithm, QueuePolicy policy,
                     int capacity) {
  const Chain c = chain(w, h, algorithm);
  MatchingReplayCamera camera(c, kFramesPerRun);
  ObstacleAvoider avoider(c.geometry, c.avoider);
  PipelineConfig config;
  config.policy = policy;
  config.queue_capacity = capacity;
  PipelinedRunner runner(camera, avoider, config);
  double produced = 0, processed = 0, dropped = 0;
  for (auto _ : state) {
    camera.rewind();
    avoider.reset();
    const PipelineStats s =
        runner.run([](const PipelineFrameInfo&, const Decision& d) { benchmark::DoNotOptimize(d.free_distance_m); });
    produced += static_cast<double>(s.produced);
    processed += static_cast<double>(s.processed);
    dropped += static_cast<double>(s.dropped);
  }
  set_fps(state, processed);
  state.counters["camera_fps"] = benchmark::Counter(produced, benchmark::Counter::kIsRate);
  state.counters["dropped_pct"] = produced > 0 ? 100.0 * dropped / produced : 0.0;
}

/// The five ways side by side, interleaved within each iteration (in an order that rotates from
/// one iteration to the next), so that a load that changes over time (a shared machine) hits them
/// alike: kFramesPerRun frames of each, fps from their own wall-clock times. The pipelined runs
/// are drop_oldest q1 (its fps counts decisions; camera_fps the frames matched, dropped_pct the
/// share dropped) and wait q2 (nothing dropped: its fps is the throughput). `speedup` and
/// `speedup_wait` are their fps over the sequential one; `ideal_speedup` is what two free cores
/// would give with the times measured alone, (matching + processing) / max(matching, processing).
void bench_paired(benchmark::State& state, int w, int h, MatcherAlgorithm algorithm) {
  using Clock = std::chrono::steady_clock;
  const Chain c = chain(w, h, algorithm);
  MatchingReplayCamera camera(c, kFramesPerRun);
  ObstacleAvoider avoider(c.geometry, c.avoider);
  PipelinedRunner runner(camera, avoider);
  PipelineConfig lossless;
  lossless.policy = QueuePolicy::kWait;
  lossless.queue_capacity = 2;
  PipelinedRunner lossless_runner(camera, avoider, lossless);
  StereoMatcher matcher(c.geometry, c.matcher);
  StereoFrame first;
  {
    MatchingReplayCamera one(c, 1);
    one.next(first);
  }
  const Frame frame(first);
  ObstacleAvoider alone(c.geometry, c.avoider);
  for (int k = 0; k < 3; ++k) alone.process(frame);  // warm-up: the steady decision step

  enum Way { kMatcher, kProcess, kSequential, kPipelined, kPipelinedWait, kWays };
  std::array<double, kWays> seconds{}, frames{};
  double produced = 0, dropped = 0;  // of the drop_oldest runs
  std::size_t round = 0;
  for (auto _ : state) {
    for (std::size_t k = 0; k < kWays; ++k) {
      const auto way = static_cast<Way>((k + round) % kWays);
      const Clock::time_point t0 = Clock::now();
      double n = 0;
      switch (way) {
        case kMatcher:
          for (std::size_t i = 0; i < kFramesPerRun; ++i, n += 1) {
            benchmark::DoNotOptimize(matcher.compute(c.left, c.right).mat().data);
          }
          break;
        case kProcess:
          for (std::size_t i = 0; i < kFramesPerRun; ++i, n += 1) {
            benchmark::DoNotOptimize(alone.process(frame).free_distance_m);
          }
          break;
        case kSequential: {
          camera.rewind();
          avoider.reset();
          StereoFrame camera_frame;
          while (camera.next(camera_frame)) {
            benchmark::DoNotOptimize(avoider.process(Frame(camera_frame)).free_distance_m);
            n += 1;
          }
          break;
        }
        case kPipelined: {
          camera.rewind();
          avoider.reset();
          const PipelineStats s = runner.run(
              [](const PipelineFrameInfo&, const Decision& d) { benchmark::DoNotOptimize(d.free_distance_m); });
          n = static_cast<double>(s.processed);
          produced += static_cast<double>(s.produced);
          dropped += static_cast<double>(s.dropped);
          break;
        }
        case kPipelinedWait: {
          camera.rewind();
          avoider.reset();
          const PipelineStats s = lossless_runner.run(
              [](const PipelineFrameInfo&, const Decision& d) { benchmark::DoNotOptimize(d.free_distance_m); });
          n = static_cast<double>(s.processed);
          break;
        }
        case kWays: break;
      }
      seconds[way] += std::chrono::duration<double>(Clock::now() - t0).count();
      frames[way] += n;
    }
    ++round;
  }
  auto fps = [&](Way way) { return seconds[way] > 0 ? frames[way] / seconds[way] : 0.0; };
  state.counters["matcher_fps"] = fps(kMatcher);
  state.counters["process_fps"] = fps(kProcess);
  state.counters["sequential_fps"] = fps(kSequential);
  state.counters["pipelined_fps"] = fps(kPipelined);
  state.counters["pipelined_camera_fps"] = seconds[kPipelined] > 0 ? produced / seconds[kPipelined] : 0.0;
  state.counters["pipelined_dropped_pct"] = produced > 0 ? 100.0 * dropped / produced : 0.0;
  state.counters["pipelined_wait_fps"] = fps(kPipelinedWait);
  state.counters["speedup"] = fps(kSequential) > 0 ? fps(kPipelined) / fps(kSequential) : 0.0;
  state.counters["speedup_wait"] = fps(kSequential) > 0 ? fps(kPipelinedWait) / fps(kSequential) : 0.0;
  const double m = 1.0 / fps(kMatcher), p = 1.0 / fps(kProcess);
  state.counters["ideal_speedup"] = (m + p) / std::max(m, p);
}

/// A depth camera whose matcher runs elsewhere (its own chip, a GPU): next() waits `wait` for
/// the device, using no core, and hands over a depth image matched beforehand (SGBM). Here the
/// overlap does not need a second free core, which this shared machine rarely has.
class DeviceCamera : public StereoCamera {
 public:
  DeviceCamera(const Chain& c, std::size_t frames, std::chrono::microseconds wait)
      : geometry_(c.geometry), left_(c.left), frames_(frames), wait_(wait) {
    StereoMatcherConfig sgbm = c.matcher;
    sgbm.algorithm = MatcherAlgorithm::kSGBM;
    depth_ = StereoMatcher(c.geometry, sgbm).compute(c.left, c.right);
  }
  const StereoGeometry& geometry() const override { return geometry_; }
  bool next(StereoFrame& frame) override {
    if (index_ >= frames_) return false;
    std::this_thread::sleep_for(wait_);
    frame.depth = depth_;
    frame.left = left_;
    frame.timestamp_s = static_cast<double>(index_) / kCameraFps;
    ++index_;
    return true;
  }
  void rewind() { index_ = 0; }

 private:
  StereoGeometry geometry_;
  cv::Mat left_;
  DepthImage depth_;
  std::size_t frames_;
  std::chrono::microseconds wait_;
  std::size_t index_ = 0;
};

/// device/<size>/wait_<ms>ms: sequential and pipelined (drop_oldest q1) on a DeviceCamera,
/// interleaved in each iteration as in paired.
void bench_device(benchmark::State& state, int w, int h, int wait_us) {
  using Clock = std::chrono::steady_clock;
  const Chain c = chain(w, h, MatcherAlgorithm::kSGBM);
  DeviceCamera camera(c, kFramesPerRun, std::chrono::microseconds(wait_us));
  ObstacleAvoider avoider(c.geometry, c.avoider);
  PipelinedRunner runner(camera, avoider);
  std::array<double, 2> seconds{}, frames{};
  double dropped = 0;
  std::size_t round = 0;
  for (auto _ : state) {
    for (std::size_t k = 0; k < 2; ++k) {
      const std::size_t way = (k + round) % 2;
      camera.rewind();
      avoider.reset();
      const Clock::time_point t0 = Clock::now();
      if (way == 0) {
        StereoFrame camera_frame;
        while (camera.next(camera_frame)) {
          benchmark::DoNotOptimize(avoider.process(Frame(camera_frame)).free_distance_m);
          frames[0] += 1;
        }
      } else {
        const PipelineStats s = runner.run(
            [](const PipelineFrameInfo&, const Decision& d) { benchmark::DoNotOptimize(d.free_distance_m); });
        frames[1] += static_cast<double>(s.processed);
        dropped += static_cast<double>(s.dropped);
      }
      seconds[way] += std::chrono::duration<double>(Clock::now() - t0).count();
    }
    ++round;
  }
  const double sequential = frames[0] / seconds[0], pipelined = frames[1] / seconds[1];
  state.counters["sequential_fps"] = sequential;
  state.counters["pipelined_fps"] = pipelined;
  state.counters["pipelined_dropped_pct"] = 100.0 * dropped / (frames[1] + dropped);
  state.counters["speedup"] = pipelined / sequential;
}

void register_all() {
  for (const auto& [w, h] : {std::make_tuple(320, 240), std::make_tuple(640, 480)}) {
    const std::string sz = size_name(w, h);
    for (const MatcherAlgorithm a : {MatcherAlgorithm::kSGBM, MatcherAlgorithm::kBM}) {
      const std::string tail = std::string(algorithm_name(a)) + "/" + sz;
      add_benchmark("matcher/" + tail, bench_matcher, w, h, a)->UseRealTime();
      add_benchmark("process/" + tail, bench_process, w, h, a)->UseRealTime();
      add_benchmark("sequential/" + tail, bench_sequential, w, h, a)->UseRealTime();
      add_benchmark("pipelined/" + tail + "/drop_oldest/q1", bench_pipelined, w, h, a, QueuePolicy::kDropOldest, 1)
          ->UseRealTime();
      add_benchmark("pipelined/" + tail + "/wait/q2", bench_pipelined, w, h, a, QueuePolicy::kWait, 2)->UseRealTime();
      add_benchmark("paired/" + tail, bench_paired, w, h, a)->UseRealTime();
    }
    for (const int wait_us : {1000, 5000}) {
      add_benchmark("device/" + sz + "/wait_" + std::to_string(wait_us / 1000) + "ms", bench_device, w, h, wait_us)
          ->UseRealTime();
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core per caller: the matcher on the camera thread, process() on run()'s
  return run_benchmarks(argc, argv, register_all);
}
