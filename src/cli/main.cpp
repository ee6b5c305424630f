// The `depthavoid` command (docs/usage.md): one decision from a stereo pair or a depth file, a
// sequence with tracking, the default config, and (when built) the closed-loop simulator.
// JSON on stdout, progress and errors on stderr. Built on the library's public API only.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/depthavoid.hpp"
#include "depthavoid/stereo/calibration.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
#include "depthavoid/viz/visualize.hpp"

#include "commands.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace depthavoid;

namespace {

using Clock = std::chrono::steady_clock;

// The library's decision JSON (io/decision_json.hpp) as an object the subcommands can add to.
json decision_json(const Decision& d, double matching_us) { return json::parse(decision_to_json(d, matching_us)); }

Eigen::Vector3d parse_vector(const std::string& text, const char* what) {
  std::vector<double> v;
  std::string token;
  std::istringstream in(text);
  while (std::getline(in, token, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(token, &used));
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::exception&) {
      throw Error(std::string(what) + " '" + text + "' is not three comma-separated numbers");
    }
  }
  if (v.size() != 3) throw Error(std::string(what) + " '" + text + "' is not three comma-separated numbers");
  Eigen::Vector3d out(v[0], v[1], v[2]);
  if (!out.allFinite()) throw Error(std::string(what) + " '" + text + "' must be finite");
  return out;
}

constexpr const char* kSingleOut = "directory for decision.json, depth_raw.pfm, depth_filtered.pfm, chain.png";

// Options shared by the subcommands that decide.
struct Common {
  std::string calib, config, out, velocity, goal;
  std::string calib_unit = "m";
  double goal_distance = 0;  // m; 0: not given
  LengthUnit unit() const { return length_unit_from_string(calib_unit, "--calib-unit"); }
};

void add_common(CLI::App* app, Common& c, const char* out_help) {
  app->add_option("--calib", c.calib, "calibration: Middlebury calib.txt, OpenCV stereo YAML/XML, or depthavoid YAML")
      ->required();
  app->add_option("--calib-unit", c.calib_unit, "unit of an OpenCV stereo calibration's T: m (default) or mm");
  app->add_option("--config", c.config, "YAML config (see `depthavoid config`)");
  app->add_option("--out", c.out, out_help);
  app->add_option("--velocity", c.velocity, "velocity in the camera frame, m/s: X,Y,Z (default: optical axis)");
  app->add_option("--goal", c.goal, "goal direction in the camera frame: X,Y,Z (optional)");
  app->add_option("--goal-distance", c.goal_distance, "m from the camera to the goal (optional, needs --goal)")
      ->check(CLI::PositiveNumber);
}

FileConfig load_config(const Common& c) {
  FileConfig config;
  if (!c.config.empty()) read_config(c.config, config);
  return config;
}

Frame make_frame(const cv::Mat& left, const DepthImage& depth, const Common& c, double t) {
  Frame f;
  f.left = left;
  f.depth = depth;
  f.timestamp_s = t;
  if (!c.velocity.empty()) f.v_cam = parse_vector(c.velocity, "--velocity");
  if (!c.goal.empty()) f.goal_direction_cam = parse_vector(c.goal, "--goal");
  if (c.goal_distance > 0) {
    if (!f.goal_direction_cam) throw Error("--goal-distance needs --goal (the goal's direction)");
    f.goal_distance_m = c.goal_distance;
  }
  return f;
}

void prepare_out_dir(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw Error("cannot create output directory '" + dir + "'");
}

// Files written under temporary names, then put in place together by commit(): a failure leaves
// none of them, and no temporary, behind.
class OutputFiles {
 public:
  OutputFiles() = default;
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;
  ~OutputFiles() {
    std::error_code ec;
    for (const auto& [path, tmp] : pending_) fs::remove(tmp, ec);
  }
  template <typename WriteFn>
  void add(const fs::path& path, WriteFn&& write) {
    write(add(path).string());
  }
  // Registers `path` and returns the temporary it is to be written to (by the caller, e.g. a
  // stream written frame by frame).
  fs::path add(const fs::path& path) {
    pending_.emplace_back(path, path.string() + ".partial" + path.extension().string());
    return pending_.back().second;
  }
  void commit() {
    for (size_t i = 0; i < pending_.size(); ++i) {
      std::error_code ec;
      fs::rename(pending_[i].second, pending_[i].first, ec);
      if (ec) {
        const std::string message = "cannot write '" + pending_[i].first.string() + "': " + ec.message();
        for (size_t k = 0; k < i; ++k) fs::remove(pending_[k].first, ec);
        throw Error(message);
      }
    }
    pending_.clear();
  }

 private:
  std::vector<std::pair<fs::path, fs::path>> pending_;  // (path, temporary)
};

void write_outputs(const std::string& dir, const json& decision, const cv::Mat& left, const DepthImage& raw,
                   const ObstacleAvoider& avoider, const Decision& d, const std::string& chain_name = "chain.png") {
  if (dir.empty()) return;
  const cv::Mat chain = render_chain(left, raw, avoider, d);
  const fs::path root(dir);
  OutputFiles files;
  files.add(root / "decision.json", [&](const std::string& p) {
    std::ofstream out(p);
    out << decision.dump(2) << "\n";
    if (!out) throw Error("writing '" + p + "' failed");
  });
  files.add(root / "depth_raw.pfm", [&](const std::string& p) { write_pfm(p, raw.to_disparity()); });
  files.add(root / "depth_filtered.pfm",
            [&](const std::string& p) { write_pfm(p, avoider.filtered_depth().to_disparity()); });
  files.add(root / chain_name, [&](const std::string& p) {
    if (!cv::imwrite(p, chain)) throw Error("writing '" + p + "' failed");
  });
  files.commit();
}

// ---- subcommands -------------------------------------------------------------------------------

int run_pair(const std::string& left_path, const std::string& right_path, const Common& c, bool skip_check) {
  const FileConfig config = load_config(c);
  cv::Mat left = read_image(left_path), right = read_image(right_path);
  if (left.size() != right.size()) {
    throw Error("the left image is " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                " but the right image is " + std::to_string(right.cols) + "x" + std::to_string(right.rows));
  }
  const Calibration calib = load_calibration(c.calib, left.size(), c.unit());
  if (calib.rectifier) {
    cv::Mat l, r;
    calib.rectifier->rectify(left, right, l, r);
    left = l;
    right = r;
  }
  if (!skip_check) check_rectified_pair(left, right);
  StereoMatcher matcher(calib.geometry, config.matcher);
  const Clock::time_point t0 = Clock::now();
  const DepthImage depth = matcher.compute(left, right);
  const double matching_us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  ObstacleAvoider avoider(calib.geometry, with_matcher(config.avoider, matcher));
  const Frame frame = make_frame(left, depth, c, 0.0);
  const Decision d = avoider.process(frame);
  const json j = decision_json(d, matching_us);
  prepare_out_dir(c.out);
  write_outputs(c.out, j, left, depth, avoider, d);
  std::cout << j.dump() << std::endl;
  return 0;
}

int run_depth(const std::string& depth_path, const std::string& left_path, const Common& c) {
  const FileConfig config = load_config(c);
  const DepthImage depth = load_depth_image(depth_path);
  const Calibration calib = load_calibration(c.calib, depth.size(), c.unit());
  cv::Mat left =
      left_path.empty() ? cv::Mat(depth.height(), depth.width(), CV_8UC1, cv::Scalar(64)) : read_image(left_path);
  if (left.size() != depth.size()) {
    throw Error("the left image is " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                " but the depth image is " + std::to_string(depth.width()) + "x" + std::to_string(depth.height()));
  }
  ObstacleAvoider avoider(calib.geometry, config.avoider);
  const Decision d = avoider.process(make_frame(left, depth, c, 0.0));
  const json j = decision_json(d, 0.0);
  prepare_out_dir(c.out);
  write_outputs(c.out, j, left, depth, avoider, d);
  std::cout << j.dump() << std::endl;
  return 0;
}

int run_sequence(const std::string& dir, const Common& c, double fps) {
  const FileConfig config = load_config(c);
  const fs::path root(dir);
  if (!fs::is_directory(root)) throw Error("'" + dir + "' is not a directory");
  const bool pairs = fs::is_directory(root / "left") && fs::is_directory(root / "right");
  if (!pairs && !fs::is_directory(root / "depth")) {
    throw Error("'" + dir + "' has neither left/ and right/ image folders nor a depth/ folder");
  }
  // The calibration must match the first frame's size.
  std::unique_ptr<StereoCamera> camera;
  cv::Size size;
  {
    fs::path first;
    for (const auto& e : fs::directory_iterator(pairs ? root / "left" : root / "depth")) {
      if (e.is_regular_file() && (first.empty() || e.path() < first)) first = e.path();
    }
    if (first.empty()) throw Error("'" + dir + "' holds no frames");
    size = pairs ? read_image(first.string()).size() : load_depth_image(first.string()).size();
  }
  const Calibration calib = load_calibration(c.calib, size, c.unit());
  if (pairs) {
    camera = std::make_unique<ImagePairSequence>(dir, calib.geometry, config.matcher, fps, calib.rectifier);
  } else {
    camera = std::make_unique<DepthFileSequence>(dir, calib.geometry, fps);
  }
  const size_t total = pairs ? static_cast<ImagePairSequence*>(camera.get())->size()
                             : static_cast<DepthFileSequence*>(camera.get())->size();
  // Pairs are matched by the sequence's own StereoMatcher, whose blind columns are these.
  ObstacleAvoider avoider(
      calib.geometry,
      pairs ? with_matcher(config.avoider, StereoMatcher(calib.geometry, config.matcher)) : config.avoider);
  prepare_out_dir(c.out);
  // --out gets decisions.jsonl and the pictures under temporary names, put in place together at
  // the end: a failure (or a kill) leaves no decisions.jsonl or chain_NNNN.png of a partial run.
  OutputFiles files;
  std::ofstream lines;
  size_t n = 0;
  // When a frame fails: ends the progress line (the error gets a line of its own).
  struct ProgressLine {
    const size_t& frames;
    bool done = false;
    ~ProgressLine() {
      if (!done && frames > 0) std::fprintf(stderr, "\n");
    }
  } progress{n};
  fs::path lines_path;
  if (!c.out.empty()) {
    lines_path = files.add(fs::path(c.out) / "decisions.jsonl");
    lines.open(lines_path.string());
    if (!lines) throw Error("cannot write '" + (fs::path(c.out) / "decisions.jsonl").string() + "'");
  }
  StereoFrame sf;
  const Clock::time_point start = Clock::now();
  while (true) {
    const Clock::time_point t0 = Clock::now();
    if (!camera->next(sf)) break;
    const double matching_us = pairs ? std::chrono::duration<double, std::micro>(Clock::now() - t0).count() : 0.0;
    const Decision d = avoider.process(make_frame(sf.left, sf.depth, c, sf.timestamp_s));
    json j = decision_json(d, matching_us);
    j["frame"] = n;
    j["timestamp_s"] = sf.timestamp_s;
    std::cout << j.dump() << std::endl;
    if (lines.is_open()) {
      lines << j.dump() << "\n";
      char name[32];
      std::snprintf(name, sizeof name, "chain_%04zu.png", n);
      const cv::Mat chain = render_chain(sf.left, sf.depth, avoider, d);
      files.add(fs::path(c.out) / name, [&](const std::string& p) {
        if (!cv::imwrite(p, chain)) throw Error(std::string("writing ") + name + " failed");
      });
    }
    ++n;
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    std::fprintf(stderr, "\rframe %zu/%zu, %.1f frames/s", n, total,
                 seconds > 0 ? static_cast<double>(n) / seconds : 0.0);
    std::fflush(stderr);
  }
  if (lines.is_open()) {
    lines.close();
    if (!lines) throw Error("writing '" + (fs::path(c.out) / "decisions.jsonl").string() + "' failed");
  }
  files.commit();
  progress.done = true;
  std::fprintf(stderr, "\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"depthavoid: obstacle avoidance from stereo depth images (flight corridors in a disparity pyramid)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(kVersion));

  Common pair_opts, depth_opts, seq_opts;
  std::string left, right, depth_file, depth_left, seq_dir;
  bool skip_check = false;
  double fps = 10.0;

  CLI::App* pair = app.add_subcommand("pair", "one decision from a rectified stereo pair");
  pair->add_option("LEFT", left, "left image")->required();
  pair->add_option("RIGHT", right, "right image")->required();
  pair->add_flag("--skip-rectification-check", skip_check, "do not check that the pair is rectified");
  add_common(pair, pair_opts, kSingleOut);

  CLI::App* depth = app.add_subcommand("depth", "one decision from a depth file (.pfm, .png KITTI, .dimg)");
  depth->add_option("DEPTH_FILE", depth_file, "depth file")->required();
  depth->add_option("--left", depth_left, "left image (for sky detection and the picture)");
  add_common(depth, depth_opts, kSingleOut);

  CLI::App* sequence = app.add_subcommand("sequence", "a sequence: DIR/left+DIR/right pairs or DIR/depth files");
  sequence->add_option("DIR", seq_dir, "sequence directory")->required();
  sequence->add_option("--fps", fps, "frame rate for timestamps (frames/s)")->check(CLI::PositiveNumber);
  add_common(sequence, seq_opts, "directory for decisions.jsonl and chain_NNNN.png (one per frame)");

  CLI::App* config = app.add_subcommand("config", "print the default configuration as YAML");
  add_simulate_command(app);
  add_evaluate_command(app);

  CLI11_PARSE(app, argc, argv);
  try {
    if (*pair) return run_pair(left, right, pair_opts, skip_check);
    if (*depth) return run_depth(depth_file, depth_left, depth_opts);
    if (*sequence) return run_sequence(seq_dir, seq_opts, fps);
    if (*config) {
      std::cout << config_to_yaml(FileConfig{});
      return 0;
    }
  } catch (const std::exception& e) {
    std::string message = e.what();
    if (message.rfind("depthavoid: ", 0) == 0) message = message.substr(12);
    for (char& ch : message) {
      if (ch == '\n' || ch == '\r') ch = ' ';  // one line on stderr, whatever the exception
    }
    std::fprintf(stderr, "depthavoid: error: %s\n", message.c_str());
    return 2;
  } catch (...) {
    std::fprintf(stderr, "depthavoid: error: an unknown exception\n");
    return 2;
  }
  return 1;
}
