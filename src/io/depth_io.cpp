// Depth image files: PFM, KITTI 16-bit PNG and the project's .dimg (docs/formats.md).

#include "depthavoid/io/depth_io.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "binary_file.hpp"
#include "depthavoid/core/detail/mat_checks.hpp"
#include "png_reader.hpp"
#include "text.hpp"

namespace depthavoid {
namespace {

using detail::bytes_left;
using detail::open_for_reading;
using detail::read_bounded;
using detail::require_non_empty;
using detail::type_name;

std::string extension_of(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::ofstream open_for_writing(const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) detail::fail("cannot open '", path, "' for writing");
  return out;
}

bool host_is_little_endian() {
  const std::uint16_t probe = 1;
  unsigned char first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

// The pixels after a header that declares width × height values of `element_bytes` each (`what`:
// "floats", "values"), read with read_bounded; a file that holds fewer is refused, with how many
// rows it does hold when that is known.
std::vector<char> read_payload(std::istream& in, const std::string& path, int width, int height, int element_bytes,
                               const char* what) {
  const std::int64_t row_bytes = static_cast<std::int64_t>(width) * element_bytes;
  const std::int64_t needed = row_bytes * height;
  const std::int64_t left = bytes_left(in);
  if (left >= 0 && left < needed) {
    detail::fail("'", path, "' is truncated: its header declares ", width, "x", height, " ", what, " (", needed,
                 " bytes) but ", left, " bytes follow it (", left / row_bytes, " of ", height, " rows present)");
  }
  std::vector<char> data;
  if (!read_bounded(in, needed, data)) {
    detail::fail("'", path, "' is truncated: its header declares ", width, "x", height, " ", what, " (", needed,
                 " bytes) but fewer follow it");
  }
  return data;
}

// One whitespace-delimited token of a PNM-style header, at most 32 characters.
std::string header_token(std::istream& in, const std::string& path) {
  std::string token;
  int c = in.get();
  while (c != EOF && std::isspace(c)) c = in.get();
  while (c != EOF && !std::isspace(c)) {
    if (token.size() >= 32) detail::fail("'", path, "' has a malformed PFM header (a token longer than 32 characters)");
    token += static_cast<char>(c);
    c = in.get();
  }
  if (token.empty()) detail::fail("'", path, "' is truncated: its header ends early");
  if (c != EOF) in.unget();
  return token;
}

// A header size field: a decimal whole number in [1, kMaxImageSide].
bool parse_side(const std::string& text, int& out) {
  std::int64_t v = 0;
  const char* b = text.data();
  const char* e = b + text.size();
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e || v < 1 || v > kMaxImageSide) return false;
  out = static_cast<int>(v);
  return true;
}

}  // namespace

// ---- files -------------------------------------------------------------------------------------

cv::Mat read_pfm(const std::string& path) {
  std::ifstream in = open_for_reading(path);
  const std::string magic = header_token(in, path);
  if (magic == "PF") detail::fail("'", path, "' is a colour PFM (PF); expected grayscale (Pf)");
  if (magic != "Pf") detail::fail("'", path, "' is not a PFM file (magic '", detail::printable(magic), "')");
  const std::string width_text = header_token(in, path), height_text = header_token(in, path),
                    scale_text = header_token(in, path);
  int width = 0, height = 0;
  if (!parse_side(width_text, width)) {
    detail::fail("'", path, "' has a malformed PFM header: width '", detail::printable(width_text),
                 "' is not a whole number in [1, ", kMaxImageSide, "]");
  }
  if (!parse_side(height_text, height)) {
    detail::fail("'", path, "' has a malformed PFM header: height '", detail::printable(height_text),
                 "' is not a whole number in [1, ", kMaxImageSide, "]");
  }
  double scale = 0;
  {
    const char* b = scale_text.data() + (scale_text[0] == '+' ? 1 : 0);
    const char* e = scale_text.data() + scale_text.size();
    const auto r = std::from_chars(b, e, scale);
    if (r.ec != std::errc() || r.ptr != e || scale == 0 || !std::isfinite(scale)) {
      detail::fail("'", path, "' has a malformed PFM header: scale '", detail::printable(scale_text),
                   "' is not a finite non-zero number (its sign is the byte order)");
    }
  }
  if (!std::isspace(in.get())) {  // the single whitespace character after the scale
    detail::fail("'", path, "' is truncated: its header ends without the white space before the pixels");
  }
  const bool file_little = scale < 0;
  const std::int64_t row_bytes = static_cast<std::int64_t>(width) * 4;
  std::vector<char> data = read_payload(in, path, width, height, 4, "floats");
  cv::Mat out(height, width, CV_32FC1);
  for (int r = 0; r < height; ++r) {
    char* row = data.data() + static_cast<size_t>(r) * static_cast<size_t>(row_bytes);
    if (file_little != host_is_little_endian()) {
      for (std::int64_t i = 0; i < row_bytes; i += 4) {
        std::swap(row[i], row[i + 3]);
        std::swap(row[i + 1], row[i + 2]);
      }
    }
    // PFM stores the bottom row first.
    std::memcpy(out.ptr<float>(height - 1 - r), row, static_cast<size_t>(row_bytes));
  }
  return out;
}

void write_pfm(const std::string& path, const cv::Mat& image) {
  require_non_empty(image, "write_pfm");
  if (image.type() != CV_32FC1) {
    detail::fail("write_pfm: expected CV_32FC1, got ", type_name(image.type()));
  }
  std::ofstream out = open_for_writing(path);
  out << "Pf\n" << image.cols << " " << image.rows << "\n" << (host_is_little_endian() ? "-1" : "1") << "\n";
  for (int r = image.rows - 1; r >= 0; --r) {
    out.write(reinterpret_cast<const char*>(image.ptr<float>(r)), static_cast<std::streamsize>(image.cols) * 4);
  }
  if (!out) detail::fail("write_pfm: writing '", path, "' failed");
}

DepthImage read_dimg(const std::string& path) {
  std::ifstream in = open_for_reading(path);
  // The header line, at most 64 characters ("DEPTHAVOID-DIMG 1 16384 16384" is 29).
  std::string line;
  bool ended = false;
  for (int c = in.get(); c != EOF; c = in.get()) {
    if (c == '\n') {
      ended = true;
      break;
    }
    if (line.size() >= 64) break;
    line += static_cast<char>(c);
  }
  if (line.empty() && !ended) detail::fail("'", path, "' is empty");
  std::istringstream header(line);
  std::string magic;
  int version = 0;
  header >> magic;
  if (magic != "DEPTHAVOID-DIMG") detail::fail("'", path, "' is not a .dimg file");
  if (!ended && line.size() >= 64) {
    detail::fail("'", path, "' has a malformed .dimg header: no line end within 64 characters");
  }
  header >> version;
  if (version != 1) detail::fail("'", path, "' has .dimg version ", version, "; expected 1");
  std::string width_text, height_text, rest;
  header >> width_text >> height_text;
  int width = 0, height = 0;
  if (!parse_side(width_text, width) || !parse_side(height_text, height) || (header >> rest)) {
    detail::fail("'", path, "' has a malformed .dimg header '", detail::printable(line, 64),
                 "': width and height must be whole numbers in [1, ", kMaxImageSide, "]");
  }
  const std::int64_t row_bytes = static_cast<std::int64_t>(width) * 2;
  const std::vector<char> data = read_payload(in, path, width, height, 2, "values");
  DepthImage out(width, height);
  for (int y = 0; y < height; ++y) {
    const auto* b =
        reinterpret_cast<const unsigned char*>(data.data()) + static_cast<size_t>(y) * static_cast<size_t>(row_bytes);
    std::int16_t* o = out.row(y);
    for (int x = 0; x < width; ++x) {
      const auto u = static_cast<std::uint16_t>(b[2 * x] | (b[2 * x + 1] << 8));
      std::int16_t v;
      std::memcpy(&v, &u, 2);
      o[x] = v;
    }
  }
  return out;
}

void write_dimg(const std::string& path, const DepthImage& depth) {
  DepthImage::check_raw(depth.mat(), "write_dimg");
  std::ofstream out = open_for_writing(path);
  out << "DEPTHAVOID-DIMG 1 " << depth.width() << " " << depth.height() << "\n";
  std::vector<unsigned char> buffer(static_cast<size_t>(depth.width()) * 2);
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* r = depth.row(y);
    for (int x = 0; x < depth.width(); ++x) {
      std::uint16_t u;
      std::memcpy(&u, &r[x], 2);
      buffer[2 * x] = static_cast<unsigned char>(u & 0xff);
      buffer[2 * x + 1] = static_cast<unsigned char>(u >> 8);
    }
    out.write(reinterpret_cast<const char*>(buffer.data()), static_cast<std::streamsize>(buffer.size()));
  }
  if (!out) detail::fail("write_dimg: writing '", path, "' failed");
}

namespace {

// A KITTI PNG, bounded as above; values that save_depth_image could not write back are refused.
cv::Mat read_kitti_png(const std::string& path) {
  cv::Mat png = detail::read_png_bounded(path);
  if (png.type() == CV_16UC1) {
    // d = (v + 8) / 16 > 4095 for v >= 65528: a disparity of 256 px that to_kitti() (and so
    // save_depth_image) cannot write back; KITTI's own maps stay far below.
    for (int y = 0; y < png.rows; ++y) {
      const std::uint16_t* r = png.ptr<std::uint16_t>(y);
      for (int x = 0; x < png.cols; ++x) {
        if (r[x] > 65527) {
          detail::fail("'", path, "': pixel (", x, ", ", y, ") = ", r[x], " is a disparity of ", r[x] / 256.0,
                       " px, which rounds to d = 4096 (256 px): more than KITTI's 16 bits can be written back "
                       "with (v <= 65527, d <= 4095)");
        }
      }
    }
  }
  return png;
}

}  // namespace

DepthImage load_depth_image(const std::string& path) {
  const std::string ext = extension_of(path);
  try {
    if (ext == ".pfm") return DepthImage::from_disparity(read_pfm(path));
    if (ext == ".dimg") return read_dimg(path);
    if (ext == ".png") return DepthImage::from_kitti(read_kitti_png(path));
  } catch (const Error& e) {
    const std::string message = e.what();
    if (message.find(path) != std::string::npos) throw;
    detail::fail("'", path, "': ", message.substr(12));  // drop the prefix
  } catch (const cv::Exception& e) {
    detail::fail("'", path, "' could not be read: ", e.err);
  } catch (const std::bad_alloc&) {
    detail::fail("'", path, "' could not be read: out of memory");
  }
  detail::fail("load_depth_image: '", path, "' has extension '", ext, "'; expected .pfm, .png (KITTI 16-bit) or .dimg");
}

void save_depth_image(const std::string& path, const DepthImage& depth) {
  DepthImage::check_raw(depth.mat(), "save_depth_image");
  const std::string ext = extension_of(path);
  if (ext == ".pfm") return write_pfm(path, depth.to_disparity());
  if (ext == ".dimg") return write_dimg(path, depth);
  if (ext == ".png") {
    const cv::Mat kitti = depth.to_kitti();
    bool ok = false;
    try {
      ok = cv::imwrite(path, kitti);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) detail::fail("save_depth_image: writing '", path, "' failed");
    return;
  }
  detail::fail("save_depth_image: '", path, "' has extension '", ext, "'; expected .pfm, .png (KITTI 16-bit) or .dimg");
}

}  // namespace depthavoid
