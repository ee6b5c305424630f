#pragma once
// depthavoid::stereo: the stereo matcher (OpenCV SGBM/BM) with its checks, and the rectifier.
// Links core and OpenCV calib3d and video.

#include "depthavoid/stereo/rectifier.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
