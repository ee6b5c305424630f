// OpenCV stereo calibration (YAML and JSON by the io part's parser, XML by cv::FileStorage):
// read_opencv_stereo_calibration (the io part's read_opencv_stereo_parameters, then the stereo
// part's rectification), T in metres or (last byte odd) millimetres. Asserts: only a
// one-line Error escapes; the geometry is valid; a rectifier, when there is one, is of the
// geometry's size.

#include <cstdint>

#include "depthavoid/stereo/calibration.hpp"
#include "fuzz_calib_check.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("stereo.yml");
  const std::string& path = input.write(data, size);
  const LengthUnit unit = size > 0 && (data[size - 1] & 1) != 0 ? LengthUnit::kMillimetre : LengthUnit::kMetre;
  only_error_escapes("read_opencv_stereo_calibration", path, [&] {
    const Calibration c = read_opencv_stereo_calibration(path, {}, 0.0, unit);
    depthavoid_fuzz::check_geometry(c.geometry, "read_opencv_stereo_calibration");
  });
  return 0;
}
