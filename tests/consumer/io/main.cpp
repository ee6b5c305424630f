// A consumer of depth files alone: only depthavoid::io (and core). Writes a PFM disparity with
// io's writer, reads it back as a DepthImage, reads a geometry YAML and an avoider config it
// wrote, and takes one decision on the depth read (a wall with a window onto far ground).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include <opencv2/core.hpp>

#include <depthavoid/core.hpp>
#include <depthavoid/io.hpp>

int main() {
  using namespace depthavoid;
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("depthavoid_consumer_io_" + std::to_string(std::random_device{}()));
  fs::create_directories(dir);
  const StereoGeometry camera = StereoGeometry::from_fov(160, 120, 64.0 * 3.14159265358979 / 180.0, 0.30);

  // The disparity (px) of a wall 8 m ahead with a window onto ground 200 m away, as a PFM.
  cv::Mat disparity(120, 160, CV_32FC1, cv::Scalar(static_cast<float>(camera.disparity_from_depth(8.0))));
  disparity(cv::Rect(90, 20, 60, 60)).setTo(static_cast<float>(camera.disparity_from_depth(200.0)));
  const std::string pfm = (dir / "depth.pfm").string();
  write_pfm(pfm, disparity);
  const cv::Mat back = read_pfm(pfm);
  const DepthImage depth = load_depth_image(pfm);

  const std::string geometry = (dir / "camera.yml").string();
  write_geometry_yaml(geometry, camera);
  const StereoGeometry read_camera = read_geometry_yaml(geometry);

  AvoiderConfig wanted;
  wanted.corridor.radius_m = 0.5;
  const std::string config_path = (dir / "avoider.yaml").string();
  {
    std::FILE* f = std::fopen(config_path.c_str(), "wb");
    const std::string text = config_to_yaml(wanted);
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  AvoiderConfig config;
  read_config(config_path, config);
  fs::remove_all(dir);

  cv::Mat left(120, 160, CV_8UC1);
  cv::randu(left, 0, 255);
  ObstacleAvoider avoider(read_camera, config);
  Frame frame;
  frame.left = left;
  frame.depth = depth;
  const Decision d = avoider.process(frame);
  const float wall = back.at<float>(10, 10), window = back.at<float>(50, 120);
  std::printf("depthavoid %s (io without stereo): PFM %.3f / %.3f px, %s at (%.1f, %.1f) px\n", kVersion, wall, window,
              to_string(d.source), d.pixel.x(), d.pixel.y());
  const bool values = wall == disparity.at<float>(10, 10) && window == disparity.at<float>(50, 120) &&
                      depth.width() == 160 && depth.height() == 120 && read_camera.width == 160 &&
                      config.corridor.radius_m == 0.5;
  const bool through_window =
      !d.hover() && d.pixel.x() > 90 && d.pixel.x() < 150 && d.pixel.y() > 20 && d.pixel.y() < 80;
  return values && through_window ? 0 : 1;
}
