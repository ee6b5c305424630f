#pragma once
// Compatibility header (depthavoid 0.1 path): the matcher is now depthavoid/stereo/stereo_matcher.hpp,
// the disk sources depthavoid/io/sequences.hpp.
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/sequences.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
