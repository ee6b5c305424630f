#pragma once
// The path the vehicle can fly onto a new ray (docs/algorithm.md, "The path the vehicle can fly").
//
// The corridor test checks a cylinder around a ray from the camera centre, but a vehicle that
// moves with velocity v0 cannot jump onto a new ray: a flight stack given a velocity setpoint
// toward the target reacts after its latency L, then changes the velocity along the straight
// line from v0 to the setpoint v1 = v_max·u (u the new ray's unit direction) with at most the
// acceleration a. Its path
//     p(t) = v0·t                                        t ≤ L
//     p(t) = v0·t + ½·a·e·(t − L)²,  e = (v1 − v0)/|v1 − v0|   L ≤ t ≤ L + T,  T = |v1 − v0|/a
//     p(t) = p(L + T) + v1·(t − L − T)                    afterwards
// leaves the ray sideways. Its distance from the ray's line (the component of p ⊥ u) is
//     |v0⊥|·(t)                      during the latency,
//     |v0⊥|·(L + s − s²/(2T))        at s = t − L into the turn (v1⊥ = 0, so e⊥ = −v0⊥/(a·T)),
// which grows monotonically to |v0⊥|·(L + T/2) at the end of the turn and stays there. Every
// point within r of the path is therefore within r + |v0⊥|·(L + T/2) of the ray: the corridor of
// that radius around the ray contains everything the vehicle sweeps (an exact bound on the
// offset, not a sampled one). A path that first moves backwards along u (v0·u < 0) is charged
// its backward excursion on top, since the camera has not seen what lies behind it.
//
// Braking: a hover is a zero setpoint; the vehicle stops within v²/(2a) + v·L. The decision
// distance τ must therefore be at least that plus r at the current speed (stopping_distance_m).

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "depthavoid/core/error.hpp"

namespace depthavoid {

/// What the avoider assumes of the vehicle that flies its decisions.
struct VehicleLimits {
  double max_speed_mps = 5.0;          ///< m/s: the speed the flight stack flies toward a target
  double max_acceleration_mps2 = 2.0;  ///< m/s²: the largest change of velocity per second
  /// s: from the image's exposure to the vehicle's reaction (processing, transport, the flight
  /// stack's control loop): the vehicle keeps its velocity for this long.
  double latency_s = 0.1;

  /// The plausible ranges (docs/formats.md): beyond them a value is a unit mistake, and the path
  /// offset and the stopping distance of a frame at up to kMaxVehicleSpeedMps would leave the
  /// range of a double (a subnormal acceleration makes the turn last forever).
  static constexpr double kMinSpeedMps = 0.01, kMaxSpeedMps = 100.0;
  static constexpr double kMinAccelerationMps2 = 0.01, kMaxAccelerationMps2 = 100.0;
  static constexpr double kMaxLatencyS = 10.0;

  /// Throws Error naming the first field out of range.
  void validate() const {
    detail::require_in_range("VehicleLimits.max_speed_mps", max_speed_mps, kMinSpeedMps, kMaxSpeedMps, " m/s");
    detail::require_in_range("VehicleLimits.max_acceleration_mps2", max_acceleration_mps2, kMinAccelerationMps2,
                             kMaxAccelerationMps2, " m/s^2");
    detail::require_in_range("VehicleLimits.latency_s", latency_s, 0.0, kMaxLatencyS, " s");
  }
};

/// The fastest velocity (m/s) a frame may carry (`Frame::v_cam`, `Frame::v_vehicle`): a faster
/// one is an input Error naming it (odometry in another unit, or garbage). Up to it, with limits
/// that validate, every path offset and stopping distance is finite.
constexpr double kMaxVehicleSpeedMps = 1000.0;

/// v²/(2a) + v·L (m): how far a vehicle at `speed_mps` travels before it stands still.
inline double braking_distance_m(const VehicleLimits& limits, double speed_mps) {
  const double v = std::abs(speed_mps);
  return v * v / (2.0 * limits.max_acceleration_mps2) + v * limits.latency_s;
}

/// The smallest decision distance (m) that lets the vehicle stop before an obstacle of the
/// corridor: braking distance plus the corridor radius r.
inline double stopping_distance_m(const VehicleLimits& limits, double speed_mps, double radius_m) {
  return braking_distance_m(limits, speed_mps) + radius_m;
}

/// How far (m) the path from velocity `v0` onto the ray of direction `direction` (any length,
/// not zero; both in one frame) leaves that ray's line: |v0⊥|·(L + T/2), plus the backward
/// excursion along the ray when v0 points away from it. Adding it to the corridor radius gives
/// a corridor that contains the whole swept path (see the header comment).
inline double path_offset_m(const VehicleLimits& limits, const Eigen::Vector3d& v0, const Eigen::Vector3d& direction) {
  const double n = direction.norm();
  if (!(n > 0) || !std::isfinite(n) || !v0.allFinite()) {
    detail::fail("path_offset_m: the direction must be finite and non-zero and v0 finite");
  }
  const Eigen::Vector3d u = direction / n;
  const double v_along = v0.dot(u);
  const Eigen::Vector3d v_perp = v0 - v_along * u;
  const Eigen::Vector3d v1 = limits.max_speed_mps * u;
  const double a = limits.max_acceleration_mps2;
  const double dv = (v1 - v0).norm();
  const double turn_s = dv / a;  // T
  double offset = v_perp.norm() * (limits.latency_s + 0.5 * turn_s);
  if (v_along < 0) {
    // Backwards along u: during the latency, then while the acceleration's share along u,
    // a·(v_max − v_along)/|v1 − v0|, brings the velocity along u to zero.
    const double a_along = dv > 0 ? a * (limits.max_speed_mps - v_along) / dv : a;
    offset += -v_along * limits.latency_s + v_along * v_along / (2.0 * a_along);
  }
  return offset;
}

}  // namespace depthavoid
