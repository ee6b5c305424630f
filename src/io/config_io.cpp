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
      fail(name, *n, "an integer in [" + std::to_string(std::numeric_limits<int>::min()) + ", " +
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
          detail::fail("config '", path_, "': unknown key '", detail::printable(full, 60), "' (see `depthavoid config` for every key)");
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

// ---- the YAML subset (yaml.hpp) -------------------------------------------------------------

namespace depthavoid {

std::string read_text_file(const std::string& path, const char* kind) {
  std::ifstream in(path, std::ios::binary);
  if (!in) detail::fail("cannot open ", kind, " '", path, "' (missing or unreadable)");
  std::string text;
  char buffer[65536];
  while (in) {
    in.read(buffer, sizeof buffer);
    const std::streamsize got = in.gcount();
    if (got <= 0) break;
    if (text.size() + static_cast<std::size_t>(got) > kMaxTextFileBytes) {
      detail::fail(kind, " '", path, "' is larger than ", kMaxTextFileBytes, " bytes (", kMaxTextFileBytes >> 20,
                   " MiB), the most a ", kind, " file may hold");
    }
    text.append(buffer, static_cast<std::size_t>(got));
  }
  if (in.bad()) detail::fail("cannot read ", kind, " '", path, "'");
  return text;
}

std::string detail::printable(const std::string& s, std::size_t max) {
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (out.size() >= max) {
      out += "...";
      break;
    }
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      out += hex;
    } else {
      out += ch;
    }
  }
  return out;
}

namespace yaml {
namespace {

std::string printable(const std::string& s) { return detail::printable(s); }

[[noreturn]] void error_at(int line, const std::string& what) { detail::fail("line ", line, ": ", what); }

bool is_space(char c) { return c == ' ' || c == '\t'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

bool digits(const std::string& s, size_t& i) {
  const size_t start = i;
  while (i < s.size() && is_digit(s[i])) ++i;
  return i > start;
}

bool is_special_real(const std::string& t) {
  size_t i = t.size() > 0 && (t[0] == '+' || t[0] == '-') ? 1 : 0;
  const std::string rest = t.substr(i);
  if (rest == ".inf" || rest == ".Inf" || rest == ".INF") return true;
  return i == 0 && (rest == ".nan" || rest == ".NaN" || rest == ".NAN");
}

// The parser. Lines are kept as (begin, length); block structure is read line by line, flow
// collections and scalars character by character. Every loop advances a line or a character.
class Parser {
 public:
  explicit Parser(const std::string& text) {
    size_t start = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
    int number = 1;
    for (size_t i = start; i <= text.size(); ++i) {
      if (i == text.size() || text[i] == '\n') {
        size_t end = i;
        if (end > start && text[end - 1] == '\r') --end;
        lines_.push_back({text.data() + start, end - start, number});
        ++number;
        start = i + 1;
        continue;
      }
      const auto c = static_cast<unsigned char>(text[i]);
      const bool line_end_cr = c == '\r' && i + 1 < text.size() && text[i + 1] == '\n';
      if ((c < 0x20 && c != '\t' && !line_end_cr) || c == 0x7f) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", c);
        error_at(number, std::string("control character ") + hex + " (not a text file)");
      }
    }
  }

  Node document() {
    bool started = false;
    while (li_ < lines_.size()) {
      const Line& l = lines_[li_];
      if (blank(l)) {
        ++li_;
        continue;
      }
      if (l.n > 0 && l.p[0] == '%') {
        if (started) error_at(l.number, "a directive ('" + printable(text(l)) + "') after '---'");
        const std::string t = text(l);
        if (t.compare(0, 5, "%YAML") != 0 || (t.size() > 5 && t[5] != ':' && t[5] != ' ')) {
          error_at(l.number, "unsupported directive '" + printable(t) + "' (only %YAML is read)");
        }
        ++li_;
        continue;
      }
      if (l.n > 3 && std::string(l.p, 3) == "---" && is_space(l.p[3]) && !marker(l, "---")) {
        error_at(l.number, "text after '---' on its line (start the document on the next line)");
      }
      if (marker(l, "---")) {
        if (started) break;
        started = true;
        ++li_;
        continue;
      }
      break;
    }
    Node root = block_node(-1, false);
    while (li_ < lines_.size()) {
      const Line& l = lines_[li_];
      if (blank(l)) {
        ++li_;
        continue;
      }
      if (marker(l, "...")) {
        for (++li_; li_ < lines_.size(); ++li_) {
          if (!blank(lines_[li_])) error_at(lines_[li_].number, "text after the end of the document ('...')");
        }
        break;
      }
      if (marker(l, "---")) error_at(l.number, "a second document ('---'): one document per file");
      error_at(l.number, "unexpected text '" + printable(text(l)) + "' (check the indentation)");
    }
    return root;
  }

 private:
  struct Line {
    const char* p;
    size_t n;
    int number;
  };

  static std::string text(const Line& l) { return std::string(l.p, l.n); }

  // Blank or a comment only.
  static bool blank(const Line& l) {
    size_t i = 0;
    while (i < l.n && is_space(l.p[i])) ++i;
    return i == l.n || l.p[i] == '#';
  }
  // "---" or "..." at column 0, alone (a comment may follow).
  static bool marker(const Line& l, const char* m) {
    if (l.n < 3 || std::string(l.p, 3) != m) return false;
    size_t i = 3;
    while (i < l.n && is_space(l.p[i])) ++i;
    return i == l.n || (i > 3 && l.p[i] == '#');
  }
  static int indent(const Line& l) {
    size_t i = 0;
    while (i < l.n && l.p[i] == ' ') ++i;
    if (i < l.n && l.p[i] == '\t') error_at(l.number, "a tab in the indentation (indent with spaces)");
    return static_cast<int>(i);
  }
  static bool comment_at(const Line& l, size_t i) { return l.p[i] == '#' && (i == 0 || is_space(l.p[i - 1])); }
  static size_t skip_spaces(const Line& l, size_t i) {
    while (i < l.n && is_space(l.p[i])) ++i;
    return i;
  }
  // Nothing but spaces and a comment from i on.
  static bool rest_blank(const Line& l, size_t i) {
    i = skip_spaces(l, i);
    return i == l.n || comment_at(l, i);
  }
  static bool seq_item_at(const Line& l, size_t i) { return i < l.n && l.p[i] == '-' && (i + 1 == l.n || is_space(l.p[i + 1])); }
  bool at_end() const { return li_ >= lines_.size() || marker(lines_[li_], "---") || marker(lines_[li_], "..."); }
  void skip_blank_lines() {
    while (li_ < lines_.size() && blank(lines_[li_])) ++li_;
  }

  void enter(int line) {
    if (++depth_ > kMaxYamlDepth) error_at(line, "nested deeper than " + std::to_string(kMaxYamlDepth) + " levels");
  }
  void leave() { --depth_; }

  // A key at column i of l: true with the key and the column after its ':'; false when the line
  // there is not "key: ..." (a scalar or a flow collection).
  bool key_at(const Line& l, size_t i, std::string& key, size_t& after) const {
    if (i >= l.n) return false;
    const char c = l.p[i];
    if (c == '[' || c == '{' || c == '#' || c == '!' || c == '&' || c == '*' || c == '|' || c == '>' ||
        seq_item_at(l, i)) {
      return false;
    }
    if (c == '"' || c == '\'') {
      size_t j = i;
      const std::string k = quoted(l, j);
      j = skip_spaces(l, j);
      if (j >= l.n || l.p[j] != ':') return false;
      key = k;
      after = j + 1;
      return true;
    }
    for (size_t j = i; j < l.n; ++j) {
      if (comment_at(l, j)) return false;
      if (l.p[j] == ':') {
        size_t end = j;
        while (end > i && is_space(l.p[end - 1])) --end;
        if (end == i) error_at(l.number, "an empty key (':' with nothing before it)");
        key.assign(l.p + i, end - i);
        after = j + 1;
        return true;
      }
    }
    return false;
  }

  // A quoted scalar starting at l.p[i] ('"' or '\''), on one line; i ends after the quote.
  static std::string quoted(const Line& l, size_t& i) {
    const char q = l.p[i++];
    std::string out;
    while (true) {
      if (i >= l.n) error_at(l.number, std::string("a string without its closing ") + q + " (strings end on their line)");
      const char c = l.p[i++];
      if (q == '\'') {
        if (c == '\'') {
          if (i < l.n && l.p[i] == '\'') {
            out += '\'';
            ++i;
            continue;
          }
          return out;
        }
        out += c;
        continue;
      }
      if (c == '"') return out;
      if (c != '\\') {
        out += c;
        continue;
      }
      if (i >= l.n) error_at(l.number, "a string without its closing \" (strings end on their line)");
      const char e = l.p[i++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'n': out += '\n'; break;
        case 't': out += '\t'; break;
        case 'r': out += '\r'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case '0': out += '\0'; break;
        default: error_at(l.number, std::string("an unsupported escape '\\") + printable(std::string(1, e)) + "' in a string");
      }
    }
  }

  static void unsupported(const Line& l, char c) {
    switch (c) {
      case '&':
      case '*': error_at(l.number, "anchors and aliases ('&', '*') are not supported");
      case '|':
      case '>': error_at(l.number, "block scalars ('|', '>') are not supported");
      case '%':
      case '@':
      case '`': error_at(l.number, std::string("a value cannot start with '") + c + "'");
      case '?': error_at(l.number, "complex keys ('?') are not supported");
      default: break;
    }
  }

  // A plain scalar from column i to the end of the line or a comment, trailing spaces cut.
  static std::string plain(const Line& l, size_t i) {
    size_t end = i;
    for (size_t j = i; j < l.n && !comment_at(l, j); ++j) {
      if (!is_space(l.p[j])) end = j + 1;
    }
    return std::string(l.p + i, end - i);
  }

  static std::string tag(const Line& l, size_t& i) {
    size_t j = i;
    while (j < l.n && !is_space(l.p[j])) ++j;
    std::string t(l.p + i, j - i);
    i = j;
    if (t.compare(0, 2, "!!") == 0) return t.substr(2);
    return t.substr(1);
  }

  // The value that starts at column i of the current line (after "key:" or "- ", or alone), and
  // whatever belongs to it on the following lines. `indent` is the indentation of the
  // collection it belongs to; `in_map`: a block sequence may follow at that same indentation.
  Node value(size_t i, int indent, bool in_map) {
    const Line& l = lines_[li_];
    i = skip_spaces(l, i);
    std::string t;
    if (i < l.n && l.p[i] == '!') {
      t = tag(l, i);
      i = skip_spaces(l, i);
      if (i < l.n && l.p[i] == '!') error_at(l.number, "two tags on one value");
    }
    if (i >= l.n || comment_at(l, i)) {
      // The value is on the lines below: one level deeper.
      enter(l.number);
      ++li_;
      Node n = block_node(indent, in_map);
      leave();
      if (n.is_null()) n.line = l.number;
      n.tag = t;
      return n;
    }
    Node n;
    const char c = l.p[i];
    if (c == '[' || c == '{') {
      fl_ = li_;
      fc_ = i;
      n = flow_node(l.number);
      if (!rest_blank(lines_[fl_], fc_)) {
        error_at(lines_[fl_].number, "unexpected text after the closing bracket: '" +
                                         printable(plain(lines_[fl_], skip_spaces(lines_[fl_], fc_))) + "'");
      }
      li_ = fl_ + 1;
    } else if (c == '"' || c == '\'') {
      n.kind = Node::Kind::kScalar;
      n.quoted = true;
      n.line = l.number;
      n.text = quoted(l, i);
      if (!rest_blank(l, i)) error_at(l.number, "unexpected text after the string: '" + printable(plain(l, skip_spaces(l, i))) + "'");
      ++li_;
    } else {
      unsupported(l, c);
      if (seq_item_at(l, i)) error_at(l.number, "a sequence item ('- ') cannot follow a key on its line");
      n.kind = Node::Kind::kScalar;
      n.line = l.number;
      n.text = plain(l, i);
      ++li_;
    }
    n.tag = t;
    return n;
  }

  // The node on the lines that follow, indented more than `parent` (or, after a key, a block
  // sequence at the same indentation); a null node when there is none.
  Node block_node(int parent, bool sequence_at_parent) {
    skip_blank_lines();
    Node none;
    none.line = li_ < lines_.size() ? lines_[li_].number : (lines_.empty() ? 1 : lines_.back().number);
    if (at_end()) return none;
    const Line& l = lines_[li_];
    const int ind = indent(l);
    if (ind < parent || (ind == parent && !(sequence_at_parent && seq_item_at(l, static_cast<size_t>(ind))))) return none;
    std::string key;
    size_t after = 0;
    if (seq_item_at(l, static_cast<size_t>(ind))) return block_sequence(ind);
    if (key_at(l, static_cast<size_t>(ind), key, after)) return block_map(ind, false);
    return value(static_cast<size_t>(ind), parent, false);
  }

  // A block map whose keys are at column `ind`; `inline_first`: its first key follows "- " on
  // the current line.
  Node block_map(int ind, bool inline_first) {
    Node map;
    map.kind = Node::Kind::kMap;
    map.line = lines_[li_].number;
    std::map<std::string, int> seen;  // key -> line
    bool first = true;
    while (true) {
      if (!first || !inline_first) {
        skip_blank_lines();
        if (at_end()) break;
        const int i = indent(lines_[li_]);
        if (i < ind) break;
        if (i > ind) error_at(lines_[li_].number, "unexpected indentation (expected a key in column " + std::to_string(ind + 1) + ")");
      }
      first = false;
      const Line& l = lines_[li_];
      std::string key;
      size_t after = 0;
      if (!key_at(l, static_cast<size_t>(ind), key, after)) {
        if (seq_item_at(l, static_cast<size_t>(ind))) break;  // the parent's block sequence goes on
        error_at(l.number, "expected 'key: value', found '" + printable(plain(l, static_cast<size_t>(ind))) + "'");
      }
      const auto [it, fresh] = seen.emplace(key, l.number);
      if (!fresh) {
        error_at(l.number, "key '" + printable(key) + "' given twice (first on line " + std::to_string(it->second) + ")");
      }
      const int key_line = l.number;
      Node v = value(after, ind, true);
      if (v.is_null()) v.line = key_line;
      map.entries.emplace_back(key, std::move(v));
    }
    return map;
  }

  // A block sequence whose "- " are at column `ind`.
  Node block_sequence(int ind) {
    Node seq;
    seq.kind = Node::Kind::kSequence;
    seq.line = lines_[li_].number;
    while (true) {
      skip_blank_lines();
      if (at_end()) break;
      const Line& l = lines_[li_];
      const int i = indent(l);
      if (i < ind) break;
      if (i > ind) error_at(l.number, "unexpected indentation (expected '- ' in column " + std::to_string(ind + 1) + ")");
      if (!seq_item_at(l, static_cast<size_t>(ind))) break;  // e.g. the next key of the parent map
      const size_t col = skip_spaces(l, static_cast<size_t>(ind) + 1);
      std::string key;
      size_t after = 0;
      if (col < l.n && !comment_at(l, col) && seq_item_at(l, col)) {
        error_at(l.number, "a sequence inside a sequence on one line ('- -') is not supported");
      }
      if (col < l.n && !comment_at(l, col) && key_at(l, col, key, after)) {
        seq.items.push_back(block_map(static_cast<int>(col), true));
      } else {
        seq.items.push_back(value(col, ind, false));
      }
    }
    return seq;
  }

  // ---- flow collections: a cursor (fl_, fc_) that runs over lines ----

  // Skips spaces, line ends and comments; false at the end of the text.
  bool flow_skip() {
    while (fl_ < lines_.size()) {
      const Line& l = lines_[fl_];
      if (fc_ >= l.n || comment_at(l, fc_)) {
        ++fl_;
        fc_ = 0;
        if (fl_ < lines_.size() && (marker(lines_[fl_], "---") || marker(lines_[fl_], "..."))) return false;
        continue;
      }
      if (is_space(l.p[fc_])) {
        ++fc_;
        continue;
      }
      return true;
    }
    return false;
  }

  int flow_line() const { return fl_ < lines_.size() ? lines_[fl_].number : lines_.back().number; }

  // A plain scalar in a flow collection: up to , [ ] { } (and ':' for a key), a comment or the
  // line's end.
  std::string flow_plain(bool key) {
    const Line& l = lines_[fl_];
    const size_t start = fc_;
    size_t end = start;
    while (fc_ < l.n) {
      const char c = l.p[fc_];
      if (c == ',' || c == '[' || c == ']' || c == '{' || c == '}' || (key && c == ':') || comment_at(l, fc_)) break;
      ++fc_;
      if (!is_space(c)) end = fc_;
    }
    return std::string(l.p + start, end - start);
  }

  Node flow_node(int opened_on) {
    if (!flow_skip()) error_at(opened_on, "a '[' or '{' without its closing bracket");
    const Line& l = lines_[fl_];
    Node n;
    n.line = l.number;
    char c = l.p[fc_];
    if (c == '!') {
      const std::string t = tag(l, fc_);
      if (flow_skip() && lines_[fl_].p[fc_] == '!') error_at(flow_line(), "two tags on one value");
      Node inner = flow_node(opened_on);
      inner.tag = t;
      return inner;
    }
    if (c == '[' || c == '{') {
      const bool is_map = c == '{';
      const char close = is_map ? '}' : ']';
      n.kind = is_map ? Node::Kind::kMap : Node::Kind::kSequence;
      enter(n.line);
      std::map<std::string, int> seen;  // key -> line
      ++fc_;
      while (true) {
        if (!flow_skip()) error_at(n.line, std::string("a '") + c + "' without its closing '" + close + "'");
        if (lines_[fl_].p[fc_] == close) {
          ++fc_;
          break;
        }
        if (is_map) {
          const Line& kl = lines_[fl_];
          std::string key;
          if (kl.p[fc_] == '"' || kl.p[fc_] == '\'') {
            key = quoted(kl, fc_);
          } else {
            unsupported(kl, kl.p[fc_]);
            key = flow_plain(true);
          }
          if (key.empty()) error_at(kl.number, "an empty key in a '{ }' map");
          const int key_line = kl.number;
          const auto [it, fresh] = seen.emplace(key, key_line);
          if (!fresh) {
            error_at(key_line, "key '" + printable(key) + "' given twice (first on line " + std::to_string(it->second) + ")");
          }
          if (!flow_skip() || lines_[fl_].p[fc_] != ':') error_at(key_line, "expected ':' after the key '" + printable(key) + "'");
          ++fc_;
          if (!flow_skip()) error_at(n.line, "a '{' without its closing '}'");
          Node v;
          v.line = key_line;
          const char next = lines_[fl_].p[fc_];
          if (next != ',' && next != '}') v = flow_node(n.line);
          n.entries.emplace_back(key, std::move(v));
        } else {
          n.items.push_back(flow_node(n.line));
        }
        if (!flow_skip()) error_at(n.line, std::string("a '") + c + "' without its closing '" + close + "'");
        const char sep = lines_[fl_].p[fc_];
        if (sep == ',') {
          ++fc_;
          continue;
        }
        if (sep == close) {
          ++fc_;
          break;
        }
        error_at(flow_line(), std::string("expected ',' or '") + close + "', found '" + printable(std::string(1, sep)) + "'");
      }
      leave();
      return n;
    }
    if (c == '"' || c == '\'') {
      n.kind = Node::Kind::kScalar;
      n.quoted = true;
      n.text = quoted(l, fc_);
      return n;
    }
    if (c == ',' || c == ']' || c == '}' || c == ':') error_at(l.number, std::string("unexpected '") + c + "'");
    unsupported(l, c);
    n.kind = Node::Kind::kScalar;
    n.text = flow_plain(false);
    if (n.text.empty()) error_at(l.number, "an empty value");
    return n;
  }

  std::vector<Line> lines_;
  size_t li_ = 0;            // the current line of the block structure
  size_t fl_ = 0, fc_ = 0;   // the flow cursor: line, column
  int depth_ = 0;
};

}  // namespace

const Node* Node::find(const std::string& key) const {
  if (kind != Kind::kMap) return nullptr;
  for (const auto& [k, v] : entries) {
    if (k == key) return &v;
  }
  return nullptr;
}

bool Node::is_integer() const {
  if (kind != Kind::kScalar || quoted) return false;
  size_t i = !text.empty() && (text[0] == '+' || text[0] == '-') ? 1 : 0;
  return digits(text, i) && i == text.size();
}

bool Node::is_number() const {
  if (kind != Kind::kScalar || quoted) return false;
  if (is_special_real(text)) return true;
  size_t i = !text.empty() && (text[0] == '+' || text[0] == '-') ? 1 : 0;
  const bool whole = digits(text, i);
  bool fraction = false;
  if (i < text.size() && text[i] == '.') {
    ++i;
    fraction = digits(text, i);
  }
  if (!whole && !fraction) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (!digits(text, i)) return false;
  }
  return i == text.size();
}

bool Node::to_int64(std::int64_t& out) const {
  if (!is_integer()) return false;
  const char* b = text.data() + (text[0] == '+' ? 1 : 0);
  const char* e = text.data() + text.size();
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e;
}

bool Node::to_double(double& out) const {
  if (!is_number()) return false;
  if (is_special_real(text)) {
    const size_t dot = text.find('.');
    const bool nan = dot + 1 < text.size() && (text[dot + 1] == 'n' || text[dot + 1] == 'N');
    out = nan ? std::numeric_limits<double>::quiet_NaN()
              : (text[0] == '-' ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity());
    return true;
  }
  const char* b = text.data() + (text[0] == '+' ? 1 : 0);
  const char* e = text.data() + text.size();
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e;
}

std::string Node::describe() const {
  switch (kind) {
    case Kind::kNull: return "(nothing)";
    case Kind::kMap: return "(a map)";
    case Kind::kSequence: return "(a list of " + std::to_string(items.size()) + ")";
    case Kind::kScalar: break;
  }
  return quoted ? "\"" + printable(text) + "\"" : printable(text);
}

Node parse(const std::string& text) {
  if (text.size() > kMaxTextFileBytes) {
    detail::fail("the text is larger than ", kMaxTextFileBytes, " bytes");
  }
  Parser parser(text);
  return parser.document();
}

}  // namespace yaml
}  // namespace depthavoid
