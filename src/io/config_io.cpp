// YAML config files (config_io.hpp).

#include "depthavoid/io/config_io.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <system_error>
#include <vector>

#include "depthavoid/io/yaml.hpp"
#include "text.hpp"

namespace depthavoid {
namespace {

// A visitor over every field: the same table reads and writes, so the two cannot drift apart.
template <typename Visitor>
void visit_fields(FileConfig& c, Visitor&& v) {
  AvoiderConfig& a = c.avoider;
  v.begin("corridor");
  CorridorConfig& k = a.corridor;
  v.model("model", k.model, "safe (free means seen) or paper (eq. 10, no observation check)");
  v.number("radius_m", k.radius_m, "m; r: vehicle half-size plus safety margin");
  v.number("decision_distance_m", k.decision_distance_m, "m; tau: an obstacle at or nearer than this blocks");
  v.number("near_distance_m", k.near_distance_m, "m; z_near: corridors must be observed from here to tau");
  v.number("max_unseen_fraction", k.max_unseen_fraction, "0..1; largest unseen share of a depth slice");
  v.flag("allow_outside_image", k.allow_outside_image, "0/1; may a corridor leave the image (as unseen)");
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
  v.end();
  v.begin("sky");
  v.flag("enabled", st.sky.enabled, "0/1; paper 3.3.2");
  v.sky_rule("rule", st.sky.rule, "paper (eq. 7, texture along rows) or edge_bounded (2-D, top-connected)");
  v.integer("texture_threshold", st.sky.texture_threshold, "gray levels; |g(x,y)-g(x-1,y)| < this");
  v.integer("brightness_threshold", st.sky.brightness_threshold, "gray levels; g(x,y) > this");
  v.flag("require_top_connected", st.sky.require_top_connected, "0/1; keep only regions touching row 0");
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
  StereoMatcherConfig& m = c.matcher;
  v.begin("matcher");
  v.algorithm("algorithm", m.algorithm, "sgbm or bm");
  v.number("nearest_distance_m", m.nearest_distance_m, "m; 0: numDisparities = width/8");
  v.integer("num_disparities", m.num_disparities, "px, multiple of 16; 0: derived");
  v.integer("min_disparity", m.min_disparity, "px");
  v.integer("block_size", m.block_size, "px, odd; 0: derived from the width");
  v.integer("p1", m.p1, "SGBM; 0: 8*block^2");
  v.integer("p2", m.p2, "SGBM; 0: 32*block^2");
  v.integer("disp12_max_diff", m.disp12_max_diff, "px; -1: off");
  v.integer("pre_filter_cap", m.pre_filter_cap, "");
  v.integer("uniqueness_ratio", m.uniqueness_ratio, "%");
  v.integer("speckle_window_size", m.speckle_window_size, "px; 0: OpenCV's own filter off");
  v.integer("speckle_range", m.speckle_range, "");
  v.flag("sgbm_full_dp", m.sgbm_full_dp, "0/1; SGBM MODE_HH");
  v.integer("bm_texture_threshold", m.bm_texture_threshold, "BM only");
  v.number("min_texture", m.min_texture, "gray levels; 0: off; weaker block texture becomes invalid");
  v.number("lr_max_difference_px", m.lr_max_difference_px, "px; left-right check after matching (<= 0: off)");
  v.end();
}

class Reader {
 public:
  Reader(const yaml::Node& root, std::string path) : path_(std::move(path)) { nodes_.push_back(&root); }

  void begin(const char* name) {
    const yaml::Node* n = node(name);
    if (n != nullptr && !n->is_map()) fail(name, *n, "a map of its keys");
    prefix_.push_back(name);
    nodes_.push_back(n);
    check_keys();
  }
  void end() {
    nodes_.pop_back();
    prefix_.pop_back();
  }
  void number(const char* name, double& value, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    if (!n->is_number()) fail(name, *n, "a number");
    if (!n->to_double(value)) fail(name, *n, "a number within the range of a double");
    // No field takes .inf or .nan (each has a finite range, and "off" is a finite value).
    if (!std::isfinite(value)) fail(name, *n, "a finite number");
  }
  void integer(const char* name, int& value, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    if (!n->is_integer()) fail(name, *n, "an integer");
    std::int64_t v = 0;
    if (!n->to_int64(v) || v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
      fail(name, *n,
           "an integer in [" + std::to_string(std::numeric_limits<int>::min()) + ", " +
               std::to_string(std::numeric_limits<int>::max()) + "] (it would wrap)");
    }
    value = static_cast<int>(v);
  }
  void flag(const char* name, bool& value, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    if (!n->is_integer() || (n->text != "0" && n->text != "1")) fail(name, *n, "0 or 1");
    value = n->text == "1";
  }
  void connectivity(const char* name, Connectivity& value, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    int v = 0;
    integer(name, v, nullptr);
    if (v != 4 && v != 8) fail(name, *n, "4 or 8");
    value = static_cast<Connectivity>(v);
  }
  // The word of a string value (quoted or not); fails unless it is one.
  std::string word(const char* name, const yaml::Node& n, const char* expected) const {
    if (!n.is_scalar()) fail(name, n, expected);
    return n.text;
  }
  void model(const char* name, CorridorModel& value, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    const std::string s = word(name, *n, "safe or paper");
    if (s == "safe") {
      value = CorridorModel::kSafe;
    } else if (s == "paper") {
      value = CorridorModel::kPaper;
    } else {
      fail(name, *n, "safe or paper");
    }
  }
  void sky_rule(const char* name, SkyRule& value, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    const std::string s = word(name, *n, "paper or edge_bounded");
    if (s == "paper") {
      value = SkyRule::kPaper;
    } else if (s == "edge_bounded") {
      value = SkyRule::kEdgeBounded;
    } else {
      fail(name, *n, "paper or edge_bounded");
    }
  }
  void algorithm(const char* name, MatcherAlgorithm& value, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    const std::string s = word(name, *n, "sgbm or bm");
    if (s == "sgbm") {
      value = MatcherAlgorithm::kSGBM;
    } else if (s == "bm") {
      value = MatcherAlgorithm::kBM;
    } else {
      fail(name, *n, "sgbm or bm");
    }
  }
  void matrix(const char* name, double* data, int count, const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    const std::string expected = "a list of " + std::to_string(count) + " numbers";
    if (!n->is_sequence() || n->items.size() != static_cast<size_t>(count)) fail(name, *n, expected);
    // Row-major in the file; Eigen's default storage is column-major.
    const int side = count == 9 ? 3 : 1;
    for (int k = 0; k < count; ++k) {
      const yaml::Node& e = n->items[static_cast<size_t>(k)];
      double v = 0;
      if (!e.to_double(v)) fail(name, e, expected);
      const int row = k / side, col = k % side;
      data[col * (count / side) + row] = v;
    }
  }
  void check_keys() {
    const yaml::Node* n = nodes_.back();
    if (n == nullptr) return;
    for (const auto& entry : n->entries) seen_[joined()].insert(entry.first);
  }
  void finish_checks(FileConfig& probe) {
    // Collect every known key with a second visit, then report the first unknown one.
    KeyCollector collector;
    visit_fields(probe, collector);
    for (const auto& [section, keys] : seen_) {
      for (const std::string& key : keys) {
        const std::string full = section.empty() ? key : section + "." + key;
        if (collector.known.count(full) == 0) {
          detail::fail("config '", path_, "': unknown key '", detail::printable(full, 60),
                       "' (see `depthavoid config` for every key)");
        }
      }
    }
  }

 private:
  struct KeyCollector {
    std::set<std::string> known;
    std::vector<std::string> prefix;
    std::string full(const char* name) const {
      std::string s;
      for (const auto& p : prefix) s += p + ".";
      return s + name;
    }
    void begin(const char* name) {
      known.insert(full(name));
      prefix.push_back(name);
    }
    void end() { prefix.pop_back(); }
    template <typename T>
    void number(const char* name, T&, const char*) {
      known.insert(full(name));
    }
    template <typename T>
    void integer(const char* name, T&, const char*) {
      known.insert(full(name));
    }
    template <typename T>
    void flag(const char* name, T&, const char*) {
      known.insert(full(name));
    }
    template <typename T>
    void connectivity(const char* name, T&, const char*) {
      known.insert(full(name));
    }
    template <typename T>
    void algorithm(const char* name, T&, const char*) {
      known.insert(full(name));
    }
    template <typename T>
    void model(const char* name, T&, const char*) {
      known.insert(full(name));
    }
    template <typename T>
    void sky_rule(const char* name, T&, const char*) {
      known.insert(full(name));
    }
    void matrix(const char* name, double*, int, const char*) { known.insert(full(name)); }
  };

  // The value of `name` in the current section; nullptr when absent or empty ("key:" alone
  // keeps the default, as an absent key).
  const yaml::Node* node(const char* name) const {
    const yaml::Node* parent = nodes_.back();
    if (parent == nullptr) return nullptr;
    const yaml::Node* n = parent->find(name);
    return n == nullptr || n->is_null() ? nullptr : n;
  }
  std::string joined() const {
    std::string s;
    for (size_t i = 0; i < prefix_.size(); ++i) s += (i ? "." : "") + prefix_[i];
    return s;
  }
  [[noreturn]] void fail(const char* name, const yaml::Node& value, const std::string& expected) const {
    const std::string section = joined();
    detail::fail("config '", path_, "': line ", value.line, ": '", section.empty() ? "" : section + ".", name,
                 "' = ", value.describe(), " must be ", expected);
  }

  std::string path_;
  std::vector<const yaml::Node*> nodes_;
  std::vector<std::string> prefix_;
  std::map<std::string, std::set<std::string>> seen_;
};

class Writer {
 public:
  std::ostringstream out;
  int indent = 0;
  void line(const char* name, const std::string& value, const char* comment) {
    out << std::string(static_cast<size_t>(indent), ' ') << name << ": " << value;
    if (comment != nullptr && *comment != 0) out << "  # " << comment;
    out << "\n";
  }
  static std::string fmt(double v) {
    // YAML's spelling of the non-finite values, which the reader takes back (a value that reads
    // must write back: -inf is no YAML number).
    if (std::isnan(v)) return ".nan";
    if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
    std::ostringstream s;
    s << std::setprecision(17) << v;
    std::string t = s.str();
    if (t.find_first_of(".eEn") == std::string::npos) t += ".0";  // keep it a real in YAML
    return t;
  }
  void begin(const char* name) {
    out << std::string(static_cast<size_t>(indent), ' ') << name << ":\n";
    indent += 2;
  }
  void end() { indent -= 2; }
  void number(const char* name, double& v, const char* c) { line(name, fmt(v), c); }
  void integer(const char* name, int& v, const char* c) { line(name, std::to_string(v), c); }
  void flag(const char* name, bool& v, const char* c) { line(name, v ? "1" : "0", c); }
  void connectivity(const char* name, Connectivity& v, const char* c) {
    line(name, std::to_string(static_cast<int>(v)), c);
  }
  void algorithm(const char* name, MatcherAlgorithm& v, const char* c) {
    line(name, v == MatcherAlgorithm::kSGBM ? "\"sgbm\"" : "\"bm\"", c);  // quoted: see Reader::word
  }
  void model(const char* name, CorridorModel& v, const char* c) {
    line(name, v == CorridorModel::kSafe ? "\"safe\"" : "\"paper\"", c);
  }
  void sky_rule(const char* name, SkyRule& v, const char* c) { line(name, std::string("\"") + to_string(v) + "\"", c); }
  void matrix(const char* name, double* data, int count, const char* c) {
    const int side = count == 9 ? 3 : 1;
    std::string s = "[";
    for (int k = 0; k < count; ++k) {
      const int row = k / side, col = k % side;
      s += (k ? ", " : "") + fmt(data[col * (count / side) + row]);
    }
    line(name, s + "]", c);
  }
};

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

void read_config(const std::string& path, FileConfig& config) {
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
  FileConfig result = config;
  Reader reader(root, path);
  reader.check_keys();
  visit_fields(result, reader);
  FileConfig probe;
  reader.finish_checks(probe);
  try {
    result.avoider.validate();
    result.matcher.validate();
  } catch (const Error& e) {
    detail::fail("config '", path, "': ", std::string(e.what()).substr(12));  // drop the prefix
  }
  config = result;
}

std::string config_to_yaml(const FileConfig& config) {
  FileConfig copy = config;
  Writer writer;
  writer.out << "%YAML:1.0\n---\n# depthavoid configuration: every field, with its unit.\n";
  visit_fields(copy, writer);
  return writer.out.str();
}

}  // namespace depthavoid
