// The corridor test (§4.2): the pyramid search (test_corridor on a prebuilt DisparityPyramid,
// top level 5 and the largest useful one) beside the brute force (test_corridor_brute_force,
// eq. 9–11 over every pixel), at 640×480, 320×240 and 160×120, on three scenes
// (bench_common.hpp):
//   middlebury  the motorcycle's SGBM depth after remove_specks, τ = 3 m, r = 0.1 m (indoor);
//   wall_gap    a wall at 12 m with a gap onto 80 m, τ = 30 m, r = 1.5 m (paper rig);
//   poles       sky, ground and 20 poles at 10–60 m, τ = 30 m, r = 1.5 m (paper rig).
//
// corridor/<scene>/<size>/<free|blocked>/<method>: one query; counters cells_visited (pyramid
// cells, or pixels for the brute force), free (1/0) and obstacle_m (nearest obstacle found).
// corridor_grid/<scene>/<size>/<method>: every ray on a 16-px grid (pixel centres 8, 24, …) per
// iteration; per_query is the mean time of one query, cells_visited the mean per query.
//
// Setup checks, once per scene and size before its first benchmark (not timed): the free ray is
// free and the blocked ray blocked by the brute force, and both pyramid searches agree with the
// brute force on every ray benchmarked (the two rays and the grid).
//
// The price of "free means seen": corridor_model/<scene>/<size>/<free|blocked>/<paper|safe|
// safe_brute_force> times the same two rays at pyramid top level 5 in the paper model (the
// queries above) and in the safe model (exact cross-section, observation of the depth slices
// from z_near to τ; z_near = 5 m outdoors, 1 m for the indoor scene, and at most 15 % of a
// slice unseen, since the scenes' invalid specks cover about 6 % of the image), and the safe
// brute force; corridor_model_grid/<scene>/<size>/<paper|safe> the 16-px grid. Setup check: the
// safe pyramid search never frees a ray that the safe brute force does not, and agrees on the
// distance where both free it.

#include <limits>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_common.hpp"

namespace {

using namespace depthavoid;
using namespace depthavoid::bench;

constexpr int kGridStride = 16;
constexpr int kBruteForce = -1;  // "top level" that selects the brute force

using SceneFn = const Scene& (*)(int, int);

const DisparityPyramid& pyramid_of(const Scene& scene, int top_level) {
  static std::map<std::tuple<std::string, int, int>, std::unique_ptr<DisparityPyramid>> cache;
  auto& slot = cache[{scene.name, scene.depth.width(), top_level}];
  if (!slot) slot = std::make_unique<DisparityPyramid>(scene.depth, top_level);
  return *slot;
}

std::string method_name(int top_level) {
  return top_level == kBruteForce ? "brute_force" : "pyramid_top" + std::to_string(top_level);
}

CorridorResult run_query(const Scene& scene, int top_level, const CorridorConfig& rule, const CorridorQuery& q) {
  return top_level == kBruteForce ? test_corridor_brute_force(scene.depth, scene.geometry, rule, q)
                                  : test_corridor(pyramid_of(scene, top_level), scene.geometry, rule, q);
}

std::string describe(const Scene& scene, const CorridorQuery& q) {
  return scene.name + " " + size_name(scene.depth.width(), scene.depth.height()) + " ray (" + std::to_string(q.x_px) +
         ", " + std::to_string(q.y_px) + ")";
}

void check_agrees(const Scene& scene, int top_level, const CorridorQuery& q, const CorridorResult& brute) {
  const CorridorResult fast = run_query(scene, top_level, paper_rule(), q);
  const bool same = brute.free == fast.free && (!brute.free || brute.obstacle_distance_m == fast.obstacle_distance_m);
  if (!same) {
    setup_failure(method_name(top_level) + " disagrees with the brute force on " + describe(scene, q));
  }
}

std::vector<CorridorQuery> grid_queries(const Scene& scene) {
  std::vector<CorridorQuery> queries;
  for (int y = kGridStride / 2; y < scene.depth.height(); y += kGridStride) {
    for (int x = kGridStride / 2; x < scene.depth.width(); x += kGridStride) {
      CorridorQuery q = scene.free_ray;  // radius and decision distance of the scene
      q.x_px = x;
      q.y_px = y;
      queries.push_back(q);
    }
  }
  return queries;
}

// Runs the setup checks for one scene and size once (first benchmark of that scene and size),
// and ends the process with a message when one fails.
const Scene& checked_scene(SceneFn scene_fn, int w, int h) {
  const Scene& scene = scene_fn(w, h);
  static std::map<const Scene*, bool> done;
  if (done[&scene]) return scene;
  const CorridorResult free_r = test_corridor_brute_force(scene.depth, scene.geometry, paper_rule(), scene.free_ray);
  if (!free_r.free) setup_failure("the free ray is not free on " + describe(scene, scene.free_ray));
  const CorridorResult blocked_r =
      test_corridor_brute_force(scene.depth, scene.geometry, paper_rule(), scene.blocked_ray);
  if (blocked_r.free || !blocked_r.evidence) {
    setup_failure("the blocked ray is not blocked by an obstacle on " + describe(scene, scene.blocked_ray));
  }
  std::vector<CorridorQuery> checked = grid_queries(scene);
  checked.push_back(scene.free_ray);
  checked.push_back(scene.blocked_ray);
  for (const CorridorQuery& q : checked) {
    const CorridorResult brute = test_corridor_brute_force(scene.depth, scene.geometry, paper_rule(), q);
    for (int level : {5, max_useful_top_level(w, h)}) check_agrees(scene, level, q, brute);
  }
  done[&scene] = true;
  return scene;
}

void bench_one(benchmark::State& state, SceneFn scene_fn, int w, int h, bool free_ray, int top_level) {
  const Scene& scene = checked_scene(scene_fn, w, h);
  const CorridorQuery& q = free_ray ? scene.free_ray : scene.blocked_ray;
  if (top_level != kBruteForce) pyramid_of(scene, top_level);
  const CorridorConfig rule = paper_rule();
  CorridorResult r;
  for (auto _ : state) {
    r = run_query(scene, top_level, rule, q);
    benchmark::DoNotOptimize(r);
  }
  state.counters["cells_visited"] = r.cells_visited;
  state.counters["free"] = r.free ? 1 : 0;
  state.counters["obstacle_m"] = r.obstacle_distance_m;
}

// Times one pass over `queries` per iteration; per_query is the mean time of one query.
void time_queries(benchmark::State& state, const Scene& scene, int top_level, const CorridorConfig& rule,
                  const std::vector<CorridorQuery>& queries) {
  if (top_level != kBruteForce) pyramid_of(scene, top_level);
  long cells = 0;
  int free_count = 0;
  for (auto _ : state) {
    cells = 0;
    free_count = 0;
    for (const CorridorQuery& q : queries) {
      const CorridorResult r = run_query(scene, top_level, rule, q);
      cells += r.cells_visited;
      free_count += r.free ? 1 : 0;
    }
    benchmark::DoNotOptimize(cells);
    benchmark::DoNotOptimize(free_count);
  }
  const auto n = static_cast<double>(queries.size());
  state.SetItemsProcessed(state.iterations() * static_cast<long>(queries.size()));
  state.counters["queries"] = n;
  state.counters["per_query"] =
      benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["cells_visited"] = static_cast<double>(cells) / n;
  state.counters["free_fraction"] = free_count / n;
}

void bench_grid(benchmark::State& state, SceneFn scene_fn, int w, int h, int top_level) {
  const Scene& scene = checked_scene(scene_fn, w, h);
  time_queries(state, scene, top_level, paper_rule(), grid_queries(scene));
}

// The safe model's rule for a scene's queries (z_near by the scene's τ).
CorridorConfig safe_rule(const CorridorQuery& q) {
  CorridorConfig rule;
  rule.model = CorridorModel::kSafe;
  rule.near_distance_m = q.decision_distance_m > 10.0 ? 5.0 : 1.0;
  rule.max_unseen_fraction = 0.15;
  return rule;
}

void check_safe(const Scene& scene, const CorridorQuery& q) {
  const CorridorConfig rule = safe_rule(q);
  const CorridorResult fast = test_corridor(pyramid_of(scene, 5), scene.geometry, rule, q);
  const CorridorResult brute = test_corridor_brute_force(scene.depth, scene.geometry, rule, q);
  if ((fast.free && !brute.free) || (fast.free && brute.obstacle_distance_m != fast.obstacle_distance_m)) {
    setup_failure("the safe pyramid search frees what the brute force does not, or at another distance, on " +
                  describe(scene, q));
  }
}

enum class Model { kPaper, kSafe, kSafeBrute };

void bench_model(benchmark::State& state, SceneFn scene_fn, int w, int h, bool free_ray, Model model) {
  const Scene& scene = checked_scene(scene_fn, w, h);
  const CorridorQuery& q = free_ray ? scene.free_ray : scene.blocked_ray;
  const CorridorConfig rule = model == Model::kPaper ? paper_rule() : safe_rule(q);
  const DisparityPyramid& pyramid = pyramid_of(scene, 5);
  if (model != Model::kPaper) check_safe(scene, q);
  CorridorResult r;
  for (auto _ : state) {
    r = model == Model::kSafeBrute ? test_corridor_brute_force(scene.depth, scene.geometry, rule, q)
                                   : test_corridor(pyramid, scene.geometry, rule, q);
    benchmark::DoNotOptimize(r);
  }
  state.counters["cells_visited"] = r.cells_visited;
  state.counters["free"] = r.free ? 1 : 0;
  state.counters["seen"] = r.seen ? 1 : 0;
  state.counters["unseen_fraction"] = r.unseen_fraction;
  state.counters["obstacle_m"] = r.obstacle_distance_m;
}

void bench_model_grid(benchmark::State& state, SceneFn scene_fn, int w, int h, Model model) {
  const Scene& scene = checked_scene(scene_fn, w, h);
  const std::vector<CorridorQuery> queries = grid_queries(scene);
  if (model != Model::kPaper) {
    for (const CorridorQuery& q : queries) check_safe(scene, q);
  }
  time_queries(state, scene, 5, model == Model::kPaper ? paper_rule() : safe_rule(scene.free_ray), queries);
}

void register_all() {
  const SceneFn scenes[] = {mixed_scene, wall_scene, poles_scene};
  const char* const names[] = {"middlebury", "wall_gap", "poles"};
  for (int k = 0; k < 3; ++k) {
    for (const ImageSize& s : kSizes) {
      const int w = s.width, h = s.height;
      const std::string prefix = std::string(names[k]) + "/" + size_name(w, h);
      const int levels[] = {5, max_useful_top_level(w, h), kBruteForce};
      for (const bool free_ray : {true, false}) {
        for (int level : levels) {
          add_benchmark("corridor/" + prefix + (free_ray ? "/free/" : "/blocked/") + method_name(level), bench_one,
                        scenes[k], w, h, free_ray, level);
        }
      }
      for (int level : levels) {
        add_benchmark("corridor_grid/" + prefix + "/" + method_name(level), bench_grid, scenes[k], w, h, level);
      }
      for (const bool free_ray : {true, false}) {
        const std::string p = "corridor_model/" + prefix + (free_ray ? "/free/" : "/blocked/");
        add_benchmark(p + "paper", bench_model, scenes[k], w, h, free_ray, Model::kPaper);
        add_benchmark(p + "safe", bench_model, scenes[k], w, h, free_ray, Model::kSafe);
        add_benchmark(p + "safe_brute_force", bench_model, scenes[k], w, h, free_ray, Model::kSafeBrute);
      }
      add_benchmark("corridor_model_grid/" + prefix + "/paper", bench_model_grid, scenes[k], w, h, Model::kPaper);
      add_benchmark("corridor_model_grid/" + prefix + "/safe", bench_model_grid, scenes[k], w, h, Model::kSafe);
    }
  }
}

}  // namespace

int main(int argc, char** argv) { return run_benchmarks(argc, argv, register_all); }
