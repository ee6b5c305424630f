// 07_flight_stack_loop — the avoider inside a flight stack's loop: the shape of a PX4 offboard
// companion or a ROS 2 node (docs/integration.md).
//
//   07_flight_stack_loop [SECONDS]        (default 30)
//
// A 50 Hz setpoint loop turns the newest decision into a forward-right-down (FRD) velocity and
// yaw-rate setpoint. Stereo frames come at 5 Hz, each with its exposure time, and reach the loop
// 80 ms later; the loop hands the avoider the attitude estimate's gravity and velocity in the
// body frame at the image time, the goal of the mission (direction and distance), the camera
// pose for the near-field memory, and its own clock, so that a late frame is refused as stale.
// Hover decisions (nothing free, or a near goal behind) stop the vehicle and yaw it by the hint;
// no decision for 0.5 s (the camera stalled) is a hover as well.
//
// The world, the vehicle and the camera are the library's simulator (src/sim): the paper's tree of
// 10 m diameter 60 m ahead, the goal 100 m ahead; rendered stereo pairs matched with SGBM at
// 320×240. Two faults are injected: frame 25 reaches the loop 0.7 s late (stale: a hover), and the
// camera drops 1.2 s of frames after frame 50 (a gap: tracking restarts). The program prints one
// line per frame and fails (exit 1) on a collision or if the goal is not reached.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include <depthavoid/depthavoid.hpp>
#include <depthavoid/sim/flight.hpp>
#include <depthavoid/sim/renderer.hpp>
#include <depthavoid/sim/scene.hpp>
#include <depthavoid/stereo/stereo_matcher.hpp>

namespace {

using depthavoid::Decision;
using depthavoid::YawHint;

// The world of the simulator is east-north-up; the body is FRD. R_world_body for a level vehicle
// heading `yaw` (counter-clockwise from east): the FRD axes (forward, right, down) in ENU.
Eigen::Matrix3d R_world_body(double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Eigen::Matrix3d r;
  r << c, s, 0,  //
      s, -c, 0,  //
      0, 0, -1;
  return r;
}

// The setpoint of one decision, in FRD: fly toward the target at up to `max_speed`, slowing on the
// last metres, and yaw toward it; hover: stop and yaw by the hint.
struct Setpoint {
  Eigen::Vector3d v_frd = Eigen::Vector3d::Zero();  // m/s
  double yaw_rate_frd = 0.0;                        // rad/s, positive to the right
};

Setpoint setpoint_of(const Decision& d, double max_speed, double max_yaw_rate) {
  Setpoint s;
  if (d.hover()) {
    if (d.yaw_hint == YawHint::kLeft) s.yaw_rate_frd = -0.6 * max_yaw_rate;
    if (d.yaw_hint == YawHint::kRight) s.yaw_rate_frd = 0.6 * max_yaw_rate;
    return s;
  }
  const Eigen::Vector3d t = d.target_vehicle;  // FRD, m: the mount made it so
  const double distance = t.norm();
  if (distance > 1e-6) s.v_frd = t / distance * std::min(max_speed, std::max(0.5, distance));
  s.yaw_rate_frd = std::clamp(1.5 * std::atan2(t.y(), t.x()), -max_yaw_rate, max_yaw_rate);
  return s;
}

}  // namespace

int main(int argc, char** argv) try {
  namespace sim = depthavoid::sim;
  const double seconds = argc > 1 ? std::atof(argv[1]) : 30.0;
  if (!(seconds > 0 && seconds <= 600)) throw std::runtime_error("SECONDS in (0, 600] expected");

  const sim::Scene scene = sim::paper_tree_scene();
  const Eigen::Vector3d goal(100.0, 0.0, 5.0);  // ENU, m
  const depthavoid::StereoGeometry camera = sim::paper_camera(320, 240);
  sim::Renderer renderer(scene, camera);
  const depthavoid::CameraMount mount = depthavoid::CameraMount::forward_looking_frd(0.0, {0.2, 0.0, 0.0});
  depthavoid::StereoMatcher matcher(camera, depthavoid::StereoMatcherConfig::outdoor_sky());
  depthavoid::AvoiderConfig config;
  config.mount = mount;
  config.vehicle.max_speed_mps = 5.0;
  config.vehicle.max_acceleration_mps2 = 2.0;
  config.unseen_columns.left = matcher.unmatched_columns().left;
  config.unseen_columns.right = matcher.unmatched_columns().right;
  depthavoid::ObstacleAvoider avoider(camera, config);

  // The vehicle: a point mass with an acceleration limit, yaw rate limited (the flight controller).
  Eigen::Vector3d position(0.0, 0.0, 5.0), velocity = Eigen::Vector3d::Zero();
  double yaw = 0.0;
  const double dt = 0.02, frame_period = 0.2, transport_s = 0.08, max_yaw_rate = 0.8;
  Decision newest;          // the decision the loop flies
  double newest_at = -1.0;  // loop time it arrived
  double min_clearance = scene.clearance(position);
  int frame_index = 0, hovers = 0, stale = 0, gaps = 0;
  bool reached = false, collided = false;
  double next_exposure = 0.0;
  struct Pending {
    double exposure = 0, arrives = 0;
    depthavoid::CameraPose pose;
    Eigen::Vector3d v_frd, gravity_frd;
    cv::Mat left, right;
  };
  std::optional<Pending> pending;

  for (int step = 0; step * dt < seconds; ++step) {
    const double now = step * dt;
    // The camera exposes a frame every 0.2 s; the state at the exposure is kept with it (a
    // flight stack takes it from its estimator's history by the image's timestamp).
    if (!pending && now + 1e-9 >= next_exposure) {
      const Eigen::Matrix3d Rwb = R_world_body(yaw);
      Pending f;
      f.exposure = now;
      f.arrives = now + (frame_index == 25 ? 0.7 : transport_s);  // frame 25 is late
      f.pose.R_world_cam = Rwb * mount.R_vehicle_cam;
      f.pose.t_world_cam = position + Rwb * mount.t_vehicle_cam;
      f.v_frd = Rwb.transpose() * velocity;
      f.gravity_frd = Rwb.transpose() * Eigen::Vector3d(0, 0, -1);  // down, in FRD
      f.left = renderer.image(f.pose, false);
      f.right = renderer.image(f.pose, true);
      pending = f;
      next_exposure += frame_period;
      if (frame_index == 50) next_exposure += 1.2;  // then the camera drops 1.2 s of frames
    }
    // It reaches the loop later: match, decide.
    if (pending && now + 1e-9 >= pending->arrives) {
      depthavoid::Frame frame;
      frame.left = pending->left;
      frame.depth = matcher.compute(pending->left, pending->right);
      frame.timestamp_s = pending->exposure;
      frame.now_s = now;
      frame.v_vehicle = pending->v_frd;
      frame.gravity_vehicle = pending->gravity_frd;
      frame.pose = pending->pose;
      const Eigen::Vector3d to_goal = goal - pending->pose.t_world_cam;
      frame.goal_direction_cam = pending->pose.R_world_cam.transpose() * to_goal;
      frame.goal_distance_m = to_goal.norm();
      newest = avoider.process(frame);
      newest_at = now;
      hovers += newest.hover();
      stale += newest.stale_frame;
      gaps += newest.frames_gap;
      const Setpoint sp = setpoint_of(newest, config.vehicle.max_speed_mps, max_yaw_rate);
      std::printf(
          "frame %3d  t %5.2f s  age %.2f s  %-8s%-6s%-4s setpoint FRD (%5.2f, %5.2f, %5.2f) m/s, yaw rate %+.2f rad/s"
          "  at (%.1f, %.1f) m\n",
          frame_index, pending->exposure, newest.frame_age_s, depthavoid::to_string(newest.source),
          newest.stale_frame ? " stale" : "", newest.frames_gap ? " gap" : "", sp.v_frd.x(), sp.v_frd.y(), sp.v_frd.z(),
          sp.yaw_rate_frd, position.x(), position.y());
      ++frame_index;
      pending.reset();
    }
    // The 50 Hz loop: the newest decision, or a hover when it is older than 0.5 s.
    Setpoint sp;
    if (newest_at >= 0 && now - newest_at <= 0.5) sp = setpoint_of(newest, config.vehicle.max_speed_mps, max_yaw_rate);
    const Eigen::Matrix3d Rwb = R_world_body(yaw);
    const Eigen::Vector3d v_cmd = Rwb * sp.v_frd;
    const Eigen::Vector3d dv = v_cmd - velocity;
    const double dv_max = config.vehicle.max_acceleration_mps2 * dt;
    velocity += dv.norm() > dv_max ? Eigen::Vector3d(dv * (dv_max / dv.norm())) : dv;
    position += velocity * dt;
    yaw -= std::clamp(sp.yaw_rate_frd, -max_yaw_rate, max_yaw_rate) * dt;  // FRD right = ENU clockwise
    min_clearance = std::min(min_clearance, scene.obstacle_clearance(position));
    if (scene.clearance(position) < 1.0) {
      collided = true;
      break;
    }
    if ((position - goal).norm() < 3.0) {
      reached = true;
      break;
    }
  }
  std::printf("%s after %d frames: %d hovers (%d stale), %d gaps, smallest clearance to the tree %.2f m\n",
              collided  ? "COLLISION"
              : reached ? "goal reached"
                        : "goal NOT reached",
              frame_index, hovers, stale, gaps, min_clearance);
  return collided || !reached ? 1 : 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "07_flight_stack_loop: %s\n", e.what());
  return 1;
}
