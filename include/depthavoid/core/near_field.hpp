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
//      than `max_age_s` or farther than `range_m`, and those the current frame observes again:
//      every pixel of the point's footprint (its widened sphere's image) lies in the image,
//      outside the blind columns, and holds a finite depth at or beyond the sphere's near end
//      (an obstacle still there comes back in step 2). An invalid pixel, a sky pixel or a
//      nearer surface in the footprint keeps the point: the obstacle behind it was not seen;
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
// No allocation once constructed: the points live in two buffers of `capacity` points. When they
// are full, what the current frame sees goes first (its farthest cells; the pyramid of the
// current frame holds them anyway), then the oldest kept points.
// A frame without a pose (age_without_pose) keeps every point in the camera frame of the last
// pose, each widened by how far the vehicle may have moved and turned since: the memory then
// blocks more, never less.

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
  /// Points remembered at most (when full, the current frame's farthest go first, then the
  /// oldest): about 40 bytes each.
  int capacity = 8192;
  /// °/s: the fastest the camera may turn between two frames, for frames without a pose: each
  /// point is widened by its distance × this rate × the time since the last pose.
  double max_turn_rate_dps = 90.0;
  /// s: without any pose (a caller without odometry) the memory keeps each frame's near
  /// obstacles in the camera frame that saw them, widened at every frame by the motion and the
  /// turn the camera may have made since, and forgets them after this long: long enough that a
  /// hover that turns away from a trunk does not fly into it the next frame, short enough that
  /// the widened points (which soon block every near corridor) let a hovering vehicle go again.
  double max_age_without_pose_s = 2.0;

  void validate() const {
    if (!(range_m > 0) || !std::isfinite(range_m))
      detail::fail("NearFieldConfig.range_m = ", range_m, " must be finite and > 0 m");
    if (!(max_age_s > 0)) detail::fail("NearFieldConfig.max_age_s = ", max_age_s, " must be > 0 s");
    if (!(cell_size_m > 0) || !std::isfinite(cell_size_m)) {
      detail::fail("NearFieldConfig.cell_size_m = ", cell_size_m, " must be finite and > 0 m");
    }
    detail::require_in_range("NearFieldConfig.capacity", capacity, 1, 1 << 22);
    detail::require_in_range("NearFieldConfig.max_turn_rate_dps", max_turn_rate_dps, 0.0, 3600.0, " deg/s");
    detail::require_in_range("NearFieldConfig.max_age_without_pose_s", max_age_without_pose_s, 0.0, 3600.0, " s");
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
    in_camera_frame_ = false;
    last_add_time_s_ = -std::numeric_limits<double>::infinity();
    last_time_s_ = -std::numeric_limits<double>::infinity();
    last_pose_time_s_ = -std::numeric_limits<double>::infinity();
  }

  /// Steps 1 and 2 for one frame. `filtered` is the frame's cleaned depth image (blind columns
  /// already invalid), `pyramid` built from it; `unseen_left/right` the blind columns. A
  /// timestamp earlier than the previous frame's forgets everything first.
  void update(const CameraPose& pose, double timestamp_s, const DepthImage& filtered, const DisparityPyramid& pyramid,
              const StereoGeometry& g, int unseen_left, int unseen_right) {
    if (timestamp_s < last_time_s_) reset();
    const double previous_time_s = last_time_s_;
    last_time_s_ = timestamp_s;
    last_pose_ = pose;
    last_pose_time_s_ = timestamp_s;
    const Eigen::Matrix3d R_cam_world = pose.R_world_cam.transpose();
    const double range2 = config_.range_m * config_.range_m;
    kept_cam_.clear();
    kept_widening_.clear();
    next_.clear();
    if (in_camera_frame_) {
      // Points kept without a pose, in the camera frame of the previous frame: placed with this
      // pose, as if the camera had not moved, and widened by what it may have done since.
      const double dt = std::isfinite(previous_time_s) ? std::max(0.0, timestamp_s - previous_time_s) : 0.0;
      const double turn = turn_bound_rad(dt);
      for (RememberedPoint& p : points_) {
        p.widening_m = static_cast<float>(p.widening_m + turn * p.p_world.norm());
        p.p_world = pose.R_world_cam * p.p_world + pose.t_world_cam;
      }
      in_camera_frame_ = false;
    }
    // Step 1: the earlier points, in the current camera frame.
    long budget = kMaxObservedPixels;
    for (const RememberedPoint& p : points_) {
      if (timestamp_s - p.time_s > config_.max_age_s) continue;
      const Eigen::Vector3d c = R_cam_world * (p.p_world - pose.t_world_cam);
      if (c.squaredNorm() > range2) continue;
      if (observed_again(c, p.widening_m, filtered, g, unseen_left, unseen_right, budget)) continue;
      next_.push_back(p);
      kept_cam_.push_back(c);
      kept_widening_.push_back(p.widening_m);
    }
    add_fresh(pose, timestamp_s, pyramid, g);
    merge_fresh(pose.t_world_cam);
    in_camera_frame_ = false;
  }

  /// A frame without a pose while the memory has had none (a caller without odometry), before
  /// its decision: the points stay in the camera frame of the frame that saw them, and at every
  /// frame each is widened by how far the camera may have moved (speed·dt + acceleration·dt²/2)
  /// and turned (its distance × `max_turn_rate_dps` × dt, dt the time since the previous frame);
  /// points older than `max_age_without_pose_s` are forgotten. Nothing is forgotten by
  /// observation: a pixel cannot be placed against a point whose direction is that uncertain.
  /// add_without_pose() adds a hover frame's near obstacles. A later frame with a pose places
  /// the points with that pose.
  void age_in_camera_frame(double timestamp_s, double speed_mps, double acceleration_mps2) {
    if (timestamp_s < last_time_s_ || !in_camera_frame_) reset();
    const double dt = std::isfinite(last_time_s_) ? timestamp_s - last_time_s_ : 0.0;
    last_time_s_ = timestamp_s;
    in_camera_frame_ = true;
    const double turn = turn_bound_rad(dt);
    const double spread = speed_mps * dt + 0.5 * acceleration_mps2 * dt * dt;
    kept_cam_.clear();
    kept_widening_.clear();
    next_.clear();
    for (const RememberedPoint& p : points_) {
      if (timestamp_s - p.time_s > config_.max_age_without_pose_s) continue;
      RememberedPoint q = p;
      const double distance = p.p_world.norm();
      q.widening_m = static_cast<float>(p.widening_m + spread + turn * distance);
      if (distance - q.widening_m > config_.range_m) continue;  // can no longer reach into range
      next_.push_back(q);
      kept_cam_.push_back(q.p_world);
      kept_widening_.push_back(q.widening_m);
    }
    points_.swap(next_);
  }

  /// After age_in_camera_frame() and the frame's decision: adds the frame's near obstacles (step
  /// 2) in its camera frame, unless the last frame that added did so less than a quarter of
  /// max_age_without_pose_s ago. The avoider calls it for frames that hover: the hover is where a
  /// vehicle without odometry turns in place beside what stopped it (docs/algorithm.md, "Without
  /// a pose").
  void add_without_pose(double timestamp_s, const DisparityPyramid& pyramid, const StereoGeometry& g) {
    if (!in_camera_frame_ || timestamp_s != last_time_s_) {
      detail::fail("NearFieldMemory::add_without_pose: call age_in_camera_frame(", timestamp_s, ") first");
    }
    // A long hover adds the same obstacles frame after frame: one frame's every quarter of
    // max_age_without_pose_s keeps them fresh without piling up copies.
    if (timestamp_s - last_add_time_s_ < 0.25 * config_.max_age_without_pose_s) return;
    last_add_time_s_ = timestamp_s;
    next_.assign(points_.begin(), points_.end());
    add_fresh(CameraPose{}, timestamp_s, pyramid, g);  // the identity: camera coordinates
    merge_fresh(Eigen::Vector3d::Zero());
  }

  /// Whether the points are in the camera frame of the last frame (no pose has been given yet).
  bool in_camera_frame() const { return in_camera_frame_; }

  /// A frame without a camera pose (after at least one with): every point that is not too old is
  /// kept in the camera frame of the last pose, widened by how far the camera may have moved
  /// (speed·t + acceleration·t²/2 over the time t since the last pose) and turned (its distance ×
  /// `max_turn_rate_dps` × t), so that step 3 blocks at least what it blocked at the last pose.
  /// Nothing is added or forgotten by observation (the frame's pixels cannot be placed).
  void age_without_pose(double timestamp_s, double speed_mps, double acceleration_mps2) {
    if (timestamp_s < last_time_s_) reset();
    last_time_s_ = timestamp_s;
    kept_cam_.clear();
    kept_widening_.clear();
    if (!std::isfinite(last_pose_time_s_)) return;
    const double dt = std::max(0.0, timestamp_s - last_pose_time_s_);
    const double turn = turn_bound_rad(dt);
    const Eigen::Matrix3d R_cam_world = last_pose_.R_world_cam.transpose();
    const double spread = speed_mps * dt + 0.5 * acceleration_mps2 * dt * dt;
    const double reach = config_.range_m + spread;
    for (const RememberedPoint& p : points_) {
      if (timestamp_s - p.time_s > config_.max_age_s) continue;
      const Eigen::Vector3d c = R_cam_world * (p.p_world - last_pose_.t_world_cam);
      const double distance = c.norm();
      if (distance > reach) continue;
      kept_cam_.push_back(c);
      kept_widening_.push_back(static_cast<float>(p.widening_m + spread + turn * distance));
    }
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
  /// Whether an update with a pose has happened since the last reset (age_without_pose needs one).
  bool has_pose() const { return std::isfinite(last_pose_time_s_); }

  /// Pixels step 1 reads at most per frame to decide whether points were observed again; the
  /// points beyond it are kept (a bound on the time, not on safety).
  static constexpr long kMaxObservedPixels = 1L << 18;

 private:
  // Step 1's test: every pixel of the footprint of the sphere of radius w around c (camera
  // frame) lies in the image outside the blind columns and holds a finite depth (not sky, not
  // invalid) at or beyond the sphere's near end. `budget` counts the pixels read.
  static bool observed_again(const Eigen::Vector3d& c, double w, const DepthImage& filtered, const StereoGeometry& g,
                             int unseen_left, int unseen_right, long& budget) {
    const double z_near = c.z() - w;
    if (!(z_near > 0)) return false;  // the sphere reaches behind the image plane
    const Eigen::Vector2d px = g.pixel_from_point(c);
    const double rho = g.focal_px * w / z_near + 1.0;  // px, the sphere's image and a pixel's margin
    const double x0 = std::floor(px.x() - rho), x1 = std::ceil(px.x() + rho);
    const double y0 = std::floor(px.y() - rho), y1 = std::ceil(px.y() + rho);
    if (!(x0 >= unseen_left && x1 < g.width - unseen_right && y0 >= 0 && y1 < g.height)) return false;
    const long area = static_cast<long>(x1 - x0 + 1) * static_cast<long>(y1 - y0 + 1);
    if (area > budget) return false;
    budget -= area;
    // A depth at or beyond the near end is a raw disparity at or below its disparity.
    const double d_near = DepthImage::kSubpixel * g.disparity_from_depth(z_near);
    for (int y = static_cast<int>(y0); y <= static_cast<int>(y1); ++y) {
      const std::int16_t* row = filtered.row(y);
      for (int x = static_cast<int>(x0); x <= static_cast<int>(x1); ++x) {
        if (row[x] <= 0 || row[x] > d_near) return false;
      }
    }
    return true;
  }

  // Step 2: the current frame's near obstacles into fresh_ (at most `capacity`): a descent of the
  // pyramid from its top level that stops at cells no wider than cell_size_m at their nearest
  // depth (or at level 0), one point per such cell.
  // The largest turn (rad) the camera may make in dt at max_turn_rate_dps, as a factor of a point's
  // distance: a turn by θ moves a point by 2·sin(θ/2)·distance ≤ min(θ, 2)·distance.
  double turn_bound_rad(double dt) const {
    return std::min(config_.max_turn_rate_dps * 3.14159265358979323846 / 180.0 * dt, 2.0);
  }

  // Adds fresh_ to next_ and makes that the memory. Full: what the current frame sees goes
  // first, its farthest cells from `eye` first (fresh_ holds at most `capacity`). The kept points
  // (next_) are a subset of the previous points, so they alone never exceed the capacity.
  void merge_fresh(const Eigen::Vector3d& eye) {
    const size_t capacity = static_cast<size_t>(config_.capacity);
    const size_t room = capacity - std::min(capacity, next_.size());
    if (fresh_.size() > room) {
      const auto nearer = [&](const RememberedPoint& a, const RememberedPoint& b) {
        const double da = (a.p_world - eye).squaredNorm(), db = (b.p_world - eye).squaredNorm();
        return da != db ? da < db : a.widening_m < b.widening_m;
      };
      const auto cut = fresh_.begin() + static_cast<std::ptrdiff_t>(room);
      std::nth_element(fresh_.begin(), cut, fresh_.end(), nearer);
      fresh_.erase(cut, fresh_.end());
    }
    next_.insert(next_.end(), fresh_.begin(), fresh_.end());
    points_.swap(next_);
  }

  void add_fresh(const CameraPose& pose, double timestamp_s, const DisparityPyramid& pyramid, const StereoGeometry& g) {
    const double range2 = config_.range_m * config_.range_m;
    const size_t capacity = static_cast<size_t>(config_.capacity);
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
  }

  NearFieldConfig config_;
  std::vector<RememberedPoint> points_, next_, fresh_;
  std::vector<Eigen::Vector3d> kept_cam_;
  std::vector<float> kept_widening_;
  double last_time_s_ = -std::numeric_limits<double>::infinity();
  bool in_camera_frame_ = false;  // points_ hold camera coordinates of the last frame (no pose yet)
  double last_add_time_s_ = -std::numeric_limits<double>::infinity();   // add_without_pose's last
  CameraPose last_pose_;                                                // of the last update with a pose
  double last_pose_time_s_ = -std::numeric_limits<double>::infinity();  // its timestamp; -inf: none
};

}  // namespace depthavoid
