// The YAML reader (yaml.hpp): libyaml parses, this file bounds the input, refuses what the
// readers do not take and builds the Node tree from libyaml's events.
//
// Four steps over a text of at most kMaxTextFileBytes:
//  1. a pass over the bytes and the lines before the document: control characters, Unicode line
//     breaks (libyaml would count them as lines), the "%YAML" directive (OpenCV's "%YAML:1.0"
//     too, which libyaml refuses: blanked, so that the line numbers stay), text after "---";
//     bytes that are not UTF-8 as private-use characters (transcode), given back in the Nodes;
//  2. OpenCV's "key:value" (no space), which libyaml reads as one plain scalar, rewritten to
//     "key: value" (rewrite_key_value; the lines stay);
//  3. libyaml's scanner over the text: refuses anchors, aliases, block scalars, complex keys,
//     values continued on the next line, strings over several lines, escapes beyond JSON's, and
//     what libyaml takes but YAML or the readers do not ("{a}", "[a: 1]", "]#");
//  4. libyaml's parser over it: its events build the tree, nesting bounded by kMaxYamlDepth
//     before a level is entered, keys given twice refused, libyaml's errors in the readers' words.
// Errors are "line N: what is wrong"; a refusal of step 3 is given when the parser gets to its
// line, so that the first fault in the file is the one named.

#include "depthavoid/io/yaml.hpp"

#include <yaml.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <new>
#include <system_error>
#include <utility>

#include "depthavoid/core/error.hpp"
#include "text.hpp"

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

int line_of(const yaml_mark_t& m) {
  return m.line >= static_cast<size_t>(std::numeric_limits<int>::max()) ? std::numeric_limits<int>::max()
                                                                        : static_cast<int>(m.line) + 1;
}

// A text with its lines and libyaml's positions (marks count characters, not bytes) as byte
// offsets.
class Text {
 public:
  explicit Text(std::string s) : s_(std::move(s)) {
    ascii_ = std::none_of(s_.begin(), s_.end(), [](char c) { return static_cast<unsigned char>(c) >= 0x80; });
    if (!ascii_) {
      for (size_t i = 0; i < s_.size(); ++i) {
        if ((static_cast<unsigned char>(s_[i]) & 0xC0) != 0x80) starts_.push_back(static_cast<std::uint32_t>(i));
      }
    }
    line_starts_.push_back(0);
    for (size_t i = 0; i < s_.size(); ++i) {
      if (s_[i] == '\n') line_starts_.push_back(i + 1);
    }
  }
  const std::string& str() const { return s_; }
  int lines() const { return static_cast<int>(std::min<size_t>(line_starts_.size(), std::numeric_limits<int>::max())); }
  size_t size() const { return s_.size(); }
  char at(size_t byte) const { return byte < s_.size() ? s_[byte] : '\0'; }
  // The byte offset of character `index` (the size for one past the end).
  size_t byte(size_t index) const {
    if (ascii_) return std::min(index, s_.size());
    return index < starts_.size() ? starts_[index] : s_.size();
  }
  // Line `line` (0-based) without its line end.
  size_t line_begin(size_t line) const { return line < line_starts_.size() ? line_starts_[line] : s_.size(); }
  size_t line_end(size_t line) const {
    size_t e = line + 1 < line_starts_.size() ? line_starts_[line + 1] - 1 : s_.size();
    if (e > line_begin(line) && s_[e - 1] == '\r') --e;
    return e;
  }
  // Line `line` from column byte `from`, a trailing comment and spaces cut.
  std::string line_rest(size_t line, size_t from) const {
    const size_t e = line_end(line);
    size_t end = from;
    for (size_t j = from; j < e; ++j) {
      if (s_[j] == '#' && (j == 0 || is_space(s_[j - 1]))) break;
      if (!is_space(s_[j])) end = j + 1;
    }
    return s_.substr(from, end - from);
  }
  std::string trimmed_line(size_t line) const {
    size_t b = line_begin(line);
    while (b < line_end(line) && is_space(s_[b])) ++b;
    return line_rest(line, b);
  }
  // The line (0-based) of byte `offset`.
  size_t line_at(size_t offset) const {
    return static_cast<size_t>(std::upper_bound(line_starts_.begin(), line_starts_.end(), offset) -
                               line_starts_.begin()) -
           1;
  }

 private:
  std::string s_;
  bool ascii_ = true;
  std::vector<std::uint32_t> starts_;
  std::vector<size_t> line_starts_;
};

// ---- step 1: lines -----------------------------------------------------------------------------

// "---" or "..." at column 0, alone (a comment may follow).
bool marker(const std::string& l, const char* m) {
  if (l.size() < 3 || l.compare(0, 3, m) != 0) return false;
  size_t i = 3;
  while (i < l.size() && is_space(l[i])) ++i;
  return i == l.size() || (i > 3 && l[i] == '#');
}

bool blank(const std::string& l) {
  size_t i = 0;
  while (i < l.size() && is_space(l[i])) ++i;
  return i == l.size() || l[i] == '#';
}

// Checks the bytes and the lines before the document; returns the text with the directives
// blanked (same length, same lines).
std::string check_lines(const std::string& text) {
  std::string out = text;
  const size_t bom = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  int number = 1;
  for (size_t i = bom; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') {
      ++number;
      continue;
    }
    const bool line_end_cr = c == '\r' && i + 1 < text.size() && text[i + 1] == '\n';
    if ((c < 0x20 && c != '\t' && !line_end_cr) || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", c);
      error_at(number, std::string("control character ") + hex + " (not a text file)");
    }
    // NEL, LINE SEPARATOR and PARAGRAPH SEPARATOR: line breaks to libyaml, not to the messages.
    if ((c == 0xC2 && i + 1 < text.size() && static_cast<unsigned char>(text[i + 1]) == 0x85) ||
        (c == 0xE2 && text.compare(i, 3, "\xE2\x80\xA8") == 0) ||
        (c == 0xE2 && text.compare(i, 3, "\xE2\x80\xA9") == 0)) {
      error_at(number, "a Unicode line break (U+0085, U+2028 or U+2029): end lines with '\\n'");
    }
  }
  // The lines before the document: blank lines, comments, "%YAML" directives and "---".
  bool started = false;
  number = 1;
  for (size_t begin = bom; begin <= text.size(); ++number) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    std::string l = text.substr(begin, end - begin);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    if (blank(l)) {
      begin = end + 1;
      continue;
    }
    if (l[0] == '%') {
      if (started) error_at(number, "a directive ('" + printable(l) + "') after '---'");
      if (l.compare(0, 5, "%YAML") != 0 || (l.size() > 5 && l[5] != ':' && l[5] != ' ')) {
        error_at(number, "unsupported directive '" + printable(l) + "' (only %YAML is read)");
      }
      // libyaml takes "%YAML 1.1" but not OpenCV's "%YAML:1.0": blanked, either way.
      std::fill(out.begin() + static_cast<std::ptrdiff_t>(begin),
                out.begin() + static_cast<std::ptrdiff_t>(begin + l.size()), ' ');
      begin = end + 1;
      continue;
    }
    if (l.size() > 3 && l.compare(0, 3, "---") == 0 && is_space(l[3]) && !marker(l, "---")) {
      error_at(number, "text after '---' on its line (start the document on the next line)");
    }
    if (marker(l, "---") && !started) {
      started = true;
      begin = end + 1;
      continue;
    }
    break;
  }
  return out;
}

// Bytes libyaml refuses but the readers take (text that is not UTF-8, C1 controls, U+FFFE,
// U+FFFF: e.g. a Latin-1 comment) as characters U+F780..U+F7FF of the private use area, one per
// byte (same characters, same lines); the Node's text has the bytes back (restore_bytes).
bool transcode(std::string& text) {
  auto u = [&](size_t i) { return i < text.size() ? static_cast<unsigned char>(text[i]) : 0u; };
  auto cont = [&](size_t i) { return (u(i) & 0xC0u) == 0x80u; };
  std::string out;
  bool changed = false;
  for (size_t i = 0; i < text.size();) {
    const unsigned c = u(i);
    size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      n = 1;
      cp = c;
    } else if (c >= 0xC2 && c <= 0xDF && cont(i + 1)) {
      n = 2;
      cp = ((c & 0x1Fu) << 6) | (u(i + 1) & 0x3Fu);
    } else if (c >= 0xE0 && c <= 0xEF && cont(i + 1) && cont(i + 2)) {
      n = 3;
      cp = ((c & 0x0Fu) << 12) | ((u(i + 1) & 0x3Fu) << 6) | (u(i + 2) & 0x3Fu);
      if (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF)) n = 0;
    } else if (c >= 0xF0 && c <= 0xF4 && cont(i + 1) && cont(i + 2) && cont(i + 3)) {
      n = 4;
      cp = ((c & 0x07u) << 18) | ((u(i + 1) & 0x3Fu) << 12) | ((u(i + 2) & 0x3Fu) << 6) | (u(i + 3) & 0x3Fu);
      if (cp < 0x10000 || cp > 0x10FFFF) n = 0;
    }
    const bool printable_cp = n > 0 && (n == 1 || cp == 0x85 || (cp >= 0xA0 && cp <= 0xD7FF) ||
                                        (cp >= 0xE000 && cp <= 0xFFFD) || cp >= 0x10000);
    if (printable_cp) {
      if (changed) out.append(text, i, n);
      i += n;
      continue;
    }
    if (!changed) {
      out.assign(text, 0, i);
      changed = true;
    }
    const std::uint32_t pua = 0xF700u | c;  // one byte
    out += static_cast<char>(0xE0u | (pua >> 12));
    out += static_cast<char>(0x80u | ((pua >> 6) & 0x3Fu));
    out += static_cast<char>(0x80u | (pua & 0x3Fu));
    ++i;
  }
  if (changed) text = std::move(out);
  return changed;
}

// The bytes transcode() stood in for, back.
void restore_bytes(std::string& s) {
  std::string out;
  size_t from = 0;
  for (size_t i = 0; i + 2 < s.size(); ++i) {
    const auto c0 = static_cast<unsigned char>(s[i]), c1 = static_cast<unsigned char>(s[i + 1]);
    if (c0 != 0xEF || (c1 != 0x9E && c1 != 0x9F) || (static_cast<unsigned char>(s[i + 2]) & 0xC0u) != 0x80u) continue;
    out.append(s, from, i - from);
    out += static_cast<char>(((c1 & 0x01u) << 6) | 0x80u | (static_cast<unsigned char>(s[i + 2]) & 0x3Fu));
    i += 2;
    from = i + 1;
  }
  if (from == 0) return;
  out.append(s, from, std::string::npos);
  s = std::move(out);
}

// OpenCV's "key:value" (no space after the ':'), which libyaml reads as one plain scalar: given
// as "key: value". Where: the first ':' of a line of a block map (after its indentation and any
// "- "), as OpenCV and the readers read it, and a plain key of a flow map ("{a:1}"). A block
// value with ": " in it, which libyaml takes only quoted, is given in quotes and its offset kept
// in `unquoted`: its Node is made plain again. The lines stay; quoted strings and comments are
// stepped over.
std::string rewrite_key_value(const std::string& t, std::vector<size_t>& unquoted) {
  struct Edit {
    size_t at, end;  // bytes [at, end) replaced by `with`
    std::string with;
    size_t quote;  // where in `with` a quote the readers take as plain is; npos: none
  };
  std::vector<Edit> edits;
  std::vector<char> flow;  // '{' or '[' per open flow collection
  bool flow_key = false;   // at a key of the innermost flow map
  bool token_start = true;
  const size_t n = t.size();
  // The end of the line of t[i]; remembered, so that a long line is searched once.
  size_t memo_from = 1, memo_end = 0;
  auto line_end = [&](size_t i) {
    if (i >= memo_from && i <= memo_end) return memo_end;
    const size_t e = t.find('\n', i);
    memo_from = i;
    memo_end = e == std::string::npos ? n : e;
    return memo_end;
  };
  auto one_of = [](char c, const char* set) { return c != '\0' && std::strchr(set, c) != nullptr; };
  auto comment_at = [&](size_t i, size_t begin) { return t[i] == '#' && (i == begin || is_space(t[i - 1])); };
  // A quoted string from t[i] (a quote); returns the offset after it (it may span lines).
  auto skip_quoted = [&](size_t i) {
    const char q = t[i++];
    while (i < n) {
      if (q == '"' && t[i] == '\\') {
        i += 2;
        continue;
      }
      if (t[i] == q) {
        if (q == '\'' && i + 1 < n && t[i + 1] == '\'') {
          i += 2;
          continue;
        }
        return i + 1;
      }
      ++i;
    }
    return n;
  };
  size_t i = t.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  size_t line_begin = i;
  while (i < n) {
    if (flow.empty()) {
      // A line of the block structure from t[i] (its start).
      line_begin = i;
      const size_t le = line_end(i);
      size_t j = i;
      while (j < le && t[j] == ' ') ++j;
      while (j < le && t[j] == '-' && (j + 1 == le || is_space(t[j + 1]))) {
        ++j;
        while (j < le && is_space(t[j])) ++j;
      }
      size_t value = j;  // where a value (or a flow collection, a string) may start
      const bool plain_start =
          j < le && !one_of(t[j], "[]{},#&*!|>'\"%@`?:\r") && !(t[j] == '-' && j + 1 < le && is_space(t[j + 1]));
      const bool document_marker = j == line_begin && (t.compare(j, 3, "---") == 0 || t.compare(j, 3, "...") == 0) &&
                                   (j + 3 >= le || is_space(t[j + 3]) || t[j + 3] == '\r');
      if (plain_start && !document_marker) {
        value = le;
        for (size_t k = j; k < le && !comment_at(k, line_begin); ++k) {
          if (t[k] != ':') continue;
          value = k + 1;
          const bool no_space = k + 1 < le && !is_space(t[k + 1]) && t[k + 1] != '\r';
          // The value: the rest of the line, a comment and trailing spaces cut.
          size_t from = k + 1;
          while (from < le && is_space(t[from])) ++from;
          size_t end = from;
          for (size_t m = from; m < le && !comment_at(m, line_begin); ++m) {
            if (!is_space(t[m]) && t[m] != '\r') end = m + 1;
          }
          const std::string rest = t.substr(from, end - from);
          bool colon_space = false;
          for (size_t m = 0; m < rest.size(); ++m) {
            if (rest[m] == ':' && (m + 1 == rest.size() || is_space(rest[m + 1]))) colon_space = true;
          }
          // "key:#x" has the value "#x" (no comment without a space before the '#'): quoted too.
          const bool hash = no_space && !rest.empty() && rest[0] == '#';
          const bool special = rest.empty() || one_of(rest[0], "[{\"'!&*|>%@`?#-");
          if ((!special && colon_space) || hash) {
            std::string q = no_space ? " '" : "'";
            const size_t quote = q.size() - 1;
            for (const char c : rest) q += c == '\'' ? std::string("''") : std::string(1, c);
            edits.push_back({from, end, q + "'", quote});
            value = le;
          } else if (no_space) {
            edits.push_back({k + 1, k + 1, " ", std::string::npos});
          }
          break;
        }
      }
      // The value: a flow collection or a string is followed; anything else ends on the line.
      while (value < le && is_space(t[value])) ++value;
      while (value < le && (t[value] == '!' || t[value] == '&')) {  // a tag, an anchor
        while (value < le && !is_space(t[value])) ++value;
        while (value < le && is_space(t[value])) ++value;
      }
      if (value < le && (t[value] == '[' || t[value] == '{')) {
        i = value;  // on with the flow collection
      } else if (value < le && (t[value] == '"' || t[value] == '\'')) {
        const size_t after = skip_quoted(value);
        if (after >= le) {
          i = after == n ? n : line_end(after) + 1;  // a string over lines (refused later)
          continue;
        }
        // A quoted key: its value follows the ':'.
        size_t m = after;
        while (m < le && is_space(t[m])) ++m;
        if (m < le && t[m] == ':') {
          if (m + 1 < le && !is_space(t[m + 1]) && t[m + 1] != '\r')
            edits.push_back({m + 1, m + 1, " ", std::string::npos});
          ++m;
          while (m < le && is_space(t[m])) ++m;
          if (m < le && (t[m] == '[' || t[m] == '{')) {
            i = m;
          } else {
            i = le + 1;
            continue;
          }
        } else {
          i = le + 1;
          continue;
        }
      } else {
        i = le + 1;
        continue;
      }
      token_start = true;
    }
    // Inside flow collections, character by character, over lines.
    const char c = t[i];
    if (c == '\n') {
      line_begin = i + 1;
      ++i;
      continue;
    }
    if (comment_at(i, line_begin)) {
      i = line_end(i);
      continue;
    }
    if (c == '[' || c == '{') {
      flow.push_back(c);
      flow_key = c == '{';
      token_start = true;
      ++i;
      continue;
    }
    if (c == ']' || c == '}') {
      if (!flow.empty()) flow.pop_back();
      flow_key = false;
      token_start = false;
      ++i;
      if (flow.empty()) i = line_end(i) == n ? n : line_end(i) + 1;  // the rest of the line is the block's
      continue;
    }
    if (c == ',') {
      flow_key = flow.back() == '{';
      token_start = true;
      ++i;
      continue;
    }
    if (is_space(c) || c == '\r') {
      ++i;
      continue;
    }
    if ((c == '"' || c == '\'') && token_start) {
      i = skip_quoted(i);
      token_start = false;
      continue;
    }
    if (c == ':') {
      flow_key = false;
      token_start = true;
      ++i;
      continue;
    }
    token_start = false;
    // A plain scalar: to its end (a flow indicator, ": ", a comment or the line's end).
    const size_t le = line_end(i);
    size_t k = i;
    while (k < le && !one_of(t[k], ",[]{}") && !comment_at(k, line_begin)) {
      if (t[k] == ':') {
        const bool indicator = k + 1 >= le || is_space(t[k + 1]) || t[k + 1] == '\r' || one_of(t[k + 1], ",[]{}");
        // libyaml refuses "{a:}" (a ':' right before a flow indicator): given as "{a: }" too.
        if (indicator && !(flow_key && k + 1 < le && one_of(t[k + 1], ",]}"))) break;
        if (flow_key) {
          edits.push_back({k + 1, k + 1, " ", std::string::npos});
          break;
        }
      }
      ++k;
    }
    i = k;
  }
  if (edits.empty()) return t;
  std::string out;
  out.reserve(t.size() + 3 * edits.size());
  size_t from = 0;
  for (const Edit& ed : edits) {
    out.append(t, from, ed.at - from);
    if (ed.quote != std::string::npos) unquoted.push_back(out.size() + ed.quote);
    out += ed.with;
    from = ed.end;
  }
  out.append(t, from, std::string::npos);
  return out;
}

// ---- step 2: tokens ----------------------------------------------------------------------------

// The first thing the scanner refuses (line 0: nothing).
struct Refusal {
  int line = 0;
  std::string what;
};

struct Scanned {
  std::string text;              // rewritten: "key:value" as "key: value"
  std::vector<size_t> unquoted;  // byte offsets of strings the rewrite quoted: plain values
  bool transcoded = false;       // bytes as private-use characters (transcode)
  Refusal refusal;
};

struct Parser {
  yaml_parser_t p;
  explicit Parser(const std::string& text) {
    if (!yaml_parser_initialize(&p)) throw std::bad_alloc();
    yaml_parser_set_input_string(&p, reinterpret_cast<const unsigned char*>(text.data()), text.size());
    yaml_parser_set_encoding(&p, YAML_UTF8_ENCODING);  // not UTF-16 by a byte order mark
  }
  ~Parser() { yaml_parser_delete(&p); }
  Parser(const Parser&) = delete;
  Parser& operator=(const Parser&) = delete;
};

struct Token {
  yaml_token_t t{};
  ~Token() { yaml_token_delete(&t); }
};

struct Event {
  yaml_event_t e{};
  ~Event() { yaml_event_delete(&e); }
};

bool json_escape(char e) {
  return e == '"' || e == '\\' || e == '/' || e == 'n' || e == 't' || e == 'r' || e == 'b' || e == 'f' || e == '0';
}

Refusal scan(const std::string& checked) {
  const Text text(checked);
  Refusal out;
  auto refuse = [&](size_t line0, std::string what) {
    out.line = static_cast<int>(std::min<size_t>(line0, std::numeric_limits<int>::max() - 1)) + 1;
    out.what = std::move(what);
  };

  Parser parser(checked);
  std::vector<char> flow;     // 'm' or 's' per open flow collection
  bool map_entry = false;     // the next token starts an entry of the innermost flow map
  bool have_content = false;  // a token that holds text came before, on line content_line
  size_t content_line = 0;
  yaml_token_type_t content_type = YAML_NO_TOKEN;
  while (out.line == 0) {
    Token tok;
    if (!yaml_parser_scan(&parser.p, &tok.t)) break;  // the parser gives the error
    const yaml_token_type_t type = tok.t.type;
    if (type == YAML_STREAM_END_TOKEN || type == YAML_NO_TOKEN) break;
    const size_t line0 = tok.t.start_mark.line;
    const size_t b = text.byte(tok.t.start_mark.index), e = text.byte(tok.t.end_mark.index);
    // libyaml takes "{a}" as {a: null}, and "[a: 1]" as [{a: 1}].
    if (map_entry && type != YAML_KEY_TOKEN && type != YAML_FLOW_MAPPING_END_TOKEN) {
      refuse(line0, "a key without ':' in a '{ }' map");
      break;
    }
    map_entry = false;
    const bool first_on_line =
        !have_content || content_line < line0 || (content_type == YAML_BLOCK_ENTRY_TOKEN && content_line == line0);
    switch (type) {
      case YAML_ANCHOR_TOKEN:
      case YAML_ALIAS_TOKEN: refuse(line0, "anchors and aliases ('&', '*') are not supported"); break;
      case YAML_VERSION_DIRECTIVE_TOKEN:
      case YAML_TAG_DIRECTIVE_TOKEN:
        refuse(line0, "a directive ('" + printable(text.trimmed_line(line0)) + "') inside the document");
        break;
      case YAML_KEY_TOKEN:
        if (text.at(b) == '?') {
          refuse(line0, "complex keys ('?') are not supported");
        } else if (!flow.empty() && flow.back() == 's') {
          refuse(line0, "a 'key: value' pair in a '[ ]' list (write it as a map: {key: value})");
        }
        break;
      case YAML_BLOCK_ENTRY_TOKEN:
        if (have_content && content_type == YAML_BLOCK_ENTRY_TOKEN && content_line == line0) {
          refuse(line0, "a sequence inside a sequence on one line ('- -') is not supported");
        }
        break;
      case YAML_FLOW_SEQUENCE_START_TOKEN:
      case YAML_FLOW_MAPPING_START_TOKEN:
        // libyaml's scanner keeps a record per open level: bounded here (the parser's events
        // are bounded by the same limit, maps and lists of every kind counted).
        if (flow.size() > static_cast<size_t>(kMaxYamlDepth)) {
          refuse(line0, "nested deeper than " + std::to_string(kMaxYamlDepth) + " levels");
        }
        flow.push_back(type == YAML_FLOW_MAPPING_START_TOKEN ? 'm' : 's');
        map_entry = flow.back() == 'm';
        break;
      case YAML_FLOW_SEQUENCE_END_TOKEN:
      case YAML_FLOW_MAPPING_END_TOKEN:
        if (!flow.empty()) flow.pop_back();
        // libyaml takes a '#' right after a token as a comment; YAML (and the readers) do not.
        if (text.at(e) == '#')
          refuse(line0, "unexpected text after the closing bracket: '" + printable(text.line_rest(line0, e)) + "'");
        break;
      case YAML_FLOW_ENTRY_TOKEN: map_entry = !flow.empty() && flow.back() == 'm'; break;
      case YAML_SCALAR_TOKEN: {
        const yaml_scalar_style_t style = tok.t.data.scalar.style;
        const bool multi_line = tok.t.end_mark.line != line0;
        if (style == YAML_LITERAL_SCALAR_STYLE || style == YAML_FOLDED_SCALAR_STYLE) {
          refuse(line0, "block scalars ('|', '>') are not supported");
          break;
        }
        if (style == YAML_SINGLE_QUOTED_SCALAR_STYLE || style == YAML_DOUBLE_QUOTED_SCALAR_STYLE) {
          const char q = style == YAML_SINGLE_QUOTED_SCALAR_STYLE ? '\'' : '"';
          if (multi_line) {
            refuse(line0, std::string("a string without its closing ") + q + " (strings end on their line)");
            break;
          }
          if (text.at(e) == '#') {
            refuse(line0, "unexpected text after the string: '" + printable(text.line_rest(line0, e)) + "'");
            break;
          }
          for (size_t j = b + 1; q == '"' && j + 1 < e; ++j) {
            if (checked[j] != '\\') continue;
            if (!json_escape(checked[j + 1])) {
              refuse(line0, "an unsupported escape '\\" + printable(std::string(1, checked[j + 1])) + "' in a string");
              break;
            }
            ++j;
          }
          break;
        }
        // libyaml takes a plain scalar that starts with '?' or ':' and a character.
        if (text.at(b) == '?') {
          refuse(line0, "complex keys ('?') are not supported");
          break;
        }
        if (text.at(b) == ':' && (first_on_line || !flow.empty())) {
          refuse(line0, flow.empty() ? "an empty key (':' with nothing before it)" : "unexpected ':'");
          break;
        }
        if (multi_line) {
          size_t next = line0 + 1;  // the first line it goes on to with text
          while (next < tok.t.end_mark.line && text.trimmed_line(next).empty()) ++next;
          refuse(next, "unexpected text '" + printable(text.trimmed_line(next)) +
                           "' (a value ends on its line: check the indentation)");
          break;
        }
        break;
      }
      default: break;
    }
    if (type == YAML_SCALAR_TOKEN || type == YAML_BLOCK_ENTRY_TOKEN || type == YAML_TAG_TOKEN ||
        type == YAML_VALUE_TOKEN || type == YAML_FLOW_SEQUENCE_START_TOKEN || type == YAML_FLOW_MAPPING_START_TOKEN ||
        type == YAML_FLOW_SEQUENCE_END_TOKEN || type == YAML_FLOW_MAPPING_END_TOKEN || type == YAML_FLOW_ENTRY_TOKEN ||
        type == YAML_ANCHOR_TOKEN || type == YAML_ALIAS_TOKEN) {
      have_content = true;
      content_line = tok.t.end_mark.line;
      content_type = type;
    }
  }
  return out;
}

// ---- step 3: events ----------------------------------------------------------------------------

std::string tag_of(const yaml_char_t* t) {
  if (t == nullptr) return "";
  std::string s(reinterpret_cast<const char*>(t));
  const std::string core = "tag:yaml.org,2002:";
  if (s.compare(0, core.size(), core) == 0) return s.substr(core.size());  // "!!opencv-matrix"
  if (!s.empty() && s[0] == '!') return s.substr(1);                       // "!local"
  return s;
}

// libyaml's error as "line N: ..." in the words of the readers.
// `open_flow_line`: where the innermost open '[' or '{' is (0: none).
[[noreturn]] void libyaml_error(const yaml_parser_t& p, const Text& text, bool after_explicit_end, int open_flow_line) {
  const std::string problem = p.problem != nullptr ? p.problem : "unknown error";
  if (p.error == YAML_MEMORY_ERROR) detail::fail("out of memory while reading YAML");
  if (p.error == YAML_READER_ERROR) {
    const size_t line0 = text.line_at(std::min(p.problem_offset, text.size()));
    error_at(static_cast<int>(line0) + 1, problem + " (not UTF-8 text)");
  }
  const int line = line_of(p.problem_mark);
  const std::string context = p.context != nullptr ? p.context : "";
  if (context == "while scanning a quoted scalar") {
    const char q = text.at(text.byte(p.context_mark.index)) == '\'' ? '\'' : '"';
    error_at(line_of(p.context_mark),
             std::string("a string without its closing ") + q + " (strings end on their line)");
  }
  if (problem.find("tab") != std::string::npos) error_at(line, "a tab in the indentation (indent with spaces)");
  if (problem == "found character that cannot start any token") {
    const char c = text.at(text.byte(p.problem_mark.index));
    if (c == '\t') error_at(line, "a tab in the indentation (indent with spaces)");
    error_at(line, "a value cannot start with '" + printable(std::string(1, c)) + "'");
  }
  if (context.compare(0, 20, "while parsing a flow") == 0 && text.byte(p.problem_mark.index) >= text.size()) {
    error_at(open_flow_line > 0 ? open_flow_line : line_of(p.context_mark),
             "a '[' or '{' without its closing bracket (the text ends inside it)");
  }
  if (problem == "mapping values are not allowed in this context") {
    error_at(line, "a ': ' where no key can be (check the indentation; quote a value that holds ': ')");
  }
  if (problem == "did not find expected <document start>") {
    error_at(line, after_explicit_end ? "text after the end of the document ('...')"
                                      : "unexpected text '" + printable(text.trimmed_line(p.problem_mark.line)) +
                                            "' (check the indentation)");
  }
  if (problem == "did not find expected key" && text.at(text.byte(p.problem_mark.index)) == ':') {
    error_at(line, "an empty key (':' with nothing before it)");
  }
  if (problem == "did not find expected key" || problem == "did not find expected '-' indicator") {
    error_at(line,
             "unexpected text '" + printable(text.trimmed_line(p.problem_mark.line)) + "' (check the indentation)");
  }
  std::string what = problem;
  if (!context.empty()) what += " (" + context + " from line " + std::to_string(line_of(p.context_mark)) + ")";
  error_at(line, what);
}

class Builder {
 public:
  explicit Builder(const Scanned& scanned) : scanned_(scanned), text_(scanned.text) {}

  Node run() {
    Parser parser(scanned_.text);
    int documents = 0;
    bool explicit_end = false;
    while (true) {
      Event ev;
      if (!yaml_parser_parse(&parser.p, &ev.e)) {
        pending(parser.p.error == YAML_READER_ERROR
                    ? static_cast<int>(text_.line_at(std::min(parser.p.problem_offset, text_.size()))) + 1
                    : line_of(parser.p.problem_mark));
        int open_flow_line = 0;
        for (auto f = stack_.rbegin(); f != stack_.rend() && open_flow_line == 0; ++f) {
          if (f->flow) open_flow_line = f->node.line;
        }
        libyaml_error(parser.p, text_, explicit_end, open_flow_line);
      }
      const yaml_event_t& e = ev.e;
      const int line = line_of(e.start_mark);
      pending(line);
      switch (e.type) {
        case YAML_STREAM_START_EVENT: break;
        case YAML_STREAM_END_EVENT: {
          if (scanned_.refusal.line > 0) error_at(scanned_.refusal.line, scanned_.refusal.what);
          if (!have_root_ || (root_.is_null() && root_.tag.empty())) root_.line = text_.lines();
          return std::move(root_);
        }
        case YAML_DOCUMENT_START_EVENT:
          if (++documents > 1) {
            error_at(line, explicit_end ? "text after the end of the document ('...')"
                                        : "a second document ('---'): one document per file");
          }
          break;
        case YAML_DOCUMENT_END_EVENT: explicit_end = !e.data.document_end.implicit; break;
        case YAML_ALIAS_EVENT: error_at(line, "anchors and aliases ('&', '*') are not supported");
        case YAML_SCALAR_EVENT: {
          const auto& s = e.data.scalar;
          if (s.anchor != nullptr) error_at(line, "anchors and aliases ('&', '*') are not supported");
          if (s.style == YAML_LITERAL_SCALAR_STYLE || s.style == YAML_FOLDED_SCALAR_STYLE) {
            error_at(line, "block scalars ('|', '>') are not supported");
          }
          Node n;
          n.tag = tag_of(s.tag);
          n.line = line_of(e.end_mark);
          if (s.style == YAML_PLAIN_SCALAR_STYLE && s.length == 0) {
            n.line = line;
            // "[!x, 1]": libyaml takes a tag without a value in a flow collection.
            if (s.tag != nullptr && !stack_.empty() && stack_.back().flow) error_at(line, "a tag without a value");
          } else {
            n.kind = Node::Kind::kScalar;
            n.text.assign(reinterpret_cast<const char*>(s.value), s.length);
            if (scanned_.transcoded) restore_bytes(n.text);
            n.quoted = s.style != YAML_PLAIN_SCALAR_STYLE && !unquoted(e.start_mark);
          }
          add(std::move(n), s.tag != nullptr);
          break;
        }
        case YAML_SEQUENCE_START_EVENT:
        case YAML_MAPPING_START_EVENT: {
          const bool map = e.type == YAML_MAPPING_START_EVENT;
          const yaml_char_t* anchor = map ? e.data.mapping_start.anchor : e.data.sequence_start.anchor;
          if (anchor != nullptr) error_at(line, "anchors and aliases ('&', '*') are not supported");
          if (!stack_.empty() && stack_.back().node.is_map() && !stack_.back().have_key) {
            error_at(line, "complex keys (a map or a list as a key) are not supported");
          }
          // The depth is checked before libyaml is asked for anything inside the new level.
          if (stack_.size() > static_cast<size_t>(kMaxYamlDepth)) {
            error_at(line, "nested deeper than " + std::to_string(kMaxYamlDepth) + " levels");
          }
          Frame f;
          f.node.kind = map ? Node::Kind::kMap : Node::Kind::kSequence;
          f.node.tag = tag_of(map ? e.data.mapping_start.tag : e.data.sequence_start.tag);
          f.node.line = line_of(e.end_mark);
          f.flow = map ? e.data.mapping_start.style == YAML_FLOW_MAPPING_STYLE
                       : e.data.sequence_start.style == YAML_FLOW_SEQUENCE_STYLE;
          stack_.push_back(std::move(f));
          break;
        }
        case YAML_SEQUENCE_END_EVENT:
        case YAML_MAPPING_END_EVENT: {
          Node n = std::move(stack_.back().node);
          stack_.pop_back();
          add(std::move(n), false);
          break;
        }
        case YAML_NO_EVENT: error_at(line, "unexpected end of the YAML events");
      }
    }
  }

 private:
  struct Frame {
    Node node;
    bool flow = false;  // "[ ]" or "{ }"
    bool have_key = false;
    std::string key;
    int key_line = 0;
    std::map<std::string, int> seen;  // key -> line
  };

  // The scanner's refusal, once the parser has got to its line.
  void pending(int line) const {
    if (scanned_.refusal.line > 0 && scanned_.refusal.line <= line)
      error_at(scanned_.refusal.line, scanned_.refusal.what);
  }

  bool unquoted(const yaml_mark_t& m) const {
    return !scanned_.unquoted.empty() &&
           std::binary_search(scanned_.unquoted.begin(), scanned_.unquoted.end(), text_.byte(m.index));
  }

  // `tagged`: the node had a tag, also the non-specific "!" (an empty Node::tag).
  void add(Node n, bool tagged) {
    if (stack_.empty()) {
      root_ = std::move(n);
      have_root_ = true;
      return;
    }
    Frame& f = stack_.back();
    if (f.node.is_sequence()) {
      f.node.items.push_back(std::move(n));
      return;
    }
    if (!f.have_key) {
      if (n.is_null()) error_at(n.line, "an empty key (':' with nothing before it)");
      if (f.flow && n.text.empty()) error_at(n.line, "an empty key in a '{ }' map");
      if (tagged) error_at(n.line, "a tag on a key ('!" + printable(n.tag) + "') is not supported");
      const auto [it, fresh] = f.seen.emplace(n.text, n.line);
      if (!fresh) {
        error_at(n.line,
                 "key '" + printable(n.text) + "' given twice (first on line " + std::to_string(it->second) + ")");
      }
      f.key = std::move(n.text);
      f.key_line = n.line;
      f.have_key = true;
      return;
    }
    if (n.is_null()) n.line = f.key_line;
    f.node.entries.emplace_back(std::move(f.key), std::move(n));
    f.key.clear();
    f.have_key = false;
  }

  const Scanned& scanned_;
  Text text_;
  std::vector<Frame> stack_;
  Node root_;
  bool have_root_ = false;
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
  std::string checked = check_lines(text);
  Scanned scanned;
  scanned.transcoded = transcode(checked);
  scanned.text = rewrite_key_value(checked, scanned.unquoted);
  scanned.refusal = scan(scanned.text);
  Builder builder(scanned);
  return builder.run();
}

}  // namespace yaml
}  // namespace depthavoid
