// PNG images other than KITTI's: a 16-bit metric depth PNG (millimetres, as RGB-D sensors write
// them) through the io part's bounded PNG decoder and DepthImage::from_metric_depth, and any
// PNG through read_image (the left images of the disk sources and the command). Asserts: only a
// one-line Error escapes; no image beyond kMaxImageSide; the conversion's counts add up to at
// most the pixels; nothing is allocated beyond what the file can expand to (libFuzzer's
// -malloc_limit_mb, see run.sh).

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/sequences.hpp"
#include "fuzz_common.hpp"
#include "png_reader.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("input.png");
  const std::string& path = input.write(data, size);
  cv::Mat m;
  only_error_escapes("read_png_bounded", path, [&] {
    m = detail::read_png_bounded(path);
    DEPTHAVOID_FUZZ_CHECK(m.cols <= kMaxImageSide && m.rows <= kMaxImageSide, "larger than kMaxImageSide");
  });
  if (m.type() == CV_16UC1) {
    // A geometry of the image's size (f = 0.8 x the larger side); the last byte picks the
    // sensor's "beyond range" code. The conversion is core, not a reader: its Errors need not
    // name the file.
    StereoGeometry g;
    g.width = m.cols;
    g.height = m.rows;
    g.focal_px = 0.8 * std::max(m.cols, m.rows);
    g.cx_px = 0.5 * (m.cols - 1);
    g.cy_px = 0.5 * (m.rows - 1);
    g.baseline_m = 0.05;
    MetricDepthOptions options;
    if ((data[size - 1] & 1) != 0) options.infinity_code = 65535;
    only_error_escapes("from_metric_depth", "", [&] {
      MetricDepthCounts counts;
      const DepthImage d = DepthImage::from_metric_depth(m, g, options, &counts);
      DEPTHAVOID_FUZZ_CHECK(d.width() == m.cols && d.height() == m.rows, "from_metric_depth: size");
      DEPTHAVOID_FUZZ_CHECK(
          counts.invalid >= 0 && counts.infinitely_far >= 0 && counts.clamped_near >= 0 &&
              counts.invalid + counts.infinitely_far + counts.clamped_near <= static_cast<long>(m.total()),
          "from_metric_depth: counts");
      DEPTHAVOID_FUZZ_CHECK(counts.invalid == cv::countNonZero(m == 0), "from_metric_depth: invalid count");
    });
  }
  // read_image bounds PNGs only (other formats are left to OpenCV's limit of 2^30 px, which
  // cv::imread detects by content whatever the extension): PNG inputs only.
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (size < 8 || std::memcmp(data, kPng, 8) != 0) return 0;
  only_error_escapes("read_image", path, [&] {
    const cv::Mat m = read_image(path);
    DEPTHAVOID_FUZZ_CHECK(m.depth() == CV_8U && m.cols <= kMaxImageSide && m.rows <= kMaxImageSide, "read_image");
  });
  return 0;
}
