#pragma once
// Closed-loop flight: a point-mass vehicle with speed and acceleration limits flies the avoider's
// decisions as a flight stack would, at camera rate: a target becomes a velocity setpoint toward
// it at full speed, hover a zero setpoint (brake) and a yaw toward the hint; the yaw follows the
// flight direction or, by YawPolicy, turns toward the target. Nothing in the loop overrides or
// filters a decision: what the vehicle flies is what ObstacleAvoider said.

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/sim/renderer.hpp"
#include "depthavoid/sim/scene.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"

namespace depthavoid::sim {

/// The vehicle (§5: 5 m/s, 2 m/s²).
struct VehicleConfig {
  double max_speed_mps = 5.0;
  double max_acceleration_mps2 = 2.0;
  double max_yaw_rate_radps = 0.8;  ///< rad/s
  double radius_m = 1.0;            ///< collision radius
  /// m/s: above this speed the yaw follows the velocity (the flight direction, so the camera sees
  /// the path ahead); below it, the commanded direction. +inf: always the command.
  double yaw_from_velocity_above_mps = 1.0;
  /// m/s: when hovering, the vehicle yaws toward the hint only when slower than this; until then
  /// it brakes with the camera looking along its motion. Default 0.5 m/s; +inf: it yaws at once
  /// while braking.
  double hover_yaw_max_speed_mps = 0.5;
  /// Camera mounting misalignment (eq. 18): p_vehicle = R_vehicle_cam · p_cam + t_vehicle_cam,
  /// vehicle axes x right, y down, z forward (the camera's when aligned).
  Eigen::Matrix3d R_vehicle_cam = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_vehicle_cam = Eigen::Vector3d::Zero();
  /// The body tilts with its acceleration, as a multirotor's or a helicopter's does: its up axis
  /// along the thrust, a − g (11.5° at 2 m/s²), the yaw kept. The camera, fixed to the body, tilts
  /// with it. Off: the body stays level (the paper's simulation).
  bool tilt_with_acceleration = false;

  void validate() const;
};

/// The vehicle's state in the world frame.
struct VehicleState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< m
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< m/s
  double yaw_rad = 0.0;                                ///< heading: 0 east, counter-clockwise
};

/// Rotation from the vehicle frame (x right, y down, z forward) to the world (x east, y north,
/// z up) for a level vehicle at heading yaw.
Eigen::Matrix3d R_world_vehicle(double yaw_rad);
/// The body tilted so that its up axis (−y of the vehicle frame) lies along the thrust direction
/// a − g (world z up, g = 9.81 m/s² down), the yaw kept; level for a = 0.
Eigen::Matrix3d R_world_vehicle(double yaw_rad, const Eigen::Vector3d& acceleration_world);

/// One physics step toward a commanded velocity: acceleration limited to max_acceleration,
/// speed to max_speed, yaw turned toward `desired_yaw_rad` at most max_yaw_rate. Changes
/// `state` only (no other state), so it is safe on distinct states from several threads.
void step_vehicle(VehicleState& state, const Eigen::Vector3d& commanded_velocity, double desired_yaw_rad,
                  const VehicleConfig& config, double dt_s);

enum class DepthSource { kIdeal, kStereoSGBM, kStereoBM };
const char* to_string(DepthSource source);

/// How the vehicle yaws while it flies toward a target.
enum class YawPolicy {
  /// The yaw follows the velocity (the flight direction) above yaw_from_velocity_above_mps,
  /// below it the setpoint's direction: the camera looks along the path.
  kFollowVelocity,
  /// The yaw turns toward the target at the yaw-rate limit, independently of the path (as a
  /// helicopter may): the camera can turn faster than the path.
  kTowardTarget,
};
const char* to_string(YawPolicy policy);

struct FlightConfig {
  Eigen::Vector3d start = {0.0, 0.0, 5.0};   ///< m (world)
  Eigen::Vector3d goal = {120.0, 0.0, 5.0};  ///< m (world)
  double start_yaw_rad = 0.0;
  double camera_rate_hz = 10.0;
  double physics_dt_s = 0.02;
  double max_time_s = 80.0;
  double goal_radius_m = 3.0;  ///< the flight ends when this close to the goal
  /// Give the avoider the direction to the goal (a global planner's), in view or not.
  bool use_goal_direction = true;
  /// With it, the goal's distance (Frame::goal_distance_m), as a planner knows it.
  bool use_goal_distance = true;
  /// Give the avoider the attitude estimate's gravity direction (Frame::gravity_vehicle) and the
  /// velocity in the vehicle frame (Frame::v_vehicle), exact here. Off: the velocity in the
  /// camera frame only (a level body, as in the paper's simulation).
  bool use_attitude = false;
  bool avoidance = true;  ///< false: fly straight to the goal (the reference path)
  YawPolicy yaw_policy = YawPolicy::kFollowVelocity;
  DepthSource depth_source = DepthSource::kIdeal;
  /// The simulated scenes are outdoors under a flat, textureless sky: the outdoor start.
  StereoMatcherConfig matcher = StereoMatcherConfig::outdoor_sky();
  RenderConfig render;
  VehicleConfig vehicle;
  /// R_vehicle_cam, t_vehicle_cam and the vehicle limits' speed and acceleration are taken from
  /// `vehicle`; with stereo depth, the blind columns from the matcher.
  AvoiderConfig avoider;

  void validate() const;
};

/// One recorded camera frame.
struct FlightSample {
  double time_s = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double yaw_rad = 0;
  double speed_mps = 0;
  double clearance_m = 0;  ///< to the nearest obstacle (cylinders, boxes)
  DecisionSource source = DecisionSource::kHover;
  double process_us = 0;          ///< ObstacleAvoider::process
  double matching_us = 0;         ///< stereo matching (0 with ideal depth)
  int corridors_tested = 0;       ///< Decision::counts.corridors_tested
  bool budget_exhausted = false;  ///< Decision::budget_exhausted
};

struct FlightResult {
  std::vector<FlightSample> samples;  ///< per camera frame
  std::vector<Eigen::Vector3d> path;  ///< per physics step
  bool collided = false;
  double collision_time_s = -1;
  Eigen::Vector3d collision_position = Eigen::Vector3d::Zero();  ///< where the first collision was (m)
  bool reached_goal = false;
  double min_clearance_m = 0;  ///< to cylinders and boxes over the whole flight
  double path_length_m = 0;
  double straight_line_m = 0;
  double time_s = 0;
  double final_goal_distance_m = 0;
  double hover_time_s = 0;                       ///< time in hover decisions (braking, then yawing)
  int frames_by_source[6] = {0, 0, 0, 0, 0, 0};  ///< indexed by DecisionSource
  int max_corridors_tested = 0;                  ///< the most corridor tests of one frame
  int budget_frames = 0;                         ///< frames whose budget was spent (Decision::budget_exhausted)
  double max_speed_mps = 0;                      ///< largest speed seen (≤ the limit)
  double max_acceleration_mps2 = 0;              ///< largest acceleration seen (≤ the limit)
};

/// Flies one flight. Deterministic: the same scene and config give the same flight. Every
/// object of the flight (the Renderer, the StereoMatcher, the ObstacleAvoider) is made inside
/// the call, and `scene`, `geometry` and `config` are only read, so flights may run on several
/// threads at once, also on the same scene, as long as no thread changes it meanwhile. Their
/// recorded times (process_us, matching_us) are wall clock and then include the contention.
FlightResult fly(const Scene& scene, const StereoGeometry& geometry, const FlightConfig& config);

/// The paper's camera at a resolution: 64° horizontal field of view, b = 0.30 m.
StereoGeometry paper_camera(int width, int height);

}  // namespace depthavoid::sim
