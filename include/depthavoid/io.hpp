#pragma once
// depthavoid::io: depth image files, the calibration readers, the avoider's config YAML, the
// decision JSON, and the depth files on disk as a StereoCamera. Links core and OpenCV imgcodecs
// (and libyaml, privately); no stereo part, no OpenCV calib3d or video. The YAML reader the
// readers share (depthavoid/io/yaml.hpp) is an implementation detail, not included.

#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/io/decision_json.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/io/sequences.hpp"
