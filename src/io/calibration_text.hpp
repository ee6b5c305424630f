#pragma once
// Internal to the library (not installed): what depthavoid::stereo's calibration readers
// (src/stereo/calibration.cpp) use of the io part's: the readers of calibration.hpp on a text
// already read (load_calibration reads the file once and tells its format by content), the
// plausibility check of a rectified OpenCV rig, and OpenCV's exception messages on one line.
// Defined in calibration.cpp.

#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"

namespace depthavoid::detail {

/// read_middlebury_calibration, read_geometry_yaml and read_opencv_stereo_parameters of the
/// text of the file `path` (at most kMaxTextFileBytes, as read_text_file reads it).
StereoGeometry read_middlebury_calibration_text(const std::string& path, const std::string& text);
StereoGeometry read_geometry_yaml_text(const std::string& path, const std::string& text);
OpenCvStereoParameters read_opencv_stereo_parameters_text(const std::string& path, const std::string& text,
                                                          cv::Size image_size, LengthUnit translation_unit);

/// The plausibility check of every reader (calibration.hpp) on the rectified geometry of the
/// OpenCV stereo calibration `path`, whose T is in `translation_unit`: throws Error naming the
/// file and the likely unit mistake of T.
void require_plausible_rectified(const StereoGeometry& geometry, const std::string& path, LengthUnit translation_unit);

/// cv::Exception::what() spans lines and names OpenCV's own sources; this keeps the message, on
/// one line ("line N: ..." for a parse error).
std::string opencv_message(const cv::Exception& e);

}  // namespace depthavoid::detail
