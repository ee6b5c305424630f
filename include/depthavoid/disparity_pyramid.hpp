#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/disparity_pyramid.hpp.
#include "depthavoid/core/disparity_pyramid.hpp"
