#pragma once
// Internal to the library (not installed): the directory listing of the disk sources, shared by
// DepthFileSequence (sequences.cpp) and depthavoid::stereo's ImagePairSequence
// (src/stereo/image_pair_sequence.cpp). Defined in sequences.cpp.

#include <filesystem>
#include <string>
#include <vector>

namespace depthavoid::detail {

/// The regular files in `dir`, sorted by name.
std::vector<std::string> sorted_files(const std::filesystem::path& dir);

/// Throws Error "'<dir>' is not a directory" unless it is one.
void require_dir(const std::filesystem::path& dir);

}  // namespace depthavoid::detail
