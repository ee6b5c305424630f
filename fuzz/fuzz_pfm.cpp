// PFM float disparity: read_pfm and load_depth_image (.pfm). Asserts: only a one-line Error
// escapes; what loads is CV_32FC1 within kMaxImageSide and holds no more floats than the file
// has bytes for; the depth image of it round-trips through save_depth_image (.pfm keeps every
// d that from_disparity makes).

#include <cstdint>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("input.pfm"), copy("copy.pfm");
  const std::string& path = input.write(data, size);
  only_error_escapes("read_pfm", path, [&] {
    const cv::Mat m = read_pfm(path);
    DEPTHAVOID_FUZZ_CHECK(m.type() == CV_32FC1 && !m.empty(), "read_pfm returned no CV_32FC1 image");
    DEPTHAVOID_FUZZ_CHECK(m.cols <= kMaxImageSide && m.rows <= kMaxImageSide, "larger than kMaxImageSide");
    DEPTHAVOID_FUZZ_CHECK(m.total() * 4 <= size, "more floats than the file holds");
  });
  only_error_escapes("load_depth_image", path, [&] {
    const DepthImage d = load_depth_image(path);
    DEPTHAVOID_FUZZ_CHECK(d.mat().total() * 4 <= size, "more pixels than the file holds");
    save_depth_image(copy.path(), d);
    const DepthImage back = load_depth_image(copy.path());
    DEPTHAVOID_FUZZ_CHECK(back.width() == d.width() && back.height() == d.height(), "round trip: size");
    DEPTHAVOID_FUZZ_CHECK(cv::countNonZero(back.mat() != d.mat()) == 0, "round trip: d values differ");
  });
  return 0;
}
