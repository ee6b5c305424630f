#pragma once
// Reading and writing AvoiderConfig (and the matcher's parameters) as YAML. The file is read by
// the io part's own YAML reader (depthavoid/io/yaml.hpp; src/io/yaml.cpp, libyaml), not by OpenCV's
// FileStorage, and written as text by config_to_yaml. Every field has the name of the struct
// member; nested structs are maps. Unknown keys are an error (a typo must not silently fall back
// to a default). The stereo calibration readers (calibration.hpp) use the same YAML reader; only
// an XML calibration goes through cv::FileStorage.

#include <string>

#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"

namespace depthavoid {

/// Everything a config file can set.
struct FileConfig {
  AvoiderConfig avoider;
  StereoMatcherConfig matcher;
};

/// Reads `path` over the defaults in `config` (fields absent from the file keep their value),
/// then validates. Throws Error for a missing/malformed file, an unknown key, a value of the
/// wrong kind, or a value out of range (naming the field).
void read_config(const std::string& path, FileConfig& config);

/// The config as YAML text, every field with its unit in a comment.
std::string config_to_yaml(const FileConfig& config);

}  // namespace depthavoid
