// The whole frame: ObstacleAvoider::process() (speck removal → sky detection → pyramid → tracking
// → decision steps, paper §4.3.4) at 640×480, 320×240 and 160×120, beside the stereo matchers
// (cv::StereoSGBM and cv::StereoBM through StereoMatcher) on the same frame.
//
// Scenes (set up once per size, outside the timed loops):
//   middlebury   the motorcycle pair's SGBM depth (bench_common, raw: specks still in) and its
//                gray left image; the Middlebury calibration scaled to the size; the indoor config
//                of examples/config/motorcycle.yaml (τ = 3 m, r = 0.1 m, target 3 m, sky off).
//   tree         the paper's tree (§5: 10 m diameter) seen from 40 m (camera at (20, 0, 5) m, the
//                tree's centre at (60, 0)), rendered by sim::Renderer on sim::paper_camera:
//                ideal depth + textured left image; default AvoiderConfig (τ = 30 m, r = 1.5 m).
//   forest       sim::random_forest as `depthavoid simulate --scenario forest` builds it (trees
//                from x = 15 m to 115 m, seed 1), the camera on the flight's line (y = 0, 5 m up)
//                20 m before the first trunk that blocks it, looking east; default AvoiderConfig.
//   tree_sgbm, forest_sgbm   the same frames with the depth of the rendered stereo pair matched by
//                StereoMatcher (default config: SGBM, speckle filter off), as a `--depth sgbm`
//                flight sees it: invalid pixels in the textureless sky and the matcher's left band.
//
// Cases (the velocity v of the frame; no goal direction, so decision step 0 never runs):
//   v_free           v along a ray whose corridor is free: step 1 keeps the direction.
//   v_blocked        v along a ray that hits an obstacle within τ. The first frame takes the
//                    quadtree; the same frame again then takes the tracked target (tracking on) or
//                    the ring search around the previous target (tracking off).
//   v_blocked_reset  the same, but reset() before every frame (no previous target or image, as on
//                    the first frame or after a hover): the quadtree search of the whole image.
// Steady state: the avoider processes the same frame over and over, after three warm-up frames;
// every timed frame must take the same decision step (its name is the benchmark's label) or the
// benchmark stops with an error. Tracking on/off is AvoiderConfig::tracking.
//
// Corridor model: process/… runs the paper model (CorridorModel::kPaper, as these benchmarks were
// first measured); process_model/<scene>/640x480/<case>/<paper|safe> runs every scene and case
// at 640×480 with tracking on in both models, the safe one with its defaults (free means seen;
// for the SGBM scenes the matcher's blind columns set as the command and the simulator set
// them). The safe model may decide another step on the same frame (it refuses unseen corridors
// and widens them by the path offset); the label says which.
//
// Near-field memory: near_field/trunk/640x480/<ideal|sgbm>/<memory|no_pose> alternates two frames
// rendered in the forest 3 m beside a trunk (its surface), the vehicle at rest: A looks at the
// trunk, B is yawed 1 rad to the left, so that the trunk is out of view and remembered. With
// `memory` the frames carry their camera pose (the memory updates and tests every corridor),
// with `no_pose` they do not; the decision steps may differ between A and B (the label is the
// last frame's), and the mean is over both.
//
// Counters: the mean over the iterations of Decision::timings (wall clock inside process(), µs)
// per stage, and the counts of the last frame. The benchmark's own CPU time is process()'s CPU
// time. OpenCV runs on one thread (cv::setNumThreads(1) in main), so that CPU time is one core's
// and the matchers are timed on one core too (StereoBM is otherwise parallel).

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "bench_common.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/sim/flight.hpp"
#include "depthavoid/sim/renderer.hpp"
#include "depthavoid/sim/scene.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"

namespace {

using namespace depthavoid;
using namespace depthavoid::bench;

// ---- the frames ----------------------------------------------------------------------------------

struct AvoiderScene {
  std::string name;
  StereoGeometry geometry;
  AvoiderConfig config;  ///< tracking is set per benchmark
  cv::Mat left;          ///< CV_8UC1, the avoider's and the matcher's left image
  cv::Mat right;         ///< CV_8UC1, the matcher's right image
  DepthImage depth;      ///< the avoider's input depth image
  Eigen::Vector3d v_free_cam = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d v_blocked_cam = Eigen::Vector3d::UnitZ();
};

enum class Case { kVelocityFree, kVelocityBlocked, kVelocityBlockedReset };

const char* case_name(Case c) {
  switch (c) {
    case Case::kVelocityFree: return "v_free";
    case Case::kVelocityBlocked: return "v_blocked";
    case Case::kVelocityBlockedReset: return "v_blocked_reset";
  }
  return "?";
}

constexpr double kSpeedMps = 5.0;  // §5; only the direction matters to the avoider

/// The direction of the ray through pixel (x, y), scaled to the vehicle's speed.
Eigen::Vector3d velocity_toward(const StereoGeometry& g, double x_px, double y_px) {
  return kSpeedMps * g.ray_direction(x_px, y_px);
}

/// The corridor along v, tested the way process() tests step 1 (on the avoider's own pyramid).
CorridorResult corridor_along(const AvoiderScene& s, const Eigen::Vector3d& v_cam) {
  ObstacleAvoider avoider(s.geometry, s.config);
  Frame frame;
  frame.left = s.left;
  frame.depth = s.depth;
  frame.v_cam = v_cam;
  avoider.process(frame);
  const Eigen::Vector2d px = s.geometry.pixel_from_point(v_cam);
  return test_corridor(avoider.pyramid(), s.geometry, avoider.query_for(px.x(), px.y()));
}

AvoiderConfig motorcycle_config() {
  // examples/config/motorcycle.yaml: an indoor scene 2–5 m deep.
  AvoiderConfig c;
  c.corridor.model = CorridorModel::kPaper;
  c.corridor.decision_distance_m = kIndoorDecisionM;
  c.corridor.radius_m = kIndoorRadiusM;
  c.selection.target_distance_m = kIndoorDecisionM;
  c.stages.sky.enabled = false;
  return c;
}

const AvoiderScene& middlebury(int w, int h) {
  static std::map<std::pair<int, int>, AvoiderScene> cache;
  auto it = cache.find({w, h});
  if (it != cache.end()) return it->second;
  AvoiderScene s;
  s.name = "middlebury";
  s.geometry = motorcycle_geometry(w, h);
  s.config = motorcycle_config();
  const StereoPair& pair = motorcycle_pair(w, h);
  s.left = pair.left_gray;
  s.right = pair.right_gray;
  s.depth = motorcycle_sgbm(w, h);
  // The rays of bench_corridor's mixed scene: the far wall above the bike, and the bike.
  s.v_free_cam = velocity_toward(s.geometry, kMixedFreeRay[0] * w - 0.5, kMixedFreeRay[1] * h - 0.5);
  s.v_blocked_cam = velocity_toward(s.geometry, kMixedBlockedRay[0] * w - 0.5, kMixedBlockedRay[1] * h - 0.5);
  return cache.emplace(std::make_pair(w, h), std::move(s)).first->second;
}

sim::Scene forest_world() { return sim::goal_forest(1, 120.0); }  // --scenario forest, seed 1

/// A synthetic scene rendered on the paper's camera. With `sgbm_depth`, the avoider gets the
/// StereoMatcher (default SGBM) depth of the rendered pair instead of the ideal depth.
AvoiderScene render_scene(const std::string& name, const sim::Scene& world, const sim::CameraPose& pose, int w, int h,
                          bool sgbm_depth) {
  AvoiderScene s;
  s.name = name;
  s.geometry = sim::paper_camera(w, h);
  s.config = AvoiderConfig{};  // τ = 30 m, r = 1.5 m
  s.config.corridor.model = CorridorModel::kPaper;
  sim::Renderer renderer(world, s.geometry);
  DepthImage ideal;
  renderer.render_left(pose, ideal, s.left);
  s.right = renderer.image(pose, true);
  if (sgbm_depth) {
    StereoMatcher matcher(s.geometry);
    s.depth = matcher.compute(renderer.image(pose, false), s.right);
    s.config.unseen_columns.left = matcher.unmatched_columns().left;  // used by the safe model
    s.config.unseen_columns.right = matcher.unmatched_columns().right;
  } else {
    s.depth = ideal;
  }
  return s;
}

const AvoiderScene& tree(int w, int h, bool sgbm_depth) {
  static std::map<std::tuple<int, int, bool>, AvoiderScene> cache;
  auto it = cache.find({w, h, sgbm_depth});
  if (it != cache.end()) return it->second;
  // 40 m from the tree's centre (its near side at 35 m, beyond τ = 30 m): straight ahead is free.
  const sim::CameraPose pose = sim::level_camera({20.0, 0.0, 5.0}, 0.0);
  AvoiderScene s = render_scene(sgbm_depth ? "tree_sgbm" : "tree", sim::paper_tree_scene(), pose, w, h, sgbm_depth);
  // No ray into the tree is blocked from here, so only v_free (straight ahead) is benchmarked.
  s.v_free_cam = kSpeedMps * Eigen::Vector3d::UnitZ();
  return cache.emplace(std::make_tuple(w, h, sgbm_depth), std::move(s)).first->second;
}

/// Where the forest is seen from: on the flight's straight line y = 0, 20 m before the first
/// trunk that blocks that line (its corridor of r = 1.5 m), so that flying on (v along the
/// optical axis) is blocked. The same pose at every size.
sim::CameraPose forest_pose(const sim::Scene& world, double corridor_radius_m) {
  constexpr double kAheadM = 20.0, kHeightM = 5.0;
  const sim::Cylinder* first = nullptr;
  for (const sim::Cylinder& c : world.cylinders) {
    if (std::abs(c.centre_xy.y()) >= corridor_radius_m + c.radius_m) continue;
    const Eigen::Vector3d position(c.centre_xy.x() - kAheadM, 0.0, kHeightM);
    if (position.x() < 0.0 || world.clearance(position) < 3.0) continue;
    if (first == nullptr || c.centre_xy.x() < first->centre_xy.x()) first = &c;
  }
  if (first == nullptr) setup_failure("forest: no trunk blocks the line y = 0");
  return sim::level_camera({first->centre_xy.x() - kAheadM, 0.0, kHeightM}, 0.0);
}

const AvoiderScene& forest(int w, int h, bool sgbm_depth) {
  static std::map<std::tuple<int, int, bool>, AvoiderScene> cache;
  auto it = cache.find({w, h, sgbm_depth});
  if (it != cache.end()) return it->second;
  const sim::Scene world = forest_world();
  const sim::CameraPose pose = forest_pose(world, AvoiderConfig{}.corridor.radius_m);
  AvoiderScene s = render_scene(sgbm_depth ? "forest_sgbm" : "forest", world, pose, w, h, sgbm_depth);
  s.v_blocked_cam = kSpeedMps * Eigen::Vector3d::UnitZ();
  // v_free: the ray the quadtree chooses on the first frame (on this scene's own depth image:
  // the matcher's noise can block a ray that is free in the ideal depth).
  ObstacleAvoider avoider(s.geometry, s.config);
  Frame frame;
  frame.left = s.left;
  frame.depth = s.depth;
  frame.v_cam = s.v_blocked_cam;
  const Decision d = avoider.process(frame);
  if (d.source != DecisionSource::kQuadtree) {
    setup_failure(std::string("forest: the first frame with v blocked took ") + to_string(d.source) +
                  ", not the quadtree, at " + size_name(w, h));
  }
  s.v_free_cam = kSpeedMps * d.target_cam.normalized();
  return cache.emplace(std::make_tuple(w, h, sgbm_depth), std::move(s)).first->second;
}

const AvoiderScene& scene_of(const std::string& name, int w, int h) {
  if (name == "middlebury") return middlebury(w, h);
  if (name == "tree") return tree(w, h, false);
  if (name == "tree_sgbm") return tree(w, h, true);
  if (name == "forest") return forest(w, h, false);
  if (name == "forest_sgbm") return forest(w, h, true);
  setup_failure("unknown scene " + name);
}

// ---- process() ------------------------------------------------------------------------------------

/// Decision::timings summed over a benchmark's iterations, written as counters of the mean per
/// iteration (µs) for each stage.
struct StageSums {
  StageTimings sum;
  void add(const Decision& d) {
    sum.prepare_us += d.timings.prepare_us;
    sum.speck_us += d.timings.speck_us;
    sum.sky_us += d.timings.sky_us;
    sum.pyramid_us += d.timings.pyramid_us;
    sum.tracking_us += d.timings.tracking_us;
    sum.select_us += d.timings.select_us;
    sum.total_us += d.timings.total_us;
  }
  void write(benchmark::State& state) const {
    using benchmark::Counter;
    const auto mean = [](double total) { return Counter(total, Counter::kAvgIterations); };
    state.counters["prepare_us"] = mean(sum.prepare_us);
    state.counters["speck_us"] = mean(sum.speck_us);
    state.counters["sky_us"] = mean(sum.sky_us);
    state.counters["pyramid_us"] = mean(sum.pyramid_us);
    state.counters["tracking_us"] = mean(sum.tracking_us);
    state.counters["select_us"] = mean(sum.select_us);
    state.counters["total_us"] = mean(sum.total_us);
  }
};

void bench_process(benchmark::State& state, std::string scene_name, int w, int h, Case c, bool tracking,
                   CorridorModel model) {
  const AvoiderScene& s = scene_of(scene_name, w, h);
  AvoiderConfig config = s.config;
  config.stages.tracker.enabled = tracking;
  config.corridor.model = model;
  if (model == CorridorModel::kSafe && scene_name == "middlebury")
    config.corridor.near_distance_m = 1.5;  // motorcycle.yaml
  ObstacleAvoider avoider(s.geometry, config);
  Frame frame;
  frame.left = s.left;
  frame.depth = s.depth;
  frame.v_cam = c == Case::kVelocityFree ? s.v_free_cam : s.v_blocked_cam;
  const bool reset = c == Case::kVelocityBlockedReset;

  // Setup checks: the velocity's corridor is what the case says, and the warm-up reaches a
  // steady decision step.
  const CorridorResult along = corridor_along(s, frame.v_cam);
  if (model == CorridorModel::kPaper && along.free != (c == Case::kVelocityFree)) {
    setup_failure(scene_name + " " + size_name(w, h) + " " + case_name(c) + ": the velocity's corridor is " +
                  (along.free ? "free" : "blocked") + " (obstacle at " + std::to_string(along.obstacle_distance_m) +
                  " m)");
  }
  Decision last;
  std::array<DecisionSource, 3> warmup{};
  for (DecisionSource& source : warmup) {
    if (reset) avoider.reset();
    last = avoider.process(frame);
    source = last.source;
  }
  if (warmup[1] != warmup[2]) {
    setup_failure(scene_name + " " + size_name(w, h) + " " + case_name(c) + ": no steady state (" +
                  to_string(warmup[1]) + ", then " + to_string(warmup[2]) + ")");
  }
  const DecisionSource expected = warmup[2];

  StageSums sum;
  for (auto _ : state) {
    if (reset) avoider.reset();
    last = avoider.process(frame);
    if (last.source != expected) {
      state.SkipWithError(
          (std::string("the decision step changed from ") + to_string(expected) + " to " + to_string(last.source))
              .c_str());
      break;
    }
    sum.add(last);
    benchmark::DoNotOptimize(last.pixel.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel(to_string(expected));
  state.SetItemsProcessed(state.iterations() * w * h);
  sum.write(state);
  state.counters["source"] = static_cast<double>(expected);
  state.counters["corridors"] = last.counts.corridors_tested;
  state.counters["candidates"] = last.counts.candidates;
  state.counters["dark_cells"] = last.counts.dark_cells;
  state.counters["specks_px"] = last.counts.specks_removed;
  state.counters["sky_px"] = last.counts.sky_pixels;
  state.counters["free_m"] = std::isfinite(last.free_distance_m) ? last.free_distance_m : -1.0;
}

// ---- the first frame ----------------------------------------------------------------------------------
//
// first_frame/<scene>/<size>/<paper|safe>: the first process() of a new avoider (constructed, outside
// the timed region, before every iteration: its buffers are fresh memory each time), tracking on,
// the v_free velocity; beside it process_model/… (paper, 640×480) and process/… time the same
// frame warm. Nothing is tracked on a first frame, so the tracker only copies the image.

void bench_first_frame(benchmark::State& state, std::string scene_name, int w, int h, CorridorModel model) {
  const AvoiderScene& s = scene_of(scene_name, w, h);
  AvoiderConfig config = s.config;
  config.stages.tracker.enabled = true;
  config.corridor.model = model;
  if (model == CorridorModel::kSafe && scene_name == "middlebury")
    config.corridor.near_distance_m = 1.5;  // motorcycle.yaml
  Frame frame;
  frame.left = s.left;
  frame.depth = s.depth;
  frame.v_cam = s.v_free_cam;
  std::optional<ObstacleAvoider> avoider;
  Decision last;
  StageSums sum;
  for (auto _ : state) {
    state.PauseTiming();
    avoider.reset();
    avoider.emplace(s.geometry, config);
    state.ResumeTiming();
    last = avoider->process(frame);
    sum.add(last);
    benchmark::DoNotOptimize(last.pixel.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel(to_string(last.source));
  sum.write(state);
}

// ---- the worst case and the budget --------------------------------------------------------------------
//
// worst/<size>/<lines|points>/<budget|no_budget>: every candidate blocked and as many dark cells as
// the quadtree gives, on the paper's rig with the default (safe) config, reset() before every
// frame (no previous target: the quadtree search of the whole image, every frame).
//   lines    a far background (80 m) behind 1 px wide vertical lines at 10 m every 8 columns: each
//            8×8 cell has two dark 4×4 cells, (w/8)·(h/8)·2 candidates (9 600 at 640×480), and
//            every corridor meets a line. The lines survive speck removal (default chain).
//   points   isolated near pixels every 8 px in x and y with speck removal off (it would remove
//            them): three dark cells of four, (w/8)·(h/8)·3 candidates (14 400 at 640×480).
// `budget` is the default AvoiderConfig::max_corridor_tests, `no_budget` sets it to 0.

DepthImage worst_depth(const StereoGeometry& g, bool points) {
  const auto code = [&](double z) { return static_cast<std::int16_t>(std::lround(16.0 * g.bf() / z)); };
  DepthImage depth(g.width, g.height, code(80.0));
  for (int y = 0; y < g.height; ++y) {
    if (points && y % 8 != 0) continue;
    std::int16_t* row = depth.row(y);
    for (int x = 0; x < g.width; x += 8) row[x] = code(10.0);
  }
  return depth;
}

void bench_worst(benchmark::State& state, int w, int h, bool points, bool budget) {
  const StereoGeometry g = sim::paper_camera(w, h);
  AvoiderConfig config;
  config.stages.speck.enabled = !points;
  if (!budget) config.selection.budget.max_corridor_tests = 0;
  ObstacleAvoider avoider(g, config);
  cv::Mat left(h, w, CV_8UC1);
  cv::RNG rng(17);
  rng.fill(left, cv::RNG::UNIFORM, 0, 256);
  Frame frame;
  frame.left = left;
  frame.depth = worst_depth(g, points);
  frame.v_cam = Eigen::Vector3d(0, 0, kSpeedMps);
  Decision last = avoider.process(frame);
  const int expected_cells = (w / 8) * (h / 8) * (points ? 3 : 2);
  if (!last.hover() || last.counts.dark_cells != expected_cells) {
    setup_failure("worst case " + size_name(w, h) + ": " + to_string(last.source) + " with " +
                  std::to_string(last.counts.dark_cells) + " dark cells, expected hover with " +
                  std::to_string(expected_cells));
  }
  StageSums sum;
  for (auto _ : state) {
    avoider.reset();
    last = avoider.process(frame);
    sum.add(last);
    benchmark::DoNotOptimize(last.pixel.data());
    benchmark::ClobberMemory();
  }
  if (!last.hover()) state.SkipWithError("the worst case did not hover");
  state.SetLabel(last.budget_exhausted ? "hover, budget spent" : "hover");
  sum.write(state);
  state.counters["dark_cells"] = last.counts.dark_cells;
  state.counters["corridors"] = last.counts.corridors_tested;
  state.counters["budget_spent"] = last.budget_exhausted ? 1 : 0;
}

// ---- the near-field memory ---------------------------------------------------------------------------

struct TrunkFrames {
  StereoGeometry geometry;
  AvoiderConfig config;
  std::array<Frame, 2> frames;
};

const TrunkFrames& trunk_frames(int w, int h, bool sgbm_depth) {
  static std::map<std::tuple<int, int, bool>, TrunkFrames> cache;
  auto it = cache.find({w, h, sgbm_depth});
  if (it != cache.end()) return it->second;
  const sim::Scene world = forest_world();
  // The first trunk beyond x = 20 m; the camera 3 m west of its surface, looking at it.
  const sim::Cylinder* trunk = nullptr;
  for (const sim::Cylinder& c : world.cylinders) {
    if (c.centre_xy.x() > 20.0 && (trunk == nullptr || c.centre_xy.x() < trunk->centre_xy.x())) trunk = &c;
  }
  if (trunk == nullptr) setup_failure("near_field: no trunk beyond x = 20 m");
  const Eigen::Vector3d position(trunk->centre_xy.x() - trunk->radius_m - 3.0, trunk->centre_xy.y(), 5.0);
  TrunkFrames t;
  t.geometry = sim::paper_camera(w, h);
  sim::Renderer renderer(world, t.geometry);
  std::optional<StereoMatcher> matcher;
  if (sgbm_depth) {
    matcher.emplace(t.geometry);
    t.config.unseen_columns.left = matcher->unmatched_columns().left;
    t.config.unseen_columns.right = matcher->unmatched_columns().right;
  }
  for (int k = 0; k < 2; ++k) {
    const sim::CameraPose pose = sim::level_camera(position, k == 0 ? 0.0 : 1.0);
    Frame& f = t.frames[static_cast<size_t>(k)];
    DepthImage ideal;
    renderer.render_left(pose, ideal, f.left);
    f.depth = sgbm_depth ? matcher->compute(f.left, renderer.image(pose, true)) : ideal;
    f.pose = pose;
  }
  return cache.emplace(std::make_tuple(w, h, sgbm_depth), std::move(t)).first->second;
}

void bench_near_field(benchmark::State& state, int w, int h, bool sgbm_depth, bool with_pose) {
  const TrunkFrames& t = trunk_frames(w, h, sgbm_depth);
  ObstacleAvoider avoider(t.geometry, t.config);
  std::array<Frame, 2> frames = t.frames;
  if (!with_pose) {
    for (Frame& f : frames) f.pose.reset();
  }
  double time_s = 0;
  Decision last;
  int warm_remembered = 0;
  for (int k = 0; k < 4; ++k) {  // warm-up: the memory fills
    frames[static_cast<size_t>(k % 2)].timestamp_s = time_s += 0.2;
    last = avoider.process(frames[static_cast<size_t>(k % 2)]);
    warm_remembered = std::max(warm_remembered, last.counts.remembered_points);
  }
  if (with_pose && warm_remembered == 0) setup_failure("near_field: the memory kept no point: the trunk is not near");
  double total_us = 0, select_us = 0, remembered = 0, corridors = 0, blocked = 0;
  size_t k = 0;
  for (auto _ : state) {
    Frame& f = frames[k++ % 2];
    f.timestamp_s = time_s += 0.2;
    last = avoider.process(f);
    total_us += last.timings.total_us;
    select_us += last.timings.select_us;
    remembered += last.counts.remembered_points;
    corridors += last.counts.corridors_tested;
    blocked += last.counts.corridors_remembered;
    benchmark::DoNotOptimize(last.pixel.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel(to_string(last.source));
  using benchmark::Counter;
  auto mean = [](double total) { return Counter(total, Counter::kAvgIterations); };
  state.counters["total_us"] = mean(total_us);
  state.counters["select_us"] = mean(select_us);
  state.counters["remembered_points"] = mean(remembered);
  state.counters["corridors"] = mean(corridors);
  state.counters["corridors_remembered"] = mean(blocked);
}

// ---- the matchers -------------------------------------------------------------------------------

enum class Confidence { kNone, kTexture, kLeftRight };

void bench_matcher(benchmark::State& state, std::string scene_name, int w, int h, MatcherAlgorithm algorithm,
                   Confidence confidence) {
  const AvoiderScene& s = scene_of(scene_name, w, h);
  StereoMatcherConfig config;
  config.algorithm = algorithm;
  if (confidence == Confidence::kTexture) config.min_texture = 1.0;
  if (confidence == Confidence::kLeftRight) config.lr_max_difference_px = 1.0;
  StereoMatcher matcher(s.geometry, config);
  DepthImage depth = matcher.compute(s.left, s.right);  // first call sizes OpenCV's buffers
  for (auto _ : state) {
    depth = matcher.compute(s.left, s.right);
    benchmark::DoNotOptimize(depth.mat().data);
    benchmark::ClobberMemory();
  }
  const StereoMatcherConfig& r = matcher.config();
  state.SetItemsProcessed(state.iterations() * w * h);
  state.counters["num_disparities"] = r.num_disparities;
  state.counters["block_size"] = r.block_size;
  state.counters["valid_fraction"] =
      static_cast<double>(cv::countNonZero(depth.mat() >= 0)) / (static_cast<double>(w) * h);
}

void register_all() {
  struct SceneCases {
    const char* scene;
    std::vector<Case> cases;
  };
  const std::vector<Case> all = {Case::kVelocityFree, Case::kVelocityBlocked, Case::kVelocityBlockedReset};
  const std::vector<SceneCases> scenes = {
      {"middlebury", all},  {"tree", {Case::kVelocityFree}}, {"forest", all}, {"tree_sgbm", {Case::kVelocityFree}},
      {"forest_sgbm", all},
  };
  for (const ImageSize& size : kSizes) {
    const int w = size.width, h = size.height;
    const std::string sz = size_name(w, h);
    for (const SceneCases& sc : scenes) {
      for (Case c : sc.cases) {
        for (bool tracking : {true, false}) {
          add_benchmark(std::string("process/") + sc.scene + "/" + sz + "/" + case_name(c) +
                            (tracking ? "/tracking_on" : "/tracking_off"),
                        bench_process, std::string(sc.scene), w, h, c, tracking, CorridorModel::kPaper);
        }
      }
    }
    if (w == 640) {
      for (const SceneCases& sc : scenes) {
        for (Case c : sc.cases) {
          for (const CorridorModel model : {CorridorModel::kPaper, CorridorModel::kSafe}) {
            add_benchmark(
                std::string("process_model/") + sc.scene + "/" + sz + "/" + case_name(c) + "/" + to_string(model),
                bench_process, std::string(sc.scene), w, h, c, true, model);
          }
        }
      }
    }
    for (const char* scene : {"middlebury", "forest", "forest_sgbm"}) {
      for (const CorridorModel model : {CorridorModel::kPaper, CorridorModel::kSafe}) {
        add_benchmark(std::string("first_frame/") + scene + "/" + sz + "/" + to_string(model), bench_first_frame,
                      std::string(scene), w, h, model);
      }
    }
    for (const bool points : {false, true}) {
      for (const bool budget : {true, false}) {
        add_benchmark(
            std::string("worst/") + sz + (points ? "/points" : "/lines") + (budget ? "/budget" : "/no_budget"),
            bench_worst, w, h, points, budget);
      }
    }
    if (w == 640) {
      for (const bool sgbm_depth : {false, true}) {
        for (const bool with_pose : {true, false}) {
          add_benchmark(std::string("near_field/trunk/") + sz + (sgbm_depth ? "/sgbm" : "/ideal") +
                            (with_pose ? "/memory" : "/no_pose"),
                        bench_near_field, w, h, sgbm_depth, with_pose);
        }
      }
    }
    // The matchers, once per stereo pair (tree_sgbm and forest_sgbm share tree's and forest's).
    for (const char* scene : {"middlebury", "tree", "forest"}) {
      add_benchmark(std::string("matcher/") + scene + "/" + sz + "/sgbm", bench_matcher, std::string(scene), w, h,
                    MatcherAlgorithm::kSGBM, Confidence::kNone);
      add_benchmark(std::string("matcher/") + scene + "/" + sz + "/bm", bench_matcher, std::string(scene), w, h,
                    MatcherAlgorithm::kBM, Confidence::kNone);
      // The confidence checks after matching, beside plain SGBM (min_texture 1, left–right 1 px).
      add_benchmark(std::string("matcher/") + scene + "/" + sz + "/sgbm_texture", bench_matcher, std::string(scene), w,
                    h, MatcherAlgorithm::kSGBM, Confidence::kTexture);
      add_benchmark(std::string("matcher/") + scene + "/" + sz + "/sgbm_lr", bench_matcher, std::string(scene), w, h,
                    MatcherAlgorithm::kSGBM, Confidence::kLeftRight);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core: process() and the matchers alike
  return run_benchmarks(argc, argv, register_all);
}
