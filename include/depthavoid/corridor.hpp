#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/corridor.hpp.
#include "depthavoid/core/corridor.hpp"
