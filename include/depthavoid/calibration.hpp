#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/io/calibration.hpp.
#include "depthavoid/io/calibration.hpp"
