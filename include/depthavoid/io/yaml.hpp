#pragma once
// The YAML reader behind the config, calibration and scene readers (docs/formats.md, "Limits and
// what the readers reject"). Part of depthavoid::io; an implementation detail of its readers,
// public only so that the readers share it.
//
// Why not cv::FileStorage: OpenCV 4.6's YAML parser loops forever on some short inputs (e.g.
// "----l\n%\n"), lets std::length_error and cv::Exception escape on others, allocates what a
// matrix header declares before it looks at the data, wraps integers silently and keeps the last
// of two equal keys. libyaml (a fuzzed C library, linked privately) parses instead, behind the
// checks of src/io/yaml.cpp: a bounded input, nesting bounded on libyaml's event stream before a
// level is built, nothing allocated beyond what the text holds.
//
// What is read: an optional "%YAML" directive (OpenCV's "%YAML:1.0", which libyaml refuses, or
// "%YAML 1.2") and "---"; block maps ("key: value", OpenCV's "key:value" too) and block sequences
// ("- item") nested by indentation (spaces only); flow sequences "[a, b]" and flow maps "{k: v}",
// which may span lines (so JSON is read as well); plain, 'single'- and "double"-quoted scalars on
// one line (escapes: JSON's and \0); a tag in front of a value ("!!opencv-matrix"); "#" comments.
// Anchors, aliases, block scalars ("|", ">"), complex keys ("?"), multi-line scalars, several
// documents, control characters, Unicode line breaks and a tab in the indentation are errors, as
// are a key given twice and nesting deeper than kMaxYamlDepth.

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace depthavoid {

/// The largest calibration or config file the readers take (bytes): a config or an OpenCV
/// stereo calibration is a few kilobytes.
constexpr std::size_t kMaxTextFileBytes = std::size_t{1} << 20;
/// The deepest nesting of maps and sequences the YAML reader takes: levels below the top one.
constexpr int kMaxYamlDepth = 32;

/// Reads a whole text file of at most kMaxTextFileBytes; `kind` ("config", "calibration") names
/// it in the Error for a missing, unreadable or too large file.
std::string read_text_file(const std::string& path, const char* kind);

namespace yaml {

struct Node {
  enum class Kind { kNull, kScalar, kSequence, kMap };
  Kind kind = Kind::kNull;
  std::string text;  ///< kScalar: the value (unescaped when quoted)
  bool quoted = false;
  std::string tag;          ///< "!!opencv-matrix" is kept as "opencv-matrix"; empty without a tag
  int line = 0;             ///< 1-based line of the file where the node starts
  std::vector<Node> items;  ///< kSequence
  std::vector<std::pair<std::string, Node>> entries;  ///< kMap, in file order, keys unique

  bool is_null() const { return kind == Kind::kNull; }
  bool is_scalar() const { return kind == Kind::kScalar; }
  bool is_map() const { return kind == Kind::kMap; }
  bool is_sequence() const { return kind == Kind::kSequence; }
  /// The value of `key` in a map, or nullptr (also for a node that is not a map).
  const Node* find(const std::string& key) const;

  /// An unquoted scalar of decimal digits with an optional sign.
  bool is_integer() const;
  /// An unquoted scalar that is a number: an integer, a decimal real ("1.", ".5", "1e-3") or
  /// YAML's ".inf", "-.inf", ".nan".
  bool is_number() const;
  /// is_integer() and within int64: the value in `out`.
  bool to_int64(std::int64_t& out) const;
  /// is_number() and within the range of double (1e400 is not): the value in `out`.
  bool to_double(double& out) const;
  /// The scalar as written, for messages (quoted ones in quotes, shortened to 40 characters).
  std::string describe() const;
};

/// Parses a whole file's text. Throws Error "line N: what is wrong" (the caller adds the file).
/// An empty document is a null node.
Node parse(const std::string& text);

}  // namespace yaml
}  // namespace depthavoid
