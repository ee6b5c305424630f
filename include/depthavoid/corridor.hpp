#pragma once
// The flight corridor test (paper §4.2, eq. 9–11, Fig. 8–9).
//
// The corridor of ray pixel (xp, yp) is the cylinder of radius r around its ray. A pixel (x, y)
// with δ > 0 at depth Z is inside when (X − Xp)²/ax² + (Y − Yp)²/ay² ≤ 1 (eq. 11), with X, Y, Xp,
// Yp from eq. 9 at that Z and ax = √(f² + (xp − cx)²)·r/f, ay = √(f² + (yp − cy)²)·r/f (eq. 10).
// Pixels with d ≤ 0 (invalid, sky) are never obstacles.
//
// Dividing eq. 11 through by Z²/f² gives the form the pyramid search uses, in pixels:
//     (x − xp)²/Ax + (y − yp)²/Ay ≤ (r/Z)²,   Ax = f² + (xp − cx)²,  Ay = f² + (yp − cy)²,
// an ellipse around the ray pixel that grows with disparity (r/Z = r·(δ + doffs)/(b·f)). A cell of
// largest disparity D therefore contains no obstacle when its nearest point is outside the
// ellipse of D, and contains one at exactly D when its farthest point is inside it.
//
// A corridor is free when the nearest obstacle is farther than the decision distance τ AND there
// is evidence: the ray pixel itself is valid (d ≥ 0) or an obstacle was found inside. A corridor
// seen only through invalid pixels is not free (§4.2).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "depthavoid/camera.hpp"
#include "depthavoid/depth_image.hpp"
#include "depthavoid/disparity_pyramid.hpp"
#include "depthavoid/error.hpp"

namespace depthavoid {

/// One corridor to test.
struct CorridorQuery {
  double x_px = 0.0;                 ///< ray pixel x (px), sub-pixel allowed (cell centres)
  double y_px = 0.0;                 ///< ray pixel y (px)
  double radius_m = 1.5;             ///< corridor radius r (m): vehicle half-size plus margin
  double decision_distance_m = 30.0; ///< τ (m): obstacles at or nearer than this block

  void validate() const {
    if (!std::isfinite(x_px) || !std::isfinite(y_px)) {
      detail::fail("CorridorQuery ray pixel (", x_px, ", ", y_px, ") must be finite");
    }
    if (!(radius_m >= 0) || !std::isfinite(radius_m)) {
      detail::fail("CorridorQuery.radius_m = ", radius_m, " must be finite and >= 0 m");
    }
    if (!(decision_distance_m > 0) || !std::isfinite(decision_distance_m)) {
      detail::fail("CorridorQuery.decision_distance_m = ", decision_distance_m,
                   " must be finite and > 0 m");
    }
  }
};

/// What a corridor test found.
struct CorridorResult {
  bool free = false;  ///< nearest obstacle farther than τ, and evidence
  /// When free: the exact distance Z (m) of the nearest obstacle inside the corridor (+inf when
  /// there is none). When blocked by an obstacle: a distance ≤ τ. When not free for lack of
  /// evidence: +inf.
  double obstacle_distance_m = std::numeric_limits<double>::infinity();
  bool evidence = false;   ///< the ray pixel is valid, or an obstacle was found inside
  int cells_visited = 0;   ///< pyramid cells (or pixels, brute force) examined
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

/// Semi-axes (px) of the corridor's cross-section ellipse at depth Z, drawn in the image: the
/// set of pixels whose point at depth Z lies inside the cylinder.
inline Eigen::Vector2d corridor_ellipse_px(const StereoGeometry& g, double xp, double yp,
                                           double radius_m, double depth_m) {
  const double ax2 = g.focal_px * g.focal_px + (xp - g.cx_px) * (xp - g.cx_px);
  const double ay2 = g.focal_px * g.focal_px + (yp - g.cy_px) * (yp - g.cy_px);
  return {radius_m * std::sqrt(ax2) / depth_m, radius_m * std::sqrt(ay2) / depth_m};
}

/// The reference: eq. 9–11 literally, over every pixel. Returns the smallest depth Z (m) inside
/// the corridor of radius r around the ray of (xp, yp); +inf when none.
inline double nearest_obstacle_brute_force(const DepthImage& depth, const StereoGeometry& g,
                                           double xp, double yp, double radius_m) {
  const double f = g.focal_px;
  const double ax = std::sqrt(f * f + (xp - g.cx_px) * (xp - g.cx_px)) * radius_m / f;  // eq. 10
  const double ay = std::sqrt(f * f + (yp - g.cy_px) * (yp - g.cy_px)) * radius_m / f;
  // A zero-length semi-axis admits only points on the ray itself.
  auto term = [](double diff, double a) { return diff == 0.0 ? 0.0 : diff * diff / (a * a); };
  double nearest = std::numeric_limits<double>::infinity();
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* row = depth.row(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (row[x] <= 0) continue;  // invalid and sky are never obstacles
      const double z = detail::depth_of(row[x], g);
      if (!std::isfinite(z)) continue;
      const double X = z * (x - g.cx_px) / f, Y = z * (y - g.cy_px) / f;       // eq. 9
      const double Xp = z * (xp - g.cx_px) / f, Yp = z * (yp - g.cy_px) / f;
      if (term(X - Xp, ax) + term(Y - Yp, ay) <= 1.0 && z < nearest) nearest = z;  // eq. 11
    }
  }
  return nearest;
}

/// The corridor test by brute force (the reference of test_corridor).
inline CorridorResult test_corridor_brute_force(const DepthImage& depth, const StereoGeometry& g,
                                                const CorridorQuery& q) {
  q.validate();
  CorridorResult r;
  r.obstacle_distance_m = nearest_obstacle_brute_force(depth, g, q.x_px, q.y_px, q.radius_m);
  r.cells_visited = depth.width() * depth.height();
  r.evidence = detail::ray_pixel_valid(depth, q.x_px, q.y_px) || std::isfinite(r.obstacle_distance_m);
  r.free = r.evidence && r.obstacle_distance_m > q.decision_distance_m;
  return r;
}

/// What the pyramid search did with a cell it visited (for pictures and diagnostics).
enum class CellOutcome {
  kNotNearer,  ///< speed-up 1: its largest disparity is not nearer than the best so far (or ≤ 0)
  kOutside,    ///< its nearest point is outside the ellipse of its largest disparity
  kInside,     ///< its farthest point is inside (or a level-0 pixel inside): an obstacle
  kSplit,      ///< the ellipse crosses it: its children are examined
};

/// The pyramid search with the paper's three speed-ups (§4.2): (1) cells whose largest
/// disparity is not nearer than the nearest obstacle so far are skipped; (2) the search stops at
/// the first obstacle at or nearer than τ; (3) it descends from the top level, skipping cells
/// whose nearest point is outside the ellipse of their own largest disparity, accepting cells
/// whose farthest point is inside, splitting the rest.
///
/// Equal to test_corridor_brute_force on free/blocked and, when free, on the distance.
/// Reads the pyramid only: thread-safe on a const pyramid, allocates nothing.
/// `on_cell(level, i, j, CellOutcome)` is called for every visited cell.
template <typename CellVisitor>
CorridorResult test_corridor(const DisparityPyramid& pyramid, const StereoGeometry& g, const CorridorQuery& q,
                             CellVisitor&& on_cell) {
  q.validate();
  if (pyramid.empty()) detail::fail("test_corridor: the pyramid has not been built");
  if (pyramid.image_width() != g.width || pyramid.image_height() != g.height) {
    detail::fail("test_corridor: the pyramid is ", pyramid.image_width(), "x",
                 pyramid.image_height(), " but the geometry is ", g.width, "x", g.height);
  }
  CorridorResult result;
  const double xp = q.x_px, yp = q.y_px;
  const double f2 = g.focal_px * g.focal_px;
  const double inv_ax = 1.0 / (f2 + (xp - g.cx_px) * (xp - g.cx_px));
  const double inv_ay = 1.0 / (f2 + (yp - g.cy_px) * (yp - g.cy_px));
  const double k = q.radius_m / g.bf();  // r/Z = k·(δ + doffs)
  auto q_of = [&](double dx, double dy) { return dx * dx * inv_ax + dy * dy * inv_ay; };
  auto threshold = [&](std::int16_t d) {
    const double s = DepthImage::disparity_px(d) + g.doffs_px;
    return s > 0 ? (k * s) * (k * s) : -1.0;
  };

  {
    const int rx = detail::ray_pixel_index(xp), ry = detail::ray_pixel_index(yp);
    result.evidence = rx >= 0 && ry >= 0 && rx < g.width && ry < g.height &&
                      pyramid.at(0, rx, ry) >= 0;
  }

  std::int16_t best = 0;  // largest obstacle d found so far (0: none)
  bool blocked = false;
  const int top = pyramid.top_level();
  const int unit = 1 << top;

  // Only top cells that meet the bounding box of the largest ellipse (that of the image's
  // nearest point) can hold an obstacle.
  const double t_max = threshold(pyramid.max_value());
  if (pyramid.max_value() > 0 && t_max >= 0) {
    const double half_w = std::sqrt(t_max / inv_ax), half_h = std::sqrt(t_max / inv_ay);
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
    for (int tj = j0; tj <= j1 && !blocked; ++tj) {
      for (int ti = i0; ti <= i1 && !blocked; ++ti) {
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
          const double near_dx = std::max({0.0, x0 - xp, xp - x1});
          const double near_dy = std::max({0.0, y0 - yp, yp - y1});
          if (q_of(near_dx, near_dy) > t) {  // entirely outside the ellipse of d
            on_cell(c.level, c.i, c.j, CellOutcome::kOutside);
            continue;
          }
          const double far_dx = std::max(std::abs(xp - x0), std::abs(xp - x1));
          const double far_dy = std::max(std::abs(yp - y0), std::abs(yp - y1));
          if (c.level == 0 || q_of(far_dx, far_dy) <= t) {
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
      }
    }
  }

  if (best > 0) {
    result.evidence = true;
    result.obstacle_distance_m = detail::depth_of(best, g);
  }
  result.free = !blocked && result.evidence;
  return result;
}

/// The pyramid search without a cell visitor (see above).
inline CorridorResult test_corridor(const DisparityPyramid& pyramid, const StereoGeometry& g,
                                    const CorridorQuery& q) {
  return test_corridor(pyramid, g, q, [](int, int, int, CellOutcome) {});
}

}  // namespace depthavoid
