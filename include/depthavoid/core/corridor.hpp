#pragma once
// The flight corridor test (paper §4.2, eq. 9–11, Fig. 8–9), in two models.
//
// The corridor of ray pixel (xp, yp) is the cylinder of radius r around its ray. Pixels with d ≤ 0
// (invalid, sky) are never obstacles; a pixel with δ > 0 at depth Z is an obstacle of the
// corridor when its point lies inside the cross-section at that depth, and the corridor is
// blocked by any obstacle at or nearer than the decision distance τ.
//
// CorridorModel::kPaper is the paper literally: the cross-section is eq. 10's axis-aligned
// ellipse (X − Xp)²/ax² + (Y − Yp)²/ay² ≤ 1 with ax = √(f² + (xp − cx)²)·r/f, ay likewise, and a
// corridor is free when no obstacle is at or nearer than τ AND there is evidence: the ray pixel
// is valid (d ≥ 0) or an obstacle was found inside (§4.2).
//
// CorridorModel::kSafe (the default) asks more — free means seen (docs/algorithm.md):
//  * the cross-section is the cylinder's exact one, |P × u| ≤ r for the point P of a pixel at
//    depth Z and the ray's unit direction u. In pixels it is the rotated ellipse
//        Q(dx, dy) = [dx²(f² + Δy²) + dy²(f² + Δx²) − 2·dx·dy·Δx·Δy] / (N²f²) ≤ (r/Z)²,
//    Δx = xp − cx, Δy = yp − cy, N² = f² + Δx² + Δy²; eq. 10 has the same bounding box but is
//    inscribed in it, so it misses up to 9 % of the radius at the image corners;
//  * the corridor must be observed between a near distance z_near and τ: on each depth slice of
//    corridor_slices() the share of the cross-section's pixel positions that are outside the
//    image or invalid (sky is an observation of "far", so it counts as seen) must not exceed
//    max_unseen_fraction on any slice, and no position may lie outside the image unless allowed.
//
// Both forms divide through by Z²/f² to work in pixels: a quadratic form Q of the offset from
// the ray pixel against the threshold (r/Z)² = (r·(δ + doffs)/(b·f))², an ellipse that grows with
// disparity. A cell of largest disparity D therefore holds no obstacle when its nearest point is
// outside the ellipse of D, and one at exactly D when its farthest point is inside it.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>

#include <Eigen/Core>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// Which corridor rule a test applies (see the header comment).
enum class CorridorModel {
  kSafe,   ///< exact cross-section, free only where observed between z_near and τ (default)
  kPaper,  ///< eq. 10's ellipse and the paper's evidence rule, to reproduce the paper
};

inline const char* to_string(CorridorModel model) { return model == CorridorModel::kPaper ? "paper" : "safe"; }

/// The corridor rule: the parameters that every corridor test of a frame shares, one copy
/// (AvoiderConfig::corridor holds it for the avoider). A
/// single test adds its own values (CorridorQuery): the ray pixel, r widened for that ray and the
/// frame's τ.
struct CorridorConfig {
  /// The largest disparity_sigma_px (px): a matcher that is worse has no depth to fly on.
  static constexpr double kMaxDisparitySigmaPx = 16.0;

  CorridorModel model = CorridorModel::kSafe;
  double radius_m = 1.5;              ///< r (m) as configured: vehicle half-size plus margin
  double decision_distance_m = 30.0;  ///< τ (m) as configured: obstacles at or nearer than this block
  /// z_near (m), safe model: the corridor must be observed from this depth to τ; nearer than
  /// it the vehicle relies on earlier frames. A corridor of radius r fits into the image from
  /// about r / tan(half the vertical field of view) on (docs/tuning.md).
  double near_distance_m = 5.0;
  /// Safe model: the largest share of a depth slice's cross-section that may be unseen
  /// (invalid pixels, or outside the image when that is allowed), in [0, 1].
  double max_unseen_fraction = 0.05;
  /// Safe model: whether the cross-section may leave the image at all (its outside part then
  /// counts as unseen).
  bool allow_outside_image = false;
  /// px, safe model: a measured disparity d stands for the interval d ± σ. Blocked or free is
  /// decided on the near end (the avoider adds σ to every measured disparity before the
  /// pyramid), the target is placed within the far end less r, and the decision reports both
  /// ends. 0: the depth is exact. A matcher's own σ (StereoMatcherConfig::disparity_sigma_px)
  /// comes with with_matcher(). The test functions below read the depth image as given.
  double disparity_sigma_px = 0.0;

  /// Throws Error naming the first field out of range (`what` names the struct in the message).
  void validate(const char* what = "CorridorConfig") const;

  /// The checks of the fields a corridor test reads from the rule (all but r and τ, which the
  /// test takes from its CorridorQuery).
  void validate_rule(const char* what = "CorridorConfig") const {
    if (model != CorridorModel::kSafe && model != CorridorModel::kPaper) {
      detail::fail(what, ".model = ", static_cast<int>(model), " is not a CorridorModel");
    }
    if (!(near_distance_m > 0) || !std::isfinite(near_distance_m)) {
      detail::fail(what, ".near_distance_m = ", near_distance_m, " must be finite and > 0 m");
    }
    if (!(max_unseen_fraction >= 0.0 && max_unseen_fraction <= 1.0)) {  // detail::require_in_range's message
      detail::fail(what, ".max_unseen_fraction = ", max_unseen_fraction, " is out of range [", 0.0, ", ", 1.0, "]");
    }
    if (!(disparity_sigma_px >= 0.0 && disparity_sigma_px <= kMaxDisparitySigmaPx)) {
      detail::fail(what, ".disparity_sigma_px = ", disparity_sigma_px, " px is out of range [0, ", kMaxDisparitySigmaPx,
                   "]");
    }
  }
};

/// One corridor test's own values: which ray, and the radius and τ the frame tests it with. The
/// rest of the rule is the CorridorConfig that every test of a frame shares.
struct CorridorQuery {
  double x_px = 0.0;                            ///< ray pixel x (px), sub-pixel allowed (cell centres)
  double y_px = 0.0;                            ///< ray pixel y (px)
  double radius_m = CorridorConfig{}.radius_m;  ///< r (m), in the safe model widened by the path offset
  double decision_distance_m = CorridorConfig{}.decision_distance_m;  ///< the frame's τ (m)

  /// Throws Error naming the first value out of range (`what` names the struct in the message).
  void validate(const char* what = "CorridorQuery") const {
    if (!std::isfinite(x_px) || !std::isfinite(y_px)) {
      detail::fail(what, " ray pixel (", x_px, ", ", y_px, ") must be finite");
    }
    if (!(radius_m >= 0) || !std::isfinite(radius_m)) {
      detail::fail(what, ".radius_m = ", radius_m, " must be finite and >= 0 m");
    }
    if (!(decision_distance_m > 0) || !std::isfinite(decision_distance_m)) {
      detail::fail(what, ".decision_distance_m = ", decision_distance_m, " must be finite and > 0 m");
    }
  }
};

// r and τ are checked as a ray's are; the rest as the rule a test reads.
inline void CorridorConfig::validate(const char* what) const {
  CorridorQuery{0.0, 0.0, radius_m, decision_distance_m}.validate(what);
  validate_rule(what);
}

/// What a corridor test found.
struct CorridorResult {
  /// Safe model: no obstacle at or nearer than τ, and observed (`seen`). Paper model: no
  /// obstacle at or nearer than τ, and evidence.
  bool free = false;
  /// When free: the exact distance Z (m) of the nearest obstacle inside the corridor (+inf when
  /// there is none). When blocked by an obstacle: a distance ≤ τ. When not free for lack of
  /// evidence or of observation: +inf (the pyramid search does not look for obstacles then).
  double obstacle_distance_m = std::numeric_limits<double>::infinity();
  bool evidence = false;  ///< the ray pixel is valid, or an obstacle was found inside
  /// Safe model: the largest share of unseen pixel positions over the depth slices (the brute
  /// force exactly, the pyramid search an upper bound of it: the strips' bound, or the exact
  /// row-by-row share where the bound is above max_unseen_fraction); 0 in the paper model. When the
  /// corridor is not seen the pyramid search stops at the first slice over max_unseen_fraction,
  /// so its value is then only known to exceed that bound; and when the z_near slice may leave
  /// the image and that is not allowed, it does not count the share at all and reports 1.
  double unseen_fraction = 0.0;
  /// Safe model: some pixel position of the z_near cross-section lies outside the image (the
  /// pyramid search may also say so when the cross-section's bounding box reaches a pixel
  /// position outside the image).
  bool leaves_image = false;
  /// Safe model: unseen_fraction ≤ max_unseen_fraction and (allow_outside_image or not
  /// leaves_image). Always true in the paper model.
  bool seen = true;
  int cells_visited = 0;  ///< pyramid cells (or pixels, brute force) examined
};

/// The most depth slices corridor_slices() returns.
inline constexpr int kMaxCorridorSlices = 16;

/// The depth slices (m) on which the safe model checks observation: z_near·q^k up to τ with
/// q = (τ/z_near)^(1/n) ≤ 1.5 for the smallest n ≤ 15, the last exactly τ; only τ when
/// z_near ≥ τ. Writes them to `depths` (nearest first) and their trapezoid weights to `weights`
/// (the share of [z_near, τ] each slice stands for; they add up to 1, for callers that want a
/// volume share), returns how many.
inline int corridor_slices(double near_distance_m, double decision_distance_m,
                           std::array<double, kMaxCorridorSlices>& depths,
                           std::array<double, kMaxCorridorSlices>& weights) {
  if (!(near_distance_m < decision_distance_m)) {
    depths[0] = decision_distance_m;
    weights[0] = 1.0;
    return 1;
  }
  const double ratio = decision_distance_m / near_distance_m;
  // Clamped while still double: a huge ratio (or +inf) must not reach the int conversion.
  const double steps = std::ceil(std::log(ratio) / std::log(1.5) - 1e-9);
  const int n = !(steps < kMaxCorridorSlices - 1) ? kMaxCorridorSlices - 1 : steps < 1 ? 1 : static_cast<int>(steps);
  for (int k = 0; k < n; ++k) {
    depths[static_cast<size_t>(k)] = near_distance_m * std::pow(ratio, static_cast<double>(k) / n);
  }
  depths[static_cast<size_t>(n)] = decision_distance_m;
  const double span = decision_distance_m - near_distance_m;
  for (int k = 0; k <= n; ++k) {
    const double lo = depths[static_cast<size_t>(k == 0 ? 0 : k - 1)];
    const double hi = depths[static_cast<size_t>(k == n ? n : k + 1)];
    weights[static_cast<size_t>(k)] = 0.5 * (hi - lo) / span;
  }
  return n + 1;
}

/// The depth slices of one (z_near, τ), computed once (a few logarithms and powers) and passed to
/// every corridor test of a frame. A CorridorSlices made for other distances than a query's is
/// not used for it (test_corridor computes that query's own).
struct CorridorSlices {
  double near_distance_m = 0;
  double decision_distance_m = 0;
  int count = 0;  ///< 0: not computed
  std::array<double, kMaxCorridorSlices> depths{};
  std::array<double, kMaxCorridorSlices> weights{};

  CorridorSlices() = default;
  CorridorSlices(double near_m, double decision_m) : near_distance_m(near_m), decision_distance_m(decision_m) {
    count = corridor_slices(near_m, decision_m, depths, weights);  // after the arrays' initialisers
  }

  /// Whether these are the slices of this z_near and τ.
  bool matches(double near_m, double decision_m) const {
    return count > 0 && near_distance_m == near_m && decision_distance_m == decision_m;
  }
  /// Whether these are the slices of the rule's z_near and the query's τ.
  bool matches(const CorridorConfig& rule, const CorridorQuery& q) const {
    return matches(rule.near_distance_m, q.decision_distance_m);
  }
};

namespace detail {

/// Depth of a raw d > 0 through the geometry; both implementations use exactly this.
inline double depth_of(std::int16_t d, const StereoGeometry& g) {
  return g.depth_from_disparity(DepthImage::disparity_px(d));
}

/// Rounds a sub-pixel ray position to the pixel that holds it. Positions far off the image are
/// clamped to −1 or 2^30 (outside any image, whose sides are ≤ 2^15) before the conversion,
/// which would otherwise be undefined beyond int.
inline int ray_pixel_index(double v) {
  const double p = std::floor(v + 0.5);
  return !(p >= -1.0) ? -1 : p > 1073741824.0 ? 1073741824 : static_cast<int>(p);
}

inline bool ray_pixel_valid(const DepthImage& depth, double xp, double yp) {
  const int x = ray_pixel_index(xp), y = ray_pixel_index(yp);
  return x >= 0 && y >= 0 && x < depth.width() && y < depth.height() && depth.at(x, y) >= 0;
}

}  // namespace detail

/// The corridor's cross-section as a quadratic form of the pixel offset (dx, dy) from the ray
/// pixel: a point at depth Z is inside when a·dx² + 2b·dx·dy + c·dy² ≤ (r/Z)².
struct CorridorQuadric {
  double a = 0, b = 0, c = 0;
  /// (bounding-box half-width)² / (r/Z)² and likewise for the height: f² + Δx², f² + Δy².
  double width2 = 0, height2 = 0;

  double operator()(double dx, double dy) const { return dx * dx * a + dy * dy * c + 2.0 * b * dx * dy; }
};

/// The cross-section of the ray of pixel (xp, yp) in one model (see the header comment).
inline CorridorQuadric corridor_quadric(const StereoGeometry& g, double xp, double yp, CorridorModel model) {
  const double f2 = g.focal_px * g.focal_px;
  const double dxp = xp - g.cx_px, dyp = yp - g.cy_px;
  CorridorQuadric q;
  q.width2 = f2 + dxp * dxp;
  q.height2 = f2 + dyp * dyp;
  if (model == CorridorModel::kPaper) {
    q.a = 1.0 / q.width2;  // eq. 10
    q.c = 1.0 / q.height2;
    return q;
  }
  const double n2f2 = (f2 + dxp * dxp + dyp * dyp) * f2;
  q.a = q.height2 / n2f2;
  q.b = -dxp * dyp / n2f2;
  q.c = q.width2 / n2f2;
  return q;
}

/// Semi-axes (px) of eq. 10's cross-section ellipse at depth Z, drawn in the image: the paper's
/// set of pixels whose point at depth Z lies inside the cylinder. Also the half-width and
/// half-height of the exact cross-section's bounding box.
inline Eigen::Vector2d corridor_ellipse_px(const StereoGeometry& g, double xp, double yp, double radius_m,
                                           double depth_m) {
  const double ax2 = g.focal_px * g.focal_px + (xp - g.cx_px) * (xp - g.cx_px);
  const double ay2 = g.focal_px * g.focal_px + (yp - g.cy_px) * (yp - g.cy_px);
  return {radius_m * std::sqrt(ax2) / depth_m, radius_m * std::sqrt(ay2) / depth_m};
}

/// The reference of the paper model: eq. 9–11 literally, over every pixel. Returns the smallest
/// depth Z (m) inside the corridor of radius r around the ray of (xp, yp); +inf when none.
inline double nearest_obstacle_brute_force(const DepthImage& depth, const StereoGeometry& g, double xp, double yp,
                                           double radius_m) {
  const double f = g.focal_px;
  const double ax = std::sqrt(f * f + (xp - g.cx_px) * (xp - g.cx_px)) * radius_m / f;  // eq. 10
  const double ay = std::sqrt(f * f + (yp - g.cy_px) * (yp - g.cy_px)) * radius_m / f;
  // A zero-length semi-axis admits only points on the ray itself. (diff/a)², not diff²/a²: the
  // squares of a semi-axis near DBL_MIN would underflow to 0.
  auto term = [](double diff, double a) {
    if (diff == 0.0) return 0.0;
    const double q = diff / a;
    return q * q;
  };
  double nearest = std::numeric_limits<double>::infinity();
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* row = depth.row(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (row[x] <= 0) continue;  // invalid and sky are never obstacles
      const double z = detail::depth_of(row[x], g);
      if (!std::isfinite(z)) continue;
      const double X = z * (x - g.cx_px) / f, Y = z * (y - g.cy_px) / f;  // eq. 9
      const double Xp = z * (xp - g.cx_px) / f, Yp = z * (yp - g.cy_px) / f;
      if (term(X - Xp, ax) + term(Y - Yp, ay) <= 1.0 && z < nearest) nearest = z;  // eq. 11
    }
  }
  return nearest;
}

/// Distance (m) of point p from the line through the camera centre along unit vector u.
inline double distance_from_ray_line(const Eigen::Vector3d& p, const Eigen::Vector3d& u) {
  const Eigen::Vector3d c(p.y() * u.z() - p.z() * u.y(), p.z() * u.x() - p.x() * u.z(), p.x() * u.y() - p.y() * u.x());
  return c.norm();  // |p × u|
}

/// Distance (m) of the point of pixel (x, y) at depth z from the line of the ray through pixel
/// (xp, yp): (z/f)·|a × w|/|w| with a = (x − cx, y − cy, f) and w = (xp − cx, yp − cy, f). The
/// references' form of distance_from_ray_line: exactly 0 for the ray pixel's own point (a = w
/// term by term, so a × w has exact zeros; a normalised u leaves ~1e-16·z), and scaled norms, so
/// that no square underflows at radii near DBL_MIN.
inline double pixel_distance_from_ray_line(const StereoGeometry& g, double xp, double yp, double x, double y,
                                           double z) {
  const double f = g.focal_px;
  const Eigen::Vector3d a(x - g.cx_px, y - g.cy_px, f), w(xp - g.cx_px, yp - g.cy_px, f);
  const Eigen::Vector3d c(a.y() * w.z() - a.z() * w.y(), a.z() * w.x() - a.x() * w.z(), a.x() * w.y() - a.y() * w.x());
  if (c.x() == 0.0 && c.y() == 0.0 && c.z() == 0.0) return 0.0;
  return (z / f) * (c.stableNorm() / w.stableNorm());
}

/// The reference of the safe model's obstacles: the exact cylinder in 3-D over every pixel.
/// Returns the smallest depth Z (m) of a pixel whose point lies within r of the ray's line.
inline double nearest_obstacle_in_cylinder_brute_force(const DepthImage& depth, const StereoGeometry& g, double xp,
                                                       double yp, double radius_m) {
  double nearest = std::numeric_limits<double>::infinity();
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* row = depth.row(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (row[x] <= 0) continue;
      const double z = detail::depth_of(row[x], g);
      if (!std::isfinite(z) || z >= nearest) continue;
      if (pixel_distance_from_ray_line(g, xp, yp, x, y, z) <= radius_m) nearest = z;
    }
  }
  return nearest;
}

/// Observation of one depth slice, counted over integer pixel positions (in the image or not).
struct SliceCoverage {
  double positions = 0;  ///< pixel positions whose point at this depth is inside the cylinder
  double outside = 0;    ///< of those, outside the image
  double invalid = 0;    ///< of those, in the image on an invalid pixel (d < 0)
  /// A cross-section that holds no pixel position was not observed at all: 1.
  double unseen_fraction() const { return positions > 0 ? (outside + invalid) / positions : 1.0; }
};

/// The reference of the safe model's observation at depth Z: every integer pixel position whose
/// point at depth Z lies within r of the ray's line (3-D), inside the image or not. Throws Error
/// when the cross-section spans more than 2^26 positions (too large to enumerate).
inline SliceCoverage slice_coverage_brute_force(const DepthImage& depth, const StereoGeometry& g, double xp, double yp,
                                                double radius_m, double depth_m) {
  const Eigen::Vector3d u = g.point_from_pixel(xp, yp, 1.0).normalized();
  // In the plane of depth Z the cross-section lies within r/u_z of the axis point, which is
  // (f/Z)·r/u_z px around the ray pixel in the image.
  const double reach = g.focal_px * radius_m / (u.z() * depth_m) + 1.0;
  if (!(reach < 4096.0)) {
    detail::fail("slice_coverage_brute_force: a cross-section of ", reach, " px is too large to enumerate");
  }
  const int x0 = static_cast<int>(std::floor(xp - reach)), x1 = static_cast<int>(std::ceil(xp + reach));
  const int y0 = static_cast<int>(std::floor(yp - reach)), y1 = static_cast<int>(std::ceil(yp + reach));
  SliceCoverage s;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if (pixel_distance_from_ray_line(g, xp, yp, x, y, depth_m) > radius_m) continue;
      s.positions += 1;
      if (x < 0 || y < 0 || x >= depth.width() || y >= depth.height()) {
        s.outside += 1;
      } else if (depth.at(x, y) < 0) {
        s.invalid += 1;
      }
    }
  }
  return s;
}

/// The corridor test by brute force: the reference of test_corridor in either model.
/// `rule`: the model and the observation bounds (its r and τ are not read: the query's are).
inline CorridorResult test_corridor_brute_force(const DepthImage& depth, const StereoGeometry& g,
                                                const CorridorConfig& rule, const CorridorQuery& q) {
  q.validate();
  rule.validate_rule();
  CorridorResult r;
  r.cells_visited = depth.width() * depth.height();
  if (rule.model == CorridorModel::kPaper) {
    r.obstacle_distance_m = nearest_obstacle_brute_force(depth, g, q.x_px, q.y_px, q.radius_m);
    r.evidence = detail::ray_pixel_valid(depth, q.x_px, q.y_px) || std::isfinite(r.obstacle_distance_m);
    r.free = r.evidence && r.obstacle_distance_m > q.decision_distance_m;
    return r;
  }
  r.obstacle_distance_m = nearest_obstacle_in_cylinder_brute_force(depth, g, q.x_px, q.y_px, q.radius_m);
  r.evidence = detail::ray_pixel_valid(depth, q.x_px, q.y_px) || std::isfinite(r.obstacle_distance_m);
  std::array<double, kMaxCorridorSlices> slices{}, weights{};
  const int n = corridor_slices(rule.near_distance_m, q.decision_distance_m, slices, weights);
  for (int k = 0; k < n; ++k) {
    const SliceCoverage c =
        slice_coverage_brute_force(depth, g, q.x_px, q.y_px, q.radius_m, slices[static_cast<size_t>(k)]);
    if (k == 0) r.leaves_image = c.outside > 0;
    r.unseen_fraction = std::max(r.unseen_fraction, c.unseen_fraction());
  }
  r.seen = r.unseen_fraction <= rule.max_unseen_fraction && (rule.allow_outside_image || !r.leaves_image);
  r.free = r.seen && r.obstacle_distance_m > q.decision_distance_m;
  return r;
}

/// What the pyramid search did with a cell it visited (for pictures and diagnostics).
enum class CellOutcome {
  kNotNearer,  ///< speed-up 1: its largest disparity is not nearer than the best so far (or ≤ 0)
  kOutside,    ///< its nearest point is outside the ellipse of its largest disparity
  kInside,     ///< its farthest point is inside (or a level-0 pixel inside): an obstacle
  kSplit,      ///< the ellipse crosses it: its children are examined
};

namespace detail {

/// Strips per depth slice in the pyramid's coverage bound.
inline constexpr int kCoverageStrips = 8;

/// std::floor and std::ceil without the library call that x86-64 makes for them without
/// SSE4.1; exact for |v| < 2^52, std::floor / std::ceil beyond.
inline double floor_of(double v) {
  if (!(std::abs(v) < 4.0e15)) return std::floor(v);
  const double t = static_cast<double>(static_cast<long long>(v));
  return t > v ? t - 1.0 : t;
}
inline double ceil_of(double v) {
  if (!(std::abs(v) < 4.0e15)) return std::ceil(v);
  const double t = static_cast<double>(static_cast<long long>(v));
  return t < v ? t + 1.0 : t;
}

/// An upper bound of one slice's unseen share (threshold t = (r/Z)²) from the pyramid's
/// coverage table, and whether the slice may reach a pixel position outside the image.
///
/// The cross-section's integer rows are cut into up to 8 strips. For each, the outer rectangle
/// (the strip's rows × the ellipse's x-extent over them) holds every position of the strip, so
/// the outside positions and invalid pixels in it (the latter counted over whole 2×2 blocks)
/// bound the unseen ones from above; the inner rectangle (the x-range inside the ellipse on all
/// of the strip's rows) holds only positions of the cross-section, so its size bounds their
/// number from below. Outer over inner is at least the true share.
struct SliceBound {
  double unseen_fraction = 0;
  bool leaves = false;
  /// The slice's bounding box lies in the image on valid pixels only: this slice and every
  /// farther one (they are nested inside it) are fully seen.
  bool clean = false;
};

/// `share_when_leaving` false (a query that does not allow the image to be left): a slice that
/// may leave the image is not seen whatever its share, so the strips are skipped and the share
/// reported as 1 (an upper bound like any other).
inline SliceBound slice_coverage_bound(const DisparityPyramid& pyramid, const CorridorQuadric& quad, double xp,
                                       double yp, double t, bool share_when_leaving = true) {
  SliceBound out;
  const double w_img = pyramid.image_width(), h_img = pyramid.image_height();
  const double hx = std::sqrt(t * quad.width2), hy = std::sqrt(t * quad.height2);
  const double ylo = ceil_of(yp - hy), yhi = floor_of(yp + hy);
  const double xlo = ceil_of(xp - hx), xhi = floor_of(xp + hx);
  if (!(ylo <= yhi) || !(xlo <= xhi)) {  // no pixel position inside: not observed
    out.unseen_fraction = 1.0;
    return out;
  }
  out.leaves = xlo < 0 || ylo < 0 || xhi >= w_img || yhi >= h_img;
  if (out.leaves && !share_when_leaving) {
    out.unseen_fraction = 1.0;
    return out;
  }
  const int bw = pyramid.coverage_width(), bh = pyramid.coverage_height();
  if (!out.leaves) {
    // One look at the (block-aligned) bounding box: no invalid pixel in it, nothing unseen.
    const int bx0 = static_cast<int>(xlo) / 2, bx1 = static_cast<int>(xhi) / 2;
    const int by0 = static_cast<int>(ylo) / 2, by1 = static_cast<int>(yhi) / 2;
    const double px = std::min(2.0 * bx1 + 1, w_img - 1) - 2.0 * bx0 + 1;
    const double py = std::min(2.0 * by1 + 1, h_img - 1) - 2.0 * by0 + 1;
    if (pyramid.valid_in_blocks(bx0, by0, bx1, by1) == px * py) {
      out.clean = true;
      return out;
    }
  }
  const double a = quad.a, b = quad.b, c = quad.c;
  const double det = a * c - b * b;
  const double t_a = t / a, det_a2 = det / (a * a), b_a = b / a;
  // x-range of the ellipse on the line dy: centre −(b/a)·dy, half-width √(t/a − det/a²·dy²).
  auto half = [&](double dy) {
    const double v = t_a - det_a2 * dy * dy;
    return v > 0 ? std::sqrt(v) : 0.0;
  };
  // The rows at which the ellipse reaches its rightmost and leftmost points.
  const double dy_right = -b * hx / c, dy_left = -dy_right;
  const double rows = yhi - ylo + 1;
  const int n = rows < kCoverageStrips ? static_cast<int>(rows) : kCoverageStrips;
  double unseen = 0, positions = 0;
  for (int k = 0; k < n; ++k) {
    const double r0 = ylo + floor_of(k * rows / n), r1 = ylo + floor_of((k + 1) * rows / n) - 1;
    const double d0 = r0 - yp, d1 = r1 - yp;
    const double w0 = half(d0), w1 = half(d1);
    const double c0 = -b_a * d0, c1 = -b_a * d1;
    const double right_outer = (dy_right >= d0 && dy_right <= d1) ? hx : std::max(c0 + w0, c1 + w1);
    const double left_outer = (dy_left >= d0 && dy_left <= d1) ? -hx : std::min(c0 - w0, c1 - w1);
    const double nr = r1 - r0 + 1;
    const double ox0 = ceil_of(xp + left_outer), ox1 = floor_of(xp + right_outer);
    if (ox0 <= ox1) {
      const double total = nr * (ox1 - ox0 + 1);
      const double cx0 = std::max(ox0, 0.0), cx1 = std::min(ox1, w_img - 1);
      const double cy0 = std::max(r0, 0.0), cy1 = std::min(r1, h_img - 1);
      double inside_image = 0;
      if (cx0 <= cx1 && cy0 <= cy1) {
        inside_image = (cx1 - cx0 + 1) * (cy1 - cy0 + 1);
        const int bx0 = static_cast<int>(cx0) / 2, bx1 = std::min(static_cast<int>(cx1) / 2, bw - 1);
        const int by0 = static_cast<int>(cy0) / 2, by1 = std::min(static_cast<int>(cy1) / 2, bh - 1);
        const double px = std::min(2.0 * bx1 + 1, w_img - 1) - 2.0 * bx0 + 1;
        const double py = std::min(2.0 * by1 + 1, h_img - 1) - 2.0 * by0 + 1;
        unseen += px * py - pyramid.valid_in_blocks(bx0, by0, bx1, by1);
      }
      unseen += total - inside_image;
    }
    const double ix0 = ceil_of(xp + std::max(c0 - w0, c1 - w1));
    const double ix1 = floor_of(xp + std::min(c0 + w0, c1 + w1));
    if (ix0 <= ix1) positions += nr * (ix1 - ix0 + 1);
  }
  // No position (the cross-section falls between pixel centres, or the inner bound holds none):
  // not observed.
  out.unseen_fraction = positions > 0 ? std::min(1.0, unseen / positions) : 1.0;
  return out;
}

/// How far above max_unseen_fraction a slice's bound may be for the exact share to be counted
/// (the bound's excess over the exact share stayed below 0.1 on the equivalence tests' cases; a
/// slice bounded further above stays unseen, which can only refuse a corridor, never free one).
inline constexpr double kExactShareWindow = 0.15;

/// The exact unseen share of the cross-section quad(dx, dy) ≤ t around (xp, yp), row by row: on
/// each integer row the positions between the ellipse's two x-bounds, outside the image or on an
/// invalid pixel (the pyramid's per-row counts). Rounding must never make it smaller than the
/// brute force's share: a position within 1e-6 px of the boundary counts as unseen when in doubt
/// and is not counted among the positions. Used where the strip bound above cannot decide.
inline double slice_unseen_exact(const DisparityPyramid& pyramid, const CorridorQuadric& quad, double xp, double yp,
                                 double t) {
  constexpr double kTolerance = 1e-6;  // px
  const double w_img = pyramid.image_width(), h_img = pyramid.image_height();
  const double a = quad.a, b = quad.b, c = quad.c;
  const double det = a * c - b * b, t_a = t / a, det_a2 = det / (a * a), b_a = b / a;
  const double hy = std::sqrt(t * quad.height2);
  if (!(hy < 65536.0)) return 1.0;  // no image is that tall: left to the caller's bound
  double unseen = 0, positions = 0;
  for (double y = ceil_of(yp - hy - kTolerance); y <= yp + hy + kTolerance; y += 1.0) {
    const double dy = y - yp, v = t_a - det_a2 * dy * dy;
    const double centre = xp - b_a * dy;
    const double half = v > 0 ? std::sqrt(v) : 0.0;
    // Outer: every position that may be inside (the unseen ones among them are counted).
    const double ox0 = ceil_of(centre - half - kTolerance), ox1 = floor_of(centre + half + kTolerance);
    if (ox0 <= ox1) {
      const double total = ox1 - ox0 + 1;
      if (y < 0 || y >= h_img) {
        unseen += total;
      } else {
        const double cx0 = std::max(ox0, 0.0), cx1 = std::min(ox1, w_img - 1);
        if (cx0 <= cx1) {
          unseen += (total - (cx1 - cx0 + 1)) +
                    pyramid.invalid_in_row(static_cast<int>(y), static_cast<int>(cx0), static_cast<int>(cx1));
        } else {
          unseen += total;
        }
      }
    }
    // Inner: only positions certainly inside.
    if (v > 0) {
      const double ix0 = ceil_of(centre - half + kTolerance), ix1 = floor_of(centre + half - kTolerance);
      if (ix0 <= ix1) positions += ix1 - ix0 + 1;
    }
  }
  return positions > 0 ? std::min(1.0, unseen / positions) : 1.0;
}

/// Whether the cross-section quad(dx, dy) ≤ t around (xp, yp) holds an integer pixel position. An
/// ellipse whose minor semi-axis is at least √2/2 px always does (it holds the disc of that
/// radius, and every such disc holds a pixel centre); a thinner one is scanned row by row.
inline bool holds_pixel_position(const CorridorQuadric& quad, double xp, double yp, double t) {
  const double a = quad.a, b = quad.b, c = quad.c;
  const double largest = 0.5 * (a + c) + std::sqrt(0.25 * (a - c) * (a - c) + b * b);  // eigenvalue
  if (t >= 0.5 * largest) return true;
  const double hy = std::sqrt(t * quad.height2);
  const double det = a * c - b * b, t_a = t / a, det_a2 = det / (a * a), b_a = b / a;
  for (double y = ceil_of(yp - hy); y <= yp + hy; y += 1.0) {
    const double dy = y - yp, v = t_a - det_a2 * dy * dy;
    if (v < 0) continue;
    const double centre = xp - b_a * dy, half = std::sqrt(v);
    if (ceil_of(centre - half) <= floor_of(centre + half)) return true;
  }
  return false;
}

/// The pyramid search of test_corridor below, its inputs checked (the safe model's `slices` are
/// those of the rule's z_near and the ray's τ).
template <typename CellVisitor>
CorridorResult test_corridor_checked(const DisparityPyramid& pyramid, const StereoGeometry& g,
                                     const CorridorConfig& rule, const CorridorQuery& q, const CorridorSlices& slices,
                                     CellVisitor&& on_cell) {
  if (pyramid.empty()) detail::fail("test_corridor: the pyramid has not been built");
  if (pyramid.image_width() != g.width || pyramid.image_height() != g.height) {
    detail::fail("test_corridor: the pyramid is ", pyramid.image_width(), "x", pyramid.image_height(),
                 " but the geometry is ", g.width, "x", g.height);
  }
  CorridorResult result;
  const double xp = q.x_px, yp = q.y_px;
  const CorridorQuadric quad = corridor_quadric(g, xp, yp, rule.model);
  const bool safe = rule.model == CorridorModel::kSafe;
  const double qa = quad.a, qb = quad.b, qc = quad.c;
  const double k = q.radius_m / g.bf();  // r/Z = k·(δ + doffs)
  auto threshold = [&](std::int16_t d) {
    const double s = DepthImage::disparity_px(d) + g.doffs_px;
    return s > 0 ? (k * s) * (k * s) : -1.0;
  };
  // Smallest and largest Q over the offsets [dx0, dx1] × [dy0, dy1] from the ray pixel. Q is
  // convex: its largest value is at a corner, and, when the ray pixel is outside the rectangle,
  // its smallest on an edge that faces the ray pixel (a 1-D quadratic there). Without the cross
  // term (eq. 10) both reduce to the nearest and the farthest corner per axis.
  auto q_min = [&](double dx0, double dx1, double dy0, double dy1) {
    if (qb == 0.0) {
      const double ndx = std::max({0.0, dx0, -dx1}), ndy = std::max({0.0, dy0, -dy1});
      return quad(ndx, ndy);
    }
    const bool in_x = dx0 <= 0 && dx1 >= 0, in_y = dy0 <= 0 && dy1 >= 0;
    if (in_x && in_y) return 0.0;
    double m = std::numeric_limits<double>::infinity();
    if (!in_x) {
      const double ex = dx0 > 0 ? dx0 : dx1;
      m = quad(ex, std::clamp(-qb * ex / qc, dy0, dy1));
    }
    if (!in_y) {
      const double ey = dy0 > 0 ? dy0 : dy1;
      m = std::min(m, quad(std::clamp(-qb * ey / qa, dx0, dx1), ey));
    }
    return m;
  };
  auto q_max = [&](double dx0, double dx1, double dy0, double dy1) {
    if (qb == 0.0) {
      const double fdx = std::max(std::abs(dx0), std::abs(dx1)), fdy = std::max(std::abs(dy0), std::abs(dy1));
      return quad(fdx, fdy);
    }
    return std::max(std::max(quad(dx0, dy0), quad(dx1, dy0)), std::max(quad(dx0, dy1), quad(dx1, dy1)));
  };

  {
    const int rx = detail::ray_pixel_index(xp), ry = detail::ray_pixel_index(yp);
    result.evidence = rx >= 0 && ry >= 0 && rx < g.width && ry < g.height && pyramid.at(0, rx, ry) >= 0;
  }

  if (safe) {
    // The slices are nested: when the farthest (smallest) holds no pixel position, that slice
    // was not observed (its share is 1); when it holds one, so does every slice.
    const double r_far = slices.count > 0 ? q.radius_m / slices.depths[static_cast<size_t>(slices.count - 1)] : 0.0;
    const bool positions = slices.count == 0 || detail::holds_pixel_position(quad, xp, yp, r_far * r_far);
    for (int s = 0; s < slices.count; ++s) {
      const double z = slices.depths[static_cast<size_t>(s)];
      const double r_over_z = q.radius_m / z;
      detail::SliceBound bound =
          detail::slice_coverage_bound(pyramid, quad, xp, yp, r_over_z * r_over_z, rule.allow_outside_image);
      // The strips' bound undecided: the exact share, row by row (never above the bound). Only
      // within kExactShareWindow of the threshold: the bound exceeds the exact share by less
      // than that on the cases measured (a slice further over is left unseen: conservative).
      if (bound.unseen_fraction > rule.max_unseen_fraction &&
          bound.unseen_fraction <= rule.max_unseen_fraction + kExactShareWindow &&
          (rule.allow_outside_image || !bound.leaves)) {
        bound.unseen_fraction =
            std::min(bound.unseen_fraction, detail::slice_unseen_exact(pyramid, quad, xp, yp, r_over_z * r_over_z));
      }
      if (s == 0) result.leaves_image = bound.leaves;
      result.unseen_fraction = std::max(result.unseen_fraction, bound.unseen_fraction);
      if (bound.clean) break;                                        // the farther slices lie inside this one
      if (result.unseen_fraction > rule.max_unseen_fraction) break;  // decided: not seen
      if (result.leaves_image && !rule.allow_outside_image) break;
    }
    if (!positions) result.unseen_fraction = 1.0;
    result.seen =
        result.unseen_fraction <= rule.max_unseen_fraction && (rule.allow_outside_image || !result.leaves_image);
    if (!result.seen) return result;  // not searched: free = false, obstacle distance +inf
  }

  std::int16_t best = 0;  // largest obstacle d found so far (0: none)
  bool blocked = false;
  const int top = pyramid.top_level();
  const int unit = 1 << top;

  // Only top cells that meet the bounding box of the largest ellipse (that of the image's
  // nearest point) can hold an obstacle.
  const double t_max = threshold(pyramid.max_value());
  if (pyramid.max_value() > 0 && t_max >= 0) {
    const double half_w = safe ? std::sqrt(t_max * quad.width2) : std::sqrt(t_max / qa);
    const double half_h = safe ? std::sqrt(t_max * quad.height2) : std::sqrt(t_max / qc);
    // Clamped to [0, n − 1] while still double: a huge radius or a far ray gives bounds beyond
    // int, whose conversion would be undefined (NaN gives an empty range).
    auto first_cell = [unit](double lo, int n) {
      const double a = std::floor(lo / unit);
      return a <= 0 ? 0 : a < n ? static_cast<int>(a) : n;
    };
    auto last_cell = [unit](double hi, int n) {
      const double b = std::floor(hi / unit);
      return b >= n - 1 ? n - 1 : b >= 0 ? static_cast<int>(b) : -1;
    };
    const int i0 = first_cell(xp - half_w, pyramid.width(top));
    const int i1 = last_cell(xp + half_w, pyramid.width(top));
    const int j0 = first_cell(yp - half_h, pyramid.height(top));
    const int j1 = last_cell(yp + half_h, pyramid.height(top));

    struct Cell {
      int level, i, j;
    };
    std::array<Cell, 4 * (DisparityPyramid::kMaxTopLevel + 1) + 4> stack{};
    // One top cell's subtree, depth first.
    auto search_top_cell = [&](int ti, int tj) {
      int size = 0;
      stack[static_cast<size_t>(size++)] = {top, ti, tj};
      while (size > 0) {
        const Cell c = stack[static_cast<size_t>(--size)];
        ++result.cells_visited;
        const std::int16_t d = pyramid.at(c.level, c.i, c.j);
        if (d <= best) {  // speed-up 1 (and d ≤ 0: no obstacle in this cell)
          on_cell(c.level, c.i, c.j, CellOutcome::kNotNearer);
          continue;
        }
        const double t = threshold(d);
        if (t < 0) {  // at or beyond infinity
          on_cell(c.level, c.i, c.j, CellOutcome::kNotNearer);
          continue;
        }
        const double side = static_cast<double>(1 << c.level);
        const double x0 = c.i * side, x1 = x0 + side - 1.0;
        const double y0 = c.j * side, y1 = y0 + side - 1.0;
        const double dx0 = x0 - xp, dx1 = x1 - xp, dy0 = y0 - yp, dy1 = y1 - yp;
        if (q_min(dx0, dx1, dy0, dy1) > t) {  // entirely outside the ellipse of d
          on_cell(c.level, c.i, c.j, CellOutcome::kOutside);
          continue;
        }
        if (c.level == 0 || q_max(dx0, dx1, dy0, dy1) <= t) {
          best = d;  // the cell's nearest point is inside: an obstacle at exactly d
          on_cell(c.level, c.i, c.j, CellOutcome::kInside);
          if (detail::depth_of(d, g) <= q.decision_distance_m) {
            blocked = true;  // speed-up 2
            break;
          }
          continue;
        }
        on_cell(c.level, c.i, c.j, CellOutcome::kSplit);
        // Split: push the children worth visiting, the largest disparity last (popped first).
        const int lv = c.level - 1;
        std::array<Cell, 4> kids{};
        std::array<std::int16_t, 4> kd{};
        int n = 0;
        for (int dj = 0; dj < 2; ++dj) {
          for (int di = 0; di < 2; ++di) {
            const int ci = 2 * c.i + di, cj = 2 * c.j + dj;
            const std::int16_t v = pyramid.at(lv, ci, cj);
            if (v <= best) continue;
            int p = n++;
            while (p > 0 && kd[static_cast<size_t>(p) - 1] > v) {
              kd[static_cast<size_t>(p)] = kd[static_cast<size_t>(p) - 1];
              kids[static_cast<size_t>(p)] = kids[static_cast<size_t>(p) - 1];
              --p;
            }
            kd[static_cast<size_t>(p)] = v;
            kids[static_cast<size_t>(p)] = {lv, ci, cj};
          }
        }
        for (int m = 0; m < n; ++m) stack[static_cast<size_t>(size++)] = kids[static_cast<size_t>(m)];
      }
    };
    // The top cells in rings around the one that holds the ray pixel (clamped into the box): an
    // obstacle on the axis blocks the corridor at the first cells searched. The order changes
    // neither free/blocked nor a free corridor's distance (every cell is searched then).
    const int ri = std::clamp(static_cast<int>(std::clamp(std::floor(xp / unit), -1.0, 1e9)), i0, std::max(i0, i1));
    const int rj = std::clamp(static_cast<int>(std::clamp(std::floor(yp / unit), -1.0, 1e9)), j0, std::max(j0, j1));
    const int rings = i0 > i1 || j0 > j1 ? -1 : std::max(std::max(ri - i0, i1 - ri), std::max(rj - j0, j1 - rj));
    for (int ring = 0; ring <= rings && !blocked; ++ring) {
      for (int tj = std::max(j0, rj - ring); tj <= std::min(j1, rj + ring) && !blocked; ++tj) {
        if (tj == rj - ring || tj == rj + ring) {
          for (int ti = std::max(i0, ri - ring); ti <= std::min(i1, ri + ring) && !blocked; ++ti)
            search_top_cell(ti, tj);
        } else {
          if (ri - ring >= i0) search_top_cell(ri - ring, tj);
          if (ri + ring <= i1 && !blocked) search_top_cell(ri + ring, tj);
        }
      }
    }
  }

  if (best > 0) {
    result.evidence = true;
    result.obstacle_distance_m = detail::depth_of(best, g);
  }
  result.free = !blocked && (safe || result.evidence);
  return result;
}

}  // namespace detail

/// The pyramid search with the paper's three speed-ups (§4.2): (1) cells whose largest
/// disparity is not nearer than the nearest obstacle so far are skipped; (2) the search stops at
/// the first obstacle at or nearer than τ; (3) it descends from the top level, skipping cells
/// whose nearest point is outside the ellipse of their own largest disparity, accepting cells
/// whose farthest point is inside, splitting the rest. In the safe model the observation of the
/// depth slices is checked first (from the pyramid's coverage table); an unobserved corridor is
/// not searched for obstacles.
///
/// Paper model: equal to test_corridor_brute_force on free/blocked and, when free, on the
/// distance. Safe model: free only when the brute force is free (its unseen share is an upper
/// bound of the brute force's), and then at the same distance.
/// Reads the pyramid only: thread-safe on a const pyramid, allocates nothing.
/// `on_cell(level, i, j, CellOutcome)` is called for every visited cell.
///
/// `rule`: the model and the observation bounds (its r and τ are not read: the ray's are);
/// `slices`: the safe model's depth slices, CorridorSlices(rule.near_distance_m,
/// ray.decision_distance_m), computed once for all tests of a frame (Error when made for other
/// distances; not read in the paper model).
template <typename CellVisitor>
CorridorResult test_corridor(const DisparityPyramid& pyramid, const StereoGeometry& g, const CorridorConfig& rule,
                             const CorridorQuery& ray, const CorridorSlices& slices, CellVisitor&& on_cell) {
  ray.validate();
  rule.validate_rule();
  if (rule.model == CorridorModel::kSafe && !slices.matches(rule.near_distance_m, ray.decision_distance_m)) {
    detail::fail("test_corridor: the slices are those of z_near = ", slices.near_distance_m,
                 " m, tau = ", slices.decision_distance_m, " m (", slices.count,
                 " slices), not of the test's z_near = ", rule.near_distance_m, " m, tau = ", ray.decision_distance_m,
                 " m");
  }
  return detail::test_corridor_checked(pyramid, g, rule, ray, slices, std::forward<CellVisitor>(on_cell));
}

/// The pyramid search, the safe model's depth slices computed for this test (see above).
template <typename CellVisitor>
CorridorResult test_corridor(const DisparityPyramid& pyramid, const StereoGeometry& g, const CorridorConfig& rule,
                             const CorridorQuery& q, CellVisitor&& on_cell) {
  q.validate();
  rule.validate_rule();
  CorridorSlices slices;
  if (rule.model == CorridorModel::kSafe) slices = CorridorSlices(rule.near_distance_m, q.decision_distance_m);
  return detail::test_corridor_checked(pyramid, g, rule, q, slices, std::forward<CellVisitor>(on_cell));
}

/// The pyramid search without a cell visitor (see above).
inline CorridorResult test_corridor(const DisparityPyramid& pyramid, const StereoGeometry& g,
                                    const CorridorConfig& rule, const CorridorQuery& q) {
  return test_corridor(pyramid, g, rule, q, [](int, int, int, CellOutcome) {});
}

}  // namespace depthavoid
