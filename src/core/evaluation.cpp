// Corridor decisions measured against ground truth (evaluation.hpp).

#include "depthavoid/core/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <mutex>
#include <tuple>
#include <utility>

#include <Eigen/Core>

#include "depthavoid/core/error.hpp"

namespace depthavoid {
namespace {

/// The only place of the evaluation that names AvoiderConfig's fields: the avoider's config for
/// one model with the evaluation's overrides of τ and r (the target distance, which must not
/// exceed τ and changes no corridor, capped at the new τ). The rest reads them through corridor.
AvoiderConfig model_config(AvoiderConfig config, CorridorModel model, const EvaluationConfig& evaluation) {
  config.corridor.model = model;
  if (evaluation.decision_distance_m) {
    config.corridor.decision_distance_m = *evaluation.decision_distance_m;
    config.selection.target_distance_m =
        std::min(config.selection.target_distance_m, config.corridor.decision_distance_m);
  }
  if (evaluation.radius_m) config.corridor.radius_m = *evaluation.radius_m;
  return config;
}

/// The cross-section of the cylinder of radius r around the ray of pixel (xp, yp) at depth Z: the
/// integer pixel positions (x, y) whose point P = (Z/f)·a, a = (x − cx, y − cy, f), is within r
/// of the ray's line, |P × u| ≤ r, i.e. |a × u|² ≤ (r·f/Z)².
class CrossSection {
 public:
  CrossSection(const StereoGeometry& g, double xp, double yp, double radius_m)
      : g_(g), yp_(yp), r_(radius_m), u_(Eigen::Vector3d(xp - g.cx_px, yp - g.cy_px, g.focal_px).normalized()) {}

  /// |a × u|² of position (x, y).
  double distance2(double x, double y) const {
    const double X = x - g_.cx_px, Y = y - g_.cy_px, f = g_.focal_px;
    const double c0 = Y * u_.z() - f * u_.y(), c1 = f * u_.x() - X * u_.z(), c2 = X * u_.y() - Y * u_.x();
    return c0 * c0 + c1 * c1 + c2 * c2;
  }

  /// Calls row(y, x0, x1) for each row y with positions x0..x1 (x0 ≤ x1; any integers, in the
  /// image or not), top to bottom, until it returns false.
  template <typename RowFn>
  void for_each_row(double depth_m, RowFn&& row) const {
    const double f = g_.focal_px;
    const double s = (r_ * f / depth_m) * (r_ * f / depth_m);
    // The plane Z = const cuts the cylinder in an ellipse of semi-axes r and r/u_z: in the image
    // (f/Z px per m) it lies within f·r/(Z·u_z) px of the ray pixel.
    const double reach = f * r_ / (depth_m * u_.z()) + 2.0;
    if (!(reach < 1048576.0)) detail::fail("evaluation: a cross-section of ", reach, " px is too large to enumerate");
    const double ux = u_.x(), uy = u_.y(), uz = u_.z();
    const double a = 1.0 - ux * ux;  // > 0: u_z > 0
    auto inside = [&](long x, long y) { return distance2(static_cast<double>(x), static_cast<double>(y)) <= s; };
    const long y0 = static_cast<long>(std::floor(yp_ - reach)), y1 = static_cast<long>(std::ceil(yp_ + reach));
    for (long y = y0; y <= y1; ++y) {
      // On row Y, |a × u|² = a·X² − 2·b·X + c with b = u_x·(Y·u_y + f·u_z), c = Y² + f² − (Y·u_y + f·u_z)²:
      // the interval between the roots, settled by the exact test at its ends.
      const double Y = static_cast<double>(y) - g_.cy_px;
      const double k = Y * uy + f * uz;
      const double b = ux * k, c = Y * Y + f * f - k * k;
      const double disc = b * b - a * (c - s);
      const double centre = g_.cx_px + b / a;
      long lo, hi;
      if (disc >= 0) {
        const double root = std::sqrt(disc) / a;
        lo = static_cast<long>(std::ceil(centre - root));
        hi = static_cast<long>(std::floor(centre + root));
      } else {
        lo = hi = static_cast<long>(std::lround(centre));
      }
      if (lo > hi) lo = hi = static_cast<long>(std::lround(centre));
      while (inside(lo - 1, y)) --lo;
      while (lo <= hi && !inside(lo, y)) ++lo;
      if (lo > hi) continue;
      while (inside(hi + 1, y)) ++hi;
      while (!inside(hi, y)) --hi;
      if (!row(y, lo, hi)) return;
    }
  }

  const Eigen::Vector3d& direction() const { return u_; }

 private:
  const StereoGeometry& g_;
  double yp_, r_;
  Eigen::Vector3d u_;
};

/// Per-row running counts of a mask: count(y, x0, x1) is the number of set pixels in row y,
/// columns x0..x1 (clipped to the image).
class RowCounts {
 public:
  RowCounts() = default;
  template <typename Pred>
  RowCounts(int width, int height, Pred&& set) : width_(width), counts_(static_cast<size_t>(width + 1) * height, 0) {
    for (int y = 0; y < height; ++y) {
      std::int32_t* c = &counts_[static_cast<size_t>(y) * (width + 1)];
      for (int x = 0; x < width; ++x) c[x + 1] = c[x] + (set(x, y) ? 1 : 0);
    }
  }
  long count(long y, long x0, long x1) const {
    x0 = std::max(x0, 0L);
    x1 = std::min(x1, static_cast<long>(width_) - 1);
    if (x0 > x1) return 0;
    const std::int32_t* c = &counts_[static_cast<size_t>(y) * (width_ + 1)];
    return c[x1 + 1] - c[x0];
  }

 private:
  int width_ = 0;
  std::vector<std::int32_t> counts_;
};

/// Why the cleaned depth image leaves a corridor unseen: per slice, the positions of the
/// cross-section outside the image, and those on pixels invalid after cleaning, by cause: on the
/// blind columns, invalid in the frame's depth image too (the matcher found no match), or removed
/// as specks (valid in the frame's depth image).
class UnseenBreakdown {
 public:
  UnseenBreakdown(const DepthImage& raw, const DepthImage& cleaned)
      : width_(cleaned.width()), height_(cleaned.height()) {
    // A blind column has no valid pixel in the matcher's depth image (the sky rule may have
    // turned some of them into sky since) or none in the cleaned one (the avoider's band).
    auto blind = [&](int x) {
      bool raw_valid = false, cleaned_valid = false;
      for (int y = 0; y < height_; ++y) {
        raw_valid = raw_valid || raw.at(x, y) >= 0;
        cleaned_valid = cleaned_valid || cleaned.at(x, y) >= 0;
      }
      return !raw_valid || !cleaned_valid;
    };
    while (left_ < width_ && blind(left_)) ++left_;
    while (right_ < width_ - left_ && blind(width_ - 1 - right_)) ++right_;
    auto in_band = [&](int x) { return x < left_ || x >= width_ - right_; };
    blind_ = RowCounts(width_, height_, [&](int x, int y) { return in_band(x) && cleaned.at(x, y) < 0; });
    invalid_ = RowCounts(width_, height_,
                         [&](int x, int y) { return !in_band(x) && cleaned.at(x, y) < 0 && raw.at(x, y) < 0; });
    specks_ = RowCounts(width_, height_,
                        [&](int x, int y) { return !in_band(x) && cleaned.at(x, y) < 0 && raw.at(x, y) >= 0; });
  }

  int left() const { return left_; }
  int right() const { return right_; }
  bool in_band(int x) const { return x < left_ || x >= width_ - right_; }

  struct Slice {
    long positions = 0, outside = 0, blind = 0, invalid = 0, specks = 0;
    long unseen() const { return outside + blind + invalid + specks; }
  };

  Slice count(const CrossSection& section, double depth_m) const {
    Slice s;
    section.for_each_row(depth_m, [&](long y, long x0, long x1) {
      const long n = x1 - x0 + 1;
      s.positions += n;
      if (y < 0 || y >= height_) {
        s.outside += n;
        return true;
      }
      const long c0 = std::max(x0, 0L), c1 = std::min(x1, static_cast<long>(width_) - 1);
      s.outside += n - std::max(0L, c1 - c0 + 1);
      if (c0 > c1) return true;
      s.blind += blind_.count(y, c0, c1);
      s.invalid += invalid_.count(y, c0, c1);
      s.specks += specks_.count(y, c0, c1);
      return true;
    });
    return s;
  }

 private:
  int width_, height_;
  int left_ = 0, right_ = 0;
  RowCounts blind_, invalid_, specks_;  // the unseen (invalid after cleaning) pixels, by cause
};

/// The cause of a missed ray (safe model, not seen) by exact count on the query's slices, and
/// the first slice over the bound.
std::pair<RayCause, int> unseen_cause(const UnseenBreakdown& breakdown, const StereoGeometry& g,
                                      const CorridorConfig& rule, const CorridorQuery& q,
                                      const CorridorSlices& slices) {
  const CrossSection section(g, q.x_px, q.y_px, q.radius_m);
  for (int k = 0; k < slices.count; ++k) {
    const UnseenBreakdown::Slice s = breakdown.count(section, slices.depths[static_cast<size_t>(k)]);
    if (k == 0 && s.outside > 0 && !rule.allow_outside_image) return {RayCause::kLeavesImage, 0};
    if (s.positions == 0) return {RayCause::kNoPositions, k};
    if (static_cast<double>(s.unseen()) <= rule.max_unseen_fraction * static_cast<double>(s.positions)) continue;
    RayCause cause = RayCause::kBlindColumns;
    long most = s.blind;
    if (s.invalid > most) cause = RayCause::kInvalid, most = s.invalid;
    if (s.specks > most) cause = RayCause::kSpecks, most = s.specks;
    if (s.outside > most) cause = RayCause::kLeavesImage;
    return {cause, k};
  }
  return {RayCause::kCoverageBound, -1};
}

/// What the cleaned depth image holds at the reference's nearest obstacle of a falsely free ray.
RayCause false_free_cause(const UnseenBreakdown& breakdown, const DepthImage& raw, const DepthImage& cleaned,
                          const GroundTruthCorridor& truth) {
  const int x = truth.obstacle_x_px, y = truth.obstacle_y_px;
  const std::int16_t d = cleaned.at(x, y);
  if (d < 0)
    return breakdown.in_band(x) ? RayCause::kBlindColumns : raw.at(x, y) < 0 ? RayCause::kInvalid : RayCause::kSpecks;
  return d == 0 ? RayCause::kSky : RayCause::kFarther;
}

}  // namespace

// ---- EvaluationConfig --------------------------------------------------------------------------

void EvaluationConfig::validate() const {
  detail::require_in_range("EvaluationConfig.ray_step_px", ray_step_px, 1, 4096, " px");
  detail::require_in_range("EvaluationConfig.min_measured_fraction", min_measured_fraction, 0.0, 1.0);
  if (decision_distance_m && (!(*decision_distance_m > 0) || !std::isfinite(*decision_distance_m))) {
    detail::fail("EvaluationConfig.decision_distance_m = ", *decision_distance_m, " must be finite and > 0 m");
  }
  if (radius_m && (!(*radius_m > 0) || !std::isfinite(*radius_m))) {
    detail::fail("EvaluationConfig.radius_m = ", *radius_m, " must be finite and > 0 m");
  }
  if (models.empty()) detail::fail("EvaluationConfig.models is empty");
  for (size_t i = 0; i < models.size(); ++i) {
    if (models[i] != CorridorModel::kSafe && models[i] != CorridorModel::kPaper) {
      detail::fail("EvaluationConfig.models[", i, "] = ", static_cast<int>(models[i]), " is not a CorridorModel");
    }
    for (size_t k = 0; k < i; ++k) {
      if (models[k] == models[i]) detail::fail("EvaluationConfig.models lists ", to_string(models[i]), " twice");
    }
  }
}

// ---- the reference -----------------------------------------------------------------------------

GroundTruthCorridors::GroundTruthCorridors(const cv::Mat& disparity_px, const StereoGeometry& geometry)
    : geometry_(geometry) {
  geometry.validate();
  if (disparity_px.empty() || disparity_px.channels() != 1 ||
      (disparity_px.depth() != CV_32F && disparity_px.depth() != CV_64F)) {
    detail::fail("evaluation: the ground truth must be a non-empty CV_32FC1 or CV_64FC1 disparity image (type ",
                 disparity_px.type(), ")");
  }
  if (disparity_px.cols != geometry.width || disparity_px.rows != geometry.height) {
    detail::fail("evaluation: the ground truth is ", disparity_px.cols, "x", disparity_px.rows, " but the image is ",
                 geometry.width, "x", geometry.height);
  }
  cv::Mat gt;
  disparity_px.convertTo(gt, CV_64F);
  const double f = geometry.focal_px;
  auto measured_depth = [&](int x, int y) {
    const double d = gt.at<double>(y, x);
    if (!std::isfinite(d) || !(d > 0)) return 0.0;
    const double z = geometry.depth_from_disparity(d);  // eq. 3
    return std::isfinite(z) && z > 0 ? z : 0.0;
  };
  for (int y = 0; y < gt.rows; ++y) {
    for (int x = 0; x < gt.cols; ++x) {
      const double z = measured_depth(x, y);
      if (z > 0) points_.push_back({z * (x - geometry.cx_px) / f, z * (y - geometry.cy_px) / f, z, x, y});  // eq. 9
    }
  }
  std::stable_sort(points_.begin(), points_.end(), [](const Point& a, const Point& b) { return a.z < b.z; });
  row_counts_.assign(static_cast<size_t>(gt.cols + 1) * gt.rows, 0);
  for (int y = 0; y < gt.rows; ++y) {
    std::int32_t* c = &row_counts_[static_cast<size_t>(y) * (gt.cols + 1)];
    for (int x = 0; x < gt.cols; ++x) c[x + 1] = c[x] + (measured_depth(x, y) > 0 ? 1 : 0);
  }
}

GroundTruthCorridor GroundTruthCorridors::test(double x_px, double y_px, double radius_m, const CorridorSlices& slices,
                                               double min_measured_fraction) const {
  if (!(radius_m > 0) || !std::isfinite(radius_m)) {
    detail::fail("evaluation: the radius ", radius_m, " m must be finite and > 0");
  }
  if (slices.count < 1) detail::fail("evaluation: the depth slices have not been computed");
  const CrossSection section(geometry_, x_px, y_px, radius_m);
  const Eigen::Vector3d& u = section.direction();
  GroundTruthCorridor t;
  // Blocked: every point at 0 < Z ≤ τ, nearest first; the first inside the cylinder is the nearest.
  const double tau = slices.decision_distance_m, r2 = radius_m * radius_m;
  for (const Point& p : points_) {
    if (p.z > tau) break;
    const double c0 = p.y * u.z() - p.z * u.y(), c1 = p.z * u.x() - p.x * u.z(), c2 = p.x * u.y() - p.y * u.x();
    if (c0 * c0 + c1 * c1 + c2 * c2 <= r2) {  // |P × u|² ≤ r²
      t.blocked = true;
      t.obstacle_distance_m = p.z;
      t.obstacle_x_px = p.px;
      t.obstacle_y_px = p.py;
      break;
    }
  }
  // Observable: every slice inside the image and measured at min_measured_fraction of its positions.
  const long w = geometry_.width, h = geometry_.height;
  t.measured_fraction = 1.0;
  for (int k = 0; k < slices.count && !t.leaves_image; ++k) {
    long positions = 0, measured = 0;
    section.for_each_row(slices.depths[static_cast<size_t>(k)], [&](long y, long x0, long x1) {
      if (y < 0 || y >= h || x0 < 0 || x1 >= w) {
        t.leaves_image = true;
        return false;
      }
      positions += x1 - x0 + 1;
      const std::int32_t* c = &row_counts_[static_cast<size_t>(y) * static_cast<size_t>(w + 1)];
      measured += c[x1 + 1] - c[x0];
      return true;
    });
    const double share = positions > 0 ? static_cast<double>(measured) / static_cast<double>(positions) : 0.0;
    t.measured_fraction = t.leaves_image ? 0.0 : std::min(t.measured_fraction, share);
  }
  t.observable = !t.leaves_image && t.measured_fraction >= min_measured_fraction;
  return t;
}

// ---- outcomes and counts -----------------------------------------------------------------------

const char* to_string(RayOutcome outcome) {
  switch (outcome) {
    case RayOutcome::kFree: return "free";
    case RayOutcome::kFalseFree: return "false_free";
    case RayOutcome::kFreeUnjudged: return "free_unjudged";
    case RayOutcome::kMissed: return "missed";
    case RayOutcome::kBlocked: return "blocked";
    case RayOutcome::kNotFreeUnjudged: return "not_free_unjudged";
  }
  return "?";
}

const char* to_string(RayCause cause) {
  switch (cause) {
    case RayCause::kNone: return "none";
    case RayCause::kObstacle: return "obstacle";
    case RayCause::kNoEvidence: return "no_evidence";
    case RayCause::kLeavesImage: return "leaves_image";
    case RayCause::kBlindColumns: return "blind_columns";
    case RayCause::kInvalid: return "invalid";
    case RayCause::kSpecks: return "specks";
    case RayCause::kNoPositions: return "no_positions";
    case RayCause::kCoverageBound: return "coverage_bound";
    case RayCause::kSky: return "sky";
    case RayCause::kFarther: return "farther";
  }
  return "?";
}

RayOutcome classify(const GroundTruthCorridor& truth, bool library_free) {
  if (library_free) {
    return truth.blocked ? RayOutcome::kFalseFree : truth.observable ? RayOutcome::kFree : RayOutcome::kFreeUnjudged;
  }
  return truth.blocked ? RayOutcome::kBlocked : truth.observable ? RayOutcome::kMissed : RayOutcome::kNotFreeUnjudged;
}

void CorridorCounts::add(const GroundTruthCorridor& truth, const LibraryCorridor& library) {
  ++rays;
  if (truth.blocked) ++truth_blocked;
  if (truth.free_observable()) ++truth_free_observable;
  const RayOutcome outcome = classify(truth, library.free);
  ++outcomes[static_cast<size_t>(outcome)];
  if (outcome == RayOutcome::kMissed) ++missed_by_cause[static_cast<size_t>(library.cause)];
  if (outcome == RayOutcome::kFalseFree) ++false_free_by_cause[static_cast<size_t>(library.cause)];
  if (outcome == RayOutcome::kMissed && library.unseen_slice == 0) ++missed_unseen_near;
}

CorridorCounts& CorridorCounts::operator+=(const CorridorCounts& other) {
  rays += other.rays;
  truth_blocked += other.truth_blocked;
  truth_free_observable += other.truth_free_observable;
  for (size_t i = 0; i < outcomes.size(); ++i) outcomes[i] += other.outcomes[i];
  for (size_t i = 0; i < missed_by_cause.size(); ++i) {
    missed_by_cause[i] += other.missed_by_cause[i];
    false_free_by_cause[i] += other.false_free_by_cause[i];
  }
  missed_unseen_near += other.missed_unseen_near;
  return *this;
}

// ---- the depth images against the ground truth ------------------------------------------------

DepthQuality depth_quality(const DepthImage& raw, const DepthImage& depth, const cv::Mat& ground_truth_px) {
  DepthImage::check_raw(raw.mat(), "depth_quality: the raw depth");
  DepthImage::check_raw(depth.mat(), "depth_quality: the depth");
  if (ground_truth_px.type() != CV_32FC1 && ground_truth_px.type() != CV_64FC1) {
    detail::fail("depth_quality: the ground truth must be CV_32FC1 or CV_64FC1 disparity");
  }
  if (raw.size() != depth.size() || ground_truth_px.size() != depth.size()) {
    detail::fail("depth_quality: the ground truth is ", ground_truth_px.cols, "x", ground_truth_px.rows,
                 ", the raw depth ", raw.width(), "x", raw.height(), " and the depth ", depth.width(), "x",
                 depth.height(), ": they must be of one size");
  }
  const bool is_float = ground_truth_px.type() == CV_32FC1;
  DepthQuality q;
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* r = raw.row(y);
    const std::int16_t* d = depth.row(y);
    for (int x = 0; x < depth.width(); ++x) {
      const double t =
          is_float ? static_cast<double>(ground_truth_px.at<float>(y, x)) : ground_truth_px.at<double>(y, x);
      const bool has_truth = std::isfinite(t) && t > 0;
      const bool sky = r[x] < 0 && d[x] == DepthImage::kInfinity;
      if (sky) ++q.sky;
      if (!has_truth) continue;
      ++q.ground_truth;
      if (sky) {
        ++q.sky_on_ground_truth;
        if (t > DepthQuality::kFalseSkyDisparityPx) ++q.false_sky;
      }
      if (d[x] > 0) {
        ++q.valid;
        if (std::abs(DepthImage::disparity_px(d[x]) - t) > DepthQuality::kBadDisparityPx) ++q.bad;
      }
    }
  }
  return q;
}

// ---- the evaluation ----------------------------------------------------------------------------

PairEvaluation evaluate_corridors(const StereoGeometry& geometry, const AvoiderConfig& config, const Frame& frame,
                                  const cv::Mat& ground_truth_px, const EvaluationConfig& evaluation,
                                  const EvaluationProgress& progress) {
  evaluation.validate();
  geometry.validate();
  for (const CorridorModel model : evaluation.models) model_config(config, model, evaluation).validate();
  if (frame.depth.empty()) detail::fail("evaluation: the frame has no depth image");
  if (frame.depth.width() != geometry.width || frame.depth.height() != geometry.height) {
    detail::fail("evaluation: the depth image is ", frame.depth.width(), "x", frame.depth.height(),
                 " but the geometry is ", geometry.width, "x", geometry.height);
  }
  PairEvaluation out;
  out.rule = model_config(config, evaluation.models.front(), evaluation).corridor;
  if (!(out.rule.radius_m > 0)) detail::fail("evaluation: the corridor radius must be > 0 m");
  out.width = geometry.width;
  out.height = geometry.height;
  out.ray_step_px = evaluation.ray_step_px;
  out.min_measured_fraction = evaluation.min_measured_fraction;
  const GroundTruthCorridors truth(ground_truth_px, geometry);  // checks the type and size
  out.ground_truth_pixels = truth.measured_pixels();
  out.raw_depth = depth_quality(frame.depth, frame.depth, ground_truth_px);

  const int step = evaluation.ray_step_px;
  for (int y = step / 2; y < geometry.height; y += step) {
    for (int x = step / 2; x < geometry.width; x += step) out.rays.push_back({x, y, {}});
  }
  const long n = static_cast<long>(out.rays.size());
  const long total = n * static_cast<long>(1 + evaluation.models.size());
  long done = 0;
  auto report = [&](long k) {
    done += k;
    if (progress) progress(done, total);
  };

  // The reference, rays in parallel (OpenCV's thread pool), a chunk at a time for the progress.
  {
    const CorridorSlices slices(out.rule.near_distance_m, out.rule.decision_distance_m);
    const long chunk = 256;
    std::exception_ptr failure;
    std::mutex failure_mutex;
    for (long begin = 0; begin < n; begin += chunk) {
      const long end = std::min(n, begin + chunk);
      cv::parallel_for_(cv::Range(static_cast<int>(begin), static_cast<int>(end)), [&](const cv::Range& range) {
        try {
          for (int i = range.start; i < range.end; ++i) {
            EvaluatedRay& ray = out.rays[static_cast<size_t>(i)];
            ray.truth = truth.test(ray.x_px, ray.y_px, out.rule.radius_m, slices, evaluation.min_measured_fraction);
          }
        } catch (...) {  // rethrown below as it was, not as OpenCV's exception of a worker thread
          const std::lock_guard<std::mutex> lock(failure_mutex);
          if (!failure) failure = std::current_exception();
        }
      });
      if (failure) std::rethrow_exception(failure);
      report(end - begin);
    }
  }

  // The library: one avoider per model, as it flies, then test_corridor of its query per ray.
  for (const CorridorModel model : evaluation.models) {
    ObstacleAvoider avoider(geometry, model_config(config, model, evaluation));
    const Decision decision = avoider.process(frame);
    ModelEvaluation m;
    m.model = model;
    m.specks_removed = decision.counts.specks_removed;
    m.sky_pixels = decision.counts.sky_pixels;
    const DepthImage& cleaned = avoider.filtered_depth();
    m.cleaned_depth = depth_quality(frame.depth, cleaned, ground_truth_px);
    const UnseenBreakdown breakdown(frame.depth, cleaned);
    if (out.models.empty()) {
      out.blind_left_columns = breakdown.left();
      out.blind_right_columns = breakdown.right();
    }
    CorridorSlices slices;
    m.rays.reserve(out.rays.size());
    for (const EvaluatedRay& ray : out.rays) {
      const CorridorQuery q = avoider.query_for(ray.x_px, ray.y_px);
      const CorridorConfig& rule = avoider.config().corridor;
      if (rule.model == CorridorModel::kSafe && !slices.matches(rule, q)) {
        slices = CorridorSlices(rule.near_distance_m, q.decision_distance_m);
      }
      const CorridorResult r =
          test_corridor(avoider.pyramid(), geometry, rule, q, slices, [](int, int, int, CellOutcome) {});
      LibraryCorridor lib;
      lib.free = r.free;
      lib.obstacle_distance_m = r.obstacle_distance_m;
      lib.seen = r.seen;
      lib.unseen_fraction = r.unseen_fraction;
      lib.radius_m = q.radius_m;
      lib.decision_distance_m = q.decision_distance_m;
      lib.outcome = classify(ray.truth, r.free);
      if (lib.outcome == RayOutcome::kFalseFree) {
        lib.cause = false_free_cause(breakdown, frame.depth, cleaned, ray.truth);
      } else if (lib.outcome == RayOutcome::kMissed) {
        if (model == CorridorModel::kPaper) {
          lib.cause = r.evidence ? RayCause::kObstacle : RayCause::kNoEvidence;
        } else if (r.seen) {
          lib.cause = RayCause::kObstacle;
        } else {
          std::tie(lib.cause, lib.unseen_slice) = unseen_cause(breakdown, geometry, rule, q, slices);
        }
      }
      m.counts.add(ray.truth, lib);
      m.rays.push_back(lib);
    }
    report(n);
    out.models.push_back(std::move(m));
  }
  return out;
}

}  // namespace depthavoid
