#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/obstacle_avoider.hpp.
#include "depthavoid/core/obstacle_avoider.hpp"
