// Calibration readers (camera.hpp).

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
    try {
      size_t used = 0;
      const double v = std::stod(field(name), &used);
      return v;
    } catch (const std::logic_error&) {
      detail::fail("calibration '", path, "': field '", name, "' = '", field(name),
                   "' is not a number");
    }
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
  g.width = static_cast<int>(number("width"));
  g.height = static_cast<int>(number("height"));
  g.validate();
  return g;
}

}  // namespace depthavoid
