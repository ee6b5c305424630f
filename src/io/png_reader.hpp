#pragma once
// Internal to the io part (not installed): the bounded PNG decoder behind the KITTI reader,
// shared with the fuzz targets (fuzz/fuzz_metric_png.cpp).

#include <string>

#include <opencv2/core.hpp>

namespace depthavoid::detail {

/// Decodes a PNG file as it is stored (cv::IMREAD_UNCHANGED) after checking its IHDR: sides in
/// [1, kMaxImageSide] and pixel rows no larger than what its IDAT chunks can expand to. Throws
/// Error (only Error) naming `path` otherwise, or when OpenCV cannot decode it.
cv::Mat read_png_bounded(const std::string& path);

}  // namespace depthavoid::detail
