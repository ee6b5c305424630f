// YAML config files (config_io.hpp): the avoider's table of fields; the visitors that read,
// write and list it are config_visitor.hpp's, shared with depthavoid::stereo's FileConfig.

#include "depthavoid/io/config_io.hpp"

#include <string>

#include "config_visitor.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/io/yaml.hpp"

namespace depthavoid {
namespace {

// A visitor over every field: the same table reads and writes, so the two cannot drift apart.
template <typename Visitor>
void visit_fields(AvoiderConfig& a, Visitor&& v) {
  v.number("decision_distance_m", a.decision_distance_m, "m; tau: an obstacle at or nearer than this blocks");
  v.number("corridor_radius_m", a.corridor_radius_m, "m; r: vehicle half-size plus safety margin");
  v.number("target_distance_m", a.target_distance_m, "m; depth of the target on the chosen ray, <= tau");
  v.model("corridor_model", a.corridor_model, "safe (free means seen) or paper (eq. 10, no observation check)");
  v.number("near_distance_m", a.near_distance_m, "m; z_near: corridors must be observed from here to tau");
  v.number("max_unseen_fraction", a.max_unseen_fraction, "0..1; largest unseen share of a depth slice");
  v.flag("allow_outside_image", a.allow_outside_image, "0/1; may a corridor leave the image (as unseen)");
  v.begin("vehicle");
  v.number("max_speed_mps", a.vehicle.max_speed_mps, "m/s; speed flown toward a target");
  v.number("max_acceleration_mps2", a.vehicle.max_acceleration_mps2, "m/s^2; acceleration limit");
  v.number("latency_s", a.vehicle.latency_s, "s; image to reaction");
  v.end();
  v.integer("unseen_left_columns", a.unseen_left_columns, "px; left columns the matcher cannot match");
  v.integer("unseen_right_columns", a.unseen_right_columns, "px; right columns the matcher cannot match");
  v.begin("near_field");
  v.flag("enabled", a.near_field.enabled, "0/1; remember near obstacles across frames (needs Frame::pose)");
  v.number("range_m", a.near_field.range_m, "m; obstacle points within this distance are remembered");
  v.number("max_age_s", a.near_field.max_age_s, "s; older points are forgotten");
  v.number("cell_size_m", a.near_field.cell_size_m, "m; one point per image cell no wider than this");
  v.integer("capacity", a.near_field.capacity, "points remembered at most");
  v.end();
  v.flag("speck_removal", a.speck_removal, "0/1; paper 3.3.1");
  v.begin("speck");
  v.integer("max_difference", a.speck.max_difference, "raw d units (16 = 1 px); similar when |dd| < this");
  v.integer("min_segment_size", a.speck.min_segment_size, "px; smaller segments become invalid");
  v.connectivity("connectivity", a.speck.connectivity, "4 or 8 neighbours (paper: 8)");
  v.end();
  v.flag("sky_detection", a.sky_detection, "0/1; paper 3.3.2");
  v.begin("sky");
  v.sky_rule("rule", a.sky.rule, "paper (eq. 7, texture along rows) or edge_bounded (2-D, top-connected)");
  v.integer("texture_threshold", a.sky.texture_threshold, "gray levels; |g(x,y)-g(x-1,y)| < this");
  v.integer("brightness_threshold", a.sky.brightness_threshold, "gray levels; g(x,y) > this");
  v.flag("require_top_connected", a.sky.require_top_connected, "0/1; keep only regions touching row 0");
  v.end();
  v.integer("pyramid_top_level", a.pyramid_top_level, "n: levels 0..n, top cells of 2^n px");
  v.begin("quadtree");
  v.integer("max_level", a.quadtree.max_level, "pyramid level where the dark-region search starts");
  v.integer("min_level", a.quadtree.min_level, "finest level searched");
  v.end();
  v.begin("ring");
  v.integer("step1_spacing_px", a.ring.step1_spacing_px, "px; d1");
  v.integer("step2_spacing_px", a.ring.step2_spacing_px, "px; d2");
  v.number("step1_radius_px", a.ring.step1_radius_px, "px; r1");
  v.number("step2_radius_px", a.ring.step2_radius_px, "px; r2");
  v.end();
  v.flag("tracking", a.tracking, "0/1; track the previous target by optical flow");
  v.begin("tracker");
  v.integer("window_px", a.tracker.window_px, "px; Lucas-Kanade window");
  v.integer("pyramid_levels", a.tracker.pyramid_levels, "image pyramid levels");
  v.integer("max_iterations", a.tracker.max_iterations, "per level");
  v.number("epsilon_px", a.tracker.epsilon_px, "px; convergence");
  v.number("max_forward_backward_error_px", a.tracker.max_forward_backward_error_px, "px; <= 0: off");
  v.end();
  v.begin("cost");
  v.number("distance_per_m", a.cost.distance_per_m, "1/m; c_z");
  v.number("azimuth_per_rad", a.cost.azimuth_per_rad, "1/rad; c_x (heading)");
  v.number("elevation_per_rad", a.cost.elevation_per_rad, "1/rad; c_y (altitude)");
  v.number("distance_cap_m", a.cost.distance_cap_m, "m; cap on Z in the cost");
  v.end();
  v.matrix("R_vehicle_cam", a.R_vehicle_cam.data(), 9, "row-major 3x3; eq. 18 p_vehicle = R p_cam + t");
  v.matrix("t_vehicle_cam", a.t_vehicle_cam.data(), 3, "m");
  v.flag("turn_to_goal_behind", a.turn_to_goal_behind, "0/1; hover and yaw toward a near goal abeam or behind");
  v.flag("test_all_candidates", a.test_all_candidates, "0/1; diagnostics");
  v.integer("max_corridor_tests", a.max_corridor_tests, "per frame; the budget, 0: no limit");
  v.number("max_selection_us", a.max_selection_us, "us of wall clock for the decision steps; 0: no limit");
  v.number("max_frame_gap_s", a.max_frame_gap_s, "s; a longer gap between frames resets tracking");
  v.number("max_frame_age_s", a.max_frame_age_s, "s; an older frame (Frame::now_s - timestamp_s) is stale: hover");
}

}  // namespace

void detail::visit_avoider_fields(AvoiderConfig& config, ConfigReader& visitor) { visit_fields(config, visitor); }
void detail::visit_avoider_fields(AvoiderConfig& config, ConfigKeys& visitor) { visit_fields(config, visitor); }
void detail::visit_avoider_fields(AvoiderConfig& config, ConfigWriter& visitor) { visit_fields(config, visitor); }

yaml::Node detail::read_config_tree(const std::string& path) {
  const std::string text = read_text_file(path, "config");
  yaml::Node root;
  try {
    root = yaml::parse(text);
  } catch (const Error& e) {
    detail::fail("config '", path, "' is not valid YAML: ", std::string(e.what()).substr(12));  // drop the prefix
  }
  if (!root.is_null() && !root.is_map()) {
    detail::fail("config '", path, "' is not a map of key: value pairs (line ", root.line, ": ", root.describe(), ")");
  }
  return root;
}

void read_config(const std::string& path, AvoiderConfig& config) {
  const yaml::Node root = detail::read_config_tree(path);
  // The line of a section's value is that of its first key, not of "matcher:": none is named.
  if (root.find("matcher") != nullptr) {
    detail::fail("config '", path,
                 "': 'matcher' is the stereo matcher's section, which an AvoiderConfig does not hold: read the file "
                 "into a FileConfig with depthavoid::stereo's read_config (depthavoid/stereo/file_config.hpp)");
  }
  detail::read_config_fields<detail::ConfigReader, detail::ConfigKeys>(
      root, path, config, [](AvoiderConfig& c, auto& v) { detail::visit_avoider_fields(c, v); });
}

std::string config_to_yaml(const AvoiderConfig& config) {
  AvoiderConfig copy = config;
  detail::ConfigWriter writer;
  writer.out << "%YAML:1.0\n---\n# depthavoid configuration: every field, with its unit.\n";
  visit_fields(copy, writer);
  return writer.out.str();
}

}  // namespace depthavoid
