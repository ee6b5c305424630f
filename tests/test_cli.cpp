// End-to-end tests of the `depthavoid` command (docs/usage.md): it runs on the bundled pairs, on depth
// files and on small sequences built here; its JSON is checked field by field and against the
// library run in the test; its --out files are read back; every bad input must end with a
// non-zero exit, one "depthavoid: error:" line that names the problem, and no output files.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/io/sequences.hpp"
#include "depthavoid/stereo/calibration.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
#include "depthavoid/viz/visualize.hpp"
#include "test_support.hpp"

#ifndef DEPTHAVOID_CLI_PATH
#error "test_cli needs the depthavoid command (DEPTHAVOID_CLI_PATH): build with DEPTHAVOID_BUILD_CLI=ON"
#endif

namespace {

namespace fs = std::filesystem;
using depthavoid::DepthImage;
using depthavoid::load_depth_image;
using depthavoid::save_depth_image;
using depthavoid::StereoGeometry;
using nlohmann::json;

// ---- helpers -----------------------------------------------------------------------------------

// A fresh directory under the system temp dir, removed with everything in it at the end.
using depthavoid::test::TempDir;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

void write_image(const fs::path& path, const cv::Mat& image) { ASSERT_TRUE(cv::imwrite(path.string(), image)) << path; }

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct CliRun {
  int code = -1;
  std::string out, err;
  std::string command;
};

// Runs the command with `args`; stdout and stderr are captured separately.
CliRun run_cli(const std::vector<std::string>& args) {
  static TempDir captures;
  static std::atomic<int> counter{0};
  const int k = counter.fetch_add(1);
  const std::string out_path = captures.file("out_" + std::to_string(k)),
                    err_path = captures.file("err_" + std::to_string(k));
  CliRun r;
  r.command = shell_quote(DEPTHAVOID_CLI_PATH);
  for (const std::string& a : args) r.command += " " + shell_quote(a);
  const std::string full = r.command + " > " + shell_quote(out_path) + " 2> " + shell_quote(err_path) + " < /dev/null";
  const int status = std::system(full.c_str());
  r.code = status == -1 ? -1 : WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_text(out_path);
  r.err = read_text(err_path);
  return r;
}

std::string describe(const CliRun& r) {
  return "command: " + r.command + "\nexit " + std::to_string(r.code) + "\nstdout: " + r.out + "\nstderr: " + r.err;
}

// The single JSON line a successful pair/depth run prints.
json single_json(const CliRun& r) {
  EXPECT_EQ(r.code, 0) << describe(r);
  const std::vector<std::string> lines = split_lines(r.out);
  EXPECT_EQ(lines.size(), 1u) << describe(r);
  if (lines.empty()) return json();
  try {
    return json::parse(lines[0]);
  } catch (const json::exception& e) {
    ADD_FAILURE() << "not JSON: " << e.what() << "\n" << describe(r);
    return json();
  }
}

json without_timings(json j) {
  j.erase("timings_us");
  return j;
}

bool is_number_array(const json& j, size_t n) {
  if (!j.is_array() || j.size() != n) return false;
  for (const json& v : j) {
    if (!v.is_number()) return false;
  }
  return true;
}

// Every field of the decision JSON (docs/formats.md), and what the decision promises: a target ray inside the image whose
// corridor is free to at least τ, or hover.
void check_decision(const json& j, const StereoGeometry& g, double tau_m) {
  ASSERT_TRUE(j.is_object()) << j;
  for (const char* key :
       {"source", "pixel", "target_camera", "target_vehicle", "free_distance_m", "timings_us", "counts"}) {
    ASSERT_TRUE(j.contains(key)) << "no '" << key << "' in " << j;
  }
  ASSERT_TRUE(j["source"].is_string()) << j;
  const std::string source = j["source"].get<std::string>();
  const std::set<std::string> sources = {"goal", "velocity", "tracked", "ring", "quadtree", "hover"};
  EXPECT_EQ(sources.count(source), 1u) << source;
  EXPECT_TRUE(is_number_array(j["target_camera"], 3)) << j;
  EXPECT_TRUE(is_number_array(j["target_vehicle"], 3)) << j;
  ASSERT_TRUE(j["timings_us"].is_object()) << j;
  for (const char* key : {"matching", "speck", "sky", "pyramid", "select", "total"}) {
    ASSERT_TRUE(j["timings_us"].contains(key)) << "no timings_us." << key;
    EXPECT_TRUE(j["timings_us"][key].is_number()) << j["timings_us"];
    EXPECT_GE(j["timings_us"][key].get<double>(), 0.0) << key;
  }
  ASSERT_TRUE(j["counts"].is_object()) << j;
  for (const char* key :
       {"specks_removed", "sky_pixels", "dark_cells", "candidates", "corridors_tested", "cells_visited"}) {
    ASSERT_TRUE(j["counts"].contains(key)) << "no counts." << key;
    EXPECT_TRUE(j["counts"][key].is_number_integer()) << j["counts"];
    EXPECT_GE(j["counts"][key].get<long>(), 0) << key;
  }
  if (source == "hover") {
    EXPECT_TRUE(j["pixel"].is_null()) << j;
    EXPECT_TRUE(j["free_distance_m"].is_number()) << j;
    EXPECT_EQ(j["free_distance_m"].get<double>(), 0.0) << j;
  } else {
    ASSERT_TRUE(is_number_array(j["pixel"], 2)) << j;
    const double x = j["pixel"][0].get<double>(), y = j["pixel"][1].get<double>();
    EXPECT_TRUE(g.contains(x, y)) << "pixel (" << x << ", " << y << ") outside " << g.width << "x" << g.height;
    // null: nothing in the corridor at all (unlimited).
    if (!j["free_distance_m"].is_null()) {
      ASSERT_TRUE(j["free_distance_m"].is_number()) << j;
      EXPECT_GE(j["free_distance_m"].get<double>(), tau_m) << j;
    }
    EXPECT_GT(j["target_camera"][2].get<double>(), 0.0) << "target behind the camera: " << j;
  }
}

// The command's decision equals the library's for the same frame.
void expect_same_decision(const json& j, const depthavoid::Decision& d) {
  EXPECT_EQ(j["source"].get<std::string>(), depthavoid::to_string(d.source));
  if (d.hover()) {
    EXPECT_TRUE(j["pixel"].is_null());
  } else {
    ASSERT_TRUE(is_number_array(j["pixel"], 2));
    EXPECT_DOUBLE_EQ(j["pixel"][0].get<double>(), d.pixel.x());
    EXPECT_DOUBLE_EQ(j["pixel"][1].get<double>(), d.pixel.y());
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(j["target_camera"][static_cast<size_t>(k)].get<double>(), d.target_cam[k], 1e-9);
  }
  if (std::isfinite(d.free_distance_m)) {
    EXPECT_DOUBLE_EQ(j["free_distance_m"].get<double>(), d.free_distance_m);
  } else {
    EXPECT_TRUE(j["free_distance_m"].is_null());
  }
  EXPECT_EQ(j["counts"]["specks_removed"].get<int>(), d.counts.specks_removed);
  EXPECT_EQ(j["counts"]["sky_pixels"].get<int>(), d.counts.sky_pixels);
  EXPECT_EQ(j["counts"]["dark_cells"].get<int>(), d.counts.dark_cells);
  EXPECT_EQ(j["counts"]["candidates"].get<int>(), d.counts.candidates);
  EXPECT_EQ(j["counts"]["corridors_tested"].get<int>(), d.counts.corridors_tested);
  EXPECT_EQ(j["counts"]["cells_visited"].get<long>(), d.counts.cells_visited);
}

bool same_depth(const DepthImage& a, const DepthImage& b) {
  return a.size() == b.size() && cv::countNonZero(a.mat() != b.mat()) == 0;
}

std::set<std::string> files_in(const fs::path& dir) {
  std::set<std::string> names;
  if (!fs::is_directory(dir)) return names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) names.insert(fs::relative(e.path(), dir).string());
  return names;
}

const std::string kMotorcycle = "middlebury2014-motorcycle";
const std::string kMotorcycleLeft = depthavoid::test::data_path(kMotorcycle + "/left.png");
const std::string kMotorcycleRight = depthavoid::test::data_path(kMotorcycle + "/right.png");
const std::string kMotorcycleCalib = depthavoid::test::data_path(kMotorcycle + "/calib.txt");
const std::string kMotorcycleConfig = std::string(DEPTHAVOID_SOURCE_DIR) + "/examples/config/motorcycle.yaml";

depthavoid::FileConfig motorcycle_config() {
  depthavoid::FileConfig c;
  depthavoid::read_config(kMotorcycleConfig, c);
  return c;
}

// The library on the motorcycle pair as the command runs it: SGBM, then the avoider.
struct LibraryRun {
  StereoGeometry geometry;
  depthavoid::FileConfig config;
  cv::Mat left;
  DepthImage raw;
  depthavoid::ObstacleAvoider avoider;
  depthavoid::Decision decision;

  // `pair`: as `depthavoid pair` flies the matcher's depth (with_matcher: its blind columns and
  // disparity uncertainty); otherwise as `depthavoid depth` flies a depth file (the config alone).
  explicit LibraryRun(const depthavoid::FileConfig& c, bool pair = true)
      : geometry(depthavoid::load_calibration(kMotorcycleCalib).geometry),
        config(c),
        left(depthavoid::read_image(kMotorcycleLeft)),
        avoider(geometry, pair ? depthavoid::with_matcher(c.avoider, depthavoid::StereoMatcher(geometry, c.matcher))
                               : c.avoider) {
    depthavoid::StereoMatcher matcher(geometry, c.matcher);
    raw = matcher.compute(left, depthavoid::read_image(kMotorcycleRight));
    depthavoid::Frame frame;
    frame.left = left;
    frame.depth = raw;
    decision = avoider.process(frame);
  }
};

// ---- pair ----------------------------------------------------------------------------------------

TEST(CliPair, BundledPairsGiveValidDecisions) {
  TempDir dir;
  const double tau = motorcycle_config().avoider.corridor.decision_distance_m;
  for (const std::string folder : depthavoid::test::kPairs) {
    SCOPED_TRACE(folder);
    const std::string left = depthavoid::test::data_path(folder + "/left.png");
    const std::string right = depthavoid::test::data_path(folder + "/right.png");
    std::string calib = depthavoid::test::data_path(folder + "/calib.txt");
    StereoGeometry g;
    if (fs::exists(calib)) {
      g = depthavoid::load_calibration(calib).geometry;
    } else {  // only Motorcycle has a calibration: a plausible camera of the image's size
      const cv::Mat image = depthavoid::test::read_image(folder + "/left.png");
      g = StereoGeometry::from_fov(image.cols, image.rows, 60.0 * CV_PI / 180.0, 0.16);
      calib = dir.file(folder + ".yaml");
      depthavoid::write_geometry_yaml(calib, g);
    }
    const CliRun r = run_cli({"pair", left, right, "--calib", calib, "--config", kMotorcycleConfig});
    EXPECT_EQ(r.err, "") << describe(r);
    check_decision(single_json(r), g, tau);
  }
  // The paper's defaults (τ = 30 m) on the 2–5 m deep room: no corridor, hover.
  const CliRun r = run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib});
  const json j = single_json(r);
  check_decision(j, depthavoid::load_calibration(kMotorcycleCalib).geometry, 30.0);
}

// --goal-distance reaches the avoider: with the goal 1.5 m straight ahead the corridor is checked
// only to the goal plus r (the motorcycle, 2–3 m away, no longer blocks it) and the target is the
// goal; without --goal it is refused.
TEST(CliPair, GoalDistanceStopsTheTargetAtTheGoal) {
  const CliRun r = run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config",
                            kMotorcycleConfig, "--goal", "0,0,1", "--goal-distance", "1.5"});
  const json j = single_json(r);
  ASSERT_EQ(j["source"].get<std::string>(), "goal") << describe(r);
  const std::vector<double> t = j["target_camera"].get<std::vector<double>>();
  EXPECT_NEAR(std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]), 1.5, 1e-9);
  const double r_m = motorcycle_config().avoider.corridor.radius_m;
  EXPECT_NEAR(j["decision_distance_m"].get<double>(), 1.5 + r_m, 1e-9);
  const CliRun without = run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config",
                                  kMotorcycleConfig, "--goal", "0,0,1"});
  EXPECT_NE(single_json(without)["source"].get<std::string>(), "goal");
  const CliRun bad =
      run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--goal-distance", "1.5"});
  EXPECT_EQ(bad.code, 2) << describe(bad);
  EXPECT_NE(bad.err.find("--goal-distance needs --goal"), std::string::npos) << describe(bad);
}

TEST(CliPair, OutFilesEqualTheLibrary) {
  TempDir dir;
  const fs::path out = dir.path() / "new" / "out";  // created by the command
  const CliRun r = run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config",
                            kMotorcycleConfig, "--out", out.string()});
  const json j = single_json(r);
  const LibraryRun lib(motorcycle_config());
  check_decision(j, lib.geometry, lib.config.avoider.corridor.decision_distance_m);
  EXPECT_NE(j["source"].get<std::string>(), "hover") << "motorcycle.yaml is meant to find a corridor";
  expect_same_decision(j, lib.decision);

  EXPECT_EQ(files_in(out),
            (std::set<std::string>{"chain.png", "decision.json", "depth_filtered.pfm", "depth_raw.pfm"}));
  EXPECT_EQ(json::parse(read_text(out / "decision.json")), j) << "decision.json differs from stdout";

  const DepthImage raw = load_depth_image((out / "depth_raw.pfm").string());
  EXPECT_TRUE(same_depth(raw, lib.raw)) << "depth_raw.pfm is not the StereoSGBM output";
  const DepthImage filtered = load_depth_image((out / "depth_filtered.pfm").string());
  EXPECT_TRUE(same_depth(filtered, lib.avoider.filtered_depth())) << "depth_filtered.pfm is not filtered_depth()";
  EXPECT_FALSE(same_depth(raw, filtered)) << "speck removal changed nothing?";

  const cv::Mat chain = cv::imread((out / "chain.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(chain.empty());
  EXPECT_EQ(chain.type(), CV_8UC3);
  EXPECT_EQ(chain.size(), depthavoid::render_chain(lib.left, lib.raw, lib.avoider, lib.decision).size());
  // Three panels and a colour bar wide, two panels and the text high.
  EXPECT_GT(chain.cols, 3 * lib.geometry.width);
  EXPECT_LT(chain.cols, 3 * lib.geometry.width + 400);
  EXPECT_GT(chain.rows, 2 * lib.geometry.height);
  EXPECT_LT(chain.rows, 2 * lib.geometry.height + 200);

  // A second run into the same directory replaces the files (and leaves no temporaries).
  const CliRun again = run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config",
                                kMotorcycleConfig, "--out", out.string()});
  EXPECT_EQ(without_timings(single_json(again)), without_timings(j));
  EXPECT_EQ(files_in(out),
            (std::set<std::string>{"chain.png", "decision.json", "depth_filtered.pfm", "depth_raw.pfm"}));
}

TEST(CliPair, ConfigRoundTrip) {
  TempDir dir;
  // `depthavoid config` prints the defaults; read back with --config they change nothing.
  const CliRun printed = run_cli({"config"});
  ASSERT_EQ(printed.code, 0) << describe(printed);
  const std::string defaults = dir.file("defaults.yaml");
  write_text(defaults, printed.out);
  depthavoid::FileConfig read_back;
  read_back.avoider.corridor.decision_distance_m = 1.0;  // overwritten by the file
  depthavoid::read_config(defaults, read_back);
  EXPECT_EQ(depthavoid::config_to_yaml(read_back), depthavoid::config_to_yaml(depthavoid::FileConfig{}));

  const json plain = single_json(run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib}));
  const json with_defaults = single_json(
      run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config", defaults}));
  EXPECT_EQ(without_timings(with_defaults), without_timings(plain));

  // A non-default config written out by config_to_yaml, and the same as plain YAML without the
  // "%YAML" line, behave as the original file.
  const std::string rewritten = dir.file("rewritten.yaml");
  write_text(rewritten, depthavoid::config_to_yaml(motorcycle_config()));
  const std::string hand_written = dir.file("hand.yaml");
  write_text(hand_written,
             "corridor:\n  decision_distance_m: 3.0\n  radius_m: 0.1\n  near_distance_m: 1.5\n"
             "selection: {target_distance_m: 3}\nstages:\n  sky: {enabled: 0}\n"
             "vehicle:\n  max_speed_mps: 1\n  max_acceleration_mps2: 1\n  latency_s: 0.1\n");
  const json original = single_json(
      run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config", kMotorcycleConfig}));
  EXPECT_NE(original["source"], "hover");
  for (const std::string& path : {rewritten, hand_written}) {
    const json j = single_json(
        run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config", path}));
    EXPECT_EQ(without_timings(j), without_timings(original)) << path;
  }
}

// A raw pair whose right camera sits 6 px lower: rejected as unrectified with the Middlebury
// calibration, accepted with an OpenCV stereo calibration that describes the shift.
TEST(CliPair, OpenCvCalibrationRectifiesTheRawPair) {
  TempDir dir;
  const cv::Mat right = depthavoid::read_image(kMotorcycleRight);
  cv::Mat shifted;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 6);
  cv::warpAffine(right, shifted, shift, right.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const std::string shifted_path = dir.file("right_shifted.png");
  write_image(shifted_path, shifted);

  const CliRun rejected = run_cli({"pair", kMotorcycleLeft, shifted_path, "--calib", kMotorcycleCalib});
  EXPECT_NE(rejected.code, 0) << describe(rejected);
  EXPECT_NE(rejected.err.find("not rectified"), std::string::npos) << describe(rejected);

  const StereoGeometry g = depthavoid::load_calibration(kMotorcycleCalib).geometry;
  const std::string calib = dir.file("stereo.yaml");
  {
    cv::FileStorage fs(calib, cv::FileStorage::WRITE);
    fs << "M1" << (cv::Mat_<double>(3, 3) << g.focal_px, 0, g.cx_px, 0, g.focal_px, g.cy_px, 0, 0, 1);
    fs << "D1" << cv::Mat::zeros(1, 5, CV_64F);
    fs << "M2" << (cv::Mat_<double>(3, 3) << g.focal_px, 0, g.cx_px + g.doffs_px, 0, g.focal_px, g.cy_px + 6, 0, 0, 1);
    fs << "D2" << cv::Mat::zeros(1, 5, CV_64F);
    fs << "R" << cv::Mat::eye(3, 3, CV_64F);
    fs << "T" << (cv::Mat_<double>(3, 1) << -g.baseline_m, 0, 0);
    fs << "image_width" << g.width << "image_height" << g.height;
  }
  const fs::path out = dir.path() / "out";
  const CliRun r = run_cli(
      {"pair", kMotorcycleLeft, shifted_path, "--calib", calib, "--config", kMotorcycleConfig, "--out", out.string()});
  const depthavoid::Calibration opencv = depthavoid::load_calibration(calib);
  check_decision(single_json(r), opencv.geometry, 3.0);
  // Rectified, the pair matches about as well as the original one.
  const DepthImage raw = load_depth_image((out / "depth_raw.pfm").string());
  const double valid = cv::countNonZero(raw.mat() >= 0) / static_cast<double>(raw.mat().total());
  EXPECT_GT(valid, 0.5) << "the rectified pair hardly matches";

  // The same rig with T in millimetres: refused as a 193 m baseline, read right with
  // --calib-unit mm, and a unit the command does not know is an error.
  const std::string calib_mm = dir.file("stereo_mm.yaml");
  {
    cv::FileStorage in(calib, cv::FileStorage::READ), fs(calib_mm, cv::FileStorage::WRITE);
    for (const char* name : {"M1", "D1", "M2", "D2", "R"}) {
      cv::Mat m;
      in[name] >> m;
      fs << name << m;
    }
    fs << "T" << (cv::Mat_<double>(3, 1) << -1000.0 * g.baseline_m, 0, 0);
    fs << "image_width" << g.width << "image_height" << g.height;
  }
  const CliRun refused =
      run_cli({"pair", kMotorcycleLeft, shifted_path, "--calib", calib_mm, "--config", kMotorcycleConfig});
  EXPECT_EQ(refused.code, 2) << describe(refused);
  EXPECT_NE(refused.err.find("above 5 m"), std::string::npos) << describe(refused);
  EXPECT_NE(refused.err.find("--calib-unit mm"), std::string::npos) << describe(refused);
  const CliRun mm = run_cli({"pair", kMotorcycleLeft, shifted_path, "--calib", calib_mm, "--calib-unit", "mm",
                             "--config", kMotorcycleConfig});
  const json from_mm = single_json(mm), from_m = single_json(r);
  for (const char* key : {"source", "pixel", "target_vehicle", "free_distance_m"})
    EXPECT_EQ(from_mm[key], from_m[key]) << key;
  const CliRun unknown = run_cli({"pair", kMotorcycleLeft, shifted_path, "--calib", calib_mm, "--calib-unit", "cm",
                                  "--config", kMotorcycleConfig});
  EXPECT_EQ(unknown.code, 2) << describe(unknown);
  EXPECT_NE(unknown.err.find("--calib-unit = 'cm'"), std::string::npos) << describe(unknown);
}

// ---- depth ---------------------------------------------------------------------------------------

TEST(CliDepth, DepthFilesDecideAsTheLibrary) {
  TempDir dir;
  const LibraryRun lib(motorcycle_config(), false);
  const std::string pfm = dir.file("depth.pfm"), dimg = dir.file("depth.dimg");
  save_depth_image(pfm, lib.raw);
  save_depth_image(dimg, lib.raw);
  const fs::path out = dir.path() / "out";
  const json from_pfm = single_json(run_cli({"depth", pfm, "--left", kMotorcycleLeft, "--calib", kMotorcycleCalib,
                                             "--config", kMotorcycleConfig, "--out", out.string()}));
  check_decision(from_pfm, lib.geometry, 3.0);
  expect_same_decision(from_pfm, lib.decision);
  EXPECT_EQ(from_pfm["timings_us"]["matching"].get<double>(), 0.0);
  EXPECT_EQ(files_in(out),
            (std::set<std::string>{"chain.png", "decision.json", "depth_filtered.pfm", "depth_raw.pfm"}));
  EXPECT_EQ(json::parse(read_text(out / "decision.json")), from_pfm);
  EXPECT_TRUE(same_depth(load_depth_image((out / "depth_raw.pfm").string()), lib.raw));
  EXPECT_TRUE(same_depth(load_depth_image((out / "depth_filtered.pfm").string()), lib.avoider.filtered_depth()));

  const json from_dimg = single_json(
      run_cli({"depth", dimg, "--left", kMotorcycleLeft, "--calib", kMotorcycleCalib, "--config", kMotorcycleConfig}));
  EXPECT_EQ(without_timings(from_dimg), without_timings(from_pfm));

  // The pair itself decides as the library on the matcher's depth with the matcher's blind columns
  // and disparity uncertainty (with_matcher), which a depth file does not carry.
  const json from_pair = single_json(
      run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config", kMotorcycleConfig}));
  expect_same_decision(from_pair, LibraryRun(motorcycle_config()).decision);

  // Without --left: a flat image stands in (no sky, nothing to track); still a valid decision.
  const json no_left =
      single_json(run_cli({"depth", dimg, "--calib", kMotorcycleCalib, "--config", kMotorcycleConfig}));
  check_decision(no_left, lib.geometry, 3.0);
  depthavoid::ObstacleAvoider avoider(lib.geometry, lib.config.avoider);
  depthavoid::Frame frame;
  frame.left = cv::Mat(lib.raw.height(), lib.raw.width(), CV_8UC1, cv::Scalar(64));
  frame.depth = lib.raw;
  expect_same_decision(no_left, avoider.process(frame));
}

// ---- sequence ------------------------------------------------------------------------------------

// Four frames: 640×480 crops of the motorcycle pair sliding 4 px to the right per frame.
struct Sequence {
  static constexpr int kFrames = 4;
  StereoGeometry geometry;
  std::vector<cv::Mat> left, right;
  std::vector<DepthImage> depth;
  std::string calib;

  explicit Sequence(const TempDir& dir, const depthavoid::FileConfig& config) {
    const cv::Mat l = depthavoid::read_image(kMotorcycleLeft), r = depthavoid::read_image(kMotorcycleRight);
    const int x0 = 40, y0 = 8;
    geometry = depthavoid::load_calibration(kMotorcycleCalib).geometry;
    geometry.cx_px -= x0;
    geometry.cy_px -= y0;
    geometry.width = 640;
    geometry.height = 480;
    calib = dir.file("sequence_calib.yaml");
    depthavoid::write_geometry_yaml(calib, geometry);
    depthavoid::StereoMatcher matcher(geometry, config.matcher);
    for (int k = 0; k < kFrames; ++k) {
      const cv::Rect crop(x0 + 4 * k, y0, 640, 480);
      left.push_back(l(crop).clone());
      right.push_back(r(crop).clone());
      depth.push_back(matcher.compute(left.back(), right.back()));
    }
  }
  static std::string name(int k, const char* ext) {
    char s[32];
    std::snprintf(s, sizeof s, "%04d.%s", k, ext);
    return s;
  }
  void write_pairs(const fs::path& root) const {
    fs::create_directories(root / "left");
    fs::create_directories(root / "right");
    for (int k = 0; k < kFrames; ++k) {
      write_image(root / "left" / name(k, "png"), left[static_cast<size_t>(k)]);
      write_image(root / "right" / name(k, "png"), right[static_cast<size_t>(k)]);
    }
  }
  void write_depth(const fs::path& root, bool with_left) const {
    fs::create_directories(root / "depth");
    if (with_left) fs::create_directories(root / "left");
    for (int k = 0; k < kFrames; ++k) {
      save_depth_image((root / "depth" / name(k, k % 2 == 0 ? "dimg" : "pfm")).string(), depth[static_cast<size_t>(k)]);
      if (with_left) write_image(root / "left" / name(k, "png"), left[static_cast<size_t>(k)]);
    }
  }
};

std::vector<json> json_lines(const CliRun& r) {
  std::vector<json> out;
  for (const std::string& line : split_lines(r.out)) {
    try {
      out.push_back(json::parse(line));
    } catch (const json::exception& e) {
      ADD_FAILURE() << "not JSON: " << line << " (" << e.what() << ")";
    }
  }
  return out;
}

TEST(CliSequence, PairsAndDepthFilesFrameByFrame) {
  TempDir dir;
  const depthavoid::FileConfig config = motorcycle_config();
  const Sequence seq(dir, config);
  seq.write_pairs(dir.path() / "pairs");
  seq.write_depth(dir.path() / "depths", true);

  const fs::path out = dir.path() / "out";
  const CliRun r = run_cli({"sequence", (dir.path() / "pairs").string(), "--calib", seq.calib, "--config",
                            kMotorcycleConfig, "--out", out.string()});
  ASSERT_EQ(r.code, 0) << describe(r);
  const std::vector<json> frames = json_lines(r);
  ASSERT_EQ(frames.size(), static_cast<size_t>(Sequence::kFrames)) << describe(r);
  // Progress on stderr, ending in a complete line.
  EXPECT_NE(r.err.find("frame 4/4"), std::string::npos) << describe(r);
  EXPECT_EQ(r.err.back(), '\n');
  EXPECT_EQ(r.err.find("error"), std::string::npos) << describe(r);

  // The library over the same frames, with tracking across them, configured for the matcher's depth.
  depthavoid::ObstacleAvoider avoider(
      seq.geometry, depthavoid::with_matcher(config.avoider, depthavoid::StereoMatcher(seq.geometry, config.matcher)));
  for (int k = 0; k < Sequence::kFrames; ++k) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const json& j = frames[static_cast<size_t>(k)];
    check_decision(j, seq.geometry, config.avoider.corridor.decision_distance_m);
    EXPECT_EQ(j["frame"].get<int>(), k);
    EXPECT_DOUBLE_EQ(j["timestamp_s"].get<double>(), k / 10.0);  // --fps defaults to 10
    depthavoid::Frame frame;
    frame.left = seq.left[static_cast<size_t>(k)];
    frame.depth = seq.depth[static_cast<size_t>(k)];
    frame.timestamp_s = k / 10.0;
    expect_same_decision(j, avoider.process(frame));
  }
  EXPECT_NE(frames[0]["source"], "hover");
  for (int k = 1; k < Sequence::kFrames; ++k) {
    EXPECT_NE(frames[static_cast<size_t>(k)]["source"], "quadtree") << "the target was not followed, frame " << k;
  }

  // --out: the lines in decisions.jsonl and a picture per frame.
  std::set<std::string> expected_files = {"decisions.jsonl"};
  for (int k = 0; k < Sequence::kFrames; ++k) expected_files.insert("chain_" + Sequence::name(k, "png"));
  EXPECT_EQ(files_in(out), expected_files);
  const std::vector<std::string> lines = split_lines(read_text(out / "decisions.jsonl"));
  ASSERT_EQ(lines.size(), frames.size());
  for (size_t k = 0; k < lines.size(); ++k) EXPECT_EQ(json::parse(lines[k]), frames[k]) << "line " << k;
  const cv::Mat chain = cv::imread((out / ("chain_" + Sequence::name(3, "png"))).string());
  EXPECT_GT(chain.cols, 3 * 640);
  EXPECT_GT(chain.rows, 2 * 480);

  // The same frames as depth files (.dimg and .pfm) with their left images, and a config that gives
  // them the matcher's disparity uncertainty, range and blind band (a depth file carries none of
  // them): the same decisions.
  depthavoid::FileConfig with_sigma = config;
  with_sigma.avoider.corridor.disparity_sigma_px = config.matcher.disparity_sigma_px;
  const depthavoid::StereoMatcherConfig resolved = config.matcher.resolved(seq.geometry);
  with_sigma.avoider.stages.unmatched.max_disparity_px = resolved.min_disparity + resolved.num_disparities - 1;
  with_sigma.avoider.unseen_columns.left = resolved.min_disparity + resolved.num_disparities;
  const std::string sigma_config = dir.file("sigma.yaml");
  write_text(sigma_config, depthavoid::config_to_yaml(with_sigma));
  const CliRun d = run_cli(
      {"sequence", (dir.path() / "depths").string(), "--calib", seq.calib, "--config", sigma_config, "--fps", "5"});
  ASSERT_EQ(d.code, 0) << describe(d);
  const std::vector<json> depth_frames = json_lines(d);
  ASSERT_EQ(depth_frames.size(), frames.size()) << describe(d);
  EXPECT_NE(d.err.find("frame 4/4"), std::string::npos) << describe(d);
  for (size_t k = 0; k < frames.size(); ++k) {
    json a = without_timings(depth_frames[k]), b = without_timings(frames[k]);
    EXPECT_DOUBLE_EQ(a["timestamp_s"].get<double>(), static_cast<double>(k) / 5.0);
    a.erase("timestamp_s");
    b.erase("timestamp_s");
    EXPECT_EQ(a, b) << "frame " << k;
  }

  // Depth files alone: valid decisions, frames numbered.
  seq.write_depth(dir.path() / "depth_only", false);
  const CliRun o = run_cli({"sequence", (dir.path() / "depth_only").string(), "--calib", seq.calib});
  ASSERT_EQ(o.code, 0) << describe(o);
  const std::vector<json> only = json_lines(o);
  ASSERT_EQ(only.size(), frames.size());
  for (size_t k = 0; k < only.size(); ++k) {
    check_decision(only[k], seq.geometry, 30.0);
    EXPECT_EQ(only[k]["frame"].get<size_t>(), k);
  }
}

// ---- bad inputs ----------------------------------------------------------------------------------

struct BadCase {
  std::string name;
  std::vector<std::string> args;     // without --out
  std::vector<std::string> needles;  // each must be in the error line
};

// Runs every case twice, into a new --out directory and into an existing empty one: a non-zero
// exit, nothing on stdout, one "depthavoid: error:" line naming the problem, no file written.
void expect_failures(const TempDir& dir, const std::vector<BadCase>& cases) {
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.name);
    for (const bool existing : {false, true}) {
      const fs::path out =
          dir.path() / ("out_" + std::to_string(&c - cases.data()) + (existing ? "_existing" : "_new"));
      if (existing) fs::create_directories(out);
      std::vector<std::string> args = c.args;
      args.push_back("--out");
      args.push_back(out.string());
      const CliRun r = run_cli(args);
      EXPECT_NE(r.code, 0) << describe(r);
      EXPECT_EQ(r.out, "") << describe(r);
      const std::vector<std::string> lines = split_lines(r.err);
      ASSERT_EQ(lines.size(), 1u) << "stderr is not one line\n" << describe(r);
      EXPECT_EQ(lines[0].rfind("depthavoid: error: ", 0), 0u) << describe(r);
      for (const std::string& n : c.needles)
        EXPECT_NE(lines[0].find(n), std::string::npos) << "'" << n << "' missing\n" << describe(r);
      EXPECT_TRUE(!fs::exists(out) || fs::is_empty(out)) << "left behind in --out: " << out;
    }
  }
}

TEST(CliBadInput, Pair) {
  TempDir dir;
  const cv::Mat left = depthavoid::read_image(kMotorcycleLeft), right = depthavoid::read_image(kMotorcycleRight);
  cv::Mat shifted, small_left, small_right;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 6);
  cv::warpAffine(right, shifted, shift, right.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::resize(left, small_left, {370, 248}, 0, 0, cv::INTER_AREA);
  cv::resize(right, small_right, {370, 248}, 0, 0, cv::INTER_AREA);
  const std::string shifted_path = dir.file("shifted.png"), small_l = dir.file("small_left.png"),
                    small_r = dir.file("small_right.png"), garbage = dir.file("garbage.png"),
                    missing = dir.file("missing.png");
  write_image(shifted_path, shifted);
  write_image(small_l, small_left);
  write_image(small_r, small_right);
  write_text(garbage, "this is not a PNG file\n");
  const std::string calib_640 = dir.file("calib_640.yaml"), calib_unknown = dir.file("calib_unknown.txt"),
                    calib_missing = dir.file("no_calib.txt");
  depthavoid::write_geometry_yaml(calib_640, StereoGeometry::from_fov(640, 480, 1.0, 0.2));
  write_text(calib_unknown, "focal length: about 1000 px\n");
  auto config = [&](const std::string& name, const std::string& text) {
    const std::string path = dir.file(name);
    write_text(path, text);
    return path;
  };
  const std::string range = config("range.yaml", "%YAML:1.0\n---\ncorridor:\n  decision_distance_m: -1.0\n");
  const std::string nested = config("nested.yaml", "stages:\n  speck:\n    connectivity: 6\n");
  const std::string matcher = config("matcher.yaml", "matcher:\n  num_disparities: 17\n");
  const std::string unknown = config("unknown.yaml", "decision_distanse_m: 3.0\n");
  const std::string unknown_nested =
      config("unknown_nested.yaml", "%YAML:1.0\n---\nstages:\n  sky:\n    brightness: 3\n");
  const std::string old_key = config("old_key.yaml", "# the ungrouped layout\ncorridor_radius_m: 0.5\n");
  const std::string malformed = config("malformed.yaml", "corridor:\n  radius_m: [0.1, 0.2\n");
  const std::string kind = config("kind.yaml", "corridor:\n  decision_distance_m: three\n");
  const std::string not_map = config("list.yaml", "- 1\n- 2\n");
  const std::string config_missing = dir.file("no_config.yaml");

  const std::string L = kMotorcycleLeft, R = kMotorcycleRight, C = kMotorcycleCalib;
  expect_failures(
      dir,
      {
          {"missing left image", {"pair", missing, R, "--calib", C}, {missing, "no such file"}},
          {"missing right image", {"pair", L, missing, "--calib", C}, {missing, "no such file"}},
          {"unreadable image", {"pair", L, garbage, "--calib", C}, {garbage, "not a readable image"}},
          {"images of different sizes", {"pair", L, small_r, "--calib", C}, {"741x497", "370x248"}},
          {"unrectified pair", {"pair", L, shifted_path, "--calib", C}, {"not rectified"}},
          {"calibration for another size",
           {"pair", small_l, small_r, "--calib", C},
           {"calibration", "741x497", "370x248"}},
          {"calibration for another size (YAML)",
           {"pair", L, R, "--calib", calib_640},
           {"calibration", "640x480", "741x497"}},
          {"missing calibration", {"pair", L, R, "--calib", calib_missing}, {"calibration", calib_missing}},
          {"unknown calibration format", {"pair", L, R, "--calib", calib_unknown}, {"calibration", "no known format"}},
          {"config value out of range",
           {"pair", L, R, "--calib", C, "--config", range},
           {range, "decision_distance_m", "-1"}},
          {"nested config value out of range",
           {"pair", L, R, "--calib", C, "--config", nested},
           {"speck.connectivity", "4 or 8"}},
          {"matcher config value", {"pair", L, R, "--calib", C, "--config", matcher}, {"num_disparities", "16"}},
          {"unknown config key",
           {"pair", L, R, "--calib", C, "--config", unknown},
           {"unknown key 'decision_distanse_m'"}},
          {"unknown nested config key",
           {"pair", L, R, "--calib", C, "--config", unknown_nested},
           {"unknown key 'stages.sky.brightness'"}},
          {"config key of the ungrouped layout",
           {"pair", L, R, "--calib", C, "--config", old_key},
           {old_key, "line 2", "'corridor_radius_m' is now 'corridor.radius_m'"}},
          {"malformed config",
           {"pair", L, R, "--calib", C, "--config", malformed},
           {malformed, "not valid YAML", "line 2"}},
          {"config value of the wrong kind",
           {"pair", L, R, "--calib", C, "--config", kind},
           {"decision_distance_m", "number"}},
          {"config that is not a map", {"pair", L, R, "--calib", C, "--config", not_map}, {not_map, "map"}},
          {"missing config", {"pair", L, R, "--calib", C, "--config", config_missing}, {"config", config_missing}},
          {"bad velocity", {"pair", L, R, "--calib", C, "--velocity", "1,2"}, {"--velocity", "1,2"}},
          {"bad goal", {"pair", L, R, "--calib", C, "--goal", "1,x,3"}, {"--goal", "1,x,3"}},
      });

  // Skipping the check runs the unrectified pair anyway.
  const CliRun skipped =
      run_cli({"pair", L, shifted_path, "--calib", C, "--config", kMotorcycleConfig, "--skip-rectification-check"});
  EXPECT_EQ(skipped.code, 0) << describe(skipped);

  // --out names a file: an error, and the file is left as it was.
  const std::string file = dir.file("a_file");
  write_text(file, "keep me");
  const CliRun r = run_cli({"pair", L, R, "--calib", C, "--out", file});
  EXPECT_NE(r.code, 0) << describe(r);
  EXPECT_EQ(r.err.rfind("depthavoid: error: ", 0), 0u) << describe(r);
  EXPECT_NE(r.err.find("output directory"), std::string::npos) << describe(r);
  EXPECT_EQ(read_text(file), "keep me");
}

// A file of the output that cannot be put in place (here a directory of its name is in the way):
// none of the outputs, and no temporary, stays behind.
TEST(CliBadInput, UnwritableOutputLeavesNothing) {
  TempDir dir;
  const fs::path out = dir.path() / "out";
  fs::create_directories(out / "chain.png" / "occupied");
  const CliRun r = run_cli({"pair", kMotorcycleLeft, kMotorcycleRight, "--calib", kMotorcycleCalib, "--config",
                            kMotorcycleConfig, "--out", out.string()});
  EXPECT_NE(r.code, 0) << describe(r);
  const std::vector<std::string> lines = split_lines(r.err);
  ASSERT_EQ(lines.size(), 1u) << describe(r);
  EXPECT_EQ(lines[0].rfind("depthavoid: error: ", 0), 0u) << describe(r);
  EXPECT_NE(lines[0].find("chain.png"), std::string::npos) << describe(r);
  EXPECT_NE(lines[0].find("Is a directory"), std::string::npos) << describe(r);
  EXPECT_EQ(files_in(out), (std::set<std::string>{"chain.png", "chain.png/occupied"}));
}

TEST(CliBadInput, Depth) {
  TempDir dir;
  const StereoGeometry g = depthavoid::load_calibration(kMotorcycleCalib).geometry;
  const DepthImage flat(g.width, g.height, 16 * 20);
  const std::string good = dir.file("depth.dimg");
  save_depth_image(good, flat);
  const std::string truncated = dir.file("truncated.pfm");
  write_text(truncated, "Pf\n741 497\n-1.0\n\x01\x02\x03");
  const std::string unknown_ext = dir.file("depth.xyz");
  write_text(unknown_ext, "depth");
  const std::string small_left = dir.file("small_left.png");
  write_image(small_left, cv::Mat(248, 370, CV_8UC1, cv::Scalar(100)));
  const std::string calib_640 = dir.file("calib_640.yaml");
  depthavoid::write_geometry_yaml(calib_640, StereoGeometry::from_fov(640, 480, 1.0, 0.2));
  const std::string missing = dir.file("missing.pfm");
  const std::string C = kMotorcycleCalib;
  expect_failures(
      dir,
      {
          {"missing depth file", {"depth", missing, "--calib", C}, {missing}},
          {"truncated PFM", {"depth", truncated, "--calib", C}, {truncated}},
          {"unknown depth format", {"depth", unknown_ext, "--calib", C}, {unknown_ext}},
          {"left image of another size", {"depth", good, "--left", small_left, "--calib", C}, {"370x248", "741x497"}},
          {"missing left image", {"depth", good, "--left", dir.file("none.png"), "--calib", C}, {"none.png"}},
          {"calibration for another size",
           {"depth", good, "--calib", calib_640},
           {"calibration", "640x480", "741x497"}},
      });
}

TEST(CliBadInput, Sequence) {
  TempDir dir;
  const cv::Mat image(480, 640, CV_8UC1, cv::Scalar(90));
  const fs::path empty = dir.path() / "empty", no_frames = dir.path() / "no_frames",
                 unmatched = dir.path() / "unmatched";
  fs::create_directories(empty);
  fs::create_directories(no_frames / "left");
  fs::create_directories(no_frames / "right");
  fs::create_directories(unmatched / "left");
  fs::create_directories(unmatched / "right");
  write_image(unmatched / "left" / "0000.png", image);
  write_image(unmatched / "right" / "0001.png", image);
  const std::string calib_640 = dir.file("calib_640.yaml");
  depthavoid::write_geometry_yaml(calib_640, StereoGeometry::from_fov(640, 480, 1.0, 0.2));
  const std::string plain_file = dir.file("a_file");
  write_text(plain_file, "x");
  expect_failures(
      dir,
      {
          {"no such directory",
           {"sequence", dir.file("none"), "--calib", calib_640},
           {dir.file("none"), "not a directory"}},
          {"a file, not a directory", {"sequence", plain_file, "--calib", calib_640}, {plain_file, "not a directory"}},
          {"no image or depth folders", {"sequence", empty.string(), "--calib", calib_640}, {"left/", "depth/"}},
          {"no frames", {"sequence", no_frames.string(), "--calib", calib_640}, {"no frames"}},
          {"left image without its right one",
           {"sequence", unmatched.string(), "--calib", calib_640},
           {"0000.png", "right"}},
          {"calibration for another size",
           {"sequence", unmatched.string(), "--calib", kMotorcycleCalib},
           {"calibration", "741x497", "640x480"}},
      });
}

// A sequence whose third frame has another size fails there: the error ends the progress line,
// the frames before were printed, and --out holds nothing of the failed run.
TEST(CliBadInput, SequenceFailingMidway) {
  TempDir dir;
  const Sequence seq(dir, motorcycle_config());
  const fs::path root = dir.path() / "pairs";
  seq.write_pairs(root);
  cv::Mat smaller;
  cv::resize(seq.left[2], smaller, {600, 450});
  write_image(root / "left" / Sequence::name(2, "png"), smaller);
  cv::resize(seq.right[2], smaller, {600, 450});
  write_image(root / "right" / Sequence::name(2, "png"), smaller);
  const fs::path out = dir.path() / "out";
  const CliRun r =
      run_cli({"sequence", root.string(), "--calib", seq.calib, "--config", kMotorcycleConfig, "--out", out.string()});
  EXPECT_NE(r.code, 0) << describe(r);
  EXPECT_EQ(json_lines(r).size(), 2u) << describe(r);
  const std::vector<std::string> lines = split_lines(r.err);
  ASSERT_FALSE(lines.empty()) << describe(r);
  EXPECT_EQ(lines.back().rfind("depthavoid: error: ", 0), 0u) << "the error is not on a line of its own\n"
                                                              << describe(r);
  EXPECT_NE(lines.back().find("600x450"), std::string::npos) << describe(r);
  EXPECT_NE(lines.back().find("640x480"), std::string::npos) << describe(r);
  EXPECT_TRUE(!fs::exists(out) || fs::is_empty(out)) << "left behind in --out: " << out;
}

TEST(CliBadInput, UsageErrors) {
  // Errors of the command line itself (CLI11): non-zero, and the message names the option.
  const CliRun no_calib = run_cli({"pair", kMotorcycleLeft, kMotorcycleRight});
  EXPECT_NE(no_calib.code, 0) << describe(no_calib);
  EXPECT_NE(no_calib.err.find("--calib"), std::string::npos) << describe(no_calib);
  EXPECT_EQ(no_calib.out, "");
  const CliRun nothing = run_cli({});
  EXPECT_NE(nothing.code, 0) << describe(nothing);
  const CliRun unknown = run_cli({"fly", "--calib", kMotorcycleCalib});
  EXPECT_NE(unknown.code, 0) << describe(unknown);
  const CliRun fps = run_cli({"sequence", ".", "--calib", kMotorcycleCalib, "--fps", "-3"});
  EXPECT_NE(fps.code, 0) << describe(fps);
  EXPECT_NE(fps.err.find("--fps"), std::string::npos) << describe(fps);
}

}  // namespace
