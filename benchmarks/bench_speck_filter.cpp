// remove_specks (§3.3.1) beside cv::filterSpeckles on the motorcycle pair's raw SGBM output.
//
// Equivalent parameters: cv::filterSpeckles(img, −16, s, k) ↔ max_difference k + 1,
// min_segment_size s + 1. k = 31, s = 99 are the library defaults (max_difference 32 = 2 px,
// min_segment_size 100).
//
// Inputs: "sgbm" (names without an input part, as before) is the motorcycle's SGBM output, with
// runs of ~60 px on average; "comb" is d = 30 everywhere except 1-px vertical lines d = 245 at
// every 8th column (runs of 7 and 1 px: the short-run case, where remove_specks labels pixels
// instead of runs); "noise" is uniform noise, d in 0 … 1279 (80 px of disparity) with 10 % −16
// (runs of ~1 px). All have −16 as their only negative value, so the 4-connected remove_specks
// equals cv::filterSpeckles on each (checked). remove_specks picks its labelling per frame;
// "remove_specks_runs/…" and "remove_specks_pixels/…" force one (8-connected), to show the choice.
//
// Every iteration first copies the unfiltered SGBM image into a preallocated buffer (no
// allocation), so each one filters the same input; "copy/<size>" times that copy alone, to be
// subtracted. Items are pixels. Both filters reuse their scratch memory between iterations.

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <utility>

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

using detail::SpeckPath;

/// An input image of a size, computed once.
using Input = const DepthImage& (*)(int width, int height);

const DepthImage& comb_image(int width, int height) {
  static std::map<std::pair<int, int>, DepthImage> cache;
  auto it = cache.find({width, height});
  if (it != cache.end()) return it->second;
  DepthImage d(width, height, static_cast<std::int16_t>(30));
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; x += 8) d.row(y)[x] = 245;
  }
  return cache.emplace(std::make_pair(width, height), std::move(d)).first->second;
}

const DepthImage& noise_image(int width, int height) {
  static std::map<std::pair<int, int>, DepthImage> cache;
  auto it = cache.find({width, height});
  if (it != cache.end()) return it->second;
  DepthImage d(width, height);
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> value(0, 80 * 16 - 1);
  std::bernoulli_distribution invalid(0.1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      d.row(y)[x] = invalid(rng) ? DepthImage::kInvalid : static_cast<std::int16_t>(value(rng));
    }
  }
  return cache.emplace(std::make_pair(width, height), std::move(d)).first->second;
}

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

void bench_remove_specks(benchmark::State& state, Input input, int w, int h, Connectivity connectivity,
                         SpeckPath path) {
  const DepthImage& sgbm = input(w, h);
  DepthImage buffer(w, h);
  SpeckFilterConfig config;
  config.max_difference = kMaxDiffCv + 1;
  config.min_segment_size = kMaxSpeckleSizeCv + 1;
  config.connectivity = connectivity;
  config.rule = SpeckRule::kPaper;  // the labelling alone, as cv::filterSpeckles
  SpeckFilterWorkspace workspace;
  workspace.reserve(w, h);
  int removed = 0;
  for (auto _ : state) {
    sgbm.mat().copyTo(buffer.mat());
    removed = path == SpeckPath::kAuto ? remove_specks(buffer, config, workspace)
                                       : detail::remove_specks_with(buffer, config, workspace, path);
    benchmark::DoNotOptimize(removed);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * w * h);
  state.counters["removed_px"] = removed;
  state.counters["invalid_in_px"] = count_invalid(sgbm.mat());
}

// Setup check: on SGBM output (only negative value −16) the 4-connected remove_specks must give
// exactly cv::filterSpeckles' image (speck_filter.hpp), otherwise the comparison means nothing.
void check_equivalence(Input input, const std::string& name, int w, int h) {
  const DepthImage& sgbm = input(w, h);
  DepthImage ours = sgbm.clone();
  SpeckFilterConfig config;
  config.max_difference = kMaxDiffCv + 1;
  config.min_segment_size = kMaxSpeckleSizeCv + 1;
  config.connectivity = Connectivity::kFour;
  config.rule = SpeckRule::kPaper;
  remove_specks(ours, config);
  cv::Mat theirs = sgbm.mat().clone();
  cv::filterSpeckles(theirs, DepthImage::kInvalid, kMaxSpeckleSizeCv, kMaxDiffCv);
  const int differ = cv::countNonZero(ours.mat() != theirs);
  if (differ != 0) {
    setup_failure("4-connected remove_specks differs from cv::filterSpeckles in " + std::to_string(differ) + " px on " +
                  name + " at " + size_name(w, h));
  }
}

void bench_filter_speckles(benchmark::State& state, Input input, const std::string& name, int w, int h) {
  check_equivalence(input, name, w, h);
  const DepthImage& sgbm = input(w, h);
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
  struct NamedInput {
    const char* prefix;  // "" for the SGBM output (the names from before the other inputs)
    const char* name;
    Input input;
  };
  const NamedInput inputs[] = {
      {"", "sgbm", motorcycle_sgbm}, {"comb/", "comb", comb_image}, {"noise/", "noise", noise_image}};
  for (const ImageSize& s : kSizes) {
    const int w = s.width, h = s.height;
    const std::string size = size_name(w, h);
    add_benchmark("copy/" + size, bench_copy, w, h);
    for (const NamedInput& in : inputs) {
      const std::string tail = std::string(in.prefix) + size;
      add_benchmark("remove_specks/8-connected/" + tail, bench_remove_specks, in.input, w, h, Connectivity::kEight,
                    SpeckPath::kAuto);
      add_benchmark("remove_specks/4-connected/" + tail, bench_remove_specks, in.input, w, h, Connectivity::kFour,
                    SpeckPath::kAuto);
      add_benchmark("cv_filterSpeckles/" + tail, bench_filter_speckles, in.input, std::string(in.name), w, h);
      add_benchmark("remove_specks_runs/8-connected/" + tail, bench_remove_specks, in.input, w, h, Connectivity::kEight,
                    SpeckPath::kRuns);
      add_benchmark("remove_specks_pixels/8-connected/" + tail, bench_remove_specks, in.input, w, h,
                    Connectivity::kEight, SpeckPath::kPixels);
    }
  }
}

}  // namespace

int main(int argc, char** argv) { return run_benchmarks(argc, argv, register_all); }
