// The config file's grouped layout (docs/formats.md): every key of the ungrouped layout is refused
// with the key that replaced it, every group round-trips through config_to_yaml.

#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "depthavoid/io/yaml.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::FileConfig;

// The ungrouped layout's keys (all at the top level) and their place in the groups, as
// docs/formats.md and the CHANGELOG give them.
const std::vector<std::pair<std::string, std::string>> kMoved = {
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

// The node at a dotted path of a parsed document, nullptr when there is none.
const depthavoid::yaml::Node* at(const depthavoid::yaml::Node& root, const std::string& path) {
  const depthavoid::yaml::Node* n = &root;
  size_t begin = 0;
  while (n != nullptr) {
    const size_t dot = path.find('.', begin);
    n = n->find(path.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin));
    if (dot == std::string::npos) break;
    begin = dot + 1;
  }
  return n;
}

TEST(ConfigFile, EveryUngroupedKeyIsRefusedNamingItsNewKey) {
  depthavoid::test::TempDir dir;
  const depthavoid::yaml::Node written = depthavoid::yaml::parse(depthavoid::config_to_yaml(FileConfig{}));
  for (const auto& [old_key, new_key] : kMoved) {
    SCOPED_TRACE(old_key);
    // The new key is where the writer puts it, and the old one is gone from the top level.
    EXPECT_NE(at(written, new_key), nullptr) << new_key;
    EXPECT_EQ(written.find(old_key), nullptr);
    const std::string path = dir.file(old_key + ".yaml");
    {
      std::ofstream out(path);
      out << "# old layout\nvehicle:\n  latency_s: 0.1\n" << old_key << ": 1\n";
    }
    FileConfig c;
    depthavoid::test::expect_error([&] { depthavoid::read_config(path, c); },
                                   {path, "line 4", "'" + old_key + "' is now '" + new_key + "'"});
  }
}

TEST(ConfigFile, EveryGroupRoundTrips) {
  FileConfig c;
  depthavoid::AvoiderConfig& a = c.avoider;
  a.corridor.model = depthavoid::CorridorModel::kPaper;
  a.corridor.radius_m = 0.75;
  a.corridor.decision_distance_m = 12.5;
  a.vehicle.latency_s = 0.3;
  a.mount = depthavoid::CameraMount::forward_looking_frd(10.0, Eigen::Vector3d(0.2, 0.0, -0.1));
  a.stages.speck.enabled = false;
  a.stages.speck.rule = depthavoid::SpeckRule::kPaper;
  a.stages.speck.min_obstacle_size_m = 0.125;
  a.stages.speck.min_obstacle_pixels = 9;
  a.stages.sky.enabled = false;
  a.stages.sky.rule = depthavoid::SkyRule::kEdgeBounded;
  a.stages.sky.min_top_width_fraction = 0.375;
  a.stages.sky.max_enclosed_fraction = 0.625;
  a.stages.tracker.enabled = false;
  a.stages.near_field.enabled = false;
  a.stages.near_field.capacity = 77;
  a.stages.near_field.max_age_without_pose_s = 1.5;
  a.stages.unmatched.enabled = false;
  a.stages.unmatched.max_disparity_px = 63.0;
  a.stages.unmatched.occlusion_slack_px = 3.5;
  a.stages.unmatched.min_texture = 2.5;
  a.unseen_columns = {3, 9};
  a.selection.target_distance_m = 11.0;
  a.selection.ring.step2_radius_px = 23.0;
  a.selection.budget.max_corridor_tests = 321;
  a.selection.turn_to_goal_behind = false;
  a.frames.max_gap_s = 0.75;
  a.frames.max_age_s = 0.125;
  depthavoid::test::TempDir dir;
  const std::string path = dir.file("all.yaml");
  {
    std::ofstream out(path);
    out << depthavoid::config_to_yaml(c);
  }
  FileConfig d;
  depthavoid::read_config(path, d);
  const depthavoid::AvoiderConfig& b = d.avoider;
  EXPECT_EQ(b.corridor.model, depthavoid::CorridorModel::kPaper);
  EXPECT_EQ(b.corridor.radius_m, 0.75);
  EXPECT_EQ(b.corridor.decision_distance_m, 12.5);
  EXPECT_EQ(b.vehicle.latency_s, 0.3);
  EXPECT_TRUE(b.mount.R_vehicle_cam.isApprox(a.mount.R_vehicle_cam, 1e-15));
  EXPECT_EQ(b.mount.t_vehicle_cam, a.mount.t_vehicle_cam);
  EXPECT_FALSE(b.stages.speck.enabled);
  EXPECT_EQ(b.stages.speck.rule, depthavoid::SpeckRule::kPaper);
  EXPECT_EQ(b.stages.speck.min_obstacle_size_m, 0.125);
  EXPECT_EQ(b.stages.speck.min_obstacle_pixels, 9);
  EXPECT_FALSE(b.stages.sky.enabled);
  EXPECT_EQ(b.stages.sky.rule, depthavoid::SkyRule::kEdgeBounded);
  EXPECT_EQ(b.stages.sky.min_top_width_fraction, 0.375);
  EXPECT_EQ(b.stages.sky.max_enclosed_fraction, 0.625);
  EXPECT_FALSE(b.stages.tracker.enabled);
  EXPECT_FALSE(b.stages.near_field.enabled);
  EXPECT_EQ(b.stages.near_field.capacity, 77);
  EXPECT_EQ(b.stages.near_field.max_age_without_pose_s, 1.5);
  EXPECT_FALSE(b.stages.unmatched.enabled);
  EXPECT_EQ(b.stages.unmatched.max_disparity_px, 63.0);
  EXPECT_EQ(b.stages.unmatched.occlusion_slack_px, 3.5);
  EXPECT_EQ(b.stages.unmatched.min_texture, 2.5);
  EXPECT_EQ(b.unseen_columns.left, 3);
  EXPECT_EQ(b.unseen_columns.right, 9);
  EXPECT_EQ(b.selection.target_distance_m, 11.0);
  EXPECT_EQ(b.selection.ring.step2_radius_px, 23.0);
  EXPECT_EQ(b.selection.budget.max_corridor_tests, 321);
  EXPECT_FALSE(b.selection.turn_to_goal_behind);
  EXPECT_EQ(b.frames.max_gap_s, 0.75);
  EXPECT_EQ(b.frames.max_age_s, 0.125);
  EXPECT_EQ(depthavoid::config_to_yaml(d), depthavoid::config_to_yaml(c));
}

}  // namespace
