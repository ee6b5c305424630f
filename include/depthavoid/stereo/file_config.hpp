#pragma once
// The config file of the command (`depthavoid config`, `--config`): the avoider's keys at the top
// level (depthavoid/io/config_io.hpp, which this includes) and the matcher's in the section
// `matcher:`. Part of depthavoid::stereo; docs/formats.md describes the file.

#include <string>

#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"

namespace depthavoid {

/// Everything a config file can set.
struct FileConfig {
  AvoiderConfig avoider;
  StereoMatcherConfig matcher;

  /// avoider.validate(), then matcher.validate().
  void validate() const;
};

/// Reads `path` over the defaults in `config` (fields absent from the file keep their value),
/// then validates. Throws Error for a missing/malformed file, an unknown key, a value of the
/// wrong kind, or a value out of range (naming the field).
void read_config(const std::string& path, FileConfig& config);

/// The config as YAML text, every field with its unit in a comment: config_to_yaml of the
/// avoider, then the `matcher:` section.
std::string config_to_yaml(const FileConfig& config);

}  // namespace depthavoid
