// The project's geometry YAML: read_geometry_yaml. Asserts: only a one-line Error escapes; the
// geometry is valid; it round-trips exactly through write_geometry_yaml.

#include <cstdint>

#include "depthavoid/io/calibration.hpp"
#include "fuzz_calib_check.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("geometry.yml"), copy("copy.yml");
  const std::string& path = input.write(data, size);
  only_error_escapes("read_geometry_yaml", path, [&] {
    const StereoGeometry g = read_geometry_yaml(path);
    depthavoid_fuzz::check_geometry(g, "read_geometry_yaml");
    write_geometry_yaml(copy.path(), g);
    const StereoGeometry back = read_geometry_yaml(copy.path());
    DEPTHAVOID_FUZZ_CHECK(depthavoid_fuzz::same_geometry(g, back), "round trip: another geometry");
  });
  return 0;
}
