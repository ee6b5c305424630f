#pragma once
// The cost function of target selection (paper §4.3.1, eq. 12–14).
//
//   K(Z, Δα_x, Δα_y) = c_z·Z + c_x·Δα_x + c_y·Δα_y                      (eq. 12)
//   Δα_x = |α_x,path − α_x,ref|,  Δα_y = |α_y,path − α_y,ref|            (eq. 13)
//   α_x = atan2(X, Z) (azimuth),  α_y = atan2(Y, √(X² + Z²)) (elevation)  (eq. 14)
//
// The reference is the velocity (quadtree search) or the previous target (ring search).

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "depthavoid/core/error.hpp"

namespace depthavoid {

/// Weights of eq. 12. The paper sets c_z = 0 (every candidate corridor is free, so prefer the
/// smallest change of direction); c_x ≠ c_y gives priority to keeping heading or altitude.
struct CostWeights {
  double distance_per_m = 0.0;     ///< c_z (1/m); negative prefers corridors that stay free longer
  double azimuth_per_rad = 1.0;    ///< c_x (1/rad): change of heading
  double elevation_per_rad = 1.0;  ///< c_y (1/rad): change of altitude
  /// m; Z in eq. 12 is the corridor's free distance, capped here (a corridor with no obstacle
  /// at all has Z = +inf).
  double distance_cap_m = 100.0;

  void validate() const {
    auto finite = [](const char* field, double v) {
      if (!std::isfinite(v)) detail::fail("CostWeights.", field, " = ", v, " must be finite");
    };
    finite("distance_per_m", distance_per_m);
    finite("azimuth_per_rad", azimuth_per_rad);
    finite("elevation_per_rad", elevation_per_rad);
    if (!(azimuth_per_rad >= 0)) detail::fail("CostWeights.azimuth_per_rad = ", azimuth_per_rad, " must be >= 0");
    if (!(elevation_per_rad >= 0)) {
      detail::fail("CostWeights.elevation_per_rad = ", elevation_per_rad, " must be >= 0");
    }
    if (!(distance_cap_m > 0) || !std::isfinite(distance_cap_m)) {
      detail::fail("CostWeights.distance_cap_m = ", distance_cap_m, " must be finite and > 0 m");
    }
  }
};

/// Spherical angles of a direction in the camera frame (eq. 14), radians.
struct DirectionAngles {
  double azimuth_rad = 0.0;    ///< α_x = atan2(X, Z): positive to the right
  double elevation_rad = 0.0;  ///< α_y = atan2(Y, √(X² + Z²)): positive downwards (y down)
};

inline DirectionAngles direction_angles(const Eigen::Vector3d& p_cam) {
  return {std::atan2(p_cam.x(), p_cam.z()), std::atan2(p_cam.y(), std::hypot(p_cam.x(), p_cam.z()))};
}

namespace detail {

/// A bound (rad) on |atan2_bounded(y, x) − std::atan2(y, x)|, with a wide margin: the series of
/// atan2_bounded stops after u²³ with |u| ≤ tan(π/8), so its truncation error is below
/// tan(π/8)²⁵/25 ≈ 1.1·10⁻¹¹, and the rounding of the few operations around it is ~10⁻¹⁶.
inline constexpr double kAtan2BoundedError = 1e-9;

/// atan2(y, x) within kAtan2BoundedError, without the library call: the octant reduction to
/// t = min/max ∈ [0, 1], then atan(t) = π/4 + atan((t − 1)/(t + 1)) above tan(π/8), and the
/// Taylor series of atan on |u| ≤ tan(π/8). Not finite, or (0, 0): std::atan2.
inline double atan2_bounded(double y, double x) {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kTanPi8 = 0.41421356237309503;
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay), mn = std::min(ax, ay);
  if (!(std::isfinite(x) && std::isfinite(y)) || !(mx > 0)) return std::atan2(y, x);
  const double t = mn / mx;
  const bool big = t > kTanPi8;
  const double u = big ? (t - 1.0) / (t + 1.0) : t;
  const double s = u * u;
  double p = -1.0 / 23;
  p = p * s + 1.0 / 21;
  p = p * s - 1.0 / 19;
  p = p * s + 1.0 / 17;
  p = p * s - 1.0 / 15;
  p = p * s + 1.0 / 13;
  p = p * s - 1.0 / 11;
  p = p * s + 1.0 / 9;
  p = p * s - 1.0 / 7;
  p = p * s + 1.0 / 5;
  p = p * s - 1.0 / 3;
  p = p * s + 1.0;
  double r = u * p + (big ? 0.25 * kPi : 0.0);
  if (ay > ax) r = 0.5 * kPi - r;
  if (x < 0) r = kPi - r;
  return y < 0 ? -r : r;
}

/// direction_angles through atan2_bounded (and √ for hypot): each angle within
/// 2·kAtan2BoundedError of direction_angles'.
inline DirectionAngles direction_angles_bounded(const Eigen::Vector3d& p_cam) {
  const double x = p_cam.x(), y = p_cam.y(), z = p_cam.z();
  return {atan2_bounded(x, z), atan2_bounded(y, std::sqrt(x * x + z * z))};
}

}  // namespace detail

/// |a − b| for angles, wrapped into [0, π] (eq. 13; the wrap only matters behind the camera).
inline double angle_difference(double a_rad, double b_rad) {
  constexpr double kPi = 3.14159265358979323846;
  double d = std::abs(a_rad - b_rad);
  if (d <= kPi) return d;  // what fmod would leave unchanged, without its library call
  d = std::fmod(d, 2.0 * kPi);
  return d > kPi ? 2.0 * kPi - d : d;
}

/// The direction part of eq. 12: c_x·Δα_x + c_y·Δα_y.
inline double direction_cost(const CostWeights& w, const DirectionAngles& candidate, const DirectionAngles& reference) {
  return w.azimuth_per_rad * angle_difference(candidate.azimuth_rad, reference.azimuth_rad) +
         w.elevation_per_rad * angle_difference(candidate.elevation_rad, reference.elevation_rad);
}

/// The distance part of eq. 12: c_z·min(Z, cap).
inline double distance_cost(const CostWeights& w, double free_distance_m) {
  return w.distance_per_m * std::min(free_distance_m, w.distance_cap_m);
}

/// Eq. 12 for a candidate direction whose corridor is free up to free_distance_m.
inline double cost(const CostWeights& w, double free_distance_m, const Eigen::Vector3d& candidate_cam,
                   const Eigen::Vector3d& reference_cam) {
  return distance_cost(w, free_distance_m) +
         direction_cost(w, direction_angles(candidate_cam), direction_angles(reference_cam));
}

}  // namespace depthavoid
