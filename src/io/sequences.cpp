// The disk adapters: depth files as a StereoCamera source, and the image reader (sequences.hpp).

#include "depthavoid/io/sequences.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>

#include <opencv2/imgcodecs.hpp>

#include "depthavoid/io/depth_io.hpp"
#include "directory.hpp"
#include "png_reader.hpp"

namespace depthavoid {
namespace fs = std::filesystem;

std::vector<std::string> detail::sorted_files(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file()) out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

void detail::require_dir(const fs::path& dir) {
  if (!fs::is_directory(dir)) detail::fail("'", dir.string(), "' is not a directory");
}

cv::Mat read_image(const std::string& path) {
  if (!fs::is_regular_file(path)) detail::fail("cannot read image '", path, "': no such file");
  cv::Mat m;
  // A PNG goes through the bounded decoder: cv::imread allocates what the IHDR declares (up to
  // 2^30 px) before it looks at the data.
  // Other formats are left to OpenCV's own limit.
  bool png = false;
  {
    char signature[8] = {};
    std::ifstream in(path, std::ios::binary);
    in.read(signature, 8);
    png = in.gcount() == 8 && std::memcmp(signature, "\x89PNG\r\n\x1a\n", 8) == 0;
  }
  try {
    m = png ? detail::read_png_bounded(path) : cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    detail::fail("cannot read image '", path, "': ", e.err);
  } catch (const std::bad_alloc&) {
    detail::fail("cannot read image '", path, "': out of memory");
  }
  if (m.empty()) detail::fail("cannot read image '", path, "': not a readable image");
  if (m.cols > kMaxImageSide || m.rows > kMaxImageSide) {
    detail::fail("image '", path, "' is ", m.cols, "x", m.rows, " px, larger than ", kMaxImageSide, "x", kMaxImageSide);
  }
  if (m.depth() != CV_8U) {
    detail::fail("image '", path, "' is not 8-bit (depth ", m.depth(), "); expected an 8-bit camera image");
  }
  return m;
}

DepthFileSequence::DepthFileSequence(const std::string& dir, const StereoGeometry& geometry, double fps)
    : geometry_(geometry), fps_(fps) {
  geometry_.validate();
  if (!(fps > 0) || !std::isfinite(fps)) detail::fail("DepthFileSequence: fps = ", fps, " must be > 0");
  const fs::path root(dir);
  detail::require_dir(root / "depth");
  depth_ = detail::sorted_files(root / "depth");
  if (depth_.empty()) detail::fail("DepthFileSequence: '", (root / "depth").string(), "' holds no files");
  for (const std::string& d : depth_) {
    const fs::path l = root / "left" / fs::path(d).filename().replace_extension(".png");
    left_.push_back(fs::is_regular_file(l) ? l.string() : std::string());
  }
}

bool DepthFileSequence::next(StereoFrame& frame) {
  if (index_ >= depth_.size()) return false;
  DepthImage depth = load_depth_image(depth_[index_]);
  if (depth.width() != geometry_.width || depth.height() != geometry_.height) {
    detail::fail("depth file '", depth_[index_], "' is ", depth.width(), "x", depth.height(),
                 " but the calibration is for ", geometry_.width, "x", geometry_.height);
  }
  frame.left = left_[index_].empty() ? cv::Mat(depth.height(), depth.width(), CV_8UC1, cv::Scalar(64))
                                     : read_image(left_[index_]);
  if (frame.left.size() != depth.size()) {
    detail::fail("left image '", left_[index_], "' is ", frame.left.cols, "x", frame.left.rows,
                 " but its depth file is ", depth.width(), "x", depth.height());
  }
  frame.depth = depth;
  frame.timestamp_s = static_cast<double>(index_) / fps_;
  ++index_;
  return true;
}

}  // namespace depthavoid
