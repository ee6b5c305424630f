// NearFieldMemory (near_field.hpp) and its use by the avoider's safe model: what the camera saw
// near the vehicle in earlier frames blocks the corridors it lies in once the camera no longer
// sees it. The reference is the frame's own pixels in 3-D: a remembered cell never reports a
// corridor as clear of a pixel that lies inside it.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/near_field.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "test_support.hpp"

namespace {

using namespace depthavoid;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

StereoGeometry rig(int w, int h) { return StereoGeometry::from_fov(w, h, 64.0 * kDeg, 0.30); }

std::int16_t raw_of(const StereoGeometry& g, double z_m) {
  return static_cast<std::int16_t>(std::lround(DepthImage::kSubpixel * g.disparity_from_depth(z_m)));
}

double depth_of_raw(const StereoGeometry& g, std::int16_t d) {
  return g.depth_from_disparity(DepthImage::disparity_px(d));
}

CameraPose rotated(double yaw_left_rad, const Eigen::Vector3d& t = Eigen::Vector3d::Zero()) {
  // Turning the camera to its left: about the camera's y axis (down) by −angle.
  CameraPose p;
  p.R_world_cam = Eigen::AngleAxisd(-yaw_left_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  p.t_world_cam = t;
  return p;
}

/// Distance of p from the line along unit u through the origin, and along it.
double lateral(const Eigen::Vector3d& p, const Eigen::Vector3d& u) { return (p - p.dot(u) * u).norm(); }

// ---- the rule, against the pixels ----------------------------------------------------------------

// Random scenes of boxes at 1–12 m (some invalid patches, the rest sky) seen from pose 1; pose 2
// looks elsewhere and sees nothing valid, so every remembered point is kept. For random rays,
// radii and τ in pose 2's camera, the memory's distance is never larger than that of the
// nearest pixel inside the cylinder: for every pixel when the camera only turned (same
// viewpoint), and for each block's nearest pixels when it also moved (what was hidden behind
// a nearer surface in its cell is not known from another viewpoint).
TEST(NearFieldMemory, NeverClearsACylinderThatAPixelIsIn) {
  const StereoGeometry g = rig(160, 120);
  NearFieldConfig nc;
  nc.range_m = 10.0;
  const int cases = test::case_count(400);
  std::mt19937_64 rng = test::rng(41);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const DepthImage nothing(g.width, g.height, DepthImage::kInvalid);
  DisparityPyramid nothing_pyramid;
  nothing_pyramid.build(nothing, 5);
  long checked = 0, blocked = 0;
  for (int c = 0; c < cases; ++c) {
    DepthImage depth(g.width, g.height, DepthImage::kInfinity);
    const int boxes = 1 + static_cast<int>(unit(rng) * 6);
    for (int b = 0; b < boxes; ++b) {
      const int x0 = static_cast<int>(unit(rng) * g.width), y0 = static_cast<int>(unit(rng) * g.height);
      const int x1 = std::min(g.width, x0 + 1 + static_cast<int>(unit(rng) * 40));
      const int y1 = std::min(g.height, y0 + 1 + static_cast<int>(unit(rng) * 60));
      const bool invalid = unit(rng) < 0.2, flat = unit(rng) < 0.5;
      const double z0 = 1.0 + 11.0 * unit(rng), slope = flat ? 0.0 : (unit(rng) - 0.5) * 0.1;
      for (int y = y0; y < y1; ++y) {
        for (int x = x0; x < x1; ++x) {
          depth.row(y)[x] =
              invalid ? DepthImage::kInvalid : raw_of(g, z0 + slope * (x - x0) + (flat ? 0.0 : 0.02 * (y % 7)));
        }
      }
    }
    DisparityPyramid pyramid;
    pyramid.build(depth, 5);
    const bool moved = c % 2 == 1;
    CameraPose pose1;
    pose1.R_world_cam = Eigen::AngleAxisd(2 * kPi * unit(rng), Eigen::Vector3d::UnitY()).toRotationMatrix() *
                        Eigen::AngleAxisd(0.3 * (unit(rng) - 0.5), Eigen::Vector3d::UnitX()).toRotationMatrix();
    pose1.t_world_cam = Eigen::Vector3d(10 * unit(rng), unit(rng), 10 * unit(rng));
    CameraPose pose2 = pose1;
    pose2.R_world_cam =
        pose1.R_world_cam * Eigen::AngleAxisd(kPi * (2 * unit(rng) - 1), Eigen::Vector3d::UnitY()).toRotationMatrix();
    if (moved) pose2.t_world_cam += Eigen::Vector3d(unit(rng) - 0.5, 0.4 * (unit(rng) - 0.5), unit(rng) - 0.5) * 3.0;
    NearFieldMemory memory(nc);
    memory.update(pose1, 0.0, depth, pyramid, g, 0, 0);
    memory.update(pose2, 0.2, nothing, nothing_pyramid, g, 0, 0);
    ASSERT_EQ(memory.kept_points_cam().size(), memory.points().size());

    // The reference pixels: all of them (turned only), or (moved) those as near as the nearest
    // of their top-level pyramid block, which any cell the memory keeps for them holds too;
    // within the range less the largest widening, so that their cell was remembered.
    const int side = 1 << pyramid.top_level();
    const double margin = 0.5;
    std::vector<Eigen::Vector3d> reference;  // in pose 2's camera
    const Eigen::Matrix3d R21 = pose2.R_world_cam.transpose() * pose1.R_world_cam;
    const Eigen::Vector3d t21 = pose2.R_world_cam.transpose() * (pose1.t_world_cam - pose2.t_world_cam);
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) {
        const std::int16_t d = depth.row(y)[x];
        if (d <= 0) continue;
        if (moved) {
          std::int16_t block_max = d;
          for (int yy = (y / side) * side; yy < std::min(g.height, (y / side + 1) * side); ++yy) {
            for (int xx = (x / side) * side; xx < std::min(g.width, (x / side + 1) * side); ++xx) {
              block_max = std::max(block_max, depth.row(yy)[xx]);
            }
          }
          if (d != block_max) continue;
        }
        const Eigen::Vector3d p1 = g.point_from_pixel(x, y, depth_of_raw(g, d));
        const Eigen::Vector3d p2 = R21 * p1 + t21;
        if (p1.norm() > nc.range_m - margin || p2.norm() > nc.range_m - margin) continue;
        reference.push_back(p2);
      }
    }
    for (int k = 0; k < 40; ++k) {
      // Rays toward the reference points now and then, so that many cylinders hold some.
      Eigen::Vector3d u;
      if (!reference.empty() && k % 2 == 0) {
        const Eigen::Vector3d& p = reference[std::uniform_int_distribution<size_t>(0, reference.size() - 1)(rng)];
        u = (p + Eigen::Vector3d(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5) * 2.0).normalized();
      } else {
        u = Eigen::Vector3d(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng)).normalized();
      }
      const double r = 0.3 + 2.7 * unit(rng), tau = 3.0 + 30.0 * unit(rng);
      double nearest = std::numeric_limits<double>::infinity();
      for (const Eigen::Vector3d& p : reference) {
        const double t = p.dot(u);
        if (t >= 0 && t <= tau && lateral(p, u) <= r) nearest = std::min(nearest, t);
      }
      const double got = memory.nearest_in_cylinder(u, r, tau);
      ++checked;
      if (std::isfinite(nearest)) ++blocked;
      ASSERT_LE(got, nearest + 1e-9) << "case " << c << (moved ? " (moved)" : " (turned)") << " ray " << k
                                     << ": a pixel at " << nearest << " m along the ray, memory says " << got;
    }
  }
  // The cases exercised the rule: many cylinders held pixels.
  EXPECT_GT(blocked, checked / 10);
}

// ---- keeping and forgetting -------------------------------------------------------------------

DepthImage patch_at(const StereoGeometry& g, double z_m, int x0, int x1, std::int16_t background) {
  DepthImage d(g.width, g.height, background);
  for (int y = 30; y < 90; ++y) {
    for (int x = x0; x < x1; ++x) d.row(y)[x] = raw_of(g, z_m);
  }
  return d;
}

struct Built {
  DepthImage depth;
  DisparityPyramid pyramid;
  explicit Built(DepthImage d) : depth(std::move(d)) { pyramid.build(depth, 5); }
};

TEST(NearFieldMemory, ForgetsWhatTheFrameSeesAgainKeepsWhatItDoesNot) {
  const StereoGeometry g = rig(160, 120);
  const Built obstacle(patch_at(g, 4.0, 60, 100, DepthImage::kInfinity));
  const Built sky(DepthImage(g.width, g.height, DepthImage::kInfinity));
  const Built invalid(DepthImage(g.width, g.height, DepthImage::kInvalid));
  const Built far(DepthImage(g.width, g.height, raw_of(g, 60.0)));
  const CameraPose here;
  {
    NearFieldMemory m;
    m.update(here, 0.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
    EXPECT_TRUE(m.kept_points_cam().empty());  // nothing from earlier frames yet
    const size_t seen = m.points().size();
    EXPECT_GT(seen, 50u);
    m.update(here, 0.2, far.depth, far.pyramid, g, 0, 0);  // measured farther now: empty
    EXPECT_TRUE(m.kept_points_cam().empty());
    EXPECT_TRUE(m.points().empty());
  }
  {
    // Sky is no measurement of what was there (a bright flat trunk is taken for sky): kept.
    NearFieldMemory m;
    m.update(here, 0.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
    const size_t seen = m.points().size();
    m.update(here, 0.2, sky.depth, sky.pyramid, g, 0, 0);
    EXPECT_EQ(m.kept_points_cam().size(), seen);
  }
  {
    NearFieldMemory m;
    m.update(here, 0.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
    const size_t seen = m.points().size();
    m.update(here, 0.2, invalid.depth, invalid.pyramid, g, 0, 0);  // not observed: kept
    EXPECT_EQ(m.kept_points_cam().size(), seen);
    // The patch's points, in the camera: 4 m deep, about over columns 60–99.
    for (const Eigen::Vector3d& p : m.kept_points_cam()) {
      EXPECT_NEAR(p.z(), 4.0, 0.1);
      const double x = g.pixel_from_point(p).x();
      EXPECT_GT(x, 58.0);
      EXPECT_LT(x, 101.0);
    }
    // A ray through the patch is blocked at about 4 m, one beside it (2 m off at 4 m) is not.
    const Eigen::Vector3d through = g.ray_direction(80, 60);
    EXPECT_NEAR(m.nearest_in_cylinder(through, 0.5, 30.0), 4.0, 0.2);
    const Eigen::Vector3d beside = g.ray_direction(10, 60);
    EXPECT_EQ(m.nearest_in_cylinder(beside, 0.3, 30.0), std::numeric_limits<double>::infinity());
    // τ short of the patch: not blocked.
    EXPECT_EQ(m.nearest_in_cylinder(through, 0.5, 3.0), std::numeric_limits<double>::infinity());
  }
  {
    // The matcher's blind columns do not observe: a patch there is kept although the frame's
    // depth is valid and far everywhere else.
    NearFieldMemory m;
    m.update(here, 0.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
    const size_t seen = m.points().size();
    m.update(here, 0.2, far.depth, far.pyramid, g, 110, 0);
    EXPECT_EQ(m.kept_points_cam().size(), seen);
  }
}

TEST(NearFieldMemory, AgeRangeTimeAndCapacity) {
  const StereoGeometry g = rig(160, 120);
  const Built obstacle(patch_at(g, 4.0, 60, 100, DepthImage::kInfinity));
  const Built invalid(DepthImage(g.width, g.height, DepthImage::kInvalid));
  NearFieldConfig nc;
  nc.max_age_s = 5.0;
  NearFieldMemory m(nc);
  m.update(CameraPose{}, 10.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
  const size_t seen = m.points().size();
  m.update(CameraPose{}, 14.9, invalid.depth, invalid.pyramid, g, 0, 0);
  EXPECT_EQ(m.kept_points_cam().size(), seen);
  m.update(CameraPose{}, 15.1, invalid.depth, invalid.pyramid, g, 0, 0);  // 5.1 s old
  EXPECT_TRUE(m.points().empty());

  // Out of range: the camera moved 7 m back (the patch is then 11 m away, range 10 m).
  m.update(CameraPose{}, 20.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
  m.update(rotated(0.0, Eigen::Vector3d(0, 0, -5.0)), 20.2, invalid.depth, invalid.pyramid, g, 0, 0);
  EXPECT_EQ(m.kept_points_cam().size(), seen);  // 9 m: kept
  m.update(rotated(0.0, Eigen::Vector3d(0, 0, -7.0)), 20.4, invalid.depth, invalid.pyramid, g, 0, 0);
  EXPECT_TRUE(m.points().empty());

  // Time going backwards: everything is forgotten first (the memory cannot age it).
  m.update(CameraPose{}, 30.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
  m.update(CameraPose{}, 29.0, invalid.depth, invalid.pyramid, g, 0, 0);
  EXPECT_TRUE(m.points().empty());

  // Capacity: the points kept from earlier frames stay (no image shows them now); the new frame's
  // nearest fill what is left.
  const Built other(patch_at(g, 6.0, 110, 150, DepthImage::kInvalid));
  NearFieldMemory alone;
  alone.update(CameraPose{}, 0.2, other.depth, other.pyramid, g, 0, 0);
  const size_t fresh = alone.points().size();
  ASSERT_GT(fresh, 20u);
  ASSERT_GT(seen, 10u);
  NearFieldConfig small;
  small.capacity = static_cast<int>(seen) + 10;  // room for the first frame and 10 new points
  NearFieldMemory s(small);
  s.update(CameraPose{}, 0.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
  ASSERT_EQ(s.points().size(), seen);
  s.update(CameraPose{}, 0.2, other.depth, other.pyramid, g, 0, 0);  // the first patch is not re-observed
  EXPECT_EQ(s.points().size(), static_cast<size_t>(small.capacity));
  size_t old = 0;
  for (const RememberedPoint& p : s.points()) old += p.time_s == 0.0 ? 1 : 0;
  EXPECT_EQ(old, seen);
  EXPECT_EQ(s.kept_points_cam().size(), seen);
  EXPECT_EQ(s.points().back().time_s, 0.2);
  // The 10 new ones are the nearest of the new frame's points.
  std::vector<double> all;
  for (const RememberedPoint& p : alone.points()) all.push_back(p.p_world.norm());
  std::sort(all.begin(), all.end());
  for (const RememberedPoint& p : s.points()) {
    if (p.time_s == 0.2) {
      EXPECT_LE(p.p_world.norm(), all[9] + 1e-12);
    }
  }
  // Full of kept points: nothing of the new frame fits, and nothing kept is dropped.
  NearFieldConfig tight;
  tight.capacity = static_cast<int>(seen);
  NearFieldMemory t(tight);
  t.update(CameraPose{}, 0.0, obstacle.depth, obstacle.pyramid, g, 0, 0);
  t.update(CameraPose{}, 0.2, other.depth, other.pyramid, g, 0, 0);
  EXPECT_EQ(t.points().size(), seen);
  EXPECT_EQ(t.kept_points_cam().size(), seen);
}

TEST(NearFieldMemory, ConfigIsValidated) {
  auto bad = [](auto change, const char* field) {
    NearFieldConfig c;
    change(c);
    test::expect_error([&] { c.validate(); }, {field});
  };
  bad([](NearFieldConfig& c) { c.range_m = 0; }, "NearFieldConfig.range_m");
  bad([](NearFieldConfig& c) { c.range_m = std::numeric_limits<double>::infinity(); }, "NearFieldConfig.range_m");
  bad([](NearFieldConfig& c) { c.max_age_s = -1; }, "NearFieldConfig.max_age_s");
  bad([](NearFieldConfig& c) { c.capacity = 0; }, "NearFieldConfig.capacity");
  bad([](NearFieldConfig& c) { c.cell_size_m = 0; }, "NearFieldConfig.cell_size_m");
  AvoiderConfig a;
  a.stages.near_field.capacity = -3;
  test::expect_error([&] { a.validate(); }, {"NearFieldConfig.capacity"});
  CameraPose p;
  p.R_world_cam(0, 0) = 2.0;
  test::expect_error([&] { p.validate("frame.pose"); }, {"frame.pose", "not a rotation"});
  p = CameraPose{};
  p.t_world_cam.x() = std::numeric_limits<double>::quiet_NaN();
  test::expect_error([&] { p.validate("frame.pose"); }, {"frame.pose", "finite"});
}

// The config file's keys: read, written back the same, a bad value named.
TEST(NearFieldMemory, ConfigFileKeys) {
  test::TempDir dir;
  const std::string path = dir.file("near.yaml");
  {
    std::ofstream out(path);
    out << "stages:\n  near_field:\n    enabled: 0\n    range_m: 12.5\n    max_age_s: 4\n    cell_size_m: 0.1\n    "
           "capacity: 500\n";
  }
  FileConfig c;
  read_config(path, c);
  EXPECT_FALSE(c.avoider.stages.near_field.enabled);
  EXPECT_DOUBLE_EQ(c.avoider.stages.near_field.range_m, 12.5);
  EXPECT_DOUBLE_EQ(c.avoider.stages.near_field.max_age_s, 4.0);
  EXPECT_DOUBLE_EQ(c.avoider.stages.near_field.cell_size_m, 0.1);
  EXPECT_EQ(c.avoider.stages.near_field.capacity, 500);
  EXPECT_NE(config_to_yaml(c).find("cell_size_m: 0.1"), std::string::npos);
  const std::string bad = dir.file("bad.yaml");
  {
    std::ofstream out(bad);
    out << "stages:\n  near_field:\n    cell_size_m: -1\n";
  }
  FileConfig e;
  test::expect_error([&] { read_config(bad, e); }, {"cell_size_m"});
}

// ---- the avoider --------------------------------------------------------------------------------

/// Depth of a vertical pole (axis along the camera's y) of radius ρ at (px, pz), ray-cast; the
/// rest is sky.
DepthImage pole_depth(const StereoGeometry& g, double px, double pz, double radius) {
  DepthImage d(g.width, g.height, DepthImage::kInfinity);
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      // The ray (X, ·, 1)·s in the x–z plane against the circle: s²(X² + 1) − 2s(X px + pz) + |c|² − ρ² = 0.
      const double X = (x - g.cx_px) / g.focal_px;
      const double a = X * X + 1, b = X * px + pz, c = px * px + pz * pz - radius * radius;
      const double disc = b * b - a * c;
      if (disc < 0) continue;
      const double s = (b - std::sqrt(disc)) / a;  // the depth Z of the near side
      if (s > 0) d.row(y)[x] = raw_of(g, s);
    }
  }
  return d;
}

// The hover-and-yaw case of the simulator's SGBM collisions, built by hand: a pole 4 m away, 10°
// right of the axis, is seen in frame 1; the vehicle, at rest, then yaws 25° to the left, and
// the pole lies 35° right of the new axis, outside the 64° field of view. The goal lies 15° right:
// its corridor passes 1.37 m from the pole (r = 1.5 m) and looks free in frame 2's depth, which
// sees only sky. With the camera pose the memory blocks it and the avoider keeps to the axis,
// 2.3 m from the pole; without a pose (or in the paper model) it flies toward the pole.
TEST(NearFieldAvoider, APoleTurnedOutOfViewStillBlocks) {
  const StereoGeometry g = rig(160, 120);
  const double pole_r = 0.1;
  const Eigen::Vector3d pole1(4.0 * std::sin(10 * kDeg), 0, 4.0 * std::cos(10 * kDeg));
  Frame f1;
  f1.left = cv::Mat(g.height, g.width, CV_8UC1, cv::Scalar(128));
  f1.depth = pole_depth(g, pole1.x(), pole1.z(), pole_r);
  f1.timestamp_s = 0.0;
  f1.pose = CameraPose{};
  Frame f2 = f1;
  f2.depth = DepthImage(g.width, g.height, DepthImage::kInfinity);
  f2.timestamp_s = 0.2;
  f2.pose = rotated(25 * kDeg);
  f2.goal_direction_cam = Eigen::Vector3d(std::sin(15 * kDeg), 0, std::cos(15 * kDeg));
  // Where the pole is in frame 2's camera: 35° right, outside the image.
  const Eigen::Vector3d pole2 = f2.pose->R_world_cam.transpose() * pole1;
  ASSERT_NEAR(std::atan2(pole2.x(), pole2.z()), 35 * kDeg, 1e-9);
  ASSERT_FALSE(g.contains(g.pixel_from_point(pole2 - Eigen::Vector3d(pole_r, 0, 0)).x(), 60));
  const Eigen::Vector3d goal_u = f2.goal_direction_cam->normalized();
  ASSERT_LT(lateral(pole2, goal_u), 1.5 - pole_r);

  AvoiderConfig c;
  c.stages.sky.enabled = false;
  c.stages.tracker.enabled = false;
  auto fly = [&](const AvoiderConfig& config, bool with_pose) {
    ObstacleAvoider a(g, config);
    Frame first = f1, second = f2;
    if (!with_pose) first.pose.reset(), second.pose.reset();
    (void)a.process(first);
    return a.process(second);
  };
  const Decision remembered = fly(c, true);
  EXPECT_NE(remembered.source, DecisionSource::kGoal);
  EXPECT_GE(remembered.counts.corridors_remembered, 1);
  EXPECT_GT(remembered.counts.remembered_points, 0);
  ASSERT_FALSE(remembered.hover());
  const Eigen::Vector3d chosen = g.ray_direction(remembered.pixel.x(), remembered.pixel.y());
  EXPECT_GT(lateral(pole2, chosen) - pole_r, c.corridor.radius_m);  // the chosen corridor clears it

  const Decision forgotten = fly(c, false);
  EXPECT_EQ(forgotten.source, DecisionSource::kGoal);  // the hazard the memory removes
  EXPECT_EQ(forgotten.counts.remembered_points, 0);
  AvoiderConfig off = c;
  off.stages.near_field.enabled = false;
  EXPECT_EQ(fly(off, true).source, DecisionSource::kGoal);
  AvoiderConfig paper = c;
  paper.corridor.model = CorridorModel::kPaper;
  EXPECT_EQ(fly(paper, true).counts.remembered_points, 0);

  // reset() forgets the memory too.
  ObstacleAvoider a(g, c);
  (void)a.process(f1);
  a.reset();
  EXPECT_EQ(a.process(f2).source, DecisionSource::kGoal);

  // A frame whose pose is not a rotation is refused.
  Frame broken = f2;
  broken.pose->R_world_cam *= 2.0;
  test::expect_error([&] { (void)a.process(broken); }, {"frame.pose", "not a rotation"});
}

}  // namespace
