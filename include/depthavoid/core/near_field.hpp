#pragma once
// NearFieldMemory — what the camera saw near the vehicle in earlier frames (safe model).
//
// The safe corridor model requires a corridor to be observed from z_near to τ in the current
// frame; nearer than z_near its cross-section is wider than the field of view, so there the
// vehicle must rely on earlier frames (docs/algorithm.md, section 6.8.5). A vehicle that hovers
// and yaws next to a trunk turns it out of the image, or into the matcher's blind columns, and a
// corridor beside it then looks free. With the camera's pose in a fixed (odometry) frame the
// avoider remembers obstacle points within `range_m` of the camera: each frame it
//   1. moves the points of earlier frames into the current camera frame, forgets those older
//      than `max_age_s` or farther than `range_m`, and those the current frame observes again
//      (their pixel, outside the blind columns, holds a valid depth or sky: the current frame's
//      depth supersedes them; an obstacle still there comes back in step 2);
//   2. adds the current frame's obstacles nearer than `range_m`: one point per pyramid cell no
//      wider than `cell_size_m` at its nearest depth (the cell's nearest depth at its centre,
//      widened by half the cell's diagonal at that depth);
//   3. blocks a corridor when a point kept from an earlier frame reaches into its cylinder
//      (distance from the ray ≤ r + widening, along-ray distance within [0, τ] ± widening) — a
//      test in 3-D, beside the pyramid's test of the current frame.
// Each cell's nearest point stands for the whole cell as that frame saw it: any pixel of the cell
// lies behind a point within the widening of the remembered one, so a cylinder from the same
// viewpoint that holds the pixel holds a point near the remembered one too (a cylinder from the
// camera is convex and holds the camera). From another viewpoint this holds for each cell's
// nearest surface; what was hidden behind it was never seen.
// No allocation once constructed: the points live in two buffers of `capacity` points; when
// they are full the oldest points go first.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

struct NearFieldConfig {
  /// Remember near obstacles across frames (safe model, frames that carry a camera pose).
  bool enabled = true;
  /// m: obstacle points within this distance of the camera are remembered. Must cover the
  /// part of a corridor nearer than z_near: at least √(z_near² + r²) (5.2 m for the defaults);
  /// the default leaves room for the path offset of a turn.
  double range_m = 10.0;
  /// s: points older than this are forgotten (odometry drifts; obstacles move). Frames with
  /// timestamp 0 throughout never age.
  double max_age_s = 20.0;
  /// m: each remembered point stands for a cell of the image no wider than this at its nearest
  /// depth (the pyramid's cells, split until they are); the point is widened by half the
  /// cell's diagonal. Smaller: more points, less widening.
  double cell_size_m = 0.2;
  /// Points remembered at most (the oldest go first): about 40 bytes each.
  int capacity = 8192;

  void validate() const {
    if (!(range_m > 0) || !std::isfinite(range_m))
      detail::fail("NearFieldConfig.range_m = ", range_m, " must be finite and > 0 m");
    if (!(max_age_s > 0)) detail::fail("NearFieldConfig.max_age_s = ", max_age_s, " must be > 0 s");
    if (!(cell_size_m > 0) || !std::isfinite(cell_size_m)) {
      detail::fail("NearFieldConfig.cell_size_m = ", cell_size_m, " must be finite and > 0 m");
    }
    detail::require_in_range("NearFieldConfig.capacity", capacity, 1, 1 << 22);
  }
};

/// One remembered obstacle point.
struct RememberedPoint {
  Eigen::Vector3d p_world;  ///< m, in the pose's world frame
  float widening_m = 0;     ///< m: how far the obstacle may reach beyond the point
  double time_s = 0;        ///< timestamp of the frame that saw it
};

/// The memory of one camera (ObstacleAvoider holds one). Not thread-safe: update() and reset()
/// change it, so use one memory from one thread at a time. The const members
/// (nearest_in_cylinder() and the accessors) only read it and may run on several threads at
/// once while no thread calls update() or reset(). No static or global state: distinct memories
/// may be used on distinct threads.
class NearFieldMemory {
 public:
  explicit NearFieldMemory(const NearFieldConfig& config = {}) : config_(config) {
    config_.validate();
    const size_t n = static_cast<size_t>(config_.capacity);
    points_.reserve(n);
    next_.reserve(n);
    fresh_.reserve(n);
    kept_cam_.reserve(n);
    kept_widening_.reserve(n);
  }

  const NearFieldConfig& config() const { return config_; }

  /// Forgets every point.
  void reset() {
    points_.clear();
    kept_cam_.clear();
    kept_widening_.clear();
    last_time_s_ = -std::numeric_limits<double>::infinity();
  }

  /// Steps 1 and 2 for one frame. `filtered` is the frame's cleaned depth image (blind columns
  /// already invalid), `pyramid` built from it; `unseen_left/right` the blind columns. A
  /// timestamp earlier than the previous frame's forgets everything first.
  void update(const CameraPose& pose, double timestamp_s, const DepthImage& filtered, const DisparityPyramid& pyramid,
              const StereoGeometry& g, int unseen_left, int unseen_right) {
    if (timestamp_s < last_time_s_) reset();
    last_time_s_ = timestamp_s;
    const Eigen::Matrix3d R_cam_world = pose.R_world_cam.transpose();
    const double range2 = config_.range_m * config_.range_m;
    const size_t capacity = static_cast<size_t>(config_.capacity);
    kept_cam_.clear();
    kept_widening_.clear();
    next_.clear();
    // Step 1: the earlier points, in the current camera frame.
    for (const RememberedPoint& p : points_) {
      if (timestamp_s - p.time_s > config_.max_age_s) continue;
      const Eigen::Vector3d c = R_cam_world * (p.p_world - pose.t_world_cam);
      if (c.squaredNorm() > range2) continue;
      if (c.z() > 0) {
        const Eigen::Vector2d px = g.pixel_from_point(c);
        if (g.contains(px.x(), px.y())) {
          const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
          if (x >= unseen_left && x < g.width - unseen_right && DepthImage::is_valid(filtered.row(y)[x])) {
            continue;  // observed again: the current depth supersedes it
          }
        }
      }
      next_.push_back(p);
      kept_cam_.push_back(c);
      kept_widening_.push_back(p.widening_m);
    }
    // Step 2: the current frame's near obstacles, after the kept points (the oldest first): a
    // descent of the pyramid from its top level that stops at cells no wider than cell_size_m
    // at their nearest depth (or at level 0), one point per such cell.
    fresh_.clear();
    const double min_disparity = g.disparity_from_depth(config_.range_m);
    struct Cell {
      int level, i, j;
    };
    std::array<Cell, 4 * (DisparityPyramid::kMaxTopLevel + 1)> stack;
    const int top = pyramid.top_level();
    for (int tj = 0; tj < pyramid.height(top); ++tj) {
      for (int ti = 0; ti < pyramid.width(top); ++ti) {
        size_t n = 0;
        stack[n++] = {top, ti, tj};
        while (n > 0 && fresh_.size() < capacity) {
          const Cell cell = stack[--n];
          const std::int16_t d = pyramid.at(cell.level, cell.i, cell.j);
          if (d <= 0 || DepthImage::disparity_px(d) < min_disparity) continue;  // nothing near in it
          const double z = g.depth_from_disparity(DepthImage::disparity_px(d));
          if (!(z > 0) || !std::isfinite(z)) continue;
          const int side = 1 << cell.level;
          if (cell.level > 0 && side * z / g.focal_px > config_.cell_size_m) {
            for (int c = 3; c >= 0; --c) {  // the four children that exist, in row order
              const int ci = 2 * cell.i + (c & 1), cj = 2 * cell.j + (c >> 1);
              if (ci < pyramid.width(cell.level - 1) && cj < pyramid.height(cell.level - 1)) {
                stack[n++] = {cell.level - 1, ci, cj};
              }
            }
            continue;
          }
          // The centre of the cell's part inside the image; every pixel of it is within half
          // the cell's diagonal of there.
          const int x0 = cell.i * side, y0 = cell.j * side;
          const double x_px = 0.5 * (x0 + std::min(x0 + side, g.width) - 1);
          const double y_px = 0.5 * (y0 + std::min(y0 + side, g.height) - 1);
          const Eigen::Vector3d c = g.point_from_pixel(x_px, y_px, z);
          if (c.squaredNorm() > range2) continue;
          // Half the diagonal at depth z is (√2/2)·side·z/f metres; |c| ≥ z keeps it
          // conservative off the axis. Pixels of the cell that are farther lie behind this
          // nearest point: a cylinder from the camera (convex, holding the camera) that holds
          // them holds their nearer ray point, within the widening of this one, too.
          const double widening = 0.5 * std::sqrt(2.0) * side * c.norm() / g.focal_px;
          fresh_.push_back({pose.R_world_cam * c + pose.t_world_cam, static_cast<float>(widening), timestamp_s});
        }
      }
    }
    // Full: the oldest kept points go first.
    if (next_.size() + fresh_.size() > capacity) {
      const auto drop = static_cast<std::ptrdiff_t>(next_.size() + fresh_.size() - capacity);
      next_.erase(next_.begin(), next_.begin() + drop);
      kept_cam_.erase(kept_cam_.begin(), kept_cam_.begin() + drop);
      kept_widening_.erase(kept_widening_.begin(), kept_widening_.begin() + drop);
    }
    next_.insert(next_.end(), fresh_.begin(), fresh_.end());
    points_.swap(next_);
  }

  /// Step 3: the nearest along-ray distance (m) at which a point kept from an earlier frame may
  /// reach into the cylinder of radius `radius_m` around the ray `u_cam` (unit, camera frame of
  /// the last update) between 0 and `max_distance_m`; +inf when none. A point of widening w
  /// counts when it lies within radius + w of the ray's line and its along-ray distance t has
  /// t + w ≥ 0 and t − w ≤ max_distance_m; it reports max(t − w, 0), a lower bound on where the
  /// obstacle it stands for begins.
  double nearest_in_cylinder(const Eigen::Vector3d& u_cam, double radius_m, double max_distance_m) const {
    double nearest = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < kept_cam_.size(); ++k) {
      const Eigen::Vector3d& c = kept_cam_[k];
      const double w = kept_widening_[k];
      const double t = c.dot(u_cam);
      if (t + w < 0 || t - w > max_distance_m || t - w >= nearest) continue;
      const double reach = radius_m + w;
      if (c.squaredNorm() - t * t <= reach * reach) nearest = std::max(t - w, 0.0);
    }
    return nearest;
  }

  /// Points kept from earlier frames, in the camera frame of the last update (what step 3 tests).
  const std::vector<Eigen::Vector3d>& kept_points_cam() const { return kept_cam_; }
  /// Every remembered point (the kept ones first, then the last frame's), world frame.
  const std::vector<RememberedPoint>& points() const { return points_; }

 private:
  NearFieldConfig config_;
  std::vector<RememberedPoint> points_, next_, fresh_;
  std::vector<Eigen::Vector3d> kept_cam_;
  std::vector<float> kept_widening_;
  double last_time_s_ = -std::numeric_limits<double>::infinity();
};

}  // namespace depthavoid
