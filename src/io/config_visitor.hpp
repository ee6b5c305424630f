#pragma once
// Internal to the library (not installed): the config YAML's machinery, shared by the avoider's
// reader and writer (config_io.cpp) and depthavoid::stereo's FileConfig, which adds the matcher's
// section (src/stereo/file_config.cpp). A table of fields is a function template over a visitor:
// begin(name) and end() around a nested map, one call per field (number, integer, flag,
// connectivity, model, sky_rule, choice, matrix) with its key, its value and a comment. The same
// table is visited by a ConfigReader (reads the file), a ConfigWriter (writes the YAML) and a
// ConfigKeys (lists the keys, for the unknown-key check), so that the three cannot drift apart.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iomanip>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/sky_detector.hpp"
#include "depthavoid/core/speck_filter.hpp"
#include "depthavoid/io/yaml.hpp"
#include "text.hpp"

namespace depthavoid::detail {

/// The word that spells one value of an enumerated field in the file.
template <typename E>
struct Spelling {
  const char* word;
  E value;
};

inline constexpr Spelling<CorridorModel> kCorridorModels[] = {{"safe", CorridorModel::kSafe},
                                                              {"paper", CorridorModel::kPaper}};
inline constexpr Spelling<SkyRule> kSkyRules[] = {
    {"paper", SkyRule::kPaper}, {"edge_bounded", SkyRule::kEdgeBounded}, {"evidence", SkyRule::kEvidence}};
inline constexpr Spelling<SpeckRule> kSpeckRules[] = {{"paper", SpeckRule::kPaper},
                                                      {"obstacle_size", SpeckRule::kObstacleSize}};

/// "a or b", "a, b or c": the words a field takes, as a message names them.
template <typename E, std::size_t N>
std::string alternatives(const Spelling<E> (&words)[N]) {
  std::string s;
  for (std::size_t i = 0; i < N; ++i) s += (i == 0 ? "" : i + 1 == N ? " or " : ", ") + std::string(words[i].word);
  return s;
}

/// Reads the fields of a table from the YAML tree of the file `path` over the values they have.
/// Remembers every key the file holds in the maps it visits (check_unknown).
class ConfigReader {
 public:
  ConfigReader(const yaml::Node& root, std::string path) : path_(std::move(path)) {
    nodes_.push_back(&root);
    check_keys();
  }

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
  /// An enumerated field: a string value (quoted or not) that is one of `words`.
  template <typename E, std::size_t N>
  void choice(const char* name, E& value, const Spelling<E> (&words)[N], const char*) {
    const yaml::Node* n = node(name);
    if (n == nullptr) return;
    const std::string expected = alternatives(words);
    if (!n->is_scalar()) fail(name, *n, expected);
    for (const Spelling<E>& w : words) {
      if (n->text == w.word) {
        value = w.value;
        return;
      }
    }
    fail(name, *n, expected);
  }
  void model(const char* name, CorridorModel& value, const char* c) { choice(name, value, kCorridorModels, c); }
  void sky_rule(const char* name, SkyRule& value, const char* c) { choice(name, value, kSkyRules, c); }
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

  /// After the visit: an Error for the first key of the file (by section, then key, in
  /// alphabetical order) that is not one of `known` (ConfigKeys::known of the same tables).
  void check_unknown(const std::set<std::string>& known) const {
    for (const auto& [section, keys] : seen_) {
      for (const std::string& key : keys) {
        const std::string full = section.empty() ? key : section + "." + key;
        if (known.count(full) == 0) {
          detail::fail("config '", path_, "': unknown key '", detail::printable(full, 60),
                       "' (see `depthavoid config` for every key)");
        }
      }
    }
  }

 private:
  void check_keys() {
    const yaml::Node* n = nodes_.back();
    if (n == nullptr) return;
    for (const auto& entry : n->entries) seen_[joined()].insert(entry.first);
  }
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

/// Every key of a table, with its sections ("vehicle.max_speed_mps"), in `known`.
struct ConfigKeys {
  std::set<std::string> known;
  std::vector<std::string> prefix;

  void key(const char* name) {
    std::string s;
    for (const auto& p : prefix) s += p + ".";
    known.insert(s + name);
  }
  void begin(const char* name) {
    key(name);
    prefix.push_back(name);
  }
  void end() { prefix.pop_back(); }
  void number(const char* name, double&, const char*) { key(name); }
  void integer(const char* name, int&, const char*) { key(name); }
  void flag(const char* name, bool&, const char*) { key(name); }
  void connectivity(const char* name, Connectivity&, const char*) { key(name); }
  template <typename E, std::size_t N>
  void choice(const char* name, E&, const Spelling<E> (&)[N], const char*) {
    key(name);
  }
  void model(const char* name, CorridorModel&, const char*) { key(name); }
  void sky_rule(const char* name, SkyRule&, const char*) { key(name); }
  void matrix(const char* name, double*, int, const char*) { key(name); }
};

/// Writes the fields of a table as YAML text, each with its comment.
class ConfigWriter {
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
  /// The word of the value, quoted as a string (the reader takes it quoted or not); "unknown"
  /// for a value that has no word (an integer cast to the enumeration).
  template <typename E, std::size_t N>
  void choice(const char* name, E& v, const Spelling<E> (&words)[N], const char* c) {
    const char* word = "unknown";
    for (const Spelling<E>& w : words) {
      if (w.value == v) word = w.word;
    }
    line(name, std::string("\"") + word + "\"", c);
  }
  void model(const char* name, CorridorModel& v, const char* c) { choice(name, v, kCorridorModels, c); }
  void sky_rule(const char* name, SkyRule& v, const char* c) { choice(name, v, kSkyRules, c); }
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

/// The avoider's table (config_io.cpp): the keys of the top level and their sections.
void visit_avoider_fields(AvoiderConfig& config, ConfigReader& visitor);
void visit_avoider_fields(AvoiderConfig& config, ConfigKeys& visitor);
void visit_avoider_fields(AvoiderConfig& config, ConfigWriter& visitor);

/// The YAML tree of the config file `path` (at most kMaxTextFileBytes): a map, or null for an
/// empty file. Throws Error naming the file when it is missing, too large, not YAML or not a map.
yaml::Node read_config_tree(const std::string& path);

/// read_config's steps over any config: the fields `visit(config, visitor)` visits read from
/// `root` (the tree of `path`) by a `Reader`, then the unknown-key check against the keys a
/// `Keys` collects from the same visit, then config.validate() (its Error naming the file).
/// `config` is changed only when all of them pass.
template <typename Reader, typename Keys, typename Config, typename Visit>
void read_config_fields(const yaml::Node& root, const std::string& path, Config& config, Visit visit) {
  Config result = config;
  Reader reader(root, path);
  visit(result, reader);
  Keys keys;
  Config probe;
  visit(probe, keys);
  reader.check_unknown(keys.known);
  try {
    result.validate();
  } catch (const Error& e) {
    detail::fail("config '", path, "': ", std::string(e.what()).substr(12));  // drop the prefix
  }
  config = result;
}

}  // namespace depthavoid::detail
