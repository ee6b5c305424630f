#pragma once
// StereoGeometry — the rectified stereo camera (paper §3.1, eq. 1–3 and 9).
//
// Frames: camera frame x right, y down, z forward, origin at the left camera centre
// (docs/usage.md, "Frames, attitude and time").
// Pixel (x, y) is the centre of column x, row y.

#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Core>
#include <Eigen/LU>

#include "depthavoid/core/error.hpp"

namespace depthavoid {

/// The largest image side (px) a geometry, and every reader of the io part, takes: a 16384 x
/// 16384 image has 2^28 pixels (512 MiB as a depth image).
constexpr int kMaxImageSide = 1 << 14;
/// validate()'s ranges, wide enough for any real camera, narrow enough that every derived
/// quantity stays finite (docs/formats.md, "Limits"): the focal length within 1/kGeometryFocalFactor
/// to kGeometryFocalFactor x the larger image side (a field of view between about 0.014 deg and
/// 179.97 deg), the principal point no farther than kGeometryPrincipalPointSides image sides
/// outside the image, a baseline in [kGeometryMinBaselineM, kGeometryMaxBaselineM], |doffs| at
/// most kGeometryMaxDoffsPx. The calibration readers check tighter, plausible ranges on top.
constexpr double kGeometryFocalFactor = 4096.0;
constexpr double kGeometryPrincipalPointSides = 4.0;
constexpr double kGeometryMinBaselineM = 1e-6;    ///< 1 um
constexpr double kGeometryMaxBaselineM = 1000.0;  ///< 1 km
constexpr double kGeometryMaxDoffsPx = 32768.0;   ///< 16 x the largest disparity d/16 can hold

/// Intrinsics of the rectified left camera plus the stereo baseline.
///
/// Invariant after validate(): all finite, width and height in 1..kMaxImageSide, focal_px,
/// cx_px, cy_px, baseline_m and doffs_px within the ranges above.
/// A plain value type; safe to share between threads.
struct StereoGeometry {
  double focal_px = 0.0;    ///< focal length f (px), equal in x and y after rectification
  double cx_px = 0.0;       ///< principal point x of the left camera (px)
  double cy_px = 0.0;       ///< principal point y (px)
  double baseline_m = 0.0;  ///< baseline b between the camera centres (m)
  double doffs_px = 0.0;    ///< x-offset of the right principal point minus the left's (px), eq. 3
  int width = 0;            ///< image width (px)
  int height = 0;           ///< image height (px)

  /// Pinhole camera with the principal point at the image centre ((w−1)/2, (h−1)/2).
  /// hfov_rad is the horizontal field of view (rad); f = (w/2) / tan(hfov/2).
  /// The paper's rig (§2): 64° horizontal, b = 0.30 m, so f ≈ 512 px at 640×480.
  static StereoGeometry from_fov(int width, int height, double hfov_rad, double baseline_m) {
    detail::require_in_range("width", width, 1, 1 << 15, " px");
    detail::require_in_range("height", height, 1, 1 << 15, " px");
    detail::require_in_range("hfov_rad", hfov_rad, 1e-3, 3.1, " rad");
    StereoGeometry g;
    g.focal_px = 0.5 * width / std::tan(0.5 * hfov_rad);
    g.cx_px = 0.5 * (width - 1);
    g.cy_px = 0.5 * (height - 1);
    g.baseline_m = baseline_m;
    g.width = width;
    g.height = height;
    g.validate();
    return g;
  }

  /// Throws Error naming the first field out of range.
  void validate() const {
    auto finite = [](const char* field, double v) {
      if (!std::isfinite(v)) detail::fail("StereoGeometry.", field, " = ", v, " must be finite");
    };
    finite("focal_px", focal_px);
    finite("cx_px", cx_px);
    finite("cy_px", cy_px);
    finite("baseline_m", baseline_m);
    finite("doffs_px", doffs_px);
    if (!(focal_px > 0)) detail::fail("StereoGeometry.focal_px = ", focal_px, " must be > 0");
    if (!(baseline_m > 0)) detail::fail("StereoGeometry.baseline_m = ", baseline_m, " must be > 0");
    detail::require_in_range("StereoGeometry.width", width, 1, kMaxImageSide, " px");
    detail::require_in_range("StereoGeometry.height", height, 1, kMaxImageSide, " px");
    const double side = width > height ? width : height;
    if (!(focal_px >= side / kGeometryFocalFactor && focal_px <= side * kGeometryFocalFactor)) {
      detail::fail("StereoGeometry.focal_px = ", focal_px, " px is outside [", side / kGeometryFocalFactor, ", ",
                   side * kGeometryFocalFactor, "] px (1/", kGeometryFocalFactor, " to ", kGeometryFocalFactor,
                   " x the larger image side, ", side, " px)");
    }
    const double reach = kGeometryPrincipalPointSides * side;
    if (!(cx_px >= -reach && cx_px <= width + reach)) {
      detail::fail("StereoGeometry.cx_px = ", cx_px, " px is outside [", -reach, ", ", width + reach, "] px (",
                   kGeometryPrincipalPointSides, " image sides beyond the ", width, " px wide image)");
    }
    if (!(cy_px >= -reach && cy_px <= height + reach)) {
      detail::fail("StereoGeometry.cy_px = ", cy_px, " px is outside [", -reach, ", ", height + reach, "] px (",
                   kGeometryPrincipalPointSides, " image sides beyond the ", height, " px high image)");
    }
    detail::require_in_range("StereoGeometry.baseline_m", baseline_m, kGeometryMinBaselineM, kGeometryMaxBaselineM,
                             " m");
    detail::require_in_range("StereoGeometry.doffs_px", doffs_px, -kGeometryMaxDoffsPx, kGeometryMaxDoffsPx, " px");
  }

  /// b·f (m·px): depth Z = b·f / (δ + doffs), eq. 3.
  double bf() const { return baseline_m * focal_px; }

  /// Depth (m) of disparity δ (px); +inf for δ + doffs ≤ 0 (at or beyond infinity).
  double depth_from_disparity(double disparity_px) const {
    const double s = disparity_px + doffs_px;
    return s > 0 ? bf() / s : std::numeric_limits<double>::infinity();
  }

  /// Disparity δ (px) of depth Z (m); Z = +inf gives −doffs.
  double disparity_from_depth(double depth_m) const { return bf() / depth_m - doffs_px; }

  /// Eq. 9: the point at depth Z (m) on the ray of pixel (x, y).
  Eigen::Vector3d point_from_pixel(double x_px, double y_px, double depth_m) const {
    return {depth_m * (x_px - cx_px) / focal_px, depth_m * (y_px - cy_px) / focal_px, depth_m};
  }

  /// Eq. 1 (left camera): the pixel of a point in front of the camera (p_cam.z() > 0).
  Eigen::Vector2d pixel_from_point(const Eigen::Vector3d& p_cam) const {
    return {focal_px * p_cam.x() / p_cam.z() + cx_px, focal_px * p_cam.y() / p_cam.z() + cy_px};
  }

  /// Unit direction of the ray through pixel (x, y).
  Eigen::Vector3d ray_direction(double x_px, double y_px) const {
    return point_from_pixel(x_px, y_px, 1.0).normalized();
  }

  /// True when (x, y) lies on the image, pixel centres 0..w−1 with half a pixel of border.
  bool contains(double x_px, double y_px) const {
    return x_px >= -0.5 && y_px >= -0.5 && x_px < width - 0.5 && y_px < height - 0.5;
  }

  /// The same camera at another resolution (images resized by new_width / width in x and
  /// new_height / height in y; a uniform scale is expected, f takes the x scale). Pixel centres
  /// map as x' = (x + 0.5)·s − 0.5; disparities and doffs scale with s.
  StereoGeometry scaled(int new_width, int new_height) const {
    validate();
    detail::require_in_range("new_width", new_width, 1, 1 << 15, " px");
    detail::require_in_range("new_height", new_height, 1, 1 << 15, " px");
    const double sx = static_cast<double>(new_width) / width;
    const double sy = static_cast<double>(new_height) / height;
    StereoGeometry g = *this;
    g.focal_px = focal_px * sx;
    g.cx_px = (cx_px + 0.5) * sx - 0.5;
    g.cy_px = (cy_px + 0.5) * sy - 0.5;
    g.doffs_px = doffs_px * sx;
    g.width = new_width;
    g.height = new_height;
    return g;
  }
};

/// Pose of the (left) camera in a fixed world frame, e.g. a flight stack's odometry frame:
/// p_world = R_world_cam · p_cam + t_world_cam (camera axes x right, y down, z forward).
struct CameraPose {
  Eigen::Matrix3d R_world_cam = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_world_cam = Eigen::Vector3d::Zero();  ///< m

  /// Throws Error unless R is a rotation and both are finite; `what` names the pose.
  void validate(const char* what) const;
};

/// How the camera sits on the vehicle, eq. 18: p_vehicle = R_vehicle_cam · p_cam + t_vehicle_cam
/// (camera axes x right, y down, z forward). The vehicle frame is the flight stack's: the ready
/// mountings below give FRD (x forward, y right, z down: PX4, aerospace) and FLU (x forward,
/// y left, z up: ROS REP 103) for a forward-looking camera pitched up by `pitch_deg` (negative:
/// down), its centre at `t_vehicle_cam` (m, vehicle frame). Identity R is the paper's case: the
/// vehicle frame is the camera frame.
struct CameraMount {
  Eigen::Matrix3d R_vehicle_cam = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_vehicle_cam = Eigen::Vector3d::Zero();  ///< m

  static CameraMount forward_looking_frd(double pitch_deg = 0.0,
                                         const Eigen::Vector3d& t_vehicle_cam = Eigen::Vector3d::Zero()) {
    Eigen::Matrix3d axes;  // columns: the camera's x (right), y (down), z (forward) in FRD
    axes << 0, 0, 1,       //
        1, 0, 0,           //
        0, 1, 0;
    // Pitch up: about FRD's y (right) by +pitch turns forward (1, 0, 0) toward up (−z).
    return {rotation_about_y(pitch_deg) * axes, t_vehicle_cam};
  }
  static CameraMount forward_looking_flu(double pitch_deg = 0.0,
                                         const Eigen::Vector3d& t_vehicle_cam = Eigen::Vector3d::Zero()) {
    Eigen::Matrix3d axes;  // columns: the camera's x (right), y (down), z (forward) in FLU
    axes << 0, 0, 1,       //
        -1, 0, 0,          //
        0, -1, 0;
    // Pitch up: about FLU's y (left) by −pitch turns forward toward up (+z).
    return {rotation_about_y(-pitch_deg) * axes, t_vehicle_cam};
  }

 private:
  static Eigen::Matrix3d rotation_about_y(double deg) {
    const double a = deg * 3.14159265358979323846 / 180.0, c = std::cos(a), s = std::sin(a);
    Eigen::Matrix3d r;
    r << c, 0, s,  //
        0, 1, 0,   //
        -s, 0, c;
    return r;
  }
};

namespace detail {
/// Throws Error naming `what` unless R and t are finite and R is a rotation (|RᵀR − I| ≤ 1e-6,
/// det R = +1).
inline void require_rigid(const char* what, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  if (!R.allFinite() || !t.allFinite()) fail(what, ": R and t must be finite");
  const double orthogonality = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (orthogonality > 1e-6 || R.determinant() < 0) {
    fail(what, ": R is not a rotation (|R^T R - I| = ", orthogonality, ", det = ", R.determinant(),
         "; expected 0 and +1)");
  }
}
}  // namespace detail

inline void CameraPose::validate(const char* what) const { detail::require_rigid(what, R_world_cam, t_world_cam); }

}  // namespace depthavoid
