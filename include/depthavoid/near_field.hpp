#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/near_field.hpp.
#include "depthavoid/core/near_field.hpp"
