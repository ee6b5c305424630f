// ObstacleAvoider (paper §4.3.4, eq. 18): one constructed scene per decision step, a target held
// across a moving sequence, the safety invariant against the brute-force corridor on random
// scenes, config and frame validation, and ReplayCamera.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/cost.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/selectors/quadtree.hpp"
#include "depthavoid/core/selectors/ring.hpp"
#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::AvoiderConfig;
using depthavoid::Candidate;
using depthavoid::CorridorQuery;
using depthavoid::CorridorResult;
using depthavoid::Decision;
using depthavoid::DecisionSource;
using depthavoid::DepthImage;
using depthavoid::DisparityPyramid;
using depthavoid::Frame;
using depthavoid::ObstacleAvoider;
using depthavoid::StereoGeometry;
using depthavoid::YawHint;
using Rng = std::mt19937_64;

StereoGeometry rig(int w, int h) { return depthavoid::test::paper_rig(w, h); }

/// d = round(16·b·f/Z): the raw depth value of a point at Z metres.
std::int16_t d_of(const StereoGeometry& g, double z_m) {
  return static_cast<std::int16_t>(std::lround(16.0 * g.bf() / z_m));
}
double z_of(const StereoGeometry& g, std::int16_t d) { return depthavoid::detail::depth_of(d, g); }

/// A random, slightly smoothed texture: sky detection never fires on it, LK tracks it well.
cv::Mat texture(int w, int h, std::uint64_t seed) { return depthavoid::test::textured_image(w, h, seed); }

void fill_rect(DepthImage& depth, int x0, int y0, int x1, int y1, std::int16_t d) {
  x0 = std::max(0, x0);
  y0 = std::max(0, y0);
  x1 = std::min(depth.width(), x1);
  y1 = std::min(depth.height(), y1);
  if (x1 <= x0 || y1 <= y0) return;
  depth.mat()(cv::Rect(x0, y0, x1 - x0, y1 - y0)).setTo(d);
}

Frame make_frame(const cv::Mat& left, const DepthImage& depth, const Eigen::Vector3d& v,
                 std::optional<Eigen::Vector3d> goal = std::nullopt) {
  Frame f;
  f.left = left;
  f.depth = depth;
  f.v_cam = v;
  f.goal_direction_cam = goal;
  return f;
}

/// The paper's avoider: CorridorModel::kPaper (the step tests below are the paper's §4.3.4).
AvoiderConfig paper_config() {
  AvoiderConfig c;
  c.corridor.decision_distance_m = 30.0;  // τ of §5
  c.corridor.model = depthavoid::CorridorModel::kPaper;
  return c;
}

CorridorResult brute(const ObstacleAvoider& a, double x, double y) {
  CorridorQuery q{x, y, a.config().corridor.radius_m, a.config().corridor.decision_distance_m};
  q.model = depthavoid::CorridorModel::kPaper;
  return depthavoid::test_corridor_brute_force(a.filtered_depth(), a.geometry(), q);
}

/// The velocity's ray pixel as the avoider defines it (zero or backward velocity: optical axis).
std::optional<Eigen::Vector2d> velocity_pixel(const StereoGeometry& g, const Eigen::Vector3d& v) {
  Eigen::Vector3d dir = v;
  if (!(dir.norm() > 1e-9) || !(dir.z() > 0)) dir = Eigen::Vector3d::UnitZ();
  const Eigen::Vector2d px = g.pixel_from_point(dir);
  if (!g.contains(px.x(), px.y())) return std::nullopt;
  return px;
}

std::optional<Eigen::Vector2d> goal_pixel(const StereoGeometry& g, const Eigen::Vector3d& goal) {
  if (!(goal.z() > 0)) return std::nullopt;
  const Eigen::Vector2d px = g.pixel_from_point(goal);
  if (!g.contains(px.x(), px.y())) return std::nullopt;
  return px;
}

/// Eq. 18 written out by components.
Eigen::Vector3d eq18(const Eigen::Matrix3d& R, const Eigen::Vector3d& p, const Eigen::Vector3d& t) {
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    out(i) = R(i, 0) * p(0) + R(i, 1) * p(1) + R(i, 2) * p(2) + t(i);
  }
  return out;
}

int count_step(const ObstacleAvoider& a, DecisionSource step) {
  int n = 0;
  for (const auto& t : a.tested_corridors()) n += t.step == step ? 1 : 0;
  return n;
}

/// Checks what every non-hover decision must satisfy: the chosen corridor is free by the brute
/// force on the filtered depth image, with exactly the reported distance; the target is on the
/// chosen ray at min(target distance, free distance) and eq. 18 maps it to the vehicle frame.
void expect_consistent_target(const ObstacleAvoider& a, const Decision& d) {
  ASSERT_FALSE(d.hover());
  const CorridorResult bf = brute(a, d.pixel.x(), d.pixel.y());
  EXPECT_TRUE(bf.free) << "chosen pixel (" << d.pixel.x() << ", " << d.pixel.y() << ") of "
                       << depthavoid::to_string(d.source) << " is not free by the brute force";
  EXPECT_EQ(bf.obstacle_distance_m, d.free_distance_m);
  const double z = std::min(a.config().selection.target_distance_m, d.free_distance_m);
  const Eigen::Vector3d expected = a.geometry().point_from_pixel(d.pixel.x(), d.pixel.y(), z);
  EXPECT_LT((d.target_cam - expected).norm(), 1e-9 * (1.0 + z));
  const Eigen::Vector3d v = eq18(a.config().mount.R_vehicle_cam, d.target_cam, a.config().mount.t_vehicle_cam);
  EXPECT_LT((d.target_vehicle - v).norm(), 1e-9 * (1.0 + z));
  EXPECT_EQ(d.yaw_hint, YawHint::kNone);
}

// ---- the scene of steps (c), (d), (e) ---------------------------------------------------------
//
// 160×120, background at ≈100 m (d = 6), a wall at ≈10 m (d = 61) over x ≥ edge: the image centre
// (the velocity) is blocked; the corridor ellipse of a 10 m obstacle is ≈ 19–22 px wide, so the
// left part x < edge − 22 is free.
constexpr int kW = 160, kH = 120;

DepthImage wall_scene(const StereoGeometry& g, int edge_x, double wall_z = 10.0) {
  DepthImage depth(g.width, g.height, d_of(g, 100.0));
  fill_rect(depth, edge_x, 0, g.width, g.height, d_of(g, wall_z));
  return depth;
}

// ---- (a) the goal direction -------------------------------------------------------------------

TEST(AvoiderSteps, GoalDirectionFreeDecidesGoal) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const DepthImage depth(kW, kH, d_of(g, 100.0));
  const Eigen::Vector3d goal(-0.3, 0.1, 1.0);
  const Decision d = a.process(make_frame(texture(kW, kH, 1), depth, {0, 0, 5}, goal));
  ASSERT_EQ(d.source, DecisionSource::kGoal);
  const Eigen::Vector2d px = g.pixel_from_point(goal);
  EXPECT_DOUBLE_EQ(d.pixel.x(), px.x());
  EXPECT_DOUBLE_EQ(d.pixel.y(), px.y());
  expect_consistent_target(a, d);
  EXPECT_NEAR(d.free_distance_m, z_of(g, d_of(g, 100.0)), 1e-12);
  ASSERT_EQ(a.tested_corridors().size(), 1u);  // the velocity is not even tested
  EXPECT_EQ(a.tested_corridors()[0].step, DecisionSource::kGoal);
  ASSERT_TRUE(a.target_pixel().has_value());
  EXPECT_DOUBLE_EQ(a.target_pixel()->x(), px.x());
  EXPECT_STREQ(depthavoid::to_string(d.source), "goal");
}

TEST(AvoiderSteps, BlockedGoalFallsBackToVelocity) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  DepthImage depth(kW, kH, d_of(g, 100.0));
  fill_rect(depth, 0, 0, 40, kH, d_of(g, 8.0));  // a near wall on the left, where the goal is
  const Eigen::Vector3d goal(-0.45, 0.0, 1.0);
  const Decision d = a.process(make_frame(texture(kW, kH, 2), depth, {0.2, 0, 5}, goal));
  EXPECT_FALSE(brute(a, g.pixel_from_point(goal).x(), g.pixel_from_point(goal).y()).free);
  ASSERT_EQ(d.source, DecisionSource::kVelocity);
  expect_consistent_target(a, d);
  EXPECT_EQ(count_step(a, DecisionSource::kGoal), 1);
  // A goal behind the camera or outside the image is skipped without a corridor test.
  for (const Eigen::Vector3d& bad : {Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(5, 0, 1)}) {
    const Decision e = a.process(make_frame(texture(kW, kH, 2), depth, {0.2, 0, 5}, bad));
    EXPECT_EQ(e.source, DecisionSource::kVelocity);
    EXPECT_EQ(count_step(a, DecisionSource::kGoal), 0);
  }
}

// ---- (b) the velocity, and eq. 18 -------------------------------------------------------------

TEST(AvoiderSteps, FreeVelocityKeepsDirectionAndEq18) {
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c = paper_config();
  c.mount.R_vehicle_cam = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  c.mount.t_vehicle_cam = Eigen::Vector3d(0.12, -0.05, 0.4);
  c.corridor.decision_distance_m = 50.0;
  c.selection.target_distance_m = 50.0;
  const Eigen::Vector3d v(1.0, 0.5, 5.0);
  const Eigen::Vector2d v_px = g.pixel_from_point(v);
  // Background at ≈100 m; a slab at ≈60 m (beyond τ = 50 m) around the velocity's ray.
  DepthImage depth(kW, kH, d_of(g, 100.0));
  const std::int16_t d40 = d_of(g, 60.0);
  fill_rect(depth, static_cast<int>(v_px.x()) - 20, static_cast<int>(v_px.y()) - 20, static_cast<int>(v_px.x()) + 20,
            static_cast<int>(v_px.y()) + 20, d40);
  const double z40 = z_of(g, d40);

  ObstacleAvoider a(g, c);
  const Decision d = a.process(make_frame(texture(kW, kH, 3), depth, v));
  ASSERT_EQ(d.source, DecisionSource::kVelocity);
  EXPECT_DOUBLE_EQ(d.pixel.x(), v_px.x());
  EXPECT_DOUBLE_EQ(d.pixel.y(), v_px.y());
  EXPECT_DOUBLE_EQ(d.free_distance_m, z40);
  expect_consistent_target(a, d);
  // The target at target_distance_m (< the free distance), on the velocity's ray.
  EXPECT_DOUBLE_EQ(d.target_cam.z(), 50.0);
  EXPECT_LT((d.target_cam.normalized() - v.normalized()).norm(), 1e-12);
  // Eq. 18, numerically: R·p + t with the rotation written out.
  const Eigen::Vector3d expected_vehicle = eq18(c.mount.R_vehicle_cam, d.target_cam, c.mount.t_vehicle_cam);
  EXPECT_NEAR(d.target_vehicle.x(), expected_vehicle.x(), 1e-9);
  EXPECT_NEAR(d.target_vehicle.y(), expected_vehicle.y(), 1e-9);
  EXPECT_NEAR(d.target_vehicle.z(), expected_vehicle.z(), 1e-9);
  EXPECT_NEAR((d.target_vehicle - c.mount.t_vehicle_cam).norm(), d.target_cam.norm(),
              1e-9);                                         // R is a rotation
  EXPECT_GT((d.target_vehicle - d.target_cam).norm(), 1.0);  // and not the identity
  ASSERT_TRUE(a.target_pixel().has_value());                 // no track yet: the target is the velocity pixel
  EXPECT_DOUBLE_EQ(a.target_pixel()->x(), v_px.x());

  // A shorter target distance puts the target at that depth.
  c.selection.target_distance_m = 20.0;
  ObstacleAvoider b(g, c);
  const Decision e = b.process(make_frame(texture(kW, kH, 3), depth, v));
  ASSERT_EQ(e.source, DecisionSource::kVelocity);
  EXPECT_DOUBLE_EQ(e.target_cam.z(), 20.0);
  EXPECT_DOUBLE_EQ(e.target_cam.x(), 20.0 * (v_px.x() - g.cx_px) / g.focal_px);
  EXPECT_DOUBLE_EQ(e.target_cam.y(), 20.0 * (v_px.y() - g.cy_px) / g.focal_px);
  // A corridor with no obstacle at all (sky): free distance +inf, the target at the target
  // distance.
  const DepthImage sky(kW, kH, DepthImage::kInfinity);
  const Decision s = b.process(make_frame(texture(kW, kH, 3), sky, v));
  ASSERT_EQ(s.source, DecisionSource::kVelocity);
  EXPECT_TRUE(std::isinf(s.free_distance_m));
  EXPECT_DOUBLE_EQ(s.target_cam.z(), 20.0);
  expect_consistent_target(b, s);
}

TEST(AvoiderSteps, ZeroAndBackwardVelocityUseTheOpticalAxis) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const DepthImage depth(kW, kH, d_of(g, 100.0));
  for (const Eigen::Vector3d& v :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, -0.2, -3.0), Eigen::Vector3d(2.0, 0.0, 0.0)}) {
    a.reset();
    const Decision d = a.process(make_frame(texture(kW, kH, 4), depth, v));
    ASSERT_EQ(d.source, DecisionSource::kVelocity) << v.transpose();
    EXPECT_DOUBLE_EQ(d.pixel.x(), g.cx_px);
    EXPECT_DOUBLE_EQ(d.pixel.y(), g.cy_px);
    ASSERT_FALSE(a.tested_corridors().empty());
    EXPECT_EQ(a.tested_corridors()[0].step, DecisionSource::kVelocity);
    EXPECT_DOUBLE_EQ(a.tested_corridors()[0].x_px, g.cx_px);
    EXPECT_DOUBLE_EQ(a.tested_corridors()[0].y_px, g.cy_px);
    expect_consistent_target(a, d);
  }
}

TEST(AvoiderSteps, VelocityOutsideTheImageSkipsStepOne) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const DepthImage depth(kW, kH, d_of(g, 100.0));  // everything is free
  const Decision d = a.process(make_frame(texture(kW, kH, 5), depth, {10.0, 0.0, 1.0}));
  EXPECT_EQ(count_step(a, DecisionSource::kVelocity), 0);
  ASSERT_EQ(d.source, DecisionSource::kQuadtree);  // no previous target: the quadtree decides
  expect_consistent_target(a, d);
  // Best by cost against the velocity (far right): the rightmost column of dark cells.
  for (const Candidate& c : a.dark_cells()) EXPECT_LE(c.x_px, d.pixel.x());
}

// ---- (c) the tracked previous target ----------------------------------------------------------

TEST(AvoiderSteps, BlockedVelocityTrackedTargetFree) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const cv::Mat left = texture(kW, kH, 6);
  const DepthImage depth = wall_scene(g, 40);
  const Eigen::Vector3d v(0, 0, 5);
  const Decision d1 = a.process(make_frame(left, depth, v));
  ASSERT_EQ(d1.source, DecisionSource::kQuadtree);
  expect_consistent_target(a, d1);
  EXPECT_LT(d1.pixel.x(), 40.0);
  ASSERT_TRUE(a.target_pixel().has_value());

  // Same left image: zero flow, so the tracked target is where it was, and still free.
  const Decision d2 = a.process(make_frame(left, depth, v));
  ASSERT_EQ(d2.source, DecisionSource::kTracked);
  EXPECT_NEAR(d2.pixel.x(), d1.pixel.x(), 0.05);
  EXPECT_NEAR(d2.pixel.y(), d1.pixel.y(), 0.05);
  expect_consistent_target(a, d2);
  ASSERT_EQ(a.tested_corridors().size(), 2u);
  EXPECT_EQ(a.tested_corridors()[0].step, DecisionSource::kVelocity);
  EXPECT_FALSE(a.tested_corridors()[0].free);
  EXPECT_EQ(a.tested_corridors()[1].step, DecisionSource::kTracked);
  EXPECT_TRUE(a.tested_corridors()[1].free);
  EXPECT_FALSE(brute(a, g.cx_px, g.cy_px).free);
  EXPECT_TRUE(a.dark_cells().empty());  // the quadtree did not run
  EXPECT_EQ(d2.counts.dark_cells, 0);
  EXPECT_STREQ(depthavoid::to_string(d2.source), "tracked");
}

// Time: the decision carries the frame's timestamp; a gap longer than max_frame_gap_s resets
// tracking (the previous image is too old: the quadtree searches again) and says so; a timestamp
// going backwards is an error, until reset().
TEST(AvoiderTime, GapsResetTrackingAndTimeMustNotGoBackwards) {
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c = paper_config();
  c.frames.max_gap_s = 0.5;
  ObstacleAvoider a(g, c);
  const cv::Mat left = texture(kW, kH, 6);
  const DepthImage depth = wall_scene(g, 40);
  Frame f = make_frame(left, depth, Eigen::Vector3d(0, 0, 5));
  f.timestamp_s = 10.0;
  const Decision d1 = a.process(f);
  EXPECT_EQ(d1.timestamp_s, 10.0);
  EXPECT_FALSE(d1.frames_gap);
  ASSERT_EQ(d1.source, DecisionSource::kQuadtree);
  f.timestamp_s = 10.4;  // within the gap: tracked
  const Decision d2 = a.process(f);
  EXPECT_EQ(d2.source, DecisionSource::kTracked);
  EXPECT_FALSE(d2.frames_gap);
  f.timestamp_s = 11.0;  // 0.6 s later: nothing to track from
  const Decision d3 = a.process(f);
  EXPECT_TRUE(d3.frames_gap);
  EXPECT_EQ(d3.source, DecisionSource::kQuadtree);
  f.timestamp_s = 10.9;
  depthavoid::test::expect_error([&] { (void)a.process(f); }, {"timestamp_s", "backwards", "11"});
  f.timestamp_s = 11.0;  // equal is allowed
  EXPECT_EQ(a.process(f).source, DecisionSource::kTracked);
  a.reset();
  f.timestamp_s = 0.0;  // a new sequence after reset()
  EXPECT_EQ(a.process(f).source, DecisionSource::kQuadtree);
  f.timestamp_s = std::numeric_limits<double>::quiet_NaN();
  depthavoid::test::expect_error([&] { (void)a.process(f); }, {"timestamp_s", "finite"});
  c.frames.max_gap_s = 0;
  depthavoid::test::expect_error([&] { c.validate(); }, {"frames.max_gap_s"});
}

// set_config between frames: τ follows the flight phase at once; an invalid config is refused
// and the old one stays.
TEST(AvoiderTime, SetConfigChangesTauBetweenFrames) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const cv::Mat left = texture(kW, kH, 6);
  const DepthImage depth = wall_scene(g, 0, 10.0);  // a wall 10 m ahead everywhere
  const Frame f = make_frame(left, depth, Eigen::Vector3d(0, 0, 5));
  EXPECT_TRUE(a.process(f).hover());  // τ = 30 m: the wall blocks
  AvoiderConfig near = a.config();
  near.corridor.decision_distance_m = 8.0;
  near.selection.target_distance_m = 8.0;
  a.set_config(near);
  EXPECT_EQ(a.config().corridor.decision_distance_m, 8.0);
  const Decision d = a.process(f);
  EXPECT_FALSE(d.hover());  // τ = 8 m: free up to the wall
  AvoiderConfig bad = near;
  bad.corridor.radius_m = -1;
  depthavoid::test::expect_error([&] { a.set_config(bad); }, {"corridor.radius_m"});
  EXPECT_EQ(a.config().corridor.radius_m, near.corridor.radius_m);
  AvoiderConfig ring = near;
  ring.selection.ring.step1_spacing_px = 3;  // a new ring pattern: rebuilt
  a.set_config(ring);
  EXPECT_EQ(a.config().selection.ring.step1_spacing_px, 3);
  EXPECT_FALSE(a.process(f).hover());
  // A new tracker forgets the target it was tracking; τ alone does not.
  ASSERT_TRUE(a.target_pixel().has_value());
  AvoiderConfig tau = ring;
  tau.corridor.decision_distance_m = 9.0;
  a.set_config(tau);
  EXPECT_TRUE(a.target_pixel().has_value());
  AvoiderConfig tracker = tau;
  tracker.stages.tracker.window_px += 2;
  a.set_config(tracker);
  EXPECT_FALSE(a.target_pixel().has_value());
}

// The near-field memory is rebuilt (and forgets) when its settings change, and kept otherwise.
TEST(AvoiderTime, SetConfigKeepsOrRebuildsTheNearFieldMemory) {
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c;  // the safe model
  ObstacleAvoider a(g, c);
  const cv::Mat left = texture(kW, kH, 6);
  DepthImage depth = wall_scene(g, 40, 4.0);  // a wall 4 m away right of column 40
  Frame f = make_frame(left, depth, Eigen::Vector3d(0, 0, 0));
  f.pose = depthavoid::CameraPose{};
  (void)a.process(f);
  const size_t remembered = a.near_field().points().size();
  ASSERT_GT(remembered, 0u);
  AvoiderConfig tau = c;
  tau.corridor.decision_distance_m = 20.0;
  tau.selection.target_distance_m = 20.0;
  a.set_config(tau);
  EXPECT_EQ(a.near_field().points().size(), remembered);
  AvoiderConfig range = tau;
  range.stages.near_field.range_m = 6.0;
  a.set_config(range);
  EXPECT_TRUE(a.near_field().points().empty());
  EXPECT_EQ(a.near_field().config().range_m, 6.0);
}

// The horizon reaches the sky rule: nothing below it becomes sky; a non-finite one is refused.
TEST(AvoiderTime, HorizonLimitsTheSky) {
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c = paper_config();
  ObstacleAvoider a(g, c);
  const cv::Mat bright(kH, kW, CV_8UC1, cv::Scalar(220));  // flat and bright: sky to eq. 6-8
  Frame f = make_frame(bright, DepthImage(kW, kH), Eigen::Vector3d(0, 0, 5));
  const int everywhere = a.process(f).counts.sky_pixels;
  EXPECT_EQ(everywhere, kH * (kW - 1));  // column 0 has no left neighbour
  f.horizon = depthavoid::SkyHorizon::from_row(kH / 2);
  EXPECT_EQ(a.process(f).counts.sky_pixels, (kH / 2) * (kW - 1));
  f.horizon = depthavoid::SkyHorizon{std::numeric_limits<double>::infinity(), 0, 0};
  depthavoid::test::expect_error([&] { (void)a.process(f); }, {"frame.horizon", "finite"});
}

TEST(AvoiderSteps, FreeVelocityStillUpdatesTheTrackedTarget) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const cv::Mat left = texture(kW, kH, 7);
  const Decision d1 = a.process(make_frame(left, wall_scene(g, 40), {0, 0, 5}));
  ASSERT_EQ(d1.source, DecisionSource::kQuadtree);
  // The wall is gone: the velocity is free and decides, but the tracked target lives on.
  const Decision d2 = a.process(make_frame(left, DepthImage(kW, kH, d_of(g, 100.0)), {0, 0, 5}));
  ASSERT_EQ(d2.source, DecisionSource::kVelocity);
  ASSERT_TRUE(a.target_pixel().has_value());
  EXPECT_NEAR(a.target_pixel()->x(), d1.pixel.x(), 0.05);
  EXPECT_NEAR(a.target_pixel()->y(), d1.pixel.y(), 0.05);
  // The wall is back: the tracked target (not the velocity pixel) decides.
  const Decision d3 = a.process(make_frame(left, wall_scene(g, 40), {0, 0, 5}));
  ASSERT_EQ(d3.source, DecisionSource::kTracked);
  EXPECT_NEAR(d3.pixel.x(), d1.pixel.x(), 0.05);
}

// ---- (d) the ring search ----------------------------------------------------------------------

/// Independent check of a ring decision around `centre`: the pixel is one of the step's offsets,
/// and its cost against the centre's direction is the least among the step's free candidates
/// (brute force), and no candidate of step 1 was free when step 2 decided.
void expect_ring_choice(const ObstacleAvoider& a, const Decision& d, const Eigen::Vector2d& centre) {
  ASSERT_EQ(d.source, DecisionSource::kRing);
  expect_consistent_target(a, d);
  const StereoGeometry& g = a.geometry();
  const depthavoid::RingPattern pattern(a.config().selection.ring);
  const Eigen::Vector3d reference = g.point_from_pixel(centre.x(), centre.y(), 1.0);
  const double r2 = (d.pixel - centre).squaredNorm();
  const int step =
      r2 <= a.config().selection.ring.step1_radius_px * a.config().selection.ring.step1_radius_px + 1e-9 ? 1 : 2;
  for (int s = 1; s <= step; ++s) {
    std::vector<Candidate> cands;
    pattern.candidates(s, centre.x(), centre.y(), g.width, g.height, cands);
    double best = std::numeric_limits<double>::infinity();
    bool member = false;
    for (const Candidate& c : cands) {
      const CorridorResult bf = brute(a, c.x_px, c.y_px);
      if (s < step) {
        EXPECT_FALSE(bf.free) << "step " << s << " candidate (" << c.x_px << ", " << c.y_px << ") is free";
        continue;
      }
      if (std::abs(c.x_px - d.pixel.x()) < 1e-9 && std::abs(c.y_px - d.pixel.y()) < 1e-9) member = true;
      if (bf.free) {
        best = std::min(best, depthavoid::cost(a.config().selection.cost, bf.obstacle_distance_m,
                                               g.point_from_pixel(c.x_px, c.y_px, 1.0), reference));
      }
    }
    if (s == step) {
      EXPECT_TRUE(member) << "the ring decision is not a step-" << step << " candidate";
      const double k = depthavoid::cost(a.config().selection.cost, d.free_distance_m,
                                        g.point_from_pixel(d.pixel.x(), d.pixel.y(), 1.0), reference);
      EXPECT_NEAR(k, best, 1e-12);
    }
  }
}

TEST(AvoiderSteps, TrackedTargetBlockedRingCandidateFree) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const cv::Mat left = texture(kW, kH, 8);
  const Decision d1 = a.process(make_frame(left, wall_scene(g, 40), {0, 0, 5}));
  ASSERT_EQ(d1.source, DecisionSource::kQuadtree);
  const Eigen::Vector2d p1 = d1.pixel;
  // The wall's edge moves 10 px closer: the old target is within the corridor of the wall now,
  // pixels a dozen px further left are not.
  const Decision d2 = a.process(make_frame(left, wall_scene(g, 30), {0, 0, 5}));
  EXPECT_FALSE(brute(a, p1.x(), p1.y()).free);
  ASSERT_EQ(d2.source, DecisionSource::kRing);
  EXPECT_EQ(count_step(a, DecisionSource::kTracked), 1);
  EXPECT_LT(d2.pixel.x(), p1.x());
  EXPECT_LE((d2.pixel - p1).norm(), a.config().selection.ring.step2_radius_px + 0.1);
  expect_ring_choice(a, d2, p1);  // zero flow: the ring is centred on the tracked = old target
  ASSERT_TRUE(a.target_pixel().has_value());
  EXPECT_DOUBLE_EQ(a.target_pixel()->x(), d2.pixel.x());
  EXPECT_STREQ(depthavoid::to_string(d2.source), "ring");
}

TEST(AvoiderSteps, RingAroundThePreviousTargetWithoutTracking) {
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c = paper_config();
  c.stages.tracker.enabled = false;
  ObstacleAvoider a(g, c);
  const Decision d1 = a.process(make_frame(texture(kW, kH, 9), wall_scene(g, 40), {0, 0, 5}));
  ASSERT_EQ(d1.source, DecisionSource::kQuadtree);
  // A different left image altogether: without tracking it does not matter.
  const Decision d2 = a.process(make_frame(texture(kW, kH, 10), wall_scene(g, 30), {0, 0, 5}));
  EXPECT_EQ(count_step(a, DecisionSource::kTracked), 0);
  expect_ring_choice(a, d2, d1.pixel);
  // Without tracking and with the old target still free, step 1 of the ring returns the old
  // target itself: offset (0, 0) satisfies eq. 16.
  ObstacleAvoider b(g, c);
  const Decision e1 = b.process(make_frame(texture(kW, kH, 9), wall_scene(g, 40), {0, 0, 5}));
  ASSERT_EQ(e1.source, DecisionSource::kQuadtree);
  const Decision same = b.process(make_frame(texture(kW, kH, 9), wall_scene(g, 40), {0, 0, 5}));
  ASSERT_EQ(same.source, DecisionSource::kRing);
  EXPECT_EQ(same.pixel, e1.pixel);
  expect_ring_choice(b, same, e1.pixel);
  // Step 1 decides with a pixel 2–4 px away when the old target is blocked: move the wall's
  // edge until that happens.
  bool seen_step1 = false;
  for (int edge = 39; edge >= 20 && !seen_step1; --edge) {
    ObstacleAvoider probe(g, c);
    probe.process(make_frame(texture(kW, kH, 9), wall_scene(g, 40), {0, 0, 5}));
    const Decision e2 = probe.process(make_frame(texture(kW, kH, 9), wall_scene(g, edge), {0, 0, 5}));
    if (brute(probe, e1.pixel.x(), e1.pixel.y()).free) {
      EXPECT_EQ(e2.source, DecisionSource::kRing);
      continue;
    }
    ASSERT_EQ(e2.source, DecisionSource::kRing) << "edge " << edge;
    if ((e2.pixel - e1.pixel).norm() <= c.selection.ring.step1_radius_px) {
      seen_step1 = true;
      EXPECT_GT((e2.pixel - e1.pixel).norm(), 1.0);
      expect_ring_choice(probe, e2, e1.pixel);
      EXPECT_EQ(count_step(probe, DecisionSource::kQuadtree), 0);
    }
  }
  EXPECT_TRUE(seen_step1);
}

// ---- (e) the quadtree -------------------------------------------------------------------------

TEST(AvoiderSteps, OnlyAFarRegionElsewhereQuadtreeDecides) {
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c = paper_config();
  c.mount.R_vehicle_cam = Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  c.mount.t_vehicle_cam = Eigen::Vector3d(0.0, 0.3, -0.2);
  ObstacleAvoider a(g, c);
  const Eigen::Vector3d v(0.3, 0.1, 5.0);
  const Decision d = a.process(make_frame(texture(kW, kH, 11), wall_scene(g, 40), v));
  ASSERT_EQ(d.source, DecisionSource::kQuadtree);
  expect_consistent_target(a, d);
  EXPECT_STREQ(depthavoid::to_string(d.source), "quadtree");
  // Independently: my own pyramid and quadtree on the filtered depth give the avoider's dark
  // cells, and the decision has the least cost (eq. 12 against the velocity) of the free ones.
  const DisparityPyramid pyr(a.filtered_depth(), c.selection.pyramid_top_level);
  std::vector<Candidate> cands;
  depthavoid::quadtree_candidates(pyr, g, c.corridor.decision_distance_m, c.selection.quadtree, cands);
  ASSERT_EQ(cands.size(), a.dark_cells().size());
  EXPECT_EQ(d.counts.dark_cells, static_cast<int>(cands.size()));
  double best = std::numeric_limits<double>::infinity();
  bool member = false;
  int free_count = 0;
  for (size_t i = 0; i < cands.size(); ++i) {
    EXPECT_DOUBLE_EQ(cands[i].x_px, a.dark_cells()[i].x_px);
    EXPECT_DOUBLE_EQ(cands[i].y_px, a.dark_cells()[i].y_px);
    if (cands[i].x_px == d.pixel.x() && cands[i].y_px == d.pixel.y()) member = true;
    const CorridorResult bf = brute(a, cands[i].x_px, cands[i].y_px);
    if (!bf.free) continue;
    ++free_count;
    best = std::min(best, depthavoid::cost(c.selection.cost, bf.obstacle_distance_m,
                                           g.point_from_pixel(cands[i].x_px, cands[i].y_px, 1.0), v));
  }
  EXPECT_TRUE(member);
  EXPECT_GE(free_count, 2);  // there was a choice to make
  EXPECT_LT(free_count,
            static_cast<int>(cands.size()));  // and the dark cells at the edge are blocked
  EXPECT_NEAR(
      depthavoid::cost(c.selection.cost, d.free_distance_m, g.point_from_pixel(d.pixel.x(), d.pixel.y(), 1.0), v), best,
      1e-12);
  // The ordered early stop tested fewer corridors than there are dark cells.
  EXPECT_LT(count_step(a, DecisionSource::kQuadtree), static_cast<int>(cands.size()));
}

// ---- (f) hover --------------------------------------------------------------------------------

/// A near wall (≈5 m) everywhere except a far strip [x0, x1) that is too narrow for the corridor.
DepthImage near_wall_with_strip(const StereoGeometry& g, int x0, int x1) {
  DepthImage depth(g.width, g.height, d_of(g, 5.0));
  fill_rect(depth, x0, 0, x1, g.height, d_of(g, 100.0));
  return depth;
}

void expect_hover(const ObstacleAvoider& a, const Decision& d) {
  ASSERT_EQ(d.source, DecisionSource::kHover);
  EXPECT_TRUE(d.hover());
  EXPECT_EQ(d.free_distance_m, 0.0);
  EXPECT_EQ(d.target_vehicle, Eigen::Vector3d::Zero());
  // The target in the camera frame is the vehicle origin: R·p + t = 0.
  EXPECT_LT(eq18(a.config().mount.R_vehicle_cam, d.target_cam, a.config().mount.t_vehicle_cam).norm(), 1e-12);
  EXPECT_TRUE(std::isnan(d.pixel.x()) && std::isnan(d.pixel.y()));
  EXPECT_FALSE(a.target_pixel().has_value());
  for (const auto& t : a.tested_corridors()) EXPECT_FALSE(t.free);
  EXPECT_STREQ(depthavoid::to_string(d.source), "hover");
}

TEST(AvoiderSteps, NothingFreeHoversWithAYawHint) {
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c = paper_config();
  c.mount.R_vehicle_cam = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()).toRotationMatrix();
  c.mount.t_vehicle_cam = Eigen::Vector3d(0.5, 0.0, 1.0);
  {
    ObstacleAvoider a(g, c);
    const Decision d = a.process(make_frame(texture(kW, kH, 12), near_wall_with_strip(g, 0, 16), {0, 0, 5}));
    expect_hover(a, d);
    EXPECT_EQ(d.yaw_hint, YawHint::kLeft);
    EXPECT_STREQ(depthavoid::to_string(d.yaw_hint), "left");
    EXPECT_FALSE(a.dark_cells().empty());  // the strip is dark, but its corridors are blocked
    for (const Candidate& k : a.dark_cells()) {
      EXPECT_LT(k.x_px, 16.0);
      EXPECT_FALSE(brute(a, k.x_px, k.y_px).free);
    }
    EXPECT_EQ(count_step(a, DecisionSource::kQuadtree), static_cast<int>(a.dark_cells().size()));
  }
  {
    ObstacleAvoider a(g, c);
    const Decision d = a.process(make_frame(texture(kW, kH, 13), near_wall_with_strip(g, kW - 16, kW), {0, 0, 5}));
    expect_hover(a, d);
    EXPECT_EQ(d.yaw_hint, YawHint::kRight);
    EXPECT_STREQ(depthavoid::to_string(d.yaw_hint), "right");
  }
  {
    // Symmetric: a uniform near wall, and two equal strips on both sides. The code defines no
    // preference then (equal far area and equal depth sums): kNone.
    ObstacleAvoider a(g, c);
    const Decision d = a.process(make_frame(texture(kW, kH, 14), DepthImage(kW, kH, d_of(g, 5.0)), {0, 0, 5}));
    expect_hover(a, d);
    EXPECT_EQ(d.yaw_hint, YawHint::kNone);
    EXPECT_TRUE(a.dark_cells().empty());
    EXPECT_STREQ(depthavoid::to_string(d.yaw_hint), "none");
    DepthImage both = near_wall_with_strip(g, 0, 16);
    fill_rect(both, kW - 16, 0, kW, kH, d_of(g, 100.0));
    const Decision e = a.process(make_frame(texture(kW, kH, 14), both, {0, 0, 5}));
    expect_hover(a, e);
    EXPECT_EQ(e.yaw_hint, YawHint::kNone);
  }
  {
    // No far cell at all, but the right side's obstacles are farther: the tie-break says right.
    ObstacleAvoider a(g, c);
    DepthImage depth(kW, kH, d_of(g, 5.0));
    fill_rect(depth, 100, 0, kW, kH, d_of(g, 12.0));
    const Decision d = a.process(make_frame(texture(kW, kH, 15), depth, {0, 0, 5}));
    expect_hover(a, d);
    EXPECT_EQ(d.yaw_hint, YawHint::kRight);
  }
  {
    // After a hover the target is forgotten: the next frame with free space starts afresh.
    ObstacleAvoider a(g, c);
    const cv::Mat left = texture(kW, kH, 16);
    ASSERT_EQ(a.process(make_frame(left, wall_scene(g, 40), {0, 0, 5})).source, DecisionSource::kQuadtree);
    expect_hover(a, a.process(make_frame(left, DepthImage(kW, kH, d_of(g, 5.0)), {0, 0, 5})));
    const Decision d = a.process(make_frame(left, wall_scene(g, 40), {0, 0, 5}));
    EXPECT_EQ(d.source, DecisionSource::kQuadtree);
    EXPECT_EQ(count_step(a, DecisionSource::kTracked), 0);
    EXPECT_EQ(count_step(a, DecisionSource::kRing), 0);
  }
}

TEST(AvoiderSteps, OnlyInvalidPixelsIsNoEvidence) {
  // A corridor seen only through invalid pixels is never free (§4.2): hover, not "free".
  // (Sky detection off: it may turn invalid pixels under flat bright texture into sky.)
  const StereoGeometry g = rig(kW, kH);
  AvoiderConfig c = paper_config();
  c.stages.sky.enabled = false;
  ObstacleAvoider a(g, c);
  const Decision d = a.process(make_frame(texture(kW, kH, 17), DepthImage(kW, kH), {0, 0, 5}));
  expect_hover(a, d);
  EXPECT_TRUE(a.dark_cells().empty());
}

// ---- a target held across a moving sequence ---------------------------------------------------

/// The scene and texture live on a canvas `margin` px wider on each side; frame k shows the
/// canvas window shifted by k·shift px, so the image content moves by +shift px per frame.
void run_moving_sequence(int w, int h, int shift_x, int shift_y, int frames) {
  const StereoGeometry g = rig(w, h);
  const int margin = 32;
  const cv::Mat canvas_left = texture(w + 2 * margin, h + 2 * margin, 18);
  DepthImage canvas_depth(w + 2 * margin, h + 2 * margin, d_of(g, 100.0));
  const int edge = margin + w / 4;  // the wall covers canvas x ≥ edge: the image centre throughout
  fill_rect(canvas_depth, edge, 0, w + 2 * margin, h + 2 * margin, d_of(g, 10.0));

  ObstacleAvoider a(g, paper_config());
  Eigen::Vector2d previous(0, 0), first(0, 0);
  for (int k = 0; k < frames; ++k) {
    // Window origin moves by −shift so that the content moves by +shift.
    const cv::Rect window(margin - k * shift_x, margin - k * shift_y, w, h);
    const cv::Mat left = canvas_left(window).clone();
    const DepthImage depth(canvas_depth.mat()(window).clone());
    const Decision d = a.process(make_frame(left, depth, {0, 0, 5}));
    SCOPED_TRACE("frame " + std::to_string(k));
    ASSERT_FALSE(d.hover());
    expect_consistent_target(a, d);
    EXPECT_FALSE(brute(a, g.cx_px, g.cy_px).free);
    if (k == 0) {
      ASSERT_EQ(d.source, DecisionSource::kQuadtree);
      first = d.pixel;
    } else {
      EXPECT_TRUE(d.source == DecisionSource::kTracked || d.source == DecisionSource::kRing)
          << depthavoid::to_string(d.source);
      EXPECT_EQ(d.source, DecisionSource::kTracked);  // the target stays free: tracking holds it
      EXPECT_NEAR(d.pixel.x(), previous.x() + shift_x, 1.0);
      EXPECT_NEAR(d.pixel.y(), previous.y() + shift_y, 1.0);
      EXPECT_NEAR(d.pixel.x(), first.x() + k * shift_x, 1.5);
      EXPECT_NEAR(d.pixel.y(), first.y() + k * shift_y, 1.5);
    }
    previous = d.pixel;
  }
}

TEST(AvoiderSequence, TargetFollowsTheImageMotion160) { run_moving_sequence(160, 120, 2, 1, 8); }
TEST(AvoiderSequence, TargetFollowsTheImageMotion320) { run_moving_sequence(320, 240, 3, -1, 8); }

TEST(AvoiderSequence, ReplayCameraFeedsTheAvoider) {
  const StereoGeometry g = rig(kW, kH);
  const cv::Mat left = texture(kW, kH, 19);
  std::vector<depthavoid::StereoFrame> frames;
  for (int k = 0; k < 3; ++k) frames.push_back({left, wall_scene(g, 40), 0.1 * k});
  depthavoid::ReplayCamera camera(g, frames);
  ObstacleAvoider a(camera.geometry(), paper_config());
  depthavoid::StereoFrame sf;
  std::vector<DecisionSource> sources;
  while (camera.next(sf)) {
    Frame f = make_frame(sf.left, sf.depth, {0, 0, 5});
    f.timestamp_s = sf.timestamp_s;
    sources.push_back(a.process(f).source);
  }
  ASSERT_EQ(sources.size(), 3u);
  EXPECT_EQ(sources[0], DecisionSource::kQuadtree);
  EXPECT_EQ(sources[1], DecisionSource::kTracked);
  EXPECT_EQ(sources[2], DecisionSource::kTracked);
}

// ---- the safety invariant on random scenes ----------------------------------------------------

int uniform(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
double uniform_real(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
bool chance(Rng& rng, double p) { return std::bernoulli_distribution(p)(rng); }

struct RandomScene {
  cv::Mat left;
  DepthImage depth;
};

std::int16_t random_d(Rng& rng, const StereoGeometry& g, double tau) {
  switch (uniform(rng, 0, 5)) {
    case 0: return d_of(g, uniform_real(rng, 1.5, tau));                               // near
    case 1: return d_of(g, uniform_real(rng, 0.8 * tau, 1.3 * tau));                   // around τ
    case 2: return std::max<std::int16_t>(1, d_of(g, uniform_real(rng, tau, 400.0)));  // far
    case 3: return DepthImage::kInfinity;                                              // sky
    case 4: return DepthImage::kInvalid;                                               // no information
    default: return static_cast<std::int16_t>(uniform(rng, 1, 400));                   // anything
  }
}

RandomScene random_scene(Rng& rng, const StereoGeometry& g, double tau) {
  const int w = g.width, h = g.height;
  RandomScene s;
  s.left = texture(w, h, rng());
  // Background: mostly far or sky, so that all steps get their share of decisions.
  const int bg = uniform(rng, 0, 19);
  s.depth = DepthImage(w, h,
                       bg < 2    ? d_of(g, uniform_real(rng, 1.5, tau))
                       : bg < 5  ? d_of(g, uniform_real(rng, 0.8 * tau, 1.3 * tau))
                       : bg < 12 ? std::max<std::int16_t>(1, d_of(g, uniform_real(rng, tau, 400.0)))
                       : bg < 16 ? DepthImage::kInfinity
                       : bg < 18 ? DepthImage::kInvalid
                                 : random_d(rng, g, tau));
  if (chance(rng, 0.3)) {  // ground plane below the horizon, camera 1–3 m above it
    const double height_m = uniform_real(rng, 1.0, 3.0);
    for (int y = 0; y < h; ++y) {
      const double dy = y - g.cy_px;
      if (dy <= 0.5) continue;
      const double z = height_m * g.focal_px / dy;
      s.depth.mat().row(y).setTo(d_of(g, z));
    }
  }
  const int objects = uniform(rng, 0, 7);
  for (int k = 0; k < objects; ++k) {
    const int kind = uniform(rng, 0, 5);
    const std::int16_t d = random_d(rng, g, tau);
    if (kind == 0) {  // wall
      const int x0 = uniform(rng, -w / 4, w - 1), y0 = uniform(rng, -h / 4, h - 1);
      fill_rect(s.depth, x0, y0, x0 + uniform(rng, 4, w), y0 + uniform(rng, 4, h), d);
    } else if (kind == 1) {  // pole
      const int x0 = uniform(rng, 0, w - 1);
      fill_rect(s.depth, x0, uniform(rng, -h, h / 2), x0 + uniform(rng, 1, std::max(1, w / 8)), h, d);
    } else if (kind == 2) {  // hole: far or sky through a wall
      const int x0 = uniform(rng, 0, w - 1), y0 = uniform(rng, 0, h - 1);
      fill_rect(s.depth, x0, y0, x0 + uniform(rng, 2, w / 2), y0 + uniform(rng, 2, h / 2),
                chance(rng, 0.5) ? DepthImage::kInfinity : d_of(g, uniform_real(rng, tau * 1.05, 500.0)));
    } else if (kind == 3) {  // sky: invalid depth under a bright, textureless left image
      const int x0 = uniform(rng, 0, w - 1), y0 = uniform(rng, -h / 2, h / 2);
      const cv::Rect r = cv::Rect(x0, y0, uniform(rng, 4, w), uniform(rng, 4, h)) & cv::Rect(0, 0, w, h);
      if (r.area() > 0) {
        s.depth.mat()(r).setTo(DepthImage::kInvalid);
        s.left(r).setTo(uniform(rng, 140, 255));
      }
    } else if (kind == 4) {  // invalid region under texture
      const int x0 = uniform(rng, 0, w - 1), y0 = uniform(rng, 0, h - 1);
      fill_rect(s.depth, x0, y0, x0 + uniform(rng, 2, w / 2), y0 + uniform(rng, 2, h / 2), DepthImage::kInvalid);
    } else {  // specks: small patches of random values
      const int n = uniform(rng, 1, 30);
      for (int i = 0; i < n; ++i) {
        const int x0 = uniform(rng, 0, w - 1), y0 = uniform(rng, 0, h - 1);
        fill_rect(s.depth, x0, y0, x0 + uniform(rng, 1, 5), y0 + uniform(rng, 1, 5), random_d(rng, g, tau));
      }
    }
  }
  return s;
}

AvoiderConfig random_config(Rng& rng) {
  AvoiderConfig c;
  c.corridor.model = depthavoid::CorridorModel::kPaper;
  // The unbounded search: this test checks that a hover means no candidate is free, which a spent
  // per-frame budget does not promise (tests/test_budget.cpp checks what it promises instead).
  c.selection.budget.max_corridor_tests = 0;
  c.corridor.decision_distance_m = uniform_real(rng, 5.0, 60.0);
  c.corridor.radius_m = uniform_real(rng, 0.2, 3.0);
  c.selection.target_distance_m = uniform_real(rng, 1.0, c.corridor.decision_distance_m);
  c.stages.speck.enabled = chance(rng, 0.5);
  c.stages.speck.min_segment_size = uniform(rng, 0, 120);
  c.stages.speck.max_difference = uniform(rng, 1, 64);
  c.stages.sky.enabled = chance(rng, 0.7);
  c.stages.sky.require_top_connected = chance(rng, 0.3);
  c.selection.pyramid_top_level = uniform(rng, 1, 5);
  c.selection.quadtree.max_level = uniform(rng, 1, c.selection.pyramid_top_level);
  // Level 1 or 0 only now and then: a hover frame brute-forces every dark cell.
  const int finest = chance(rng, 0.1) ? 0 : std::min(2, c.selection.quadtree.max_level);
  c.selection.quadtree.min_level =
      uniform(rng, std::max(finest, c.selection.quadtree.max_level - 3), c.selection.quadtree.max_level);
  c.selection.ring.step1_spacing_px = uniform(rng, 1, 3);
  c.selection.ring.step2_spacing_px = uniform(rng, 2, 5);
  c.selection.ring.step1_radius_px = uniform_real(rng, 0.0, 6.0);
  c.selection.ring.step2_radius_px = uniform_real(rng, c.selection.ring.step1_radius_px, 20.0);
  c.stages.tracker.enabled = chance(rng, 0.5);
  c.selection.cost.azimuth_per_rad = uniform_real(rng, 0.0, 2.0);
  c.selection.cost.elevation_per_rad = uniform_real(rng, 0.0, 2.0);
  const int cz = uniform(rng, 0, 3);
  c.selection.cost.distance_per_m = cz == 0   ? 0.0
                                    : cz == 1 ? -uniform_real(rng, 0.0, 0.05)
                                              : uniform_real(rng, 0.0, 0.05);
  c.selection.cost.distance_cap_m = uniform_real(rng, 10.0, 200.0);
  Eigen::Vector4d q(uniform_real(rng, -1, 1), uniform_real(rng, -1, 1), uniform_real(rng, -1, 1),
                    uniform_real(rng, -1, 1));
  if (q.norm() < 1e-3) q = Eigen::Vector4d(1, 0, 0, 0);
  q.normalize();
  c.mount.R_vehicle_cam = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).toRotationMatrix();
  c.mount.t_vehicle_cam = Eigen::Vector3d(uniform_real(rng, -1, 1), uniform_real(rng, -1, 1), uniform_real(rng, -1, 1));
  return c;
}

Eigen::Vector3d random_velocity(Rng& rng) {
  switch (uniform(rng, 0, 5)) {
    case 0: return Eigen::Vector3d::Zero();
    case 1: return {uniform_real(rng, -3, 3), uniform_real(rng, -3, 3), -uniform_real(rng, 0.1, 5)};  // backward
    case 2:
      return {uniform_real(rng, -20, 20), uniform_real(rng, -20, 20), uniform_real(rng, 0.1, 2)};  // mostly outside
    default: return {uniform_real(rng, -2, 2), uniform_real(rng, -1.5, 1.5), uniform_real(rng, 2, 6)};
  }
}

/// The brute-force corridor of the avoider's last filtered depth image, each pixel computed once.
///
/// Per pixel this is test_corridor_brute_force's predicate (eq. 9–11, the same expressions, so the
/// same floating-point results), with shortcuts that cannot change free/blocked nor the distance
/// of a free corridor: only pixels within the bounding box (plus a pixel of margin) of the
/// largest corridor ellipse in the image (that of its nearest point) are visited, nearest rows
/// first; a pixel whose d is not larger than that of the nearest obstacle so far is skipped (it
/// cannot be nearer); the scan stops at the first obstacle at or nearer than τ. Every 97th query
/// is also run through the library's test_corridor_brute_force and must agree (and the chosen
/// corridor of every decision is checked with test_corridor_brute_force itself).
class BruteCache {
 public:
  explicit BruteCache(const ObstacleAvoider& a) : a_(a) {
    const StereoGeometry& g = a.geometry();
    const DepthImage& depth = a.filtered_depth();
    double lo = 0, hi = 0;
    cv::minMaxLoc(depth.mat(), &lo, &hi);
    max_d_ = static_cast<std::int16_t>(hi);
    depth_lut_.assign(static_cast<size_t>(std::max<int>(max_d_, 0)) + 1, std::numeric_limits<double>::infinity());
    for (int d = 1; d <= max_d_; ++d) {
      depth_lut_[static_cast<size_t>(d)] = depthavoid::detail::depth_of(static_cast<std::int16_t>(d), g);
    }
  }
  const CorridorResult& operator()(double x, double y) {
    const auto key = std::make_pair(x, y);
    auto it = cache_.find(key);
    if (it == cache_.end()) {
      CorridorResult r = fast(x, y);
      if (queries_ % 97 == 0) {
        ++cross_checks_;
        const CorridorResult ref = brute(a_, x, y);
        EXPECT_EQ(ref.free, r.free) << "(" << x << ", " << y << ")";
        if (ref.free) {
          EXPECT_EQ(ref.obstacle_distance_m, r.obstacle_distance_m);
        }
        r = ref;
      }
      ++queries_;
      it = cache_.emplace(key, r).first;
    }
    return it->second;
  }

 private:
  CorridorResult fast(double xp, double yp) const {
    const StereoGeometry& g = a_.geometry();
    const DepthImage& depth = a_.filtered_depth();
    const double radius_m = a_.config().corridor.radius_m, tau = a_.config().corridor.decision_distance_m;
    const double f = g.focal_px;
    const double ax = std::sqrt(f * f + (xp - g.cx_px) * (xp - g.cx_px)) * radius_m / f;  // eq. 10
    const double ay = std::sqrt(f * f + (yp - g.cy_px) * (yp - g.cy_px)) * radius_m / f;
    auto term = [](double diff, double a) { return diff == 0.0 ? 0.0 : diff * diff / (a * a); };
    double nearest = std::numeric_limits<double>::infinity();
    std::int16_t nearest_d = 0;
    if (max_d_ > 0 && std::isfinite(depth_lut_[static_cast<size_t>(max_d_)])) {
      // |x − xp| ≤ ax·f/Z and |y − yp| ≤ ay·f/Z inside the corridor at depth Z ≥ Z_min.
      const double z_min = depth_lut_[static_cast<size_t>(max_d_)];
      const double hx = ax * f / z_min + 1.0, hy = ay * f / z_min + 1.0;
      const int x0 = static_cast<int>(std::max(0.0, std::floor(xp - hx)));
      const int x1 = static_cast<int>(std::min(depth.width() - 1.0, std::ceil(xp + hx)));
      const int yc = static_cast<int>(std::min(depth.height() - 1.0, std::max(0.0, std::floor(yp + 0.5))));
      const int reach = static_cast<int>(std::ceil(hy)) + 1;
      for (int k = 0; k <= 2 * reach && !(nearest <= tau); ++k) {
        const int y = yc + (k % 2 == 0 ? k / 2 : -(k + 1) / 2);  // yc, yc − 1, yc + 1, …
        if (y < 0 || y >= depth.height()) continue;
        const std::int16_t* row = depth.row(y);
        for (int x = x0; x <= x1; ++x) {
          if (row[x] <= nearest_d) continue;  // invalid, sky, or not nearer than the nearest so far
          const double z = depth_lut_[static_cast<size_t>(row[x])];
          if (!std::isfinite(z)) continue;
          const double X = z * (x - g.cx_px) / f, Y = z * (y - g.cy_px) / f;  // eq. 9
          const double Xp = z * (xp - g.cx_px) / f, Yp = z * (yp - g.cy_px) / f;
          if (term(X - Xp, ax) + term(Y - Yp, ay) <= 1.0 && z < nearest) {  // eq. 11
            nearest = z;
            nearest_d = row[x];
            if (nearest <= tau) break;
          }
        }
      }
    }
    CorridorResult r;
    r.obstacle_distance_m = nearest;
    r.evidence = depthavoid::detail::ray_pixel_valid(depth, xp, yp) || std::isfinite(nearest);
    r.free = r.evidence && nearest > tau;
    return r;
  }

  const ObstacleAvoider& a_;
  std::vector<double> depth_lut_;
  std::int16_t max_d_ = 0;
  std::map<std::pair<double, double>, CorridorResult> cache_;
  static long queries_, cross_checks_;

 public:
  static long queries() { return queries_; }
  static long cross_checks() { return cross_checks_; }
};
long BruteCache::queries_ = 0;
long BruteCache::cross_checks_ = 0;

/// The independent check of one decision (see the test below).
void check_invariant(const ObstacleAvoider& a, const Decision& d, const Frame& f, int& hovers) {
  const StereoGeometry& g = a.geometry();
  const AvoiderConfig& c = a.config();
  BruteCache brute_at(a);
  // Every corridor the avoider tested agrees with the brute force (free/blocked, distance when
  // free).
  for (const auto& t : a.tested_corridors()) {
    const CorridorResult& bf = brute_at(t.x_px, t.y_px);
    EXPECT_EQ(bf.free, t.free) << "tested corridor (" << t.x_px << ", " << t.y_px << ") of step "
                               << depthavoid::to_string(t.step);
    if (t.free) {
      EXPECT_EQ(bf.obstacle_distance_m, t.obstacle_distance_m);
    }
  }
  const auto v_px = velocity_pixel(g, f.v_cam);
  const auto goal_px = f.goal_direction_cam ? goal_pixel(g, *f.goal_direction_cam) : std::nullopt;
  // Earlier steps did not have a free corridor when a later one decided.
  if (goal_px && d.source != DecisionSource::kGoal) {
    EXPECT_FALSE(brute_at(goal_px->x(), goal_px->y()).free);
  }
  if (v_px && d.source != DecisionSource::kGoal && d.source != DecisionSource::kVelocity) {
    EXPECT_FALSE(brute_at(v_px->x(), v_px->y()).free);
  }
  if (d.source == DecisionSource::kGoal) {
    ASSERT_TRUE(goal_px.has_value());
    EXPECT_EQ(d.pixel, *goal_px);
  }
  if (d.source == DecisionSource::kVelocity) {
    ASSERT_TRUE(v_px.has_value());
    EXPECT_EQ(d.pixel, *v_px);
  }
  if (!d.hover()) {
    expect_consistent_target(a, d);
    ASSERT_TRUE(a.target_pixel().has_value());
    return;
  }
  ++hovers;
  EXPECT_EQ(d.free_distance_m, 0.0);
  EXPECT_EQ(d.target_vehicle, Eigen::Vector3d::Zero());
  EXPECT_FALSE(a.target_pixel().has_value());
  for (const auto& t : a.tested_corridors()) EXPECT_FALSE(t.free);
  // My own pyramid and quadtree over the filtered depth: no dark cell's corridor is free.
  const DisparityPyramid pyr(a.filtered_depth(), c.selection.pyramid_top_level);
  std::vector<Candidate> cands;
  depthavoid::quadtree_candidates(pyr, g, c.corridor.decision_distance_m, c.selection.quadtree, cands);
  EXPECT_EQ(cands.size(), a.dark_cells().size());
  for (const Candidate& k : cands) {
    EXPECT_FALSE(brute_at(k.x_px, k.y_px).free)
        << "hover, but dark cell (" << k.x_px << ", " << k.y_px << ") has a free corridor";
  }
  if (v_px) {
    EXPECT_FALSE(brute_at(v_px->x(), v_px->y()).free);
  }
}

TEST(AvoiderInvariant, NonHoverIsFreeHoverHasNothingFreeAndEarlyStopKeepsTheArgmin) {
  Rng rng = depthavoid::test::rng(0xA701D);
  const int n = depthavoid::test::case_count(1000);
  int hovers = 0, frames_checked = 0;
  int by_source[6] = {0, 0, 0, 0, 0, 0};
  for (int i = 0; i < n; ++i) {
    const int w = uniform(rng, 64, 160);
    const int h = uniform(rng, 48, 120);
    const StereoGeometry g = rig(w, h);
    AvoiderConfig ca = random_config(rng);
    ca.selection.test_all_candidates = false;
    AvoiderConfig cb = ca;
    cb.selection.test_all_candidates = true;
    ObstacleAvoider a(g, ca), b(g, cb);
    const int frames = uniform(rng, 1, 3);
    RandomScene scene = random_scene(rng, g, ca.corridor.decision_distance_m);
    for (int k = 0; k < frames; ++k) {
      if (k > 0) {
        if (chance(rng, 0.5)) {
          scene = random_scene(rng, g, ca.corridor.decision_distance_m);
        } else {  // the same scene, shifted by a few px
          const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, uniform(rng, -4, 4), 0, 1, uniform(rng, -3, 3));
          cv::Mat left, depth;
          cv::warpAffine(scene.left, left, m, scene.left.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
          cv::warpAffine(scene.depth.mat(), depth, m, scene.left.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
          scene.left = left;
          scene.depth = DepthImage(depth);
        }
      }
      Frame f = make_frame(scene.left, scene.depth, random_velocity(rng));
      if (chance(rng, 0.4)) {
        f.goal_direction_cam =
            Eigen::Vector3d(uniform_real(rng, -1, 1), uniform_real(rng, -0.8, 0.8), uniform_real(rng, -0.2, 1.5));
      }
      SCOPED_TRACE("case " + std::to_string(i) + " frame " + std::to_string(k) + " size " + std::to_string(w) + "x" +
                   std::to_string(h));
      const Decision da = a.process(f);
      const Decision db = b.process(f);
      ASSERT_EQ(da.source, db.source) << depthavoid::to_string(da.source) << " vs " << depthavoid::to_string(db.source);
      if (!da.hover()) {
        ASSERT_EQ(da.pixel, db.pixel);
        ASSERT_EQ(da.free_distance_m, db.free_distance_m);
      }
      EXPECT_LE(da.counts.corridors_tested, db.counts.corridors_tested);
      check_invariant(a, da, f, hovers);
      if (::testing::Test::HasFatalFailure()) return;
      ++by_source[static_cast<int>(da.source)];
      ++frames_checked;
    }
    if (::testing::Test::HasFailure()) return;
  }
  std::printf(
      "  %d frames: goal %d, velocity %d, tracked %d, ring %d, quadtree %d, hover %d; %ld "
      "corridors "
      "brute-forced, %ld of them also by test_corridor_brute_force\n",
      frames_checked, by_source[0], by_source[1], by_source[2], by_source[3], by_source[4], by_source[5],
      BruteCache::queries(), BruteCache::cross_checks());
  // Every step decided somewhere, so the invariant was exercised on all of them.
  for (int s = 0; s < 6; ++s) EXPECT_GT(by_source[s], 0) << depthavoid::to_string(static_cast<DecisionSource>(s));
}

// ---- validation -------------------------------------------------------------------------------

struct BadConfig {
  const char* expected;  // the field the message must name
  void (*mutate)(AvoiderConfig&);
};

TEST(AvoiderValidation, EveryFieldOutOfRangeNamesTheField) {
  const BadConfig cases[] = {
      {"decision_distance_m", [](AvoiderConfig& c) { c.corridor.decision_distance_m = 0; }},
      {"decision_distance_m", [](AvoiderConfig& c) { c.corridor.decision_distance_m = -5; }},
      {"decision_distance_m", [](AvoiderConfig& c) { c.corridor.decision_distance_m = std::nan(""); }},
      {"decision_distance_m", [](AvoiderConfig& c) { c.corridor.decision_distance_m = HUGE_VAL; }},
      {"corridor.radius_m", [](AvoiderConfig& c) { c.corridor.radius_m = 0; }},
      {"corridor.radius_m", [](AvoiderConfig& c) { c.corridor.radius_m = std::nan(""); }},
      {"target_distance_m", [](AvoiderConfig& c) { c.selection.target_distance_m = -1; }},
      {"target_distance_m", [](AvoiderConfig& c) { c.selection.target_distance_m = HUGE_VAL; }},
      {"pyramid_top_level", [](AvoiderConfig& c) { c.selection.pyramid_top_level = -1; }},
      {"pyramid_top_level", [](AvoiderConfig& c) { c.selection.pyramid_top_level = 13; }},
      {"max_level", [](AvoiderConfig& c) { c.selection.quadtree.max_level = 6; }},  // > pyramid_top_level 5
      {"max_level", [](AvoiderConfig& c) { c.selection.pyramid_top_level = 3; }},   // default max_level 5 > 3
      {"max_level", [](AvoiderConfig& c) { c.selection.quadtree.max_level = -1; }},
      {"min_level", [](AvoiderConfig& c) { c.selection.quadtree.min_level = 6; }},
      {"min_level", [](AvoiderConfig& c) { c.selection.quadtree.min_level = -1; }},
      {"step1_spacing_px", [](AvoiderConfig& c) { c.selection.ring.step1_spacing_px = 0; }},
      {"step2_spacing_px", [](AvoiderConfig& c) { c.selection.ring.step2_spacing_px = -2; }},
      {"step1_radius_px", [](AvoiderConfig& c) { c.selection.ring.step1_radius_px = -1; }},
      {"step2_radius_px", [](AvoiderConfig& c) { c.selection.ring.step2_radius_px = 3; }},  // < r1 = 5
      {"window_px", [](AvoiderConfig& c) { c.stages.tracker.window_px = 1; }},
      {"pyramid_levels", [](AvoiderConfig& c) { c.stages.tracker.pyramid_levels = 9; }},
      {"max_iterations", [](AvoiderConfig& c) { c.stages.tracker.max_iterations = 0; }},
      {"epsilon_px", [](AvoiderConfig& c) { c.stages.tracker.epsilon_px = 0; }},
      {"max_forward_backward_error_px",
       [](AvoiderConfig& c) { c.stages.tracker.max_forward_backward_error_px = std::nan(""); }},
      {"azimuth_per_rad", [](AvoiderConfig& c) { c.selection.cost.azimuth_per_rad = -1; }},
      {"elevation_per_rad", [](AvoiderConfig& c) { c.selection.cost.elevation_per_rad = -0.5; }},
      {"distance_per_m", [](AvoiderConfig& c) { c.selection.cost.distance_per_m = std::nan(""); }},
      {"distance_cap_m", [](AvoiderConfig& c) { c.selection.cost.distance_cap_m = 0; }},
      {"R_vehicle_cam", [](AvoiderConfig& c) { c.mount.R_vehicle_cam = 2.0 * Eigen::Matrix3d::Identity(); }},
      {"R_vehicle_cam", [](AvoiderConfig& c) { c.mount.R_vehicle_cam = Eigen::Vector3d(1, 1, -1).asDiagonal(); }},
      {"R_vehicle_cam", [](AvoiderConfig& c) { c.mount.R_vehicle_cam(0, 1) = 0.01; }},
      {"R_vehicle_cam", [](AvoiderConfig& c) { c.mount.R_vehicle_cam(2, 2) = std::nan(""); }},
      {"t_vehicle_cam", [](AvoiderConfig& c) { c.mount.t_vehicle_cam.x() = HUGE_VAL; }},
      {"max_difference", [](AvoiderConfig& c) { c.stages.speck.max_difference = -1; }},
      {"min_segment_size", [](AvoiderConfig& c) { c.stages.speck.min_segment_size = -1; }},
      {"texture_threshold", [](AvoiderConfig& c) { c.stages.sky.texture_threshold = 257; }},
      {"brightness_threshold", [](AvoiderConfig& c) { c.stages.sky.brightness_threshold = 256; }},
      {"brightness_threshold", [](AvoiderConfig& c) { c.stages.sky.brightness_threshold = -2; }},
  };
  const StereoGeometry g = rig(kW, kH);
  for (const BadConfig& bad : cases) {
    AvoiderConfig c;
    bad.mutate(c);
    SCOPED_TRACE(bad.expected);
    for (int via_constructor = 0; via_constructor < 2; ++via_constructor) {
      try {
        if (via_constructor) {
          ObstacleAvoider a(g, c);
        } else {
          c.validate();
        }
        ADD_FAILURE() << "no Error for a bad " << bad.expected;
      } catch (const depthavoid::Error& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.rfind("depthavoid: ", 0), 0u) << what;
        EXPECT_NE(what.find(bad.expected), std::string::npos) << what;
      }
    }
  }
  // Boundary values that are fine.
  AvoiderConfig ok;
  ok.selection.pyramid_top_level = 0;
  ok.selection.quadtree.max_level = 0;
  ok.selection.quadtree.min_level = 0;
  ok.selection.ring.step1_radius_px = 0;
  ok.selection.ring.step2_radius_px = 0;
  ok.selection.cost.distance_per_m = -1;
  ok.mount.R_vehicle_cam = Eigen::AngleAxisd(3.0, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  EXPECT_NO_THROW(ok.validate());
  EXPECT_NO_THROW(ObstacleAvoider(g, ok));
  // A bad geometry is refused as well.
  StereoGeometry bad_g = g;
  bad_g.focal_px = 0;
  EXPECT_THROW(ObstacleAvoider(bad_g, AvoiderConfig{}), depthavoid::Error);
}

TEST(AvoiderValidation, BadFramesThrow) {
  const StereoGeometry g = rig(kW, kH);
  ObstacleAvoider a(g, paper_config());
  const cv::Mat left = texture(kW, kH, 20);
  const DepthImage depth(kW, kH, d_of(g, 100.0));
  auto expect_error = [&](const Frame& f, const char* what) {
    SCOPED_TRACE(what);
    try {
      a.process(f);
      ADD_FAILURE() << "no Error";
    } catch (const depthavoid::Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("depthavoid: ", 0), 0u) << e.what();
    }
  };
  expect_error(make_frame(texture(kW - 1, kH, 20), depth, {0, 0, 5}), "left smaller than depth");
  expect_error(make_frame(texture(2 * kW, 2 * kH, 20), DepthImage(2 * kW, 2 * kH, 6), {0, 0, 5}),
               "depth of another resolution than the geometry");
  expect_error(make_frame(cv::Mat(), depth, {0, 0, 5}), "empty left image");
  expect_error(make_frame(left, DepthImage(), {0, 0, 5}), "empty depth image");
  expect_error(make_frame(cv::Mat(kH, kW, CV_16UC1, cv::Scalar(100)), depth, {0, 0, 5}), "16-bit left image");
  expect_error(make_frame(cv::Mat(kH, kW, CV_8UC2, cv::Scalar(100, 100)), depth, {0, 0, 5}), "two-channel left image");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  expect_error(make_frame(left, depth, {nan, 0, 5}), "NaN velocity");
  expect_error(make_frame(left, depth, {0, inf, 5}), "infinite velocity");
  expect_error(make_frame(left, depth, {0, 0, 5}, Eigen::Vector3d(0, nan, 1)), "NaN goal");
  expect_error(make_frame(left, depth, {0, 0, 5}, Eigen::Vector3d(0, 0, -inf)), "infinite goal");
  // After all that the avoider still works, and colour input is accepted.
  cv::Mat bgr, bgra;
  cv::cvtColor(left, bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(left, bgra, cv::COLOR_GRAY2BGRA);
  EXPECT_EQ(a.process(make_frame(left, depth, {0, 0, 5})).source, DecisionSource::kVelocity);
  EXPECT_EQ(a.process(make_frame(bgr, depth, {0, 0, 5})).source, DecisionSource::kVelocity);
  EXPECT_EQ(a.process(make_frame(bgra, depth, {0, 0, 5})).source, DecisionSource::kVelocity);
  // The frame's depth image is not modified (the avoider filters a copy).
  DepthImage specks(kW, kH, d_of(g, 100.0));
  fill_rect(specks, 10, 10, 12, 12, d_of(g, 3.0));  // a 4-px speck
  const DepthImage before = specks.clone();
  const Decision d = a.process(make_frame(left, specks, {0, 0, 5}));
  EXPECT_EQ(d.counts.specks_removed, 4);
  EXPECT_EQ(cv::norm(specks.mat(), before.mat(), cv::NORM_INF), 0.0);
  EXPECT_EQ(a.filtered_depth().at(10, 10), DepthImage::kInvalid);
}

TEST(AvoiderValidation, RegionsOfLargerImagesAreAcceptedAsFrames) {
  // Non-continuous cv::Mat views (a camera's ROI) give the same decisions as compact copies.
  const StereoGeometry g = rig(kW, kH);
  const cv::Mat big_left = texture(kW + 20, kH + 10, 21);
  DepthImage big_depth(kW + 20, kH + 10, d_of(g, 100.0));
  fill_rect(big_depth, 7 + 40, 0, kW + 20, kH + 10, d_of(g, 10.0));
  const cv::Rect roi(7, 3, kW, kH);
  const cv::Mat left_view = big_left(roi);
  const DepthImage depth_view(big_depth.mat()(roi));
  ASSERT_FALSE(left_view.isContinuous());
  ASSERT_FALSE(depth_view.mat().isContinuous());
  ObstacleAvoider a(g, paper_config()), b(g, paper_config());
  for (int k = 0; k < 3; ++k) {
    const Decision da = a.process(make_frame(left_view, depth_view, {0, 0, 5}));
    const Decision db = b.process(make_frame(left_view.clone(), depth_view.clone(), {0, 0, 5}));
    EXPECT_EQ(da.source, db.source);
    EXPECT_EQ(da.pixel, db.pixel);
    EXPECT_EQ(cv::norm(a.filtered_depth().mat(), b.filtered_depth().mat(), cv::NORM_INF), 0.0);
  }
}

// ---- ReplayCamera -----------------------------------------------------------------------------

TEST(ReplayCamera, YieldsFramesInOrderThenFalse) {
  const StereoGeometry g = rig(64, 48);
  std::vector<depthavoid::StereoFrame> frames;
  for (int k = 0; k < 4; ++k) {
    frames.push_back({texture(64, 48, static_cast<std::uint64_t>(30 + k)),
                      DepthImage(64, 48, static_cast<std::int16_t>(k)), 0.5 * k});
  }
  depthavoid::ReplayCamera camera(g, frames);
  EXPECT_EQ(camera.size(), 4u);
  EXPECT_EQ(camera.geometry().width, 64);
  EXPECT_DOUBLE_EQ(camera.geometry().focal_px, g.focal_px);
  for (int pass = 0; pass < 2; ++pass) {
    depthavoid::StereoFrame f;
    for (int k = 0; k < 4; ++k) {
      ASSERT_TRUE(camera.next(f));
      EXPECT_DOUBLE_EQ(f.timestamp_s, 0.5 * k);
      EXPECT_EQ(f.depth.at(5, 5), k);
      EXPECT_EQ(cv::norm(f.left, frames[static_cast<size_t>(k)].left, cv::NORM_INF), 0.0);
    }
    f.timestamp_s = -7.0;
    EXPECT_FALSE(camera.next(f));
    EXPECT_DOUBLE_EQ(f.timestamp_s, -7.0);  // untouched
    EXPECT_FALSE(camera.next(f));
    camera.rewind();
  }
  // Through the interface.
  depthavoid::StereoCamera& base = camera;
  depthavoid::StereoFrame f;
  EXPECT_TRUE(base.next(f));
  EXPECT_EQ(base.geometry().height, 48);
  // No frames at all is a valid, empty stream.
  depthavoid::ReplayCamera empty(g, {});
  EXPECT_FALSE(empty.next(f));
}

// A Frame starts from the camera's StereoFrame: the images shared (no copy), the time kept, the
// vehicle's part unset; the decision equals the one from a Frame filled by hand.
TEST(ReplayCamera, FrameFromTheCamerasFrame) {
  const StereoGeometry g = rig(64, 48);
  depthavoid::StereoFrame camera_frame{texture(64, 48, 41), DepthImage(64, 48, DepthImage::kInfinity), 2.5};
  const depthavoid::Frame f(camera_frame);
  EXPECT_EQ(f.left.data, camera_frame.left.data);
  EXPECT_EQ(f.depth.mat().data, camera_frame.depth.mat().data);
  EXPECT_EQ(f.timestamp_s, 2.5);
  EXPECT_FALSE(f.v_vehicle || f.gravity_vehicle || f.now_s || f.goal_direction_cam || f.pose || f.horizon);
  EXPECT_EQ(f.v_cam, Eigen::Vector3d::Zero());
  depthavoid::Frame by_hand;
  by_hand.left = camera_frame.left;
  by_hand.depth = camera_frame.depth;
  by_hand.timestamp_s = 2.5;
  ObstacleAvoider a(g), b(g);
  const depthavoid::Decision da = a.process(f), db = b.process(by_hand);
  ASSERT_FALSE(da.hover());  // open: the optical axis is free
  EXPECT_EQ(da.source, db.source);
  EXPECT_EQ(da.pixel, db.pixel);
  EXPECT_EQ(da.timestamp_s, 2.5);
}

TEST(ReplayCamera, RejectsFramesOfTheWrongSize) {
  const StereoGeometry g = rig(64, 48);
  auto make = [](int lw, int lh, int dw, int dh) {
    return depthavoid::StereoFrame{texture(lw, lh, 1), DepthImage(dw, dh, 6), 0.0};
  };
  const std::vector<std::vector<depthavoid::StereoFrame>> bad = {
      {make(64, 48, 64, 48), make(64, 48, 32, 48)},                      // depth of another size
      {make(64, 48, 48, 64)},                                            // transposed
      {make(32, 48, 32, 48)},                                            // both consistent, but not the geometry
      {make(64, 48, 64, 48), make(64, 47, 64, 48)},                      // left of another size
      {depthavoid::StereoFrame{cv::Mat(), DepthImage(64, 48, 6), 0.0}},  // empty left
      {depthavoid::StereoFrame{texture(64, 48, 1), DepthImage(), 0.0}},  // empty depth
  };
  for (size_t i = 0; i < bad.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_THROW(depthavoid::ReplayCamera(g, bad[i]), depthavoid::Error);
  }
  try {
    depthavoid::ReplayCamera(g, bad[0]);
  } catch (const depthavoid::Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
  }
  StereoGeometry bad_g = g;
  bad_g.baseline_m = -1;
  EXPECT_THROW(depthavoid::ReplayCamera(bad_g, {}), depthavoid::Error);
}

}  // namespace
