#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/stereo_geometry.hpp.
#include "depthavoid/core/stereo_geometry.hpp"
