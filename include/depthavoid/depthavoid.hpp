#pragma once
// Umbrella header: core, stereo, io and viz (the simulator: depthavoid/sim/*.hpp). The CMake
// target depthavoid::depthavoid links all of them; depthavoid::core alone is depthavoid/core.hpp.

#include "depthavoid/core.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/io/decision_json.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/io/sequences.hpp"
#include "depthavoid/stereo/rectifier.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
#include "depthavoid/viz/visualize.hpp"
