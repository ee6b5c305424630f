// Calibration readers (calibration.hpp): the bundled Middlebury calib.txt, an OpenCV stereo
// calibration written here with cv::FileStorage (checked against points projected through the raw
// cameras), the project's own geometry YAML, and load_calibration's format detection and errors.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/stereo/calibration.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using depthavoid::Calibration;
using depthavoid::Error;
using depthavoid::StereoGeometry;

// A fresh directory under the system temp dir, removed with everything in it at the end.
using depthavoid::test::TempDir;

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

// Runs `f`, which must throw depthavoid::Error with every one of `needles` in its message.
void expect_error(const std::function<void()>& f, const std::vector<std::string>& needles) {
  try {
    f();
    ADD_FAILURE() << "no depthavoid::Error thrown";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("depthavoid: ", 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "message spans lines: " << what;
    for (const std::string& n : needles) EXPECT_NE(what.find(n), std::string::npos) << "'" << n << "' not in: " << what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a depthavoid::Error: " << e.what();
  }
}

// ---- Middlebury --------------------------------------------------------------------------------

const std::string kMotorcycleCalib = depthavoid::test::data_path("middlebury2014-motorcycle/calib.txt");

TEST(MiddleburyCalibrationFile, ReaderGivesTheFileValues) {
  const StereoGeometry g = depthavoid::read_middlebury_calibration(kMotorcycleCalib);
  EXPECT_DOUBLE_EQ(g.focal_px, 999.421);
  EXPECT_DOUBLE_EQ(g.cx_px, 294.182);
  EXPECT_DOUBLE_EQ(g.cy_px, 252.932);
  EXPECT_DOUBLE_EQ(g.baseline_m, 0.193001);  // 193.001 mm
  EXPECT_DOUBLE_EQ(g.doffs_px, 32.778);
  EXPECT_EQ(g.width, 741);
  EXPECT_EQ(g.height, 497);
}

TEST(MiddleburyCalibrationFile, LoadCalibrationDetectsIt) {
  const StereoGeometry expected = depthavoid::read_middlebury_calibration(kMotorcycleCalib);
  for (const cv::Size size : {cv::Size(), cv::Size(741, 497)}) {
    const Calibration c = depthavoid::load_calibration(kMotorcycleCalib, size);
    EXPECT_EQ(c.format, "middlebury");
    EXPECT_FALSE(c.rectifier.has_value()) << "a Middlebury pair is already rectified";
    EXPECT_DOUBLE_EQ(c.geometry.focal_px, expected.focal_px);
    EXPECT_DOUBLE_EQ(c.geometry.cx_px, expected.cx_px);
    EXPECT_DOUBLE_EQ(c.geometry.cy_px, expected.cy_px);
    EXPECT_DOUBLE_EQ(c.geometry.baseline_m, expected.baseline_m);
    EXPECT_DOUBLE_EQ(c.geometry.doffs_px, expected.doffs_px);
    EXPECT_EQ(c.geometry.width, 741);
    EXPECT_EQ(c.geometry.height, 497);
  }
}

TEST(MiddleburyCalibrationFile, ImageSizeMismatchIsAnError) {
  expect_error(
      [] {
        depthavoid::load_calibration(kMotorcycleCalib, {740, 497});
      },
      {"calibration", kMotorcycleCalib, "741x497", "740x497"});
  expect_error([] { depthavoid::load_calibration(kMotorcycleCalib, {370, 248}); }, {"741x497", "370x248"});
}

TEST(MiddleburyCalibrationFile, MissingAndBrokenFieldsAreErrors) {
  TempDir dir;
  const std::string path = dir.file("calib.txt");
  write_text(path, "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\ndoffs=32.778\nwidth=741\nheight=497\n");
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {path, "'baseline'"});
  expect_error([&] { depthavoid::load_calibration(path); }, {"'baseline'"});
  write_text(path,
             "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\ndoffs=32.778\nbaseline=19x\n"
             "width=741\nheight=497\n");
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"'baseline'", "not a number"});
  write_text(path, "cam0=[999.421 0 294.182; 0 999.421]\ndoffs=32.778\nbaseline=193\nwidth=741\nheight=497\n");
  expect_error([&] { depthavoid::read_middlebury_calibration(path); }, {"cam0"});
}

// ---- OpenCV stereo calibration -----------------------------------------------------------------

// Two cameras as cv::stereoCalibrate describes them: X2 = R·X1 + T (camera 1 = left).
struct Rig {
  cv::Mat M1, D1, M2, D2, R, T;
  cv::Size size{640, 480};
};

Rig make_rig(bool distortion) {
  Rig rig;
  rig.M1 = (cv::Mat_<double>(3, 3) << 500, 0, 320, 0, 500, 240, 0, 0, 1);
  rig.M2 = rig.M1.clone();
  rig.D1 = cv::Mat::zeros(1, 5, CV_64F);
  rig.D2 = cv::Mat::zeros(1, 5, CV_64F);
  if (distortion) {
    rig.D1 = (cv::Mat_<double>(1, 5) << -0.06, 0.015, 0.0008, -0.0005, 0.0);
    rig.D2 = (cv::Mat_<double>(1, 5) << -0.05, 0.012, -0.0006, 0.0004, 0.0);
  }
  cv::Rodrigues(cv::Vec3d(0.01, -0.015, 0.005), rig.R);  // a slightly turned right camera
  rig.T = (cv::Mat_<double>(3, 1) << -0.12, 0.0, 0.0);   // 0.12 m to the right of the left camera
  return rig;
}

enum class SizeKeys { kImageWidth, kWidth, kImageSize, kNone };

void write_rig(const std::string& path, const Rig& rig, SizeKeys keys = SizeKeys::kImageWidth,
               const std::string& omit = "") {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  ASSERT_TRUE(fs.isOpened()) << path;
  const std::pair<const char*, const cv::Mat*> fields[] = {{"M1", &rig.M1}, {"D1", &rig.D1}, {"M2", &rig.M2},
                                                           {"D2", &rig.D2}, {"R", &rig.R},   {"T", &rig.T}};
  for (const auto& [name, m] : fields) {
    if (omit != name) fs << name << *m;
  }
  switch (keys) {
    case SizeKeys::kImageWidth: fs << "image_width" << rig.size.width << "image_height" << rig.size.height; break;
    case SizeKeys::kWidth: fs << "width" << rig.size.width << "height" << rig.size.height; break;
    case SizeKeys::kImageSize: fs << "imageSize" << std::vector<int>{rig.size.width, rig.size.height}; break;
    case SizeKeys::kNone: break;
  }
}

// The rig written as YAML and as XML in `dir`: the two paths.
std::vector<std::string> write_rig_files(const TempDir& dir, const Rig& rig) {
  const std::vector<std::string> paths = {dir.file("stereo.yaml"), dir.file("stereo.xml")};
  for (const std::string& path : paths) write_rig(path, rig);
  return paths;
}

double bilinear(const cv::Mat& m, double x, double y) {
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, m.cols - 2);
  const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, m.rows - 2);
  const double ax = x - x0, ay = y - y0;
  const auto v = [&](int dx, int dy) { return static_cast<double>(m.at<float>(y0 + dy, x0 + dx)); };
  return (1 - ay) * ((1 - ax) * v(0, 0) + ax * v(1, 0)) + ay * ((1 - ax) * v(0, 1) + ax * v(1, 1));
}

// The rectified pixel whose map entry is the raw pixel `raw`: the map inverted by a search for
// the nearest entry, then Newton steps on the bilinearly interpolated map.
cv::Point2d rectified_of_raw(const cv::Mat& map_x, const cv::Mat& map_y, cv::Point2d raw) {
  double best = std::numeric_limits<double>::infinity();
  cv::Point2d p;
  for (int y = 0; y < map_x.rows; ++y) {
    for (int x = 0; x < map_x.cols; ++x) {
      const double dx = map_x.at<float>(y, x) - raw.x, dy = map_y.at<float>(y, x) - raw.y;
      if (dx * dx + dy * dy < best) {
        best = dx * dx + dy * dy;
        p = {static_cast<double>(x), static_cast<double>(y)};
      }
    }
  }
  for (int it = 0; it < 30; ++it) {
    const double fx = bilinear(map_x, p.x, p.y) - raw.x, fy = bilinear(map_y, p.x, p.y) - raw.y;
    if (std::hypot(fx, fy) < 1e-7) break;
    const double h = 0.25;
    const double a = (bilinear(map_x, p.x + h, p.y) - bilinear(map_x, p.x - h, p.y)) / (2 * h);
    const double b = (bilinear(map_x, p.x, p.y + h) - bilinear(map_x, p.x, p.y - h)) / (2 * h);
    const double c = (bilinear(map_y, p.x + h, p.y) - bilinear(map_y, p.x - h, p.y)) / (2 * h);
    const double d = (bilinear(map_y, p.x, p.y + h) - bilinear(map_y, p.x, p.y - h)) / (2 * h);
    const double det = a * d - b * c;
    p.x -= (d * fx - b * fy) / det;
    p.y -= (-c * fx + a * fy) / det;
  }
  return p;
}

TEST(OpenCvStereoCalibration, GeometryAndMaps) {
  TempDir dir;
  const Rig rig = make_rig(false);
  for (const std::string& path : write_rig_files(dir, rig)) {
    SCOPED_TRACE(path);
    for (const Calibration& c : {depthavoid::read_opencv_stereo_calibration(path), depthavoid::load_calibration(path),
                                 depthavoid::load_calibration(path, rig.size)}) {
      EXPECT_EQ(c.format, "opencv-stereo");
      EXPECT_NEAR(c.geometry.baseline_m, cv::norm(rig.T), 1e-9);
      EXPECT_NEAR(c.geometry.doffs_px, 0.0, 1e-9) << "CALIB_ZERO_DISPARITY";
      EXPECT_EQ(c.geometry.width, 640);
      EXPECT_EQ(c.geometry.height, 480);
      EXPECT_GT(c.geometry.focal_px, 400.0);
      EXPECT_LT(c.geometry.focal_px, 700.0);
      EXPECT_NEAR(c.geometry.cx_px, 320.0, 40.0);
      EXPECT_NEAR(c.geometry.cy_px, 240.0, 40.0);
      ASSERT_TRUE(c.rectifier.has_value());
      for (const cv::Mat* m :
           {&c.rectifier->left_map_x, &c.rectifier->left_map_y, &c.rectifier->right_map_x, &c.rectifier->right_map_y}) {
        EXPECT_EQ(m->size(), rig.size);
        EXPECT_EQ(m->type(), CV_32FC1);
      }
    }
  }
}

// The io part's reader gives the file's matrices as they are, unrectified; the stereo part's
// calibration is rectify_rig of them.
TEST(OpenCvStereoCalibration, ParametersAreTheFilesMatrices) {
  TempDir dir;
  const Rig rig = make_rig(true);
  const auto same = [](const cv::Mat& a, const cv::Mat& b) {
    return a.type() == CV_64FC1 && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0.0;
  };
  for (const std::string& path : write_rig_files(dir, rig)) {
    SCOPED_TRACE(path);
    const depthavoid::OpenCvStereoParameters p =
        depthavoid::read_opencv_stereo_parameters(path, {}, depthavoid::LengthUnit::kMillimetre);
    EXPECT_TRUE(same(p.M1, rig.M1) && same(p.M2, rig.M2) && same(p.R, rig.R) && same(p.T, rig.T));
    EXPECT_TRUE(same(p.D1, rig.D1) && same(p.D2, rig.D2));
    EXPECT_EQ(p.image_size, rig.size);
    EXPECT_EQ(p.translation_unit, depthavoid::LengthUnit::kMillimetre);
    EXPECT_EQ(p.metres_per_t_unit(), 1e-3);
    EXPECT_EQ(depthavoid::read_opencv_stereo_parameters(path).metres_per_t_unit(), 1.0);

    const Calibration c = depthavoid::read_opencv_stereo_calibration(path, {}, 0.5);
    const depthavoid::RectifiedRig r =
        depthavoid::rectify_rig(p.M1, p.D1, p.M2, p.D2, p.R, p.T, p.image_size, 0.5, 1.0, "rig");
    EXPECT_EQ(c.geometry.focal_px, r.geometry.focal_px);
    EXPECT_EQ(c.geometry.baseline_m, r.geometry.baseline_m);
    EXPECT_EQ(c.geometry.cx_px, r.geometry.cx_px);
    ASSERT_TRUE(c.rectifier.has_value());
    EXPECT_EQ(cv::norm(c.rectifier->right_map_x, r.rectifier.right_map_x, cv::NORM_INF), 0.0);
  }
  const std::string no_size = dir.file("no_size.yaml");
  write_rig(no_size, rig, SizeKeys::kNone);
  expect_error([&] { depthavoid::read_opencv_stereo_parameters(no_size); }, {no_size, "image_width"});
  EXPECT_EQ(depthavoid::read_opencv_stereo_parameters(no_size, {320, 240}).image_size, cv::Size(320, 240));
}

TEST(OpenCvStereoCalibration, SizeKeysAndPassedSize) {
  TempDir dir;
  const Rig rig = make_rig(false);
  const std::string path = dir.file("stereo.yml");
  for (const SizeKeys keys : {SizeKeys::kWidth, SizeKeys::kImageSize}) {
    write_rig(path, rig, keys);
    const Calibration c = depthavoid::load_calibration(path);
    EXPECT_EQ(c.geometry.width, 640);
    EXPECT_EQ(c.geometry.height, 480);
    expect_error([&] { depthavoid::load_calibration(path, {320, 240}); }, {"640x480", "320x240"});
  }
  write_rig(path, rig, SizeKeys::kNone);
  expect_error([&] { depthavoid::read_opencv_stereo_calibration(path); }, {path, "image_width"});
  const Calibration c = depthavoid::load_calibration(path, rig.size);  // the size comes from the images
  EXPECT_EQ(c.geometry.width, 640);
  EXPECT_EQ(c.geometry.height, 480);
  ASSERT_TRUE(c.rectifier.has_value());
  EXPECT_EQ(c.rectifier->left_map_x.size(), rig.size);
}

TEST(OpenCvStereoCalibration, ImageSizeMismatchIsAnError) {
  TempDir dir;
  const std::string path = dir.file("stereo.yaml");
  write_rig(path, make_rig(false));
  expect_error(
      [&] {
        depthavoid::read_opencv_stereo_calibration(path, {320, 240});
      },
      {"calibration", path, "640x480", "320x240"});
  expect_error([&] { depthavoid::load_calibration(path, {641, 480}); }, {"640x480", "641x480"});
}

TEST(OpenCvStereoCalibration, MissingOrMisshapenMatricesAreErrors) {
  TempDir dir;
  const Rig rig = make_rig(false);
  const std::string path = dir.file("stereo.yaml");
  for (const std::string name : {"M1", "D1", "M2", "D2", "R", "T"}) {
    SCOPED_TRACE(name);
    write_rig(path, rig, SizeKeys::kImageWidth, name);
    expect_error([&] { depthavoid::read_opencv_stereo_calibration(path); }, {path, "'" + name + "'"});
  }
  write_rig(path, rig, SizeKeys::kImageWidth, "T");  // still has M1: detected as OpenCV
  expect_error([&] { depthavoid::load_calibration(path); }, {"no matrix 'T'"});

  Rig bad = rig;
  bad.T = (cv::Mat_<double>(2, 1) << -0.12, 0.0);
  write_rig(path, bad);
  expect_error([&] { depthavoid::read_opencv_stereo_calibration(path); }, {"'T'", "3x1"});

  Rig vertical = rig;
  vertical.R = cv::Mat::eye(3, 3, CV_64F);
  vertical.T = (cv::Mat_<double>(3, 1) << 0.0, -0.12, 0.0);
  write_rig(path, vertical);
  expect_error([&] { depthavoid::read_opencv_stereo_calibration(path); }, {"vertical"});
}

TEST(OpenCvStereoCalibration, MalformedFileIsAnError) {
  TempDir dir;
  const std::string path = dir.file("stereo.yaml");
  write_text(path, "%YAML:1.0\n---\nM1: !!opencv-matrix\n   rows: 3\n   cols: [3\n");
  expect_error([&] { depthavoid::load_calibration(path); }, {path, "malformed"});
}

// A point seen by both raw (distorted, turned) cameras: rectified by the library's maps, it lands
// on the same row in both images, and its disparity gives back its distance by the geometry.
TEST(OpenCvStereoCalibration, RectifiedPointsAgreeWithTheirProjection) {
  TempDir dir;
  const Rig rig = make_rig(true);
  const std::string path = dir.file("stereo.yaml");
  write_rig(path, rig);
  const Calibration c = depthavoid::load_calibration(path, rig.size);
  ASSERT_TRUE(c.rectifier.has_value());
  const StereoGeometry& g = c.geometry;
  const depthavoid::StereoRectifier& rect = *c.rectifier;

  // Independent of the maps: cv::stereoRectify as the reader documents it, and undistortPoints.
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(rig.M1, rig.D1, rig.M2, rig.D2, rig.size, rig.R, rig.T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY,
                    0.0, rig.size);
  EXPECT_NEAR(g.focal_px, P1.at<double>(0, 0), 1e-9);
  EXPECT_NEAR(g.cx_px, P1.at<double>(0, 2), 1e-9);
  EXPECT_NEAR(g.cy_px, P1.at<double>(1, 2), 1e-9);

  const std::vector<cv::Point3d> points = {{0.0, 0.0, 5.0}, {-1.0, 0.5, 4.0},   {1.2, -0.8, 8.0},
                                           {0.3, 0.2, 2.5}, {-2.0, -1.0, 12.0}, {0.6, 1.1, 3.0}};
  cv::Vec3d rvec2;
  cv::Rodrigues(rig.R, rvec2);
  std::vector<cv::Point2d> raw1, raw2;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), rig.M1, rig.D1, raw1);
  cv::projectPoints(points, rvec2, cv::Vec3d(rig.T.at<double>(0), rig.T.at<double>(1), rig.T.at<double>(2)), rig.M2,
                    rig.D2, raw2);
  std::vector<cv::Point2d> und1, und2;
  const cv::TermCriteria precise(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12);
  cv::undistortPoints(raw1, und1, rig.M1, rig.D1, R1, P1, precise);
  cv::undistortPoints(raw2, und2, rig.M2, rig.D2, R2, P2, precise);

  for (size_t i = 0; i < points.size(); ++i) {
    SCOPED_TRACE("point " + std::to_string(i));
    ASSERT_TRUE(cv::Rect2d(20, 20, 600, 440).contains(raw1[i])) << raw1[i];
    ASSERT_TRUE(cv::Rect2d(20, 20, 600, 440).contains(raw2[i])) << raw2[i];
    const cv::Point2d l = rectified_of_raw(rect.left_map_x, rect.left_map_y, raw1[i]);
    const cv::Point2d r = rectified_of_raw(rect.right_map_x, rect.right_map_y, raw2[i]);
    EXPECT_NEAR(l.x, und1[i].x, 0.02);
    EXPECT_NEAR(l.y, und1[i].y, 0.02);
    EXPECT_NEAR(r.x, und2[i].x, 0.02);
    EXPECT_NEAR(r.y, und2[i].y, 0.02);
    EXPECT_NEAR(l.y, r.y, 0.02) << "rectified rows differ";
    const double disparity = l.x - r.x;
    ASSERT_GT(disparity, 0.0);
    const double z = g.depth_from_disparity(disparity);
    // Rectification turns the left camera (R1), so compare the distance, not the coordinates.
    const Eigen::Vector3d p = g.point_from_pixel(l.x, l.y, z);
    const double distance = std::sqrt(points[i].dot(points[i]));
    EXPECT_NEAR(p.norm(), distance, 0.005 * distance);
    const cv::Mat rotated = R1 * cv::Mat(cv::Vec3d(points[i].x, points[i].y, points[i].z));
    EXPECT_NEAR(z, rotated.at<double>(2), 0.005 * rotated.at<double>(2));
  }
}

// StereoRectifier::rectify on pictures: a blob rendered at a point's raw pixels comes out of the
// rectified pair on one row, where the maps put the point.
TEST(OpenCvStereoCalibration, RectifyMovesABlobOntoOneRow) {
  TempDir dir;
  const Rig rig = make_rig(true);
  const std::string path = dir.file("stereo.yaml");
  write_rig(path, rig);
  const Calibration c = depthavoid::load_calibration(path, rig.size);
  ASSERT_TRUE(c.rectifier.has_value());

  const std::vector<cv::Point3d> point = {{0.9, -0.6, 6.0}};
  cv::Vec3d rvec2;
  cv::Rodrigues(rig.R, rvec2);
  std::vector<cv::Point2d> raw1, raw2;
  cv::projectPoints(point, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), rig.M1, rig.D1, raw1);
  cv::projectPoints(point, rvec2, cv::Vec3d(rig.T.at<double>(0), rig.T.at<double>(1), rig.T.at<double>(2)), rig.M2,
                    rig.D2, raw2);
  auto render = [&](cv::Point2d centre) {
    cv::Mat image(rig.size, CV_8UC1);
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        const double r2 = (x - centre.x) * (x - centre.x) + (y - centre.y) * (y - centre.y);
        image.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(20.0 + 220.0 * std::exp(-r2 / (2 * 2.5 * 2.5)));
      }
    }
    return image;
  };
  auto centroid = [](const cv::Mat& image, cv::Point2d around) {
    double sum = 0, sx = 0, sy = 0;
    for (int y = static_cast<int>(around.y) - 9; y <= static_cast<int>(around.y) + 9; ++y) {
      for (int x = static_cast<int>(around.x) - 9; x <= static_cast<int>(around.x) + 9; ++x) {
        const double w = std::max(0.0, image.at<std::uint8_t>(y, x) - 20.0);
        sum += w;
        sx += w * x;
        sy += w * y;
      }
    }
    return cv::Point2d(sx / sum, sy / sum);
  };
  cv::Mat left, right;
  c.rectifier->rectify(render(raw1[0]), render(raw2[0]), left, right);
  ASSERT_EQ(left.size(), rig.size);
  ASSERT_EQ(right.size(), rig.size);
  const cv::Point2d l_expected = rectified_of_raw(c.rectifier->left_map_x, c.rectifier->left_map_y, raw1[0]);
  const cv::Point2d r_expected = rectified_of_raw(c.rectifier->right_map_x, c.rectifier->right_map_y, raw2[0]);
  const cv::Point2d l = centroid(left, l_expected), r = centroid(right, r_expected);
  EXPECT_NEAR(l.x, l_expected.x, 0.2);
  EXPECT_NEAR(l.y, l_expected.y, 0.2);
  EXPECT_NEAR(r.x, r_expected.x, 0.2);
  EXPECT_NEAR(r.y, r_expected.y, 0.2);
  EXPECT_NEAR(l.y, r.y, 0.2);
  EXPECT_NEAR(c.geometry.depth_from_disparity(l.x - r.x), 6.0, 0.3);
}

// ---- the project's geometry YAML ---------------------------------------------------------------

TEST(GeometryYaml, RoundTrip) {
  TempDir dir;
  const std::string path = dir.file("geometry.yaml");
  StereoGeometry g;
  g.focal_px = 512.123456789012345;
  g.cx_px = 319.5;
  g.cy_px = 241.25;
  g.baseline_m = 0.3;
  g.doffs_px = 1.0 / 3.0;
  g.width = 640;
  g.height = 480;
  depthavoid::write_geometry_yaml(path, g);
  const StereoGeometry back = depthavoid::read_geometry_yaml(path);
  EXPECT_EQ(back.focal_px, g.focal_px);
  EXPECT_EQ(back.cx_px, g.cx_px);
  EXPECT_EQ(back.cy_px, g.cy_px);
  EXPECT_EQ(back.baseline_m, g.baseline_m);
  EXPECT_EQ(back.doffs_px, g.doffs_px);
  EXPECT_EQ(back.width, g.width);
  EXPECT_EQ(back.height, g.height);

  const Calibration c = depthavoid::load_calibration(path, {640, 480});
  EXPECT_EQ(c.format, "depthavoid");
  EXPECT_FALSE(c.rectifier.has_value());
  EXPECT_EQ(c.geometry.focal_px, g.focal_px);
  EXPECT_EQ(c.geometry.doffs_px, g.doffs_px);
  expect_error([&] { depthavoid::load_calibration(path, {480, 640}); }, {path, "640x480", "480x640"});
}

TEST(GeometryYaml, PlainYamlWithoutDoffs) {
  TempDir dir;
  const std::string path = dir.file("geometry.yaml");
  // Written by hand: no "%YAML" directive, no doffs (0 by default).
  write_text(path, "focal_px: 500\ncx_px: 319.5\ncy_px: 239.5\nbaseline_m: 0.12\nwidth: 640\nheight: 480\n");
  const StereoGeometry g = depthavoid::read_geometry_yaml(path);
  EXPECT_EQ(g.focal_px, 500.0);
  EXPECT_EQ(g.baseline_m, 0.12);
  EXPECT_EQ(g.doffs_px, 0.0);
  EXPECT_EQ(depthavoid::load_calibration(path).format, "depthavoid");
}

TEST(GeometryYaml, MissingOrInvalidFieldsAreErrors) {
  TempDir dir;
  const std::string path = dir.file("geometry.yaml");
  write_text(path, "%YAML:1.0\n---\nfocal_px: 500\nbaseline_m: 0.12\nwidth: 640\nheight: 480\n");
  expect_error([&] { depthavoid::read_geometry_yaml(path); }, {path, "'cx_px'"});
  write_text(path, "%YAML:1.0\n---\nfocal_px: -5\ncx_px: 1\ncy_px: 1\nbaseline_m: 0.12\nwidth: 640\nheight: 480\n");
  expect_error([&] { depthavoid::load_calibration(path); }, {"focal_px"});

  StereoGeometry bad;  // focal 0: invalid, nothing is written
  bad.width = 10;
  bad.height = 10;
  bad.baseline_m = 1;
  const std::string never = dir.file("never.yaml");
  expect_error([&] { depthavoid::write_geometry_yaml(never, bad); }, {"focal_px"});
  EXPECT_FALSE(fs::exists(never));
}

// ---- load_calibration --------------------------------------------------------------------------

TEST(LoadCalibration, UnknownOrMissingFileIsAnError) {
  TempDir dir;
  const std::string unknown = dir.file("notes.txt");
  write_text(unknown, "this is not a calibration\nfocal length about 500 px\n");
  expect_error([&] { depthavoid::load_calibration(unknown); }, {unknown, "no known format"});
  const std::string empty = dir.file("empty.yaml");
  write_text(empty, "");
  expect_error([&] { depthavoid::load_calibration(empty); }, {empty, "no known format"});
  const std::string missing = dir.file("missing.txt");
  expect_error([&] { depthavoid::load_calibration(missing); }, {"cannot open calibration", missing});
  expect_error([&] { depthavoid::read_opencv_stereo_calibration(missing); }, {missing});
  expect_error([&] { depthavoid::read_geometry_yaml(missing); }, {missing});
  expect_error([&] { depthavoid::read_middlebury_calibration(missing); }, {missing});
}

// ---- plausibility -------------------------------------------------------------------------------

// A baseline outside 1 mm – 5 m or a focal length more than 10× off the image size is refused
// by every reader, with the value and the likely unit mistake; an OpenCV stereo file whose T is
// in millimetres reads right with the unit said.
TEST(CalibrationPlausibility, UnitMistakesAreNamed) {
  TempDir dir;
  const std::string mb = dir.file("calib.txt");
  const std::string camera =
      "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\ndoffs=32.778\nwidth=741\nheight=497\n";
  write_text(mb, camera + "baseline=0.193\n");  // metres where Middlebury uses mm
  expect_error([&] { depthavoid::read_middlebury_calibration(mb); }, {"baseline", "0.000193", "below 1 mm", "metres"});
  expect_error([&] { depthavoid::load_calibration(mb); }, {"baseline", "below 1 mm"});
  write_text(mb, camera + "baseline=193000000\n");
  expect_error([&] { depthavoid::load_calibration(mb); }, {"baseline", "193000 m", "above 5 m"});
  write_text(mb, "cam0=[4.2 0 294.182; 0 4.2 252.932; 0 0 1]\ndoffs=0\nwidth=741\nheight=497\nbaseline=193\n");
  expect_error([&] { depthavoid::load_calibration(mb); }, {"focal length 4.2 px", "741x497", "millimetres"});
  write_text(mb, "cam0=[99942 0 294.182; 0 99942 252.932; 0 0 1]\ndoffs=0\nwidth=741\nheight=497\nbaseline=193\n");
  expect_error([&] { depthavoid::load_calibration(mb); }, {"focal length 99942 px", "larger image"});
  // The edges of the range are accepted: 1 mm, 5 m, f = side / 10 and side · 10.
  write_text(mb, "cam0=[74.1 0 294.182; 0 74.1 252.932; 0 0 1]\ndoffs=0\nwidth=741\nheight=497\nbaseline=1\n");
  EXPECT_NO_THROW(depthavoid::load_calibration(mb));
  write_text(mb, "cam0=[7410 0 294.182; 0 7410 252.932; 0 0 1]\ndoffs=0\nwidth=741\nheight=497\nbaseline=5000\n");
  EXPECT_NO_THROW(depthavoid::load_calibration(mb));

  // OpenCV stereo: T = 120 (mm) read as metres is a 120 m rig.
  Rig rig = make_rig(false);
  rig.T = (cv::Mat_<double>(3, 1) << -120.0, 0.0, 0.0);
  const std::string cv_mm = dir.file("stereo_mm.yaml");
  write_rig(cv_mm, rig);
  expect_error([&] { depthavoid::load_calibration(cv_mm); },
               {"baseline 120 m", "above 5 m", "millimetres", "--calib-unit mm"});
  const Calibration mm = depthavoid::load_calibration(cv_mm, {}, depthavoid::LengthUnit::kMillimetre);
  EXPECT_NEAR(mm.geometry.baseline_m, 0.12, 1e-9);
  EXPECT_NEAR(depthavoid::read_opencv_stereo_calibration(cv_mm, {}, 0.0, depthavoid::LengthUnit::kMillimetre)
                  .geometry.baseline_m,
              0.12, 1e-9);
  // ... and a file in metres read as millimetres is a 0.12 mm rig.
  const std::string cv_m = dir.file("stereo_m.yaml");
  write_rig(cv_m, make_rig(false));
  expect_error([&] { depthavoid::load_calibration(cv_m, {}, depthavoid::LengthUnit::kMillimetre); },
               {"below 1 mm", "in metres, not millimetres"});
  // The project's YAML: baseline_m in millimetres.
  const std::string own = dir.file("geometry.yaml");
  write_text(own, "%YAML:1.0\nfocal_px: 500\ncx_px: 320\ncy_px: 240\nbaseline_m: 120\nwidth: 640\nheight: 480\n");
  expect_error([&] { depthavoid::load_calibration(own); }, {"baseline 120 m", "baseline_m", "millimetres"});
  EXPECT_EQ(depthavoid::length_unit_from_string("mm", "unit"), depthavoid::LengthUnit::kMillimetre);
  expect_error([] { (void)depthavoid::length_unit_from_string("cm", "--calib-unit"); },
               {"--calib-unit", "'cm'", "m or mm"});
}

}  // namespace
