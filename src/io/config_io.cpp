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
  v.begin("corridor");
  CorridorConfig& k = a.corridor;
  v.model("model", k.model, "safe (free means seen) or paper (eq. 10, no observation check)");
  v.number("radius_m", k.radius_m, "m; r: vehicle half-size plus safety margin");
  v.number("decision_distance_m", k.decision_distance_m, "m; tau: an obstacle at or nearer than this blocks");
  v.number("near_distance_m", k.near_distance_m, "m; z_near: corridors must be observed from here to tau");
  v.number("max_unseen_fraction", k.max_unseen_fraction, "0..1; largest unseen share of a depth slice");
  v.flag("allow_outside_image", k.allow_outside_image, "0/1; may a corridor leave the image (as unseen)");
  v.number("disparity_sigma_px", k.disparity_sigma_px,
           "px; a disparity d stands for d +- this: blocked on the near end");
  v.end();
  v.begin("vehicle");
  v.number("max_speed_mps", a.vehicle.max_speed_mps, "m/s; speed flown toward a target");
  v.number("max_acceleration_mps2", a.vehicle.max_acceleration_mps2, "m/s^2; acceleration limit");
  v.number("latency_s", a.vehicle.latency_s, "s; image to reaction");
  v.end();
  v.begin("mount");
  v.matrix("R_vehicle_cam", a.mount.R_vehicle_cam.data(), 9, "row-major 3x3; eq. 18 p_vehicle = R p_cam + t");
  v.matrix("t_vehicle_cam", a.mount.t_vehicle_cam.data(), 3, "m");
  v.end();
  v.begin("stages");
  StagesConfig& st = a.stages;
  v.begin("speck");
  v.flag("enabled", st.speck.enabled, "0/1; paper 3.3.1");
  v.integer("max_difference", st.speck.max_difference, "raw d units (16 = 1 px); similar when |dd| < this");
  v.integer("min_segment_size", st.speck.min_segment_size, "px; smaller segments become invalid");
  v.connectivity("connectivity", st.speck.connectivity, "4 or 8 neighbours (paper: 8)");
  v.choice("rule", st.speck.rule, detail::kSpeckRules,
           "paper (every small segment goes) or obstacle_size (clusters of min_obstacle_size_m are kept)");
  v.number("min_obstacle_size_m", st.speck.min_obstacle_size_m,
           "m; obstacle_size: a removed cluster this large at its depth (size_px Z / f) is kept");
  v.integer("min_obstacle_pixels", st.speck.min_obstacle_pixels,
            "px; obstacle_size: ... when it holds at least this many pixels (fewer: matcher noise)");
  v.end();
  v.begin("sky");
  v.flag("enabled", st.sky.enabled, "0/1; paper 3.3.2");
  v.sky_rule("rule", st.sky.rule,
             "paper (eq. 7, texture along rows), edge_bounded (2-D, top-connected) or evidence (edge_bounded, wide "
             "at the top and not enclosed by measured pixels)");
  v.integer("texture_threshold", st.sky.texture_threshold, "gray levels; |g(x,y)-g(x-1,y)| < this");
  v.integer("brightness_threshold", st.sky.brightness_threshold, "gray levels; g(x,y) > this");
  v.flag("require_top_connected", st.sky.require_top_connected, "0/1; keep only regions touching row 0");
  v.number("min_top_width_fraction", st.sky.min_top_width_fraction,
           "0..1; evidence: a region's pixels on row 0 must be this share of the width");
  v.number("max_enclosed_fraction", st.sky.max_enclosed_fraction,
           "0..1; evidence: a region must have less than this share in runs with valid pixels on both sides");
  v.end();
  v.begin("tracker");
  v.flag("enabled", st.tracker.enabled, "0/1; track the previous target by optical flow");
  v.integer("window_px", st.tracker.window_px, "px; Lucas-Kanade window");
  v.integer("pyramid_levels", st.tracker.pyramid_levels, "image pyramid levels");
  v.integer("max_iterations", st.tracker.max_iterations, "per level");
  v.number("epsilon_px", st.tracker.epsilon_px, "px; convergence");
  v.number("max_forward_backward_error_px", st.tracker.max_forward_backward_error_px, "px; <= 0: off");
  v.end();
  v.begin("near_field");
  NearFieldConfig& nf = st.near_field;
  v.flag("enabled", nf.enabled, "0/1; remember near obstacles across frames (needs Frame::pose)");
  v.number("range_m", nf.range_m, "m; obstacle points within this distance are remembered");
  v.number("max_age_s", nf.max_age_s, "s; older points are forgotten");
  v.number("cell_size_m", nf.cell_size_m, "m; one point per image cell no wider than this");
  v.integer("capacity", nf.capacity, "points remembered at most");
  v.number("max_turn_rate_dps", nf.max_turn_rate_dps, "deg/s; frames without a pose widen the points by this turn");
  v.number("max_age_without_pose_s", nf.max_age_without_pose_s,
           "s; without any pose, a hover's near obstacles are kept this long");
  v.end();
  v.begin("unmatched");
  UnmatchedConfig& um = st.unmatched;
  v.flag("enabled", um.enabled, "0/1; safe model: explain invalid pixels (occlusion, too near, unknown)");
  v.number("max_disparity_px", um.max_disparity_px, "px; the matcher's largest disparity, 0: unknown");
  v.number("occlusion_slack_px", um.occlusion_slack_px, "px; an occlusion shadow may be this much wider");
  v.number("min_texture", um.min_texture, "gray levels; a run with less texture is unknown");
  v.end();
  v.end();
  v.begin("unseen_columns");
  v.integer("left", a.unseen_columns.left, "px; left columns the matcher cannot match");
  v.integer("right", a.unseen_columns.right, "px; right columns the matcher cannot match");
  v.end();
  v.begin("selection");
  SelectionConfig& se = a.selection;
  v.number("target_distance_m", se.target_distance_m, "m; depth of the target on the chosen ray, <= tau");
  v.integer("pyramid_top_level", se.pyramid_top_level, "n: levels 0..n, top cells of 2^n px");
  v.begin("quadtree");
  v.integer("max_level", se.quadtree.max_level, "pyramid level where the dark-region search starts");
  v.integer("min_level", se.quadtree.min_level, "finest level searched");
  v.end();
  v.begin("ring");
  v.integer("step1_spacing_px", se.ring.step1_spacing_px, "px; d1");
  v.integer("step2_spacing_px", se.ring.step2_spacing_px, "px; d2");
  v.number("step1_radius_px", se.ring.step1_radius_px, "px; r1");
  v.number("step2_radius_px", se.ring.step2_radius_px, "px; r2");
  v.end();
  v.begin("cost");
  v.number("distance_per_m", se.cost.distance_per_m, "1/m; c_z");
  v.number("azimuth_per_rad", se.cost.azimuth_per_rad, "1/rad; c_x (heading)");
  v.number("elevation_per_rad", se.cost.elevation_per_rad, "1/rad; c_y (altitude)");
  v.number("distance_cap_m", se.cost.distance_cap_m, "m; cap on Z in the cost");
  v.end();
  v.begin("budget");
  v.integer("max_corridor_tests", se.budget.max_corridor_tests, "per frame; 0: no limit");
  v.number("max_selection_us", se.budget.max_selection_us, "us of wall clock for the decision steps; 0: no limit");
  v.end();
  v.flag("test_all_candidates", se.test_all_candidates, "0/1; diagnostics");
  v.flag("turn_to_goal_behind", se.turn_to_goal_behind, "0/1; hover and yaw toward a near goal abeam or behind");
  v.end();
  v.begin("frames");
  v.number("max_gap_s", a.frames.max_gap_s, "s; a longer gap between frames resets tracking");
  v.number("max_age_s", a.frames.max_age_s, "s; an older frame (Frame::now_s - timestamp_s) is stale: hover");
  v.end();
}

// The keys of the ungrouped layout (all at the top level) and where they are now: a file of the
// old layout is refused with the new key rather than with "unknown key".
struct RenamedKey {
  const char* old_key;
  const char* new_key;
};
constexpr RenamedKey kRenamedKeys[] = {
    {"decision_distance_m", "corridor.decision_distance_m"},
    {"corridor_radius_m", "corridor.radius_m"},
    {"corridor_model", "corridor.model"},
    {"near_distance_m", "corridor.near_distance_m"},
    {"max_unseen_fraction", "corridor.max_unseen_fraction"},
    {"allow_outside_image", "corridor.allow_outside_image"},
    {"R_vehicle_cam", "mount.R_vehicle_cam"},
    {"t_vehicle_cam", "mount.t_vehicle_cam"},
    {"speck_removal", "stages.speck.enabled"},
    {"speck", "stages.speck"},
    {"sky_detection", "stages.sky.enabled"},
    {"sky", "stages.sky"},
    {"tracking", "stages.tracker.enabled"},
    {"tracker", "stages.tracker"},
    {"near_field", "stages.near_field"},
    {"unseen_left_columns", "unseen_columns.left"},
    {"unseen_right_columns", "unseen_columns.right"},
    {"target_distance_m", "selection.target_distance_m"},
    {"pyramid_top_level", "selection.pyramid_top_level"},
    {"quadtree", "selection.quadtree"},
    {"ring", "selection.ring"},
    {"cost", "selection.cost"},
    {"max_corridor_tests", "selection.budget.max_corridor_tests"},
    {"max_selection_us", "selection.budget.max_selection_us"},
    {"test_all_candidates", "selection.test_all_candidates"},
    {"turn_to_goal_behind", "selection.turn_to_goal_behind"},
    {"max_frame_gap_s", "frames.max_gap_s"},
    {"max_frame_age_s", "frames.max_age_s"},
};

void refuse_renamed_keys(const yaml::Node& root, const std::string& path) {
  for (const auto& [key, value] : root.entries) {
    for (const RenamedKey& r : kRenamedKeys) {
      if (key == r.old_key) {
        detail::fail("config '", path, "': line ", value.line, ": '", key, "' is now '", r.new_key,
                     "' (the keys are grouped; `depthavoid config` prints every key)");
      }
    }
  }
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
  refuse_renamed_keys(root, path);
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
