#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/viz/visualize.hpp.
#include "depthavoid/viz/visualize.hpp"
