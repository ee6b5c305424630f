#pragma once
// Corridor decisions measured against ground truth (docs/evaluate.md).
//
// On a grid of ray pixels a reference made from ground-truth disparity alone says, for each ray,
// whether its corridor is blocked and whether it is free and observable; the library's answer is
// that of the avoider itself (ObstacleAvoider::process on the frame, then test_corridor of
// avoider.query_for(x, y) on avoider.pyramid()), so that the cleaning (specks, sky, the matcher's
// blind columns), the path widening of r and the frame's τ are the avoider's.
//
// The reference, by brute force over the ground-truth pixels (none of the pyramid code):
//  * a pixel (x, y) with ground-truth disparity δ > 0 is the point P = Z·(x − cx, y − cy, f)/f
//    at depth Z = b·f/(δ + doffs) (eq. 3, 9); +inf, NaN, 0 and negative values are no ground truth;
//  * blocked: some P with 0 < Z ≤ τ lies in the cylinder of radius r around the ray,
//    |P × u| ≤ r, u the unit direction of the ray pixel;
//  * observable: on every depth slice of corridor_slices(z_near, τ) the cross-section (the integer
//    pixel positions whose point at that depth is within r of the ray) lies entirely in the image,
//    and the ground truth measures at least min_measured_fraction of its positions;
//  * free and observable: observable and not blocked.
// r, τ and z_near are those of the avoider's configuration (AvoiderConfig::corridor) with the
// evaluation's overrides. The library may test a ray with a wider r or a larger τ (the path offset
// and the stopping distance at the frame's velocity); at rest they are the same.
//
// Per model the rays fall into six outcomes (RayOutcome): free where the reference is free and
// observable, false free (free, reference blocked), free where the reference cannot tell, missed
// (reference free and observable, library not free), blocked in both, and not free where the
// reference cannot tell. Recall = free ∩ reference free-observable / reference free-observable.
//
// Besides the corridors, the depth images themselves against the ground truth (DepthQuality): the
// frame's raw depth and the cleaned one the avoider used (after speck removal, sky detection and
// the blind columns): density, bad pixels (|δ − δ_gt| > 1 px) and the pixels the sky rule set,
// false sky where the ground truth measures more than 1 px of disparity.

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// What an evaluation measures and with which corridor.
struct EvaluationConfig {
  /// px: the ray pixels are x = step/2 + i·step, y = step/2 + j·step inside the image.
  int ray_step_px = 16;
  /// 0–1: the share of every slice's cross-section that the ground truth must measure for the
  /// corridor to be observable.
  double min_measured_fraction = 0.9;
  /// τ (m) in place of the avoider's configured one (for the reference and the library).
  std::optional<double> decision_distance_m;
  /// r (m) in place of the avoider's configured one.
  std::optional<double> radius_m;
  /// The corridor models the library is run in, each once (one avoider per model).
  std::vector<CorridorModel> models = {CorridorModel::kSafe, CorridorModel::kPaper};

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// The reference's answer for one ray.
struct GroundTruthCorridor {
  bool blocked = false;  ///< a ground-truth point at 0 < Z ≤ τ lies within r of the ray
  /// When blocked: the depth Z (m) of the nearest such point and its pixel; +inf and (−1, −1) otherwise.
  double obstacle_distance_m = std::numeric_limits<double>::infinity();
  int obstacle_x_px = -1, obstacle_y_px = -1;
  bool leaves_image = false;  ///< the z_near cross-section has a pixel position outside the image
  /// The smallest measured share over the slices (0 when the cross-section leaves the image: the
  /// farther slices are then not counted).
  double measured_fraction = 0.0;
  bool observable = false;  ///< !leaves_image and measured_fraction ≥ min_measured_fraction

  bool free_observable() const { return !blocked && observable; }
};

/// Ground-truth disparity prepared for the reference: its points sorted by depth, and per row
/// the running count of measured pixels. Immutable after construction: test() may run on several
/// threads at once.
class GroundTruthCorridors {
 public:
  /// `disparity_px`: CV_32FC1 or CV_64FC1 of the geometry's size, the left image's disparity in
  /// px. Throws Error for another type or size or an invalid geometry.
  GroundTruthCorridors(const cv::Mat& disparity_px, const StereoGeometry& geometry);

  /// The reference for the ray of pixel (x, y) with radius r (m, > 0), τ (m) and the depth slices
  /// of (z_near, τ): `slices` (CorridorSlices(z_near, τ)).
  GroundTruthCorridor test(double x_px, double y_px, double radius_m, const CorridorSlices& slices,
                           double min_measured_fraction) const;

  int measured_pixels() const { return static_cast<int>(points_.size()); }
  const StereoGeometry& geometry() const { return geometry_; }

 private:
  struct Point {
    double x, y, z;  // m, camera frame
    std::int32_t px, py;
  };
  StereoGeometry geometry_;
  std::vector<Point> points_;             // by depth, nearest first
  std::vector<std::int32_t> row_counts_;  // (w + 1) per row: measured pixels left of x
};

/// Where a ray of one model ended up (see the header comment).
enum class RayOutcome {
  kFree,             ///< library free; reference free and observable
  kFalseFree,        ///< library free; reference blocked
  kFreeUnjudged,     ///< library free; reference neither blocked nor observable
  kMissed,           ///< library not free; reference free and observable
  kBlocked,          ///< library not free; reference blocked
  kNotFreeUnjudged,  ///< library not free; reference neither blocked nor observable
};
constexpr int kRayOutcomeCount = 6;
const char* to_string(RayOutcome outcome);

/// The library's answer against the reference's.
RayOutcome classify(const GroundTruthCorridor& truth, bool library_free);

/// Why a ray was missed or falsely free, from the avoider's cleaned depth image.
enum class RayCause {
  kNone,  ///< free, blocked in both, or unjudged
  // Missed:
  kObstacle,       ///< the library found an obstacle at or nearer than τ (a depth error, or r / τ wider)
  kNoEvidence,     ///< paper model: the ray pixel is invalid and no obstacle was found
  kLeavesImage,    ///< safe model: the z_near cross-section may leave the image (the library's r is
                   ///< wider, or its bounding box reaches a position outside)
  kBlindColumns,   ///< safe model: a slice is unseen, mostly on the matcher's blind columns
  kInvalid,        ///< safe model: ... mostly on pixels invalid in the frame's depth image (no match)
  kSpecks,         ///< safe model: ... mostly on pixels speck removal set invalid
  kNoPositions,    ///< safe model: a slice's cross-section holds no pixel position (not observed)
  kCoverageBound,  ///< safe model: every slice is seen by exact count; the pyramid's bound was over
  // False free (at the pixel of the reference's nearest obstacle in the corridor):
  kSky,      ///< the cleaned depth holds sky there
  kFarther,  ///< it holds a disparity: of a depth beyond τ, or outside the model's cross-section (eq. 10)
  // kBlindColumns, kInvalid, kSpecks: it is invalid there, for that reason.
};
constexpr int kRayCauseCount = 10;
const char* to_string(RayCause cause);

/// One ray of one model: the library's test and its outcome.
struct LibraryCorridor {
  bool free = false;
  double obstacle_distance_m = std::numeric_limits<double>::infinity();  ///< CorridorResult's
  bool seen = true;                                                      ///< CorridorResult's
  double unseen_fraction = 0.0;                                          ///< CorridorResult's (a bound)
  double radius_m = 0.0;             ///< r of the avoider's query (widened by the path offset)
  double decision_distance_m = 0.0;  ///< τ of the avoider's query
  RayOutcome outcome = RayOutcome::kNotFreeUnjudged;
  RayCause cause = RayCause::kNone;
  /// Missed for lack of observation (safe model): the first slice (0: z_near) whose exact unseen
  /// share is over the bound, −1 otherwise.
  int unseen_slice = -1;
};

/// The rays of one model, counted.
struct CorridorCounts {
  int rays = 0;
  int truth_blocked = 0;                                  ///< reference blocked
  int truth_free_observable = 0;                          ///< reference free and observable
  std::array<int, kRayOutcomeCount> outcomes{};           ///< by RayOutcome
  std::array<int, kRayCauseCount> missed_by_cause{};      ///< the missed rays by RayCause
  std::array<int, kRayCauseCount> false_free_by_cause{};  ///< the falsely free rays by RayCause
  int missed_unseen_near = 0;                             ///< missed for lack of observation on the z_near slice

  int count(RayOutcome o) const { return outcomes[static_cast<size_t>(o)]; }
  int missed(RayCause c) const { return missed_by_cause[static_cast<size_t>(c)]; }
  int false_free(RayCause c) const { return false_free_by_cause[static_cast<size_t>(c)]; }
  int library_free() const {
    return count(RayOutcome::kFree) + count(RayOutcome::kFalseFree) + count(RayOutcome::kFreeUnjudged);
  }
  int false_free() const { return count(RayOutcome::kFalseFree); }
  /// free ∩ reference free-observable / reference free-observable; NaN when there is none.
  double recall() const {
    return truth_free_observable > 0 ? static_cast<double>(count(RayOutcome::kFree)) / truth_free_observable
                                     : std::numeric_limits<double>::quiet_NaN();
  }
  /// Counts one ray: its outcome is classify(truth, library.free), its cause library.cause.
  void add(const GroundTruthCorridor& truth, const LibraryCorridor& library);
  CorridorCounts& operator+=(const CorridorCounts& other);
};

/// One ray pixel and its reference.
struct EvaluatedRay {
  int x_px = 0, y_px = 0;
  GroundTruthCorridor truth;
};

/// A depth image against the ground truth, over the pixels with ground truth (δ_gt > 0, finite).
struct DepthQuality {
  static constexpr double kBadDisparityPx = 1.0;  ///< px: a pixel is bad when |δ − δ_gt| > this
  /// px: a pixel the sky rule set is false sky when δ_gt > this (1 px is b·f m away: 390 m for
  /// KITTI, 33 m for ETH3D's cameras; a finite, measurable distance, not the sky's)
  static constexpr double kFalseSkyDisparityPx = 1.0;
  long ground_truth = 0;         ///< pixels with ground truth
  long valid = 0;                ///< of those, with a disparity in the depth image (d > 0)
  long bad = 0;                  ///< of those valid, |δ − δ_gt| > kBadDisparityPx
  long sky = 0;                  ///< pixels the sky rule set (invalid in the frame's depth, 0 in this one), anywhere
  long sky_on_ground_truth = 0;  ///< of those, with ground truth
  long false_sky = 0;            ///< of those, δ_gt > kFalseSkyDisparityPx

  /// valid / ground_truth (NaN without ground truth).
  double density() const { return ratio(valid); }
  /// bad / ground_truth: the share of the ground truth that the depth image gets wrong (NaN without).
  double bad_rate() const { return ratio(bad); }

 private:
  double ratio(long n) const {
    return ground_truth > 0 ? static_cast<double>(n) / static_cast<double>(ground_truth)
                            : std::numeric_limits<double>::quiet_NaN();
  }
};

/// `depth` against `ground_truth_px` (CV_32FC1 or CV_64FC1 disparity of the same size; +inf, NaN,
/// 0 and negative are no ground truth); `raw` is the frame's depth before cleaning, which tells
/// the pixels the sky rule set (pass `depth` itself for the raw image: no sky). Throws Error for
/// mismatched sizes or types.
DepthQuality depth_quality(const DepthImage& raw, const DepthImage& depth, const cv::Mat& ground_truth_px);

/// One model's run over all rays.
struct ModelEvaluation {
  CorridorModel model = CorridorModel::kSafe;
  std::vector<LibraryCorridor> rays;  ///< aligned with PairEvaluation::rays
  CorridorCounts counts;
  int specks_removed = 0;  ///< Decision::counts of the avoider's frame
  int sky_pixels = 0;
  DepthQuality cleaned_depth;  ///< the avoider's cleaned depth image (filtered_depth()) against the ground truth
};

/// An evaluation of one frame.
struct PairEvaluation {
  /// The reference's corridor: r, τ and z_near (AvoiderConfig::corridor with the overrides;
  /// its model is the first evaluated).
  CorridorConfig rule;
  int width = 0, height = 0;  ///< px, the image's
  int ray_step_px = 0;
  double min_measured_fraction = 0.0;
  int ground_truth_pixels = 0;  ///< pixels with ground truth
  DepthQuality raw_depth;       ///< the frame's depth image against the ground truth (before cleaning)
  /// px: the columns at the left / right border without a valid pixel in the frame's depth image
  /// or in the avoider's cleaned one (the matcher's blind band).
  int blind_left_columns = 0, blind_right_columns = 0;
  std::vector<EvaluatedRay> rays;
  std::vector<ModelEvaluation> models;  ///< in EvaluationConfig::models' order
};

/// Called with the work done and the total (reference rays, then library rays of each model).
using EvaluationProgress = std::function<void(long done, long total)>;

/// Evaluates the avoider's corridor decisions on `frame` (its left image and depth image; its
/// velocity and attitude as process() takes them) against `ground_truth_px`, the left image's
/// ground-truth disparity (CV_32FC1 or CV_64FC1, the geometry's size). Runs one ObstacleAvoider
/// per model of `evaluation` with `config` and the overrides, one frame each (the near-field
/// memory of earlier frames plays no part). The reference's rays run on OpenCV's thread pool.
/// Throws Error for mismatched sizes, a bad type or an invalid config.
PairEvaluation evaluate_corridors(const StereoGeometry& geometry, const AvoiderConfig& config, const Frame& frame,
                                  const cv::Mat& ground_truth_px, const EvaluationConfig& evaluation = {},
                                  const EvaluationProgress& progress = {});

}  // namespace depthavoid
