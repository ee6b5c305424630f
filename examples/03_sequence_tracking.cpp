// 03_sequence_tracking — one ObstacleAvoider fed a sequence in order, so that the target found in
// the first frame is held in the next ones by optical flow (§4.3.2) instead of being searched
// again in the whole image (§4.3.1), which can jump from one side to the other.
//
//   03_sequence_tracking [FRAMES [STEP_PX]]
//
// The camera pans: frame k is a 640×480 crop of the bundled Middlebury Motorcycle pair, moved
// k·STEP_PX (default 4) px to the right. Both images are cropped alike, so the disparities stay
// as they are; the crop at x-offset ox has its principal point at cx − ox. All frames share the
// first crop's geometry: to first order a crop moved by s px is the same camera turned by
// atan(s/f) (0.23° per frame here), and the scene moves s px to the left in the image. The
// program prints one line per frame (FRAMES, default 12) and the target's motion in the image.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#include <depthavoid/depthavoid.hpp>
#include <depthavoid/stereo/file_config.hpp>
#include <depthavoid/stereo/stereo_matcher.hpp>

int main(int argc, char** argv) try {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 12;
  const int step_px = argc > 2 ? std::atoi(argv[2]) : 4;
  const std::string data = std::string(DEPTHAVOID_DATA_DIR) + "/middlebury2014-motorcycle";
  const cv::Mat left = depthavoid::read_image(data + "/left.png");
  const cv::Mat right = depthavoid::read_image(data + "/right.png");
  const depthavoid::StereoGeometry full = depthavoid::read_middlebury_calibration(data + "/calib.txt");

  const int width = 640, height = 480, ox0 = 8, oy = 8;
  if (frames < 1 || step_px < 0 || ox0 + (frames - 1) * step_px + width > left.cols) {
    throw std::runtime_error("FRAMES >= 1 and STEP_PX >= 0 with the last crop inside the " + std::to_string(left.cols) +
                             " px wide image expected");
  }
  depthavoid::StereoGeometry camera = full;  // the first crop's geometry
  camera.width = width;
  camera.height = height;
  camera.cx_px = full.cx_px - ox0;
  camera.cy_px = full.cy_px - oy;

  depthavoid::FileConfig config;  // tau 3 m, r 0.1 m, no sky detection: the indoor scene
  depthavoid::read_config(std::string(DEPTHAVOID_DATA_DIR) + "/../config/motorcycle.yaml", config);
  depthavoid::StereoMatcher matcher(camera, config.matcher);
  depthavoid::ObstacleAvoider avoider(camera, config.avoider);  // one avoider, frames in order

  std::printf("frame  crop x  source    pixel (px)        target moved (px)  free (m)  select (ms)\n");
  bool have_previous = false;
  Eigen::Vector2d previous = Eigen::Vector2d::Zero();
  int held = 0;
  for (int k = 0; k < frames; ++k) {
    const cv::Rect crop(ox0 + k * step_px, oy, width, height);
    depthavoid::Frame frame;
    frame.left = left(crop).clone();
    frame.depth = matcher.compute(frame.left, right(crop).clone());
    frame.v_cam = {0.0, 0.0, 1.0};  // m/s: straight on, into the motorcycle
    frame.timestamp_s = 0.1 * k;
    const depthavoid::Decision d = avoider.process(frame);

    std::printf("%5d  %6d  %-8s", k, crop.x, depthavoid::to_string(d.source));
    if (d.hover()) {
      std::printf("  hover, yaw %s\n", depthavoid::to_string(d.yaw_hint));
      have_previous = false;
      continue;
    }
    std::printf("  (%6.1f, %6.1f)", d.pixel.x(), d.pixel.y());
    if (have_previous) {
      // Rounded to the printed 0.01 px first, so that a drift of −0.001 px shows as +0.00.
      auto shown = [](double v) { return std::round(v * 100.0) / 100.0 + 0.0; };
      const Eigen::Vector2d moved = d.pixel - previous;
      std::printf("  (%+6.2f, %+6.2f)  ", shown(moved.x()), shown(moved.y()));
    } else {
      std::printf("  %-18s", "");
    }
    std::printf("  %8.2f  %10.2f\n", d.free_distance_m, d.timings.select_us / 1e3);
    if (d.source == depthavoid::DecisionSource::kTracked) ++held;
    previous = d.pixel;
    have_previous = true;
  }
  std::printf("target held by tracking in %d of %d frames; the scene moves %d px/frame to the left\n", held, frames - 1,
              step_px);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
