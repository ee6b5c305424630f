// Calibration readers (camera.hpp).

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "depthavoid/camera.hpp"

namespace depthavoid {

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
  return g;
}

}  // namespace depthavoid
