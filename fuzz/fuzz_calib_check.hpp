#pragma once
// What every calibration reader's result must satisfy (the fuzz targets of the calibration files).

#include <cmath>
#include <string>

#include "depthavoid/core/stereo_geometry.hpp"
#include "fuzz_common.hpp"

namespace depthavoid_fuzz {

/// A geometry a reader returned: valid by StereoGeometry::validate() and all finite.
inline void check_geometry(const depthavoid::StereoGeometry& g, const char* reader) {
  const bool finite = std::isfinite(g.focal_px) && std::isfinite(g.cx_px) && std::isfinite(g.cy_px) &&
                      std::isfinite(g.baseline_m) && std::isfinite(g.doffs_px);
  if (!finite) die(std::string(reader) + ": returned a geometry that is not finite");
  try {
    g.validate();
  } catch (const depthavoid::Error& e) {
    die(std::string(reader) + ": returned a geometry that validate() refuses: " + e.what());
  }
}

inline bool same_geometry(const depthavoid::StereoGeometry& a, const depthavoid::StereoGeometry& b) {
  return a.focal_px == b.focal_px && a.cx_px == b.cx_px && a.cy_px == b.cy_px && a.baseline_m == b.baseline_m &&
         a.doffs_px == b.doffs_px && a.width == b.width && a.height == b.height;
}

}  // namespace depthavoid_fuzz
