// Image pairs on disk as a StereoCamera source (image_pair_sequence.hpp).

#include "depthavoid/stereo/image_pair_sequence.hpp"

#include <cmath>
#include <filesystem>
#include <utility>

#include <opencv2/core.hpp>

#include "../io/directory.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/io/sequences.hpp"

namespace depthavoid {
namespace fs = std::filesystem;

ImagePairSequence::ImagePairSequence(const std::string& dir, const StereoGeometry& geometry,
                                     const StereoMatcherConfig& matcher, double fps,
                                     std::optional<StereoRectifier> rectifier)
    : geometry_(geometry), matcher_(geometry, matcher), fps_(fps), rectifier_(std::move(rectifier)) {
  if (!(fps > 0) || !std::isfinite(fps)) detail::fail("ImagePairSequence: fps = ", fps, " must be > 0");
  const fs::path root(dir);
  detail::require_dir(root / "left");
  detail::require_dir(root / "right");
  left_ = detail::sorted_files(root / "left");
  for (const std::string& l : left_) {
    const fs::path r = root / "right" / fs::path(l).filename();
    if (!fs::is_regular_file(r)) detail::fail("ImagePairSequence: '", l, "' has no right image '", r.string(), "'");
    right_.push_back(r.string());
  }
  if (left_.empty()) detail::fail("ImagePairSequence: '", (root / "left").string(), "' holds no images");
}

bool ImagePairSequence::next(StereoFrame& frame) {
  if (index_ >= left_.size()) return false;
  cv::Mat left = read_image(left_[index_]);
  cv::Mat right = read_image(right_[index_]);
  if (rectifier_) {
    cv::Mat l, r;
    rectifier_->rectify(left, right, l, r);
    left = l;
    right = r;
  }
  frame.depth = matcher_.compute(left, right);
  frame.left = left;
  frame.timestamp_s = static_cast<double>(index_) / fps_;
  ++index_;
  return true;
}

}  // namespace depthavoid
