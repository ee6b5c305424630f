// ObstacleAvoider (obstacle_avoider.hpp): the decision steps of paper §4.3.4.

#include "depthavoid/core/obstacle_avoider.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Dense>

namespace depthavoid {
namespace {

using Clock = std::chrono::steady_clock;

double micros(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

/// The config's checks that need the geometry: the blind columns fit into the image.
void require_columns_fit(const AvoiderConfig& c, const StereoGeometry& g) {
  const UnseenColumns& u = c.unseen_columns;
  if (u.left + u.right > g.width) {
    detail::fail("AvoiderConfig.unseen_columns.left + right = ", u.left + u.right, " px exceeds the image width ",
                 g.width, " px");
  }
}

void require_finite_positive(const char* field, double v, const char* unit) {
  if (!(v > 0) || !std::isfinite(v)) detail::fail("AvoiderConfig.", field, " = ", v, " must be finite and > 0", unit);
}

/// The plausible upper end of a field (docs/formats.md, the config table): beyond it the value
/// is a unit mistake or nonsense (a radius of 1e300 m), and the arithmetic would leave the range
/// the tests cover.
void require_at_most(const char* field, double v, double max, const char* unit) {
  if (!(v <= max))
    detail::fail("AvoiderConfig.", field, " = ", v, unit, " is above ", max, unit, ", the most it may be");
}

void validate_stages(const StagesConfig& s) {
  s.speck.validate();
  s.sky.validate();
  s.tracker.validate();
  s.unmatched.validate("AvoiderConfig.stages.unmatched");
  const NearFieldConfig& n = s.near_field;
  n.validate();
  // Plausible ranges (docs/formats.md): every distance, speed and time a vehicle can have.
  require_at_most("stages.near_field.range_m", n.range_m, 1000.0, " m");
  require_at_most("stages.near_field.max_age_s", n.max_age_s, 3600.0, " s");
  require_at_most("stages.near_field.cell_size_m", n.cell_size_m, 100.0, " m");
  // The near field's memory is 148 bytes a point: at most 2^20 points (148 MiB) in the avoider.
  require_at_most("stages.near_field.capacity", n.capacity, 1 << 20, "");
}

void validate_selection(const SelectionConfig& s) {
  detail::require_in_range("AvoiderConfig.selection.pyramid_top_level", s.pyramid_top_level, 0,
                           DisparityPyramid::kMaxTopLevel);
  s.quadtree.validate(s.pyramid_top_level);
  s.ring.validate();
  const CostWeights& w = s.cost;
  w.validate();
  require_at_most("selection.cost.distance_cap_m", w.distance_cap_m, 1e6, " m");
  require_at_most("selection.cost.azimuth_per_rad", w.azimuth_per_rad, 1e6, " /rad");
  require_at_most("selection.cost.elevation_per_rad", w.elevation_per_rad, 1e6, " /rad");
  require_at_most("selection.cost.distance_per_m", std::abs(w.distance_per_m), 1e6, " /m (in magnitude)");
  const SelectionBudget& b = s.budget;
  detail::require_in_range("AvoiderConfig.selection.budget.max_corridor_tests", b.max_corridor_tests, 0, 1 << 24,
                           " (0: no limit)");
  if (!(b.max_selection_us >= 0) || !std::isfinite(b.max_selection_us)) {
    detail::fail("AvoiderConfig.selection.budget.max_selection_us = ", b.max_selection_us,
                 " must be finite and >= 0 (0: no limit)");
  }
  require_at_most("selection.budget.max_selection_us", b.max_selection_us, 1e7, " us");
}

}  // namespace

const char* to_string(DecisionSource source) {
  switch (source) {
    case DecisionSource::kGoal: return "goal";
    case DecisionSource::kVelocity: return "velocity";
    case DecisionSource::kTracked: return "tracked";
    case DecisionSource::kRing: return "ring";
    case DecisionSource::kQuadtree: return "quadtree";
    case DecisionSource::kHover: return "hover";
  }
  return "unknown";
}

const char* to_string(YawHint hint) {
  switch (hint) {
    case YawHint::kNone: return "none";
    case YawHint::kLeft: return "left";
    case YawHint::kRight: return "right";
  }
  return "unknown";
}

void AvoiderConfig::validate() const {
  const CorridorConfig& c = corridor;
  require_finite_positive("corridor.decision_distance_m", c.decision_distance_m, " m");
  require_at_most("corridor.decision_distance_m", c.decision_distance_m, 1000.0, " m");
  require_finite_positive("corridor.radius_m", c.radius_m, " m");
  require_at_most("corridor.radius_m", c.radius_m, 100.0, " m");
  c.validate_rule("AvoiderConfig.corridor");
  require_at_most("corridor.near_distance_m", c.near_distance_m, 1000.0, " m");
  const double target_m = selection.target_distance_m;
  require_finite_positive("selection.target_distance_m", target_m, " m");
  if (target_m > c.decision_distance_m) {
    detail::fail("AvoiderConfig.selection.target_distance_m = ", target_m,
                 " m must be <= corridor.decision_distance_m = ", c.decision_distance_m,
                 " m (a target beyond tau lies where no obstacle was looked for)");
  }
  vehicle.validate();
  detail::require_rigid("AvoiderConfig.mount (R_vehicle_cam, t_vehicle_cam)", mount.R_vehicle_cam, mount.t_vehicle_cam);
  require_at_most("mount.t_vehicle_cam", mount.t_vehicle_cam.cwiseAbs().maxCoeff(), 1000.0, " m (per coordinate)");
  validate_stages(stages);
  detail::require_in_range("AvoiderConfig.unseen_columns.left", unseen_columns.left, 0, 1 << 15, " px");
  detail::require_in_range("AvoiderConfig.unseen_columns.right", unseen_columns.right, 0, 1 << 15, " px");
  validate_selection(selection);
  require_finite_positive("frames.max_gap_s", frames.max_gap_s, " s");
  require_finite_positive("frames.max_age_s", frames.max_age_s, " s");
  require_at_most("frames.max_gap_s", frames.max_gap_s, 3600.0, " s");
  require_at_most("frames.max_age_s", frames.max_age_s, 3600.0, " s");
}

ObstacleAvoider::ObstacleAvoider(const StereoGeometry& geometry, const AvoiderConfig& config)
    : geometry_(geometry), config_(config), memory_(config.stages.near_field) {
  geometry_.validate();
  config_.validate();
  require_columns_fit(config_, geometry_);
  last_context_.corridor = config_.corridor;
  last_context_.limits = config_.vehicle;
  ring_ = RingPattern(config_.selection.ring);
  tracker_ = TargetTracker(config_.stages.tracker);
  size_buffers();
}

void ObstacleAvoider::size_buffers() {
  // Everything a frame needs is sized (and touched) here, so that the first frame costs what
  // the others do (docs/performance.md, "The first frame").
  filtered_ = DepthImage(geometry_.width, geometry_.height);
  speck_ws_.reserve(geometry_.width, geometry_.height);
  sky_ws_.reserve(geometry_.width, geometry_.height);
  gray_.create(geometry_.height, geometry_.width, CV_8UC1);  // a colour left image's gray
  tracker_.reserve(geometry_.width, geometry_.height);
  pyramid_.build(filtered_, config_.selection.pyramid_top_level);
  const size_t quadtree_max = max_quadtree_candidates(pyramid_, config_.selection.quadtree);
  const size_t ring_max = std::max(ring_.offsets(1).size(), ring_.offsets(2).size());
  quadtree_candidates_.reserve(quadtree_max);
  ring_candidates_.reserve(ring_max);
  order_.reserve(std::max(quadtree_max, ring_max));
  tested_.reserve(quadtree_max + ring_.offsets(1).size() + ring_.offsets(2).size() + 4);
}

void ObstacleAvoider::reset() {
  target_px_.reset();
  tracker_.reset();
  hovering_ = false;
  held_hint_ = YawHint::kNone;
  memory_.reset();
  last_timestamp_s_.reset();
}

void ObstacleAvoider::set_config(const AvoiderConfig& config) {
  config.validate();
  require_columns_fit(config, geometry_);
  const AvoiderConfig old = config_;
  config_ = config;
  // query_for() between frames: the new rule and vehicle, the last frame's velocity and τ.
  last_context_.corridor = config_.corridor;
  last_context_.limits = config_.vehicle;
  const SelectionConfig &was = old.selection, &is = config.selection;
  const bool ring_changed =
      was.ring.step1_spacing_px != is.ring.step1_spacing_px || was.ring.step2_spacing_px != is.ring.step2_spacing_px ||
      was.ring.step1_radius_px != is.ring.step1_radius_px || was.ring.step2_radius_px != is.ring.step2_radius_px;
  if (ring_changed) ring_ = RingPattern(config_.selection.ring);
  if (ring_changed || was.pyramid_top_level != is.pyramid_top_level ||
      was.quadtree.max_level != is.quadtree.max_level || was.quadtree.min_level != is.quadtree.min_level) {
    size_buffers();
  }
  const TrackerConfig &a = old.stages.tracker, &b = config.stages.tracker;
  if (a.window_px != b.window_px || a.pyramid_levels != b.pyramid_levels || a.max_iterations != b.max_iterations ||
      a.epsilon_px != b.epsilon_px || a.max_forward_backward_error_px != b.max_forward_backward_error_px) {
    tracker_ = TargetTracker(config_.stages.tracker);
    tracker_.reserve(geometry_.width, geometry_.height);
    target_px_.reset();
  }
  const NearFieldConfig &m = old.stages.near_field, &n = config.stages.near_field;
  if (m.range_m != n.range_m || m.max_age_s != n.max_age_s || m.cell_size_m != n.cell_size_m ||
      m.capacity != n.capacity) {
    memory_ = NearFieldMemory(config_.stages.near_field);
  }
}

double ObstacleAvoider::corridor_radius(const FrameContext& ctx, double x_px, double y_px) const {
  if (ctx.corridor.model == CorridorModel::kPaper) return ctx.corridor.radius_m;
  return ctx.corridor.radius_m + path_offset_m(ctx.limits, ctx.v_cam, geometry_.point_from_pixel(x_px, y_px, 1.0));
}

CorridorQuery ObstacleAvoider::query_for(double x_px, double y_px) const {
  const FrameContext& ctx = last_context_;
  const double tau = ctx.tau() > 0 ? ctx.tau() : ctx.corridor.decision_distance_m;  // before the first frame
  return {x_px, y_px, corridor_radius(ctx, x_px, y_px), tau};
}

GoalSearchConfig ObstacleAvoider::goal_search(const FrameContext& ctx) const {
  return {ctx.corridor.model, ctx.corridor.near_distance_m, config_.unseen_columns.left, config_.unseen_columns.right};
}

bool ObstacleAvoider::budget_left(const FrameContext& ctx, Decision& decision) const {
  if (decision.budget_exhausted) return false;
  const bool tests_spent = config_.selection.budget.max_corridor_tests > 0 &&
                           decision.counts.corridors_tested >= config_.selection.budget.max_corridor_tests;
  const bool time_spent = config_.selection.budget.max_selection_us > 0 &&
                          micros(ctx.select_start, Clock::now()) >= config_.selection.budget.max_selection_us;
  if (tests_spent || time_spent) {
    decision.budget_exhausted = true;
    return false;
  }
  return true;
}

CorridorResult ObstacleAvoider::test(const FrameContext& ctx, double x_px, double y_px, DecisionSource step,
                                     Decision& decision) {
  const CorridorQuery query{x_px, y_px, corridor_radius(ctx, x_px, y_px), ctx.tau()};
  CorridorResult r =
      test_corridor(pyramid_, geometry_, ctx.corridor, query, ctx.slices, [](int, int, int, CellOutcome) {});
  if (ctx.memory_active) {
    // Near-field memory: a point seen in an earlier frame, inside the cylinder before τ, blocks
    // it (its distance is the depth of the axis point beside it, like the pyramid's).
    const Eigen::Vector3d u = geometry_.ray_direction(x_px, y_px);
    const double t = memory_.nearest_in_cylinder(u, query.radius_m, query.decision_distance_m / u.z());
    if (t * u.z() < r.obstacle_distance_m) {
      r.obstacle_distance_m = t * u.z();
      if (r.free) ++decision.counts.corridors_remembered;
      r.free = false;
    }
  }
  ++decision.counts.corridors_tested;
  if (!r.seen) ++decision.counts.corridors_unseen;
  decision.counts.cells_visited += r.cells_visited;
  if (tested_.size() < tested_.capacity()) {
    tested_.push_back({x_px, y_px, step, r.free, r.obstacle_distance_m, query.radius_m, r.seen, r.unseen_fraction});
  }
  return r;
}

double ObstacleAvoider::order_candidates(const FrameContext& ctx, const std::vector<Candidate>& candidates,
                                         const DirectionAngles& reference) {
  const CostWeights& w = config_.selection.cost;
  // A free corridor has Z > τ, so c_z·min(Z, cap) is bounded below: testing in the order of
  // this lower bound and stopping once it reaches the best cost found gives the argmin of
  // eq. 12 over all free candidates with far fewer corridor tests.
  const double distance_floor = w.distance_per_m >= 0 ? w.distance_per_m * std::min(ctx.tau(), w.distance_cap_m)
                                                      : w.distance_per_m * w.distance_cap_m;
  // The heap is keyed first by a lower bound of each candidate's key from the bounded atan2 (a
  // few multiplications instead of two library calls); best_of gives an entry that reaches the
  // top its exact key (direction_angles, as eq. 14 is written), and it sinks to its place.
  const double slack_per_key = (w.azimuth_per_rad + w.elevation_per_rad) * (2.0 * detail::kAtan2BoundedError);
  order_.clear();
  for (size_t i = 0; i < candidates.size(); ++i) {
    const Candidate& c = candidates[i];
    const DirectionAngles a =
        detail::direction_angles_bounded(ctx.R_level_cam * geometry_.point_from_pixel(c.x_px, c.y_px, 1.0));
    const double k = direction_cost(w, a, reference) + distance_floor;
    // Less the atan2 bound and a margin for the rounding of the sums (~10⁻¹⁶ of the key).
    order_.push_back({k - slack_per_key - 1e-12 * (1.0 + std::abs(k)), static_cast<std::int32_t>(i), false});
  }
  return distance_floor;
}

namespace {

/// The order of best_of's heap: (key, index), a total order, so that the candidates come out as a
/// sort would give them.
template <typename Scored>
bool before(const Scored& a, const Scored& b) {
  return a.cost_lower_bound < b.cost_lower_bound || (a.cost_lower_bound == b.cost_lower_bound && a.index < b.index);
}

/// Sinks heap[i] to its place in the binary heap heap[0, size).
template <typename Scored>
void sift_down(Scored* heap, size_t size, size_t i) {
  const Scored v = heap[i];
  for (;;) {
    size_t child = 2 * i + 1;
    if (child >= size) break;
    if (child + 1 < size && before(heap[child + 1], heap[child])) ++child;
    if (!before(heap[child], v)) break;
    heap[i] = heap[child];
    i = child;
  }
  heap[i] = v;
}

}  // namespace

ObstacleAvoider::Choice ObstacleAvoider::best_of(const FrameContext& ctx, const std::vector<Candidate>& candidates,
                                                 const Eigen::Vector3d& reference_cam, DecisionSource step,
                                                 Decision& decision) {
  decision.counts.candidates += static_cast<int>(candidates.size());
  const CostWeights& w = config_.selection.cost;
  const DirectionAngles reference = direction_angles(ctx.R_level_cam * reference_cam);
  const double distance_floor = order_candidates(ctx, candidates, reference);
  // The candidates come out in exactly the order of their exact keys (ties by index: a bound
  // equal to an exact key with a lower index is made exact first), and those never tested never
  // need it. A binary heap, not a sort: a search that stops after k of n candidates costs
  // O(n + k log n).
  Scored* heap = order_.data();
  size_t size = order_.size();
  for (size_t i = size / 2; i-- > 0;) sift_down(heap, size, i);
  Choice best;
  double best_cost = std::numeric_limits<double>::infinity();
  while (size > 0) {
    // A bound at the top that reaches the best cost: so does every exact key left.
    if (!config_.selection.test_all_candidates && heap[0].cost_lower_bound >= best_cost) break;
    if (!heap[0].exact) {  // its exact key is not below the bound: it sinks to its place
      const Candidate& c = candidates[static_cast<size_t>(heap[0].index)];
      const DirectionAngles a = direction_angles(ctx.R_level_cam * geometry_.point_from_pixel(c.x_px, c.y_px, 1.0));
      heap[0].cost_lower_bound = direction_cost(w, a, reference) + distance_floor;
      heap[0].exact = true;
      sift_down(heap, size, 0);
      continue;
    }
    if (!budget_left(ctx, decision)) break;  // the best found so far stands (or none: hover)
    const Scored s = heap[0];
    heap[0] = heap[--size];
    if (size > 0) sift_down(heap, size, 0);
    const Candidate& c = candidates[static_cast<size_t>(s.index)];
    const CorridorResult r = test(ctx, c.x_px, c.y_px, step, decision);
    if (!r.free) continue;
    const double k = s.cost_lower_bound - distance_floor + distance_cost(w, r.obstacle_distance_m);
    if (k < best_cost) {
      best_cost = k;
      best = {true, c.x_px, c.y_px, r.obstacle_distance_m};
    }
  }
  return best;
}

void ObstacleAvoider::set_target(const FrameContext& ctx, Decision& decision, DecisionSource source, double x_px,
                                 double y_px, double free_m, double max_range_m) const {
  decision.source = source;
  decision.pixel = {x_px, y_px};
  decision.free_distance_m = free_m;
  decision.free_distance_far_m = far_end(ctx, free_m);
  // Safe model: the vehicle's centre stops r short of the nearest obstacle of the corridor, at
  // the far end of its depth interval.
  const double cap =
      ctx.corridor.model == CorridorModel::kSafe ? decision.free_distance_far_m - ctx.corridor.radius_m : free_m;
  double z = std::min(config_.selection.target_distance_m, cap);
  // A range along the ray (the goal's distance) as a depth: range / |(x − cx, y − cy, f)| · f.
  const double range_cap = std::min(max_range_m, ctx.goal_distance_m);
  if (range_cap < std::numeric_limits<double>::infinity()) {
    const double dx = x_px - geometry_.cx_px, dy = y_px - geometry_.cy_px, f = geometry_.focal_px;
    z = std::min(z, range_cap * f / std::sqrt(f * f + dx * dx + dy * dy));
  }
  decision.target_cam = geometry_.point_from_pixel(x_px, y_px, z);
  decision.target_vehicle = config_.mount.R_vehicle_cam * decision.target_cam + config_.mount.t_vehicle_cam;  // eq. 18
}

double ObstacleAvoider::far_end(const FrameContext& ctx, double near_m) const {
  // The obstacle measured at the near end Z(d + σ) lies at most at Z(d − σ) (+inf when d − σ ≤ 0).
  const double sigma = ctx.corridor.model == CorridorModel::kSafe ? ctx.corridor.disparity_sigma_px : 0.0;
  if (sigma <= 0 || !std::isfinite(near_m)) return near_m;
  const double d_far = geometry_.disparity_from_depth(near_m) - 2.0 * sigma;
  return geometry_.depth_from_disparity(d_far);  // +inf at or beyond infinity
}

void ObstacleAvoider::set_hover_target(Decision& decision) const {
  decision.source = DecisionSource::kHover;
  decision.target_vehicle = Eigen::Vector3d::Zero();
  // The vehicle origin seen from the camera (+ 0.0 turns −0.0 into 0.0 for printing).
  decision.target_cam = (config_.mount.R_vehicle_cam.transpose() * (-config_.mount.t_vehicle_cam)).array() + 0.0;
  decision.free_distance_m = 0.0;
  decision.free_distance_far_m = 0.0;
}

YawHint ObstacleAvoider::yaw_hint() const {
  // Far area per image half on a coarse level: cells whose nearest point is beyond τ count
  // fully; as a tie-break, the side whose obstacles are farther (sum of capped depths).
  const int level = std::min(2, pyramid_.top_level());
  const int side = 1 << level;
  const double cap = 2.0 * config_.corridor.decision_distance_m;
  const std::int16_t dark = dark_limit(geometry_, config_.corridor.decision_distance_m);
  double far[2] = {0, 0}, depth_sum[2] = {0, 0};
  for (int j = 0; j < pyramid_.height(level); ++j) {
    for (int i = 0; i < pyramid_.width(level); ++i) {
      const std::int16_t d = pyramid_.at(level, i, j);
      if (d < 0) continue;
      const double centre_x = i * side + 0.5 * (side - 1);
      if (centre_x >= geometry_.width) continue;
      const int half = centre_x < geometry_.cx_px ? 0 : 1;
      const double z = d == 0 ? cap : std::min(cap, detail::depth_of(d, geometry_));
      depth_sum[half] += z;
      if (d <= dark) far[half] += 1;  // is_dark(d, geometry_, config_.corridor.decision_distance_m)
    }
  }
  if (far[0] != far[1]) return far[0] > far[1] ? YawHint::kLeft : YawHint::kRight;
  // The sums are accumulated in different orders for the two halves, so a mirror-symmetric scene
  // differs by rounding only: that is a tie, not a side.
  const double tie = 1e-9 * (depth_sum[0] + depth_sum[1]);
  if (std::abs(depth_sum[0] - depth_sum[1]) > tie) {
    return depth_sum[0] > depth_sum[1] ? YawHint::kLeft : YawHint::kRight;
  }
  return YawHint::kNone;
}

// ---- process(): validate → prepare → clean → pyramid → track → select → timings ------------------

void ObstacleAvoider::validate(const Frame& frame) const {
  DepthImage::check_raw(frame.depth.mat(), "ObstacleAvoider::process: frame.depth");
  if (frame.depth.width() != geometry_.width || frame.depth.height() != geometry_.height) {
    detail::fail("ObstacleAvoider::process: the depth image is ", frame.depth.width(), "x", frame.depth.height(),
                 " but the camera geometry is ", geometry_.width, "x", geometry_.height);
  }
  if (!frame.v_cam.allFinite()) {
    detail::fail("ObstacleAvoider::process: frame.v_cam = (", frame.v_cam.x(), ", ", frame.v_cam.y(), ", ",
                 frame.v_cam.z(), ") must be finite");
  }
  if (frame.pose) frame.pose->validate("ObstacleAvoider::process: frame.pose");
  if (!std::isfinite(frame.timestamp_s)) {
    detail::fail("ObstacleAvoider::process: frame.timestamp_s = ", frame.timestamp_s, " must be finite");
  }
  if (last_timestamp_s_ && frame.timestamp_s < *last_timestamp_s_) {
    detail::fail("ObstacleAvoider::process: frame.timestamp_s = ", frame.timestamp_s,
                 " s goes backwards from the previous frame's ", *last_timestamp_s_,
                 " s (feed the frames in order, or call reset() for a new sequence)");
  }
  if (frame.horizon) frame.horizon->validate("ObstacleAvoider::process: frame.horizon");
  validate_vehicle_state(frame);
  // The velocity in the camera frame (prepare() turns it again): finite and plausible.
  const Eigen::Vector3d v_cam = velocity_cam(frame);
  if (!v_cam.allFinite())
    detail::fail("ObstacleAvoider::process: frame.v_vehicle is too large to turn into the camera frame");
  if (!(v_cam.norm() <= kMaxVehicleSpeedMps)) {
    const Eigen::Vector3d& v = frame.v_vehicle ? *frame.v_vehicle : frame.v_cam;
    detail::fail("ObstacleAvoider::process: frame.", frame.v_vehicle ? "v_vehicle" : "v_cam", " = (", v.x(), ", ",
                 v.y(), ", ", v.z(), ") m/s, |v| = ", v.stableNorm(), " m/s, is faster than ", kMaxVehicleSpeedMps,
                 " m/s, the fastest velocity the avoider takes (odometry in another unit?)");
  }
}

void ObstacleAvoider::validate_vehicle_state(const Frame& frame) const {
  if (frame.v_vehicle) {
    if (!frame.v_vehicle->allFinite()) detail::fail("ObstacleAvoider::process: frame.v_vehicle must be finite");
    if (frame.v_cam != Eigen::Vector3d::Zero()) {
      detail::fail("ObstacleAvoider::process: frame.v_cam and frame.v_vehicle are both given (give one)");
    }
  }
  if (frame.gravity_vehicle && !(frame.gravity_vehicle->allFinite() && frame.gravity_vehicle->norm() > 0)) {
    detail::fail("ObstacleAvoider::process: frame.gravity_vehicle must be finite and non-zero");
  }
  if (frame.now_s && !(std::isfinite(*frame.now_s) && *frame.now_s >= frame.timestamp_s)) {
    detail::fail("ObstacleAvoider::process: frame.now_s = ", *frame.now_s,
                 " s must be finite and not before frame.timestamp_s = ", frame.timestamp_s, " s (one clock)");
  }
  if (frame.goal_direction_cam && !frame.goal_direction_cam->allFinite()) {
    detail::fail("ObstacleAvoider::process: frame.goal_direction_cam must be finite");
  }
  if (frame.goal_distance_m) {
    if (!frame.goal_direction_cam) {
      detail::fail("ObstacleAvoider::process: frame.goal_distance_m is given without frame.goal_direction_cam");
    }
    if (!(std::isfinite(*frame.goal_distance_m) && *frame.goal_distance_m > 0)) {
      detail::fail("ObstacleAvoider::process: frame.goal_distance_m = ", *frame.goal_distance_m,
                   " m must be finite and > 0");
    }
  }
}

Eigen::Vector3d ObstacleAvoider::velocity_cam(const Frame& frame) const {
  return frame.v_vehicle ? Eigen::Vector3d(config_.mount.R_vehicle_cam.transpose() * *frame.v_vehicle) : frame.v_cam;
}

// The frame's context (and `gray`: the left image in gray), or nullopt for a stale frame, whose
// decision is then a hover. Everything the decision steps share is computed here, once.
std::optional<ObstacleAvoider::FrameContext> ObstacleAvoider::prepare(const Frame& frame, const cv::Mat*& gray,
                                                                      Decision& decision) {
  FrameContext ctx;
  level_frame(frame, ctx);
  // Validates the left image's type and size against the depth image (throws Error).
  gray = &detail::gray_of(frame.left, frame.depth.size(), gray_, "ObstacleAvoider::process");
  if (!begin_frame(frame, decision)) return std::nullopt;  // stale: a hover
  ctx.corridor = config_.corridor;
  // The reaction starts the latency after now, the frame's age after the image.
  ctx.limits = config_.vehicle;
  ctx.limits.latency_s += decision.frame_age_s;
  steering(frame, ctx);
  ctx.slices = CorridorSlices(ctx.corridor.near_distance_m, decision_distance(ctx));
  decision.decision_distance_m = ctx.tau();
  // Near-field memory (safe model): frames with a camera pose; those without one after one with
  // (the memory then ages: NearFieldMemory::age_without_pose); and frames without any pose (the
  // memory keeps the near obstacles of its hovers, widened: NearFieldMemory::age_in_camera_frame).
  ctx.memory_active = ctx.corridor.model == CorridorModel::kSafe && config_.stages.near_field.enabled;
  frame.depth.mat().copyTo(filtered_.mat());  // same size: no allocation
  last_context_ = ctx;
  return ctx;
}

void ObstacleAvoider::level_frame(const Frame& frame, FrameContext& ctx) const {
  // The cost's frame: rows right, down, forward of a level camera (down = gravity, forward = the
  // optical axis made horizontal); the camera's own axes without gravity or looking straight
  // down or up.
  std::optional<Eigen::Vector3d> gravity_cam;
  if (frame.gravity_vehicle) {
    const Eigen::Vector3d down = (config_.mount.R_vehicle_cam.transpose() * *frame.gravity_vehicle).stableNormalized();
    gravity_cam = down;
    const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d forward = axis - axis.dot(down) * down;
    if (forward.norm() > 1e-6) {
      ctx.R_level_cam.row(2) = forward.normalized().transpose();
      ctx.R_level_cam.row(1) = down.transpose();
      ctx.R_level_cam.row(0) = down.cross(forward.normalized()).transpose();
    }
  }
  ctx.horizon = frame.horizon;
  if (!ctx.horizon && gravity_cam) ctx.horizon = SkyHorizon::from_gravity(*gravity_cam, geometry_);
}

// The gap since the previous frame and the frame's age: false (a hover set) when it is stale.
bool ObstacleAvoider::begin_frame(const Frame& frame, Decision& decision) {
  decision.timestamp_s = frame.timestamp_s;
  if (last_timestamp_s_ && frame.timestamp_s - *last_timestamp_s_ > config_.frames.max_gap_s) {
    // Too long since the previous frame: nothing to track from, no hover to continue.
    decision.frames_gap = true;
    target_px_.reset();
    tracker_.reset();
    hovering_ = false;
    held_hint_ = YawHint::kNone;
  }
  last_timestamp_s_ = frame.timestamp_s;
  tested_.clear();
  quadtree_candidates_.clear();
  if (!frame.now_s) return true;
  decision.frame_age_s = *frame.now_s - frame.timestamp_s;
  if (decision.frame_age_s <= config_.frames.max_age_s) return true;
  // Too old to fly on: hover, and track nothing from it.
  decision.stale_frame = true;
  target_px_.reset();
  tracker_.reset();
  hovering_ = true;
  set_hover_target(decision);
  return false;
}

// The velocity, the heading and its pixel, and the goal: what the decision steps steer by.
void ObstacleAvoider::steering(const Frame& frame, FrameContext& ctx) const {
  ctx.v_cam = velocity_cam(frame);
  // A zero or backward velocity uses the optical axis.
  ctx.heading_cam = ctx.v_cam;
  if (!(ctx.heading_cam.norm() > 1e-9) || !(ctx.heading_cam.z() > 0)) ctx.heading_cam = Eigen::Vector3d::UnitZ();
  ctx.heading_px = pixel_of_direction(geometry_, ctx.heading_cam);
  ctx.goal_dir_cam = frame.goal_direction_cam;
  // The goal's distance (safe model; +inf when unknown): no target is placed beyond it (set_target).
  if (frame.goal_distance_m && ctx.corridor.model == CorridorModel::kSafe) ctx.goal_distance_m = *frame.goal_distance_m;
  // Step 0 (extension): a goal abeam or behind (safe model, its distance known and nearer than τ)
  // is turned to in place: the nearest observable ray toward it lies at the edge of the view, so
  // flying it would circle the goal.
  ctx.turn_to_goal = config_.selection.turn_to_goal_behind && ctx.goal_distance_m < ctx.corridor.decision_distance_m &&
                     ctx.heading_cam.dot(*frame.goal_direction_cam) <= 0;
}

// τ of this frame (m): the configured one; in the safe model at least the stopping distance, and
// no farther past a near goal than r.
double ObstacleAvoider::decision_distance(const FrameContext& ctx) const {
  const CorridorConfig& rule = ctx.corridor;
  if (rule.model != CorridorModel::kSafe) return rule.decision_distance_m;
  const double stopping = stopping_distance_m(ctx.limits, ctx.v_cam.norm(), rule.radius_m);
  // A goal nearer than τ: no target lies beyond it, so a corridor must be free up to the goal
  // plus r, or the stopping distance when that is longer — not to τ past the goal.
  return std::min(std::max(rule.decision_distance_m, stopping),
                  std::max(stopping, ctx.goal_distance_m + rule.radius_m));
}

void ObstacleAvoider::clean(const FrameContext& ctx, const cv::Mat& gray, Decision& decision) {
  const Clock::time_point t0 = Clock::now();
  if (config_.stages.speck.enabled)
    decision.counts.specks_removed = remove_specks(filtered_, config_.stages.speck, speck_ws_, geometry_);
  const Clock::time_point t1 = Clock::now();
  if (config_.stages.sky.enabled) {
    decision.counts.sky_pixels =
        detect_sky(filtered_, gray, config_.stages.sky, sky_ws_, ctx.horizon ? &*ctx.horizon : nullptr);
  }
  // Why the remaining invalid pixels have no depth (safe model): occlusion shadows show the
  // background, runs beyond the matcher's range an obstacle at its nearest depth.
  if (ctx.corridor.model == CorridorModel::kSafe && config_.stages.unmatched.enabled) {
    const UnmatchedCounts u = explain_unmatched(filtered_, gray, config_.stages.unmatched, config_.unseen_columns.left,
                                                filtered_.width() - 1 - config_.unseen_columns.right);
    decision.counts.occlusion_pixels = u.occlusion;
    decision.counts.too_near_pixels = u.too_near;
    decision.counts.unknown_pixels = u.unknown;
  }
  // The matcher's blind columns: unseen (invalid) whatever the sky rule made of them.
  if (config_.unseen_columns.left > 0 || config_.unseen_columns.right > 0) {
    for (int y = 0; y < filtered_.height(); ++y) {
      std::int16_t* row = filtered_.row(y);
      std::fill(row, row + config_.unseen_columns.left, DepthImage::kInvalid);
      std::fill(row + filtered_.width() - config_.unseen_columns.right, row + filtered_.width(), DepthImage::kInvalid);
    }
  }
  if (ctx.corridor.model == CorridorModel::kSafe) near_end(ctx.corridor.disparity_sigma_px);
  decision.timings.speck_us = micros(t0, t1);
  decision.timings.sky_us = micros(t1, Clock::now());
}

void ObstacleAvoider::near_end(double sigma_px) {
  // Every measured d stands for d ± σ: the corridor tests, the memory and the pictures see d + σ,
  // the near end (sky, 0, and invalid pixels, < 0, stay).
  const long shift = std::lround(sigma_px * DepthImage::kSubpixel);
  if (shift <= 0) return;
  const int top = 32767 - static_cast<int>(shift);
  const auto s = static_cast<std::int16_t>(shift);
  for (int y = 0; y < filtered_.height(); ++y) {
    std::int16_t* row = filtered_.row(y);
    for (int x = 0; x < filtered_.width(); ++x) {
      const std::int16_t d = row[x];
      row[x] = d <= 0 ? d : d >= top ? std::int16_t{32767} : static_cast<std::int16_t>(d + s);
    }
  }
}

void ObstacleAvoider::build_pyramid(const Frame& frame, const FrameContext& ctx, Decision& decision) {
  pyramid_.build(filtered_, config_.selection.pyramid_top_level);
  if (!ctx.memory_active) return;
  if (frame.pose) {
    memory_.update(*frame.pose, frame.timestamp_s, filtered_, pyramid_, geometry_, config_.unseen_columns.left,
                   config_.unseen_columns.right);
  } else if (memory_.has_pose()) {
    memory_.age_without_pose(frame.timestamp_s, ctx.v_cam.norm(), config_.vehicle.max_acceleration_mps2);
    decision.memory_without_pose = true;
  } else {
    memory_.age_in_camera_frame(frame.timestamp_s, ctx.v_cam.norm(), config_.vehicle.max_acceleration_mps2);
    decision.memory_without_pose = true;
  }
  decision.counts.remembered_points = static_cast<int>(memory_.kept_points_cam().size());
}

ObstacleAvoider::TrackedPixel ObstacleAvoider::track(const cv::Mat& gray) {
  // §4.3.2: the previous target, moved by the optical flow.
  if (!config_.stages.tracker.enabled) return std::nullopt;
  tracker_.push_frame(gray);
  if (!target_px_) return std::nullopt;
  return tracker_.track(*target_px_);
}

void ObstacleAvoider::select(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision) {
  // Steps 0–4, the first free corridor wins; a goal turned to in place skips them (step 5 turns).
  static constexpr Step kSteps[] = {&ObstacleAvoider::goal_step, &ObstacleAvoider::velocity_step,
                                    &ObstacleAvoider::tracked_step, &ObstacleAvoider::ring_step,
                                    &ObstacleAvoider::quadtree_step};
  const bool decided = !ctx.turn_to_goal && std::any_of(std::begin(kSteps), std::end(kSteps), [&](Step step) {
    return (this->*step)(ctx, tracked, decision);
  });
  if (!decided) hover(ctx, decision);
  hovering_ = !decided;
}

bool ObstacleAvoider::goal_step(const FrameContext& ctx, const TrackedPixel&, Decision& decision) {
  // Step 0 (extension): back to the route of the global planner.
  if (!ctx.goal_dir_cam || !budget_left(ctx, decision)) return false;
  const auto radius_at = [&](double x_px, double y_px) { return corridor_radius(ctx, x_px, y_px); };
  const std::optional<GoalPixel> goal = goal_pixel(geometry_, goal_search(ctx), *ctx.goal_dir_cam, radius_at);
  decision.goal_clamped = goal && goal->clamped;
  if (!goal) return false;
  const Eigen::Vector2d& px = goal->pixel;
  ++decision.counts.candidates;
  const CorridorResult r = test(ctx, px.x(), px.y(), DecisionSource::kGoal, decision);
  if (!r.free) return false;
  // A clamped ray toward a goal at a known distance: the arc rule caps the target's range.
  const double max_range = decision.goal_clamped && ctx.goal_distance_m < std::numeric_limits<double>::infinity()
                               ? goal_max_range_m(ctx.heading_cam, geometry_.point_from_pixel(px.x(), px.y(), 1.0),
                                                  *ctx.goal_dir_cam, ctx.goal_distance_m, ctx.corridor.radius_m)
                               : std::numeric_limits<double>::infinity();
  set_target(ctx, decision, DecisionSource::kGoal, px.x(), px.y(), r.obstacle_distance_m, max_range);
  target_px_ = px;
  return true;
}

bool ObstacleAvoider::velocity_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision) {
  // Step 1: keep the direction of flight.
  if (!ctx.heading_px || !budget_left(ctx, decision)) return false;
  const Eigen::Vector2d& px = *ctx.heading_px;
  ++decision.counts.candidates;
  const CorridorResult r = test(ctx, px.x(), px.y(), DecisionSource::kVelocity, decision);
  if (!r.free) return false;
  set_target(ctx, decision, DecisionSource::kVelocity, px.x(), px.y(), r.obstacle_distance_m);
  target_px_ = tracked ? *tracked : px;  // the tracked target lives on beside it
  return true;
}

bool ObstacleAvoider::tracked_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision) {
  // Step 2: the tracked previous target.
  if (!tracked || !budget_left(ctx, decision)) return false;
  ++decision.counts.candidates;
  const CorridorResult r = test(ctx, tracked->x(), tracked->y(), DecisionSource::kTracked, decision);
  if (!r.free) return false;
  set_target(ctx, decision, DecisionSource::kTracked, tracked->x(), tracked->y(), r.obstacle_distance_m);
  target_px_ = *tracked;
  return true;
}

bool ObstacleAvoider::ring_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision) {
  // Step 3: the ring search around the previous target (where the flow put it, if it could).
  if (!target_px_) return false;
  const Eigen::Vector2d centre = tracked ? *tracked : *target_px_;
  const Eigen::Vector3d reference = geometry_.point_from_pixel(centre.x(), centre.y(), 1.0);
  for (int step = 1; step <= 2 && !decision.budget_exhausted; ++step) {
    ring_.candidates(step, centre.x(), centre.y(), geometry_.width, geometry_.height, ring_candidates_);
    const Choice c = best_of(ctx, ring_candidates_, reference, DecisionSource::kRing, decision);
    if (c.found) {
      set_target(ctx, decision, DecisionSource::kRing, c.x_px, c.y_px, c.free_distance_m);
      target_px_ = Eigen::Vector2d(c.x_px, c.y_px);
      return true;
    }
  }
  return false;
}

bool ObstacleAvoider::quadtree_step(const FrameContext& ctx, const TrackedPixel&, Decision& decision) {
  // Step 4: the quadtree search of the whole image (not once the budget is spent: hover).
  if (decision.budget_exhausted) return false;
  quadtree_candidates(pyramid_, geometry_, ctx.tau(), config_.selection.quadtree, quadtree_candidates_);
  decision.counts.dark_cells = static_cast<int>(quadtree_candidates_.size());
  const Choice c = best_of(ctx, quadtree_candidates_, ctx.heading_cam, DecisionSource::kQuadtree, decision);
  if (!c.found) return false;
  set_target(ctx, decision, DecisionSource::kQuadtree, c.x_px, c.y_px, c.free_distance_m);
  target_px_ = Eigen::Vector2d(c.x_px, c.y_px);
  return true;
}

void ObstacleAvoider::hover(const FrameContext& ctx, Decision& decision) {
  // Step 5: nothing is free — stop and turn toward the more open side.
  set_hover_target(decision);
  if (ctx.turn_to_goal) {
    // Toward the goal's side; straight behind, the side it is already turning to.
    decision.goal_behind = true;
    const double x = ctx.goal_dir_cam->x();
    const YawHint goal_side = x < 0 ? YawHint::kLeft : YawHint::kRight;
    const bool straight_behind = std::abs(x) <= 1e-3 * ctx.goal_dir_cam->norm();
    decision.yaw_hint = straight_behind && hovering_ && held_hint_ != YawHint::kNone ? held_hint_ : goal_side;
  } else {
    // Hysteresis: the hint of the first hover frame holds while the hover lasts.
    decision.yaw_hint = hovering_ && held_hint_ != YawHint::kNone ? held_hint_ : yaw_hint();
  }
  held_hint_ = decision.yaw_hint;
  target_px_.reset();
}

Decision ObstacleAvoider::process(const Frame& frame) {
  const Clock::time_point t0 = Clock::now();
  validate(frame);
  Decision decision;
  const cv::Mat* gray = nullptr;
  std::optional<FrameContext> ctx = prepare(frame, gray, decision);
  const Clock::time_point t_prepared = Clock::now();
  decision.timings.prepare_us = micros(t0, t_prepared);
  if (!ctx) {  // stale: a hover, nothing tested
    decision.timings.total_us = decision.timings.prepare_us;
    return decision;
  }
  clean(*ctx, *gray, decision);
  const Clock::time_point t_cleaned = Clock::now();
  build_pyramid(frame, *ctx, decision);
  const Clock::time_point t_pyramid = Clock::now();
  const TrackedPixel tracked = track(*gray);
  ctx->select_start = Clock::now();  // the budget's clock (max_selection_us)
  select(*ctx, tracked, decision);
  // Without any pose, a hover's near obstacles are what the vehicle may turn in place beside.
  if (ctx->memory_active && !frame.pose && memory_.in_camera_frame() && decision.hover()) {
    memory_.add_without_pose(frame.timestamp_s, pyramid_, geometry_);
  }
  const Clock::time_point t_selected = Clock::now();
  decision.timings.pyramid_us = micros(t_cleaned, t_pyramid);
  decision.timings.tracking_us = micros(t_pyramid, ctx->select_start);
  decision.timings.select_us = micros(ctx->select_start, t_selected);
  decision.timings.total_us = micros(t0, t_selected);
  return decision;
}

}  // namespace depthavoid
