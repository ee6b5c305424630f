// The project's .dimg: read_dimg and load_depth_image (.dimg). Asserts: only a one-line Error
// escapes; what loads holds no more values than the file has bytes for; it is lossless (written
// back byte for byte: the header line and the values; bytes after them are not part of it).

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("input.dimg"), copy("copy.dimg");
  const std::string& path = input.write(data, size);
  only_error_escapes("read_dimg", path, [&] {
    const DepthImage d = read_dimg(path);
    DEPTHAVOID_FUZZ_CHECK(d.mat().total() * 2 <= size, "more values than the file holds");
    write_dimg(copy.path(), d);
    std::ifstream in(copy.path(), std::ios::binary);
    const std::string written((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t header = written.find('\n') + 1;
    const std::size_t values = d.mat().total() * 2;
    DEPTHAVOID_FUZZ_CHECK(written.size() == header + values, "write_dimg wrote a wrong size");
    // The input's values follow its own header line (which may differ in spacing).
    const auto* nl = static_cast<const std::uint8_t*>(std::memchr(data, '\n', size));
    DEPTHAVOID_FUZZ_CHECK(nl != nullptr, "read_dimg loaded a file without a header line");
    const std::size_t at = static_cast<std::size_t>(nl - data) + 1;
    DEPTHAVOID_FUZZ_CHECK(size - at >= values, "read_dimg loaded more values than follow the header");
    DEPTHAVOID_FUZZ_CHECK(std::memcmp(written.data() + header, data + at, values) == 0, "not lossless");
    const DepthImage back = read_dimg(copy.path());
    DEPTHAVOID_FUZZ_CHECK(cv::countNonZero(back.mat() != d.mat()) == 0, "round trip: d values differ");
  });
  only_error_escapes("load_depth_image", path, [&] { (void)load_depth_image(path); });
  return 0;
}
