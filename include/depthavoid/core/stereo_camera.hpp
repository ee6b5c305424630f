#pragma once
// StereoCamera — the adapter interface between a stereo source and the avoider (docs/usage.md).
//
// An adapter yields frames (rectified left image, depth image, timestamp) and its geometry.
// Implementations: ReplayCamera (in-memory frames, below); stereo matching of image pairs, files
// on disk and the simulator come as further adapters.

#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// One frame of a stereo source.
struct StereoFrame {
  cv::Mat left;              ///< rectified left image (8-bit gray or BGR)
  DepthImage depth;          ///< depth image of the left image, raw d = 16·δ
  double timestamp_s = 0.0;  ///< s
};

/// A source of stereo frames. Implementations need not be thread-safe.
class StereoCamera {
 public:
  virtual ~StereoCamera() = default;
  /// The rectified geometry of the frames this camera yields.
  virtual const StereoGeometry& geometry() const = 0;
  /// Fills `frame` with the next frame; false at the end of the stream (frame untouched).
  /// Throws Error when a frame cannot be produced (unreadable file, matcher failure).
  virtual bool next(StereoFrame& frame) = 0;
};

/// Replays frames held in memory, in order (tests, recorded data).
class ReplayCamera : public StereoCamera {
 public:
  /// Throws Error when a frame's depth or left image does not match the geometry's size.
  ReplayCamera(const StereoGeometry& geometry, std::vector<StereoFrame> frames)
      : geometry_(geometry), frames_(std::move(frames)) {
    geometry_.validate();
    for (size_t i = 0; i < frames_.size(); ++i) {
      const StereoFrame& f = frames_[i];
      DepthImage::check_raw(f.depth.mat(), "ReplayCamera: frame depth");
      if (f.depth.width() != geometry_.width || f.depth.height() != geometry_.height ||
          f.left.size() != f.depth.size()) {
        detail::fail("ReplayCamera: frame ", i, " has depth ", f.depth.width(), "x", f.depth.height(), " and left ",
                     f.left.cols, "x", f.left.rows, "; the geometry is ", geometry_.width, "x", geometry_.height);
      }
    }
  }

  const StereoGeometry& geometry() const override { return geometry_; }

  bool next(StereoFrame& frame) override {
    if (index_ >= frames_.size()) return false;
    frame = frames_[index_++];
    return true;
  }

  /// Starts the replay over.
  void rewind() { index_ = 0; }
  size_t size() const { return frames_.size(); }

 private:
  StereoGeometry geometry_;
  std::vector<StereoFrame> frames_;
  size_t index_ = 0;
};

}  // namespace depthavoid
