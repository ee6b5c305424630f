#pragma once
// Internal to the io part (not installed): text of a file quoted in an Error message.

#include <cstddef>
#include <string>

namespace depthavoid::detail {

/// `s` for a message: control bytes and DEL escaped as \xNN (a message is one printable line),
/// at most `max` characters of it, then "...". Defined in yaml.cpp.
std::string printable(const std::string& s, std::size_t max = 40);

}  // namespace depthavoid::detail
