// DisparityPyramid::build (§4.2) on the motorcycle pair's cleaned SGBM depth at 640×480, 320×240
// and 160×120, with top level 5 (cells of 32 px) and the largest useful top level (the largest L
// with 2^L ≤ the image's short side: 8, 7, 6). The pyramid is rebuilt into its own buffers, so
// after the first build nothing is allocated. Items are input pixels.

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

void register_all() {
  for (const ImageSize& s : kSizes) {
    const int w = s.width, h = s.height;
    const std::string size = size_name(w, h);
    const int deepest = max_useful_top_level(w, h);
    add_benchmark("pyramid_build/top5/" + size, bench_build, w, h, 5);
    add_benchmark("pyramid_build/top" + std::to_string(deepest) + "/" + size, bench_build, w, h,
                  deepest);
  }
}

}  // namespace

int main(int argc, char** argv) { return run_benchmarks(argc, argv, register_all); }
