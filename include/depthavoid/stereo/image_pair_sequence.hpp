#pragma once
// Image pairs on disk as a StereoCamera (docs/usage.md, `depthavoid sequence`): raw or rectified
// pairs, rectified when a rectifier is given, matched by a StereoMatcher. Part of
// depthavoid::stereo; the depth files on disk and the image reader are depthavoid::io's
// (depthavoid/io/sequences.hpp).

#include <optional>
#include <string>
#include <vector>

#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/stereo/rectifier.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"

namespace depthavoid {

/// A camera over image pairs on disk: DIR/left/* and DIR/right/* with the same file names
/// (sorted by name), rectified by `rectifier` when given (raw pairs of an OpenCV stereo
/// calibration), matched by a StereoMatcher. Timestamps: index / fps.
class ImagePairSequence : public StereoCamera {
 public:
  ImagePairSequence(const std::string& dir, const StereoGeometry& geometry, const StereoMatcherConfig& matcher = {},
                    double fps = 10.0, std::optional<StereoRectifier> rectifier = std::nullopt);
  const StereoGeometry& geometry() const override { return geometry_; }
  bool next(StereoFrame& frame) override;
  size_t size() const { return left_.size(); }

 private:
  StereoGeometry geometry_;
  StereoMatcher matcher_;
  std::vector<std::string> left_, right_;
  double fps_;
  std::optional<StereoRectifier> rectifier_;
  size_t index_ = 0;
};

}  // namespace depthavoid
