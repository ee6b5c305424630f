// Reading binary files without trusting their headers (binary_file.hpp).

#include "binary_file.hpp"

#include <algorithm>

#include "depthavoid/core/error.hpp"

namespace depthavoid::detail {

std::ifstream open_for_reading(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) detail::fail("cannot open '", path, "' for reading (missing or unreadable)");
  return in;
}

std::int64_t bytes_left(std::istream& in) {
  const std::streampos here = in.tellg();
  if (here == std::streampos(-1)) return -1;
  in.seekg(0, std::ios::end);
  const std::streampos end = in.tellg();
  in.seekg(here);
  if (end == std::streampos(-1) || !in) {
    in.clear();
    in.seekg(here);
    return -1;
  }
  return static_cast<std::int64_t>(end - here);
}

bool read_bounded(std::istream& in, std::int64_t n, std::vector<char>& out) {
  out.clear();
  const std::int64_t left = bytes_left(in);
  if (left >= 0 && left < n) return false;
  if (left >= 0) {
    out.resize(static_cast<size_t>(n));
    return static_cast<bool>(in.read(out.data(), static_cast<std::streamsize>(n)));
  }
  constexpr std::int64_t kChunk = 1 << 20;
  while (static_cast<std::int64_t>(out.size()) < n) {
    const std::int64_t take = std::min(kChunk, n - static_cast<std::int64_t>(out.size()));
    const size_t at = out.size();
    out.resize(at + static_cast<size_t>(take));
    if (!in.read(out.data() + at, static_cast<std::streamsize>(take))) return false;
  }
  return true;
}

}  // namespace depthavoid::detail
