// 05_rgbd_metric_depth — metric depth from an RGB-D sensor instead of a stereo matcher.
//
//   05_rgbd_metric_depth [DEPTH_MM.png FX CX CY [COLOR.png]]
//
// DEPTH_MM.png: a 16-bit PNG of millimetres (0: no measurement), as RGB-D sensors write them;
// FX, CX, CY: the depth camera's intrinsics (px). Without arguments the program makes such a
// file, out/motorcycle_depth_mm.png, from the bundled Middlebury Motorcycle ground truth
// (Z = b·f / (δ + doffs), eq. 3), then reads it back as a user would, with left.png as colour.
//
// The library works on disparities d = 16·δ, so DepthImage::from_metric_depth turns Z into
// δ = b·f / Z through a StereoGeometry. An RGB-D sensor has no baseline: give it a virtual one.
// Any b works when the same geometry serves the conversion and the avoider, because the
// corridor test (§4.2) converts back to metres, Z = b·f / δ. b only sets the encoding's limits:
// d is rounded up to the next 1/16 px (toward the nearer side, so no obstacle moves outward),
// a depth error up to Z²/(16·b·f) (2 mm at 2 m, 2 cm at 6 m for b·f = 100 m·px), and d ≤ 32767
// means Z ≥ 16·b·f / 32767 (5 cm here; nearer pixels are clamped to it and counted). A sensor
// that writes 0xFFFF for "beyond range" says so with MetricDepthOptions::infinity_code; a live
// loop keeps one MetricDepthConverter and converts into the same DepthImage every frame.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>

// No stereo part: the depth comes from the sensor, the files through depthavoid::io.
#include <depthavoid/core.hpp>
#include <depthavoid/io.hpp>

namespace fs = std::filesystem;

namespace {

// What a sensor driver would have written: millimetres as uint16, 0 where nothing was measured.
void write_depth_mm_from_ground_truth(const std::string& data, const fs::path& path) {
  const cv::Mat disparity = depthavoid::read_pfm(data + "/gt_disp.pfm");  // px, +inf: unknown
  const depthavoid::StereoGeometry rig = depthavoid::read_middlebury_calibration(data + "/calib.txt");
  cv::Mat mm(disparity.size(), CV_16UC1);
  for (int y = 0; y < disparity.rows; ++y) {
    for (int x = 0; x < disparity.cols; ++x) {
      const float disparity_px = disparity.at<float>(y, x);
      const double z_m = std::isfinite(disparity_px) ? rig.depth_from_disparity(disparity_px) : 0;
      const bool known = z_m > 0 && z_m * 1e3 < 65535.0;  // eq. 3; fits 16 bits of mm
      mm.at<std::uint16_t>(y, x) = known ? static_cast<std::uint16_t>(std::lround(z_m * 1e3)) : 0;
    }
  }
  if (!cv::imwrite(path.string(), mm)) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace

int main(int argc, char** argv) try {
  const std::string data = std::string(DEPTHAVOID_DATA_DIR) + "/middlebury2014-motorcycle";
  std::string depth_path, color_path;
  depthavoid::StereoGeometry sensor;
  if (argc > 1) {
    if (argc < 5) {
      throw std::runtime_error("usage: 05_rgbd_metric_depth [DEPTH_MM.png FX CX CY [COLOR.png]]");
    }
    depth_path = argv[1];
    sensor.focal_px = std::atof(argv[2]);
    sensor.cx_px = std::atof(argv[3]);
    sensor.cy_px = std::atof(argv[4]);
    color_path = argc > 5 ? argv[5] : "";
  } else {
    fs::create_directories("out");
    depth_path = "out/motorcycle_depth_mm.png";
    write_depth_mm_from_ground_truth(data, depth_path);
    // The same intrinsics as the images: Middlebury's left camera.
    sensor = depthavoid::read_middlebury_calibration(data + "/calib.txt");
    color_path = data + "/left.png";
    std::printf("wrote %s from the ground truth\n", depth_path.c_str());
  }

  if (!fs::is_regular_file(depth_path)) throw std::runtime_error("no such file '" + depth_path + "'");
  const cv::Mat mm = cv::imread(depth_path, cv::IMREAD_UNCHANGED);
  if (mm.empty() || mm.type() != CV_16UC1) {
    throw std::runtime_error("'" + depth_path + "' is not a 16-bit one-channel PNG");
  }
  sensor.width = mm.cols;
  sensor.height = mm.rows;
  sensor.baseline_m = 0.1;  // m, virtual; any value, used for conversion and avoider alike
  sensor.doffs_px = 0.0;    // a depth sensor has no second principal point

  depthavoid::MetricDepthCounts counts;
  const depthavoid::DepthImage depth = depthavoid::DepthImage::from_metric_depth(mm, sensor, {}, &counts);
  std::printf("metric depth: %ld invalid, %ld infinitely far, %ld nearer than encodable (clamped)\n", counts.invalid,
              counts.infinitely_far, counts.clamped_near);
  // Without a colour image the left image is flat gray: no sky, nothing to track.
  const cv::Mat left =
      color_path.empty() ? cv::Mat(mm.size(), CV_8UC1, cv::Scalar(64)) : depthavoid::read_image(color_path);

  depthavoid::AvoiderConfig config;  // tau 3 m, r 0.1 m, sky detection off: indoors
  depthavoid::read_config(std::string(DEPTHAVOID_DATA_DIR) + "/../config/motorcycle.yaml", config);
  depthavoid::ObstacleAvoider avoider(sensor, config);
  depthavoid::Frame frame;
  frame.left = left;
  frame.depth = depth;
  frame.v_cam = {0.0, 0.0, 0.5};  // m/s, straight on
  const depthavoid::Decision d = avoider.process(frame);

  const int measured = cv::countNonZero(mm);
  // The way back, to_metric_depth (m, NaN invalid): how much the 1/16 px rounding of d costs.
  cv::Mat mm_f, error_mm;
  mm.convertTo(mm_f, CV_32F);
  cv::absdiff(depth.to_metric_depth(sensor) * 1e3, mm_f, error_mm);
  double worst_mm = 0;
  cv::minMaxLoc(error_mm, nullptr, &worst_mm, nullptr, nullptr, mm > 0);
  std::printf("depth %s: %d x %d px, %d px measured (%.1f %%)\n", depth_path.c_str(), mm.cols, mm.rows, measured,
              100.0 * measured / static_cast<double>(mm.total()));
  std::printf("  virtual b     %.2f m, b*f %.1f m*px; mm -> d -> m round trip within %.2f mm\n", sensor.baseline_m,
              sensor.bf(), worst_mm);
  if (d.hover()) {
    std::printf("  decision      hover, yaw %s\n", depthavoid::to_string(d.yaw_hint));
  } else {
    std::printf("  decision      %s at pixel (%.1f, %.1f), free for %.2f m\n", depthavoid::to_string(d.source),
                d.pixel.x(), d.pixel.y(), d.free_distance_m);
    std::printf("  target_cam    (%.3f, %.3f, %.3f) m\n", d.target_cam.x(), d.target_cam.y(), d.target_cam.z());
  }
  std::printf("  counts        %d speck px, %d dark cells, %d corridors; %.2f ms\n", d.counts.specks_removed,
              d.counts.dark_cells, d.counts.corridors_tested, d.timings.total_us / 1e3);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
