// remove_specks (§3.3.1) beside cv::filterSpeckles on the motorcycle pair's raw SGBM output.
//
// Equivalent parameters: cv::filterSpeckles(img, −16, s, k) ↔ max_difference k + 1,
// min_segment_size s + 1. k = 31, s = 99 are the library defaults (max_difference 32 = 2 px,
// min_segment_size 100).
//
// Every iteration first copies the unfiltered SGBM image into a preallocated buffer (no
// allocation), so each one filters the same input; "copy/<size>" times that copy alone, to be
// subtracted. Items are pixels. Both filters reuse their scratch memory between iterations.

#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "bench_common.hpp"

namespace {

using namespace depthavoid;
using namespace depthavoid::bench;

constexpr int kMaxDiffCv = 31;         // cv::filterSpeckles maxDiff k
constexpr int kMaxSpeckleSizeCv = 99;  // cv::filterSpeckles maxSpeckleSize s

int count_invalid(const cv::Mat& m) { return cv::countNonZero(m < 0); }

void bench_copy(benchmark::State& state, int w, int h) {
  const DepthImage& sgbm = motorcycle_sgbm(w, h);
  DepthImage buffer(w, h);
  for (auto _ : state) {
    sgbm.mat().copyTo(buffer.mat());
    benchmark::DoNotOptimize(buffer.mat().data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
}

void bench_remove_specks(benchmark::State& state, int w, int h, Connectivity connectivity) {
  const DepthImage& sgbm = motorcycle_sgbm(w, h);
  DepthImage buffer(w, h);
  SpeckFilterConfig config;
  config.max_difference = kMaxDiffCv + 1;
  config.min_segment_size = kMaxSpeckleSizeCv + 1;
  config.connectivity = connectivity;
  SpeckFilterWorkspace workspace;
  workspace.reserve(w, h);
  int removed = 0;
  for (auto _ : state) {
    sgbm.mat().copyTo(buffer.mat());
    removed = remove_specks(buffer, config, workspace);
    benchmark::DoNotOptimize(removed);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
  state.counters["removed_px"] = removed;
  state.counters["invalid_in_px"] = count_invalid(sgbm.mat());
}

// Setup check: on SGBM output (only negative value −16) the 4-connected remove_specks must give
// exactly cv::filterSpeckles' image (speck_filter.hpp), otherwise the comparison means nothing.
void check_equivalence(int w, int h) {
  const DepthImage& sgbm = motorcycle_sgbm(w, h);
  DepthImage ours = sgbm.clone();
  SpeckFilterConfig config;
  config.max_difference = kMaxDiffCv + 1;
  config.min_segment_size = kMaxSpeckleSizeCv + 1;
  config.connectivity = Connectivity::kFour;
  remove_specks(ours, config);
  cv::Mat theirs = sgbm.mat().clone();
  cv::filterSpeckles(theirs, DepthImage::kInvalid, kMaxSpeckleSizeCv, kMaxDiffCv);
  const int differ = cv::countNonZero(ours.mat() != theirs);
  if (differ != 0) {
    setup_failure("4-connected remove_specks differs from cv::filterSpeckles in " +
                  std::to_string(differ) + " px at " + size_name(w, h));
  }
}

void bench_filter_speckles(benchmark::State& state, int w, int h) {
  check_equivalence(w, h);
  const DepthImage& sgbm = motorcycle_sgbm(w, h);
  DepthImage buffer(w, h);
  cv::Mat scratch;  // filterSpeckles' buffer, sized by a first call and then reused
  sgbm.mat().copyTo(buffer.mat());
  cv::filterSpeckles(buffer.mat(), DepthImage::kInvalid, kMaxSpeckleSizeCv, kMaxDiffCv, scratch);
  for (auto _ : state) {
    sgbm.mat().copyTo(buffer.mat());
    cv::filterSpeckles(buffer.mat(), DepthImage::kInvalid, kMaxSpeckleSizeCv, kMaxDiffCv, scratch);
    benchmark::DoNotOptimize(buffer.mat().data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
  state.counters["removed_px"] = count_invalid(buffer.mat()) - count_invalid(sgbm.mat());
  state.counters["invalid_in_px"] = count_invalid(sgbm.mat());
}

void register_all() {
  for (const ImageSize& s : kSizes) {
    const int w = s.width, h = s.height;
    const std::string size = size_name(w, h);
    add_benchmark("copy/" + size, bench_copy, w, h);
    add_benchmark("remove_specks/8-connected/" + size, bench_remove_specks, w, h,
                  Connectivity::kEight);
    add_benchmark("remove_specks/4-connected/" + size, bench_remove_specks, w, h,
                  Connectivity::kFour);
    add_benchmark("cv_filterSpeckles/" + size, bench_filter_speckles, w, h);
  }
}

}  // namespace

int main(int argc, char** argv) { return run_benchmarks(argc, argv, register_all); }
