#pragma once
// The cv::Mat checks that the depth image conversions (core) and the depth files (io) share: the
// name of a type in an error message, and the refusal of an empty image. An implementation
// detail, public only so that core and io use one copy; not part of depthavoid/core.hpp.

#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/error.hpp"

namespace depthavoid::detail {

/// "CV_16SC1" and the like, as error messages name a cv::Mat type.
inline std::string type_name(int type) {
  switch (type) {
    case CV_8UC1: return "CV_8UC1";
    case CV_8UC3: return "CV_8UC3";
    case CV_8UC4: return "CV_8UC4";
    case CV_16UC1: return "CV_16UC1";
    case CV_16SC1: return "CV_16SC1";
    case CV_32SC1: return "CV_32SC1";
    case CV_32FC1: return "CV_32FC1";
    case CV_64FC1: return "CV_64FC1";
    default: return cv::typeToString(type);
  }
}

/// Throws "<what>: the image is empty" for an empty image.
inline void require_non_empty(const cv::Mat& m, const char* what) {
  if (m.empty()) fail(what, ": the image is empty");
}

}  // namespace depthavoid::detail
