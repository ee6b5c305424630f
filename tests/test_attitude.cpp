// Tests of the attitude and time inputs of a frame (docs/usage.md, "Frames, attitude and time"):
//
//  1. A velocity in the vehicle frame is turned into the camera frame with the mounting.
//  2. With gravity, the cost's heading and altitude changes are about the gravity axis: a scene
//     seen through a camera rolled by 90° gives the same world direction as the level camera
//     (pixel-exact: the roll maps the square image's pixel grid onto itself), and without gravity
//     it does not.
//  3. Gravity gives the sky rule its horizon.
//  4. A stale frame (Frame::now_s) is a hover and resets tracking.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::AvoiderConfig;
using depthavoid::CameraMount;
using depthavoid::Decision;
using depthavoid::DecisionSource;
using depthavoid::DepthImage;
using depthavoid::Frame;
using depthavoid::ObstacleAvoider;
using depthavoid::StereoGeometry;
using Rng = std::mt19937_64;

constexpr double kPi = 3.14159265358979323846;

std::int16_t d_of(const StereoGeometry& g, double z) { return depthavoid::test::code_of_depth(g, z); }
cv::Mat texture(int w, int h) { return depthavoid::test::noise_image(w, h, 5); }

// ---- 1. velocity in the vehicle frame ----------------------------------------------------------

TEST(Attitude, VehicleVelocityIsTurnedIntoTheCameraFrame) {
  const StereoGeometry g = StereoGeometry::from_fov(160, 120, 64.0 * kPi / 180.0, 0.3);
  const DepthImage depth(160, 120, d_of(g, 100.0));  // open: the velocity's ray decides
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  c.mount = CameraMount::forward_looking_frd(10.0);
  const Eigen::Vector3d v_frd(4.0, 0.8, -0.3);  // forward, right, a little up
  Frame by_vehicle;
  by_vehicle.left = texture(160, 120);
  by_vehicle.depth = depth;
  by_vehicle.v_vehicle = v_frd;
  Frame by_camera = by_vehicle;
  by_camera.v_vehicle.reset();
  by_camera.v_cam = c.mount.R_vehicle_cam.transpose() * v_frd;  // by hand
  ObstacleAvoider a(g, c), b(g, c);
  const Decision da = a.process(by_vehicle), db = b.process(by_camera);
  ASSERT_EQ(da.source, DecisionSource::kVelocity);
  EXPECT_EQ(db.source, DecisionSource::kVelocity);
  EXPECT_EQ(da.pixel, db.pixel);
  EXPECT_NEAR(da.pixel.x(), g.pixel_from_point(by_camera.v_cam).x(), 1e-9);
  EXPECT_EQ(da.target_vehicle, db.target_vehicle);
  EXPECT_EQ(da.decision_distance_m, db.decision_distance_m);
  // In camera axes the velocity is mostly +z: the FRD forward axis is the optical axis.
  EXPECT_GT(by_camera.v_cam.z(), 3.5);
  Frame both = by_vehicle;
  both.v_cam = Eigen::Vector3d(0, 0, 1);
  depthavoid::test::expect_error([&] { a.process(both); }, {"v_cam", "v_vehicle", "both"});
  Frame bad = by_vehicle;
  bad.v_vehicle = Eigen::Vector3d(std::nan(""), 0, 0);
  depthavoid::test::expect_error([&] { a.process(bad); }, {"v_vehicle", "finite"});
}

// ---- 2. the cost about gravity ------------------------------------------------------------------

// A wall at 10 m with two windows onto far ground, one 35 px left of the image centre (a change of
// heading), one 35 px above it (a change of altitude); altitude is five times dearer (c_y = 5).
// The left window sits a little high, so that one pyramid cell in it is the cheapest (no tie
// between the cells at 63.5 ± 4).
DepthImage two_windows(const StereoGeometry& g) {
  DepthImage depth(g.width, g.height, d_of(g, 10.0));
  auto window = [&](int cx, int cy) {
    for (int y = cy - 12; y < cy + 12; ++y)
      for (int x = cx - 12; x < cx + 12; ++x) depth.at(x, y) = d_of(g, 100.0);
  };
  window(64 - 35, 56);  // left
  window(64, 64 - 35);  // up
  return depth;
}

TEST(Attitude, CostIsAboutGravityWhenTheCameraIsRolled) {
  // 128×128 with the centre at 63.5: a 90° roll maps pixel centres and pyramid cells onto each other.
  const StereoGeometry g = StereoGeometry::from_fov(128, 128, 64.0 * kPi / 180.0, 0.3);
  ASSERT_EQ(g.cx_px, 63.5);
  ASSERT_EQ(g.cy_px, 63.5);
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  c.corridor.radius_m = 0.5;
  c.selection.cost.elevation_per_rad = 5.0;
  c.stages.sky.enabled = false;
  const DepthImage level_depth = two_windows(g);
  const cv::Mat level_left = texture(128, 128);
  // Level: the window to the left (heading change) wins.
  Frame level;
  level.left = level_left;
  level.depth = level_depth;
  level.gravity_vehicle = Eigen::Vector3d(0, 1, 0);  // camera = vehicle, y down
  ObstacleAvoider a(g, c);
  const Decision dl = a.process(level);
  ASSERT_EQ(dl.source, DecisionSource::kQuadtree);
  ASSERT_LT(dl.pixel.x(), 63.5 - 20);
  ASSERT_NEAR(dl.pixel.y(), 59.5, 8);
  const Eigen::Vector3d world_level = g.point_from_pixel(dl.pixel.x(), dl.pixel.y(), 1.0).normalized();

  // The camera rolled by 90°: the image turns clockwise, (x, y) → (127 − y, x), and a direction
  // (X, Y, Z) of the level camera is (−Y, X, Z) in the rolled one; gravity (0, 1, 0) becomes
  // (−1, 0, 0). The left window now appears above the centre, the upper one to the right.
  cv::Mat rolled_depth, rolled_left;
  cv::rotate(level_depth.mat(), rolled_depth, cv::ROTATE_90_CLOCKWISE);
  cv::rotate(level_left, rolled_left, cv::ROTATE_90_CLOCKWISE);
  Eigen::Matrix3d R_rolled_level;
  R_rolled_level << 0, -1, 0,  //
      1, 0, 0,                 //
      0, 0, 1;
  Frame rolled;
  rolled.left = rolled_left;
  rolled.depth = DepthImage(rolled_depth);
  rolled.gravity_vehicle = R_rolled_level * Eigen::Vector3d(0, 1, 0);
  ObstacleAvoider b(g, c);
  const Decision dr = b.process(rolled);
  ASSERT_EQ(dr.source, DecisionSource::kQuadtree);
  const Eigen::Vector3d world_rolled =
      R_rolled_level.transpose() * g.point_from_pixel(dr.pixel.x(), dr.pixel.y(), 1.0).normalized();
  const double pixel_angle = 1.0 / g.focal_px;
  EXPECT_LT(std::acos(std::min(1.0, world_rolled.dot(world_level))), pixel_angle)
      << "level (" << dl.pixel.transpose() << "), rolled (" << dr.pixel.transpose() << ")";

  // Without gravity the rolled camera's axes decide: the window to its right (the upper one).
  Frame no_gravity = rolled;
  no_gravity.gravity_vehicle.reset();
  ObstacleAvoider n(g, c);
  const Decision dn = n.process(no_gravity);
  ASSERT_EQ(dn.source, DecisionSource::kQuadtree);
  const Eigen::Vector3d world_n =
      R_rolled_level.transpose() * g.point_from_pixel(dn.pixel.x(), dn.pixel.y(), 1.0).normalized();
  EXPECT_LT(world_n.y(), -0.2);  // up in the level camera: the altitude change it should avoid
  EXPECT_GT(std::acos(std::min(1.0, world_n.dot(world_level))), 0.3);

  Frame bad = level;
  bad.gravity_vehicle = Eigen::Vector3d::Zero();
  depthavoid::test::expect_error([&] { a.process(bad); }, {"gravity_vehicle"});
}

// Pitched and rolled at random: the quadtree's choice is the argmin of eq. 12–14 with the
// angles measured in a level frame built here from the camera's own rotation (any yaw: the
// differences of azimuth do not depend on it), over the candidates the avoider found free.
TEST(Attitude, PitchedAndRolledChoiceIsTheArgminAboutGravity) {
  Rng rng = depthavoid::test::rng(0xA771);
  const StereoGeometry g = StereoGeometry::from_fov(160, 120, 64.0 * kPi / 180.0, 0.3);
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  c.stages.sky.enabled = false;
  c.corridor.radius_m = 0.5;
  c.selection.test_all_candidates = true;  // every quadtree candidate is tested and listed
  int decided = 0, differs_from_camera_axes = 0;
  const int cases = depthavoid::test::case_count(60);
  for (int i = 0; i < cases; ++i) {
    c.selection.cost.azimuth_per_rad = std::uniform_real_distribution<double>(0.2, 5)(rng);
    c.selection.cost.elevation_per_rad = std::uniform_real_distribution<double>(0.2, 5)(rng);
    // A wall at 8 m with a few windows onto far ground.
    DepthImage depth(160, 120, d_of(g, 8.0));
    for (int k = 0; k < 4; ++k) {
      const int x0 = std::uniform_int_distribution<int>(0, 130)(rng),
                y0 = std::uniform_int_distribution<int>(0, 95)(rng);
      for (int y = y0; y < y0 + 25; ++y)
        for (int x = x0; x < x0 + 30; ++x) depth.at(x, y) = d_of(g, 120.0);
    }
    const double pitch = std::uniform_real_distribution<double>(-0.4, 0.4)(rng);
    const double roll = std::uniform_real_distribution<double>(-0.8, 0.8)(rng);
    // The level frame (x right, y down, z forward) to the camera: pitch about x, then roll about z.
    const Eigen::Matrix3d R_cam_level =
        (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    Frame f;
    f.left = texture(160, 120);
    f.depth = depth;
    f.gravity_vehicle = R_cam_level * Eigen::Vector3d(0, 1, 0);
    ObstacleAvoider a(g, c);
    const Decision d = a.process(f);
    if (d.source != DecisionSource::kQuadtree) continue;
    ++decided;
    auto angles = [&](double x, double y) {
      const Eigen::Vector3d level = R_cam_level.transpose() * g.point_from_pixel(x, y, 1.0);
      return std::pair<double, double>(std::atan2(level.x(), level.z()),
                                       std::atan2(level.y(), std::hypot(level.x(), level.z())));
    };
    const auto ref = angles(g.cx_px, g.cy_px);  // at rest: the optical axis
    auto cost_of = [&](double x, double y) {
      const auto p = angles(x, y);
      return c.selection.cost.azimuth_per_rad * std::abs(p.first - ref.first) +
             c.selection.cost.elevation_per_rad * std::abs(p.second - ref.second);
    };
    double best = std::numeric_limits<double>::infinity();
    for (const auto& t : a.tested_corridors()) {
      if (t.step == DecisionSource::kQuadtree && t.free) best = std::min(best, cost_of(t.x_px, t.y_px));
    }
    EXPECT_NEAR(cost_of(d.pixel.x(), d.pixel.y()), best, 1e-9) << "case " << i;
    // The same frame judged on the camera's axes (no gravity) often chooses otherwise.
    Frame axes = f;
    axes.gravity_vehicle.reset();
    axes.horizon = depthavoid::SkyHorizon{};  // the same (empty) horizon: only the cost differs
    ObstacleAvoider b(g, c);
    const Decision e = b.process(axes);
    differs_from_camera_axes += e.source != DecisionSource::kQuadtree || e.pixel != d.pixel;
  }
  EXPECT_GT(decided, cases / 3);
  EXPECT_GT(differs_from_camera_axes, 0);
  std::printf("  %d of %d frames decided by the quadtree, %d chose otherwise on the camera's axes\n", decided, cases,
              differs_from_camera_axes);
}

// ---- 3. the horizon from gravity ---------------------------------------------------------------

TEST(Attitude, GravityGivesTheSkyRuleItsHorizon) {
  const StereoGeometry g = StereoGeometry::from_fov(160, 120, 64.0 * kPi / 180.0, 0.3);
  const cv::Mat bright(120, 160, CV_8UC1, cv::Scalar(220));  // flat and bright everywhere
  const DepthImage invalid(160, 120);                        // and unmatched: all of it sky to eq. 6-8
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  c.stages.sky.rule = depthavoid::SkyRule::kPaper;
  c.mount = CameraMount::forward_looking_frd(-12.0);  // pitched down
  Frame f;
  f.left = bright;
  f.depth = invalid;
  ObstacleAvoider a(g, c);
  const int everywhere = a.process(f).counts.sky_pixels;
  EXPECT_EQ(everywhere, 120 * 159);
  // Level flight in FRD: gravity +z. The camera pitched down 12° sees the horizon above cy.
  f.gravity_vehicle = Eigen::Vector3d(0, 0, 9.81);
  const int above = a.process(f).counts.sky_pixels;
  const depthavoid::SkyHorizon expected =
      depthavoid::SkyHorizon::from_gravity(c.mount.R_vehicle_cam.transpose() * Eigen::Vector3d(0, 0, 1), g);
  int count = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 1; x < 160; ++x) count += !expected.below(x, y);
  EXPECT_EQ(above, count);
  EXPECT_LT(above, 120 * 159 / 2);  // the horizon is above the centre row
  EXPECT_GT(above, 0);
  // An explicit horizon wins over gravity.
  f.horizon = depthavoid::SkyHorizon::from_row(100);
  EXPECT_EQ(a.process(f).counts.sky_pixels, 100 * 159);
}

// ---- 4. stale frames -----------------------------------------------------------------------------

TEST(Attitude, StaleFrameIsAHoverAndResetsTracking) {
  const StereoGeometry g = StereoGeometry::from_fov(160, 120, 64.0 * kPi / 180.0, 0.3);
  const DepthImage open(160, 120, d_of(g, 100.0));
  AvoiderConfig c;  // tracking on
  ObstacleAvoider a(g, c);
  Frame f;
  f.left = texture(160, 120);
  f.depth = open;
  f.timestamp_s = 10.0;
  f.now_s = 10.3;  // 0.3 s old: fine
  const Decision fresh = a.process(f);
  EXPECT_FALSE(fresh.hover());
  EXPECT_FALSE(fresh.stale_frame);
  EXPECT_NEAR(fresh.frame_age_s, 0.3, 1e-12);
  ASSERT_TRUE(a.target_pixel().has_value());
  f.timestamp_s = 10.2;
  f.now_s = 10.8;  // 0.6 s old: stale
  const Decision stale = a.process(f);
  EXPECT_TRUE(stale.hover());
  EXPECT_TRUE(stale.stale_frame);
  EXPECT_NEAR(stale.frame_age_s, 0.6, 1e-12);
  EXPECT_EQ(stale.target_vehicle, Eigen::Vector3d::Zero());
  EXPECT_EQ(stale.counts.corridors_tested, 0);
  EXPECT_FALSE(a.target_pixel().has_value());
  // Without now_s the age is unknown and not checked.
  f.timestamp_s = 10.4;
  f.now_s.reset();
  const Decision unknown = a.process(f);
  EXPECT_FALSE(unknown.hover());
  EXPECT_EQ(unknown.frame_age_s, 0.0);
  // The age limit is a config field; a clock before the image time is an error.
  AvoiderConfig lenient = c;
  lenient.frames.max_age_s = 1.0;
  ObstacleAvoider b(g, lenient);
  f.timestamp_s = 10.0;
  f.now_s = 10.6;
  EXPECT_FALSE(b.process(f).stale_frame);
  f.timestamp_s = 11.0;
  f.now_s = 10.9;
  depthavoid::test::expect_error([&] { b.process(f); }, {"now_s", "timestamp_s"});
  AvoiderConfig bad = c;
  bad.frames.max_age_s = 0;
  depthavoid::test::expect_error([&] { ObstacleAvoider x(g, bad); }, {"frames.max_age_s"});
}

// The vehicle flew on while the frame waited: the frame's age adds to the reaction latency in
// the stopping distance (τ = v²/(2a) + v·(latency + age) + r when that exceeds the configured τ)
// and in the widening of a corridor off the heading by the path onto it.
TEST(Attitude, FrameAgeAddsToTheLatency) {
  const StereoGeometry g = StereoGeometry::from_fov(160, 120, 64.0 * kPi / 180.0, 0.3);
  AvoiderConfig c;
  c.stages.tracker.enabled = false;
  c.corridor.decision_distance_m = 5.0;  // the stopping distance decides τ
  c.selection.target_distance_m = 5.0;
  c.selection.test_all_candidates = true;
  DepthImage depth(160, 120, d_of(g, 100.0));
  for (int y = 0; y < 120; ++y)
    for (int x = 60; x < 100; ++x) depth.at(x, y) = d_of(g, 12.0);  // a wall ahead: off-axis candidates
  Frame f;
  f.left = texture(160, 120);
  f.depth = depth;
  const double v = 8.0;
  f.v_cam = Eigen::Vector3d(0, 0, v);
  f.timestamp_s = 3.0;
  auto expected_tau = [&](double age) {
    return v * v / (2 * c.vehicle.max_acceleration_mps2) + v * (c.vehicle.latency_s + age) + c.corridor.radius_m;
  };
  ObstacleAvoider a(g, c);
  const Decision now = a.process(f);  // no clock: age 0
  EXPECT_NEAR(now.decision_distance_m, expected_tau(0.0), 1e-9);
  const std::vector<depthavoid::TestedCorridor> fresh = a.tested_corridors();
  f.timestamp_s = 3.2;
  f.now_s = 3.5;  // 0.3 s old
  const Decision late = a.process(f);
  EXPECT_NEAR(late.decision_distance_m, expected_tau(0.3), 1e-9);
  // Every corridor off the heading is wider for the older frame, the one along it is not.
  const std::vector<depthavoid::TestedCorridor> old = a.tested_corridors();
  ASSERT_EQ(old.size(), fresh.size());
  int wider = 0;
  for (size_t i = 0; i < old.size(); ++i) {
    ASSERT_EQ(old[i].x_px, fresh[i].x_px);
    EXPECT_GE(old[i].radius_m, fresh[i].radius_m - 1e-12);
    wider += old[i].radius_m > fresh[i].radius_m + 1e-6;
  }
  EXPECT_GT(wider, 0);
  // set_config() keeps the configured latency: the next fresh frame is as the first.
  c.corridor.decision_distance_m = c.selection.target_distance_m = 6.0;
  a.set_config(c);
  f.timestamp_s = 3.6;
  f.now_s = 3.6;
  EXPECT_NEAR(a.process(f).decision_distance_m, expected_tau(0.0), 1e-9);
}

TEST(Attitude, ConfigFileReadsTheFrameAge) {
  depthavoid::test::TempDir dir;
  const std::string path = dir.file("age.yaml");
  {
    std::ofstream out(path);
    out << "frames:\n  max_age_s: 0.25\n";
  }
  depthavoid::FileConfig config;
  depthavoid::read_config(path, config);
  EXPECT_EQ(config.avoider.frames.max_age_s, 0.25);
}

}  // namespace
