// Calibration readers (calibration.hpp, calibration_text.hpp). Every reader reads at most
// kMaxTextFileBytes, parses the YAML with the io part's own reader (yaml.hpp; OpenCV's FileStorage
// only for XML), checks every matrix against what its data holds before anything is allocated for
// it, and lets only Error escape (docs/formats.md, "Limits and what the readers reject").

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <unordered_set>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration_text.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/yaml.hpp"
#include "text.hpp"

namespace depthavoid {
namespace {

/// The plausibility check of every reader: `too_small_hint` and `too_large_hint` say what a
/// baseline out of range probably means in this format.
void require_plausible_baseline(const StereoGeometry& g, const std::string& path, const char* too_small_hint,
                                const char* too_large_hint) {
  if (g.baseline_m < kMinBaselineM) {
    detail::fail("calibration '", path, "': baseline ", g.baseline_m, " m is below ", kMinBaselineM * 1e3,
                 " mm: ", too_small_hint);
  }
  if (g.baseline_m > kMaxBaselineM) {
    detail::fail("calibration '", path, "': baseline ", g.baseline_m, " m is above ", kMaxBaselineM,
                 " m: ", too_large_hint);
  }
}

void require_plausible(const StereoGeometry& g, const std::string& path, const char* too_small_hint,
                       const char* too_large_hint) {
  require_plausible_baseline(g, path, too_small_hint, too_large_hint);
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
  if (std::abs(g.doffs_px) > kDoffsFactor * g.width) {
    detail::fail("calibration '", path, "': doffs ", g.doffs_px, " px is outside [-", kDoffsFactor * g.width, ", ",
                 kDoffsFactor * g.width, "] px (", kDoffsFactor,
                 " x the image width): the two principal points cannot lie that far apart");
  }
}

/// g.validate(), its Error naming the file; a finite baseline out of the plausible range is
/// named as the unit mistake it probably is first.
void validate_in(const StereoGeometry& g, const std::string& path, const char* too_small_hint,
                 const char* too_large_hint) {
  if (std::isfinite(g.baseline_m) && g.baseline_m > 0)
    require_plausible_baseline(g, path, too_small_hint, too_large_hint);
  try {
    g.validate();
  } catch (const Error& e) {
    detail::fail("calibration '", path, "': ", std::string(e.what()).substr(12));  // drop the prefix
  }
}

/// `g` after validate_in and require_plausible: what every reader returns.
StereoGeometry checked(const StereoGeometry& g, const std::string& path, const char* too_small_hint,
                       const char* too_large_hint) {
  validate_in(g, path, too_small_hint, too_large_hint);
  require_plausible(g, path, too_small_hint, too_large_hint);
  return g;
}

/// A whole number of pixels in [1, kMaxImageSide] for an image side.
int image_side(double v, const std::string& path, const char* field) {
  if (!(v >= 1 && v <= kMaxImageSide && v == std::floor(v))) {
    detail::fail("calibration '", path, "': '", field, "' = ", v, " must be a whole number of px in [1, ",
                 kMaxImageSide, "]");
  }
  return static_cast<int>(v);
}

}  // namespace

StereoGeometry detail::read_middlebury_calibration_text(const std::string& path, const std::string& text) {
  std::map<std::string, std::pair<std::string, int>> fields;  // key -> (value, line)
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = line.substr(0, eq);
    const auto [it, fresh] = fields.emplace(key, std::make_pair(line.substr(eq + 1), number));
    if (!fresh) {
      detail::fail("calibration '", path, "': field '", detail::printable(key), "' is given twice (lines ",
                   it->second.second, " and ", number, ")");
    }
  }
  auto field = [&](const char* name) -> const std::string& {
    const auto it = fields.find(name);
    if (it == fields.end()) detail::fail("calibration '", path, "' has no field '", name, "'");
    return it->second.first;
  };
  auto shown = [](const std::string& t) { return detail::printable(t); };
  auto number_of = [&](const char* name) {
    const std::string& text_value = field(name);
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(text_value, &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    // Only trailing white space (e.g. the '\r' of a CRLF file) may follow the number.
    if (used == 0 || text_value.find_first_not_of(" \t\r", used) != std::string::npos) {
      detail::fail("calibration '", path, "': field '", name, "' = '", shown(text_value), "' is not a number");
    }
    return v;
  };
  auto size = [&](const char* name) {
    const double v = number_of(name);
    if (!(v >= 1 && v <= kMaxImageSide && v == std::floor(v))) {
      detail::fail("calibration '", path, "': field '", name, "' = ", v, " must be a whole number of px in [1, ",
                   kMaxImageSide, "]");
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
    if (!(k >> v)) detail::fail("calibration '", path, "': cam0 = '", shown(field("cam0")), "' is not a 3x3 matrix");
  }
  std::string rest;
  if (k >> rest) detail::fail("calibration '", path, "': cam0 = '", shown(field("cam0")), "' is not a 3x3 matrix");
  StereoGeometry g;
  g.focal_px = m[0];
  g.cx_px = m[2];
  g.cy_px = m[5];
  g.baseline_m = number_of("baseline") * 1e-3;  // Middlebury gives mm
  g.doffs_px = number_of("doffs");
  g.width = size("width");
  g.height = size("height");
  const char* small = "Middlebury's baseline is in millimetres; is the value in metres?";
  const char* large = "Middlebury's baseline is in millimetres; is the value in micrometres?";
  return checked(g, path, small, large);
}

StereoGeometry read_middlebury_calibration(const std::string& path) {
  return detail::read_middlebury_calibration_text(path, read_text_file(path, "calibration"));
}

}  // namespace depthavoid

// ---- OpenCV stereo calibration and the project's own YAML --------------------------------------

namespace depthavoid {

// OpenCV's parsers give "(line): message" or "file(line): message" as func (and their own name as
// err).
std::string detail::opencv_message(const cv::Exception& e) {
  std::string m = e.code == cv::Error::StsParseError && !e.func.empty() ? e.func : e.err;
  const size_t open = m.find('('), close = m.find("): ");
  if (open != std::string::npos && close != std::string::npos && open < close) {
    const std::string digits = m.substr(open + 1, close - open - 1);
    if (!digits.empty() && digits.size() < 9 && digits.find_first_not_of("0123456789") == std::string::npos) {
      m = "line " + digits + ": " + m.substr(close + 3);
    }
  }
  for (char& c : m) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return m;
}

namespace {

// An OpenCV FileNode (of an XML file) as a yaml::Node, so that one reader checks both.
yaml::Node from_file_node(const cv::FileNode& n, int depth) {
  if (depth > kMaxYamlDepth) detail::fail("nested deeper than ", kMaxYamlDepth, " levels");
  yaml::Node out;
  // Iterators, not n[key] or n[i]: both search from the start of the collection (quadratic in
  // its size); a key given twice keeps its first value, as n[key] does.
  if (n.isMap()) {
    out.kind = yaml::Node::Kind::kMap;
    std::unordered_set<std::string> seen;
    for (cv::FileNodeIterator it = n.begin(), end = n.end(); it != end; ++it) {
      const cv::FileNode child = *it;
      std::string key = child.name();
      if (seen.insert(key).second) out.entries.emplace_back(std::move(key), from_file_node(child, depth + 1));
    }
  } else if (n.isSeq()) {
    out.kind = yaml::Node::Kind::kSequence;
    out.items.reserve(n.size());
    for (cv::FileNodeIterator it = n.begin(), end = n.end(); it != end; ++it) {
      out.items.push_back(from_file_node(*it, depth + 1));
    }
  } else if (n.isInt()) {
    out.kind = yaml::Node::Kind::kScalar;
    out.text = std::to_string(static_cast<int>(n));
  } else if (n.isReal()) {
    out.kind = yaml::Node::Kind::kScalar;
    const double v = static_cast<double>(n);
    if (std::isnan(v)) {
      out.text = ".nan";
    } else if (std::isinf(v)) {
      out.text = v > 0 ? ".inf" : "-.inf";
    } else {
      char buffer[40];
      std::snprintf(buffer, sizeof buffer, "%.17g", v);
      out.text = buffer;
    }
  } else if (n.isString()) {
    out.kind = yaml::Node::Kind::kScalar;
    out.quoted = true;
    out.text = static_cast<std::string>(n);
  }
  return out;
}

// The file as a tree: YAML and JSON through the io part's reader, XML through cv::FileStorage
// (from the bounded text, every exception turned into an Error). gzip is refused: its content
// would be unbounded and go through OpenCV's YAML parser.
yaml::Node calibration_tree(const std::string& path, const std::string& text) {
  if (text.compare(0, 2, "\x1F\x8B") == 0) {
    detail::fail("calibration '", path, "' is gzip-compressed: decompress it first (gunzip)");
  }
  const size_t bom = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  const size_t first = text.find_first_not_of(" \t\r\n", bom);
  yaml::Node root;
  if (first != std::string::npos && text[first] == '<') {
    // OpenCV 4.6's XML parser reads past a NUL byte (a null pointer read, found by
    // fuzz/fuzz_opencv_calib): control characters are refused before it sees the text, as the
    // YAML reader refuses them.
    int line = 1;
    for (const char ch : text) {
      const auto c = static_cast<unsigned char>(ch);
      if (c == '\n') ++line;
      if ((c < 0x20 && c != '\t' && c != '\n' && c != '\r') || c == 0x7f) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", c);
        detail::fail("calibration '", path, "' is malformed: line ", line, ": a control character ", hex,
                     " in the XML text");
      }
    }
    // It also reads past the end of a text that stops inside a tag (`<?xml version=`, a null
    // pointer read found by fuzz/fuzz_opencv_calib): every tag, quoted value and comment the text
    // opens must be closed before OpenCV sees it.
    //
    // Its parser is recursive (22 000 nested elements overflow the stack) and its maps and
    // sequences are linear lists: the nesting depth and the number of elements are bounded here,
    // before it sees the text, by the limits the YAML reader applies (the elements of the root,
    // <opencv_storage>, are the top-level keys: an element at depth d is a node at depth d - 1).
    {
      int open_line = 0;
      line = 1;
      bool in_tag = false, in_comment = false;
      char quote = 0;
      enum class Tag { kOpen, kClose, kOther } tag = Tag::kOther;
      int depth = 0;
      long elements = 0;
      for (size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (c == '\n') ++line;
        if (in_comment) {
          if (text.compare(i, 3, "-->") == 0) {
            in_comment = false;
            i += 2;
          }
        } else if (quote != 0) {
          if (c == quote) quote = 0;
        } else if (in_tag) {
          if (c == '"' || c == '\'') {
            quote = c;
          } else if (c == '>') {
            in_tag = false;
            if (tag == Tag::kOpen && text[i - 1] != '/') {
              if (++depth > kMaxYamlDepth + 1) {
                detail::fail("calibration '", path, "' is malformed: line ", line, ": XML elements nested deeper than ",
                             kMaxYamlDepth, " levels");
              }
            } else if (tag == Tag::kClose && depth > 0) {
              --depth;
            }
          }
        } else if (c == '<') {
          open_line = line;
          if (text.compare(i, 4, "<!--") == 0) {
            in_comment = true;
            i += 3;
          } else {
            in_tag = true;
            const char next = i + 1 < text.size() ? text[i + 1] : '\0';
            tag = next == '/' ? Tag::kClose : next == '?' || next == '!' ? Tag::kOther : Tag::kOpen;
            if (tag == Tag::kOpen && ++elements > kMaxXmlElements) {
              detail::fail("calibration '", path, "' is malformed: line ", line, ": more than ", kMaxXmlElements,
                           " XML elements, more than any calibration holds");
            }
          }
        }
      }
      if (in_tag || in_comment || quote != 0) {
        detail::fail("calibration '", path, "' is malformed: the XML text ends inside the ",
                     in_comment ? "comment" : "tag", " opened on line ", open_line);
      }
    }
    try {
      cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_XML);
      if (!fs.isOpened()) detail::fail("calibration '", path, "' is not an XML file OpenCV can read");
      root = from_file_node(fs.root(), 0);
    } catch (const Error& e) {
      detail::fail("calibration '", path, "' is malformed: ", std::string(e.what()).substr(12));
    } catch (const cv::Exception& e) {
      detail::fail("calibration '", path, "' is malformed: ", detail::opencv_message(e));
    } catch (const std::exception& e) {
      detail::fail("calibration '", path, "' is malformed: ", e.what());
    }
  } else {
    try {
      root = yaml::parse(text);
    } catch (const Error& e) {
      detail::fail("calibration '", path, "' is malformed: ", std::string(e.what()).substr(12));
    }
  }
  if (!root.is_map()) {
    detail::fail("calibration '", path, "' is not a map of key: value pairs (line ", root.line, ": ", root.describe(),
                 ")");
  }
  return root;
}

// A number field; absent, empty or not a number is an Error naming it.
double number_field(const yaml::Node& root, const char* name, const std::string& path) {
  const yaml::Node* n = root.find(name);
  double v = 0;
  if (n == nullptr || n->is_null()) detail::fail("calibration '", path, "' has no number '", name, "'");
  if (!n->to_double(v)) {
    detail::fail("calibration '", path, "': line ", n->line, ": '", name, "' = ", n->describe(),
                 " is not a number (or out of the range of a double)");
  }
  return v;
}

// An OpenCV matrix (!!opencv-matrix: rows, cols, dt, data) with `count` elements (or, for a
// distortion vector, one of `counts`), as a rows x cols CV_64F matrix. The header is checked
// against the data before anything is allocated: rows x cols x channels must be the number of
// values the file holds.
cv::Mat matrix_field(const yaml::Node& root, const char* name, int rows, int cols, const std::string& path,
                     const std::vector<int>& counts = {}) {
  const yaml::Node* n = root.find(name);
  if (n == nullptr || n->is_null()) detail::fail("calibration '", path, "' has no matrix '", name, "'");
  const std::string where = "calibration '" + path + "': line " + std::to_string(n->line) + ": '" + name + "'";
  if (!n->is_map()) {
    detail::fail(where, " = ", n->describe(), " is not a matrix (a map of rows, cols, dt and data, !!opencv-matrix)");
  }
  auto dimension = [&](const char* key) {
    const yaml::Node* d = n->find(key);
    if (d == nullptr || d->is_null()) detail::fail(where, " has no '", key, "'");
    std::int64_t v = 0;
    if (!d->to_int64(v) || v < 1 || v > (1 << 20)) {
      detail::fail(where, ": ", key, " = ", d->describe(), " must be a whole number in [1, ", 1 << 20, "]");
    }
    return v;
  };
  const std::int64_t file_rows = dimension("rows"), file_cols = dimension("cols");
  const yaml::Node* dt = n->find("dt");
  if (dt == nullptr || dt->is_null()) detail::fail(where, " has no 'dt' (element type)");
  std::int64_t channels = 1;
  {
    const std::string& t = dt->is_scalar() ? dt->text : std::string();
    size_t i = 0;
    while (i < t.size() && t[i] >= '0' && t[i] <= '9') ++i;
    if (i > 0) channels = i > 1 ? 0 : t[0] - '0';
    if (!dt->is_scalar() || i + 1 != t.size() || std::string("ucwsifd").find(t[i]) == std::string::npos ||
        channels < 1 || channels > 4) {
      detail::fail(where, ": dt = ", dt->describe(),
                   " is not an OpenCV element type (u, c, w, s, i, f or d, optionally after a channel count 1-4)");
    }
  }
  const yaml::Node* data = n->find("data");
  if (data == nullptr || data->is_null()) detail::fail(where, " has no 'data'");
  if (!data->is_sequence()) detail::fail(where, ": data = ", data->describe(), " is not a list of numbers");
  const std::int64_t declared = file_rows * file_cols * channels;  // <= 2^42: no overflow
  if (declared != static_cast<std::int64_t>(data->items.size())) {
    detail::fail(where, " is declared ", file_rows, "x", file_cols,
                 (channels > 1 ? "x" + std::to_string(channels) : ""), " (", declared, " values) but its data holds ",
                 data->items.size());
  }
  const std::int64_t total = declared;
  const bool count_ok = counts.empty() ? total == static_cast<std::int64_t>(rows) * cols
                                       : std::find(counts.begin(), counts.end(), total) != counts.end();
  if (!count_ok) {
    if (counts.empty()) {
      detail::fail(where, " is ", file_rows, "x", file_cols, " (", total, " values); expected ", rows, "x", cols);
    }
    std::string list;
    for (size_t i = 0; i < counts.size(); ++i) {
      list += (i == 0 ? "" : i + 1 == counts.size() ? " or " : ", ") + std::to_string(counts[i]);
    }
    detail::fail(where, " has ", total, " coefficients; expected ", list, " (what cv::stereoRectify takes)");
  }
  const int out_rows = counts.empty() ? rows : 1;
  const int out_cols = counts.empty() ? cols : static_cast<int>(total);
  cv::Mat m(out_rows, out_cols, CV_64F);
  double* values = m.ptr<double>();  // continuous: rows x cols in row-major order
  for (std::int64_t i = 0; i < total; ++i) {
    const yaml::Node& e = data->items[static_cast<size_t>(i)];
    double v = 0;
    if (!e.to_double(v)) detail::fail(where, ": data[", i, "] = ", e.describe(), " is not a number");
    if (!std::isfinite(v)) detail::fail(where, ": data[", i, "] = ", v, " must be finite");
    values[i] = v;
  }
  return m;
}

}  // namespace

OpenCvStereoParameters detail::read_opencv_stereo_parameters_text(const std::string& path, const std::string& text,
                                                                  cv::Size image_size, LengthUnit translation_unit) {
  if (translation_unit != LengthUnit::kMetre && translation_unit != LengthUnit::kMillimetre) {
    detail::fail("read_opencv_stereo_parameters: translation_unit = ", static_cast<int>(translation_unit),
                 " is not a LengthUnit");
  }
  const yaml::Node root = calibration_tree(path, text);
  const std::vector<int> distortion = {4, 5, 8, 12, 14};
  OpenCvStereoParameters p;
  p.M1 = matrix_field(root, "M1", 3, 3, path);
  p.M2 = matrix_field(root, "M2", 3, 3, path);
  p.D1 = matrix_field(root, "D1", 1, 5, path, distortion);
  p.D2 = matrix_field(root, "D2", 1, 5, path, distortion);
  p.R = matrix_field(root, "R", 3, 3, path);
  p.T = matrix_field(root, "T", 3, 1, path);
  cv::Size file_size;
  auto present = [&](const char* key) {
    const yaml::Node* n = root.find(key);
    return n != nullptr && !n->is_null();
  };
  if (present("image_width")) {
    file_size = {image_side(number_field(root, "image_width", path), path, "image_width"),
                 image_side(number_field(root, "image_height", path), path, "image_height")};
  } else if (present("width")) {
    file_size = {image_side(number_field(root, "width", path), path, "width"),
                 image_side(number_field(root, "height", path), path, "height")};
  } else if (present("imageSize")) {
    const yaml::Node& s = *root.find("imageSize");
    double w = 0, h = 0;
    if (!s.is_sequence() || s.items.size() != 2 || !s.items[0].to_double(w) || !s.items[1].to_double(h)) {
      detail::fail("calibration '", path, "': line ", s.line, ": 'imageSize' = ", s.describe(),
                   " must be a list of two numbers [width, height]");
    }
    file_size = {image_side(w, path, "imageSize[0]"), image_side(h, path, "imageSize[1]")};
  }
  if (file_size.area() > 0 && image_size.area() > 0 && file_size != image_size) {
    detail::fail("calibration '", path, "' is for ", file_size.width, "x", file_size.height,
                 " images but the images are ", image_size.width, "x", image_size.height);
  }
  const cv::Size size = file_size.area() > 0 ? file_size : image_size;
  if (size.width <= 0 || size.height <= 0) {
    detail::fail("calibration '", path, "' gives no image size (image_width/image_height) and none was passed");
  }
  if (size.width > kMaxImageSide || size.height > kMaxImageSide) {
    detail::fail("calibration '", path, "': the image size ", size.width, "x", size.height, " exceeds ", kMaxImageSide,
                 "x", kMaxImageSide, " px");
  }
  p.image_size = size;
  p.translation_unit = translation_unit;
  return p;
}

void detail::require_plausible_rectified(const StereoGeometry& geometry, const std::string& path,
                                         LengthUnit translation_unit) {
  require_plausible(geometry, path,
                    translation_unit == LengthUnit::kMillimetre
                        ? "T is probably in metres, not millimetres (read it with unit m)"
                        : "T is probably in metres of a tiny rig or in kilometres; check the calibration",
                    translation_unit == LengthUnit::kMillimetre
                        ? "T is probably in micrometres; check the calibration"
                        : "T is probably in millimetres (read it with unit mm: --calib-unit mm, "
                          "LengthUnit::kMillimetre)");
}

StereoGeometry detail::read_geometry_yaml_text(const std::string& path, const std::string& text) {
  const yaml::Node root = calibration_tree(path, text);
  StereoGeometry g;
  g.focal_px = number_field(root, "focal_px", path);
  g.cx_px = number_field(root, "cx_px", path);
  g.cy_px = number_field(root, "cy_px", path);
  g.baseline_m = number_field(root, "baseline_m", path);
  const yaml::Node* doffs = root.find("doffs_px");
  g.doffs_px = doffs == nullptr || doffs->is_null() ? 0.0 : number_field(root, "doffs_px", path);
  g.width = image_side(number_field(root, "width", path), path, "width");
  g.height = image_side(number_field(root, "height", path), path, "height");
  const char* small = "baseline_m is in metres; is the value in kilometres?";
  const char* large = "baseline_m is in metres; is the value in millimetres?";
  return checked(g, path, small, large);
}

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
  detail::fail(what, " = '", detail::printable(text), "' is not a length unit (m or mm)");
}

OpenCvStereoParameters read_opencv_stereo_parameters(const std::string& path, cv::Size image_size,
                                                     LengthUnit translation_unit) {
  return detail::read_opencv_stereo_parameters_text(path, read_text_file(path, "calibration"), image_size,
                                                    translation_unit);
}

StereoGeometry read_geometry_yaml(const std::string& path) {
  return detail::read_geometry_yaml_text(path, read_text_file(path, "calibration"));
}

void write_geometry_yaml(const std::string& path, const StereoGeometry& g) {
  g.validate();
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) detail::fail("cannot open '", path, "' for writing");
    fs << "focal_px" << g.focal_px << "cx_px" << g.cx_px << "cy_px" << g.cy_px << "baseline_m" << g.baseline_m
       << "doffs_px" << g.doffs_px << "width" << g.width << "height" << g.height;
  } catch (const cv::Exception& e) {
    detail::fail("writing '", path, "' failed: ", detail::opencv_message(e));
  }
}

}  // namespace depthavoid
