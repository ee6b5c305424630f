#pragma once
// Calibration files: Middlebury calib.txt, the parameters of an OpenCV stereo calibration (as
// cv::stereoCalibrate users write it: M1 D1 M2 D2 R T) and a short YAML of the project's own.
// Part of depthavoid::io, which reads the files and rectifies nothing (no OpenCV calib3d): a
// calibration told by content, with the rectification of an OpenCV rig, is depthavoid::stereo's
// (depthavoid/stereo/calibration.hpp: Calibration, load_calibration,
// read_opencv_stereo_calibration).

#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

/// The unit of an OpenCV stereo calibration's translation T (OpenCV itself keeps whatever unit
/// the calibration target was measured in; many tools use millimetres).
enum class LengthUnit { kMetre, kMillimetre };
const char* to_string(LengthUnit unit);
/// "m" or "mm"; throws Error naming `what` otherwise.
LengthUnit length_unit_from_string(const std::string& text, const char* what);

/// Every geometry read (and the rectified geometry of an OpenCV stereo calibration) is checked
/// for plausibility, an Error naming the value and the likely unit mistake otherwise: a baseline within [kMinBaselineM, kMaxBaselineM] and a
/// focal length within [1/kFocalFactor, kFocalFactor] × the larger image side (a horizontal field
/// of view of about 6°–157° at 4:3).
constexpr double kMinBaselineM = 0.001;  ///< 1 mm
constexpr double kMaxBaselineM = 5.0;    ///< 5 m
constexpr double kFocalFactor = 10.0;
/// ... and |doffs| at most kDoffsFactor x the image width (the right principal point lies
/// within one image width of the left's).
constexpr double kDoffsFactor = 1.0;
/// An XML calibration holds at most this many elements (and nests them at most kMaxYamlDepth
/// levels below <opencv_storage>); both are checked before cv::FileStorage parses the text.
constexpr long kMaxXmlElements = 1 << 14;

/// An OpenCV stereo calibration as its file gives it, before rectification: cv::stereoCalibrate's
/// outputs (X2 = R·X1 + T, camera 1 the left one) as CV_64F matrices of finite values.
struct OpenCvStereoParameters {
  cv::Mat M1, M2;       ///< 3x3 camera matrices
  cv::Mat D1, D2;       ///< 1xN distortion coefficients, N = 4, 5, 8, 12 or 14
  cv::Mat R;            ///< 3x3 rotation
  cv::Mat T;            ///< 3x1 translation, in translation_unit
  cv::Size image_size;  ///< of the images calibrated, each side in [1, kMaxImageSide]
  LengthUnit translation_unit = LengthUnit::kMetre;
  /// 1 for metres, 1e-3 for millimetres (rectify_rig's metres_per_t_unit).
  double metres_per_t_unit() const { return translation_unit == LengthUnit::kMillimetre ? 1e-3 : 1.0; }
};

/// OpenCV FileStorage (YAML/XML) with M1 D1 M2 D2 R T, and the image size as image_width /
/// image_height, width / height or imageSize — or, when the file has none, `image_size`.
/// YAML and JSON are read by the io part's YAML reader (yaml.hpp), XML by cv::FileStorage; every
/// matrix header is checked against the values its data holds before it is read, D1 and D2
/// must have 4, 5, 8, 12 or 14 coefficients, every value must be finite. gzip is refused.
/// `translation_unit` is the unit of T (metres unless the file's tool used millimetres). The rig
/// is not rectified here: read_opencv_stereo_calibration (depthavoid/stereo/calibration.hpp)
/// does that and checks the rectified geometry's plausibility.
OpenCvStereoParameters read_opencv_stereo_parameters(const std::string& path, cv::Size image_size = {},
                                                     LengthUnit translation_unit = LengthUnit::kMetre);

/// Reads a Middlebury 2014 `calib.txt` (cam0, cam1, doffs, baseline in mm, width, height).
/// Throws Error for a missing file or a missing/malformed field.
StereoGeometry read_middlebury_calibration(const std::string& path);

/// The project's own YAML: focal_px, cx_px, cy_px, baseline_m, doffs_px, width, height.
StereoGeometry read_geometry_yaml(const std::string& path);
void write_geometry_yaml(const std::string& path, const StereoGeometry& geometry);

}  // namespace depthavoid
