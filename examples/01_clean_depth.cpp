// 01_clean_depth — the first steps of the chain on one rectified stereo pair (paper §3.2–3.3):
// cv::StereoSGBM makes the depth image, remove_specks (§3.3.1) and detect_sky (§3.3.2) clean it.
//
//   01_clean_depth [LEFT.png RIGHT.png [OUT_DIR]]
//
// Without arguments it reads the bundled Middlebury 2014 Motorcycle pair and writes to ./out:
// depth_raw.png, depth_filtered.png (disparity colour-mapped, near = red, far = blue; invalid
// white, infinitely far black, as in the paper's Fig. 5 and 7) and clean_depth.png, the left
// image and both depth images side by side. A calib.txt next to LEFT.png (Middlebury format)
// adds the depth range in metres to the summary.

#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <depthavoid/depthavoid.hpp>

namespace fs = std::filesystem;
using depthavoid::DepthImage;

namespace {

// SGBM search range: a multiple of 16 above the scene's largest disparity (the Motorcycle pair's
// calib.txt says ndisp = 70).
constexpr int kNumDisparities = 80;

cv::Mat read_image(const std::string& path) {
  if (!fs::is_regular_file(path)) throw std::runtime_error("no such file '" + path + "'");
  cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) throw std::runtime_error("cannot read image '" + path + "'");
  return image;
}

void write_image(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) {
    throw std::runtime_error("cannot write '" + path.string() + "'");
  }
}

int count_valid(const DepthImage& depth) { return cv::countNonZero(depth.mat() >= 0); }

// Disparity as colour at a fixed scale (0 .. kNumDisparities px), so raw and filtered compare.
cv::Mat colourise(const DepthImage& depth) {
  cv::Mat scaled, colour;
  depth.mat().convertTo(scaled, CV_8U, 255.0 / (DepthImage::kSubpixel * kNumDisparities));
  cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(255, 255, 255), depth.mat() < 0);
  colour.setTo(cv::Scalar(0, 0, 0), depth.mat() == DepthImage::kInfinity);
  return colour;
}

void label(cv::Mat& image, const std::string& text) {
  const cv::Point at(10, 30);
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(0, 0, 0), 5, cv::LINE_AA);
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
}

}  // namespace

int main(int argc, char** argv) try {
  const std::string data = std::string(DEPTHAVOID_DATA_DIR) + "/middlebury2014-motorcycle";
  const std::string left_path = argc > 1 ? argv[1] : data + "/left.png";
  const std::string right_path = argc > 2 ? argv[2] : data + "/right.png";
  const fs::path out_dir = argc > 3 ? argv[3] : "out";

  const cv::Mat left = read_image(left_path);
  const cv::Mat right = read_image(right_path);
  if (left.size() != right.size()) {
    throw std::runtime_error("the images differ in size: " + std::to_string(left.cols) + "x" +
                             std::to_string(left.rows) + " and " + std::to_string(right.cols) + "x" +
                             std::to_string(right.rows));
  }

  // OpenCV's own speckle filter is off (speckleWindowSize 0): remove_specks does that job here.
  const int block = 5, cn = left.channels();
  auto sgbm = cv::StereoSGBM::create(/*minDisparity=*/0, kNumDisparities, block,
                                     /*P1=*/8 * cn * block * block, /*P2=*/32 * cn * block * block,
                                     /*disp12MaxDiff=*/1, /*preFilterCap=*/0,
                                     /*uniquenessRatio=*/10, /*speckleWindowSize=*/0,
                                     /*speckleRange=*/0);
  cv::Mat disparity;
  sgbm->compute(left, right, disparity);
  const DepthImage raw = DepthImage::from_matcher(disparity);

  // The workspaces are what a per-frame loop would keep between frames.
  DepthImage depth = raw.clone();
  depthavoid::SpeckFilterWorkspace speck_ws;
  depthavoid::SkyDetectorWorkspace sky_ws;
  // The paper's speck rule: this example may run without a calibration, and the default rule
  // (obstacle_size: small segments that may be obstacles are kept) measures in metres.
  depthavoid::SpeckFilterConfig speck_config;
  speck_config.rule = depthavoid::SpeckRule::kPaper;
  const int specks = depthavoid::remove_specks(depth, speck_config, speck_ws);
  // The paper's sky rule alone (the default) would also call the bright floor in the unmatched
  // left band infinitely far: 9 039 px on this indoor pair. Keeping only regions that touch the
  // top image row leaves ~200 px here and the open sky outdoors.
  depthavoid::SkyDetectorConfig sky_config;
  sky_config.require_top_connected = true;
  const int sky = depthavoid::detect_sky(depth, left, sky_config, sky_ws);

  const int pixels = depth.width() * depth.height();
  auto percent = [pixels](int n) { return 100.0 * n / pixels; };
  std::printf("depthavoid %s: %s\n", depthavoid::kVersion, left_path.c_str());
  std::printf("  size            %d x %d px, SGBM %d disparities\n", depth.width(), depth.height(), kNumDisparities);
  std::printf("  valid before    %d px (%.1f %%)\n", count_valid(raw), percent(count_valid(raw)));
  std::printf("  specks removed  %d px\n", specks);
  std::printf("  sky pixels set  %d px\n", sky);
  std::printf("  valid after     %d px (%.1f %%)\n", count_valid(depth), percent(count_valid(depth)));

  const fs::path calib = fs::path(left_path).parent_path() / "calib.txt";
  if (fs::exists(calib)) {
    const depthavoid::StereoGeometry camera = depthavoid::read_middlebury_calibration(calib.string());
    double min_d = 0, max_d = 0;
    cv::minMaxLoc(depth.mat(), nullptr, &max_d);
    cv::minMaxLoc(depth.mat(), &min_d, nullptr, nullptr, nullptr, depth.mat() > 0);
    if (camera.width != depth.width() || camera.height != depth.height()) {
      std::printf("  depth range     (calib.txt is for %d x %d px, not used)\n", camera.width, camera.height);
    } else if (max_d > 0) {
      std::printf("  depth range     %.2f m .. %.2f m (calib.txt)\n",
                  camera.depth_from_disparity(max_d / DepthImage::kSubpixel),
                  camera.depth_from_disparity(min_d / DepthImage::kSubpixel));
    }
  }

  fs::create_directories(out_dir);
  cv::Mat panel_left = left.clone(), panel_raw = colourise(raw), panel_filtered = colourise(depth);
  write_image(out_dir / "depth_raw.png", panel_raw);
  write_image(out_dir / "depth_filtered.png", panel_filtered);
  label(panel_left, "left image");
  label(panel_raw, "SGBM depth");
  label(panel_filtered, "specks removed, sky detected");
  cv::Mat panel;
  cv::hconcat(std::vector<cv::Mat>{panel_left, panel_raw, panel_filtered}, panel);
  write_image(out_dir / "clean_depth.png", panel);
  std::printf("  wrote           %s\n", (out_dir / "clean_depth.png").c_str());
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
