#pragma once
// depthavoid::io: depth image files, the calibration readers, the config YAML, the decision
// JSON and the disk sources (image pairs and depth files as StereoCamera). Links stereo and OpenCV imgcodecs (and libyaml, privately). The
// YAML reader the readers share (depthavoid/io/yaml.hpp) is an implementation detail, not included.

#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/io/decision_json.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/io/sequences.hpp"
