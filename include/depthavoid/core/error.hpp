#pragma once
// depthavoid::Error — the one exception type of the library (docs/usage.md, "Exit codes and errors").
//
// Misuse (a wrong cv::Mat type, empty or mismatched images, a config value out of range, an
// unreadable file) throws Error. Expected outcomes (no free corridor, a lost track) are values.

#include <sstream>
#include <stdexcept>
#include <string>

namespace depthavoid {

/// Thrown on bad input. what() starts with "depthavoid: " and names the field, the value and the
/// bound that was violated.
class Error : public std::invalid_argument {
 public:
  explicit Error(const std::string& message) : std::invalid_argument("depthavoid: " + message) {}
};

namespace detail {

/// Builds a message from any streamable pieces: fail("field ", name, " = ", v, " must be > 0").
template <typename... Parts>
[[noreturn]] inline void fail(const Parts&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  throw Error(out.str());
}

/// Throws unless lo <= value <= hi, naming the field, the value and the bounds.
template <typename T>
inline void require_in_range(const char* field, T value, T lo, T hi, const char* unit = "") {
  if (!(value >= lo && value <= hi)) {
    fail(field, " = ", value, unit, " is out of range [", lo, unit, ", ", hi, unit, "]");
  }
}

}  // namespace detail
}  // namespace depthavoid
