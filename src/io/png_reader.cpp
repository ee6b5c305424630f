// The bounded PNG decoder (png_reader.hpp).

#include "png_reader.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "binary_file.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid::detail {
namespace {

std::uint32_t big_endian_u32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
}

}  // namespace

// The header (IHDR) checked and the decoded size bounded by the maximum image size, by what
// OpenCV allocates for it and by what the compressed data can expand to (deflate: at most 1032
// bytes per byte) before OpenCV decodes it.
cv::Mat read_png_bounded(const std::string& path) {
  std::ifstream in = open_for_reading(path);
  const std::int64_t size = bytes_left(in);
  // 2 GiB: more than a KITTI PNG of kMaxImageSide² px (512 MiB of pixel rows) stored uncompressed.
  const std::int64_t max_size = std::numeric_limits<int>::max();
  if (size < 0) detail::fail("'", path, "' is not a readable PNG (its size cannot be determined)");
  if (size > max_size) detail::fail("'", path, "' is larger than 2 GiB, more than any PNG the reader takes");
  std::vector<char> bytes;
  if (!read_bounded(in, size, bytes)) detail::fail("'", path, "' is not a readable PNG (read error)");
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (n < 8 || std::memcmp(b, kSignature, 8) != 0)
    detail::fail("'", path, "' is not a readable PNG (no PNG signature)");
  if (n < 33 || big_endian_u32(b + 8) != 13 || std::memcmp(b + 12, "IHDR", 4) != 0) {
    detail::fail("'", path, "' is not a readable PNG (truncated or malformed: no IHDR header)");
  }
  const std::uint32_t width = big_endian_u32(b + 16), height = big_endian_u32(b + 20);
  const int bit_depth = b[24], colour_type = b[25], interlace = b[28];
  if (width < 1 || width > static_cast<std::uint32_t>(kMaxImageSide)) {
    detail::fail("'", path, "': PNG IHDR width ", width, " is outside [1, ", kMaxImageSide, "] px");
  }
  if (height < 1 || height > static_cast<std::uint32_t>(kMaxImageSide)) {
    detail::fail("'", path, "': PNG IHDR height ", height, " is outside [1, ", kMaxImageSide, "] px");
  }
  const int channels = colour_type == 0   ? 1
                       : colour_type == 2 ? 3
                       : colour_type == 3 ? 1
                       : colour_type == 4 ? 2
                       : colour_type == 6 ? 4
                                          : 0;
  if (channels == 0 || !(bit_depth == 1 || bit_depth == 2 || bit_depth == 4 || bit_depth == 8 || bit_depth == 16)) {
    detail::fail("'", path, "' is not a readable PNG (malformed IHDR: colour type ", colour_type, ", bit depth ",
                 bit_depth, ")");
  }
  // The compressed image data: the IDAT chunks (every step moves on by at least 12 bytes); and
  // whether a tRNS chunk gives transparency, which makes OpenCV decode 4 channels.
  std::int64_t compressed = 0;
  bool transparency = false;
  for (size_t at = 8; at + 12 <= n;) {
    const std::uint32_t length = big_endian_u32(b + at);
    if (std::memcmp(b + at + 4, "IDAT", 4) == 0)
      compressed += std::min<std::int64_t>(length, static_cast<std::int64_t>(n - (at + 8)));
    if (std::memcmp(b + at + 4, "tRNS", 4) == 0 && length > 0) transparency = true;
    if (length > n) break;
    at += 12 + static_cast<size_t>(length);
  }
  // What cv::imdecode(IMREAD_UNCHANGED) allocates (OpenCV's PNG decoder: a palette or RGB image
  // with tRNS, grey + alpha and RGBA decode to 4 channels, palette and RGB otherwise to 3, grey
  // to 1; bit depths below 8 are expanded to 8, 16 stays 16): a 1-bit palette image of
  // kMaxImageSide² px is 32 MiB of rows but 1 GiB decoded.
  const int decoded_channels = colour_type == 0 ? 1 : colour_type == 4 || colour_type == 6 ? 4 : transparency ? 4 : 3;
  const std::int64_t decoded = static_cast<std::int64_t>(width) * height * decoded_channels * (bit_depth == 16 ? 2 : 1);
  if (decoded > kMaxDecodedPngBytes) {
    detail::fail("'", path, "': its PNG IHDR declares ", width, "x", height, " px of colour type ", colour_type,
                 ", bit depth ", bit_depth, transparency ? " with transparency" : "", ", which decodes to ", decoded,
                 " bytes (", decoded_channels, " channel(s) of ", bit_depth == 16 ? 16 : 8, " bits): more than the ",
                 kMaxDecodedPngBytes >> 20, " MiB the reader decodes");
  }
  const std::int64_t row_bytes = 1 + (static_cast<std::int64_t>(width) * channels * bit_depth + 7) / 8;
  const std::int64_t raw = row_bytes * height;
  // Adam7 adds at most a filter byte per row of each of its 7 passes.
  const std::int64_t raw_bound = raw + (interlace != 0 ? 7 * static_cast<std::int64_t>(height) : 0);
  if (raw_bound > 1032 * compressed + 1024) {
    detail::fail("'", path, "' is a truncated PNG: its IHDR declares ", width, "x", height, " px (", raw,
                 " bytes of pixel rows) but it holds ", compressed,
                 " bytes of compressed data, which can expand to at most ", 1032 * compressed);
  }
  cv::Mat png;
  try {
    png = cv::imdecode(cv::Mat(1, static_cast<int>(n), CV_8UC1, bytes.data()), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    png.release();
  }
  bytes.clear();
  bytes.shrink_to_fit();
  if (png.empty()) detail::fail("'", path, "' is not a readable PNG (truncated or malformed)");
  return png;
}

}  // namespace depthavoid::detail
