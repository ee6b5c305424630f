#pragma once
// Internal to the io part (not installed): reading binary files without trusting their headers.
// Defined in binary_file.cpp.

#include <cstdint>
#include <fstream>
#include <istream>
#include <string>
#include <vector>

namespace depthavoid::detail {

/// `path` opened for binary reading; Error naming it when it cannot be opened.
std::ifstream open_for_reading(const std::string& path);

/// Bytes left in `in` after its position; -1 when the stream cannot tell (not seekable).
std::int64_t bytes_left(std::istream& in);

/// Reads exactly `n` bytes into `out` (resized as the data arrives, so that a short file never
/// makes it allocate more than it holds); false when the file ends first.
bool read_bounded(std::istream& in, std::int64_t n, std::vector<char>& out);

}  // namespace depthavoid::detail
