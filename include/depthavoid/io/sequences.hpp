#pragma once
// StereoCamera sources on disk (docs/usage.md, `depthavoid sequence`): depth files, and the image
// reader of the disk sources. Part of depthavoid::io; the image pairs matched by a StereoMatcher
// are depthavoid::stereo's ImagePairSequence (depthavoid/stereo/image_pair_sequence.hpp).

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// A camera over depth files on disk: DIR/depth/* (.pfm, .png KITTI, .dimg) and, optionally,
/// left images DIR/left/<same stem>.png. Without a left image the frame's left image is a flat
/// dark gray image (sky detection then finds nothing, tracking has nothing to follow).
class DepthFileSequence : public StereoCamera {
 public:
  DepthFileSequence(const std::string& dir, const StereoGeometry& geometry, double fps = 10.0);
  const StereoGeometry& geometry() const override { return geometry_; }
  bool next(StereoFrame& frame) override;
  size_t size() const { return depth_.size(); }

 private:
  StereoGeometry geometry_;
  std::vector<std::string> depth_, left_;
  double fps_;
  size_t index_ = 0;
};

/// Reads an image file (8-bit, gray or colour kept as is); throws Error with the path when it
/// is missing or unreadable.
cv::Mat read_image(const std::string& path);

}  // namespace depthavoid
