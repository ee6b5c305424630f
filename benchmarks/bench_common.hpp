#pragma once
// Shared setup of the benchmarks (docs/performance.md): the bundled Middlebury motorcycle pair and its
// cv::StereoSGBM output at 640×480, 320×240 and 160×120, and synthetic scenes on the paper's rig
// (§2: 64° horizontal field of view, b = 0.30 m) at the same sizes.
//
// Everything is computed on first use and cached per size, outside the timed loops. A setup that
// cannot be done (missing data, a scene that does not show what it should) ends the process with a
// message on stderr: a benchmark on the wrong input would only print misleading numbers.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/depth_io.hpp"

namespace depthavoid::bench {

/// The three image sizes of the paper (§2), largest first.
struct ImageSize {
  int width;
  int height;
};
inline constexpr ImageSize kSizes[] = {{640, 480}, {320, 240}, {160, 120}};

inline std::string size_name(int width, int height) { return std::to_string(width) + "x" + std::to_string(height); }

/// Prints "bench setup: <message>" and ends the process (exit code 2).
[[noreturn]] inline void setup_failure(const std::string& message) {
  std::fprintf(stderr, "bench setup: %s\n", message.c_str());
  std::fflush(stderr);
  std::exit(2);
}

/// Absolute path of a bundled data file under examples/data.
inline std::string data_path(const std::string& relative) { return std::string(DEPTHAVOID_DATA_DIR) + "/" + relative; }

inline cv::Mat read_image(const std::string& relative, int flags) {
  cv::Mat m = cv::imread(data_path(relative), flags);
  if (m.empty()) setup_failure("cannot read " + data_path(relative));
  return m;
}

/// Largest pyramid top level worth building: the largest L with 2^L ≤ min(width, height). Beyond
/// it a top cell is larger than the image's short side, so it rejects nothing more and only adds
/// padding.
inline int max_useful_top_level(int width, int height) {
  int level = 0;
  while (level < DisparityPyramid::kMaxTopLevel && (2 << level) <= std::min(width, height)) ++level;
  return level;
}

/// A deterministic uniform double in [lo, hi): mt19937's output is fixed by the standard,
/// std::uniform_real_distribution's is not.
inline double uniform(std::mt19937& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 8) / 16777216.0);
}

// ---- the Middlebury motorcycle pair ------------------------------------------------------------

inline constexpr const char* kMotorcycle = "middlebury2014-motorcycle";

/// SGBM disparity range at a width: 80 at 640 px, scaled with the width and rounded up to a
/// multiple of 16 (48 at 320, 32 at 160).
inline int sgbm_num_disparities(int width) {
  const int scaled = (80 * width + 639) / 640;
  return std::max(16, (scaled + 15) / 16 * 16);
}

/// The motorcycle pair resized (INTER_AREA) to one size.
struct StereoPair {
  cv::Mat left_gray;   ///< CV_8UC1
  cv::Mat right_gray;  ///< CV_8UC1
  cv::Mat left_bgr;    ///< CV_8UC3, for the colour path of detect_sky
};

inline const StereoPair& motorcycle_pair(int width, int height) {
  static std::map<std::pair<int, int>, StereoPair> cache;
  auto it = cache.find({width, height});
  if (it != cache.end()) return it->second;
  StereoPair p;
  const cv::Size size(width, height);
  cv::resize(read_image(std::string(kMotorcycle) + "/left.png", cv::IMREAD_GRAYSCALE), p.left_gray, size, 0, 0,
             cv::INTER_AREA);
  cv::resize(read_image(std::string(kMotorcycle) + "/right.png", cv::IMREAD_GRAYSCALE), p.right_gray, size, 0, 0,
             cv::INTER_AREA);
  cv::resize(read_image(std::string(kMotorcycle) + "/left.png", cv::IMREAD_COLOR), p.left_bgr, size, 0, 0,
             cv::INTER_AREA);
  return cache.emplace(std::make_pair(width, height), std::move(p)).first->second;
}

/// Raw cv::StereoSGBM output of the motorcycle pair (d = 16·δ, invalid −16), computed once per
/// size. speckleWindowSize 0 switches OpenCV's own speck filter off, so the specks are still there.
inline const DepthImage& motorcycle_sgbm(int width, int height) {
  static std::map<std::pair<int, int>, DepthImage> cache;
  auto it = cache.find({width, height});
  if (it != cache.end()) return it->second;
  const StereoPair& p = motorcycle_pair(width, height);
  // minDisparity 0, blockSize 5, P1 = 8·5², P2 = 32·5² (gray input), disp12MaxDiff 1,
  // preFilterCap 0, uniquenessRatio 10, speckleWindowSize 0, speckleRange 0.
  auto sgbm = cv::StereoSGBM::create(0, sgbm_num_disparities(width), 5, 8 * 25, 32 * 25, 1, 0, 10, 0, 0,
                                     cv::StereoSGBM::MODE_SGBM);
  cv::Mat disparity;
  sgbm->compute(p.left_gray, p.right_gray, disparity);
  DepthImage d = DepthImage::from_matcher(disparity).clone();
  return cache.emplace(std::make_pair(width, height), std::move(d)).first->second;
}

/// The Middlebury calibration scaled to the resized images. The pair is 741×497, so 640×480 is
/// not a uniform scale: f takes the x scale (StereoGeometry::scaled), good enough for timing.
inline StereoGeometry motorcycle_geometry(int width, int height) {
  const StereoGeometry full = read_middlebury_calibration(data_path(std::string(kMotorcycle) + "/calib.txt"));
  return full.scaled(width, height);
}

// ---- scenes for the corridor test --------------------------------------------------------------

/// A depth image, its camera, and one corridor query that is free and one that is blocked there
/// (the corridor benchmark checks both against the brute force before timing anything).
struct Scene {
  std::string name;
  DepthImage depth;
  StereoGeometry geometry;
  CorridorQuery free_ray;
  CorridorQuery blocked_ray;
};

inline constexpr double kPaperFovRad = 64.0 * 3.14159265358979323846 / 180.0;
inline constexpr double kPaperBaselineM = 0.30;
/// Small helicopter: ~3 m rotor diameter including margin, τ = 30 m as in the paper's flights (§5).
inline constexpr double kHeliRadiusM = 1.5;
inline constexpr double kHeliDecisionM = 30.0;

/// The paper's rig (§2) at one size: f ≈ 512 px at 640×480.
inline StereoGeometry paper_rig(int width, int height) {
  return StereoGeometry::from_fov(width, height, kPaperFovRad, kPaperBaselineM);
}

/// Raw d of a depth Z (m) on geometry g, rounded to the 1/16 px grid.
inline std::int16_t raw_d_of_depth(const StereoGeometry& g, double depth_m) {
  const double d = std::round(DepthImage::kSubpixel * g.disparity_from_depth(depth_m));
  return static_cast<std::int16_t>(std::clamp(d, 0.0, 32767.0));
}

/// The scenes' queries are tested with the paper's rule (eq. 10, the paper's evidence rule); the
/// safe model's benchmarks use their own (bench_corridor.cpp, safe_rule()).
inline CorridorConfig paper_rule() {
  CorridorConfig rule;
  rule.model = CorridorModel::kPaper;
  return rule;
}

inline CorridorQuery heli_query(double x_px, double y_px) { return {x_px, y_px, kHeliRadiusM, kHeliDecisionM}; }

/// (a) "wall with a gap": a wall at 12 m over the whole image except a gap of 40 % × 40 % of the
/// image (x in [0.35w, 0.75w), y in [0.25h, 0.65h)) that shows a background at 80 m; 1.5 % of
/// the pixels start an invalid speck of 1–3 × 1–3 px. Free ray: the gap's centre (the corridor's
/// ellipse at 12 m is 64 px wide at 640×480, the gap 256 × 192 px). Blocked ray: inside the gap,
/// 0.05·w from its left edge, so the corridor grazes the wall.
inline const Scene& wall_scene(int width, int height) {
  static std::map<std::pair<int, int>, Scene> cache;
  auto it = cache.find({width, height});
  if (it != cache.end()) return it->second;
  Scene s;
  s.name = "wall_gap";
  s.geometry = paper_rig(width, height);
  const std::int16_t d_wall = raw_d_of_depth(s.geometry, 12.0);
  const std::int16_t d_far = raw_d_of_depth(s.geometry, 80.0);
  const int gx0 = static_cast<int>(0.35 * width), gx1 = static_cast<int>(0.75 * width);
  const int gy0 = static_cast<int>(0.25 * height), gy1 = static_cast<int>(0.65 * height);
  s.depth = DepthImage(width, height, d_wall);
  for (int y = gy0; y < gy1; ++y) {
    for (int x = gx0; x < gx1; ++x) s.depth.at(x, y) = d_far;
  }
  std::mt19937 rng(20261214u ^ static_cast<unsigned>(width));
  const int specks = width * height * 15 / 1000;
  for (int n = 0; n < specks; ++n) {
    const int x = static_cast<int>(uniform(rng, 0, width));
    const int y = static_cast<int>(uniform(rng, 0, height));
    const int sw = 1 + static_cast<int>(uniform(rng, 0, 3));
    const int sh = 1 + static_cast<int>(uniform(rng, 0, 3));
    for (int yy = y; yy < std::min(height, y + sh); ++yy) {
      for (int xx = x; xx < std::min(width, x + sw); ++xx) s.depth.at(xx, yy) = DepthImage::kInvalid;
    }
  }
  s.free_ray = heli_query(0.5 * (gx0 + gx1 - 1), 0.5 * (gy0 + gy1 - 1));
  s.blocked_ray = heli_query(gx0 + 0.05 * width, 0.5 * (gy0 + gy1 - 1));
  // The rays' own pixels are made valid so that the outcome does not hinge on a speck.
  for (const CorridorQuery* q : {&s.free_ray, &s.blocked_ray}) {
    s.depth.at(detail::ray_pixel_index(q->x_px), detail::ray_pixel_index(q->y_px)) = d_far;
  }
  return cache.emplace(std::make_pair(width, height), std::move(s)).first->second;
}

/// (b) "field of poles": the camera 5 m above flat ground, looking horizontally. Sky (d = 0) in
/// the upper half, the ground plane in the lower half (δ = b·(y − cy)/5 m, growing towards the
/// bottom rows), and 20 vertical poles 12 m tall and 0.3 m thick (f·0.3/Z px, at least 1 px) at
/// 10–60 m, drawn nearest last. The world is the same at every size. Poles nearer than 35 m keep
/// 3 m clear of the straight-ahead lane. Free ray: straight ahead (cx, cy); it meets a pole
/// beyond τ. Blocked ray: the centre of a pole at 15 m, 4 m to the left (a pole at 11 m is in its
/// corridor too).
inline const Scene& poles_scene(int width, int height) {
  static std::map<std::pair<int, int>, Scene> cache;
  auto it = cache.find({width, height});
  if (it != cache.end()) return it->second;
  constexpr double kCameraHeightM = 5.0, kPoleHeightM = 12.0, kPoleWidthM = 0.3;
  struct Pole {
    double x_m, z_m;
  };
  std::vector<Pole> poles{{-4.0, 15.0}};
  std::mt19937 rng(4242u);
  const double tan_half = std::tan(0.5 * kPaperFovRad);
  while (poles.size() < 20) {
    const double z = uniform(rng, 10.0, 60.0);
    const double x = uniform(rng, -0.95, 0.95) * z * tan_half;
    if (z < 35.0 && std::abs(x) < 3.0) continue;  // keep the lane clear
    poles.push_back({x, z});
  }
  std::sort(poles.begin(), poles.end(), [](const Pole& a, const Pole& b) { return a.z_m > b.z_m; });

  Scene s;
  s.name = "poles";
  s.geometry = paper_rig(width, height);
  const StereoGeometry& g = s.geometry;
  s.depth = DepthImage(width, height, DepthImage::kInfinity);
  for (int y = height / 2; y < height; ++y) {
    const double disparity = std::max(0.0, g.baseline_m * (y - g.cy_px) / kCameraHeightM);
    const auto d = static_cast<std::int16_t>(std::lround(DepthImage::kSubpixel * disparity));
    std::int16_t* row = s.depth.row(y);
    std::fill(row, row + width, d);
  }
  for (const Pole& p : poles) {
    const std::int16_t d = raw_d_of_depth(g, p.z_m);
    const double u = g.focal_px * p.x_m / p.z_m + g.cx_px;
    const double half_px = 0.5 * std::max(1.0, g.focal_px * kPoleWidthM / p.z_m);
    const int x0 = std::max(0, static_cast<int>(std::lround(u - half_px)));
    const int x1 = std::min(width - 1, std::max(x0, static_cast<int>(std::lround(u + half_px)) - 1));
    const int y0 =
        std::max(0, static_cast<int>(std::lround(g.cy_px - g.focal_px * (kPoleHeightM - kCameraHeightM) / p.z_m)));
    const int y1 = std::min(height - 1, static_cast<int>(std::lround(g.cy_px + g.focal_px * kCameraHeightM / p.z_m)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) s.depth.at(x, y) = std::max(s.depth.at(x, y), d);
    }
  }
  s.free_ray = heli_query(g.cx_px, g.cy_px);
  s.blocked_ray = heli_query(g.focal_px * -4.0 / 15.0 + g.cx_px, g.cy_px);
  return cache.emplace(std::make_pair(width, height), std::move(s)).first->second;
}

/// Indoor corridor parameters for the Middlebury scene (2–5 m away): τ = 3 m, r = 0.1 m.
inline constexpr double kIndoorRadiusM = 0.1;
inline constexpr double kIndoorDecisionM = 3.0;

/// Fractions of the image size of the Middlebury scene's rays, chosen by hand from its brute-force
/// map at all three sizes: free sees the far wall above the motorcycle, blocked hits the bike.
inline constexpr double kMixedFreeRay[2] = {0.35, 0.06};
inline constexpr double kMixedBlockedRay[2] = {0.50, 0.55};

/// (c) "mixed": the motorcycle's SGBM output after remove_specks (library defaults), with the
/// Middlebury calibration scaled to the size.
inline const Scene& mixed_scene(int width, int height) {
  static std::map<std::pair<int, int>, Scene> cache;
  auto it = cache.find({width, height});
  if (it != cache.end()) return it->second;
  Scene s;
  s.name = "middlebury";
  s.depth = motorcycle_sgbm(width, height).clone();
  s.geometry = motorcycle_geometry(width, height);
  remove_specks(s.depth, SpeckFilterConfig{}, s.geometry);
  auto indoor = [&](const double(&frac)[2]) {
    return CorridorQuery{frac[0] * width - 0.5, frac[1] * height - 0.5, kIndoorRadiusM, kIndoorDecisionM};
  };
  s.free_ray = indoor(kMixedFreeRay);
  s.blocked_ray = indoor(kMixedBlockedRay);
  return cache.emplace(std::make_pair(width, height), std::move(s)).first->second;
}

// ---- main ------------------------------------------------------------------------------------

/// Registers a benchmark by name (size and variant in the name, e.g.
/// "remove_specks/8-connected/640x480") with extra arguments for `fn`, reported in microseconds.
template <class Fn, class... Args>
benchmark::internal::Benchmark* add_benchmark(const std::string& name, Fn&& fn, Args&&... args) {
  return benchmark::RegisterBenchmark(name.c_str(), std::forward<Fn>(fn), std::forward<Args>(args)...)
      ->Unit(benchmark::kMicrosecond);
}

/// The main() of every benchmark binary; `register_all` calls add_benchmark.
inline int run_benchmarks(int argc, char** argv, void (*register_all)()) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace depthavoid::bench
