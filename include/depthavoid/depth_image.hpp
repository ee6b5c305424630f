#pragma once
// Compatibility header (depthavoid 0.1 path): the type is now depthavoid/core/depth_image.hpp,
// its files (load_depth_image, save_depth_image, read_dimg, write_dimg, read_pfm, write_pfm)
// depthavoid/io/depth_io.hpp.
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/io/depth_io.hpp"
