#pragma once
// Internal to the io part (not installed): the bounded PNG decoder behind the KITTI reader and
// read_image, shared with the fuzz targets (fuzz/fuzz_metric_png.cpp). Defined in png_reader.cpp.

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace depthavoid::detail {

/// The most bytes a decoded PNG may take: a KITTI 16-bit PNG of kMaxImageSide² px (512 MiB).
constexpr std::int64_t kMaxDecodedPngBytes = std::int64_t{1} << 29;

/// Decodes a PNG file as it is stored (cv::IMREAD_UNCHANGED) after checking its IHDR: sides in
/// [1, kMaxImageSide], a decoded image (as OpenCV allocates it: channels and bit depth after
/// expansion) of at most kMaxDecodedPngBytes, and pixel rows no larger than what its IDAT chunks
/// can expand to. Throws Error (only Error) naming `path` otherwise, or when OpenCV cannot
/// decode it.
cv::Mat read_png_bounded(const std::string& path);

}  // namespace depthavoid::detail
