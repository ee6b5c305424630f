#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/sky_detector.hpp.
#include "depthavoid/core/sky_detector.hpp"
