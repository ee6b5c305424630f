#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/stereo_camera.hpp.
#include "depthavoid/core/stereo_camera.hpp"
