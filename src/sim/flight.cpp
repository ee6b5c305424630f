// The closed-loop flight (sim/flight.hpp).

#include "depthavoid/sim/flight.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include <Eigen/Dense>

namespace depthavoid::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

using Clock = std::chrono::steady_clock;

}  // namespace

const char* to_string(YawPolicy policy) {
  switch (policy) {
    case YawPolicy::kFollowVelocity: return "velocity";
    case YawPolicy::kTowardTarget: return "target";
  }
  return "unknown";
}

const char* to_string(DepthSource source) {
  switch (source) {
    case DepthSource::kIdeal: return "ideal";
    case DepthSource::kStereoSGBM: return "sgbm";
    case DepthSource::kStereoBM: return "bm";
  }
  return "unknown";
}

void VehicleConfig::validate() const {
  auto positive = [](const char* field, double v) {
    if (!(v > 0) || !std::isfinite(v)) detail::fail("VehicleConfig.", field, " = ", v, " must be finite and > 0");
  };
  positive("max_speed_mps", max_speed_mps);
  positive("max_acceleration_mps2", max_acceleration_mps2);
  positive("max_yaw_rate_radps", max_yaw_rate_radps);
  positive("radius_m", radius_m);
  if (!(yaw_from_velocity_above_mps >= 0)) {
    detail::fail("VehicleConfig.yaw_from_velocity_above_mps = ", yaw_from_velocity_above_mps, " must be >= 0");
  }
  if (!(hover_yaw_max_speed_mps >= 0)) {
    detail::fail("VehicleConfig.hover_yaw_max_speed_mps = ", hover_yaw_max_speed_mps, " must be >= 0");
  }
}

void FlightConfig::validate() const {
  if (!start.allFinite() || !goal.allFinite()) detail::fail("FlightConfig: start and goal must be finite");
  detail::require_in_range("FlightConfig.camera_rate_hz", camera_rate_hz, 0.1, 1000.0, " Hz");
  detail::require_in_range("FlightConfig.physics_dt_s", physics_dt_s, 1e-4, 0.5, " s");
  detail::require_in_range("FlightConfig.max_time_s", max_time_s, 0.0, 1e5, " s");
  detail::require_in_range("FlightConfig.goal_radius_m", goal_radius_m, 0.0, 1e4, " m");
  if (yaw_policy != YawPolicy::kFollowVelocity && yaw_policy != YawPolicy::kTowardTarget) {
    detail::fail("FlightConfig.yaw_policy = ", static_cast<int>(yaw_policy), " is not a YawPolicy");
  }
  vehicle.validate();
}

Eigen::Matrix3d R_world_vehicle(double yaw_rad) { return level_camera(Eigen::Vector3d::Zero(), yaw_rad).R_world_cam; }

Eigen::Matrix3d R_world_vehicle(double yaw_rad, const Eigen::Vector3d& acceleration_world) {
  const Eigen::Vector3d thrust = acceleration_world + Eigen::Vector3d(0, 0, 9.81);
  // The smallest rotation taking the world's up onto the thrust direction, applied to the level
  // body of this yaw.
  const Eigen::Quaterniond tilt = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), thrust.normalized());
  return tilt.toRotationMatrix() * R_world_vehicle(yaw_rad);
}

void step_vehicle(VehicleState& s, const Eigen::Vector3d& commanded_velocity, double desired_yaw_rad,
                  const VehicleConfig& c, double dt) {
  Eigen::Vector3d cmd = commanded_velocity;
  if (cmd.norm() > c.max_speed_mps) cmd *= c.max_speed_mps / cmd.norm();
  Eigen::Vector3d dv = cmd - s.velocity;
  const double max_dv = c.max_acceleration_mps2 * dt;
  if (dv.norm() > max_dv) dv *= max_dv / dv.norm();
  // The new velocity lies between the old one and the command, so the speed limit holds too.
  s.velocity += dv;
  s.position += s.velocity * dt;
  const double turn =
      std::clamp(wrap(desired_yaw_rad - s.yaw_rad), -c.max_yaw_rate_radps * dt, c.max_yaw_rate_radps * dt);
  s.yaw_rad = wrap(s.yaw_rad + turn);
}

StereoGeometry paper_camera(int width, int height) {
  return StereoGeometry::from_fov(width, height, 64.0 * kPi / 180.0, 0.30);
}

FlightResult fly(const Scene& scene, const StereoGeometry& geometry, const FlightConfig& config) {
  config.validate();
  scene.validate();
  FlightResult result;
  VehicleState state;
  state.position = config.start;
  state.yaw_rad = config.start_yaw_rad;
  const VehicleConfig& vc = config.vehicle;

  std::optional<Renderer> renderer;
  std::optional<ObstacleAvoider> avoider;
  std::optional<StereoMatcher> matcher;
  if (config.avoidance) {
    renderer.emplace(scene, geometry, config.render);
    // The integration a flight stack does once: the camera mounting, the vehicle's limits and,
    // for stereo, the columns the matcher cannot match.
    AvoiderConfig ac = config.avoider;
    ac.mount.R_vehicle_cam = vc.R_vehicle_cam;
    ac.mount.t_vehicle_cam = vc.t_vehicle_cam;
    ac.vehicle.max_speed_mps = vc.max_speed_mps;
    ac.vehicle.max_acceleration_mps2 = vc.max_acceleration_mps2;
    if (config.depth_source != DepthSource::kIdeal) {
      StereoMatcherConfig mc = config.matcher;
      mc.algorithm = config.depth_source == DepthSource::kStereoBM ? MatcherAlgorithm::kBM : MatcherAlgorithm::kSGBM;
      matcher.emplace(geometry, mc);
      ac = with_matcher(ac, *matcher);
    }
    avoider.emplace(geometry, ac);
  }

  Eigen::Vector3d target_world = config.goal;
  bool hovering = false;
  double hover_turn = 1.0;  // +1 counter-clockwise (left), −1 clockwise
  const double frame_period = 1.0 / config.camera_rate_hz;
  double next_frame = 0.0;
  result.min_clearance_m = scene.obstacle_clearance(state.position);
  result.straight_line_m = (config.goal - config.start).norm();
  result.path.push_back(state.position);
  Eigen::Vector3d last_velocity = state.velocity;
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();  // of the last physics step

  const int steps = static_cast<int>(std::ceil(config.max_time_s / config.physics_dt_s));
  int step = 0;
  for (; step < steps; ++step) {
    const double t = step * config.physics_dt_s;
    if (avoider && t + 1e-9 >= next_frame) {
      next_frame += frame_period;
      const Eigen::Matrix3d R_wv =
          vc.tilt_with_acceleration ? R_world_vehicle(state.yaw_rad, acceleration) : R_world_vehicle(state.yaw_rad);
      CameraPose pose;
      pose.R_world_cam = R_wv * vc.R_vehicle_cam;
      pose.t_world_cam = state.position + R_wv * vc.t_vehicle_cam;
      const Eigen::Matrix3d R_cam_world = pose.R_world_cam.transpose();
      Frame frame;
      double matching_us = 0;
      if (matcher) {
        frame.left = renderer->image(pose, false);
        const cv::Mat right = renderer->image(pose, true);
        const Clock::time_point m0 = Clock::now();
        frame.depth = matcher->compute(frame.left, right);
        matching_us = std::chrono::duration<double, std::micro>(Clock::now() - m0).count();
      } else {
        renderer->render_left(pose, frame.depth, frame.left);
      }
      if (config.use_attitude) {
        frame.v_vehicle = R_wv.transpose() * state.velocity;
        frame.gravity_vehicle = R_wv.transpose() * Eigen::Vector3d(0, 0, -1);
      } else {
        frame.v_cam = R_cam_world * state.velocity;
      }
      if (config.use_goal_direction) {
        frame.goal_direction_cam = R_cam_world * (config.goal - pose.t_world_cam);
        // The planner knows how far its goal is (0 only once it is reached).
        const double goal_m = (config.goal - pose.t_world_cam).norm();
        if (config.use_goal_distance && goal_m > 0) frame.goal_distance_m = goal_m;
      }
      frame.timestamp_s = t;
      frame.pose = pose;  // the odometry a flight stack has (exact here)
      const Decision d = avoider->process(frame);
      hovering = d.hover();
      if (hovering) {
        if (d.yaw_hint != YawHint::kNone) hover_turn = d.yaw_hint == YawHint::kLeft ? 1.0 : -1.0;
      } else {
        // The vehicle frame's origin is the vehicle: eq. 18 put the target there.
        target_world = state.position + R_wv * d.target_vehicle;
      }
      FlightSample sample;
      sample.time_s = t;
      sample.position = state.position;
      sample.yaw_rad = state.yaw_rad;
      sample.speed_mps = state.velocity.norm();
      sample.clearance_m = scene.obstacle_clearance(state.position);
      sample.source = d.source;
      sample.process_us = d.timings.total_us;
      sample.matching_us = matching_us;
      sample.corridors_tested = d.counts.corridors_tested;
      sample.budget_exhausted = d.budget_exhausted;
      result.samples.push_back(sample);
      ++result.frames_by_source[static_cast<int>(d.source)];
      result.max_corridors_tested = std::max(result.max_corridors_tested, d.counts.corridors_tested);
      if (d.budget_exhausted) ++result.budget_frames;
    }

    Eigen::Vector3d command = Eigen::Vector3d::Zero();
    double desired_yaw = state.yaw_rad;
    if (hovering) {
      // Brake (zero setpoint) and yaw toward the avoider's hint, at once or, with
      // hover_yaw_max_speed_mps, once nearly stopped.
      if (state.velocity.norm() <= vc.hover_yaw_max_speed_mps) {
        desired_yaw = state.yaw_rad + hover_turn * vc.max_yaw_rate_radps * config.physics_dt_s;
      }
      result.hover_time_s += config.physics_dt_s;
    } else {
      const Eigen::Vector3d to_target = target_world - state.position;
      const double distance = to_target.norm();
      if (distance > 1e-6) {
        // Full speed, slowing down only on the last metres to a goal.
        command = to_target / distance * std::min(vc.max_speed_mps, std::max(0.5, distance));
      }
      // kFollowVelocity: the yaw follows the flight direction, the velocity, once the vehicle is
      // moving (the camera then turns no faster than the path, a/v = 0.4 rad/s at 5 m/s and
      // 2 m/s²). kTowardTarget: toward the target at the yaw-rate limit (step_vehicle limits it).
      const Eigen::Vector2d v_xy = state.velocity.head<2>();
      if (config.yaw_policy == YawPolicy::kTowardTarget) {
        if (to_target.head<2>().norm() > 0.3) desired_yaw = std::atan2(to_target.y(), to_target.x());
      } else if (v_xy.norm() > vc.yaw_from_velocity_above_mps) {
        desired_yaw = std::atan2(v_xy.y(), v_xy.x());
      } else if (command.head<2>().norm() > 0.3) {
        desired_yaw = std::atan2(command.y(), command.x());
      }
    }
    step_vehicle(state, command, desired_yaw, vc, config.physics_dt_s);

    result.max_speed_mps = std::max(result.max_speed_mps, state.velocity.norm());
    acceleration = (state.velocity - last_velocity) / config.physics_dt_s;
    result.max_acceleration_mps2 = std::max(result.max_acceleration_mps2, acceleration.norm());
    last_velocity = state.velocity;
    result.path_length_m += (state.position - result.path.back()).norm();
    result.path.push_back(state.position);
    result.min_clearance_m = std::min(result.min_clearance_m, scene.obstacle_clearance(state.position));
    if (!result.collided && scene.clearance(state.position) < vc.radius_m) {
      result.collided = true;
      result.collision_time_s = t + config.physics_dt_s;
      result.collision_position = state.position;
      if (config.avoidance) break;  // the reference flight (no avoidance) flies on as a ghost
    }
    if ((state.position - config.goal).norm() < config.goal_radius_m) {
      result.reached_goal = true;
      ++step;
      break;
    }
  }
  result.time_s = std::min(step, steps) * config.physics_dt_s;
  result.final_goal_distance_m = (state.position - config.goal).norm();
  return result;
}

}  // namespace depthavoid::sim
