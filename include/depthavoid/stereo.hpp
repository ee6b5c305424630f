#pragma once
// depthavoid::stereo: the stereo matcher (OpenCV SGBM/BM) with its checks, the rectifier, the
// calibrations for matching (load_calibration, read_opencv_stereo_calibration), the image pairs on
// disk as a StereoCamera, and the command's config file (FileConfig: the avoider's keys and the
// matcher's). Links io (and through it core) and OpenCV calib3d and video.

#include "depthavoid/stereo/calibration.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "depthavoid/stereo/image_pair_sequence.hpp"
#include "depthavoid/stereo/rectifier.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
