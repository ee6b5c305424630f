#pragma once
// Compatibility header (depthavoid 0.1 path): the header is now depthavoid/io/config_io.hpp.
#include "depthavoid/io/config_io.hpp"
