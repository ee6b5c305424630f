// The closed-loop simulator (sim/, paper §5): vehicle limits, the renderer against analytic depth
// (a ground plane, a cylinder) and SGBM on rendered pairs, the paper's tree at the three
// resolutions with ideal depth and with SGBM, the dead end, determinism, scene files, camera
// misalignment (eq. 18), the top view, and the `depthavoid simulate` command.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "depthavoid/core/error.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/sim/flight.hpp"
#include "depthavoid/sim/plot.hpp"
#include "depthavoid/sim/renderer.hpp"
#include "depthavoid/sim/scene.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using namespace depthavoid;
using namespace depthavoid::sim;

constexpr double kPi = 3.14159265358979323846;

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("depthavoid_test_sim_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// ---- vehicle -----------------------------------------------------------------------------------

TEST(Vehicle, StepNeverExceedsTheLimits) {
  std::mt19937_64 rng = test::rng(601);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  VehicleConfig vc;
  const double dt = 0.02;
  VehicleState s;
  for (int i = 0; i < test::case_count(20000); ++i) {
    if (i % 200 == 0) {  // a new random state now and then
      s.velocity = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 3.0;
      s.yaw_rad = kPi * u(rng);
    }
    const Eigen::Vector3d command = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 20.0;  // often far beyond the limit
    const double desired_yaw = kPi * u(rng);
    const VehicleState before = s;
    step_vehicle(s, command, desired_yaw, vc, dt);
    ASSERT_LE(s.velocity.norm(), vc.max_speed_mps + 1e-9);
    ASSERT_LE((s.velocity - before.velocity).norm() / dt, vc.max_acceleration_mps2 * (1 + 1e-9));
    double turn = std::abs(s.yaw_rad - before.yaw_rad);
    turn = std::min(turn, 2 * kPi - turn);
    ASSERT_LE(turn, vc.max_yaw_rate_radps * dt + 1e-12);
    ASSERT_LE(std::abs(s.yaw_rad), kPi + 1e-12);
  }
}

TEST(Vehicle, ReachesTheCommandedVelocity) {
  VehicleConfig vc;
  VehicleState s;
  const Eigen::Vector3d command(3.0, -2.0, 0.5);
  for (int i = 0; i < 200; ++i) step_vehicle(s, command, 1.0, vc, 0.02);  // 4 s at 2 m/s²
  EXPECT_LT((s.velocity - command).norm(), 1e-9);
  EXPECT_NEAR(s.yaw_rad, 1.0, 1e-9);
}

TEST(Vehicle, ConfigIsValidated) {
  VehicleConfig vc;
  vc.max_speed_mps = 0;
  EXPECT_THROW(vc.validate(), Error);
  vc = VehicleConfig{};
  vc.hover_yaw_max_speed_mps = -1;
  EXPECT_THROW(vc.validate(), Error);
  FlightConfig fc;
  fc.camera_rate_hz = 0;
  EXPECT_THROW(fc.validate(), Error);
}

// ---- renderer ----------------------------------------------------------------------------------

TEST(Renderer, GroundPlaneDepthIsAnalytic) {
  const Scene empty;
  const StereoGeometry g = paper_camera(160, 120);
  Renderer r(empty, g);
  const double h = 5.0;
  const cv::Mat z = r.metric_depth(level_camera({0, 0, h}, 0.3));
  int checked = 0;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const double got = z.at<double>(y, x);
      if (y > g.cy_px) {
        const double expected = h * g.focal_px / (y - g.cy_px);  // a level camera: Z = h·f / (y − cy)
        ASSERT_NEAR(got, expected, 1e-9 * expected) << x << "," << y;
        ++checked;
      } else {
        ASSERT_TRUE(std::isinf(got)) << x << "," << y;  // sky above the horizon
      }
    }
  }
  EXPECT_GT(checked, 0);
  // The raw depth image: d = round(16·b·f / Z), sky = 0.
  const DepthImage d = r.depth(level_camera({0, 0, h}, 0.3));
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; x += 7) {
      const double zz = z.at<double>(y, x);
      const int expected = std::isinf(zz) ? 0 : static_cast<int>(std::lround(16.0 * g.disparity_from_depth(zz)));
      ASSERT_EQ(d.row(y)[x], expected) << x << "," << y;
    }
  }
}

// A camera pitched so that the horizon falls on a pixel row: the ground on that row lies beyond
// any range, yet its code rounds to 0, and it is infinitely far (d = 0) as a matcher sees it, not
// a row of holes; a nearer range still makes what it cuts off invalid.
TEST(Renderer, HorizonOnAPixelRowIsInfinitelyFarNotInvalid) {
  const Scene empty;
  const StereoGeometry g = paper_camera(320, 240);
  Renderer r(empty, g);
  CameraPose pose = level_camera({0, 0, 5}, 0.0);
  // Pitch up by the angle of 22.5 rows: the horizon lies on row cy + 22.5 = 142.
  const double pitch = std::atan(22.5 / g.focal_px);
  pose.R_world_cam = pose.R_world_cam * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const cv::Mat z = r.metric_depth(pose);
  ASSERT_GT(z.at<double>(142, 160), 1e6);  // on the horizon: far beyond the default range
  ASSERT_TRUE(std::isfinite(z.at<double>(142, 160)));
  const DepthImage d = r.depth(pose);
  for (int x = 0; x < g.width; ++x) ASSERT_EQ(d.row(142)[x], DepthImage::kInfinity) << x;
  // A range of 100 m: the ground beyond it, whose code is above 0, is invalid.
  RenderConfig near;
  near.max_range_m = 100.0;
  Renderer rn(empty, g, near);
  const DepthImage dn = rn.depth(pose);
  int invalid = 0;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const double zz = z.at<double>(y, x);
      const bool cut = std::isfinite(zz) && zz > 100.0 && std::lround(16.0 * g.disparity_from_depth(zz)) > 0;
      ASSERT_EQ(dn.row(y)[x] == DepthImage::kInvalid, cut) << x << "," << y;
      invalid += cut;
    }
  }
  EXPECT_GT(invalid, 0);
}

TEST(Renderer, CylinderDepthIsAnalytic) {
  Scene scene;
  Cylinder c;
  c.centre_xy = {20.0, 1.0};
  c.radius_m = 2.0;
  c.height_m = 30.0;
  scene.cylinders.push_back(c);
  // Odd sizes: the principal point ((w−1)/2, (h−1)/2) is a pixel centre.
  const StereoGeometry g = paper_camera(161, 121);
  Renderer r(scene, g);
  const Eigen::Vector3d eye(0, 1.0, 5.0);
  const cv::Mat z = r.metric_depth(level_camera(eye, 0.0));
  const int cx = static_cast<int>(g.cx_px), cy = static_cast<int>(g.cy_px);
  // On the optical axis (looking east at the cylinder's centre): the distance to its surface.
  EXPECT_NEAR(z.at<double>(cy, cx), 20.0 - 2.0, 1e-9);
  // Along the centre row: the ray (a, 0, 1) in the camera hits the circle at the smaller root.
  int hits = 0;
  for (int x = 0; x < g.width; ++x) {
    const double a = (x - g.cx_px) / g.focal_px;  // camera x right = world −y, z forward = world +x
    // World ray: p = eye + t·(1, −a, 0) (t = depth Z). Solve |p_xy − c| = r.
    const double ox = eye.x() - c.centre_xy.x(), oy = eye.y() - c.centre_xy.y();
    const double A = 1 + a * a, B = 2 * (ox - a * oy), C = ox * ox + oy * oy - c.radius_m * c.radius_m;
    const double disc = B * B - 4 * A * C;
    const double got = z.at<double>(cy + 10, x);            // a row below the centre, above the ground's reach
    const double ray_y = (cy + 10 - g.cy_px) / g.focal_px;  // down component per unit Z
    if (disc >= 0) {
      const double t = (-B - std::sqrt(disc)) / (2 * A);
      if (eye.z() - ray_y * t > 0) {
        ++hits;
        ASSERT_NEAR(got, t, 1e-9 * t) << x;
      }
    }
  }
  EXPECT_GT(hits, 10);
}

TEST(Renderer, SgbmOnARenderedPairMatchesTheIdealDepth) {
  // A textured wall 10 m ahead and the textured ground: SGBM disparities within 1 px of the
  // ideal depth image's on most textured pixels.
  Scene scene;
  Box wall;
  wall.min_corner = {10.0, -20.0, 0.0};
  wall.max_corner = {11.0, 20.0, 3.5};  // lower than the camera: ground, wall and sky are seen
  scene.boxes.push_back(wall);
  const StereoGeometry g = paper_camera(320, 240);
  Renderer r(scene, g);
  const CameraPose pose = level_camera({0, 0, 5}, 0.0);
  const cv::Mat left = r.image(pose, false), right = r.image(pose, true);
  const DepthImage ideal = r.depth(pose);
  StereoMatcher matcher(g);
  const DepthImage sgbm = matcher.compute(left, right);
  const int first_column = matcher.config().resolved(g).num_disparities;  // no match to the left of it
  int surface = 0, valid = 0, close = 0, wall_pixels = 0, wall_close = 0;
  for (int y = 0; y < g.height; ++y) {
    for (int x = first_column; x < g.width; ++x) {
      const int want = ideal.row(y)[x];
      if (want <= 16) continue;  // sky and the far ground near the horizon
      ++surface;
      const int got = sgbm.row(y)[x];
      if (got < 0) continue;
      ++valid;
      if (std::abs(got - want) <= 16) ++close;
      const bool on_wall = std::abs(g.depth_from_disparity(want / 16.0) - 10.0) < 0.3;
      if (on_wall) {
        ++wall_pixels;
        if (std::abs(got - want) <= 16) ++wall_close;
      }
    }
  }
  ASSERT_GT(surface, 10000);
  EXPECT_GT(valid, 0.9 * surface);
  EXPECT_GT(close, 0.9 * surface) << close << " of " << surface;
  ASSERT_GT(wall_pixels, 1000);
  EXPECT_GT(wall_close, 0.9 * wall_pixels) << wall_close << " of " << wall_pixels;
}

TEST(Renderer, RightImageIsTheLeftShiftedByTheDisparity) {
  // A fronto-parallel wall at Z fills the view: right(x − δ) = left(x) on its texture.
  Scene scene;
  Box wall;
  wall.min_corner = {8.0, -50.0, -1.0};
  wall.max_corner = {9.0, 50.0, 50.0};
  scene.boxes.push_back(wall);
  const StereoGeometry g = paper_camera(321, 241);
  RenderConfig rc;
  Renderer r(scene, g, rc);
  const CameraPose pose = level_camera({0, 0, 5}, 0.0);
  const cv::Mat z = r.metric_depth(pose);
  EXPECT_NEAR(z.at<double>(120, 160), 8.0, 1e-9);
  const double delta = g.disparity_from_depth(8.0);
  const cv::Mat left = r.image(pose, false), right = r.image(pose, true);
  const int shift = static_cast<int>(std::lround(delta));
  if (std::abs(delta - shift) < 1e-6) {
    for (int x = 100; x < 200; ++x) EXPECT_EQ(left.at<std::uint8_t>(120, x), right.at<std::uint8_t>(120, x - shift));
  } else {
    // Sub-pixel disparity: compare against interpolation, loosely.
    double err = 0;
    for (int x = 100; x < 200; ++x) {
      const double xr = x - delta;
      const int x0 = static_cast<int>(std::floor(xr));
      const double f = xr - x0;
      const double v = (1 - f) * right.at<std::uint8_t>(120, x0) + f * right.at<std::uint8_t>(120, x0 + 1);
      err += std::abs(v - left.at<std::uint8_t>(120, x));
    }
    EXPECT_LT(err / 100.0, 6.0);
  }
}

// ---- flights -----------------------------------------------------------------------------------

FlightResult fly_tree(int width, int height, DepthSource source, const FlightConfig& base = {}) {
  FlightConfig fc = base;
  fc.depth_source = source;
  return fly(paper_tree_scene(), paper_camera(width, height), fc);
}

void expect_tree_passed(const FlightResult& r, const FlightConfig& fc) {
  EXPECT_FALSE(r.collided) << "collision at t = " << r.collision_time_s << " s";
  EXPECT_TRUE(r.reached_goal) << "ended " << r.final_goal_distance_m << " m from the goal";
  EXPECT_GT(r.min_clearance_m, fc.vehicle.radius_m);
  // Passed: the path reached beyond the tree (x > 65 m).
  double max_x = 0;
  for (const Eigen::Vector3d& p : r.path) max_x = std::max(max_x, p.x());
  EXPECT_GT(max_x, 65.0);
  EXPECT_LE(r.max_speed_mps, fc.vehicle.max_speed_mps * (1 + 1e-9));
  EXPECT_LE(r.max_acceleration_mps2, fc.vehicle.max_acceleration_mps2 * (1 + 1e-6));
}

class PaperTreeIdeal : public ::testing::TestWithParam<int> {};

TEST_P(PaperTreeIdeal, PassedWithoutCollision) {
  const int w = GetParam(), h = w * 3 / 4;
  const FlightConfig fc;
  const FlightResult r = fly_tree(w, h, DepthSource::kIdeal, fc);
  expect_tree_passed(r, fc);
  // The reference flight without avoidance hits the tree (that is the point of the scenario).
  FlightConfig ref = fc;
  ref.avoidance = false;
  const FlightResult straight = fly(paper_tree_scene(), paper_camera(w, h), ref);
  EXPECT_TRUE(straight.collided);
  EXPECT_NEAR(straight.collision_position.x(), 60.0 - 5.0 - fc.vehicle.radius_m, 0.2);
}

INSTANTIATE_TEST_SUITE_P(Resolutions, PaperTreeIdeal, ::testing::Values(160, 320, 640),
                         [](const ::testing::TestParamInfo<int>& i) { return "w" + std::to_string(i.param); });

TEST(PaperTree, PassedWithSgbmAt320x240) {
  const FlightConfig fc;
  const FlightResult r = fly_tree(320, 240, DepthSource::kStereoSGBM, fc);
  expect_tree_passed(r, fc);
  // Stereo matching ran every frame.
  ASSERT_FALSE(r.samples.empty());
  EXPECT_GT(r.samples[r.samples.size() / 2].matching_us, 0.0);
}

TEST(PaperTree, PassedWithAMisalignedCamera) {
  // Eq. 18: the camera is mounted turned by 2° in yaw and 1° in pitch and 0.3 m off the vehicle
  // origin; the avoider's target is converted by R·p + t, and the tree is still passed.
  FlightConfig fc;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(2.0 * kPi / 180, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(1.0 * kPi / 180, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  fc.vehicle.R_vehicle_cam = R;
  fc.vehicle.t_vehicle_cam = Eigen::Vector3d(0.1, -0.2, 0.3);
  const FlightResult r = fly_tree(160, 120, DepthSource::kIdeal, fc);
  expect_tree_passed(r, fc);
}

// The yaw policy "toward the target": the paper's tree is still passed, and the camera turns
// independently of the path (its yaw trace differs from the one that follows the velocity).
TEST(PaperTree, PassedWithTheYawTowardTheTarget) {
  FlightConfig fc;
  fc.yaw_policy = YawPolicy::kTowardTarget;
  const FlightResult toward = fly_tree(160, 120, DepthSource::kIdeal, fc);
  expect_tree_passed(toward, fc);
  const FlightResult follow = fly_tree(160, 120, DepthSource::kIdeal, FlightConfig{});
  double largest = 0;
  for (size_t k = 0; k < std::min(toward.samples.size(), follow.samples.size()); ++k) {
    largest = std::max(largest, std::abs(toward.samples[k].yaw_rad - follow.samples[k].yaw_rad));
  }
  EXPECT_GT(largest, 0.05);
  FlightConfig bad;
  bad.yaw_policy = static_cast<YawPolicy>(9);
  EXPECT_THROW(bad.validate(), Error);
}

// The dead end (walls left, right and ahead from x = 20 m to 75 m): the avoider hovers in front
// of the end wall, and its yaw hint, held while it hovers, turns the vehicle round; it flies
// back out of the corridor instead of dithering in it for ever, and never touches a wall.
TEST(DeadEnd, HoversThenTurnsOutWithoutCollision) {
  FlightConfig fc;
  fc.max_time_s = 60.0;
  const FlightResult r = fly(dead_end(), paper_camera(160, 120), fc);
  EXPECT_FALSE(r.collided) << "collision at t = " << r.collision_time_s << " s at (" << r.collision_position.x() << ", "
                           << r.collision_position.y() << ")";
  EXPECT_GE(r.frames_by_source[static_cast<int>(DecisionSource::kHover)], 1);
  EXPECT_GT(r.hover_time_s, 0.0);
  EXPECT_LT(r.hover_time_s, 0.5 * r.time_s);  // not hovered in for ever
  EXPECT_GT(r.min_clearance_m, fc.vehicle.radius_m);
  // After the first hover it turned round (heading west, |yaw| > 2.5 rad) and left the corridor
  // (x < 20 m) or went round it to the goal.
  bool hovered = false, turned = false, left = false;
  for (const FlightSample& s : r.samples) {
    hovered = hovered || s.source == DecisionSource::kHover;
    if (!hovered) continue;
    turned = turned || std::abs(s.yaw_rad) > 2.5;
    left = left || (turned && s.position.x() < 20.0);
  }
  EXPECT_TRUE(turned);
  EXPECT_TRUE(left || r.reached_goal);
}

// The near-field memory on a flight that collides without it: forest seed 57 at 320×240 with
// SGBM and the camera at 10 Hz, flown with the earlier defaults (no goal distance, the paper's sky
// rule, no texture check; CHANGELOG.md, History). Without the memory the vehicle, after hovering beside the trunks, yaws
// one out of the image (or into SGBM's blind band) and then flies into it at walking speed
// (32.6 s into the flight); with the camera pose in each frame the avoider remembers the trunk
// and the flight keeps its clearance (it hovers long with these settings and times out short of
// the goal). The first such collision, seed 23 at 5 Hz, no longer collides since the
// project's tracker replaced OpenCV's (the paths differ slightly); this seed was found by flying
// seeds 1–57 of the same configuration without the memory.
TEST(Forest, SgbmSeed57KeepsClearWithTheNearFieldMemoryAndCollidesWithout) {
  FlightConfig fc;
  fc.goal = Eigen::Vector3d(80, 0, 5);
  fc.camera_rate_hz = 10.0;
  fc.depth_source = DepthSource::kStereoSGBM;
  fc.use_goal_distance = false;
  fc.avoider.stages.sky.rule = SkyRule::kPaper;
  fc.matcher.min_texture = 0.0;
  fc.matcher.disparity_sigma_px = 0.0;  // the depth as measured, as when the seed was found
  const Scene forest = goal_forest(57, fc.goal.x());
  const FlightResult with = fly(forest, paper_camera(320, 240), fc);
  EXPECT_FALSE(with.collided) << "collision at t = " << with.collision_time_s << " s";
  EXPECT_GT(with.min_clearance_m, fc.vehicle.radius_m);
  FlightConfig without = fc;
  without.avoider.stages.near_field.enabled = false;
  without.max_time_s = 70.0;
  const FlightResult r = fly(forest, paper_camera(320, 240), without);
  EXPECT_TRUE(r.collided);
  EXPECT_GT(r.hover_time_s, 10.0);  // after hovering
}

// The goal's distance stops the circling: forest seed 16 at 320×240 with SGBM passed the goal
// 9 m to its side, and the nearest observable ray toward it lay 9° off the heading (SGBM's blind
// band on the left), so flying a target 30 m out on it drew an arc of about 100 m radius round
// the goal (the flight timed out 390 m later). With the distance the vehicle turns to the near
// goal in place and reaches it. (Since the safe test counts a slice's unseen share exactly where
// its bound cannot decide, this seed reaches the goal without the distance too, 78 m of path:
// the circling is shown by tests/test_goal_distance.cpp's constructions now.)
TEST(Forest, SgbmSeed16ReachesTheGoalItCircledWithoutItsDistance) {
  FlightConfig fc;
  fc.goal = Eigen::Vector3d(80, 0, 5);
  fc.camera_rate_hz = 5.0;
  fc.depth_source = DepthSource::kStereoSGBM;
  const Scene forest = goal_forest(16, fc.goal.x());
  const FlightResult with = fly(forest, paper_camera(320, 240), fc);
  EXPECT_FALSE(with.collided);
  EXPECT_TRUE(with.reached_goal) << "ended " << with.final_goal_distance_m << " m from the goal";
  EXPECT_LT(with.path_length_m, 1.6 * with.straight_line_m);
  FlightConfig without = fc;
  without.use_goal_distance = false;
  without.max_time_s = 60.0;
  EXPECT_FALSE(fly(forest, paper_camera(320, 240), without).collided);
}

// A goal 15 m behind the start: turned to in place, then flown to in a straight line; without
// the turn the vehicle flies the edge of its view round a wide arc.
TEST(Flight, GoalBehindIsTurnedToThenFlownStraight) {
  FlightConfig fc;
  fc.start = Eigen::Vector3d(0, 0, 5);
  fc.goal = Eigen::Vector3d(-15, 0, 5);
  fc.max_time_s = 40.0;
  const Scene open;  // ground and sky only
  const FlightResult turned = fly(open, paper_camera(160, 120), fc);
  EXPECT_TRUE(turned.reached_goal);
  EXPECT_GT(turned.hover_time_s, 0.5);    // the turn
  EXPECT_LT(turned.path_length_m, 15.0);  // 12 m (15 m less the 3 m goal radius), nearly straight
  FlightConfig arc = fc;
  arc.avoider.selection.turn_to_goal_behind = false;
  const FlightResult flown = fly(open, paper_camera(160, 120), arc);
  EXPECT_EQ(flown.hover_time_s, 0.0);
  EXPECT_GT(flown.path_length_m, 1.5 * turned.path_length_m);
}

// The tilted body: its up axis (−y of the vehicle frame) along the thrust a − g, the heading
// kept; 2 m/s² forward pitches the nose down by atan(2 / 9.81) = 11.5°.
TEST(Vehicle, BodyTiltsWithTheAcceleration) {
  const double yaw = 0.7;
  EXPECT_LT((R_world_vehicle(yaw, Eigen::Vector3d::Zero()) - R_world_vehicle(yaw)).norm(), 1e-12);
  const Eigen::Vector3d forward_world = R_world_vehicle(yaw) * Eigen::Vector3d::UnitZ();
  const Eigen::Matrix3d R = R_world_vehicle(yaw, 2.0 * forward_world);
  const Eigen::Vector3d up = R * Eigen::Vector3d(0, -1, 0);
  const Eigen::Vector3d thrust = (2.0 * forward_world + Eigen::Vector3d(0, 0, 9.81)).normalized();
  EXPECT_LT((up - thrust).norm(), 1e-12);
  const Eigen::Vector3d nose = R * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(std::asin(-nose.z()), std::atan(2.0 / 9.81), 1e-12);  // nose down by the tilt
  EXPECT_NEAR(std::atan2(nose.y(), nose.x()), std::atan2(forward_world.y(), forward_world.x()), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
}

// The paper's tree with the body tilting as it accelerates (the camera with it) and the attitude
// given to the avoider: passed without collision, the goal reached.
TEST(PaperTree, PassedWithTheBodyTiltingAndTheAttitudeGiven) {
  FlightConfig fc;
  fc.vehicle.tilt_with_acceleration = true;
  fc.use_attitude = true;
  const FlightResult r = fly(paper_tree_scene(), paper_camera(320, 240), fc);
  EXPECT_FALSE(r.collided) << "collision at t = " << r.collision_time_s << " s";
  EXPECT_TRUE(r.reached_goal);
  EXPECT_GT(r.min_clearance_m, fc.vehicle.radius_m);
  EXPECT_GT(r.max_acceleration_mps2, 1.0);  // it did accelerate, so it did tilt
}

// The same scene seen from the same point by a level, a pitched, a rolled and a pitched-and-rolled
// body (the attitude given: velocity in the vehicle frame, gravity), rendered at each pose: the
// decision, turned into the world frame, is the same world direction. Where the goal's ray decides,
// its pixel is placed by the attitude alone: the same within a pixel's angle. Where the tree blocks
// it and the quadtree decides, the candidates are the image grid's cells, which do not turn with
// the body: the same way round the tree within two of its 16 px cells' angle, about gravity.
// (Pitch up to 5°: beyond, a level ray's cross-section at z_near leaves the 4:3 image's ±25°,
// see the next test.)
TEST(Attitude, PitchedAndRolledBodyMakesTheSameWorldDecision) {
  const StereoGeometry g = paper_camera(320, 240);
  const Eigen::Vector3d v_world(4, 0, 0);  // east, level, 4 m/s
  struct Tilt {
    const char* name;
    Eigen::Vector3d a;  // acceleration (m/s², world) the body tilts with
  };
  const Tilt tilts[] = {{"level", {0, 0, 0}},
                        {"pitched down 5 deg", {0.86, 0, 0}},
                        {"pitched up 5 deg", {-0.86, 0, 0}},
                        {"rolled 17 deg", {0, 3, 0}},
                        {"pitched and rolled", {-0.7, -3, 0}}};
  struct Case {
    const char* name;
    Scene scene;
    Eigen::Vector3d position, goal;
    double tolerance_rad;
    DecisionSource source;
  };
  Scene open;  // one tree well off the goal's ray
  open.cylinders.push_back({Eigen::Vector2d(30, -14), 1.0, 20.0, 3});
  Scene blocked = paper_tree_scene();         // the tree, 10 m across, a little south of the goal's ray:
  blocked.cylinders[0].centre_xy.y() = -1.5;  // the way round it north is the cheaper one
  const double pixel = 1.0 / g.focal_px;
  const Case cases[] = {
      {"goal's ray free", open, {0, 0, 5}, {100, 15, 8}, pixel, DecisionSource::kGoal},
      // Its face 27 m ahead: nearer than τ.
      {"goal's ray blocked", blocked, {28, 0, 5}, {100, 0, 5}, 2 * 16 * pixel, DecisionSource::kQuadtree}};
  for (const Case& c : cases) {
    Renderer renderer(c.scene, g);
    AvoiderConfig ac;
    ac.stages.tracker.enabled = false;
    std::optional<Eigen::Vector3d> level_dir;
    for (const Tilt& t : tilts) {
      SCOPED_TRACE(std::string(c.name) + ", " + t.name);
      const Eigen::Matrix3d R_wv = R_world_vehicle(0.0, t.a);  // the sim's vehicle frame: camera axes
      CameraPose pose;
      pose.R_world_cam = R_wv;
      pose.t_world_cam = c.position;
      Frame f;
      renderer.render_left(pose, f.depth, f.left);
      f.v_vehicle = R_wv.transpose() * v_world;
      f.gravity_vehicle = R_wv.transpose() * Eigen::Vector3d(0, 0, -1);
      f.goal_direction_cam = R_wv.transpose() * (c.goal - c.position);
      ObstacleAvoider a(g, ac);
      const Decision d = a.process(f);
      ASSERT_EQ(d.source, c.source) << to_string(d.source);
      EXPECT_FALSE(d.goal_clamped);
      const Eigen::Vector3d dir = (R_wv * d.target_vehicle).normalized();
      if (!level_dir) {
        level_dir = dir;
        if (c.source == DecisionSource::kGoal) {
          EXPECT_LT(std::acos(std::min(1.0, dir.dot((c.goal - c.position).normalized()))), pixel);
        } else {
          EXPECT_GT(dir.y(), 0.1);  // north of the tree
        }
        continue;
      }
      const double angle = std::acos(std::min(1.0, dir.dot(*level_dir)));
      EXPECT_LT(angle, c.tolerance_rad) << "level " << level_dir->transpose() << ", tilted " << dir.transpose();
      std::printf("  %s, %s: %.2f px from the level decision\n", c.name, t.name, angle / pixel);
      // The pixel did move with the attitude: read as if the body were level, the goal's
      // decision would be off by many pixels.
      if (c.source == DecisionSource::kGoal) {
        const Eigen::Vector3d as_if_level = (R_world_vehicle(0.0) * d.target_vehicle).normalized();
        EXPECT_GT(std::acos(std::min(1.0, as_if_level.dot(*level_dir))), 5 * pixel);
      }
    }
  }
}

// Why a tilting body reaches its goal less often (docs/simulation.md, "Why the tilting body hovers more"):
// accelerating at 2 m/s² pitches the nose down by 11.5°, and the level ray to the goal then
// needs the cross-section of its corridor at z_near (r / z_near = 1.5 / 5: ±16.7°) up to
// 28° above the optical axis, beyond the 4:3 image's ±25°. Unseen is not free: the goal's ray is
// clamped to the nearest observable one, below it, and flown until the body levels again.
TEST(Attitude, PitchedDownBodyCannotSeeTheLevelCorridor) {
  const StereoGeometry g = paper_camera(320, 240);
  Scene open;
  Renderer renderer(open, g);
  const Eigen::Vector3d p(0, 0, 5), goal(100, 0, 5);
  const Eigen::Matrix3d R_wv = R_world_vehicle(0.0, Eigen::Vector3d(2, 0, 0));
  CameraPose pose;
  pose.R_world_cam = R_wv;
  pose.t_world_cam = p;
  Frame f;
  renderer.render_left(pose, f.depth, f.left);
  f.v_vehicle = R_wv.transpose() * Eigen::Vector3d(4, 0, 0);
  f.gravity_vehicle = R_wv.transpose() * Eigen::Vector3d(0, 0, -1);
  f.goal_direction_cam = R_wv.transpose() * (goal - p);
  AvoiderConfig ac;
  ac.stages.tracker.enabled = false;
  ObstacleAvoider a(g, ac);
  const Decision d = a.process(f);
  ASSERT_EQ(d.source, DecisionSource::kGoal);
  EXPECT_TRUE(d.goal_clamped);
  const Eigen::Vector3d dir = (R_wv * d.target_vehicle).normalized();
  EXPECT_LT(dir.z(), -0.02);  // below the level ray to the goal
  // The cross-section's top edge at z_near is inside the image.
  const double top = d.pixel.y() - g.focal_px * ac.corridor.radius_m / ac.corridor.near_distance_m;
  EXPECT_GE(top, -1.0);
}

// The simulator's sky through SGBM: the matcher fills the textureless sky with the trunks'
// disparity (almost all of it valid), so the sky rule, which only looks at invalid pixels, finds
// little of it. With the texture check after matching the sky is invalid again and both sky
// rules find most of it; the edge-bounded rule as much as the paper's, and neither turns an
// object pixel into sky.
TEST(Renderer, SgbmSkyIsFoundAgainWithTheTextureCheck) {
  const Scene forest = goal_forest(2, 80.0);
  const StereoGeometry g = paper_camera(320, 240);
  Renderer renderer(forest, g);
  const CameraPose pose = level_camera({10, 0, 5}, 0.0);
  DepthImage ideal;
  cv::Mat left;
  renderer.render_left(pose, ideal, left);
  const cv::Mat right = renderer.image(pose, true);
  auto sky_found = [&](double min_texture, SkyRule rule, int& object_as_sky) {
    StereoMatcherConfig mc;
    mc.min_texture = min_texture;
    StereoMatcher matcher(g, mc);
    AvoiderConfig ac;
    ac.stages.sky.rule = rule;
    ac.unseen_columns.left = matcher.unmatched_columns().left;
    ObstacleAvoider avoider(g, ac);
    Frame f;
    f.left = left;
    f.depth = matcher.compute(left, right);
    (void)avoider.process(f);
    long sky = 0, found = 0;
    object_as_sky = 0;
    for (int y = 0; y < g.height; ++y)
      for (int x = ac.unseen_columns.left; x < g.width; ++x) {
        const bool true_sky = ideal.at(x, y) == 0;
        const bool made_sky = avoider.filtered_depth().at(x, y) == 0 && f.depth.at(x, y) < 0;
        sky += true_sky;
        found += true_sky && avoider.filtered_depth().at(x, y) == 0;
        object_as_sky += !true_sky && made_sky;
      }
    return static_cast<double>(found) / static_cast<double>(sky);
  };
  int wrong = 0;
  const double plain = sky_found(0.0, SkyRule::kPaper, wrong);
  EXPECT_LT(plain, 0.3);
  EXPECT_EQ(wrong, 0);
  const double paper = sky_found(1.0, SkyRule::kPaper, wrong);
  EXPECT_GT(paper, 0.75);
  EXPECT_EQ(wrong, 0);
  const double edge = sky_found(1.0, SkyRule::kEdgeBounded, wrong);
  EXPECT_GT(edge, 0.75);
  EXPECT_EQ(wrong, 0);
  std::printf("[ sky ] found with SGBM: %.1f %%; with min_texture 1: %.1f %% (paper rule), %.1f %% (edge-bounded)\n",
              100 * plain, 100 * paper, 100 * edge);
}

TEST(Flight, SameSeedSameFlight) {
  ForestSpec spec;
  spec.x1 = 75;
  spec.seed = 3;
  const Scene a = random_forest(spec), b = random_forest(spec);
  ASSERT_EQ(a.cylinders.size(), b.cylinders.size());
  for (size_t i = 0; i < a.cylinders.size(); ++i) {
    EXPECT_EQ(a.cylinders[i].centre_xy, b.cylinders[i].centre_xy);
    EXPECT_EQ(a.cylinders[i].radius_m, b.cylinders[i].radius_m);
  }
  spec.seed = 4;
  const Scene c = random_forest(spec);
  EXPECT_TRUE(c.cylinders.size() != a.cylinders.size() || c.cylinders[0].centre_xy != a.cylinders[0].centre_xy);

  FlightConfig fc;
  fc.goal = {80, 0, 5};
  fc.camera_rate_hz = 5.0;
  const FlightResult r1 = fly(a, paper_camera(160, 120), fc), r2 = fly(b, paper_camera(160, 120), fc);
  ASSERT_EQ(r1.path.size(), r2.path.size());
  for (size_t i = 0; i < r1.path.size(); ++i) ASSERT_EQ(r1.path[i], r2.path[i]) << i;
  ASSERT_EQ(r1.samples.size(), r2.samples.size());
  for (size_t i = 0; i < r1.samples.size(); ++i) ASSERT_EQ(r1.samples[i].source, r2.samples[i].source) << i;
  EXPECT_EQ(r1.collided, r2.collided);
  EXPECT_EQ(r1.min_clearance_m, r2.min_clearance_m);
}

TEST(Flight, RecordsOneSamplePerCameraFrame) {
  FlightConfig fc;
  fc.camera_rate_hz = 10.0;
  fc.max_time_s = 3.0;
  const FlightResult r = fly(paper_tree_scene(), paper_camera(160, 120), fc);
  EXPECT_EQ(r.samples.size(), 30u);
  EXPECT_EQ(r.path.size(), 151u);  // the start and one point per 0.02 s step
  int total = 0;
  for (int k = 0; k < 6; ++k) total += r.frames_by_source[k];
  EXPECT_EQ(total, 30);
  EXPECT_NEAR(r.time_s, 3.0, 1e-9);
}

// ---- scenes ------------------------------------------------------------------------------------

TEST(Scene, LoadsYaml) {
  const fs::path dir = temp_dir("yaml");
  const fs::path file = dir / "scene.yaml";
  {
    std::ofstream out(file);
    out << "cylinders:\n  - {x: 60, y: 0, radius: 5, height: 20}\n  - {x: 30, y: -4.5, radius: "
           "0.5, height: 12}\n"
           "boxes:\n  - {min: [40, 5, 0], max: [41, 15, 8]}\nsky_gray: 210\nstart: [0, 0, "
           "4]\ngoal: [100, 2, 4]\n";
  }
  const Scene s = load_scene(file.string());
  ASSERT_EQ(s.cylinders.size(), 2u);
  EXPECT_EQ(s.cylinders[0].centre_xy, Eigen::Vector2d(60, 0));
  EXPECT_EQ(s.cylinders[1].radius_m, 0.5);
  EXPECT_EQ(s.cylinders[1].height_m, 12.0);
  ASSERT_EQ(s.boxes.size(), 1u);
  EXPECT_EQ(s.boxes[0].max_corner, Eigen::Vector3d(41, 15, 8));
  EXPECT_EQ(s.sky_gray, 210.0);
  ASSERT_TRUE(s.start && s.goal);
  EXPECT_EQ(*s.goal, Eigen::Vector3d(100, 2, 4));
  // The clearance of the scene: 5 m west of the tree's surface, 4 m above the ground.
  EXPECT_NEAR(s.obstacle_clearance({50, 0, 4}), 5.0, 1e-12);
  EXPECT_NEAR(s.clearance({50, 0, 4}), 4.0, 1e-12);

  const fs::path bad = dir / "bad.yaml";
  {
    std::ofstream out(bad);
    out << "cylinders:\n  - {x: 60, y: 0, radius: -5, height: 20}\n";
  }
  EXPECT_THROW(load_scene(bad.string()), Error);
  {
    std::ofstream out(bad);
    out << "boxes:\n  - {min: [40, 5], max: [41, 15, 8]}\n";
  }
  EXPECT_THROW(load_scene(bad.string()), Error);
  EXPECT_THROW(load_scene((dir / "missing.yaml").string()), Error);
  fs::remove_all(dir);
}

TEST(Scene, BuildersGiveWhatTheySay) {
  const Scene tree = paper_tree_scene();
  ASSERT_EQ(tree.cylinders.size(), 1u);
  EXPECT_EQ(tree.cylinders[0].radius_m, 5.0);  // §5: 10 m diameter
  const Scene poles = pole_field(5);
  ASSERT_FALSE(poles.cylinders.empty());
  for (const Cylinder& c : poles.cylinders) EXPECT_LE(c.radius_m, 0.2);
  const Scene wall = wall_with_gap(8.0, 6.0);
  EXPECT_GT(wall.clearance({60.5, 6.0, 5.0}), 3.9);  // in the gap
  EXPECT_LT(wall.clearance({60.5, 0.0, 5.0}), 0.0);  // in the wall
  ForestSpec spec;
  spec.seed = 9;
  for (const Cylinder& c : random_forest(spec).cylinders) EXPECT_GE(c.centre_xy.norm(), spec.keep_clear_m);
}

// ---- top view ----------------------------------------------------------------------------------

TEST(Plot, TopViewShowsTheSceneThePathsAndTheCollision) {
  FlightConfig fc;
  fc.max_time_s = 30;
  const FlightResult avoided = fly(paper_tree_scene(), paper_camera(160, 120), fc);
  fc.avoidance = false;
  const FlightResult straight = fly(paper_tree_scene(), paper_camera(160, 120), fc);
  ASSERT_TRUE(straight.collided);
  TrackStyle solid;
  solid.label = "160x120";
  TrackStyle dotted;
  dotted.label = "reference";
  dotted.dotted = true;
  dotted.colour_bgr = cv::Scalar(60, 60, 60);
  TopViewOptions opt;
  opt.start = fc.start;
  opt.goal = fc.goal;
  opt.title = "test";
  opt.pixels_per_metre = 10.0;
  opt.bounds = ViewBounds{-10, 130, -20, 20};
  const cv::Mat img = plot_top_view(paper_tree_scene(), {avoided, straight}, {solid, dotted}, opt);
  ASSERT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.cols, 56 + 1400 + 16);  // margins + 140 m at 10 px/m
  // The tree to scale: 2.5 m and 4.5 m north of its centre are tree green, 6 m is not.
  auto at = [&](double x, double y) {
    return img.at<cv::Vec3b>(cv::Point(static_cast<int>(std::lround(56 + (x + 10) * 10)),
                                       static_cast<int>(std::lround(42 + (20 - y) * 10))));
  };
  const cv::Vec3b tree = at(60, 2.5);
  EXPECT_GT(tree[1], tree[0] + 40);  // green
  EXPECT_EQ(at(60, 4.5), tree);
  EXPECT_NE(at(60, 6.0), tree);
  // A red X exists (the reference's collision).
  int red = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p[2] > 180 && p[1] < 80 && p[0] < 80) ++red;
    }
  }
  EXPECT_GT(red, 20);
  EXPECT_THROW(plot_top_view(paper_tree_scene(), {avoided}, {solid, dotted}, opt), Error);
}

// ---- the command -------------------------------------------------------------------------------

#ifdef DEPTHAVOID_CLI_PATH
int run(const std::string& args, const fs::path& out_file) {
  const std::string cmd = std::string("'") + DEPTHAVOID_CLI_PATH + "' " + args + " > '" + out_file.string() + "' 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(SimulateCommand, WritesTheTopViewAndTheSummary) {
  const fs::path dir = temp_dir("cli");
  const int code =
      run("simulate --scenario tree --resolution 160x120 --out '" + (dir / "out").string() + "'", dir / "log.txt");
  ASSERT_EQ(code, 0) << slurp(dir / "log.txt");
  EXPECT_TRUE(fs::exists(dir / "out" / "top_view.png"));
  const std::string summary = slurp(dir / "out" / "summary.json");
  EXPECT_NE(summary.find("\"collided\": false"), std::string::npos) << summary.substr(0, 400);
  EXPECT_NE(summary.find("\"per_frame\""), std::string::npos);
  const std::string log = slurp(dir / "log.txt");
  EXPECT_NE(log.find("\"reached_goal\":true"), std::string::npos) << log;

  // A batch of two forests: the table and its summary.
  ASSERT_EQ(run("simulate --scenario forest --resolution 160x120 --goal-distance 40 --rate 5 "
                "--batch 2 --seed 7 --out '" +
                    (dir / "batch").string() + "'",
                dir / "log2.txt"),
            0)
      << slurp(dir / "log2.txt");
  const std::string csv = slurp(dir / "batch" / "batch.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3) << csv;
  EXPECT_TRUE(fs::exists(dir / "batch" / "batch.md"));
  EXPECT_NE(slurp(dir / "log2.txt").find("flight 2/2"), std::string::npos);

  // The body tilting with the attitude given, a pitched camera, the goal's direction only.
  ASSERT_EQ(run("simulate --scenario tree --resolution 160x120 --attitude --camera-pitch 5 --no-goal-distance "
                "--batch 1 --out '" +
                    (dir / "attitude").string() + "'",
                dir / "log6.txt"),
            0)
      << slurp(dir / "log6.txt");
  const std::string tilted = slurp(dir / "attitude" / "batch_summary.json");
  EXPECT_NE(tilted.find("\"attitude\": true"), std::string::npos) << tilted;
  EXPECT_NE(slurp(dir / "batch" / "batch_summary.json").find("\"attitude\": false"), std::string::npos);
  // A pitch outside ±60° is a command-line error (CLI11's code for an invalid value, docs/usage.md).
  EXPECT_EQ(run("simulate --camera-pitch 90", dir / "log7.txt"), 105);
  EXPECT_NE(slurp(dir / "log7.txt").find("--camera-pitch"), std::string::npos) << slurp(dir / "log7.txt");

  // Bad input: one line on stderr, exit 2.
  EXPECT_EQ(run("simulate --resolution 320by240", dir / "log3.txt"), 2);
  EXPECT_EQ(slurp(dir / "log3.txt").rfind("depthavoid: error: --resolution", 0), 0u) << slurp(dir / "log3.txt");
  EXPECT_EQ(run("simulate --scenario nowhere", dir / "log4.txt"), 2);
  EXPECT_EQ(run("simulate --batch 2", dir / "log5.txt"), 2);  // a batch needs --out
  fs::remove_all(dir);
}
#endif

}  // namespace
