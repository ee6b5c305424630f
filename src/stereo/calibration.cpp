// Calibrations for matching (calibration.hpp): the io part reads the files
// (src/io/calibration.cpp), this rectifies an OpenCV stereo rig and tells a file's format by
// content. Only Error escapes (docs/formats.md, "Limits and what the readers reject").

#include "depthavoid/stereo/calibration.hpp"

#include <new>
#include <string>
#include <utility>

#include "../io/calibration_text.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/io/yaml.hpp"

namespace depthavoid {
namespace {

// The rig of the file `path` rectified (alpha: cv::stereoRectify's free scaling), its rectified
// geometry checked for plausibility.
Calibration rectified(const std::string& path, const OpenCvStereoParameters& p, double alpha) {
  const std::string what = "calibration '" + path + "'";
  const cv::Size size = p.image_size;
  RectifiedRig rig;
  try {
    rig = rectify_rig(p.M1, p.D1, p.M2, p.D2, p.R, p.T, size, alpha, p.metres_per_t_unit(), what);
  } catch (const Error& e) {
    const std::string m = std::string(e.what()).substr(12);
    if (m.rfind(what, 0) == 0) throw;
    detail::fail(what, ": ", m);
  } catch (const cv::Exception& e) {
    detail::fail(what, ": OpenCV cannot rectify this rig: ", detail::opencv_message(e));
  } catch (const std::bad_alloc&) {
    detail::fail(what, ": out of memory for the rectification maps of ", size.width, "x", size.height, " images");
  }
  Calibration c;
  c.format = "opencv-stereo";
  c.geometry = rig.geometry;
  detail::require_plausible_rectified(c.geometry, path, p.translation_unit);
  c.rectifier = std::move(rig.rectifier);
  return c;
}

}  // namespace

Calibration read_opencv_stereo_calibration(const std::string& path, cv::Size image_size, double alpha,
                                           LengthUnit translation_unit) {
  if (!(alpha >= -1.0 && alpha <= 1.0)) {  // -1: OpenCV's default scaling; 0..1 otherwise
    detail::fail("read_opencv_stereo_calibration: alpha = ", alpha, " must be in [-1, 1]");
  }
  return rectified(path, read_opencv_stereo_parameters(path, image_size, translation_unit), alpha);
}

Calibration load_calibration(const std::string& path, cv::Size image_size, LengthUnit translation_unit) {
  const std::string text = read_text_file(path, "calibration");
  Calibration c;
  if (text.find("cam0=") != std::string::npos) {
    c.geometry = detail::read_middlebury_calibration_text(path, text);
    c.format = "middlebury";
  } else if (text.find("M1") != std::string::npos) {
    return rectified(path, detail::read_opencv_stereo_parameters_text(path, text, image_size, translation_unit), 0.0);
  } else if (text.find("focal_px") != std::string::npos) {
    c.geometry = detail::read_geometry_yaml_text(path, text);
    c.format = "depthavoid";
  } else {
    detail::fail("calibration '", path,
                 "' is in no known format (Middlebury calib.txt, OpenCV stereo "
                 "M1/D1/M2/D2/R/T, or depthavoid focal_px/cx_px/cy_px/baseline_m)");
  }
  if (image_size.area() > 0 && (image_size.width != c.geometry.width || image_size.height != c.geometry.height)) {
    detail::fail("calibration '", path, "' is for ", c.geometry.width, "x", c.geometry.height,
                 " images but the images are ", image_size.width, "x", image_size.height);
  }
  return c;
}

}  // namespace depthavoid
