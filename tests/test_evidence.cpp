// What counts as evidence for a free corridor: constructions that an earlier safe model called
// free although an obstacle was in the corridor, each with the rule that now refuses it.
//   - a cross-section that holds no pixel position was not observed;
//   - the near-field memory forgets an obstacle only when the pixels of its footprint measure
//     it (or what lies behind it) again: an invalid pixel or sky there keeps it, and so does a
//     valid pixel at the footprint's centre when the rest of the footprint is invalid;
//   - a full memory drops what the current frame sees before what it kept from earlier frames;
//   - a frame without a pose (after one with) ages the memory instead of switching it off;
//   - without any pose the memory keeps a hover's near obstacles for a short time, widened by the
//     turn it cannot see, so that a hover that turns away does not go into the trunk;
//   - a measured disparity stands for d ± σ: blocked or free on the near end, the target within
//     the far end.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/near_field.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "test_support.hpp"

namespace {

using namespace depthavoid;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- a cross-section without pixel positions ---------------------------------------------------

// r = 0.4 px at z_near, the ray between four pixel centres (0.71 px from each): no slice of the
// corridor holds a pixel position. On an all-invalid image nothing was observed, so it is not
// free in either implementation (it was: a slice without positions counted as seen).
TEST(Evidence, ACrossSectionWithoutPixelPositionsIsNotSeen) {
  const StereoGeometry g = test::paper_rig(640, 480);
  const DepthImage depth(640, 480, DepthImage::kInvalid);
  const DisparityPyramid pyramid(depth, 5);
  const CorridorConfig rule;  // safe model
  const double r = 0.4 * rule.near_distance_m / g.focal_px;
  const CorridorQuery q{std::floor(g.cx_px) + 0.5, std::floor(g.cy_px) + 0.5, r, rule.decision_distance_m};
  // The premise: no slice holds a position.
  std::array<double, kMaxCorridorSlices> depths{}, weights{};
  const int n = corridor_slices(rule.near_distance_m, q.decision_distance_m, depths, weights);
  for (int k = 0; k < n; ++k) {
    const SliceCoverage c = slice_coverage_brute_force(depth, g, q.x_px, q.y_px, r, depths[static_cast<size_t>(k)]);
    ASSERT_EQ(c.positions, 0) << depths[static_cast<size_t>(k)];
    EXPECT_EQ(c.unseen_fraction(), 1.0);
  }
  for (const CorridorResult& res : {test_corridor(pyramid, g, rule, q), test_corridor_brute_force(depth, g, rule, q)}) {
    EXPECT_FALSE(res.seen);
    EXPECT_FALSE(res.free);
    EXPECT_EQ(res.unseen_fraction, 1.0);
  }
  // With one pixel position on the axis (the ray through a pixel centre) and the pixels around it
  // far (the pyramid's bound counts whole 2x2 blocks), the same thin corridor is seen and free.
  DepthImage one = depth;
  const int cx = static_cast<int>(std::floor(g.cx_px)), cy = static_cast<int>(std::floor(g.cy_px));
  for (int y = cy - 2; y <= cy + 2; ++y) {
    for (int x = cx - 2; x <= cx + 2; ++x) one.at(x, y) = test::code_of_depth(g, 200.0);
  }
  const DisparityPyramid one_pyramid(one, 5);
  const CorridorQuery centred{static_cast<double>(cx), static_cast<double>(cy), r, rule.decision_distance_m};
  EXPECT_TRUE(test_corridor_brute_force(one, g, rule, centred).free);
  EXPECT_TRUE(test_corridor(one_pyramid, g, rule, centred).free);
}

// ---- the near-field memory ----------------------------------------------------------------------

constexpr int kW = 160, kH = 120;
// A trunk 3 m ahead, slightly right of the axis: pixels x in [88, 100), y in [20, 100).
constexpr int kTrunkX0 = 88, kTrunkX1 = 100, kTrunkY0 = 20, kTrunkY1 = 100;
constexpr double kTrunkZ = 3.0;

StereoGeometry rig() { return test::paper_rig(kW, kH); }

DepthImage scene_with_trunk(const StereoGeometry& g, std::int16_t background) {
  DepthImage d(kW, kH, background);
  for (int y = kTrunkY0; y < kTrunkY1; ++y) {
    for (int x = kTrunkX0; x < kTrunkX1; ++x) d.at(x, y) = test::code_of_depth(g, kTrunkZ);
  }
  return d;
}

// The trunk's pixels replaced by `value`, the rest as `background`.
DepthImage trunk_replaced(std::int16_t background, std::int16_t value) {
  DepthImage d(kW, kH, background);
  for (int y = kTrunkY0; y < kTrunkY1; ++y) {
    for (int x = kTrunkX0; x < kTrunkX1; ++x) d.at(x, y) = value;
  }
  return d;
}

// The memory's distance (m, along the ray) to the trunk on the ray through its middle pixel.
double trunk_distance(const NearFieldMemory& m, const StereoGeometry& g, const CameraPose& pose = {}) {
  const Eigen::Vector3d world = g.point_from_pixel(0.5 * (kTrunkX0 + kTrunkX1 - 1), 60.0, kTrunkZ);
  const Eigen::Vector3d cam = pose.R_world_cam.transpose() * (world - pose.t_world_cam);
  return m.nearest_in_cylinder(cam.normalized(), 0.3, 10.0);
}

struct Memory {
  StereoGeometry g = rig();
  NearFieldMemory memory;
  explicit Memory(const NearFieldConfig& c = {}) : memory(c) {}
  void see(const DepthImage& d, double t, const CameraPose& pose = {}) {
    const DisparityPyramid p(d, 5);
    memory.update(pose, t, d, p, g, 0, 0);
  }
};

TEST(Evidence, SkyDoesNotEraseARememberedObstacle) {
  Memory m;
  const std::int16_t far = test::code_of_depth(m.g, 60.0);
  m.see(scene_with_trunk(m.g, far), 0.0);
  // The next frame takes the bright, flat trunk for sky: its pixels are "infinitely far".
  m.see(trunk_replaced(far, DepthImage::kInfinity), 0.1);
  EXPECT_LE(trunk_distance(m.memory, m.g), kTrunkZ);
  // Unmatched (invalid) likewise keeps it.
  Memory u;
  u.see(scene_with_trunk(u.g, far), 0.0);
  u.see(trunk_replaced(far, DepthImage::kInvalid), 0.1);
  EXPECT_LE(trunk_distance(u.memory, u.g), kTrunkZ);
}

TEST(Evidence, AValidPixelAtACellsCentreDoesNotEraseItsObstacle) {
  Memory m;
  const std::int16_t far = test::code_of_depth(m.g, 60.0);
  m.see(scene_with_trunk(m.g, far), 0.0);
  ASSERT_FALSE(m.memory.points().empty());
  // Now the trunk's pixels are invalid but for the one under each remembered point, which
  // measures the background.
  DepthImage next = trunk_replaced(far, DepthImage::kInvalid);
  for (const RememberedPoint& p : m.memory.points()) {
    const Eigen::Vector2d px = m.g.pixel_from_point(p.p_world);
    next.at(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))) = far;
  }
  m.see(next, 0.1);
  EXPECT_LE(trunk_distance(m.memory, m.g), kTrunkZ);
}

TEST(Evidence, AnObstacleMeasuredFartherNowIsForgotten) {
  // The control of the two above: when the trunk's own pixels measure the background, it is gone.
  Memory m;
  const std::int16_t far = test::code_of_depth(m.g, 60.0);
  m.see(scene_with_trunk(m.g, far), 0.0);
  m.see(DepthImage(kW, kH, far), 0.1);
  EXPECT_EQ(trunk_distance(m.memory, m.g), kInf);
  EXPECT_TRUE(m.memory.points().empty());
  // And measured where it was: the current frame's point stands for it, the old one goes.
  Memory again;
  again.see(scene_with_trunk(again.g, far), 0.0);
  const size_t first = again.memory.points().size();
  again.see(scene_with_trunk(again.g, far), 0.1);
  EXPECT_EQ(again.memory.points().size(), first);
  EXPECT_TRUE(again.memory.kept_points_cam().empty());
}

TEST(Evidence, AFullMemoryKeepsWhatTheCameraNoLongerSees) {
  NearFieldConfig c;
  c.capacity = 64;
  Memory m(c);
  const std::int16_t far = test::code_of_depth(m.g, 60.0);
  m.see(scene_with_trunk(m.g, far), 0.0);
  const size_t trunk_points = m.memory.points().size();
  ASSERT_GT(trunk_points, 0u);
  ASSERT_LT(trunk_points, 64u);
  // The camera turns 60° to the left and faces a wall 2 m away across the whole image: far more
  // near cells than the memory holds.
  CameraPose turned;
  turned.R_world_cam =
      Eigen::AngleAxisd(-60.0 * 3.14159265358979323846 / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  m.see(DepthImage(kW, kH, test::code_of_depth(m.g, 2.0)), 0.1, turned);
  EXPECT_EQ(m.memory.points().size(), 64u);
  EXPECT_EQ(m.memory.kept_points_cam().size(), trunk_points);
  EXPECT_LE(trunk_distance(m.memory, m.g, turned), kTrunkZ);
}

// The avoider: a frame with a pose sees the trunk beside the velocity's ray; the next frame has no
// pose and shows only the background (the trunk unmatched as far). The velocity's corridor must
// not be free: the memory, aged, still blocks it.
TEST(Evidence, AFrameWithoutAPoseAgesTheMemory) {
  const StereoGeometry g = rig();
  AvoiderConfig config;
  config.stages.tracker.enabled = false;
  config.stages.speck.enabled = false;
  config.stages.sky.enabled = false;
  ObstacleAvoider avoider(g, config);
  const std::int16_t far = test::code_of_depth(g, 60.0);
  Frame a;
  a.left = test::noise_image(kW, kH, 5);
  a.depth = scene_with_trunk(g, far);
  a.v_cam = Eigen::Vector3d(0.0, 0.0, 2.0);
  a.pose = CameraPose{};
  a.timestamp_s = 0.0;
  const Decision da = avoider.process(a);
  ASSERT_FALSE(da.memory_without_pose);
  ASSERT_FALSE(avoider.tested_corridors().empty());
  EXPECT_FALSE(avoider.tested_corridors().front().free);  // the velocity's ray meets the trunk

  Frame b = a;
  b.depth = DepthImage(kW, kH, far);
  b.pose.reset();
  b.timestamp_s = 0.1;
  const Decision db = avoider.process(b);
  EXPECT_TRUE(db.memory_without_pose);
  EXPECT_GT(db.counts.remembered_points, 0);
  ASSERT_FALSE(avoider.tested_corridors().empty());
  const TestedCorridor& velocity = avoider.tested_corridors().front();
  ASSERT_EQ(velocity.step, DecisionSource::kVelocity);
  EXPECT_FALSE(velocity.free);
  EXPECT_GT(db.counts.corridors_remembered, 0);
  EXPECT_NE(db.source, DecisionSource::kVelocity);

  // Without any pose ever, and nothing seen before: the same frame's velocity corridor is free.
  ObstacleAvoider fresh(g, config);
  const Decision dc = fresh.process(b);
  EXPECT_TRUE(dc.memory_without_pose);
  EXPECT_EQ(dc.counts.remembered_points, 0);
  EXPECT_EQ(dc.source, DecisionSource::kVelocity);
}

// Issue 23, case 9, without any pose: the vehicle hovers before a trunk 2.2 m away, 25° right of
// its axis (the rest of the frame unmatched), then yaws 15° left (75°/s over 0.2 s): the trunk is out of view (40° right, the
// rig's half field of view is 32°) and nearer than z_near, and the corridor toward the goal,
// straight ahead now, passes 1.41 m from it (r = 1.5 m). The next frame shows only the
// background. Without a memory it called that corridor free and the vehicle crept into the
// trunk; the pose-less memory keeps the trunk in the camera frame that saw it, widened by the
// turn it cannot see, and blocks it — until stages.near_field.max_age_without_pose_s.
TEST(Evidence, WithoutAnyPoseAHoverThatTurnsAwayDoesNotGoIntoTheTrunk) {
  const StereoGeometry g = rig();
  constexpr double kPi = 3.14159265358979323846;
  AvoiderConfig config;
  config.stages.tracker.enabled = false;
  config.stages.speck.enabled = false;
  config.stages.sky.enabled = false;
  const std::int16_t far = test::code_of_depth(g, 60.0);
  // The trunk, 0.3 m wide at 2.2 m, 22°–28° right of the first frame's axis; the rest of the
  // first frame unmatched, so that it hovers.
  DepthImage first(kW, kH, DepthImage::kInvalid);
  const int x0 = static_cast<int>(g.cx_px + g.focal_px * std::tan(22.0 * kPi / 180.0));
  const int x1 = static_cast<int>(g.cx_px + g.focal_px * std::tan(28.0 * kPi / 180.0));
  for (int y = 0; y < kH; ++y) {
    for (int x = x0; x <= x1; ++x) first.at(x, y) = test::code_of_depth(g, 2.2 * std::cos(25.0 * kPi / 180.0));
  }
  ASSERT_LT(x1, kW);
  Frame a;
  a.left = test::noise_image(kW, kH, 8);
  a.depth = first;
  a.v_cam = Eigen::Vector3d(0.0, 0.0, 0.2);
  a.timestamp_s = 0.0;
  const double yaw = 15.0 * kPi / 180.0;
  a.goal_direction_cam = Eigen::Vector3d(-std::sin(yaw), 0.0, std::cos(yaw));  // the goal, 15° left
  Frame b = a;
  b.depth = DepthImage(kW, kH, far);
  b.timestamp_s = 0.2;
  b.goal_direction_cam = Eigen::Vector3d(0.0, 0.0, 1.0);  // straight ahead after the turn
  // The premise: the goal corridor after the turn passes within r of the trunk.
  const Eigen::Vector3d trunk_after(2.2 * std::sin(40.0 * kPi / 180.0), 0.0, 2.2 * std::cos(40.0 * kPi / 180.0));
  ASSERT_LT(trunk_after.x(), config.corridor.radius_m);

  auto goal_free_after_turn = [&](const AvoiderConfig& c, Decision* out) {
    ObstacleAvoider avoider(g, c);
    EXPECT_TRUE(avoider.process(a).hover());
    const Decision d = avoider.process(b);
    if (out != nullptr) *out = d;
    return d.source == DecisionSource::kGoal || d.source == DecisionSource::kVelocity;
  };
  AvoiderConfig without = config;
  without.stages.near_field.enabled = false;
  EXPECT_TRUE(goal_free_after_turn(without, nullptr));  // as before: the creep

  Decision d;
  EXPECT_FALSE(goal_free_after_turn(config, &d));
  EXPECT_TRUE(d.memory_without_pose);
  EXPECT_GT(d.counts.remembered_points, 0);
  EXPECT_GT(d.counts.corridors_remembered, 0);

  // A frame that goes adds nothing: a trunk 4 m away in the same direction, 1.69 m beside the
  // axis, leaves the corridor straight ahead free, and is not remembered.
  {
    ObstacleAvoider going(g, config);
    Frame seen = b;
    seen.timestamp_s = 0.0;
    for (int y = 0; y < kH; ++y) {
      for (int x = x0; x <= x1; ++x) seen.depth.at(x, y) = test::code_of_depth(g, 4.0 * std::cos(25.0 * kPi / 180.0));
    }
    ASSERT_FALSE(going.process(seen).hover());
    EXPECT_EQ(going.process(b).counts.remembered_points, 0);
  }

  // Forgotten after max_age_without_pose_s: the same frame, 2.5 s after the trunk was seen.
  ObstacleAvoider later(g, config);
  later.process(a);
  Frame c = b;
  c.timestamp_s = 2.5;
  const Decision dl = later.process(c);
  EXPECT_EQ(dl.counts.remembered_points, 0);
  EXPECT_EQ(dl.counts.corridors_remembered, 0);
  EXPECT_FALSE(dl.hover());

  // A long hover adds its obstacles once per quarter of max_age_without_pose_s (0.5 s), not every
  // frame's copies: the same hover frame at 0.1 s adds nothing, at 0.6 s it adds again.
  ObstacleAvoider hovering(g, config);
  ASSERT_TRUE(hovering.process(a).hover());
  Frame again = a;
  again.timestamp_s = 0.1;
  const int once = hovering.process(again).counts.remembered_points;
  EXPECT_GT(once, 0);
  again.timestamp_s = 0.2;
  EXPECT_EQ(hovering.process(again).counts.remembered_points, once);  // 0.1 s added nothing
  again.timestamp_s = 0.6;
  ASSERT_TRUE(hovering.process(again).hover());  // adds: 0.6 s after the first
  again.timestamp_s = 0.7;
  EXPECT_EQ(hovering.process(again).counts.remembered_points, 2 * once);
}

// Aged points grow with the time since the last pose: by speed·t + a·t²/2 and their distance ×
// the turn rate × t. One obstacle pixel gives one point; a cylinder that just misses it at the
// last pose reaches it once aged, and one just beyond the aged widening does not.
TEST(Evidence, AgedPointsAreWidenedByTheMotionSinceTheLastPose) {
  NearFieldConfig c;
  c.max_turn_rate_dps = 45.0;
  Memory m(c);
  DepthImage d(kW, kH, test::code_of_depth(m.g, 60.0));
  d.at(100, 50) = test::code_of_depth(m.g, kTrunkZ);
  m.see(d, 1.0);
  ASSERT_EQ(m.memory.points().size(), 1u);
  const RememberedPoint point = m.memory.points().front();
  const Eigen::Vector3d p = point.p_world;  // identity pose: the camera frame
  // A ray whose line passes at distance `lateral` from p.
  const Eigen::Vector3d side = p.cross(Eigen::Vector3d::UnitY()).normalized();
  const double lateral = 1.0;
  const Eigen::Vector3d u =
      (p + side * lateral * p.norm() / std::sqrt(p.squaredNorm() - lateral * lateral)).normalized();
  ASSERT_NEAR((p - p.dot(u) * u).norm(), lateral, 1e-9);
  const double r_miss = lateral - point.widening_m - 0.01;
  ASSERT_GT(r_miss, 0.0);
  EXPECT_EQ(m.memory.nearest_in_cylinder(u, r_miss, 20.0), kInf);  // at the pose: missed
  const double t = 0.2, v = 0.4, acc = 0.2;
  m.memory.age_without_pose(1.0 + t, v, acc);
  ASSERT_EQ(m.memory.kept_points_cam().size(), 1u);
  const double aged =
      point.widening_m + v * t + 0.5 * acc * t * t + 45.0 * 3.14159265358979323846 / 180.0 * t * p.norm();
  ASSERT_LT(aged, lateral);
  EXPECT_LT(m.memory.nearest_in_cylinder(u, r_miss, 20.0), kInf);  // aged: reached
  EXPECT_LT(m.memory.nearest_in_cylinder(u, lateral - aged + 1e-3, 20.0), kInf);
  EXPECT_EQ(m.memory.nearest_in_cylinder(u, lateral - aged - 1e-3, 20.0), kInf);
  // Past max_age_s it is forgotten.
  m.memory.age_without_pose(1.0 + c.max_age_s + 0.1, v, acc);
  EXPECT_TRUE(m.memory.kept_points_cam().empty());
}

// ---- depth uncertainty ----------------------------------------------------------------------------

/// The σ cases' avoider: a 0.6 m corridor to τ = 12 m (z_near 3 m) at 320×240, the cleaning off.
AvoiderConfig sigma_case_config() {
  AvoiderConfig config;
  config.stages.tracker.enabled = false;
  config.stages.speck.enabled = false;
  config.stages.sky.enabled = false;
  config.corridor.decision_distance_m = 12.0;
  config.corridor.radius_m = 0.6;
  config.corridor.near_distance_m = 3.0;
  config.selection.target_distance_m = 12.0;
  return config;
}

// A wall 2 % behind τ in the measured depth, 1 % in front of it in truth: with σ = 0.5 px the near
// end of the wall's interval is within τ and the corridor is blocked; with σ = 0 (exact depth)
// and in the paper model it is free.
TEST(Evidence, DepthUncertaintyDecidesOnTheNearEnd) {
  const StereoGeometry g = test::paper_rig(320, 240);
  const AvoiderConfig config = sigma_case_config();
  const double tau = config.corridor.decision_distance_m;
  const double measured = g.disparity_from_depth(1.02 * tau);
  // The premise: half a pixel nearer is nearer than τ.
  ASSERT_LT(g.depth_from_disparity(measured + 0.5), tau);
  Frame f;
  f.left = test::noise_image(320, 240, 9);
  f.depth = DepthImage(320, 240, static_cast<std::int16_t>(std::lround(DepthImage::kSubpixel * measured)));
  f.v_cam = Eigen::Vector3d(0.0, 0.0, 0.5);
  auto velocity_free = [&](const AvoiderConfig& c) {
    ObstacleAvoider a(g, c);
    const Decision d = a.process(f);
    EXPECT_FALSE(a.tested_corridors().empty());
    return !a.tested_corridors().empty() && a.tested_corridors().front().free && d.source == DecisionSource::kVelocity;
  };
  EXPECT_TRUE(velocity_free(config));  // σ = 0: the measured depth as exact
  AvoiderConfig uncertain = config;
  uncertain.corridor.disparity_sigma_px = 0.5;
  EXPECT_FALSE(velocity_free(uncertain));
  AvoiderConfig paper = uncertain;
  paper.corridor.model = CorridorModel::kPaper;
  EXPECT_TRUE(velocity_free(paper));  // the paper model ignores σ
}

// A free corridor reports both ends of its nearest obstacle's interval, and the target is placed
// within the far end less r.
TEST(Evidence, DepthUncertaintyReportsBothEndsAndPlacesTheTargetWithinTheFarEnd) {
  const StereoGeometry g = test::paper_rig(320, 240);
  AvoiderConfig config = sigma_case_config();
  config.corridor.disparity_sigma_px = 0.75;
  const std::int16_t raw = static_cast<std::int16_t>(std::lround(DepthImage::kSubpixel * g.disparity_from_depth(14.0)));
  Frame f;
  f.left = test::noise_image(320, 240, 9);
  f.depth = DepthImage(320, 240, raw);
  f.v_cam = Eigen::Vector3d(0.0, 0.0, 0.5);
  ObstacleAvoider a(g, config);
  const Decision d = a.process(f);
  ASSERT_EQ(d.source, DecisionSource::kVelocity);
  const double measured = DepthImage::disparity_px(raw);
  // The pixel on the ray nearest the axis decides: the wall is flat, so its near end is at the
  // shifted disparity, its far end 2σ behind.
  const double near_m = g.depth_from_disparity(measured + 0.75), far_m = g.depth_from_disparity(measured - 0.75);
  EXPECT_NEAR(d.free_distance_m, near_m, 1e-6 * near_m);
  EXPECT_NEAR(d.free_distance_far_m, far_m, 1e-6 * far_m);
  EXPECT_LT(d.free_distance_m, 14.0);
  EXPECT_GT(d.free_distance_far_m, 14.0);
  EXPECT_LE(d.target_cam.z(), std::min(12.0, far_m - 0.6) + 1e-9);
  // The filtered depth the corridor tests read holds the near end.
  EXPECT_EQ(a.filtered_depth().at(160, 120), raw + 12);
}

}  // namespace

namespace {

using namespace depthavoid;

// The evidence parameters are refused out of range, naming the key and the value.
TEST(EvidenceConfig, OutOfRangeValuesAreRefusedByName) {
  AvoiderConfig c;
  c.corridor.disparity_sigma_px = 17.0;
  test::expect_error([&] { c.validate(); }, {"disparity_sigma_px", "17"});
  c = AvoiderConfig{};
  c.corridor.disparity_sigma_px = -0.5;
  test::expect_error([&] { c.validate(); }, {"disparity_sigma_px", "-0.5"});
  c = AvoiderConfig{};
  c.stages.near_field.max_turn_rate_dps = 4000.0;
  test::expect_error([&] { c.validate(); }, {"max_turn_rate_dps", "4000"});
  c = AvoiderConfig{};
  c.stages.near_field.max_age_without_pose_s = -1.0;
  test::expect_error([&] { c.validate(); }, {"max_age_without_pose_s", "-1"});
  c = AvoiderConfig{};
  c.stages.unmatched.min_texture = 256.0;
  test::expect_error([&] { c.validate(); }, {"min_texture", "256"});
  c.stages.unmatched.min_texture = 255.0;  // the bound itself is allowed
  EXPECT_NO_THROW(c.validate());
}

}  // namespace
