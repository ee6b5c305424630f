#pragma once
// Umbrella header: the whole depthavoid library.

#include "depthavoid/camera.hpp"
#include "depthavoid/corridor.hpp"
#include "depthavoid/cost.hpp"
#include "depthavoid/depth_image.hpp"
#include "depthavoid/disparity_pyramid.hpp"
#include "depthavoid/error.hpp"
#include "depthavoid/obstacle_avoider.hpp"
#include "depthavoid/selectors/candidate.hpp"
#include "depthavoid/selectors/quadtree.hpp"
#include "depthavoid/selectors/ring.hpp"
#include "depthavoid/selectors/tracker.hpp"
#include "depthavoid/sky_detector.hpp"
#include "depthavoid/speck_filter.hpp"
#include "depthavoid/stereo_camera.hpp"
#include "depthavoid/version.hpp"
