#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/error.hpp.
#include "depthavoid/core/error.hpp"
