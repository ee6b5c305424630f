// Calibration readers (calibration.hpp).

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include "depthavoid/io/calibration.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {
namespace {

/// The plausibility check of every reader: `baseline_hint` says what a baseline out of range
/// probably means in this format (too small, too large).
void require_plausible(const StereoGeometry& g, const std::string& path, const char* too_small_hint,
                       const char* too_large_hint) {
  if (g.baseline_m < kMinBaselineM) {
    detail::fail("calibration '", path, "': baseline ", g.baseline_m, " m is below ", kMinBaselineM * 1e3,
                 " mm: ", too_small_hint);
  }
  if (g.baseline_m > kMaxBaselineM) {
    detail::fail("calibration '", path, "': baseline ", g.baseline_m, " m is above ", kMaxBaselineM, " m: ",
                 too_large_hint);
  }
  const double side = std::max(g.width, g.height);
  const double hfov_deg = 2.0 * std::atan(0.5 * g.width / g.focal_px) * 180.0 / 3.14159265358979323846;
  if (g.focal_px < side / kFocalFactor) {
    detail::fail("calibration '", path, "': focal length ", g.focal_px, " px is below 1/", kFocalFactor, " of the ",
                 g.width, "x", g.height, " image (a ", hfov_deg,
                 " deg field of view): is it in millimetres, or the calibration of a smaller image?");
  }
  if (g.focal_px > side * kFocalFactor) {
    detail::fail("calibration '", path, "': focal length ", g.focal_px, " px is above ", kFocalFactor, " x the ",
                 g.width, "x", g.height, " image (a ", hfov_deg,
                 " deg field of view): is it the calibration of a larger image?");
  }
}

}  // namespace

StereoGeometry read_middlebury_calibration(const std::string& path) {
  std::ifstream in(path);
  if (!in) detail::fail("cannot open calibration '", path, "' (missing or unreadable)");
  std::map<std::string, std::string> fields;
  std::string line;
  while (std::getline(in, line)) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    fields[line.substr(0, eq)] = line.substr(eq + 1);
  }
  auto field = [&](const char* name) -> const std::string& {
    const auto it = fields.find(name);
    if (it == fields.end()) detail::fail("calibration '", path, "' has no field '", name, "'");
    return it->second;
  };
  auto number = [&](const char* name) {
    const std::string& text = field(name);
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(text, &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    // Only trailing white space (e.g. the '\r' of a CRLF file) may follow the number.
    if (used == 0 || text.find_first_not_of(" \t\r", used) != std::string::npos) {
      detail::fail("calibration '", path, "': field '", name, "' = '", text, "' is not a number");
    }
    return v;
  };
  auto size = [&](const char* name) {
    const double v = number(name);
    if (!(v >= 1 && v <= (1 << 15) && v == std::floor(v))) {
      detail::fail("calibration '", path, "': field '", name, "' = ", v,
                   " must be a whole number of px in [1, 32768]");
    }
    return static_cast<int>(v);
  };
  // cam0=[f 0 cx; 0 f cy; 0 0 1]
  std::string cam0 = field("cam0");
  for (char& c : cam0) {
    if (c == '[' || c == ']' || c == ';') c = ' ';
  }
  std::istringstream k(cam0);
  double m[9];
  for (double& v : m) {
    if (!(k >> v)) detail::fail("calibration '", path, "': cam0 is not a 3x3 matrix");
  }
  StereoGeometry g;
  g.focal_px = m[0];
  g.cx_px = m[2];
  g.cy_px = m[5];
  g.baseline_m = number("baseline") * 1e-3;  // Middlebury gives mm
  g.doffs_px = number("doffs");
  g.width = size("width");
  g.height = size("height");
  g.validate();
  require_plausible(g, path, "Middlebury's baseline is in millimetres; is the value in metres?",
                    "Middlebury's baseline is in millimetres; is the value in micrometres?");
  return g;
}

}  // namespace depthavoid

// ---- OpenCV stereo calibration and the project's own YAML --------------------------------------

namespace depthavoid {
namespace {

// cv::Exception::what() spans lines and names OpenCV's own sources; this keeps the message. Its
// parsers give "(line): message" or "file(line): message" as func (and their own name as err);
// `added_lines` lines put in front of the file are counted back out of the line number.
std::string opencv_message(const cv::Exception& e, int added_lines) {
  std::string m = e.code == cv::Error::StsParseError && !e.func.empty() ? e.func : e.err;
  const size_t open = m.find('('), close = m.find("): ");
  if (open != std::string::npos && close != std::string::npos && open < close) {
    const std::string digits = m.substr(open + 1, close - open - 1);
    if (!digits.empty() && digits.find_first_not_of("0123456789") == std::string::npos) {
      m = "line " + std::to_string(std::stoi(digits) - added_lines) + ": " + m.substr(close + 3);
    }
  }
  return m;
}

cv::FileStorage open_storage(const std::string& path) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) detail::fail("cannot open calibration '", path, "' (missing or unreadable)");
  const std::string text((std::istreambuf_iterator<char>(probe)), std::istreambuf_iterator<char>());
  // OpenCV reads only YAML that starts with a "%YAML" directive (as it writes it); a plain YAML
  // file, as written by hand, gets one in front. XML, JSON and gzip files open as they are.
  const size_t bom = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  const size_t first = text.find_first_not_of(" \t\r\n", bom);
  const bool plain_yaml = first != std::string::npos && text.compare(first, 5, "%YAML") != 0 &&
                          text.compare(first, 1, "<") != 0 && text.compare(first, 1, "{") != 0 &&
                          text.compare(0, 2, "\x1F\x8B") != 0;
  try {
    cv::FileStorage fs;
    if (plain_yaml) {
      fs.open("%YAML:1.0\n" + text.substr(bom), cv::FileStorage::READ | cv::FileStorage::MEMORY |
                                                    cv::FileStorage::FORMAT_YAML);
    } else {
      fs.open(path, cv::FileStorage::READ);
    }
    if (!fs.isOpened()) detail::fail("calibration '", path, "' is not a YAML/XML file OpenCV can read");
    return fs;
  } catch (const cv::Exception& e) {
    detail::fail("calibration '", path, "' is malformed: ", opencv_message(e, plain_yaml ? 1 : 0));
  }
}

cv::Mat matrix_field(const cv::FileStorage& fs, const char* name, int rows, int cols, const std::string& path,
                     bool allow_other_count = false) {
  cv::Mat m;
  fs[name] >> m;
  if (m.empty()) detail::fail("calibration '", path, "' has no matrix '", name, "'");
  m.convertTo(m, CV_64F);
  if (!allow_other_count && (m.rows != rows || m.cols != cols)) {
    if (static_cast<int>(m.total()) == rows * cols) {
      m = m.reshape(1, rows);
    } else {
      detail::fail("calibration '", path, "': '", name, "' is ", m.rows, "x", m.cols, "; expected ", rows, "x", cols);
    }
  }
  return m;
}

double number_field(const cv::FileStorage& fs, const char* name, const std::string& path) {
  const cv::FileNode n = fs[name];
  if (n.empty() || (!n.isReal() && !n.isInt())) {
    detail::fail("calibration '", path, "' has no number '", name, "'");
  }
  return static_cast<double>(n);
}

}  // namespace

const char* to_string(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMetre: return "m";
    case LengthUnit::kMillimetre: return "mm";
  }
  return "unknown";
}

LengthUnit length_unit_from_string(const std::string& text, const char* what) {
  if (text == "m") return LengthUnit::kMetre;
  if (text == "mm") return LengthUnit::kMillimetre;
  detail::fail(what, " = '", text, "' is not a length unit (m or mm)");
}

Calibration read_opencv_stereo_calibration(const std::string& path, cv::Size image_size, double alpha,
                                           LengthUnit translation_unit) {
  if (translation_unit != LengthUnit::kMetre && translation_unit != LengthUnit::kMillimetre) {
    detail::fail("read_opencv_stereo_calibration: translation_unit = ", static_cast<int>(translation_unit),
                 " is not a LengthUnit");
  }
  cv::FileStorage fs = open_storage(path);
  const cv::Mat M1 = matrix_field(fs, "M1", 3, 3, path), M2 = matrix_field(fs, "M2", 3, 3, path);
  const cv::Mat D1 = matrix_field(fs, "D1", 1, 5, path, true), D2 = matrix_field(fs, "D2", 1, 5, path, true);
  const cv::Mat R = matrix_field(fs, "R", 3, 3, path), T = matrix_field(fs, "T", 3, 1, path);
  cv::Size file_size;
  if (!fs["image_width"].empty()) {
    file_size = {static_cast<int>(number_field(fs, "image_width", path)),
                 static_cast<int>(number_field(fs, "image_height", path))};
  } else if (!fs["width"].empty()) {
    file_size = {static_cast<int>(number_field(fs, "width", path)), static_cast<int>(number_field(fs, "height", path))};
  } else if (!fs["imageSize"].empty()) {
    std::vector<int> s;
    fs["imageSize"] >> s;
    if (s.size() == 2) file_size = {s[0], s[1]};
  }
  if (file_size.area() > 0 && image_size.area() > 0 && file_size != image_size) {
    detail::fail("calibration '", path, "' is for ", file_size.width, "x", file_size.height,
                 " images but the images are ", image_size.width, "x", image_size.height);
  }
  const cv::Size size = file_size.area() > 0 ? file_size : image_size;
  if (size.area() <= 0) {
    detail::fail("calibration '", path, "' gives no image size (image_width/image_height) and none was passed");
  }
  const double t_to_m = translation_unit == LengthUnit::kMillimetre ? 1e-3 : 1.0;
  RectifiedRig rig = rectify_rig(M1, D1, M2, D2, R, T, size, alpha, t_to_m, "calibration '" + path + "'");
  Calibration c;
  c.format = "opencv-stereo";
  c.geometry = rig.geometry;
  require_plausible(c.geometry, path,
                    translation_unit == LengthUnit::kMillimetre
                        ? "T is probably in metres, not millimetres (read it with unit m)"
                        : "T is probably in metres of a tiny rig or in kilometres; check the calibration",
                    translation_unit == LengthUnit::kMillimetre
                        ? "T is probably in micrometres; check the calibration"
                        : "T is probably in millimetres (read it with unit mm: --calib-unit mm, "
                          "LengthUnit::kMillimetre)");
  c.rectifier = std::move(rig.rectifier);
  return c;
}

StereoGeometry read_geometry_yaml(const std::string& path) {
  cv::FileStorage fs = open_storage(path);
  StereoGeometry g;
  g.focal_px = number_field(fs, "focal_px", path);
  g.cx_px = number_field(fs, "cx_px", path);
  g.cy_px = number_field(fs, "cy_px", path);
  g.baseline_m = number_field(fs, "baseline_m", path);
  g.doffs_px = fs["doffs_px"].empty() ? 0.0 : number_field(fs, "doffs_px", path);
  g.width = static_cast<int>(number_field(fs, "width", path));
  g.height = static_cast<int>(number_field(fs, "height", path));
  g.validate();
  require_plausible(g, path, "baseline_m is in metres; is the value in kilometres?",
                    "baseline_m is in metres; is the value in millimetres?");
  return g;
}

void write_geometry_yaml(const std::string& path, const StereoGeometry& g) {
  g.validate();
  cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  if (!fs.isOpened()) detail::fail("cannot open '", path, "' for writing");
  fs << "focal_px" << g.focal_px << "cx_px" << g.cx_px << "cy_px" << g.cy_px << "baseline_m" << g.baseline_m
     << "doffs_px" << g.doffs_px << "width" << g.width << "height" << g.height;
}

Calibration load_calibration(const std::string& path, cv::Size image_size, LengthUnit translation_unit) {
  std::ifstream in(path);
  if (!in) detail::fail("cannot open calibration '", path, "' (missing or unreadable)");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Calibration c;
  if (text.find("cam0=") != std::string::npos) {
    c.geometry = read_middlebury_calibration(path);
    c.format = "middlebury";
  } else if (text.find("M1") != std::string::npos) {
    return read_opencv_stereo_calibration(path, image_size, 0.0, translation_unit);
  } else if (text.find("focal_px") != std::string::npos) {
    c.geometry = read_geometry_yaml(path);
    c.format = "depthavoid";
  } else {
    detail::fail("calibration '", path, "' is in no known format (Middlebury calib.txt, OpenCV stereo "
                 "M1/D1/M2/D2/R/T, or depthavoid focal_px/cx_px/cy_px/baseline_m)");
  }
  if (image_size.area() > 0 && (image_size.width != c.geometry.width || image_size.height != c.geometry.height)) {
    detail::fail("calibration '", path, "' is for ", c.geometry.width, "x", c.geometry.height,
                 " images but the images are ", image_size.width, "x", image_size.height);
  }
  return c;
}

}  // namespace depthavoid
