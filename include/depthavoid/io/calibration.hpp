#pragma once
// Calibration files: Middlebury calib.txt, an OpenCV stereo calibration (as cv::stereoCalibrate
// users write it: M1 D1 M2 D2 R T) with rectification, and a short YAML of the project's own.
// Part of depthavoid::io; the rectification itself is depthavoid/stereo/rectifier.hpp.

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/stereo/rectifier.hpp"

namespace depthavoid {

/// A calibration as read from a file: the rectified geometry and, for a raw (unrectified)
/// rig, the maps that rectify its images.
struct Calibration {
  StereoGeometry geometry;
  std::optional<StereoRectifier> rectifier;
  std::string format;  ///< "middlebury", "opencv-stereo" or "depthavoid"
};

/// The unit of an OpenCV stereo calibration's translation T (OpenCV itself keeps whatever unit
/// the calibration target was measured in; many tools use millimetres).
enum class LengthUnit { kMetre, kMillimetre };
const char* to_string(LengthUnit unit);
/// "m" or "mm"; throws Error naming `what` otherwise.
LengthUnit length_unit_from_string(const std::string& text, const char* what);

/// Every reader checks that the geometry is plausible and throws Error naming the value and
/// the likely unit mistake otherwise: a baseline within [kMinBaselineM, kMaxBaselineM] and a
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

/// OpenCV FileStorage (YAML/XML) with M1 D1 M2 D2 R T, and the image size as image_width /
/// image_height, width / height or imageSize — or, when the file has none, `image_size`.
/// YAML and JSON are read by the io part's YAML reader (yaml.hpp), XML by cv::FileStorage; every
/// matrix header is checked against the values its data holds before it is read, D1 and D2
/// must have 4, 5, 8, 12 or 14 coefficients, every value must be finite. gzip is refused.
/// `alpha` is cv::stereoRectify's free scaling (0: only valid pixels; 1: all pixels);
/// `translation_unit` the unit of T (metres unless the file's tool used millimetres).
Calibration read_opencv_stereo_calibration(const std::string& path, cv::Size image_size = {}, double alpha = 0.0,
                                           LengthUnit translation_unit = LengthUnit::kMetre);

/// Reads a Middlebury 2014 `calib.txt` (cam0, cam1, doffs, baseline in mm, width, height).
/// Throws Error for a missing file or a missing/malformed field.
StereoGeometry read_middlebury_calibration(const std::string& path);

/// The project's own YAML: focal_px, cx_px, cy_px, baseline_m, doffs_px, width, height.
StereoGeometry read_geometry_yaml(const std::string& path);
void write_geometry_yaml(const std::string& path, const StereoGeometry& geometry);

/// Any of the three, by content. Throws Error (only Error) for a missing, unrecognised, malformed
/// or too large (> kMaxTextFileBytes) file, a duplicated key, or an implausible geometry. `translation_unit` applies to OpenCV stereo files (Middlebury's
/// baseline is millimetres and the project's `baseline_m` metres by definition).
Calibration load_calibration(const std::string& path, cv::Size image_size = {},
                             LengthUnit translation_unit = LengthUnit::kMetre);

}  // namespace depthavoid
