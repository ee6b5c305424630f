// ObstacleAvoider::process() allocates nothing once sized for a resolution (docs/performance.md),
// with tracking off and on.
//
// This binary replaces the global operator new/new[] and delete/delete[] (plain, nothrow, sized
// and aligned) with versions that count allocations while a measured region is open. Without
// AddressSanitizer it also interposes the C allocator (malloc, calloc, realloc, posix_memalign,
// aligned_alloc, memalign) over glibc's __libc_* entry points, which catches cv::Mat buffers
// (cv::fastMalloc → posix_memalign / malloc) as well. Under ASan, which owns malloc, only
// operator new is counted. Every allocation inside a region prints a backtrace to stderr
// (backtrace_symbols_fd), so a failure says where it happened.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <execinfo.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "test_support.hpp"

// ---- the counters -----------------------------------------------------------------------------

namespace alloc_count {

std::atomic<bool> enabled{false};
std::atomic<long> new_calls{0};     // operator new / new[] of any form
std::atomic<long> malloc_calls{0};  // C allocator entry points (not under ASan)
std::atomic<int> traces_left{0};    // backtraces still to print in this region
thread_local bool in_hook = false;  // no counting (or tracing) from inside the tracer

void trace(const char* what, std::size_t size) {
  if (in_hook || traces_left.fetch_sub(1, std::memory_order_relaxed) <= 0) return;
  in_hook = true;
  char line[96];
  const int n = std::snprintf(line, sizeof line, "[alloc in measured region] %s(%zu) at:\n", what, size);
  if (n > 0) {
    const ssize_t written = ::write(2, line, static_cast<size_t>(n));
    (void)written;
  }
  void* frames[48];
  const int depth = ::backtrace(frames, 48);
  ::backtrace_symbols_fd(frames, depth, 2);
  in_hook = false;
}

inline void on_new(std::size_t size) {
  if (enabled.load(std::memory_order_relaxed) && !in_hook) {
    new_calls.fetch_add(1, std::memory_order_relaxed);
    trace("operator new", size);
  }
}

inline void on_malloc(const char* what, std::size_t size) {
  if (enabled.load(std::memory_order_relaxed) && !in_hook) {
    malloc_calls.fetch_add(1, std::memory_order_relaxed);
    trace(what, size);
  }
}

struct Counts {
  long new_calls = 0;
  long malloc_calls = 0;
  long total() const { return new_calls + malloc_calls; }
};

/// Opens a measured region: counts from zero, prints up to `max_traces` backtraces.
void start(int max_traces = 8) {
  new_calls.store(0);
  malloc_calls.store(0);
  traces_left.store(max_traces);
  std::atomic_signal_fence(std::memory_order_seq_cst);
  enabled.store(true);
  std::atomic_signal_fence(std::memory_order_seq_cst);
}

Counts stop() {
  std::atomic_signal_fence(std::memory_order_seq_cst);
  enabled.store(false);
  std::atomic_signal_fence(std::memory_order_seq_cst);
  return {new_calls.load(), malloc_calls.load()};
}

/// Keeps the optimiser from removing an allocation whose result is otherwise unused.
template <typename T>
void escape(T* p) {
  asm volatile("" : : "g"(p) : "memory");
}

void* allocate(std::size_t size) {
  on_new(size);
  void* p = std::malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void* allocate_nothrow(std::size_t size) noexcept {
  on_new(size);
  return std::malloc(size == 0 ? 1 : size);
}

void* allocate_aligned_nothrow(std::size_t size, std::align_val_t align) noexcept {
  on_new(size);
  std::size_t a = static_cast<std::size_t>(align);
  if (a < sizeof(void*)) a = sizeof(void*);
  void* p = nullptr;
  if (::posix_memalign(&p, a, size == 0 ? 1 : size) != 0) return nullptr;
  return p;
}

void* allocate_aligned(std::size_t size, std::align_val_t align) {
  void* p = allocate_aligned_nothrow(size, align);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

}  // namespace alloc_count

// ---- replaced operator new / delete (global) --------------------------------------------------

void* operator new(std::size_t size) { return alloc_count::allocate(size); }
void* operator new[](std::size_t size) { return alloc_count::allocate(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return alloc_count::allocate_nothrow(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return alloc_count::allocate_nothrow(size); }
void* operator new(std::size_t size, std::align_val_t a) { return alloc_count::allocate_aligned(size, a); }
void* operator new[](std::size_t size, std::align_val_t a) { return alloc_count::allocate_aligned(size, a); }
void* operator new(std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  return alloc_count::allocate_aligned_nothrow(size, a);
}
void* operator new[](std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  return alloc_count::allocate_aligned_nothrow(size, a);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

// ---- the C allocator, interposed over glibc (not under ASan) ----------------------------------

#if !defined(DEPTHAVOID_TEST_ASAN) && defined(__GLIBC__)
#define DEPTHAVOID_TEST_COUNTS_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t align, std::size_t size);
void __libc_free(void* p);

void* malloc(std::size_t size) noexcept {
  alloc_count::on_malloc("malloc", size);
  return __libc_malloc(size);
}
void free(void* p) noexcept { __libc_free(p); }
void* calloc(std::size_t n, std::size_t size) noexcept {
  alloc_count::on_malloc("calloc", n * size);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  alloc_count::on_malloc("realloc", size);
  return __libc_realloc(p, size);
}
int posix_memalign(void** out, std::size_t align, std::size_t size) noexcept {
  alloc_count::on_malloc("posix_memalign", size);
  if (align < sizeof(void*) || (align & (align - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(align, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t align, std::size_t size) noexcept {
  alloc_count::on_malloc("aligned_alloc", size);
  return __libc_memalign(align, size);
}
void* memalign(std::size_t align, std::size_t size) noexcept {
  alloc_count::on_malloc("memalign", size);
  return __libc_memalign(align, size);
}
}  // extern "C"
#else
#define DEPTHAVOID_TEST_COUNTS_MALLOC 0
#endif

namespace {

using depthavoid::AvoiderConfig;
using depthavoid::Decision;
using depthavoid::DecisionSource;
using depthavoid::DepthImage;
using depthavoid::Frame;
using depthavoid::ObstacleAvoider;
using depthavoid::StereoGeometry;

// backtrace() loads libgcc on its first call (which allocates): do that before any region.
[[maybe_unused]] const bool kBacktraceReady = [] {
  void* frames[4];
  return ::backtrace(frames, 4) >= 0;
}();

StereoGeometry rig(int w, int h) { return depthavoid::test::paper_rig(w, h); }

std::int16_t d_of(const StereoGeometry& g, double z_m) {
  return static_cast<std::int16_t>(std::lround(16.0 * g.bf() / z_m));
}

void fill_rect(DepthImage& depth, int x0, int y0, int x1, int y1, std::int16_t d) {
  const cv::Rect r = cv::Rect(x0, y0, x1 - x0, y1 - y0) & cv::Rect(0, 0, depth.width(), depth.height());
  if (r.area() > 0) depth.mat()(r).setTo(d);
}

cv::Mat texture(int w, int h, std::uint64_t seed) { return depthavoid::test::textured_image(w, h, seed); }

// ---- the positive controls --------------------------------------------------------------------

TEST(AllocationCounter, SeesAVectorPushBack) {
  std::vector<int> v;
  alloc_count::start(0);
  v.push_back(42);
  alloc_count::escape(v.data());
  const alloc_count::Counts c = alloc_count::stop();
  EXPECT_EQ(v.size(), 1u);
  EXPECT_GE(c.new_calls, 1);
  // And nothing when there is nothing to allocate.
  alloc_count::start(0);
  v[0] = 7;
  alloc_count::escape(v.data());
  EXPECT_EQ(alloc_count::stop().total(), 0);
}

TEST(AllocationCounter, SeesNewArrayAlignedNewAndCvMat) {
  struct alignas(64) Wide {
    double x[8];
  };
  alloc_count::start(0);
  int* a = new int[16];
  alloc_count::escape(a);
  Wide* w = new Wide;
  alloc_count::escape(w);
  const alloc_count::Counts news = alloc_count::stop();
  delete[] a;
  delete w;
  EXPECT_GE(news.new_calls, 2);
  // cv::Mat buffers come from cv::fastMalloc (posix_memalign or malloc), not operator new: seen
  // only by the C allocator counter.
  cv::Mat m;
  alloc_count::start(0);
  m.create(64, 64, CV_16SC1);
  const alloc_count::Counts mats = alloc_count::stop();
#if DEPTHAVOID_TEST_COUNTS_MALLOC
  EXPECT_GE(mats.malloc_calls, 1);
  void* p = nullptr;
  alloc_count::start(0);
  void* q = std::malloc(100);
  alloc_count::escape(q);
  const int rc = posix_memalign(&p, 64, 100);
  const alloc_count::Counts c = alloc_count::stop();
  std::free(q);
  std::free(p);
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(c.malloc_calls, 2);
#else
  (void)mats;
  std::printf("  (AddressSanitizer: only operator new is counted)\n");
#endif
  // Outside a region nothing is counted.
  std::vector<double> v(1000, 1.0);
  alloc_count::escape(v.data());
  EXPECT_FALSE(alloc_count::enabled.load());
}

// ---- process() --------------------------------------------------------------------------------

enum class LeftKind { kGray, kBgr, kBgra };

cv::Mat left_of(const cv::Mat& gray, LeftKind kind) {
  if (kind == LeftKind::kGray) return gray;
  cv::Mat out;
  cv::cvtColor(gray, out, kind == LeftKind::kBgr ? cv::COLOR_GRAY2BGR : cv::COLOR_GRAY2BGRA);
  // Colour that is not gray, so the conversion does real work.
  std::vector<cv::Mat> ch;
  cv::split(out, ch);
  ch[0] = ch[0] * 0.8;
  ch[2] = ch[2] * 0.9 + 20;
  cv::merge(ch, out);
  return out;
}

/// A varied sequence of frames at w×h, built before any measured region. Frame 0 is the
/// warm-up. The scenes cover the velocity, goal, ring, quadtree and hover paths, sky (invalid
/// depth under a bright flat top band) and specks.
std::vector<Frame> scenes(int w, int h, LeftKind kind, std::uint64_t seed) {
  const StereoGeometry g = rig(w, h);
  std::mt19937_64 rng(depthavoid::test::base_seed() ^ seed);
  const std::int16_t far = d_of(g, 100.0), wall = d_of(g, 10.0), near = d_of(g, 5.0);
  cv::Mat gray = texture(w, h, seed);
  // The top band of the left image is a flat bright sky; the depth there is invalid.
  gray(cv::Rect(0, 0, w, h / 6)).setTo(220);
  const cv::Mat left = left_of(gray, kind);
  auto base = [&](std::int16_t d) {
    DepthImage depth(w, h, d);
    fill_rect(depth, 0, 0, w, h / 6, DepthImage::kInvalid);
    for (int k = 0; k < 20; ++k) {  // specks for remove_specks
      const int x = std::uniform_int_distribution<int>(0, w - 3)(rng);
      const int y = std::uniform_int_distribution<int>(h / 6, h - 3)(rng);
      fill_rect(depth, x, y, x + 2, y + 2, near);
    }
    return depth;
  };
  auto frame = [&](const DepthImage& depth, const Eigen::Vector3d& v,
                   std::optional<Eigen::Vector3d> goal = std::nullopt) {
    Frame f;
    f.left = left;
    f.depth = depth;
    f.v_cam = v;
    f.goal_direction_cam = goal;
    return f;
  };
  std::vector<Frame> out;
  DepthImage wall_left = base(far);
  fill_rect(wall_left, w / 4, h / 6, w, h, wall);
  DepthImage wall_closer = base(far);
  fill_rect(wall_closer, w / 4 - w / 16, h / 6, w, h, wall);
  DepthImage all_near = base(near);
  DepthImage strip = base(near);
  fill_rect(strip, 0, h / 6, w / 10, h, far);
  out.push_back(frame(wall_left, {0, 0, 5}));    // 0 warm-up: quadtree
  out.push_back(frame(base(far), {0, 0, 5}));    // velocity
  out.push_back(frame(wall_left, {0, 0, 5}));    // ring around the velocity pixel fails → quadtree
  out.push_back(frame(wall_closer, {0, 0, 5}));  // ring around the quadtree target
  out.push_back(frame(all_near, {0, 0, 5}));     // hover
  out.push_back(frame(strip, {0.3, 0, 5}));      // hover with a far strip (yaw hint)
  out.push_back(frame(base(far), {0, 0, 0}));    // velocity (optical axis)
  out.push_back(frame(base(far), {1, 0, 5}, Eigen::Vector3d(-0.4, 0.1, 1)));  // goal
  out.push_back(frame(wall_left, {20, 0, 1}));  // velocity outside the image, ring / quadtree
  out.push_back(frame(all_near, {0, 0, -1}));   // hover
  out.push_back(frame(wall_left, {0, 0, 5}));   // quadtree again after the hover
  return out;
}

struct Coverage {
  int frames = 0;
  int by_source[6] = {0, 0, 0, 0, 0, 0};
};

void expect_no_allocation(int w, int h, LeftKind kind, bool sky_top_connected, Coverage& run,
                          depthavoid::CorridorModel model = depthavoid::CorridorModel::kPaper) {
  AvoiderConfig c;
  c.corridor.model = model;
  // The safe model's blind columns and observation check run on every frame too.
  if (model == depthavoid::CorridorModel::kSafe) c.unseen_columns.left = w / 10;
  c.stages.tracker.enabled = false;
  c.stages.sky.enabled = true;
  c.stages.sky.require_top_connected = sky_top_connected;
  std::vector<Frame> frames = scenes(w, h, kind, static_cast<std::uint64_t>(w * 7 + static_cast<int>(kind)));
  if (model == depthavoid::CorridorModel::kSafe) {
    // A camera pose per frame, turning and moving: the near-field memory keeps, forgets and (the
    // scenes' near planes fill it) overflows, all inside the measured region.
    for (size_t i = 0; i < frames.size(); ++i) {
      depthavoid::CameraPose pose;
      pose.R_world_cam = Eigen::AngleAxisd(0.35 * static_cast<double>(i), Eigen::Vector3d::UnitY()).toRotationMatrix();
      pose.t_world_cam = Eigen::Vector3d(0.2 * static_cast<double>(i), 0, 0.5 * static_cast<double>(i));
      frames[i].pose = pose;  // timestamps stay 0: the frames are fed twice
      // The flight stack's inputs: the velocity in the vehicle frame (identity mount), gravity of
      // a slightly rolled camera, and the goal's distance.
      frames[i].v_vehicle = frames[i].v_cam;
      frames[i].v_cam = Eigen::Vector3d::Zero();
      frames[i].gravity_vehicle = Eigen::Vector3d(std::sin(0.05 * static_cast<double>(i)), 1.0, 0.1);
      if (frames[i].goal_direction_cam) frames[i].goal_distance_m = 20.0;
    }
    Frame behind = frames[1];  // a near goal behind: turned to in place
    behind.goal_direction_cam = Eigen::Vector3d(-1, 0, -1);
    behind.goal_distance_m = 10.0;
    frames.push_back(behind);
    Frame stale = frames[1];  // too old: a hover without a test
    stale.now_s = 1.0;
    frames.push_back(stale);
  }
  for (int test_all = 0; test_all < 2; ++test_all) {
    c.selection.test_all_candidates = test_all == 1;
    ObstacleAvoider a(rig(w, h), c);
    (void)a.process(frames[0]);  // the first frame may size what the constructor could not
    std::vector<Decision> decisions(frames.size());
    for (int pass = 0; pass < 2; ++pass) {  // and once more, all scenes, in the same avoider
      for (size_t i = 1; i < frames.size(); ++i) {
        alloc_count::start();
        decisions[i] = a.process(frames[i]);
        const alloc_count::Counts n = alloc_count::stop();
        EXPECT_EQ(n.new_calls, 0) << w << "x" << h << " frame " << i << " ("
                                  << depthavoid::to_string(decisions[i].source) << "): operator new";
        EXPECT_EQ(n.malloc_calls, 0) << w << "x" << h << " frame " << i << " ("
                                     << depthavoid::to_string(decisions[i].source) << "): C allocator";
        ++run.by_source[static_cast<int>(decisions[i].source)];
        ++run.frames;
      }
    }
    if (model == depthavoid::CorridorModel::kSafe) {
      int remembered = 0;
      for (const Decision& d : decisions) remembered = std::max(remembered, d.counts.remembered_points);
      EXPECT_GT(remembered, 0);  // the memory did work in the measured frames
      EXPECT_TRUE(decisions[decisions.size() - 2].goal_behind);
      EXPECT_TRUE(decisions.back().stale_frame);
    }
    EXPECT_GT(decisions[1].counts.sky_pixels, 0);  // sky detection did run on the band
    EXPECT_GT(decisions[1].counts.specks_removed, 0);
  }
}

void expect_paths_covered(const Coverage& run) {
  for (const DecisionSource s : {DecisionSource::kGoal, DecisionSource::kVelocity, DecisionSource::kRing,
                                 DecisionSource::kQuadtree, DecisionSource::kHover}) {
    EXPECT_GT(run.by_source[static_cast<int>(s)], 0) << "no frame decided by " << depthavoid::to_string(s);
  }
  EXPECT_EQ(run.by_source[static_cast<int>(DecisionSource::kTracked)], 0);  // tracking is off
}

TEST(NoAllocation, Process320x240Gray) {
  Coverage run;
  expect_no_allocation(320, 240, LeftKind::kGray, false, run);
  expect_no_allocation(320, 240, LeftKind::kGray, true, run);
  expect_paths_covered(run);  // the scenes are made for the paper model's steps
  Coverage safe;
  expect_no_allocation(320, 240, LeftKind::kGray, false, safe, depthavoid::CorridorModel::kSafe);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kVelocity)], 0);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kHover)], 0);
}

TEST(NoAllocation, Process320x240Bgr) {
  Coverage run;
  expect_no_allocation(320, 240, LeftKind::kBgr, false, run);
  expect_no_allocation(320, 240, LeftKind::kBgra, true, run);
  expect_paths_covered(run);  // the scenes are made for the paper model's steps
  Coverage safe;
  expect_no_allocation(320, 240, LeftKind::kBgr, false, safe, depthavoid::CorridorModel::kSafe);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kVelocity)], 0);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kHover)], 0);
}

TEST(NoAllocation, Process640x480Gray) {
  Coverage run;
  expect_no_allocation(640, 480, LeftKind::kGray, false, run);
  expect_no_allocation(640, 480, LeftKind::kGray, true, run);
  expect_paths_covered(run);  // the scenes are made for the paper model's steps
  Coverage safe;
  expect_no_allocation(640, 480, LeftKind::kGray, false, safe, depthavoid::CorridorModel::kSafe);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kVelocity)], 0);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kHover)], 0);
}

TEST(NoAllocation, Process640x480Bgr) {
  Coverage run;
  expect_no_allocation(640, 480, LeftKind::kBgr, false, run);
  expect_no_allocation(640, 480, LeftKind::kBgra, true, run);
  expect_paths_covered(run);  // the scenes are made for the paper model's steps
  Coverage safe;
  expect_no_allocation(640, 480, LeftKind::kBgr, false, safe, depthavoid::CorridorModel::kSafe);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kVelocity)], 0);
  EXPECT_GT(safe.by_source[static_cast<int>(DecisionSource::kHover)], 0);
}

// set_config that changes only what a flight phase changes (τ, r, the target distance) allocates
// nothing, and neither does the next frame.
TEST(NoAllocation, SetConfigOfTauAndRadius) {
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  const std::vector<Frame> frames = scenes(320, 240, LeftKind::kGray, 11);
  ObstacleAvoider a(rig(320, 240), c);
  (void)a.process(frames[0]);
  AvoiderConfig near = c;
  near.corridor.decision_distance_m = 12.0;
  near.selection.target_distance_m = 10.0;
  near.corridor.radius_m = 1.0;
  alloc_count::start();
  a.set_config(near);
  const Decision d = a.process(frames[1]);
  const alloc_count::Counts n = alloc_count::stop();
  EXPECT_EQ(n.total(), 0) << depthavoid::to_string(d.source);
  EXPECT_EQ(d.decision_distance_m, 12.0);
}

// With tracking on too: the tracker's pyramids are the project's own buffers, sized on the first
// frame, and the tracked step (forward and backward flow of the target) allocates nothing. Two
// frames size everything (the second is the first with a previous pyramid).
TEST(NoAllocation, ProcessWithTrackingOn) {
  AvoiderConfig c;
  c.corridor.model = depthavoid::CorridorModel::kPaper;  // the scenes' quadtree step
  c.stages.tracker.enabled = true;
  for (const int w : {320, 640}) {
    const int h = w * 3 / 4;
    const std::vector<Frame> frames = scenes(w, h, LeftKind::kGray, 5);
    ObstacleAvoider a(rig(w, h), c);
    (void)a.process(frames[0]);  // quadtree: a target to track
    (void)a.process(frames[0]);
    alloc_count::start(0);
    const Decision d = a.process(frames[0]);
    const alloc_count::Counts n = alloc_count::stop();
    EXPECT_EQ(d.source, DecisionSource::kTracked) << w;
    EXPECT_EQ(n.total(), 0) << w << ": " << n.new_calls << " operator new, " << n.malloc_calls << " C allocator calls";
  }
}

TEST(NoAllocation, ColourAndGrayGiveTheSameDecision) {
  // The colour path converts to gray inside process(); it must match cv::cvtColor exactly, so
  // that sky detection sees the same image either way.
  for (const auto& size : {cv::Size(320, 240), cv::Size(640, 480)}) {
    for (const LeftKind kind : {LeftKind::kBgr, LeftKind::kBgra}) {
      const std::vector<Frame> colour = scenes(size.width, size.height, kind, 99);
      std::vector<Frame> gray = colour;
      for (Frame& f : gray) {
        cv::Mat g;
        cv::cvtColor(f.left, g, kind == LeftKind::kBgr ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
        f.left = g;
      }
      AvoiderConfig c;
      c.stages.tracker.enabled = false;
      ObstacleAvoider a(rig(size.width, size.height), c), b(rig(size.width, size.height), c);
      for (size_t i = 0; i < colour.size(); ++i) {
        const Decision da = a.process(colour[i]);
        const Decision db = b.process(gray[i]);
        EXPECT_EQ(da.source, db.source);
        EXPECT_EQ(da.counts.sky_pixels, db.counts.sky_pixels);
        EXPECT_EQ(cv::norm(a.filtered_depth().mat(), b.filtered_depth().mat(), cv::NORM_INF), 0.0);
      }
    }
  }
}

}  // namespace

// The first frame of a new avoider allocates nothing either: the constructor sizes every buffer
// (the tracker's pyramids, the sky detector's mask and stack, a colour image's gray), so that a
// cold first frame costs what a warm one does (docs/performance.md, "The first frame").
TEST(NoAllocation, FirstFrameOfANewAvoider) {
  for (const LeftKind kind : {LeftKind::kGray, LeftKind::kBgr}) {
    for (const depthavoid::CorridorModel model :
         {depthavoid::CorridorModel::kPaper, depthavoid::CorridorModel::kSafe}) {
      AvoiderConfig c;
      c.corridor.model = model;
      c.stages.tracker.enabled = true;
      const std::vector<Frame> frames = scenes(640, 480, kind, 23);
      for (size_t i = 0; i < frames.size(); ++i) {
        ObstacleAvoider a(rig(640, 480), c);
        alloc_count::start();
        const Decision first = a.process(frames[i]);
        const Decision second = a.process(frames[i]);  // the first with a previous image
        const alloc_count::Counts n = alloc_count::stop();
        EXPECT_EQ(n.total(), 0) << "frame " << i << " (" << depthavoid::to_string(first.source) << ", then "
                                << depthavoid::to_string(second.source) << "): " << n.new_calls << " operator new, "
                                << n.malloc_calls << " C allocator calls";
      }
    }
  }
}
