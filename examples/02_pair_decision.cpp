// 02_pair_decision — one decision from one rectified stereo pair: SGBM depth, then the whole
// chain of ObstacleAvoider (speck removal §3.3.1, sky detection §3.3.2, pyramid and corridor
// test §4.2, target selection §4.3.4) and the target in the camera and vehicle frame (eq. 18).
//
//   02_pair_decision [LEFT.png RIGHT.png CALIB [CONFIG.yaml [OUT_DIR]]]
//
// Without arguments it reads the bundled Middlebury 2014 Motorcycle pair with its calib.txt and
// examples/config/motorcycle.yaml (a 3 m decision distance for this 2–5 m indoor scene), prints
// the decision and writes OUT_DIR/chain.png (default ./out), the panels of the paper's Fig. 1.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include <depthavoid/depthavoid.hpp>
#include <depthavoid/stereo/calibration.hpp>
#include <depthavoid/stereo/file_config.hpp>
#include <depthavoid/stereo/stereo_matcher.hpp>
#include <depthavoid/viz/visualize.hpp>

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) try {
  const std::string data = std::string(DEPTHAVOID_DATA_DIR) + "/middlebury2014-motorcycle";
  const std::string left_path = argc > 1 ? argv[1] : data + "/left.png";
  const std::string right_path = argc > 2 ? argv[2] : data + "/right.png";
  const std::string calib_path = argc > 3 ? argv[3] : data + "/calib.txt";
  const std::string config_path =
      argc > 4 ? argv[4] : (fs::path(DEPTHAVOID_DATA_DIR) / "../config/motorcycle.yaml").lexically_normal().string();
  const fs::path out_dir = argc > 5 ? argv[5] : "out";

  // Fields absent from the file keep the defaults (the paper's values where it gives them).
  depthavoid::FileConfig config;
  depthavoid::read_config(config_path, config);

  const cv::Mat left = depthavoid::read_image(left_path);
  const cv::Mat right = depthavoid::read_image(right_path);
  // Middlebury calib.txt, OpenCV stereo YAML/XML or the project's own YAML, by content.
  const depthavoid::Calibration calib = depthavoid::load_calibration(calib_path, left.size());
  if (calib.rectifier) throw std::runtime_error("this example expects an already rectified pair");
  const depthavoid::StereoGeometry& camera = calib.geometry;

  depthavoid::StereoMatcher matcher(camera, config.matcher);  // SGBM unless the config says bm
  const Clock::time_point t0 = Clock::now();
  const depthavoid::DepthImage depth = matcher.compute(left, right);
  const double matching_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

  depthavoid::ObstacleAvoider avoider(camera, config.avoider);
  depthavoid::Frame frame;
  frame.left = left;
  frame.depth = depth;
  frame.v_cam = {0.0, 0.0, 1.0};  // m/s, camera frame: flying along the optical axis
  const depthavoid::Decision d = avoider.process(frame);

  const depthavoid::StereoMatcherConfig& m = matcher.config();  // with the derived fields
  std::printf("depthavoid %s: %s\n", depthavoid::kVersion, left_path.c_str());
  std::printf("  camera        %d x %d px, f %.1f px, b %.3f m, doffs %.2f px (%s)\n", camera.width, camera.height,
              camera.focal_px, camera.baseline_m, camera.doffs_px, calib.format.c_str());
  std::printf("  matcher       %s, %d disparities, block %d px\n",
              m.algorithm == depthavoid::MatcherAlgorithm::kSGBM ? "SGBM" : "BM", m.num_disparities, m.block_size);
  std::printf("  config        %s: tau %.2f m, r %.2f m, target %.2f m\n", config_path.c_str(),
              config.avoider.corridor.decision_distance_m, config.avoider.corridor.radius_m,
              config.avoider.selection.target_distance_m);
  std::printf("  decision      %s\n", depthavoid::to_string(d.source));
  if (d.hover()) {
    std::printf("  hover         no free corridor; yaw %s\n", depthavoid::to_string(d.yaw_hint));
  } else {
    std::printf("  pixel         (%.1f, %.1f) px\n", d.pixel.x(), d.pixel.y());
    std::printf("  target_cam    (%.3f, %.3f, %.3f) m\n", d.target_cam.x(), d.target_cam.y(), d.target_cam.z());
    std::printf("  target_veh    (%.3f, %.3f, %.3f) m\n", d.target_vehicle.x(), d.target_vehicle.y(),
                d.target_vehicle.z());
    if (std::isfinite(d.free_distance_m)) {
      std::printf("  free          %.2f m to the nearest obstacle in the corridor\n", d.free_distance_m);
    } else {
      std::printf("  free          no obstacle in the corridor\n");
    }
  }
  std::printf("  counts        %d speck px, %d sky px, %d dark cells, %d corridors, %ld cells\n",
              d.counts.specks_removed, d.counts.sky_pixels, d.counts.dark_cells, d.counts.corridors_tested,
              d.counts.cells_visited);
  std::printf(
      "  time          matching %.1f ms; speck %.2f, sky %.2f, pyramid %.2f, select %.2f,"
      " total %.2f ms\n",
      matching_ms, d.timings.speck_us / 1e3, d.timings.sky_us / 1e3, d.timings.pyramid_us / 1e3,
      d.timings.select_us / 1e3, d.timings.total_us / 1e3);

  fs::create_directories(out_dir);
  const fs::path chain = out_dir / "chain.png";
  if (!cv::imwrite(chain.string(), depthavoid::render_chain(left, depth, avoider, d))) {
    throw std::runtime_error("cannot write '" + chain.string() + "'");
  }
  std::printf("  wrote         %s\n", chain.c_str());
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
