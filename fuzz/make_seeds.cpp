// Writes the seed corpora fuzz/corpus/<target>/ from the bundled data (examples/data/,
// tests/data/bad-inputs/calib_ok.txt): small crops and downscales, a few KB each at most.
// Usage: fuzz_make_seeds SOURCE_DIR OUT_DIR (fuzz/make_seeds.sh runs it). Deterministic.

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/stereo/file_config.hpp"

namespace fs = std::filesystem;
using namespace depthavoid;

namespace {

fs::path out_dir;

fs::path seed(const std::string& target, const std::string& name) {
  fs::create_directories(out_dir / target);
  return out_dir / target / name;
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A big-endian PFM (positive scale) of a CV_32FC1 image, bottom row first.
void write_big_endian_pfm(const fs::path& p, const cv::Mat& m) {
  std::string s = "Pf\n" + std::to_string(m.cols) + " " + std::to_string(m.rows) + "\n1.0\n";
  for (int r = m.rows - 1; r >= 0; --r) {
    for (int c = 0; c < m.cols; ++c) {
      unsigned char b[4];
      std::memcpy(b, &m.at<float>(r, c), 4);
      s += static_cast<char>(b[3]);
      s += static_cast<char>(b[2]);
      s += static_cast<char>(b[1]);
      s += static_cast<char>(b[0]);
    }
  }
  write_bytes(p, s);
}

void push_u8(std::string& s, int v) { s += static_cast<char>(static_cast<std::uint8_t>(v)); }

// A fuzz_chain input (layout in fuzz_chain.cpp): header, three frames, raw depth, left image.
std::string chain_input(const DepthImage& d, const cv::Mat& gray, std::uint8_t flags, std::uint8_t tau,
                        std::uint8_t radius, std::uint8_t frames, const std::vector<int>& velocity) {
  std::string s;
  push_u8(s, d.width() - 1);
  push_u8(s, d.height() - 1);
  push_u8(s, 60);   // hfov 0.3 + 2.5·60/255 = 0.89 rad
  push_u8(s, 128);  // cx centred
  push_u8(s, 128);  // cy centred
  push_u8(s, 40);   // baseline 0.2 m
  push_u8(s, 0);    // doffs 0
  push_u8(s, flags);
  push_u8(s, radius);
  push_u8(s, tau);
  push_u8(s, 200);                      // target distance: 0.8 tau
  push_u8(s, 40);                       // z_near 3.6 m
  push_u8(s, 26);                       // max unseen 0.05
  push_u8(s, 5 | (5 << 3) | (2 << 5));  // pyramid 5, quadtree 5..2
  push_u8(s, 0);                        // no blind columns
  push_u8(s, 10);                       // speck segments < 10 px
  push_u8(s, 150);                      // sky brightness
  push_u8(s, 85);                       // latency 0.1 s
  push_u8(s, 80);                       // acceleration 2 m/s^2
  push_u8(s, frames - 1);
  for (int k = 20; k < 24; ++k) push_u8(s, 0);
  for (int f = 0; f < 3; ++f) {
    for (const int v : velocity) push_u8(s, v);
    push_u8(s, 128);  // goal straight ahead
    push_u8(s, 128);
    push_u8(s, 255);
    push_u8(s, 100);  // goal 31 m away
    push_u8(s, 10);   // 0.08 s per frame
  }
  push_u8(s, 0);  // raw depth
  for (int y = 0; y < d.height(); ++y) {
    for (int x = 0; x < d.width(); ++x) {
      std::uint16_t u;
      std::memcpy(&u, &d.row(y)[x], 2);
      push_u8(s, u & 0xff);
      push_u8(s, u >> 8);
    }
  }
  for (int y = 0; y < gray.rows; ++y) {
    for (int x = 0; x < gray.cols; ++x) push_u8(s, gray.at<std::uint8_t>(y, x));
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: fuzz_make_seeds SOURCE_DIR OUT_DIR\n";
    return 2;
  }
  const fs::path src = argv[1];
  out_dir = argv[2];
  const fs::path moto = src / "examples/data/middlebury2014-motorcycle";
  const fs::path aloe = src / "examples/data/middlebury2006-aloe";
  const fs::path cones = src / "examples/data/middlebury2003-cones";

  const StereoGeometry moto_g = read_middlebury_calibration((moto / "calib.txt").string());
  const cv::Mat moto_disp = read_pfm((moto / "gt_disp.pfm").string());
  const cv::Mat aloe_disp = read_pfm((aloe / "gt_disp.pfm").string());
  const cv::Mat moto_left = cv::imread((moto / "left.png").string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat moto_left_colour = cv::imread((moto / "left.png").string(), cv::IMREAD_COLOR);
  const cv::Mat cones_gt = cv::imread((cones / "gt_disp.png").string(), cv::IMREAD_UNCHANGED);

  // Crops: 24x16 from the middle of Motorcycle (with some inf), 20x14 of Aloe; downscales
  // (nearest neighbour, values kept) of the whole Motorcycle to 32x22.
  const cv::Mat moto_crop = moto_disp(cv::Rect(360, 240, 24, 16)).clone();
  const cv::Mat moto_edge = moto_disp(cv::Rect(0, 0, 16, 12)).clone();  // the border: inf
  const cv::Mat aloe_crop = aloe_disp(cv::Rect(300, 260, 20, 14)).clone();
  cv::Mat moto_small;
  cv::resize(moto_disp, moto_small, cv::Size(32, 22), 0, 0, cv::INTER_NEAREST);

  // ---- pfm ----
  write_pfm(seed("pfm", "motorcycle_24x16_le.pfm").string(), moto_crop);
  write_big_endian_pfm(seed("pfm", "motorcycle_24x16_be.pfm"), moto_crop);
  write_pfm(seed("pfm", "motorcycle_edge_16x12.pfm").string(), moto_edge);
  write_pfm(seed("pfm", "aloe_20x14.pfm").string(), aloe_crop);

  // ---- dimg ----
  write_dimg(seed("dimg", "motorcycle_24x16.dimg").string(), DepthImage::from_disparity(moto_crop));
  write_dimg(seed("dimg", "motorcycle_32x22.dimg").string(), DepthImage::from_disparity(moto_small));
  write_dimg(seed("dimg", "aloe_20x14.dimg").string(), DepthImage::from_disparity(aloe_crop));

  // ---- kitti_png ----
  save_depth_image(seed("kitti_png", "motorcycle_24x16.png").string(), DepthImage::from_disparity(moto_crop));
  save_depth_image(seed("kitti_png", "motorcycle_32x22.png").string(), DepthImage::from_disparity(moto_small));
  {
    // Cones' 8-bit ground truth is disparity x 4 (0 unknown): as KITTI, v = 256 * value / 4.
    cv::Mat crop = cones_gt(cv::Rect(200, 180, 24, 16)).clone(), kitti;
    crop.convertTo(kitti, CV_16U, 64.0);
    cv::imwrite(seed("kitti_png", "cones_24x16.png").string(), kitti);
  }

  // ---- metric_png: 16-bit millimetres (as example 05 writes them) and 8-bit left images ----
  {
    const StereoGeometry& g = moto_g;
    const cv::Mat z = DepthImage::from_disparity(moto_disp).to_metric_depth(g);
    cv::Mat mm;
    z(cv::Rect(360, 240, 24, 16)).convertTo(mm, CV_16U, 1000.0);  // inf saturates to 65535
    cv::imwrite(seed("metric_png", "motorcycle_mm_24x16.png").string(), mm);
    cv::imwrite(seed("metric_png", "left_gray_24x16.png").string(), moto_left(cv::Rect(360, 240, 24, 16)));
    cv::imwrite(seed("metric_png", "left_colour_16x12.png").string(), moto_left_colour(cv::Rect(360, 240, 16, 12)));
  }

  // ---- middlebury ----
  write_bytes(seed("middlebury", "motorcycle_calib.txt"), read_bytes(moto / "calib.txt"));
  write_bytes(seed("middlebury", "calib_ok.txt"), read_bytes(src / "tests/data/bad-inputs/calib_ok.txt"));

  // ---- geometry_yaml ----
  write_geometry_yaml(seed("geometry_yaml", "motorcycle.yml").string(), moto_g);
  write_geometry_yaml(seed("geometry_yaml", "motorcycle_64x43.yml").string(), moto_g.scaled(64, 43));

  // ---- opencv_calib: Motorcycle's cameras scaled to 64x43, T in metres; YAML, XML, JSON ----
  {
    const StereoGeometry g = moto_g.scaled(64, 43);
    const cv::Mat M1 = (cv::Mat_<double>(3, 3) << g.focal_px, 0, g.cx_px, 0, g.focal_px, g.cy_px, 0, 0, 1);
    const cv::Mat M2 = (cv::Mat_<double>(3, 3) << g.focal_px, 0, g.cx_px + g.doffs_px, 0, g.focal_px, g.cy_px, 0, 0, 1);
    const cv::Mat D1 = (cv::Mat_<double>(1, 5) << 0.01, -0.001, 0, 0, 0);
    const cv::Mat D2 = cv::Mat::zeros(1, 5, CV_64F);
    cv::Mat R;
    cv::Rodrigues(cv::Vec3d(0.002, -0.01, 0.001), R);
    const cv::Mat T = (cv::Mat_<double>(3, 1) << -g.baseline_m, 0.0005, 0.0);
    for (const char* ext : {".yml", ".xml", ".json"}) {
      const std::string path = seed("opencv_calib", std::string("motorcycle_64x43") + ext).string();
      cv::FileStorage fs(path, cv::FileStorage::WRITE);
      fs << "image_width" << g.width << "image_height" << g.height;
      fs << "M1" << M1 << "D1" << D1 << "M2" << M2 << "D2" << D2 << "R" << R << "T" << T;
    }
    // The same with imageSize and 8 coefficients, T in millimetres (fuzz_opencv_calib reads T as
    // mm when the input's last byte is odd: the file ends with a comment ending in '1').
    const std::string path = seed("opencv_calib", "imagesize_d8.yml").string();
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "imageSize" << cv::Size(64, 43);
    const cv::Mat D8 = (cv::Mat_<double>(1, 8) << 0.01, -0.001, 0, 0, 0, 0.0001, 0, 0);
    const cv::Mat Tmm = T * 1000.0;
    fs << "M1" << M1 << "D1" << D8 << "M2" << M2 << "D2" << D8 << "R" << R << "T" << Tmm;
    fs.release();
    std::string text = read_bytes(path);
    text += "# T in millimetres: 1";
    write_bytes(path, text);
  }

  // ---- opencv_calib, XML shapes at the reader's bounds (docs/formats.md, "Limits"): nesting at
  // and beyond 32 levels below <opencv_storage> (OpenCV's recursive parser overflowed its stack
  // on 22 000), many keys in one map and many values in one sequence (both were read in
  // quadratic time); each within the fuzzers' 16 KiB inputs ----
  {
    const std::string xml = read_bytes(seed("opencv_calib", "motorcycle_64x43.xml"));
    const size_t close = xml.rfind("</opencv_storage>");
    auto with_body = [&](const std::string& body) { return xml.substr(0, close) + body + "\n" + xml.substr(close); };
    auto nested = [](int levels, bool closed) {
      std::string open, end;
      for (int i = 0; i < levels; ++i) {
        open += "<n>";
        if (closed) end += "</n>";
      }
      return open + "1" + end;
    };
    write_bytes(seed("opencv_calib", "xml_nesting_32.xml"), with_body(nested(32, true)));
    write_bytes(seed("opencv_calib", "xml_nesting_33.xml"), with_body(nested(33, true)));
    write_bytes(seed("opencv_calib", "xml_nesting_4000_open.xml"), with_body(nested(4000, false)));
    std::string keys;
    for (int i = 0; i < 1000; ++i) keys += "<k" + std::to_string(i) + ">1</k" + std::to_string(i) + ">";
    write_bytes(seed("opencv_calib", "xml_map_1000_keys.xml"), with_body(keys));
    std::string values = "<s>";
    for (int i = 0; i < 6000; ++i) values += "1 ";
    write_bytes(seed("opencv_calib", "xml_seq_6000.xml"), with_body(values + "</s>"));
  }

  // ---- config: the defaults as depthavoid config prints them, and a short one ----
  {
    FileConfig defaults;
    write_bytes(seed("config", "defaults.yaml"), config_to_yaml(defaults));
    write_bytes(seed("config", "short.yaml"),
                "corridor:\n  decision_distance_m: 20\n  radius_m: 1.0\n  model: paper\n"
                "stages:\n  speck:\n    min_segment_size: 50\n    connectivity: 4\n"
                "selection:\n  target_distance_m: 20\n  ring: {step1_spacing_px: 3, step2_radius_px: 24}\n"
                "matcher:\n  algorithm: \"bm\"\nmount:\n  R_vehicle_cam: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n");
  }

  // ---- chain: Motorcycle downscaled to 32x22, Aloe's crop; safe and paper model ----
  {
    const DepthImage d = DepthImage::from_disparity(moto_small);
    cv::Mat gray;
    cv::resize(moto_left, gray, cv::Size(32, 22), 0, 0, cv::INTER_AREA);
    const DepthImage a = DepthImage::from_disparity(aloe_crop);
    cv::Mat agray(14, 20, CV_8UC1, cv::Scalar(200));
    write_bytes(seed("chain", "motorcycle_safe"), chain_input(d, gray, 4 | 8 | 16, 60, 40, 3, {128, 128, 160}));
    write_bytes(seed("chain", "motorcycle_paper"),
                chain_input(d, gray, 1 | 4 | 8 | 16 | 32, 60, 40, 2, {128, 128, 128}));
    write_bytes(seed("chain", "motorcycle_pose_goal"),
                chain_input(d, gray, 4 | 16 | 64 | 128, 30, 20, 3, {140, 120, 170}));
    write_bytes(seed("chain", "aloe_outside"), chain_input(a, agray, 2 | 8, 20, 10, 1, {128, 128, 128}));
  }
  std::cout << "seeds written to " << out_dir << "\n";
  return 0;
}
