#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/core/flight_path.hpp.
#include "depthavoid/core/flight_path.hpp"
