#pragma once
// Reading and writing AvoiderConfig as YAML. The file is read by the io part's own YAML reader
// (depthavoid/io/yaml.hpp; src/io/yaml.cpp, libyaml), not by OpenCV's FileStorage, and written as
// text by config_to_yaml. Every field has the name of the struct member; nested structs are maps.
// Unknown keys are an error (a typo must not silently fall back to a default). The stereo
// calibration readers (calibration.hpp) use the same YAML reader; only an XML calibration goes
// through cv::FileStorage.
//
// The file the command reads also has the matcher's section, `matcher:`: that file is a
// FileConfig, read and written by depthavoid::stereo (depthavoid/stereo/file_config.hpp) with the
// same keys, messages and checks as here. The reader here refuses a file with a `matcher:` key,
// pointing there, rather than ignore settings the caller would then not have.

#include <string>

#include "depthavoid/core/obstacle_avoider.hpp"

namespace depthavoid {

/// Reads `path` over the defaults in `config` (fields absent from the file keep their value),
/// then validates. Throws Error for a missing/malformed file, an unknown key, a value of the
/// wrong kind, or a value out of range (naming the field), and for a file with a `matcher:` key
/// (a FileConfig's: read it with depthavoid::stereo's read_config(path, FileConfig&)).
void read_config(const std::string& path, AvoiderConfig& config);

/// The config as YAML text, every field with its unit in a comment: what read_config reads back.
std::string config_to_yaml(const AvoiderConfig& config);

}  // namespace depthavoid
