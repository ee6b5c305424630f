#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/version.hpp.
#include "depthavoid/core/version.hpp"
