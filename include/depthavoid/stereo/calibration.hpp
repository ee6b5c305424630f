#pragma once
// A calibration ready for matching: a calibration file of any of the three formats told by
// content (load_calibration), and an OpenCV stereo calibration with the maps that rectify its raw
// pairs (read_opencv_stereo_calibration). Part of depthavoid::stereo: the files are read by
// depthavoid::io (depthavoid/io/calibration.hpp, which this includes), the rectification is
// depthavoid/stereo/rectifier.hpp (OpenCV calib3d).

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/stereo/rectifier.hpp"

namespace depthavoid {

/// A calibration as read from a file: the rectified geometry and, for a raw (unrectified)
/// rig, the maps that rectify its images.
struct Calibration {
  StereoGeometry geometry;
  std::optional<StereoRectifier> rectifier;
  std::string format;  ///< "middlebury", "opencv-stereo" or "depthavoid"
};

/// read_opencv_stereo_parameters (depthavoid/io/calibration.hpp: the file, its checks and its
/// errors), then the rig rectified by rectify_rig and its rectified geometry checked for
/// plausibility as every reader's (the Error names the likely unit of T). `alpha` is
/// cv::stereoRectify's free scaling (0: only valid pixels; 1: all pixels; -1: OpenCV's default);
/// `translation_unit` the unit of T (metres unless the file's tool used millimetres).
Calibration read_opencv_stereo_calibration(const std::string& path, cv::Size image_size = {}, double alpha = 0.0,
                                           LengthUnit translation_unit = LengthUnit::kMetre);

/// Any of the three, by content: a text with "cam0=" is Middlebury's (read_middlebury_calibration),
/// one with "M1" an OpenCV stereo calibration (read_opencv_stereo_calibration with alpha 0), one
/// with "focal_px" the project's (read_geometry_yaml). Throws Error (only Error) for a missing,
/// unrecognised, malformed or too large (> kMaxTextFileBytes) file, a duplicated key, an
/// implausible geometry, or a calibration for another size than a non-empty `image_size`.
/// `translation_unit` applies to OpenCV stereo files (Middlebury's baseline is millimetres and
/// the project's `baseline_m` metres by definition).
Calibration load_calibration(const std::string& path, cv::Size image_size = {},
                             LengthUnit translation_unit = LengthUnit::kMetre);

}  // namespace depthavoid
