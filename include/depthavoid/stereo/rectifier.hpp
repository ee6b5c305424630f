#pragma once
// Rectification of a calibrated, unrectified stereo rig (OpenCV calib3d): cv::stereoRectify with
// CALIB_ZERO_DISPARITY, then cv::initUndistortRectifyMap. Part of depthavoid::stereo; the
// calibration files that describe a rig are read by depthavoid/io/calibration.hpp and rectified
// by depthavoid/stereo/calibration.hpp.

#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// Undistortion + rectification maps of a calibrated stereo rig.
struct StereoRectifier {
  cv::Mat left_map_x, left_map_y, right_map_x, right_map_y;
  /// Remaps a raw pair to the rectified pair of the geometry (bilinear).
  void rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left, cv::Mat& right) const;
};

/// A rig rectified: the geometry of the rectified pair and the maps that produce it.
struct RectifiedRig {
  StereoGeometry geometry;
  StereoRectifier rectifier;
};

/// Rectifies the rig M1 D1 M2 D2 R T (cv::stereoCalibrate's outputs, 64-bit) for images of
/// `size`: `alpha` is cv::stereoRectify's free scaling (0: only valid pixels; 1: all pixels),
/// `metres_per_t_unit` turns T's unit into metres (1e-3 for millimetres). Throws Error for a
/// vertical rig (`what` names the source, e.g. the file). The geometry is validated, not
/// checked for plausibility (the calibration readers do that).
RectifiedRig rectify_rig(const cv::Mat& M1, const cv::Mat& D1, const cv::Mat& M2, const cv::Mat& D2, const cv::Mat& R,
                         const cv::Mat& T, cv::Size size, double alpha, double metres_per_t_unit,
                         const std::string& what);

}  // namespace depthavoid
