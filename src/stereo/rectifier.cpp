// Rectification of a calibrated stereo rig (rectifier.hpp).

#include "depthavoid/stereo/rectifier.hpp"

#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace depthavoid {

void StereoRectifier::rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left, cv::Mat& right) const {
  cv::remap(left_raw, left, left_map_x, left_map_y, cv::INTER_LINEAR);
  cv::remap(right_raw, right, right_map_x, right_map_y, cv::INTER_LINEAR);
}

RectifiedRig rectify_rig(const cv::Mat& M1, const cv::Mat& D1, const cv::Mat& M2, const cv::Mat& D2, const cv::Mat& R,
                         const cv::Mat& T, cv::Size size, double alpha, double metres_per_t_unit,
                         const std::string& what) {
  if (size.width <= 0 || size.height <= 0)
    detail::fail(what, ": the image size ", size.width, "x", size.height, " is empty");
  if (!(metres_per_t_unit > 0) || !std::isfinite(metres_per_t_unit)) {
    detail::fail(what, ": metres_per_t_unit = ", metres_per_t_unit, " must be finite and > 0");
  }
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(M1, D1, M2, D2, size, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, alpha, size);
  if (std::abs(P2.at<double>(1, 3)) > 1e-9 * std::abs(P2.at<double>(0, 3))) {
    detail::fail(what, " describes a vertical rig; only horizontal stereo is supported");
  }
  RectifiedRig rig;
  StereoGeometry& g = rig.geometry;
  g.focal_px = P1.at<double>(0, 0);
  g.cx_px = P1.at<double>(0, 2);
  g.cy_px = P1.at<double>(1, 2);
  g.baseline_m = metres_per_t_unit * std::abs(P2.at<double>(0, 3)) / P2.at<double>(0, 0);
  g.doffs_px = P2.at<double>(0, 2) - P1.at<double>(0, 2);
  g.width = size.width;
  g.height = size.height;
  g.validate();
  cv::initUndistortRectifyMap(M1, D1, R1, P1, size, CV_32FC1, rig.rectifier.left_map_x, rig.rectifier.left_map_y);
  cv::initUndistortRectifyMap(M2, D2, R2, P2, size, CV_32FC1, rig.rectifier.right_map_x, rig.rectifier.right_map_y);
  return rig;
}

}  // namespace depthavoid
