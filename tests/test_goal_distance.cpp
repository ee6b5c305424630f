// Tests of the goal's distance (Frame::goal_distance_m, safe model; docs/algorithm.md step 0):
//
//  1. No target beyond the goal, whichever step decides.
//  2. Near the goal a corridor is checked to the goal plus r (or the stopping distance), not to
//     τ past it: a wall behind the goal does not block it, a wall just behind it does.
//  3. A goal out of view: the target on the clamped ray is near enough that the arc onto it is no
//     wider than the arc through the goal (checked against the geometry, not the code's formula).
//  4. A near goal abeam or behind is turned to in place (hover, yaw hint to its side); a far one,
//     the option off, or the paper model do not.
//  5. Validation and the config key.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <optional>
#include <string>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/flight_path.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::AvoiderConfig;
using depthavoid::CorridorModel;
using depthavoid::Decision;
using depthavoid::DecisionSource;
using depthavoid::DepthImage;
using depthavoid::Frame;
using depthavoid::ObstacleAvoider;
using depthavoid::StereoGeometry;
using depthavoid::YawHint;

constexpr double kPi = 3.14159265358979323846;
double deg(double a) { return a * kPi / 180.0; }

StereoGeometry camera() { return StereoGeometry::from_fov(320, 240, deg(64.0), 0.30); }

std::int16_t d_of(const StereoGeometry& g, double z) { return depthavoid::test::code_of_depth(g, z); }
cv::Mat texture(int w, int h) { return depthavoid::test::noise_image(w, h, 11); }

Frame frame_of(const DepthImage& depth, const Eigen::Vector3d& v, const Eigen::Vector3d& goal,
               std::optional<double> goal_distance) {
  Frame f;
  f.left = texture(depth.width(), depth.height());  // textured: no sky
  f.depth = depth;
  f.v_cam = v;
  f.goal_direction_cam = goal;
  f.goal_distance_m = goal_distance;
  return f;
}

AvoiderConfig no_tracking() {
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  return c;
}

// ---- 1. no target beyond the goal --------------------------------------------------------------

TEST(GoalDistance, TargetIsNotPlacedBeyondTheGoal) {
  const StereoGeometry g = camera();
  const DepthImage open(320, 240, d_of(g, 100.0));
  const Eigen::Vector3d ahead(0.1, 0.0, 1.0);
  ObstacleAvoider a(g, no_tracking());
  const Decision far = a.process(frame_of(open, {0, 0, 0}, ahead, std::nullopt));
  ASSERT_EQ(far.source, DecisionSource::kGoal);
  EXPECT_NEAR(far.target_cam.z(), 30.0, 1e-9);  // target_distance_m
  const Decision near = a.process(frame_of(open, {0, 0, 0}, ahead, 12.0));
  ASSERT_EQ(near.source, DecisionSource::kGoal);
  EXPECT_NEAR(near.target_cam.norm(), 12.0, 1e-9);  // the goal itself
  EXPECT_NEAR((near.target_cam.normalized() - ahead.normalized()).norm(), 0.0, 1e-9);
  // A goal beyond the target distance changes nothing.
  const Decision beyond = a.process(frame_of(open, {0, 0, 0}, ahead, 80.0));
  EXPECT_NEAR(beyond.target_cam.z(), 30.0, 1e-9);
  EXPECT_EQ(beyond.decision_distance_m, 30.0);

  // Whichever step decides: the goal's ray is blocked by a post, the velocity's ray decides,
  // and its target is no farther than the goal either.
  DepthImage post = open;
  const Eigen::Vector2d gp = g.pixel_from_point(Eigen::Vector3d(-0.3, 0.0, 1.0));
  for (int y = 0; y < 240; ++y)
    for (int x = static_cast<int>(gp.x()) - 6; x <= static_cast<int>(gp.x()) + 6; ++x) post.at(x, y) = d_of(g, 9.0);
  ObstacleAvoider b(g, no_tracking());
  const Decision v = b.process(frame_of(post, {0, 0, 0.5}, Eigen::Vector3d(-0.3, 0.0, 1.0), 14.0));
  ASSERT_EQ(v.source, DecisionSource::kVelocity);
  EXPECT_LE(v.target_cam.norm(), 14.0 + 1e-9);
  EXPECT_NEAR(v.target_cam.norm(), 14.0, 1e-9);
}

// ---- 2. the corridor is checked to the goal ----------------------------------------------------

TEST(GoalDistance, CorridorIsCheckedToTheGoalPlusTheRadiusNotBeyond) {
  const StereoGeometry g = camera();
  const AvoiderConfig c = no_tracking();
  const Eigen::Vector3d ahead(0, 0, 1);
  auto wall_at = [&](double z) { return DepthImage(320, 240, d_of(g, z)); };
  // A wall 8 m behind a goal 12 m ahead: without the distance the goal's corridor (to τ = 30 m)
  // is blocked and everything else too (hover); with it, the goal is flown to.
  {
    ObstacleAvoider a(g, c);
    EXPECT_TRUE(a.process(frame_of(wall_at(20.0), {0, 0, 0}, ahead, std::nullopt)).hover());
    const Decision d = a.process(frame_of(wall_at(20.0), {0, 0, 0}, ahead, 12.0));
    ASSERT_EQ(d.source, DecisionSource::kGoal);
    EXPECT_NEAR(d.decision_distance_m, 12.0 + c.corridor.radius_m, 1e-9);
    EXPECT_NEAR(d.target_cam.norm(), 12.0, 1e-9);
    EXPECT_NEAR(d.free_distance_m, 20.0, 0.2);
  }
  // A wall 1 m behind the goal, nearer than r: blocked.
  {
    ObstacleAvoider a(g, c);
    EXPECT_TRUE(a.process(frame_of(wall_at(13.0), {0, 0, 0}, ahead, 12.0)).hover());
  }
  // Fast, the stopping distance is the longer: 8 m/s at 2 m/s² and 0.2 s latency is
  // 16 + 1.6 + 1.5 = 19.1 m, so the wall at 18 m blocks and at 20 m does not.
  {
    const double stopping = depthavoid::stopping_distance_m(c.vehicle, 8.0, c.corridor.radius_m);
    ASSERT_GT(stopping, 18.0);
    ASSERT_LT(stopping, 20.0);
    ObstacleAvoider a(g, c);
    EXPECT_NE(a.process(frame_of(wall_at(18.0), {0, 0, 8}, ahead, 12.0)).source, DecisionSource::kGoal);
    ObstacleAvoider b(g, c);
    const Decision d = b.process(frame_of(wall_at(20.0), {0, 0, 8}, ahead, 12.0));
    ASSERT_EQ(d.source, DecisionSource::kGoal);
    EXPECT_NEAR(d.decision_distance_m, stopping, 1e-9);
  }
}

// ---- 3. the clamped ray's arc ------------------------------------------------------------------

TEST(GoalDistance, ClampedTargetTurnsNoWiderThanTheArcThroughTheGoal) {
  const StereoGeometry g = camera();
  const DepthImage open(320, 240, d_of(g, 100.0));
  const AvoiderConfig c = no_tracking();
  int checked = 0;
  for (const double bearing_deg : {40.0, 55.0, 70.0, 85.0}) {
    for (const double side : {-1.0, 1.0}) {
      for (const double distance : {6.0, 15.0, 25.0, 60.0}) {
        for (const double speed : {0.0, 4.0}) {
          const Eigen::Vector3d goal(side * std::sin(deg(bearing_deg)), 0.0, std::cos(deg(bearing_deg)));
          ObstacleAvoider a(g, c);
          const Decision d = a.process(frame_of(open, {0, 0, speed}, goal, distance));
          SCOPED_TRACE("bearing " + std::to_string(bearing_deg) + " side " + std::to_string(side) + " distance " +
                       std::to_string(distance) + " speed " + std::to_string(speed));
          ASSERT_EQ(d.source, DecisionSource::kGoal);
          ASSERT_TRUE(d.goal_clamped);
          // The heading is the optical axis (at rest, or flying along it).
          const Eigen::Vector3d u = d.target_cam.normalized();
          const double alpha = std::acos(u.z()), beta = deg(bearing_deg);
          ASSERT_GT(alpha, 0.05);
          ASSERT_LT(alpha, beta);
          EXPECT_GT(u.x() * side, 0.0);  // toward the goal's side
          const double L = d.target_cam.norm();
          // The circle tangent to the heading through the target, and the one through the goal.
          const double r_target = L / (2 * std::sin(alpha)), r_goal = distance / (2 * std::sin(beta));
          if (L > c.corridor.radius_m + 1e-9) {
            EXPECT_LE(r_target, r_goal * (1 + 1e-9));
            // Not nearer than it needs to be (the bound is met, or the target distance caps it).
            EXPECT_TRUE(std::abs(r_target - r_goal) < 1e-6 * r_goal || std::abs(d.target_cam.z() - 30.0) < 1e-9);
          } else {
            EXPECT_NEAR(L, c.corridor.radius_m, 1e-9);  // the floor: r
          }
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 64);
}

// ---- 4. a near goal behind ---------------------------------------------------------------------

TEST(GoalDistance, NearGoalBehindIsTurnedToInPlace) {
  const StereoGeometry g = camera();
  const DepthImage open(320, 240, d_of(g, 100.0));
  const AvoiderConfig c = no_tracking();
  struct Case {
    Eigen::Vector3d goal, v;
    YawHint side;
  };
  const Case cases[] = {
      {{-1, 0, -1}, {0, 0, 0}, YawHint::kLeft},       // behind left, at rest
      {{1, 0, -0.2}, {0, 0, 0}, YawHint::kRight},     // behind right
      {{1, 0, 0}, {0, 0, 0}, YawHint::kRight},        // abeam
      {{-1, 0, 0.5}, {0.6, 0, 0.3}, YawHint::kLeft},  // in front of the camera, behind the flight direction
  };
  for (const Case& k : cases) {
    ObstacleAvoider a(g, c);
    const Decision d = a.process(frame_of(open, k.v, k.goal, 10.0));
    EXPECT_TRUE(d.hover());
    EXPECT_TRUE(d.goal_behind);
    EXPECT_EQ(d.yaw_hint, k.side);
    EXPECT_EQ(d.target_vehicle, Eigen::Vector3d::Zero());
  }
  // Straight behind: the side it is already turning to is kept.
  {
    ObstacleAvoider a(g, c);
    ASSERT_EQ(a.process(frame_of(open, {0, 0, 0}, {-1, 0, -1}, 10.0)).yaw_hint, YawHint::kLeft);
    EXPECT_EQ(a.process(frame_of(open, {0, 0, 0}, {0, 0, -1}, 10.0)).yaw_hint, YawHint::kLeft);
    ObstacleAvoider b(g, c);
    ASSERT_EQ(b.process(frame_of(open, {0, 0, 0}, {1, 0, -1}, 10.0)).yaw_hint, YawHint::kRight);
    EXPECT_EQ(b.process(frame_of(open, {0, 0, 0}, {0, 0, -1}, 10.0)).yaw_hint, YawHint::kRight);
  }
  // Not turned to: farther than τ, no distance, the option off, the paper model; a goal ahead.
  auto source_of = [&](const AvoiderConfig& config, const Eigen::Vector3d& goal, std::optional<double> dist) {
    ObstacleAvoider a(g, config);
    const Decision d = a.process(frame_of(open, {0, 0, 0}, goal, dist));
    EXPECT_FALSE(d.goal_behind);
    return d.source;
  };
  EXPECT_EQ(source_of(c, {-1, 0, -1}, 40.0), DecisionSource::kGoal);
  EXPECT_EQ(source_of(c, {-1, 0, -1}, std::nullopt), DecisionSource::kGoal);
  AvoiderConfig off = c;
  off.selection.turn_to_goal_behind = false;
  EXPECT_EQ(source_of(off, {-1, 0, -1}, 10.0), DecisionSource::kGoal);
  AvoiderConfig paper = c;
  paper.corridor.model = CorridorModel::kPaper;
  EXPECT_NE(source_of(paper, {-1, 0, -1}, 10.0), DecisionSource::kHover);
  EXPECT_EQ(source_of(c, {-0.2, 0, 1}, 10.0), DecisionSource::kGoal);
}

// The paper model ignores the distance: the same target as without it.
TEST(GoalDistance, PaperModelIgnoresIt) {
  const StereoGeometry g = camera();
  const DepthImage open(320, 240, d_of(g, 100.0));
  AvoiderConfig c = no_tracking();
  c.corridor.model = CorridorModel::kPaper;
  ObstacleAvoider a(g, c), b(g, c);
  const Decision with = a.process(frame_of(open, {0, 0, 0}, {0.1, 0, 1}, 12.0));
  const Decision without = b.process(frame_of(open, {0, 0, 0}, {0.1, 0, 1}, std::nullopt));
  ASSERT_EQ(with.source, DecisionSource::kGoal);
  EXPECT_EQ(with.target_cam, without.target_cam);
  EXPECT_EQ(with.decision_distance_m, without.decision_distance_m);
}

// ---- 5. validation and the config key ---------------------------------------------------------

TEST(GoalDistance, BadValuesAreErrors) {
  const StereoGeometry g = camera();
  const DepthImage open(320, 240, d_of(g, 100.0));
  ObstacleAvoider a(g, no_tracking());
  for (const double bad :
       {0.0, -3.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    depthavoid::test::expect_error(
        [&] {
          a.process(frame_of(open, {0, 0, 0}, {0, 0, 1}, bad));
        },
        {"goal_distance_m", "must be finite and > 0"});
  }
  Frame f = frame_of(open, {0, 0, 0}, {0, 0, 1}, 10.0);
  f.goal_direction_cam.reset();
  depthavoid::test::expect_error([&] { a.process(f); }, {"goal_distance_m", "without", "goal_direction_cam"});
}

TEST(GoalDistance, ConfigKeyTurnsTheTurnOff) {
  depthavoid::test::TempDir dir;
  const std::string path = dir.file("goal.yaml");
  {
    std::ofstream out(path);
    out << "selection:\n  turn_to_goal_behind: 0\n";
  }
  depthavoid::FileConfig config;
  depthavoid::read_config(path, config);
  EXPECT_FALSE(config.avoider.selection.turn_to_goal_behind);
  EXPECT_TRUE(AvoiderConfig{}.selection.turn_to_goal_behind);
  const std::string text = depthavoid::config_to_yaml(depthavoid::FileConfig{});
  EXPECT_NE(text.find("turn_to_goal_behind: 1"), std::string::npos) << text;
}

}  // namespace

namespace {

// examples/config/paper.yaml is the paper's behaviour: the paper's corridor model, speck filter and
// sky rule, the matcher's output as it is; everything else at the defaults.
TEST(PaperMode, ExampleConfigSetsThePapersRules) {
  depthavoid::FileConfig config;
  config.matcher.min_texture = 1.0;  // as the simulator starts: the file must turn it off
  depthavoid::read_config(std::string(DEPTHAVOID_SOURCE_DIR) + "/examples/config/paper.yaml", config);
  EXPECT_EQ(config.avoider.corridor.model, CorridorModel::kPaper);
  EXPECT_EQ(config.avoider.stages.sky.rule, depthavoid::SkyRule::kPaper);
  EXPECT_EQ(config.avoider.stages.speck.rule, depthavoid::SpeckRule::kPaper);
  EXPECT_EQ(config.matcher.min_texture, 0.0);
  AvoiderConfig expected;
  expected.corridor.model = CorridorModel::kPaper;
  expected.stages.sky.rule = depthavoid::SkyRule::kPaper;
  expected.stages.speck.rule = depthavoid::SpeckRule::kPaper;
  EXPECT_EQ(depthavoid::config_to_yaml({config.avoider, {}}), depthavoid::config_to_yaml({expected, {}}));
  // The defaults are not the paper's.
  EXPECT_EQ(AvoiderConfig{}.corridor.model, CorridorModel::kSafe);
  EXPECT_EQ(AvoiderConfig{}.stages.sky.rule, depthavoid::SkyRule::kEdgeBounded);
  EXPECT_EQ(AvoiderConfig{}.stages.speck.rule, depthavoid::SpeckRule::kPaper);
}

}  // namespace
