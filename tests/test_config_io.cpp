// The config YAML in two parts: the avoider's keys read and written by depthavoid::io
// (io/config_io.hpp, AvoiderConfig) and the command's FileConfig of depthavoid::stereo
// (stereo/file_config.hpp), which adds the `matcher:` section with the same visitors. The two
// readers give the same avoider, the same messages and the same unknown-key errors; the io
// reader refuses a file with a matcher section, naming the reader that takes it.

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "depthavoid/core/error.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::AvoiderConfig;
using depthavoid::FileConfig;
using depthavoid::test::error_message;
using depthavoid::test::TempDir;

const std::string kConfigDir = std::string(DEPTHAVOID_SOURCE_DIR) + "/examples/config";

std::string write_text(const TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.file(name);
  std::ofstream out(path, std::ios::binary);
  out << text;
  EXPECT_TRUE(out.good()) << path;
  return path;
}

TEST(AvoiderConfigFile, ReadsWhatTheFileConfigReaderReadsAsTheAvoider) {
  // motorcycle.yaml has no matcher section: both readers take it, to the same avoider.
  const std::string path = kConfigDir + "/motorcycle.yaml";
  AvoiderConfig avoider;
  depthavoid::read_config(path, avoider);
  FileConfig file;
  depthavoid::read_config(path, file);
  EXPECT_EQ(depthavoid::config_to_yaml(avoider), depthavoid::config_to_yaml(file.avoider));
  EXPECT_EQ(avoider.corridor.decision_distance_m, 3.0);
  EXPECT_EQ(avoider.corridor.radius_m, 0.1);
  EXPECT_FALSE(avoider.stages.sky.enabled);
}

TEST(AvoiderConfigFile, ReadsOverTheGivenValuesAndRoundTrips) {
  TempDir dir;
  AvoiderConfig config;
  config.corridor.decision_distance_m = 40.0;
  config.corridor.model = depthavoid::CorridorModel::kPaper;
  config.stages.sky.rule = depthavoid::SkyRule::kEdgeBounded;
  config.stages.speck.connectivity = depthavoid::Connectivity::kFour;
  config.mount.t_vehicle_cam = {0.1, -0.2, 0.3};
  const std::string path = write_text(dir, "avoider.yaml", depthavoid::config_to_yaml(config));
  AvoiderConfig back;
  depthavoid::read_config(path, back);
  EXPECT_EQ(depthavoid::config_to_yaml(back), depthavoid::config_to_yaml(config));
  EXPECT_EQ(back.corridor.decision_distance_m, 40.0);
  EXPECT_EQ(back.corridor.model, depthavoid::CorridorModel::kPaper);

  // Absent keys keep the values passed in.
  const std::string short_path = write_text(dir, "short.yaml", "corridor:\n  radius_m: 0.4\n");
  AvoiderConfig over = config;
  depthavoid::read_config(short_path, over);
  EXPECT_EQ(over.corridor.radius_m, 0.4);
  EXPECT_EQ(over.corridor.decision_distance_m, 40.0);
}

TEST(AvoiderConfigFile, RefusesAMatcherSectionNamingTheFileConfigReader) {
  // paper.yaml sets the matcher too: a FileConfig's, which the avoider's reader does not hold.
  const std::string path = kConfigDir + "/paper.yaml";
  FileConfig file;
  EXPECT_NO_THROW(depthavoid::read_config(path, file));
  AvoiderConfig avoider;
  avoider.corridor.decision_distance_m = 1.25;
  depthavoid::test::expect_error([&] { depthavoid::read_config(path, avoider); },
                                 {path, "'matcher'", "FileConfig", "depthavoid::stereo", "stereo/file_config.hpp"});
  EXPECT_EQ(avoider.corridor.decision_distance_m, 1.25) << "a refused file changes nothing";

  // So is the output of `depthavoid config` (config_to_yaml of a FileConfig), also an empty section.
  TempDir dir;
  for (const std::string& text : {depthavoid::config_to_yaml(FileConfig{}), std::string("matcher:\n"),
                                  std::string("corridor: {decision_distance_m: 9}\nmatcher: {algorithm: bm}\n")}) {
    const std::string file_path = write_text(dir, "with_matcher.yaml", text);
    const std::string m = error_message([&] { depthavoid::read_config(file_path, avoider); });
    EXPECT_NE(m.find("'matcher' is the stereo matcher's section"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
}

TEST(AvoiderConfigFile, ErrorsAreTheFileConfigReadersErrors) {
  TempDir dir;
  for (const std::string& text : {
           std::string("corridor: {radius_m: abc}\n"),               // a value of the wrong kind
           std::string("stages:\n  speck:\n    connectivity: 6\n"),  // not one of the values
           std::string("corridor: {model: quick}\n"),                // not one of the words
           std::string("stages: {sky: {rule: [paper]}}\n"),          // not a word
           std::string("vehicle: 3\n"),                              // a section that is not a map
           std::string("corridor: {decision_distance_m: .inf}\n"),   // not finite
           std::string("unseen_columns: {left: 4294967296}\n"),      // would wrap
           std::string("mount: {R_vehicle_cam: [1, 0, 0]}\n"),       // the wrong length
           std::string("matcherx: 1\nvehicle: {speed: 2}\n"),        // unknown keys, the first named
           std::string("corridor_radius_m: 1\n"),                    // a key of the ungrouped layout
           std::string("corridor: {decision_distance_m: -1}\n"),     // validate()
           std::string("- a\n- b\n"),                                // not a map
           std::string("a: [\n"),                                    // not YAML
       }) {
    SCOPED_TRACE(text);
    const std::string path = write_text(dir, "bad.yaml", text);
    AvoiderConfig avoider;
    FileConfig file;
    const std::string from_io = error_message([&] { depthavoid::read_config(path, avoider); });
    const std::string from_stereo = error_message([&] { depthavoid::read_config(path, file); });
    EXPECT_EQ(from_io, from_stereo);
    EXPECT_NE(from_io.find(path), std::string::npos) << from_io;
  }
}

TEST(FileConfigFile, IsTheAvoidersYamlThenTheMatcherSection) {
  FileConfig config;
  config.avoider.corridor.radius_m = 0.75;
  config.matcher.algorithm = depthavoid::MatcherAlgorithm::kBM;
  config.matcher.block_size = 9;
  const std::string whole = depthavoid::config_to_yaml(config);
  const std::string avoider = depthavoid::config_to_yaml(config.avoider);
  ASSERT_EQ(whole.compare(0, avoider.size(), avoider), 0) << whole;
  const std::string matcher = whole.substr(avoider.size());
  EXPECT_EQ(matcher.rfind("matcher:\n  algorithm: \"bm\"", 0), 0u) << matcher;
  EXPECT_NE(matcher.find("\n  block_size: 9"), std::string::npos) << matcher;

  TempDir dir;
  const std::string path = write_text(dir, "file.yaml", whole);
  FileConfig back;
  depthavoid::read_config(path, back);
  EXPECT_EQ(depthavoid::config_to_yaml(back), whole);
  EXPECT_EQ(back.matcher.algorithm, depthavoid::MatcherAlgorithm::kBM);

  // The matcher's keys and checks, as before the split.
  const std::string bad = write_text(dir, "bad.yaml", "matcher:\n  algorithm: sgbmx\n");
  depthavoid::test::expect_error([&] { depthavoid::read_config(bad, back); },
                                 {bad, "line 2", "'matcher.algorithm' = sgbmx must be sgbm or bm"});
  const std::string unknown = write_text(dir, "unknown.yaml", "matcher:\n  block: 5\n");
  depthavoid::test::expect_error([&] { depthavoid::read_config(unknown, back); },
                                 {unknown, "unknown key 'matcher.block'"});
  const std::string invalid = write_text(dir, "invalid.yaml", "matcher:\n  block_size: 4\n");
  depthavoid::test::expect_error([&] { depthavoid::read_config(invalid, back); }, {invalid, "block_size"});
  EXPECT_NO_THROW(FileConfig{}.validate());
}

}  // namespace
