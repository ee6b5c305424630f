// Depth image files: PFM, KITTI 16-bit PNG and the project's .dimg (docs/formats.md).

#include "depthavoid/io/depth_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace depthavoid {
namespace {

std::string type_name(int type) {
  switch (type) {
    case CV_8UC1: return "CV_8UC1";
    case CV_8UC3: return "CV_8UC3";
    case CV_8UC4: return "CV_8UC4";
    case CV_16UC1: return "CV_16UC1";
    case CV_16SC1: return "CV_16SC1";
    case CV_32SC1: return "CV_32SC1";
    case CV_32FC1: return "CV_32FC1";
    case CV_64FC1: return "CV_64FC1";
    default: return cv::typeToString(type);
  }
}

void require_non_empty(const cv::Mat& m, const char* what) {
  if (m.empty()) detail::fail(what, ": the image is empty");
}

std::string extension_of(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::ifstream open_for_reading(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) detail::fail("cannot open '", path, "' for reading (missing or unreadable)");
  return in;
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

// Reads one whitespace-delimited token of a PNM-style header.
std::string header_token(std::istream& in, const std::string& path) {
  std::string token;
  if (!(in >> token)) detail::fail("'", path, "' is truncated: its header ends early");
  return token;
}

}  // namespace

// ---- files -------------------------------------------------------------------------------------

cv::Mat read_pfm(const std::string& path) {
  std::ifstream in = open_for_reading(path);
  const std::string magic = header_token(in, path);
  if (magic == "PF") detail::fail("'", path, "' is a colour PFM (PF); expected grayscale (Pf)");
  if (magic != "Pf") detail::fail("'", path, "' is not a PFM file (magic '", magic, "')");
  int width = 0, height = 0;
  double scale = 0;
  try {
    width = std::stoi(header_token(in, path));
    height = std::stoi(header_token(in, path));
    scale = std::stod(header_token(in, path));
  } catch (const std::logic_error&) {
    detail::fail("'", path, "' has a malformed PFM header");
  }
  if (width <= 0 || height <= 0 || width > (1 << 15) || height > (1 << 15) || scale == 0) {
    detail::fail("'", path, "' has a malformed PFM header (", width, "x", height, ", scale ",
                 scale, ")");
  }
  in.get();  // the single whitespace character after the scale
  const bool file_little = scale < 0;
  cv::Mat out(height, width, CV_32FC1);
  std::vector<char> buffer(static_cast<size_t>(width) * 4);
  for (int r = 0; r < height; ++r) {
    if (!in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()))) {
      detail::fail("'", path, "' is truncated: ", r, " of ", height, " rows present");
    }
    if (file_little != host_is_little_endian()) {
      for (size_t i = 0; i < buffer.size(); i += 4) {
        std::swap(buffer[i], buffer[i + 3]);
        std::swap(buffer[i + 1], buffer[i + 2]);
      }
    }
    // PFM stores the bottom row first.
    std::memcpy(out.ptr<float>(height - 1 - r), buffer.data(), buffer.size());
  }
  return out;
}

void write_pfm(const std::string& path, const cv::Mat& image) {
  require_non_empty(image, "write_pfm");
  if (image.type() != CV_32FC1) {
    detail::fail("write_pfm: expected CV_32FC1, got ", type_name(image.type()));
  }
  std::ofstream out = open_for_writing(path);
  out << "Pf\n" << image.cols << " " << image.rows << "\n"
      << (host_is_little_endian() ? "-1" : "1") << "\n";
  for (int r = image.rows - 1; r >= 0; --r) {
    out.write(reinterpret_cast<const char*>(image.ptr<float>(r)),
              static_cast<std::streamsize>(image.cols) * 4);
  }
  if (!out) detail::fail("write_pfm: writing '", path, "' failed");
}

DepthImage read_dimg(const std::string& path) {
  std::ifstream in = open_for_reading(path);
  std::string line;
  if (!std::getline(in, line)) detail::fail("'", path, "' is empty");
  std::istringstream header(line);
  std::string magic;
  int version = 0, width = 0, height = 0;
  header >> magic >> version >> width >> height;
  if (magic != "DEPTHAVOID-DIMG") detail::fail("'", path, "' is not a .dimg file");
  if (version != 1) detail::fail("'", path, "' has .dimg version ", version, "; expected 1");
  if (!header || width <= 0 || height <= 0 || width > (1 << 15) || height > (1 << 15)) {
    detail::fail("'", path, "' has a malformed .dimg header '", line, "'");
  }
  DepthImage out(width, height);
  std::vector<unsigned char> buffer(static_cast<size_t>(width) * 2);
  for (int y = 0; y < height; ++y) {
    if (!in.read(reinterpret_cast<char*>(buffer.data()), static_cast<std::streamsize>(buffer.size()))) {
      detail::fail("'", path, "' is truncated: ", y, " of ", height, " rows present");
    }
    std::int16_t* o = out.row(y);
    for (int x = 0; x < width; ++x) {
      const auto u = static_cast<std::uint16_t>(buffer[2 * x] | (buffer[2 * x + 1] << 8));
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

DepthImage load_depth_image(const std::string& path) {
  const std::string ext = extension_of(path);
  if (ext == ".pfm") return DepthImage::from_disparity(read_pfm(path));
  if (ext == ".dimg") return read_dimg(path);
  if (ext == ".png") {
    { open_for_reading(path); }  // a clear message for a missing file
    cv::Mat png = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (png.empty()) detail::fail("'", path, "' is not a readable PNG (truncated or malformed)");
    return DepthImage::from_kitti(png);
  }
  detail::fail("load_depth_image: '", path, "' has extension '", ext,
               "'; expected .pfm, .png (KITTI 16-bit) or .dimg");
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
  detail::fail("save_depth_image: '", path, "' has extension '", ext,
               "'; expected .pfm, .png (KITTI 16-bit) or .dimg");
}

}  // namespace depthavoid
