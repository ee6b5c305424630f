// `depthavoid evaluate` (docs/evaluate.md): the corridor decisions of one stereo pair or depth image
// against ground-truth disparity, per corridor model: a table on stdout and, with --out, a JSON
// summary, a CSV of every ray and a picture per model.

#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "commands.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/evaluation.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/io/sequences.hpp"
#include "depthavoid/stereo/calibration.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "depthavoid/stereo/stereo_matcher.hpp"
#include "depthavoid/viz/evaluation_view.hpp"

namespace depthavoid {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct EvaluateOptions {
  std::string left, right, depth, ground_truth, calib, config, out;
  std::string model = "both";
  double tau_m = 0, radius_m = 0;                // m, when given
  bool tau_given = false, radius_given = false;  // else the config's
  int step_px = 16;
  bool skip_check = false;
};

std::vector<CorridorModel> parse_models(const std::string& text) {
  if (text == "safe") return {CorridorModel::kSafe};
  if (text == "paper") return {CorridorModel::kPaper};
  if (text == "both") return {CorridorModel::kSafe, CorridorModel::kPaper};
  detail::fail("--model '", text, "' is not safe, paper or both");
}

std::string extension_of(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// Ground-truth disparity (px, CV_32FC1): a PFM as it is (+inf, NaN, 0 and negative: none); a KITTI
// PNG or .dimg through the depth image reader (1/16 px steps; 0 and invalid: none).
cv::Mat read_ground_truth(const std::string& path) {
  if (!fs::is_regular_file(path)) detail::fail("cannot read the ground truth '", path, "': no such file");
  if (extension_of(path) == ".pfm") return read_pfm(path);
  return load_depth_image(path).to_disparity();
}

// The inputs as the avoider gets them: the frame, the geometry and the config (with the
// matcher's blind columns when the pair is matched here).
struct Inputs {
  Frame frame;
  StereoGeometry geometry;
  AvoiderConfig avoider;
  double matching_ms = 0;
};

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// The ground truth belongs to the rectified left image: a calibration that would rectify is refused.
void require_rectified(const Calibration& calib, const std::string& path) {
  if (calib.rectifier) {
    detail::fail("evaluate takes rectified images (the ground truth belongs to the rectified left image): '", path,
                 "' is the calibration of an unrectified rig");
  }
}

Inputs load_inputs(const EvaluateOptions& o) {
  FileConfig config;
  if (!o.config.empty()) read_config(o.config, config);
  Inputs in;
  in.avoider = config.avoider;
  if (!o.depth.empty()) {
    if (!o.right.empty()) detail::fail("give either --left and --right (a pair to match) or --depth, not both");
    const DepthImage depth = load_depth_image(o.depth);
    const Calibration calib = load_calibration(o.calib, depth.size());
    require_rectified(calib, o.calib);
    cv::Mat left =
        o.left.empty() ? cv::Mat(depth.height(), depth.width(), CV_8UC1, cv::Scalar(64)) : read_image(o.left);
    if (left.size() != depth.size()) {
      detail::fail("the left image is ", size_text(left.cols, left.rows), " but the depth image is ",
                   size_text(depth.width(), depth.height()));
    }
    in.frame.left = left;
    in.frame.depth = depth;
    in.geometry = calib.geometry;
    return in;
  }
  if (o.left.empty() || o.right.empty()) detail::fail("give --left and --right (a rectified pair) or --depth");
  const cv::Mat left = read_image(o.left), right = read_image(o.right);
  if (left.size() != right.size()) {
    detail::fail("the left image is ", size_text(left.cols, left.rows), " but the right image is ",
                 size_text(right.cols, right.rows));
  }
  const Calibration calib = load_calibration(o.calib, left.size());
  require_rectified(calib, o.calib);
  if (!o.skip_check) check_rectified_pair(left, right);
  StereoMatcher matcher(calib.geometry, config.matcher);
  const Clock::time_point t0 = Clock::now();
  in.frame.depth = matcher.compute(left, right);
  in.matching_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  in.frame.left = left;
  in.geometry = calib.geometry;
  in.avoider = with_matcher(config.avoider, matcher);
  return in;
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json causes_json(const std::array<int, kRayCauseCount>& causes) {
  json j = json::object();
  for (int c = 0; c < kRayCauseCount; ++c) {
    if (causes[static_cast<size_t>(c)] > 0) j[to_string(static_cast<RayCause>(c))] = causes[static_cast<size_t>(c)];
  }
  return j;
}

json counts_json(const CorridorCounts& c) {
  json j;
  j["rays"] = c.rays;
  j["truth_blocked"] = c.truth_blocked;
  j["truth_free_observable"] = c.truth_free_observable;
  j["library_free"] = c.library_free();
  for (int o = 0; o < kRayOutcomeCount; ++o) {
    j[to_string(static_cast<RayOutcome>(o))] = c.outcomes[static_cast<size_t>(o)];
  }
  j["recall"] = number_or_null(c.recall());
  j["missed_by_cause"] = causes_json(c.missed_by_cause);
  j["missed_unseen_near"] = c.missed_unseen_near;
  j["false_free_by_cause"] = causes_json(c.false_free_by_cause);
  return j;
}

json nullable(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json depth_json(const DepthQuality& q, bool with_sky) {
  json j = {{"ground_truth_pixels", q.ground_truth},
            {"valid", q.valid},
            {"bad", q.bad},
            {"density", nullable(q.density())},
            {"bad_rate", nullable(q.bad_rate())},
            {"bad_disparity_px", DepthQuality::kBadDisparityPx}};
  if (with_sky) {
    j["sky_pixels"] = q.sky;
    j["sky_on_ground_truth"] = q.sky_on_ground_truth;
    j["false_sky"] = q.false_sky;
    j["false_sky_disparity_px"] = DepthQuality::kFalseSkyDisparityPx;
  }
  return j;
}

json summary_json(const EvaluateOptions& o, const Inputs& in, const PairEvaluation& e) {
  json j;
  j["inputs"] = {{"left", o.left},   {"right", o.right},  {"depth", o.depth}, {"ground_truth", o.ground_truth},
                 {"calib", o.calib}, {"config", o.config}};
  j["image"] = {{"width", e.width}, {"height", e.height}};
  j["ray_step_px"] = e.ray_step_px;
  j["min_measured_fraction"] = e.min_measured_fraction;
  j["corridor"] = {{"radius_m", e.rule.radius_m},
                   {"decision_distance_m", e.rule.decision_distance_m},
                   {"near_distance_m", e.rule.near_distance_m},
                   {"max_unseen_fraction", e.rule.max_unseen_fraction}};
  j["ground_truth"] = {
      {"pixels", e.ground_truth_pixels},
      {"fraction", static_cast<double>(e.ground_truth_pixels) / (static_cast<double>(e.width) * e.height)}};
  j["blind_columns"] = {{"left", e.blind_left_columns}, {"right", e.blind_right_columns}};
  j["raw_depth"] = depth_json(e.raw_depth, false);
  j["matching_ms"] = in.matching_ms;
  j["models"] = json::array();
  for (const ModelEvaluation& m : e.models) {
    json mj = counts_json(m.counts);
    mj["model"] = to_string(m.model);
    mj["specks_removed"] = m.specks_removed;
    mj["sky_pixels"] = m.sky_pixels;
    mj["cleaned_depth"] = depth_json(m.cleaned_depth, true);
    j["models"].push_back(mj);
  }
  return j;
}

std::string csv_number(double v) {
  if (!std::isfinite(v)) return v > 0 ? "inf" : "nan";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

void write_csv(std::ostream& out, const PairEvaluation& e) {
  out << "x_px,y_px,gt_blocked,gt_obstacle_m,gt_obstacle_x_px,gt_obstacle_y_px,gt_leaves_image,gt_measured_fraction,"
         "gt_observable";
  for (const ModelEvaluation& m : e.models) {
    const std::string p = to_string(m.model);
    out << "," << p << "_free," << p << "_outcome," << p << "_cause," << p << "_unseen_slice," << p << "_obstacle_m,"
        << p << "_seen," << p << "_unseen_fraction," << p << "_radius_m," << p << "_tau_m";
  }
  out << "\n";
  for (size_t i = 0; i < e.rays.size(); ++i) {
    const EvaluatedRay& r = e.rays[i];
    out << r.x_px << "," << r.y_px << "," << r.truth.blocked << "," << csv_number(r.truth.obstacle_distance_m) << ","
        << r.truth.obstacle_x_px << "," << r.truth.obstacle_y_px << "," << r.truth.leaves_image << ","
        << csv_number(r.truth.measured_fraction) << "," << r.truth.observable;
    for (const ModelEvaluation& m : e.models) {
      const LibraryCorridor& l = m.rays[i];
      out << "," << l.free << "," << to_string(l.outcome) << "," << to_string(l.cause) << "," << l.unseen_slice << ","
          << csv_number(l.obstacle_distance_m) << "," << l.seen << "," << csv_number(l.unseen_fraction) << ","
          << csv_number(l.radius_m) << "," << csv_number(l.decision_distance_m);
    }
    out << "\n";
  }
}

void print_table(const PairEvaluation& e) {
  const CorridorCounts& c = e.models.front().counts;
  std::printf("%s, %d rays every %d px; r %.2f m, tau %.2f m, z_near %.2f m; ground truth on %.0f%% of the pixels\n",
              size_text(e.width, e.height).c_str(), c.rays, e.ray_step_px, e.rule.radius_m, e.rule.decision_distance_m,
              e.rule.near_distance_m, 100.0 * e.ground_truth_pixels / (static_cast<double>(e.width) * e.height));
  std::printf("ground truth: %d blocked, %d free and observable, %d cannot tell\n", c.truth_blocked,
              c.truth_free_observable, c.rays - c.truth_blocked - c.truth_free_observable);
  std::printf("%-6s %8s %8s %10s %9s %8s %8s %8s\n", "model", "lib_free", "free", "false_free", "unjudged", "missed",
              "blocked", "recall");
  for (const ModelEvaluation& m : e.models) {
    const CorridorCounts& k = m.counts;
    const std::string recall = std::isfinite(k.recall()) ? csv_number(std::round(k.recall() * 1000) / 1000) : "n/a";
    std::printf("%-6s %8d %8d %10d %9d %8d %8d %8s\n", to_string(m.model), k.library_free(), k.count(RayOutcome::kFree),
                k.false_free(), k.count(RayOutcome::kFreeUnjudged), k.count(RayOutcome::kMissed),
                k.count(RayOutcome::kBlocked), recall.c_str());
  }
  auto percent = [](double v) { return std::isfinite(v) ? csv_number(std::round(v * 1000) / 10) + "%" : "n/a"; };
  std::printf("raw depth: density %s, bad (> %.0f px) %s of the ground truth\n", percent(e.raw_depth.density()).c_str(),
              DepthQuality::kBadDisparityPx, percent(e.raw_depth.bad_rate()).c_str());
  {
    const DepthQuality& q = e.models.front().cleaned_depth;
    std::printf("cleaned depth: density %s, bad %s; sky %ld px, %ld on ground truth, false sky (> %.0f px) %ld\n",
                percent(q.density()).c_str(), percent(q.bad_rate()).c_str(), q.sky, q.sky_on_ground_truth,
                DepthQuality::kFalseSkyDisparityPx, q.false_sky);
  }
  for (const ModelEvaluation& m : e.models) {
    const CorridorCounts& k = m.counts;
    if (k.count(RayOutcome::kMissed) > 0) {
      std::printf("%s missed by cause:", to_string(m.model));
      for (int i = 0; i < kRayCauseCount; ++i) {
        if (k.missed_by_cause[static_cast<size_t>(i)] > 0) {
          std::printf(" %s %d", to_string(static_cast<RayCause>(i)), k.missed_by_cause[static_cast<size_t>(i)]);
        }
      }
      if (m.model == CorridorModel::kSafe) std::printf(" (unseen at z_near: %d)", k.missed_unseen_near);
      std::printf("\n");
    }
    if (k.false_free() > 0) {
      std::printf("%s false free by cause:", to_string(m.model));
      for (int i = 0; i < kRayCauseCount; ++i) {
        if (k.false_free_by_cause[static_cast<size_t>(i)] > 0) {
          std::printf(" %s %d", to_string(static_cast<RayCause>(i)), k.false_free_by_cause[static_cast<size_t>(i)]);
        }
      }
      std::printf("\n");
    }
  }
  std::fflush(stdout);
}

// Writes every file under a temporary name first and renames them together at the end: a failure
// leaves no partial output.
void write_outputs(const EvaluateOptions& o, const Inputs& in, const PairEvaluation& e) {
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec || !fs::is_directory(o.out)) detail::fail("cannot create output directory '", o.out, "'");
  std::vector<std::pair<fs::path, fs::path>> files;  // (temporary, final)
  struct Cleanup {
    std::vector<std::pair<fs::path, fs::path>>& files;
    bool done = false;
    ~Cleanup() {
      std::error_code e;
      if (!done) {
        for (const auto& f : files) fs::remove(f.first, e);
      }
    }
  } cleanup{files};
  auto add = [&](const std::string& name) {
    const fs::path final_path = fs::path(o.out) / name;
    files.emplace_back(fs::path(final_path.string() + ".partial" + final_path.extension().string()), final_path);
    return files.back().first.string();
  };
  auto write_text = [&](const std::string& name, auto&& write) {
    const std::string p = add(name);
    std::ofstream out(p);
    write(out);
    out.close();
    if (!out) detail::fail("writing '", (fs::path(o.out) / name).string(), "' failed");
  };
  write_text("evaluation.json", [&](std::ostream& out) { out << summary_json(o, in, e).dump(2) << "\n"; });
  write_text("rays.csv", [&](std::ostream& out) { write_csv(out, e); });
  for (size_t i = 0; i < e.models.size(); ++i) {
    const std::string name = std::string("evaluation_") + to_string(e.models[i].model) + ".png";
    const std::string p = add(name);
    if (!cv::imwrite(p, render_evaluation(in.frame.left, e, i))) {
      detail::fail("writing '", (fs::path(o.out) / name).string(), "' failed");
    }
  }
  for (size_t i = 0; i < files.size(); ++i) {
    fs::rename(files[i].first, files[i].second, ec);
    if (ec) {
      const std::string message = "cannot write '" + files[i].second.string() + "': " + ec.message();
      for (size_t k = 0; k < i; ++k) fs::remove(files[k].second, ec);  // none of the set stays
      throw Error(message);
    }
  }
  cleanup.done = true;
}

// evaluate_corridors with a progress line on stderr once it has taken a second.
PairEvaluation evaluate_with_progress(const Inputs& in, const cv::Mat& truth, const EvaluationConfig& evaluation) {
  const Clock::time_point start = Clock::now();
  struct ProgressLine {
    bool shown = false;
    double next_s = 0;  // s: the next update
    ~ProgressLine() {
      if (shown) std::fprintf(stderr, "\n");  // also when the evaluation fails: the error gets its own line
    }
  } line;
  return evaluate_corridors(in.geometry, in.avoider, in.frame, truth, evaluation, [&](long done, long total) {
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (seconds < 1.0 || (seconds < line.next_s && done < total)) return;
    line.shown = true;
    line.next_s = seconds + 0.2;
    std::fprintf(stderr, "\revaluate: %3.0f%% of %ld corridor tests, %.1f s",
                 100.0 * static_cast<double>(done) / static_cast<double>(total), total, seconds);
    std::fflush(stderr);
  });
}

int run(const EvaluateOptions& o) {
  EvaluationConfig evaluation;
  evaluation.models = parse_models(o.model);
  evaluation.ray_step_px = o.step_px;
  if (o.tau_given) evaluation.decision_distance_m = o.tau_m;
  if (o.radius_given) evaluation.radius_m = o.radius_m;
  evaluation.validate();  // before the files are read: a bad option is reported first
  const Inputs in = load_inputs(o);
  const cv::Mat truth = read_ground_truth(o.ground_truth);
  if (truth.cols != in.geometry.width || truth.rows != in.geometry.height) {
    detail::fail("the ground truth '", o.ground_truth, "' is ", size_text(truth.cols, truth.rows), " but the image is ",
                 size_text(in.geometry.width, in.geometry.height));
  }
  const PairEvaluation e = evaluate_with_progress(in, truth, evaluation);
  if (!o.out.empty()) write_outputs(o, in, e);
  print_table(e);
  return 0;
}

}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto o = std::make_shared<EvaluateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate", "the corridor decisions of a stereo pair or depth image against ground-truth disparity");
  cmd->add_option("--left", o->left, "rectified left image (with --right: the pair to match; with --depth: optional)");
  cmd->add_option("--right", o->right, "rectified right image");
  cmd->add_option("--depth", o->depth, "a depth image instead of a pair (.pfm, .png KITTI, .dimg)");
  cmd->add_option("--gt", o->ground_truth, "ground-truth disparity of the left image: .pfm (px) or .png (KITTI)")
      ->required();
  cmd->add_option("--calib", o->calib, "calibration of the rectified pair: Middlebury calib.txt or depthavoid YAML")
      ->required();
  cmd->add_option("--config", o->config, "YAML config (see `depthavoid config`)");
  CLI::Option* tau = cmd->add_option("--tau", o->tau_m, "m: the decision distance, in place of the config's");
  CLI::Option* radius = cmd->add_option("--radius", o->radius_m, "m: the corridor radius, in place of the config's");
  cmd->add_option("--step", o->step_px, "px between the ray pixels of the grid")->capture_default_str();
  cmd->add_option("--model", o->model, "corridor model: safe | paper | both")->capture_default_str();
  cmd->add_option("--out", o->out, "directory for evaluation.json, rays.csv and evaluation_MODEL.png");
  cmd->add_flag("--skip-rectification-check", o->skip_check, "do not check that the pair is rectified");
  cmd->callback([o, tau, radius]() {
    o->tau_given = tau->count() > 0;
    o->radius_given = radius->count() > 0;
    int code = 2;
    try {
      code = run(*o);
    } catch (const std::exception& e) {
      std::string message = e.what();
      if (message.rfind("depthavoid: ", 0) == 0) message = message.substr(12);
      for (char& ch : message) {
        if (ch == '\n' || ch == '\r') ch = ' ';  // one line on stderr
      }
      std::fprintf(stderr, "depthavoid: error: %s\n", message.c_str());
      code = 2;
    }
    // A RuntimeError ends CLI11's parse silently with this exit code (main returns it).
    throw CLI::RuntimeError(code);
  });
}

}  // namespace depthavoid
