#pragma once
// Depth image files (docs/formats.md): PFM float disparity, KITTI 16-bit PNG and the project's
// lossless .dimg. Part of depthavoid::io (OpenCV imgcodecs); the depth image type itself is
// core (depthavoid/core/depth_image.hpp).

#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"

namespace depthavoid {

/// By extension: `.pfm` (float disparity), `.png` (KITTI 16-bit), `.dimg` (lossless, below).
/// Throws Error for a missing, truncated or malformed file or another extension.
DepthImage load_depth_image(const std::string& path);
/// By extension, as load_depth_image(). PFM keeps invalid as +inf and infinitely far as 0.
void save_depth_image(const std::string& path, const DepthImage& depth);

/// The project's own lossless format `.dimg`: the ASCII line "DEPTHAVOID-DIMG 1 <w> <h>\n"
/// then w·h little-endian int16 d values, row-major. Keeps every d, including −16 vs 0.
DepthImage read_dimg(const std::string& path);
void write_dimg(const std::string& path, const DepthImage& depth);

/// Reads a PFM file (Pf grayscale, either endianness; rows are stored bottom-up and returned
/// top-down) as CV_32FC1. Throws Error for a missing, truncated or malformed file.
cv::Mat read_pfm(const std::string& path);
/// Writes CV_32FC1 as a little-endian grayscale PFM (scale −1).
void write_pfm(const std::string& path, const cv::Mat& image);

}  // namespace depthavoid
