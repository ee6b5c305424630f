// KITTI 16-bit PNG disparity: load_depth_image (.png). Asserts: only a one-line Error escapes;
// what loads is within kMaxImageSide; it round-trips through save_depth_image (.png): every
// value the reader takes can be written back (docs/formats.md, KITTI).

#include <cstdint>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("input.png"), copy("copy.png");
  const std::string& path = input.write(data, size);
  only_error_escapes("load_depth_image", path, [&] {
    const DepthImage d = load_depth_image(path);
    DEPTHAVOID_FUZZ_CHECK(d.width() <= kMaxImageSide && d.height() <= kMaxImageSide, "larger than kMaxImageSide");
    save_depth_image(copy.path(), d);
    const DepthImage back = load_depth_image(copy.path());
    DEPTHAVOID_FUZZ_CHECK(back.width() == d.width() && back.height() == d.height(), "round trip: size");
    DEPTHAVOID_FUZZ_CHECK(cv::countNonZero(back.mat() != d.mat()) == 0, "round trip: d values differ");
  });
  return 0;
}
