#pragma once
// depthavoid::core: the depth image type, the cleaning, the pyramid, the corridor test, the
// selectors, the cost and the ObstacleAvoider facade with the StereoCamera interface. Eigen and
// OpenCV core and imgproc only.

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/cost.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/disparity_pyramid.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/evaluation.hpp"
#include "depthavoid/core/flight_path.hpp"
#include "depthavoid/core/near_field.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/pipeline.hpp"
#include "depthavoid/core/selectors/candidate.hpp"
#include "depthavoid/core/selectors/goal.hpp"
#include "depthavoid/core/selectors/quadtree.hpp"
#include "depthavoid/core/selectors/ring.hpp"
#include "depthavoid/core/selectors/tracker.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/core/version.hpp"
