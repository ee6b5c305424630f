#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/cost.hpp.
#include "depthavoid/core/cost.hpp"
