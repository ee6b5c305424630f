// 04_custom_camera — your own frame source: subclass depthavoid::StereoCamera (geometry() and
// next(StereoFrame&)) and run the usual loop `while (camera.next(frame)) avoider.process(...)`.
//
//   04_custom_camera [FRAMES]
//
// The adapter here makes synthetic frames for the paper's rig (§2: 64° horizontal field of view,
// b = 0.30 m) at 320×240: a wall 20 m ahead, nearer than the decision distance τ = 30 m, with a
// 6 m wide gap that slides 0.5 m to the right per frame. Through the gap the matcher would find
// nothing (depth invalid) and the left image is bright and flat: sky detection (§3.3.2) makes it
// infinitely far, and the avoider steers through the gap. A real adapter would grab a pair and
// match it here (see StereoMatcher), or read a sensor's depth (see 05_rgbd_metric_depth).

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include <opencv2/core.hpp>

#include <depthavoid/depthavoid.hpp>

namespace {

constexpr double kPi = 3.14159265358979323846;

class WallWithGapCamera : public depthavoid::StereoCamera {
 public:
  explicit WallWithGapCamera(int frames)
      : geometry_(depthavoid::StereoGeometry::from_fov(320, 240, 64.0 * kPi / 180.0, 0.30)),
        frames_(frames),
        texture_(geometry_.height, geometry_.width, CV_8UC1) {
    cv::RNG rng(7);  // a fixed wall texture, so optical flow has something to follow
    rng.fill(texture_, cv::RNG::UNIFORM, 40, 120);
  }

  const depthavoid::StereoGeometry& geometry() const override { return geometry_; }

  bool next(depthavoid::StereoFrame& frame) override {
    if (index_ >= frames_) return false;
    const double wall_m = 20.0, gap_width_m = 6.0;
    const double gap_centre_m = -3.0 + 0.5 * index_;  // X of the gap's centre (m, right positive)
    const double f = geometry_.focal_px, cx = geometry_.cx_px;
    // Eq. 1: the gap's edges at depth Z = 20 m, in pixels.
    const double x0 = cx + f * (gap_centre_m - 0.5 * gap_width_m) / wall_m;
    const double x1 = cx + f * (gap_centre_m + 0.5 * gap_width_m) / wall_m;
    const auto wall_d = static_cast<std::int16_t>(
        std::lround(depthavoid::DepthImage::kSubpixel * geometry_.disparity_from_depth(wall_m)));

    frame.left = texture_.clone();
    frame.depth = depthavoid::DepthImage(geometry_.width, geometry_.height, wall_d);
    for (int y = 0; y < geometry_.height; ++y) {
      for (int x = 0; x < geometry_.width; ++x) {
        if (x >= x0 && x <= x1) {
          frame.depth.at(x, y) = depthavoid::DepthImage::kInvalid;  // no match in the sky
          frame.left.at<std::uint8_t>(y, x) = 210;                  // bright and textureless
        }
      }
    }
    frame.timestamp_s = 0.1 * index_;  // s, 10 frames/s
    ++index_;
    return true;
  }

 private:
  depthavoid::StereoGeometry geometry_;
  int frames_;
  int index_ = 0;
  cv::Mat texture_;
};

}  // namespace

int main(int argc, char** argv) try {
  WallWithGapCamera camera(argc > 1 ? std::atoi(argv[1]) : 12);
  const depthavoid::StereoGeometry& g = camera.geometry();
  std::printf("camera %d x %d px, f %.1f px, b %.2f m; wall at 20 m, tau 30 m, r 1.5 m\n", g.width, g.height,
              g.focal_px, g.baseline_m);

  depthavoid::ObstacleAvoider avoider(g);  // the paper's defaults: tau = 30 m, r = 1.5 m
  depthavoid::StereoFrame frame;
  std::printf("  t (s)  source    pixel (px)      sky px  azimuth (deg)  corridors\n");
  while (camera.next(frame)) {
    depthavoid::Frame in(frame);  // the camera's part: images and time
    in.v_cam = {0.0, 0.0, 5.0};   // m/s: 5 m/s straight on, as in the paper's §5 flights
    const depthavoid::Decision d = avoider.process(in);
    std::printf("  %5.1f  %-8s", frame.timestamp_s, depthavoid::to_string(d.source));
    if (d.hover()) {
      std::printf("  hover, yaw %-5s", depthavoid::to_string(d.yaw_hint));
    } else {
      std::printf("  (%5.1f, %5.1f)", d.pixel.x(), d.pixel.y());
    }
    const double azimuth_deg = d.hover() ? 0.0 : std::atan2(d.target_cam.x(), d.target_cam.z()) * 180.0 / kPi;
    std::printf("  %6d  %13.1f  %9d\n", d.counts.sky_pixels, azimuth_deg, d.counts.corridors_tested);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
