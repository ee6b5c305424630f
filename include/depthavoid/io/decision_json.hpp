#pragma once
// A Decision as the command's decision JSON (docs/formats.md, "The decision JSON"): one home for
// the layout that `depthavoid pair|depth|sequence` print and Python's Decision.to_dict() returns.

#include <string>

#include "depthavoid/core/obstacle_avoider.hpp"

namespace depthavoid {

/// `d` as one line of JSON: source, pixel (null for a hover), target_camera, target_vehicle,
/// free_distance_m, yaw_hint, decision_distance_m, goal_clamped, goal_behind, budget_exhausted,
/// timings_us (with `matching_us`, the stereo matching's time, 0 without matching) and counts.
/// Keys in alphabetical order at every level; a number is written in the shortest form that
/// reads back to the same double, always with a '.' or an exponent (a real stays a real), and a
/// non-finite one as null. Thread-safe (no shared state).
std::string decision_to_json(const Decision& d, double matching_us = 0.0);

}  // namespace depthavoid
