// YAML config files (config_io.hpp).

#include "depthavoid/io/config_io.hpp"

#include <fstream>
#include <iomanip>
#include <iterator>
#include <map>
#include <set>
#include <vector>
#include <sstream>

#include <opencv2/core.hpp>

namespace depthavoid {
namespace {

// cv::Exception::what() spans lines and names OpenCV's own sources; this keeps the message. Its
// parsers give "(line): message" as func (and their own name as err); `added_lines` lines put
// in front of the file are counted back out of the line number.
std::string opencv_message(const cv::Exception& e, int added_lines) {
  std::string m = e.code == cv::Error::StsParseError && !e.func.empty() ? e.func : e.err;
  const size_t close = m.find("): ");
  if (!m.empty() && m[0] == '(' && close != std::string::npos) {
    const std::string digits = m.substr(1, close - 1);
    if (!digits.empty() && digits.find_first_not_of("0123456789") == std::string::npos) {
      m = "line " + std::to_string(std::stoi(digits) - added_lines) + ": " + m.substr(close + 3);
    }
  }
  return m;
}

// A visitor over every field: the same table reads and writes, so the two cannot drift apart.
template <typename Visitor>
void visit_fields(FileConfig& c, Visitor&& v) {
  AvoiderConfig& a = c.avoider;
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
  v.number("max_frame_gap_s", a.max_frame_gap_s, "s; a longer gap between frames resets tracking");
  v.number("max_frame_age_s", a.max_frame_age_s, "s; an older frame (Frame::now_s - timestamp_s) is stale: hover");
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
  Reader(const cv::FileNode& root, std::string path) : path_(std::move(path)) { nodes_.push_back(root); }

  void begin(const char* name) {
    const cv::FileNode n = node(name);
    if (!n.empty() && !n.isMap()) fail(name, "a map");
    prefix_.push_back(name);
    nodes_.push_back(n);
    check_keys();
  }
  void end() {
    nodes_.pop_back();
    prefix_.pop_back();
  }
  void number(const char* name, double& value, const char*) {
    const cv::FileNode n = node(name);
    if (n.empty()) return;
    if (!n.isReal() && !n.isInt()) fail(name, "a number");
    value = static_cast<double>(n);
  }
  void integer(const char* name, int& value, const char*) {
    const cv::FileNode n = node(name);
    if (n.empty()) return;
    if (!n.isInt()) fail(name, "an integer");
    value = static_cast<int>(n);
  }
  void flag(const char* name, bool& value, const char*) {
    const cv::FileNode n = node(name);
    if (n.empty()) return;
    if (!n.isInt() || (static_cast<int>(n) != 0 && static_cast<int>(n) != 1)) fail(name, "0 or 1");
    value = static_cast<int>(n) != 0;
  }
  void connectivity(const char* name, Connectivity& value, const char*) {
    int v = static_cast<int>(value);
    integer(name, v, nullptr);
    if (v != 4 && v != 8) fail(name, "4 or 8");
    value = static_cast<Connectivity>(v);
  }
  // A string value, or "" when absent or not a string.
  std::string word(const char* name) const {
    const cv::FileNode n = node(name);
    std::string s = !n.empty() && n.isString() ? static_cast<std::string>(n) : std::string();
    // OpenCV keeps a comment after an unquoted string ("sgbm  # ...") as part of it: cut it.
    const size_t comment = s.find(" #");
    if (comment != std::string::npos) s.erase(comment);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.pop_back();
    return s;
  }
  void model(const char* name, CorridorModel& value, const char*) {
    if (node(name).empty()) return;
    const std::string s = word(name);
    if (s == "safe") {
      value = CorridorModel::kSafe;
    } else if (s == "paper") {
      value = CorridorModel::kPaper;
    } else {
      fail(name, "safe or paper");
    }
  }
  void sky_rule(const char* name, SkyRule& value, const char*) {
    if (node(name).empty()) return;
    const std::string s = word(name);
    if (s == "paper") {
      value = SkyRule::kPaper;
    } else if (s == "edge_bounded") {
      value = SkyRule::kEdgeBounded;
    } else {
      fail(name, "paper or edge_bounded");
    }
  }
  void algorithm(const char* name, MatcherAlgorithm& value, const char*) {
    if (node(name).empty()) return;
    const std::string s = word(name);
    if (s == "sgbm") {
      value = MatcherAlgorithm::kSGBM;
    } else if (s == "bm") {
      value = MatcherAlgorithm::kBM;
    } else {
      fail(name, "sgbm or bm");
    }
  }
  void matrix(const char* name, double* data, int count, const char*) {
    const cv::FileNode n = node(name);
    if (n.empty()) return;
    if (!n.isSeq() || static_cast<int>(n.size()) != count) fail(name, "a list of " + std::to_string(count) + " numbers");
    // Row-major in the file; Eigen's default storage is column-major.
    const int side = count == 9 ? 3 : 1;
    for (int k = 0; k < count; ++k) {
      const cv::FileNode e = n[k];
      if (!e.isReal() && !e.isInt()) fail(name, "a list of numbers");
      const int row = k / side, col = k % side;
      data[col * (count / side) + row] = static_cast<double>(e);
    }
  }
  void check_keys() {
    const cv::FileNode& n = nodes_.back();
    if (n.empty()) return;
    for (const auto& key : n.keys()) seen_[joined()].insert(key);
  }
  void finish_checks(FileConfig& probe) {
    // Collect every known key with a second visit, then report the first unknown one.
    KeyCollector collector;
    visit_fields(probe, collector);
    for (const auto& [section, keys] : seen_) {
      for (const std::string& key : keys) {
        const std::string full = section.empty() ? key : section + "." + key;
        if (collector.known.count(full) == 0) {
          detail::fail("config '", path_, "': unknown key '", full, "' (see `depthavoid config` for every key)");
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
    void number(const char* name, T&, const char*) { known.insert(full(name)); }
    template <typename T>
    void integer(const char* name, T&, const char*) { known.insert(full(name)); }
    template <typename T>
    void flag(const char* name, T&, const char*) { known.insert(full(name)); }
    template <typename T>
    void connectivity(const char* name, T&, const char*) { known.insert(full(name)); }
    template <typename T>
    void algorithm(const char* name, T&, const char*) { known.insert(full(name)); }
    template <typename T>
    void model(const char* name, T&, const char*) { known.insert(full(name)); }
    template <typename T>
    void sky_rule(const char* name, T&, const char*) { known.insert(full(name)); }
    void matrix(const char* name, double*, int, const char*) { known.insert(full(name)); }
  };

  cv::FileNode node(const char* name) const {
    const cv::FileNode& parent = nodes_.back();
    return parent.empty() ? cv::FileNode() : parent[name];
  }
  std::string joined() const {
    std::string s;
    for (size_t i = 0; i < prefix_.size(); ++i) s += (i ? "." : "") + prefix_[i];
    return s;
  }
  [[noreturn]] void fail(const char* name, const std::string& expected) const {
    const std::string section = joined();
    detail::fail("config '", path_, "': '", section.empty() ? "" : section + ".", name, "' must be ", expected);
  }

  std::string path_;
  std::vector<cv::FileNode> nodes_;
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
  void sky_rule(const char* name, SkyRule& v, const char* c) {
    line(name, std::string("\"") + to_string(v) + "\"", c);
  }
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

}  // namespace

void read_config(const std::string& path, FileConfig& config) {
  std::string text;
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) detail::fail("cannot open config '", path, "' (missing or unreadable)");
    text.assign(std::istreambuf_iterator<char>(probe), std::istreambuf_iterator<char>());
  }
  // OpenCV's FileStorage reads only YAML that starts with a "%YAML" directive; plain YAML files,
  // as people write them, get one line of it in front (and error lines are counted back).
  const size_t bom = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  int added_lines = 0;
  if (text.compare(bom, 5, "%YAML") != 0) {
    text = "%YAML:1.0\n" + text.substr(bom);
    added_lines = 1;
  }
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    detail::fail("config '", path, "' is not valid YAML: ", opencv_message(e, added_lines));
  }
  if (!fs.isOpened()) detail::fail("config '", path, "' is not valid YAML");
  if (!fs.root().empty() && !fs.root().isMap()) detail::fail("config '", path, "' is not a map of key: value pairs");
  FileConfig result = config;
  Reader reader(fs.root(), path);
  reader.check_keys();
  try {
    visit_fields(result, reader);
  } catch (const cv::Exception& e) {
    detail::fail("config '", path, "' could not be read: ", opencv_message(e, 0));
  }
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
