// The YAML reader (io/yaml.hpp, src/io/yaml.cpp: libyaml behind the project's checks): what it
// reads as the hand-written reader before it did, OpenCV's dialect, what libyaml takes that the
// readers refuse, and the simulator's scene files through the same reader.

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "depthavoid/core/error.hpp"
#include "depthavoid/io/yaml.hpp"
#include "depthavoid/sim/scene.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::test::expect_error;
using depthavoid::yaml::Node;
using depthavoid::yaml::parse;

TEST(Yaml, NodesAsBefore) {
  const Node n = parse("%YAML:1.0\n---\na: 1\nb:\nc: ~\nd: 'x''y'\ne: \"q\\\"\\n\"\nf: [1, {g: h}]\n");
  ASSERT_TRUE(n.is_map());
  ASSERT_EQ(n.entries.size(), 6u);
  EXPECT_EQ(n.entries[0].first, "a");  // file order
  EXPECT_EQ(n.entries[5].first, "f");
  EXPECT_EQ(n.find("a")->line, 3);
  EXPECT_TRUE(n.find("b")->is_null());  // an empty value
  EXPECT_EQ(n.find("b")->line, 4);
  EXPECT_TRUE(n.find("c")->is_scalar());  // "~" is text, as before
  EXPECT_EQ(n.find("c")->text, "~");
  EXPECT_TRUE(n.find("d")->quoted);
  EXPECT_EQ(n.find("d")->text, "x'y");
  EXPECT_EQ(n.find("e")->text, "q\"\n");
  EXPECT_EQ(n.find("f")->items[1].find("g")->text, "h");
  EXPECT_TRUE(parse("").is_null());
  EXPECT_TRUE(parse("# a comment\n---\n").is_null());
  EXPECT_TRUE(parse("\xEF\xBB\xBF%YAML 1.2\n---\n{\"a\": 1}\n").find("a")->is_integer());
}

TEST(Yaml, OpenCvDialect) {
  const Node m = parse("%YAML:1.0\nM1: !!opencv-matrix\n   rows: 1\n   cols: 2\n   dt: d\n   data: [ 1., 2. ]\n");
  const Node* m1 = m.find("M1");
  ASSERT_NE(m1, nullptr);
  EXPECT_EQ(m1->tag, "opencv-matrix");
  EXPECT_EQ(m1->line, 3);  // where its first key is
  EXPECT_EQ(m1->find("data")->items.size(), 2u);
  // "key:value" without a space, as OpenCV reads it: the first ':' ends the key, the value is
  // the rest of the line (also when it holds ": " or starts with '#').
  const Node kv = parse("a:1\nb:x: y\nc:#z\nd:[1, 2] # comment\ne: {f:1, g:}\n");
  EXPECT_TRUE(kv.find("a")->is_integer());
  EXPECT_EQ(kv.find("b")->text, "x: y");
  EXPECT_FALSE(kv.find("b")->quoted);
  EXPECT_EQ(kv.find("c")->text, "#z");
  EXPECT_EQ(kv.find("d")->items.size(), 2u);
  EXPECT_EQ(kv.find("e")->find("f")->text, "1");
  EXPECT_TRUE(kv.find("e")->find("g")->is_null());
  EXPECT_EQ(parse("- a:1\n- b:2\n").items[1].find("b")->text, "2");
  EXPECT_EQ(parse("url: http://x.y/z\n").find("url")->text, "http://x.y/z");
}

TEST(Yaml, BytesThatAreNotUtf8AreKept) {
  const Node n = parse("a: caf\xE9  # Latin-1\nb: \xC3\xA9\n");
  EXPECT_EQ(n.find("a")->text, "caf\xE9");
  EXPECT_EQ(n.find("b")->text, "\xC3\xA9");
}

// libyaml reads these; the readers refused them before and still do.
TEST(Yaml, WhatLibyamlTakesAndTheReadersRefuse) {
  const std::pair<const char*, const char*> cases[] = {
      {"a: &x 1\n", "anchors"},
      {"a: 1\nb: *x\n", "line 2"},
      {"a: !!str &x 1\n", "anchors"},
      {"a: |\n  x\n", "block scalars"},
      {"a: >\n  x\n", "block scalars"},
      {"? a\n: b\n", "complex keys"},
      {"a: ?x\n", "complex keys"},
      {"[a]: 1\n", "line 1"},
      {"- - 1\n", "'- -'"},
      {"a: x\n  y\n", "line 2"},
      {"a: \"x\n  y\"\n", "closing \""},
      {"a: \"\\u0041\"\n", "escape"},
      {"a: \"\\x41\"\n", "escape"},
      {"a: 1\n---\nb: 2\n", "second document"},
      {"a: 1\n...\nb: 2\n", "after the end of the document"},
      {"--- a: 1\n", "after '---'"},
      {"%TAG ! tag:x,2000:\n---\na: 1\n", "unsupported directive"},
      {"---\n%YAML 1.1\na: 1\n", "after '---'"},
      {"a: {b}\n", "without ':'"},
      {"a: [b: 1]\n", "'[ ]'"},
      {"a: [1]# x\n", "after the closing bracket"},
      {"a: 'x'# y\n", "after the string"},
      {"{\"\": 1}\n", "empty key"},
      {": 1\n", "empty key"},
      {"a:\n\t- 1\n", "tab"},
      {"a: x\xC2\x85y\n", "line break"},
      {"a: x\xE2\x80\xA8y\n", "line break"},
      {"a: 1\x0B\n", "control character 0x0B"},
      {"a: 1\rb: 2\n", "control character 0x0D"},
      {"a: 1\nb: 2\na: 3\n", "first on line 1"},
  };
  for (const auto& [text, fragment] : cases) {
    SCOPED_TRACE(text);
    expect_error([&] { (void)parse(text); }, {"line ", fragment});
  }
}

TEST(Yaml, NestingIsBoundedAtThirtyTwoLevelsBelowTheTop) {
  std::string ok, deep;
  for (int i = 0; i <= depthavoid::kMaxYamlDepth; ++i) ok += std::string(static_cast<size_t>(2 * i), ' ') + "k:\n";
  deep = ok + std::string(static_cast<size_t>(2 * (depthavoid::kMaxYamlDepth + 1)), ' ') + "k: 1\n";
  ok += std::string(static_cast<size_t>(2 * (depthavoid::kMaxYamlDepth + 1)), ' ') + "k\n";
  EXPECT_NO_THROW((void)parse(ok));
  expect_error([&] { (void)parse(deep); }, {"line 34", "nested deeper than 32 levels"});
  const std::string flow(static_cast<size_t>(depthavoid::kMaxYamlDepth + 1), '[');
  EXPECT_NO_THROW((void)parse(flow + std::string(flow.size(), ']')));
  expect_error([&] { (void)parse("[" + flow + "]" + std::string(flow.size(), ']')); }, {"line 1", "nested deeper"});
  expect_error([&] { (void)parse(std::string(depthavoid::kMaxTextFileBytes, '{')); }, {"line 1"});
}

TEST(Yaml, SceneFilesGoThroughTheReader) {
  depthavoid::test::TempDir dir;
  const std::string path = dir.file("scene.yaml");
  auto write = [&](const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
  };
  write(
      "%YAML:1.0\ncylinders:\n  - {x: 60, y: 0, radius: 5, height: 20}\nboxes:\n  - min: [40, 5, 0]\n    max: [41, 15, "
      "8]\n");
  const depthavoid::sim::Scene s = depthavoid::sim::load_scene(path);
  ASSERT_EQ(s.cylinders.size(), 1u);
  ASSERT_EQ(s.boxes.size(), 1u);
  EXPECT_EQ(s.boxes[0].min_corner.y(), 5.0);
  write("");
  EXPECT_TRUE(depthavoid::sim::load_scene(path).cylinders.empty());
  write("cylinders:\n  - {x: 60, y: 0, radius: 5}\n");
  expect_error([&] { (void)depthavoid::sim::load_scene(path); }, {path, "line 2", "cylinders[0].height"});
  write("boxes:\n  - {min: [40, 5], max: [41, 15, 8]}\n");
  expect_error([&] { (void)depthavoid::sim::load_scene(path); }, {path, "line 2", "boxes[0].min", "3 numbers"});
  write("sky_gray: bright\n");
  expect_error([&] { (void)depthavoid::sim::load_scene(path); }, {path, "line 1", "sky_gray", "bright"});
  write("cylinders: 3\n");
  expect_error([&] { (void)depthavoid::sim::load_scene(path); }, {path, "line 1", "'cylinders'", "a list"});
  write("goal: [1, 2, 3]\ngoal: [4, 5, 6]\n");
  expect_error([&] { (void)depthavoid::sim::load_scene(path); }, {path, "line 2", "goal", "twice"});
  write(std::string(depthavoid::kMaxTextFileBytes + 1, ' '));
  expect_error([&] { (void)depthavoid::sim::load_scene(path); }, {path, "larger than"});
  write("a: &x 1\n");
  expect_error([&] { (void)depthavoid::sim::load_scene(path); }, {path, "line 1", "anchors"});
}

}  // namespace
