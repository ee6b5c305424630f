// Tests of camera.hpp: StereoGeometry (eq. 1, 3, 9, scaling, from_fov, validate) and the
// Middlebury calibration reader.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include <Eigen/Core>

#include <Eigen/LU>

#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::Error;
using depthavoid::StereoGeometry;
namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;
double deg(double d) { return d * kPi / 180.0; }

using depthavoid::test::error_message;
using depthavoid::test::expect_error;

using depthavoid::test::TempDir;

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// A random plausible geometry (doffs 0 or not).
StereoGeometry random_geometry(std::mt19937_64& gen, bool with_doffs) {
  std::uniform_real_distribution<double> focal(100.0, 2000.0), base(0.05, 1.0), doffs(-50.0, 150.0);
  std::uniform_int_distribution<int> size(16, 2000);
  StereoGeometry g;
  g.width = size(gen);
  g.height = size(gen);
  g.focal_px = focal(gen);
  std::uniform_real_distribution<double> cx(0.0, g.width - 1.0), cy(0.0, g.height - 1.0);
  g.cx_px = cx(gen);
  g.cy_px = cy(gen);
  g.baseline_m = base(gen);
  g.doffs_px = with_doffs ? doffs(gen) : 0.0;
  g.validate();
  return g;
}

const std::string kMiddleburyCalib =
    "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\n"
    "cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]\n"
    "doffs=32.778\n"
    "baseline=193.001\n"
    "width=741\n"
    "height=497\n"
    "ndisp=70\n";

std::string replace_line(const std::string& text, const std::string& key, const std::string& line) {
  std::string out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    const std::string current = text.substr(start, end - start);
    if (current.rfind(key + "=", 0) == 0) {
      if (!line.empty()) out += line + "\n";
    } else {
      out += current + "\n";
    }
    start = end == std::string::npos ? text.size() : end + 1;
  }
  return out;
}

// ---- round trips -------------------------------------------------------------------------------

TEST(StereoGeometry, PixelPointPixelRoundTrip) {
  auto gen = depthavoid::test::rng(101);
  const int n = depthavoid::test::case_count(2000);
  for (int i = 0; i < n; ++i) {
    const StereoGeometry g = random_geometry(gen, i % 2 == 1);
    std::uniform_real_distribution<double> px(-0.5, g.width - 0.5), py(-0.5, g.height - 0.5), z(0.1, 500.0);
    const double x = px(gen), y = py(gen), depth = z(gen);
    const Eigen::Vector3d p = g.point_from_pixel(x, y, depth);
    EXPECT_DOUBLE_EQ(p.z(), depth);
    const Eigen::Vector2d back = g.pixel_from_point(p);
    EXPECT_NEAR(back.x(), x, 1e-9 * (1.0 + std::abs(x)));
    EXPECT_NEAR(back.y(), y, 1e-9 * (1.0 + std::abs(y)));
    EXPECT_TRUE(g.contains(back.x(), back.y()));
    // The ray direction is the unit vector towards the point.
    const Eigen::Vector3d dir = g.ray_direction(x, y);
    EXPECT_NEAR(dir.norm(), 1.0, 1e-12);
    EXPECT_NEAR((dir - p.normalized()).norm(), 0.0, 1e-12);
  }
}

TEST(StereoGeometry, PointPixelPointRoundTrip) {
  auto gen = depthavoid::test::rng(102);
  const int n = depthavoid::test::case_count(2000);
  for (int i = 0; i < n; ++i) {
    const StereoGeometry g = random_geometry(gen, i % 2 == 0);
    std::uniform_real_distribution<double> xy(-50.0, 50.0), z(0.5, 300.0);
    const Eigen::Vector3d p(xy(gen), xy(gen), z(gen));
    const Eigen::Vector2d pix = g.pixel_from_point(p);
    const Eigen::Vector3d back = g.point_from_pixel(pix.x(), pix.y(), p.z());
    EXPECT_NEAR((back - p).norm(), 0.0, 1e-9 * p.norm());
  }
}

TEST(StereoGeometry, PointFromPixelIsEquation9) {
  auto gen = depthavoid::test::rng(103);
  const int n = depthavoid::test::case_count(500);
  for (int i = 0; i < n; ++i) {
    const StereoGeometry g = random_geometry(gen, true);
    std::uniform_real_distribution<double> px(0.0, g.width - 1.0), py(0.0, g.height - 1.0), z(0.1, 100.0);
    const double x = px(gen), y = py(gen), depth = z(gen);
    const Eigen::Vector3d p = g.point_from_pixel(x, y, depth);
    // X = Z (x - x0) / f, Y = Z (y - y0) / f (paper eq. 9).
    EXPECT_NEAR(p.x(), depth * (x - g.cx_px) / g.focal_px, 1e-12 * (1.0 + depth));
    EXPECT_NEAR(p.y(), depth * (y - g.cy_px) / g.focal_px, 1e-12 * (1.0 + depth));
    EXPECT_EQ(p.z(), depth);
  }
  // A hand-computed case: f = 500, principal point (320, 240), pixel (420, 140) at Z = 10 m.
  StereoGeometry g;
  g.focal_px = 500;
  g.cx_px = 320;
  g.cy_px = 240;
  g.baseline_m = 0.3;
  g.width = 640;
  g.height = 480;
  const Eigen::Vector3d p = g.point_from_pixel(420, 140, 10);
  EXPECT_DOUBLE_EQ(p.x(), 2.0);
  EXPECT_DOUBLE_EQ(p.y(), -2.0);
  EXPECT_DOUBLE_EQ(p.z(), 10.0);
  // Principal point lies on the optical axis.
  EXPECT_NEAR((g.ray_direction(320, 240) - Eigen::Vector3d(0, 0, 1)).norm(), 0.0, 1e-15);
}

TEST(StereoGeometry, DisparityDepthDisparityRoundTrip) {
  auto gen = depthavoid::test::rng(104);
  const int n = depthavoid::test::case_count(2000);
  for (int i = 0; i < n; ++i) {
    const bool with_doffs = i % 2 == 1;
    const StereoGeometry g = random_geometry(gen, with_doffs);
    // Disparities with δ + doffs > 0 (in front of the camera).
    std::uniform_real_distribution<double> disparity(std::max(0.0, -g.doffs_px) + 0.01, 2047.0);
    const double delta = disparity(gen);
    const double depth = g.depth_from_disparity(delta);
    ASSERT_TRUE(std::isfinite(depth));
    ASSERT_GT(depth, 0.0);
    EXPECT_NEAR(depth, g.baseline_m * g.focal_px / (delta + g.doffs_px), 1e-12 * depth);
    EXPECT_NEAR(g.disparity_from_depth(depth), delta, 1e-9 * (1.0 + delta));
    // And the other way round, from depth.
    std::uniform_real_distribution<double> z(0.2, 1000.0);
    const double z0 = z(gen);
    const double d0 = g.disparity_from_depth(z0);
    if (d0 + g.doffs_px > 0) {
      EXPECT_NEAR(g.depth_from_disparity(d0), z0, 1e-9 * z0);
    }
  }
}

TEST(StereoGeometry, DisparityAtOrBeyondInfinity) {
  StereoGeometry g = StereoGeometry::from_fov(640, 480, deg(64), 0.30);
  EXPECT_EQ(g.depth_from_disparity(0.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(g.depth_from_disparity(-1.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(g.disparity_from_depth(std::numeric_limits<double>::infinity()), 0.0);
  g.doffs_px = 10.0;
  EXPECT_EQ(g.depth_from_disparity(-10.0), std::numeric_limits<double>::infinity());
  EXPECT_DOUBLE_EQ(g.depth_from_disparity(0.0), g.bf() / 10.0);
  EXPECT_EQ(g.disparity_from_depth(std::numeric_limits<double>::infinity()), -10.0);
  EXPECT_DOUBLE_EQ(g.bf(), g.baseline_m * g.focal_px);
}

// ---- from_fov ----------------------------------------------------------------------------------

TEST(StereoGeometry, PaperRigFromFov) {
  const StereoGeometry g = StereoGeometry::from_fov(640, 480, deg(64), 0.30);
  EXPECT_NEAR(g.focal_px, 512.0, 1.0);
  EXPECT_NEAR(g.focal_px, 320.0 / std::tan(deg(32)), 1e-9);
  EXPECT_DOUBLE_EQ(g.cx_px, 319.5);
  EXPECT_DOUBLE_EQ(g.cy_px, 239.5);
  EXPECT_DOUBLE_EQ(g.baseline_m, 0.30);
  EXPECT_EQ(g.doffs_px, 0.0);
  EXPECT_EQ(g.width, 640);
  EXPECT_EQ(g.height, 480);
  // The outer edges of the image (pixel borders at -0.5 and w - 0.5) span the field of view.
  const Eigen::Vector3d left = g.ray_direction(-0.5, g.cy_px);
  const Eigen::Vector3d right = g.ray_direction(639.5, g.cy_px);
  EXPECT_NEAR(std::acos(left.dot(right)), deg(64), 1e-9);
  // The vertical field of view of the same camera is about the paper's 50 degrees.
  const Eigen::Vector3d top = g.ray_direction(g.cx_px, -0.5);
  const Eigen::Vector3d bottom = g.ray_direction(g.cx_px, 479.5);
  EXPECT_NEAR(std::acos(top.dot(bottom)) * 180.0 / kPi, 50.0, 1.0);
}

TEST(StereoGeometry, FromFovRejectsBadArguments) {
  expect_error([] { StereoGeometry::from_fov(0, 480, deg(64), 0.3); }, {"width"});
  expect_error([] { StereoGeometry::from_fov(640, -1, deg(64), 0.3); }, {"height"});
  expect_error([] { StereoGeometry::from_fov(640, 480, 0.0, 0.3); }, {"hfov_rad"});
  expect_error([] { StereoGeometry::from_fov(640, 480, deg(180), 0.3); }, {"hfov_rad"});
  expect_error([] { StereoGeometry::from_fov(640, 480, std::nan(""), 0.3); }, {"hfov_rad"});
  expect_error([] { StereoGeometry::from_fov(640, 480, deg(64), 0.0); }, {"baseline_m"});
  expect_error([] { StereoGeometry::from_fov(640, 480, deg(64), -0.3); }, {"baseline_m"});
}

// ---- scaled ------------------------------------------------------------------------------------

TEST(StereoGeometry, ScaledKeepsEveryPixelsRay) {
  auto gen = depthavoid::test::rng(105);
  const StereoGeometry paper = StereoGeometry::from_fov(640, 480, deg(64), 0.30);
  StereoGeometry off_centre = paper;  // principal point away from the centre, with doffs
  off_centre.cx_px = 301.25;
  off_centre.cy_px = 250.75;
  off_centre.doffs_px = 12.0;
  for (const StereoGeometry& g : {paper, off_centre}) {
    for (const int divisor : {2, 4}) {
      const double s = 1.0 / divisor;
      const StereoGeometry h = g.scaled(g.width / divisor, g.height / divisor);
      EXPECT_EQ(h.width, g.width / divisor);
      EXPECT_EQ(h.height, g.height / divisor);
      EXPECT_DOUBLE_EQ(h.focal_px, g.focal_px * s);
      EXPECT_DOUBLE_EQ(h.baseline_m, g.baseline_m);
      EXPECT_DOUBLE_EQ(h.doffs_px, g.doffs_px * s);
      // Centred principal point stays centred.
      if (g.cx_px == 319.5) {
        EXPECT_DOUBLE_EQ(h.cx_px, 0.5 * (h.width - 1));
        EXPECT_DOUBLE_EQ(h.cy_px, 0.5 * (h.height - 1));
      }
      std::uniform_real_distribution<double> px(-0.5, g.width - 0.5), py(-0.5, g.height - 0.5), disparity(1.0, 200.0);
      const int n = depthavoid::test::case_count(500);
      for (int i = 0; i < n; ++i) {
        const double x = px(gen), y = py(gen);
        const double xs = (x + 0.5) * s - 0.5, ys = (y + 0.5) * s - 0.5;
        const Eigen::Vector3d a = g.ray_direction(x, y), b = h.ray_direction(xs, ys);
        EXPECT_NEAR((a - b).norm(), 0.0, 1e-12) << "pixel (" << x << ", " << y << ") / " << divisor;
        EXPECT_TRUE(h.contains(xs, ys));
        // A disparity scales with the image; the depth it means does not change.
        const double delta = disparity(gen);
        EXPECT_NEAR(h.depth_from_disparity(delta * s), g.depth_from_disparity(delta),
                    1e-9 * g.depth_from_disparity(delta));
      }
      // Pixel corners map to pixel corners: the image border is kept.
      EXPECT_DOUBLE_EQ((-0.5 + 0.5) * s - 0.5, -0.5);
      EXPECT_NEAR(((g.width - 0.5) + 0.5) * s - 0.5, h.width - 0.5, 1e-12);
    }
  }
  // Scaling up and back down is the identity.
  const StereoGeometry up = paper.scaled(1280, 960).scaled(640, 480);
  EXPECT_NEAR(up.focal_px, paper.focal_px, 1e-9);
  EXPECT_NEAR(up.cx_px, paper.cx_px, 1e-9);
  EXPECT_NEAR(up.cy_px, paper.cy_px, 1e-9);
  expect_error([&] { (void)paper.scaled(0, 240); }, {"new_width"});
  expect_error([&] { (void)paper.scaled(320, 0); }, {"new_height"});
}

// ---- validate ----------------------------------------------------------------------------------

TEST(StereoGeometry, ValidateRejectsBadFieldsNamingThem) {
  const StereoGeometry good = StereoGeometry::from_fov(640, 480, deg(64), 0.30);
  EXPECT_NO_THROW(good.validate());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    const char* field;
    std::function<void(StereoGeometry&)> spoil;
  };
  const Case cases[] = {
      {"focal_px", [](StereoGeometry& g) { g.focal_px = 0; }},
      {"focal_px", [](StereoGeometry& g) { g.focal_px = -512; }},
      {"focal_px", [&](StereoGeometry& g) { g.focal_px = nan; }},
      {"focal_px", [&](StereoGeometry& g) { g.focal_px = inf; }},
      {"baseline_m", [](StereoGeometry& g) { g.baseline_m = 0; }},
      {"baseline_m", [](StereoGeometry& g) { g.baseline_m = -0.3; }},
      {"baseline_m", [&](StereoGeometry& g) { g.baseline_m = nan; }},
      {"cx_px", [&](StereoGeometry& g) { g.cx_px = nan; }},
      {"cy_px", [&](StereoGeometry& g) { g.cy_px = nan; }},
      {"doffs_px", [&](StereoGeometry& g) { g.doffs_px = nan; }},
      {"doffs_px", [&](StereoGeometry& g) { g.doffs_px = -inf; }},
      {"width", [](StereoGeometry& g) { g.width = 0; }},
      {"width", [](StereoGeometry& g) { g.width = -640; }},
      {"height", [](StereoGeometry& g) { g.height = 0; }},
  };
  for (const Case& c : cases) {
    StereoGeometry g = good;
    c.spoil(g);
    SCOPED_TRACE(c.field);
    expect_error([&] { g.validate(); }, {std::string("StereoGeometry.") + c.field});
  }
  // A default-constructed geometry is not valid.
  expect_error([] { StereoGeometry().validate(); }, {"focal_px"});
  // Conversions that need a valid geometry check it.
  StereoGeometry bad = good;
  bad.baseline_m = 0;
  expect_error([&] { (void)bad.scaled(320, 240); }, {"baseline_m"});
}

// ---- Middlebury calibration --------------------------------------------------------------------

TEST(MiddleburyCalibration, BundledMotorcycle) {
  const StereoGeometry g =
      depthavoid::read_middlebury_calibration(depthavoid::test::data_path("middlebury2014-motorcycle/calib.txt"));
  EXPECT_DOUBLE_EQ(g.focal_px, 999.421);
  EXPECT_DOUBLE_EQ(g.cx_px, 294.182);
  EXPECT_DOUBLE_EQ(g.cy_px, 252.932);
  EXPECT_NEAR(g.baseline_m, 0.193001, 1e-12);
  EXPECT_DOUBLE_EQ(g.doffs_px, 32.778);
  EXPECT_EQ(g.width, 741);
  EXPECT_EQ(g.height, 497);
  // The dataset's formula: Z [mm] = baseline [mm] * f / (d + doffs).
  for (const double d : {0.0, 7.0, 10.5, 30.0, 47.25, 65.0, 70.0, 250.0}) {
    const double z_dataset = 193.001 * 999.421 / (d + 32.778) / 1000.0;
    EXPECT_NEAR(g.depth_from_disparity(d), z_dataset, 1e-12 * z_dataset) << "d = " << d;
    EXPECT_NEAR(g.disparity_from_depth(z_dataset), d, 1e-9) << "d = " << d;
  }
  // Agrees with the matching bundled ground truth's size.
  const cv::Mat left = depthavoid::test::read_image("middlebury2014-motorcycle/left.png");
  EXPECT_EQ(left.cols, g.width);
  EXPECT_EQ(left.rows, g.height);
}

TEST(MiddleburyCalibration, ReadsAWrittenFile) {
  TempDir dir;
  const std::string path = dir.file("calib.txt");
  write_text(path,
             "cam0=[700.5 0 300.25; 0 700.5 200.75; 0 0 1]\ncam1=[700.5 0 310; 0 700.5 "
             "200.75; 0 0 1]\ndoffs=9.75\nbaseline=120\nwidth=640\nheight=400\n");
  const StereoGeometry g = depthavoid::read_middlebury_calibration(path);
  EXPECT_DOUBLE_EQ(g.focal_px, 700.5);
  EXPECT_DOUBLE_EQ(g.cx_px, 300.25);
  EXPECT_DOUBLE_EQ(g.cy_px, 200.75);
  EXPECT_DOUBLE_EQ(g.baseline_m, 0.12);
  EXPECT_DOUBLE_EQ(g.doffs_px, 9.75);
  EXPECT_EQ(g.width, 640);
  EXPECT_EQ(g.height, 400);
  // A file with Windows line ends reads the same.
  std::string crlf;
  for (const char c : kMiddleburyCalib) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  write_text(path, crlf);
  const StereoGeometry w = depthavoid::read_middlebury_calibration(path);
  EXPECT_DOUBLE_EQ(w.focal_px, 999.421);
  EXPECT_DOUBLE_EQ(w.baseline_m, 0.193001);
  EXPECT_DOUBLE_EQ(w.doffs_px, 32.778);
  EXPECT_EQ(w.width, 741);
  EXPECT_EQ(w.height, 497);
  // The original text round-trips too.
  write_text(path, kMiddleburyCalib);
  EXPECT_DOUBLE_EQ(depthavoid::read_middlebury_calibration(path).focal_px, 999.421);
}

TEST(MiddleburyCalibration, BadFilesThrowNamingTheProblem) {
  TempDir dir;
  const std::string path = dir.file("calib.txt");
  // A missing file: the message names the path.
  const std::string missing = dir.file("no_such_calib.txt");
  expect_error([&] { depthavoid::read_middlebury_calibration(missing); }, {missing});

  // Each required field missing.
  for (const char* field : {"cam0", "doffs", "baseline", "width", "height"}) {
    SCOPED_TRACE(field);
    write_text(path, replace_line(kMiddleburyCalib, field, ""));
    expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {std::string("'") + field + "'", path});
  }
  // Each number field not a number.
  for (const char* field : {"doffs", "baseline", "width", "height"}) {
    SCOPED_TRACE(field);
    write_text(path, replace_line(kMiddleburyCalib, field, std::string(field) + "=abc"));
    expect_error([&] { depthavoid::read_middlebury_calibration(path); },
                 {std::string("'") + field + "'", "not a number"});
    write_text(path, replace_line(kMiddleburyCalib, field, std::string(field) + "="));
    expect_error([&] { depthavoid::read_middlebury_calibration(path); },
                 {std::string("'") + field + "'", "not a number"});
  }
  // A cam0 that is not a 3x3 matrix.
  write_text(path, replace_line(kMiddleburyCalib, "cam0", "cam0=[999.421 0 294.182; 0 x 1]"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"cam0"});
  write_text(path, replace_line(kMiddleburyCalib, "cam0", "cam0=[999.421 0 294.182]"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"cam0"});
  // Values that parse but make no camera: validate() names the field.
  write_text(path, replace_line(kMiddleburyCalib, "baseline", "baseline=0"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"baseline_m"});
  write_text(path, replace_line(kMiddleburyCalib, "baseline", "baseline=-193"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"baseline_m"});
  write_text(path, replace_line(kMiddleburyCalib, "width", "width=0"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"width"});
  write_text(path, replace_line(kMiddleburyCalib, "cam0", "cam0=[0 0 294.182; 0 0 252.932; 0 0 1]"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"focal_px"});
  write_text(path, replace_line(kMiddleburyCalib, "doffs", "doffs=nan"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"doffs"});
  // Trailing garbage after a number is not a number either.
  write_text(path, replace_line(kMiddleburyCalib, "doffs", "doffs=32.778abc"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"'doffs'", "not a number"});
  write_text(path, replace_line(kMiddleburyCalib, "baseline", "baseline=193.001 mm"));
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"'baseline'", "not a number"});
  // Image sizes must be whole numbers in range (no undefined float -> int conversion).
  for (const char* bad : {"nan", "inf", "1e20", "640.5", "-3", "40000"}) {
    SCOPED_TRACE(bad);
    write_text(path, replace_line(kMiddleburyCalib, "width", std::string("width=") + bad));
    expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"width"});
    write_text(path, replace_line(kMiddleburyCalib, "height", std::string("height=") + bad));
    expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"height"});
  }
  // An empty file: the first field is missing.
  write_text(path, "");
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"cam0"});
}

// The ready mountings: a point straight ahead of the camera is ahead of the vehicle, the camera's
// right is FRD's +y and FLU's −y, its down FRD's +z and FLU's −z; pitched up by 10° the optical
// axis rises by 10°; the result is a rotation, and an avoider configured with it puts the target
// in the flight stack's frame.
TEST(CameraMount, FrdAndFluAxes) {
  using depthavoid::CameraMount;
  const Eigen::Vector3d ahead(0, 0, 30), right(1, 0, 0), down(0, 1, 0);
  const CameraMount frd = CameraMount::forward_looking_frd(), flu = CameraMount::forward_looking_flu();
  EXPECT_LT((frd.R_vehicle_cam * ahead - Eigen::Vector3d(30, 0, 0)).norm(), 1e-12);
  EXPECT_LT((frd.R_vehicle_cam * right - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
  EXPECT_LT((frd.R_vehicle_cam * down - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
  EXPECT_LT((flu.R_vehicle_cam * ahead - Eigen::Vector3d(30, 0, 0)).norm(), 1e-12);
  EXPECT_LT((flu.R_vehicle_cam * right - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((flu.R_vehicle_cam * down - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  const double c = std::cos(10 * M_PI / 180), s = std::sin(10 * M_PI / 180);
  const CameraMount frd_up = CameraMount::forward_looking_frd(10.0), flu_up = CameraMount::forward_looking_flu(10.0);
  EXPECT_LT((frd_up.R_vehicle_cam * Eigen::Vector3d(0, 0, 1) - Eigen::Vector3d(c, 0, -s)).norm(), 1e-12);
  EXPECT_LT((flu_up.R_vehicle_cam * Eigen::Vector3d(0, 0, 1) - Eigen::Vector3d(c, 0, s)).norm(), 1e-12);
  for (const CameraMount& m : {frd, flu, frd_up, flu_up}) {
    EXPECT_LT((m.R_vehicle_cam.transpose() * m.R_vehicle_cam - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(m.R_vehicle_cam.determinant(), 1.0, 1e-12);
  }
  depthavoid::AvoiderConfig config;
  config.mount = CameraMount::forward_looking_frd(0.0, Eigen::Vector3d(0.2, 0, 0.05));
  EXPECT_NO_THROW(config.validate());
  EXPECT_LT((config.mount.R_vehicle_cam * ahead + config.mount.t_vehicle_cam - Eigen::Vector3d(30.2, 0, 0.05)).norm(),
            1e-12);
}

}  // namespace
