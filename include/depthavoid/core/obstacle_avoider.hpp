#pragma once
// ObstacleAvoider — the facade that joins the chain (paper §4.3.4, eq. 18; docs/usage.md).
//
// Per frame: speck removal (§3.3.1) → sky detection (§3.3.2) → disparity pyramid (§4.2) → the
// decision steps, first free corridor wins:
//   0. (extension) the goal direction of a global planner, when given — back to the route;
//   1. the velocity's ray — keep the direction (the tracked target is still updated);
//   2. the previous target tracked by optical flow (§4.3.2);
//   3. the ring search around the previous target (§4.3.3), best by cost against it;
//   4. the quadtree search of the whole image (§4.3.1), best by cost against the velocity;
//   5. hover, with a hint which way to yaw (the side with more far area).
// The target is a point on the chosen ray, in the camera frame and, by eq. 18, the vehicle frame.
//
// By default (CorridorModel::kSafe) "free" means seen (docs/algorithm.md): each corridor must be
// observed between z_near and τ (no part outside the image, at most a small share invalid,
// the matcher's blind columns counted as invalid), its cross-section is the cylinder's exact
// one, its radius is widened by how far the vehicle's path onto the ray (latency, then a turn
// at the acceleration limit) leaves it, τ is at least the stopping distance at the current
// speed, and the target stays r short of the nearest obstacle; with a camera pose per frame,
// obstacles seen near the vehicle in earlier frames block the corridors they lie in
// (NearFieldMemory). CorridorModel::kPaper reproduces the paper.

#include <array>
#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/cost.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/flight_path.hpp"
#include "depthavoid/core/near_field.hpp"
#include "depthavoid/core/selectors/goal.hpp"
#include "depthavoid/core/selectors/quadtree.hpp"
#include "depthavoid/core/selectors/ring.hpp"
#include "depthavoid/core/selectors/tracker.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/core/unmatched.hpp"

namespace depthavoid {

/// The per-frame stages that can be switched off, each by the `enabled` of its own config (the
/// avoider reads it; the free functions remove_specks and detect_sky and the TargetTracker do
/// not, they always run when called).
struct StagesConfig {
  SpeckFilterConfig speck;  ///< remove_specks (§3.3.1)
  SkyDetectorConfig sky;    ///< detect_sky (§3.3.2)
  TrackerConfig tracker;    ///< the previous target tracked by optical flow (§4.3.2)
  /// Safe model: remember obstacles near the vehicle across frames (frames that carry a
  /// Frame::pose), so that a corridor beside a trunk the camera no longer sees is blocked.
  NearFieldConfig near_field;
  /// Safe model: why a pixel has no depth (occlusion shadow, out of the matcher's range,
  /// unknown) and what that means for the corridor test (explain_unmatched).
  UnmatchedConfig unmatched;
};

/// px: columns at the left / right border that the stereo matcher never matches
/// (StereoMatcher::unmatched_columns(), applied by with_matcher); they are set invalid
/// after sky detection, so that the safe model counts them as unseen.
struct UnseenColumns {
  int left = 0;
  int right = 0;
};

/// The per-frame budget of the decision steps (docs/tuning.md, "The per-frame budget"). When it
/// is reached, the search stops: the decision is the best free corridor found so far (tested, so
/// as safe as any), or hover when none was, and Decision::budget_exhausted says so.
struct SelectionBudget {
  /// At most this many corridor tests per frame, 0 for no limit. A count, not a time, so that a
  /// frame decides the same on every computer. No frame of the Monte-Carlo flights needed more
  /// than 1 342 tests (docs/simulation.md); the worst case's cost is in docs/performance.md.
  int max_corridor_tests = 2000;
  /// µs of wall clock for the decision steps, measured from their start, 0 for no limit (the
  /// default): a hard real-time bound for a flight computer that needs one, at the price of
  /// decisions that depend on the machine's load. Checked before each corridor test.
  double max_selection_us = 0.0;
};

/// How the decision steps search and choose (paper §4.3): the pyramid, the quadtree, the ring,
/// the cost, the target, the budget.
struct SelectionConfig {
  /// m: depth of the target point on the chosen ray, ≤ τ. Safe model: capped at the corridor's
  /// free distance − r; paper model: at the free distance.
  double target_distance_m = 30.0;
  int pyramid_top_level = 5;  ///< n: the pyramid has levels 0..n, cells of 2^n px at the top
  QuadtreeConfig quadtree;    ///< levels of the dark-region search (≤ pyramid_top_level)
  RingConfig ring;
  CostWeights cost;
  SelectionBudget budget;
  /// Diagnostics: test every candidate of a search instead of stopping at the cheapest free
  /// one (same decision, more time; fills tested_corridors() for pictures). The budget still
  /// applies.
  bool test_all_candidates = false;
  /// Safe model, frames with Frame::goal_distance_m: a goal abeam or behind the heading (the
  /// velocity, or the optical axis at rest) and nearer than τ is turned to in place (hover with
  /// the yaw hint toward its side, Decision::goal_behind) rather than flown toward on the
  /// nearest observable ray, whose arc would circle it. Off: that ray is flown.
  bool turn_to_goal_behind = true;
};

/// The timing of the frame stream.
struct FramesConfig {
  /// s: a gap between two frames' timestamps longer than this resets tracking (the previous
  /// image is too old to track from) and the held hover hint; Decision::frames_gap says so.
  double max_gap_s = 1.0;
  /// s: a frame whose age (Frame::now_s − Frame::timestamp_s) exceeds this is stale (hover).
  double max_age_s = 0.5;
};

/// Every parameter of the avoider, in groups; the YAML config has the same groups as maps
/// (docs/formats.md). Defaults are the paper's where it gives them (τ = 30 m, Fig. 11's ring
/// d1 = 2, d2 = 4, r1 = 5, r2 = 19, c_z = 0, c_x = c_y = 1).
struct AvoiderConfig {
  /// The corridor rule (τ, r, the model, z_near, the unseen share, the image border): one copy,
  /// which every corridor test of a frame shares (a frame widens r per ray and may raise τ to
  /// the stopping distance).
  CorridorConfig corridor;
  /// Safe model: the vehicle the decisions are flown by (speed, acceleration, reaction latency):
  /// widens each corridor by the offset of the path onto it and raises τ to the stopping
  /// distance v²/(2a) + v·latency + r when that is larger. With Frame::now_s the frame's age
  /// is added to the latency (the vehicle flew on while the image waited).
  VehicleLimits vehicle;
  /// Camera-to-vehicle mounting of eq. 18: p_vehicle = R_vehicle_cam·p_cam + t_vehicle_cam.
  /// Identity: the vehicle frame is the camera frame (x right, y down, z forward). For a flight
  /// stack's frame: mount = CameraMount::forward_looking_frd(pitch_deg).
  CameraMount mount;
  StagesConfig stages;
  UnseenColumns unseen_columns;
  SelectionConfig selection;
  FramesConfig frames;

  /// Throws Error naming the first field out of range, its value and the bound.
  void validate() const;
};

/// What process() takes: one camera frame and what the flight stack knows at its time. Two
/// concepts, deliberately: a StereoCamera yields a StereoFrame (the images and their time, all a
/// camera knows); a Frame is that plus the vehicle's state (velocity, attitude, pose, goal),
/// which the camera adapter cannot know. Frame(camera_frame) starts one from the other.
struct Frame {
  Frame() = default;
  /// The camera's part (left image, depth image, timestamp; shared, not copied); the vehicle's
  /// part stays unset.
  explicit Frame(const StereoFrame& camera) : left(camera.left), depth(camera.depth), timestamp_s(camera.timestamp_s) {}

  cv::Mat left;                                     ///< rectified left image g(x, y): 8-bit gray, BGR or BGRA
  DepthImage depth;                                 ///< raw depth image d(x, y) of the left image (not modified)
  Eigen::Vector3d v_cam = Eigen::Vector3d::Zero();  ///< velocity in the camera frame (m/s)
  /// Optional velocity in the vehicle frame (m/s), as a flight stack's estimate gives it: the
  /// avoider turns it into the camera frame with the mounting (v_cam = R_vehicle_camᵀ·v). Leave
  /// v_cam zero then (both set is an Error).
  std::optional<Eigen::Vector3d> v_vehicle;
  /// Optional direction of gravity (down, any length) in the vehicle frame at the image time,
  /// from the attitude estimate. With it the cost's heading and altitude changes (eq. 12–14) are
  /// measured about the gravity axis instead of the camera's axes, so that a pitched or rolled
  /// camera chooses as a level one would, and, unless `horizon` is given, the sky rule's horizon
  /// is SkyHorizon::from_gravity.
  std::optional<Eigen::Vector3d> gravity_vehicle;
  /// Optional: the caller's clock (same clock as timestamp_s) when it calls process(). With it a
  /// frame older than FramesConfig::max_age_s is stale: the decision is a hover
  /// (Decision::stale_frame) and tracking is reset, since what it shows is no longer where the
  /// vehicle is.
  std::optional<double> now_s;
  /// Optional direction (camera frame, any length) toward the goal of a global planner.
  std::optional<Eigen::Vector3d> goal_direction_cam;
  /// Optional (m, > 0; needs goal_direction_cam): how far the goal is from the camera. With it,
  /// no target is placed beyond the goal, and a target on the nearest observable ray toward a
  /// goal out of view (Decision::goal_clamped) comes near enough that the arc onto it is no
  /// wider than the arc through the goal: a vehicle flying to it slows down and turns onto the
  /// goal instead of circling it (docs/algorithm.md, step 0).
  std::optional<double> goal_distance_m;
  /// s, the image's time. Must not go backwards from frame to frame (equal is allowed: a
  /// caller without time may leave it 0); the near-field memory ages its points by it.
  double timestamp_s = 0.0;
  /// Optional pose of the left camera in a fixed (odometry) frame at the image time. With it,
  /// the safe model remembers near obstacles across frames (StagesConfig::near_field); a frame
  /// without one after one with ages that memory, and frames without any keep the near obstacles
  /// of their hovers for a short time, widened by the turn and motion they cannot see
  /// (Decision::memory_without_pose; docs/algorithm.md, "Without a pose").
  std::optional<CameraPose> pose;
  /// Optional horizon: nothing below it is sky (SkyHorizon::from_row for a fixed camera,
  /// SkyHorizon::from_gravity with the attitude estimate's gravity direction).
  std::optional<SkyHorizon> horizon;
};

enum class DecisionSource { kGoal, kVelocity, kTracked, kRing, kQuadtree, kHover };
const char* to_string(DecisionSource source);

/// Which way to yaw while hovering: toward the half of the image with more far area. The hint
/// of the first hover frame is kept while the avoider keeps hovering (hysteresis), so that a
/// symmetric dead end is turned out of rather than dithered in.
enum class YawHint { kNone, kLeft, kRight };
const char* to_string(YawHint hint);

/// Wall-clock time of each stage of one process() call (µs); the stages add up to total_us.
struct StageTimings {
  double prepare_us = 0;   ///< input checks, gray conversion of a colour left image, depth copy
  double speck_us = 0;     ///< remove_specks
  double sky_us = 0;       ///< detect_sky, the matcher's blind columns set unseen, σ added (safe model)
  double pyramid_us = 0;   ///< DisparityPyramid::build
  double tracking_us = 0;  ///< the tracker's image pyramid and the optical flow of the target
  double select_us = 0;    ///< decision steps 0–5 (corridor tests, quadtree, ring)
  double total_us = 0;
};

struct DecisionCounts {
  int specks_removed = 0;  ///< pixels set invalid by speck removal
  int sky_pixels = 0;      ///< pixels set to infinitely far by sky detection
  /// Safe model, explain_unmatched: invalid pixels filled as occlusion shadows (background),
  /// filled as out of the matcher's range (an obstacle at its nearest depth), left unknown.
  int occlusion_pixels = 0;
  int too_near_pixels = 0;
  int unknown_pixels = 0;
  int dark_cells = 0;        ///< quadtree candidates (0 when the quadtree did not run)
  int candidates = 0;        ///< candidate pixels proposed by all steps that ran
  int corridors_tested = 0;  ///< corridor tests run
  int corridors_unseen = 0;  ///< of those, refused because not observed (safe model)
  /// Of those, free in this frame's depth but blocked by a remembered near obstacle.
  int corridors_remembered = 0;
  int remembered_points = 0;  ///< near obstacle points kept from earlier frames (0: no memory)
  long cells_visited = 0;     ///< pyramid cells visited by all corridor tests
};

/// The result of one frame.
struct Decision {
  DecisionSource source = DecisionSource::kHover;
  /// Chosen ray pixel (px); NaN when hovering.
  Eigen::Vector2d pixel{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  /// Target point (m) on the chosen ray in the camera frame; for hover, the vehicle origin.
  Eigen::Vector3d target_cam = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_vehicle = Eigen::Vector3d::Zero();  ///< eq. 18 (m)
  /// Nearest obstacle inside the chosen corridor (m), +inf when none; 0 when hovering. Safe model
  /// with CorridorConfig::disparity_sigma_px: the near end of its depth interval.
  double free_distance_m = 0.0;
  /// The far end of that interval (m; = free_distance_m without σ or in the paper model).
  double free_distance_far_m = 0.0;
  YawHint yaw_hint = YawHint::kNone;  ///< set when hovering
  /// τ used for this frame (m): the configured one, or the stopping distance at the frame's
  /// speed when that is larger (safe model).
  double decision_distance_m = 0.0;
  /// Step 0 tested not the goal's own ray but the nearest observable ray toward it (the goal
  /// is out of view, or its corridor would leave the image; safe model).
  bool goal_clamped = false;
  /// The goal is abeam or behind and nearer than τ: this hover turns toward it
  /// (SelectionConfig::turn_to_goal_behind); yaw_hint is its side.
  bool goal_behind = false;
  double timestamp_s = 0.0;  ///< the frame's timestamp
  /// The gap since the previous frame exceeded FramesConfig::max_gap_s: tracking was
  /// reset before this frame.
  bool frames_gap = false;
  /// The frame was older than FramesConfig::max_age_s (Frame::now_s given): a hover, no
  /// corridor tested, tracking reset.
  bool stale_frame = false;
  double frame_age_s = 0.0;  ///< Frame::now_s − timestamp_s, 0 without now_s
  /// The frame had no Frame::pose (safe model, memory on). If an earlier one had, the near-field
  /// memory blocked corridors with its points in the camera frame of the last pose, widened by
  /// the motion since (NearFieldMemory::age_without_pose); if none had, with the near obstacles
  /// of the hover frames of the last stages.near_field.max_age_without_pose_s in the camera
  /// frames that saw them, widened by the turn and motion since
  /// (NearFieldMemory::age_in_camera_frame, add_without_pose).
  bool memory_without_pose = false;
  /// The per-frame budget (SelectionConfig::budget) was reached
  /// before the search ended: the decision is the best free corridor among those tested, or a
  /// hover when none of them was free. Every target is a tested, free corridor all the same.
  bool budget_exhausted = false;
  StageTimings timings;
  DecisionCounts counts;

  bool hover() const { return source == DecisionSource::kHover; }
};

/// A corridor the last process() tested, for diagnostics and pictures.
struct TestedCorridor {
  double x_px = 0, y_px = 0;
  DecisionSource step = DecisionSource::kHover;
  bool free = false;
  double obstacle_distance_m = 0;
  double radius_m = 0;         ///< r, widened by the path offset in the safe model
  bool seen = true;            ///< observed enough (always true in the paper model)
  double unseen_fraction = 0;  ///< CorridorResult::unseen_fraction
};

/// The obstacle avoider of one camera. It keeps state between frames (the tracked target and
/// the previous image pyramid), so use one avoider per camera and feed it the frames in order.
/// Not thread-safe; process() allocates nothing once sized for a resolution, tracking included.
class ObstacleAvoider {
 public:
  /// Throws Error when the config or the geometry is invalid.
  ObstacleAvoider(const StereoGeometry& geometry, const AvoiderConfig& config = {});

  /// Runs the whole chain on one frame. Throws Error for a frame that does not match the
  /// geometry (size), mismatched left/depth sizes, wrong image types or a non-finite velocity.
  Decision process(const Frame& frame);

  /// Forgets the tracked target, the previous image and the near-field memory.
  void reset();

  /// Changes the config between frames (e.g. τ and r with the flight phase). Validated first
  /// (Error, and the old config stays). Nothing is reallocated unless the pyramid, quadtree,
  /// ring, tracker or near-field settings change; changing the tracker or the near-field memory
  /// resets them.
  void set_config(const AvoiderConfig& config);

  const StereoGeometry& geometry() const { return geometry_; }
  const AvoiderConfig& config() const { return config_; }
  /// The depth image after speck removal and sky detection, of the last frame.
  const DepthImage& filtered_depth() const { return filtered_; }
  const DisparityPyramid& pyramid() const { return pyramid_; }
  /// The dark cells (quadtree candidates) of the last frame, empty when the quadtree did not run.
  const std::vector<Candidate>& dark_cells() const { return quadtree_candidates_; }
  /// Corridors tested in the last frame, in order.
  const std::vector<TestedCorridor>& tested_corridors() const { return tested_; }
  /// The corridor query the last process() would run for ray pixel (x, y): its radius (widened
  /// by the path offset at the frame's velocity in the safe model) and τ; its rule is
  /// config().corridor. For diagnostics and pictures:
  /// test_corridor(pyramid(), geometry(), config().corridor, query_for(x, y)).
  CorridorQuery query_for(double x_px, double y_px) const;
  /// The near-field memory (its points are those of the last frame with a pose).
  const NearFieldMemory& near_field() const { return memory_; }
  /// The target that the next frame will track, if any (px).
  const std::optional<Eigen::Vector2d>& target_pixel() const { return target_px_; }

 private:
  using Clock = std::chrono::steady_clock;
  using TrackedPixel = std::optional<Eigen::Vector2d>;

  /// What the stages of one frame share: made once by prepare(), passed by const reference to
  /// the decision steps, the corridor tests and the target. Values only (no heap memory), so
  /// that a frame allocates nothing.
  struct FrameContext {
    CorridorConfig corridor;                                    // the rule: config_.corridor
    Eigen::Vector3d v_cam = Eigen::Vector3d::Zero();            // m/s, the frame's velocity
    Eigen::Vector3d heading_cam = Eigen::Vector3d::UnitZ();     // v_cam, or the optical axis at rest or backward
    std::optional<Eigen::Vector2d> heading_px;                  // its pixel, when in view (step 1)
    VehicleLimits limits;                                       // config_.vehicle, latency + the frame's age
    CorridorSlices slices;                                      // z_near to this frame's τ (tau())
    Eigen::Matrix3d R_level_cam = Eigen::Matrix3d::Identity();  // the cost's frame (gravity-aligned, or camera axes)
    std::optional<SkyHorizon> horizon;                          // the sky rule's: the frame's, or from gravity
    std::optional<Eigen::Vector3d> goal_dir_cam;                // Frame::goal_direction_cam
    double goal_distance_m = std::numeric_limits<double>::infinity();  // m, safe model; +inf when unknown
    bool turn_to_goal = false;                                         // step 0 turns to a goal abeam or behind: hover
    bool memory_active = false;      // the corridor tests consult the near-field memory
    Clock::time_point select_start;  // the budget's clock (set when the steps begin)

    double tau() const { return slices.decision_distance_m; }  ///< m, this frame's decision distance
  };
  struct Choice {
    bool found = false;
    double x_px = 0, y_px = 0;
    double free_distance_m = 0;
  };
  /// A decision step (0–4): true when it found a free corridor and set the target.
  using Step = bool (ObstacleAvoider::*)(const FrameContext&, const TrackedPixel&, Decision&);

  // The stages of process(), in order.
  void validate(const Frame& frame) const;
  void validate_vehicle_state(const Frame& frame) const;
  Eigen::Vector3d velocity_cam(const Frame& frame) const;
  std::optional<FrameContext> prepare(const Frame& frame, const cv::Mat*& gray, Decision& decision);
  void level_frame(const Frame& frame, FrameContext& ctx) const;
  bool begin_frame(const Frame& frame, Decision& decision);
  void steering(const Frame& frame, FrameContext& ctx) const;
  double decision_distance(const FrameContext& ctx) const;
  void clean(const FrameContext& ctx, const cv::Mat& gray, Decision& decision);
  /// Adds σ to every measured disparity of filtered_ (safe model): the near end of its interval.
  void near_end(double sigma_px);
  /// The far end (m) of the depth interval whose near end is `near_m`.
  double far_end(const FrameContext& ctx, double near_m) const;
  void build_pyramid(const Frame& frame, const FrameContext& ctx, Decision& decision);
  TrackedPixel track(const cv::Mat& gray);
  void select(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision);

  // The decision steps and what they share.
  bool goal_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision);
  bool velocity_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision);
  bool tracked_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision);
  bool ring_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision);
  bool quadtree_step(const FrameContext& ctx, const TrackedPixel& tracked, Decision& decision);
  void hover(const FrameContext& ctx, Decision& decision);
  CorridorResult test(const FrameContext& ctx, double x_px, double y_px, DecisionSource step, Decision& decision);
  /// False (and Decision::budget_exhausted set) once this frame's budget is spent.
  bool budget_left(const FrameContext& ctx, Decision& decision) const;
  double corridor_radius(const FrameContext& ctx, double x_px, double y_px) const;
  GoalSearchConfig goal_search(const FrameContext& ctx) const;
  Choice best_of(const FrameContext& ctx, const std::vector<Candidate>& candidates,
                 const Eigen::Vector3d& reference_cam, DecisionSource step, Decision& decision);
  /// Fills order_ with the candidates' lower bounds of their cost keys, as a heap; returns the
  /// distance floor added to every key.
  double order_candidates(const FrameContext& ctx, const std::vector<Candidate>& candidates,
                          const DirectionAngles& reference);
  void set_target(const FrameContext& ctx, Decision& decision, DecisionSource source, double x_px, double y_px,
                  double free_m, double max_range_m = std::numeric_limits<double>::infinity()) const;
  /// A hover decision: source, the vehicle origin as the target, no free distance.
  void set_hover_target(Decision& decision) const;
  YawHint yaw_hint() const;
  void size_buffers();

  StereoGeometry geometry_;
  AvoiderConfig config_;
  DepthImage filtered_;
  SpeckFilterWorkspace speck_ws_;
  SkyDetectorWorkspace sky_ws_;
  DisparityPyramid pyramid_;
  RingPattern ring_;
  TargetTracker tracker_;
  cv::Mat gray_;
  std::optional<Eigen::Vector2d> target_px_;
  /// The last frame's context, read only by query_for() (its rule follows set_config).
  FrameContext last_context_;
  NearFieldMemory memory_;
  bool hovering_ = false;                   // the last frame hovered
  std::optional<double> last_timestamp_s_;  // of the previous frame
  YawHint held_hint_ = YawHint::kNone;      // its hint, kept while hovering
  std::vector<Candidate> quadtree_candidates_, ring_candidates_;
  struct Scored {
    double cost_lower_bound;  // exact: the direction cost + the distance floor; else below it
    std::int32_t index;
    bool exact;
  };
  std::vector<Scored> order_;
  std::vector<TestedCorridor> tested_;
};

}  // namespace depthavoid
