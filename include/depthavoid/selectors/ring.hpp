#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/selectors/ring.hpp.
#include "depthavoid/core/selectors/ring.hpp"
