// DisparityPyramid::build (§4.2) on the motorcycle pair's cleaned SGBM depth at 640×480, 320×240
// and 160×120, with top level 5 (cells of 32 px) and the largest useful top level (the largest L
// with 2^L ≤ the image's short side: 8, 7, 6). The pyramid is rebuilt into its own buffers, so
// after the first build nothing is allocated. Items are input pixels.
//
// Beside it, metric_depth/<size>/<float_m|u16_mm>: MetricDepthConverter::convert of the same
// scene as metric depth (the motorcycle pair's SGBM depth through its geometry, invalid pixels
// as NaN or 0, as a depth sensor or network would hand it over) into a DepthImage sized once.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include <benchmark/benchmark.h>

#include "bench_common.hpp"

namespace {

using namespace depthavoid;
using namespace depthavoid::bench;

void bench_build(benchmark::State& state, int w, int h, int top_level) {
  const DepthImage& depth = mixed_scene(w, h).depth;
  DisparityPyramid pyramid(depth, top_level);  // sizes the buffers
  for (auto _ : state) {
    pyramid.build(depth, top_level);
    benchmark::DoNotOptimize(pyramid.level(top_level).data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
  state.counters["top_level"] = top_level;
  state.counters["padded_px"] = pyramid.width(0) * pyramid.height(0);
}

void bench_metric(benchmark::State& state, int w, int h, bool millimetres) {
  const DepthImage& depth = mixed_scene(w, h).depth;
  const StereoGeometry g = motorcycle_geometry(w, h);
  const cv::Mat metres = depth.to_metric_depth(g);
  cv::Mat input;
  if (millimetres) {
    input.create(metres.size(), CV_16UC1);
    for (int y = 0; y < metres.rows; ++y) {
      for (int x = 0; x < metres.cols; ++x) {
        const float z = metres.at<float>(y, x);
        input.at<std::uint16_t>(y, x) =
            std::isfinite(z) ? static_cast<std::uint16_t>(std::min(65535.0f, std::round(1000.0f * z))) : 0;
      }
    }
  } else {
    input = metres;
  }
  const MetricDepthConverter converter(g);
  DepthImage out(w, h);
  MetricDepthCounts counts;
  for (auto _ : state) {
    counts = converter.convert(input, out);
    benchmark::DoNotOptimize(out.mat().data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
  state.counters["invalid_px"] = static_cast<double>(counts.invalid);
  state.counters["clamped_px"] = static_cast<double>(counts.clamped_near);
}

void register_all() {
  for (const ImageSize& s : kSizes) {
    const int w = s.width, h = s.height;
    const std::string size = size_name(w, h);
    const int deepest = max_useful_top_level(w, h);
    add_benchmark("pyramid_build/top5/" + size, bench_build, w, h, 5);
    add_benchmark("pyramid_build/top" + std::to_string(deepest) + "/" + size, bench_build, w, h, deepest);
    add_benchmark("metric_depth/" + size + "/float_m", bench_metric, w, h, false);
    add_benchmark("metric_depth/" + size + "/u16_mm", bench_metric, w, h, true);
  }
}

}  // namespace

int main(int argc, char** argv) { return run_benchmarks(argc, argv, register_all); }
