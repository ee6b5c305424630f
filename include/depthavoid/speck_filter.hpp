#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/speck_filter.hpp.
#include "depthavoid/core/speck_filter.hpp"
