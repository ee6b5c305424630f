// detect_sky (§3.3.2) on the motorcycle pair: its SGBM depth after remove_specks (the chain's
// order) and its left image, at 640×480, 320×240 and 160×120.
//
// Every iteration first restores the depth image into a preallocated buffer (no allocation) so
// that each one sees the same invalid pixels; "copy/<size>" times that copy alone. Items are
// pixels. The workspace is reused. Variants: the paper's rule on a gray left image, the same on
// the BGR image (includes the gray conversion into the workspace), and require_top_connected.

#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench_common.hpp"

namespace {

using namespace depthavoid;
using namespace depthavoid::bench;

void bench_copy(benchmark::State& state, int w, int h) {
  const DepthImage& input = mixed_scene(w, h).depth;
  DepthImage buffer(w, h);
  for (auto _ : state) {
    input.mat().copyTo(buffer.mat());
    benchmark::DoNotOptimize(buffer.mat().data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
}

void bench_detect_sky(benchmark::State& state, int w, int h, bool colour, bool top_connected) {
  const DepthImage& input = mixed_scene(w, h).depth;
  const StereoPair& pair = motorcycle_pair(w, h);
  const cv::Mat& left = colour ? pair.left_bgr : pair.left_gray;
  DepthImage buffer(w, h);
  SkyDetectorConfig config;
  config.require_top_connected = top_connected;
  SkyDetectorWorkspace workspace;
  input.mat().copyTo(buffer.mat());
  detect_sky(buffer, left, config, workspace);  // sizes the workspace
  int set = 0;
  for (auto _ : state) {
    input.mat().copyTo(buffer.mat());
    set = detect_sky(buffer, left, config, workspace);
    benchmark::DoNotOptimize(set);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
  state.counters["sky_px"] = set;
  state.counters["invalid_in_px"] = cv::countNonZero(input.mat() < 0);
}

void register_all() {
  for (const ImageSize& s : kSizes) {
    const int w = s.width, h = s.height;
    const std::string size = size_name(w, h);
    add_benchmark("copy/" + size, bench_copy, w, h);
    add_benchmark("detect_sky/gray/" + size, bench_detect_sky, w, h, false, false);
    add_benchmark("detect_sky/bgr/" + size, bench_detect_sky, w, h, true, false);
    add_benchmark("detect_sky/gray/top_connected/" + size, bench_detect_sky, w, h, false, true);
  }
}

}  // namespace

int main(int argc, char** argv) { return run_benchmarks(argc, argv, register_all); }
