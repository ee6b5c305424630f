// Middlebury calib.txt: read_middlebury_calibration, and load_calibration (which tells the
// format by content). Asserts: only a one-line Error escapes; a geometry that loads is valid;
// when read_middlebury_calibration takes the file, load_calibration reads it as Middlebury and
// gives the same geometry.

#include <cstdint>
#include <optional>

#include "depthavoid/io/calibration.hpp"
#include "depthavoid/stereo/calibration.hpp"
#include "fuzz_calib_check.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("calib.txt");
  const std::string& path = input.write(data, size);
  std::optional<StereoGeometry> middlebury;
  only_error_escapes("read_middlebury_calibration", path, [&] {
    middlebury = read_middlebury_calibration(path);
    depthavoid_fuzz::check_geometry(*middlebury, "read_middlebury_calibration");
  });
  const bool loaded = only_error_escapes("load_calibration", path, [&] {
    const Calibration c = load_calibration(path);
    depthavoid_fuzz::check_geometry(c.geometry, "load_calibration");
    if (middlebury) {
      DEPTHAVOID_FUZZ_CHECK(c.format == "middlebury", "read as " + c.format);
      DEPTHAVOID_FUZZ_CHECK(depthavoid_fuzz::same_geometry(c.geometry, *middlebury), "another geometry");
    }
  });
  DEPTHAVOID_FUZZ_CHECK(loaded || !middlebury, "load_calibration refuses what read_middlebury_calibration takes");
  return 0;
}
