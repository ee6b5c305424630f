// A flight computer's build: only depthavoid::core. One frame through ObstacleAvoider::process
// (a wall with a window onto far ground) must fly through the window.
#include <cstdio>

#include <opencv2/core.hpp>

#include <depthavoid/core.hpp>

int main() {
  using namespace depthavoid;
  const StereoGeometry camera = StereoGeometry::from_fov(160, 120, 64.0 * 3.14159265358979 / 180.0, 0.30);
  const auto code = [&](double z) { return static_cast<std::int16_t>(16.0 * camera.disparity_from_depth(z) + 0.5); };
  DepthImage depth(160, 120, code(8.0));  // a wall 8 m ahead
  for (int y = 20; y < 80; ++y)
    for (int x = 90; x < 150; ++x) depth.at(x, y) = code(200.0);  // a window to the right
  cv::Mat left(120, 160, CV_8UC1);
  cv::randu(left, 0, 255);
  AvoiderConfig config;
  config.corridor.radius_m = 0.5;
  ObstacleAvoider avoider(camera, config);
  Frame frame;
  frame.left = left;
  frame.depth = depth;
  const Decision d = avoider.process(frame);
  std::printf("depthavoid %s (core only): %s at (%.1f, %.1f) px\n", kVersion, to_string(d.source), d.pixel.x(),
              d.pixel.y());
  const bool through_window =
      !d.hover() && d.pixel.x() > 90 && d.pixel.x() < 150 && d.pixel.y() > 20 && d.pixel.y() < 80;
  return through_window ? 0 : 1;
}
