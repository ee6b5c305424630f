#pragma once
// Umbrella header: the whole depthavoid library.

#include "depthavoid/camera.hpp"
#include "depthavoid/corridor.hpp"
#include "depthavoid/depth_image.hpp"
#include "depthavoid/disparity_pyramid.hpp"
#include "depthavoid/error.hpp"
#include "depthavoid/sky_detector.hpp"
#include "depthavoid/speck_filter.hpp"
#include "depthavoid/version.hpp"
