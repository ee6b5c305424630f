// `depthavoid simulate` (docs/simulation.md): closed-loop flights in the simulator (paper §5). One flight
// (or one per resolution × depth source) with the straight reference, a top view like Fig. 13 and
// a JSON summary; or a batch over N seeds with a progress line and a table.

#include "commands.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "depthavoid/core/error.hpp"
#include "depthavoid/sim/flight.hpp"
#include "depthavoid/sim/plot.hpp"
#include "depthavoid/sim/scene.hpp"
#include "depthavoid/stereo/file_config.hpp"

namespace depthavoid {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct SimulateOptions {
  std::string scenario = "tree";
  std::string resolution = "320x240";
  std::string depth = "ideal";
  std::uint64_t seed = 1;
  std::string config;
  std::string out;
  int batch = 0;
  double rate_hz = 10.0;
  double max_time_s = 80.0;
  double goal_distance_m = 0.0;   // 0: the scenario's own (120 m)
  std::string yaw = "velocity";   // velocity | target
  bool attitude = false;          // the body tilts with its acceleration; the avoider gets gravity
  bool no_goal_distance = false;  // give the avoider the goal's direction only (the earlier defaults)
  double camera_pitch_deg = 0.0;  // the camera mounted pitched up (negative: down) on the body
};

// ---- parsing -----------------------------------------------------------------------------------

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string token;
  std::istringstream in(text);
  while (std::getline(in, token, sep)) parts.push_back(token);
  if (!text.empty() && text.back() == sep) parts.emplace_back();
  return parts;
}

struct Resolution {
  int width = 0, height = 0;
  std::string text() const { return std::to_string(width) + "x" + std::to_string(height); }
};

std::vector<Resolution> parse_resolutions(const std::string& text) {
  std::vector<Resolution> out;
  for (const std::string& item : split(text, ',')) {
    Resolution r;
    int used = 0;
    char x = 0;
    if (std::sscanf(item.c_str(), "%d%c%d%n", &r.width, &x, &r.height, &used) != 3 || (x != 'x' && x != 'X') ||
        used != static_cast<int>(item.size())) {
      detail::fail("--resolution '", item, "' is not WIDTHxHEIGHT (e.g. 320x240)");
    }
    if (r.width < 32 || r.height < 24 || r.width > 4096 || r.height > 4096) {
      detail::fail("--resolution ", item, " is out of range [32x24, 4096x4096]");
    }
    out.push_back(r);
  }
  if (out.empty()) detail::fail("--resolution is empty");
  return out;
}

std::vector<sim::DepthSource> parse_depths(const std::string& text) {
  std::vector<sim::DepthSource> out;
  for (const std::string& item : split(text, ',')) {
    if (item == "ideal") {
      out.push_back(sim::DepthSource::kIdeal);
    } else if (item == "sgbm") {
      out.push_back(sim::DepthSource::kStereoSGBM);
    } else if (item == "bm") {
      out.push_back(sim::DepthSource::kStereoBM);
    } else {
      detail::fail("--depth '", item, "' is not ideal, sgbm or bm");
    }
  }
  if (out.empty()) detail::fail("--depth is empty");
  return out;
}

// ---- scenarios ---------------------------------------------------------------------------------

struct Scenario {
  std::string name;
  sim::Scene scene;
  Eigen::Vector3d start{0.0, 0.0, 5.0};
  Eigen::Vector3d goal{120.0, 0.0, 5.0};
  bool seeded = false;
};

bool is_scene_file(const std::string& s) {
  auto ends = [&](const char* suffix) {
    const std::string x(suffix);
    return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0;
  };
  return ends(".yaml") || ends(".yml");
}

// The scenarios (docs/simulation.md): start (0, 0, 5), goal (D, 0, 5), D = 120 m by default.
Scenario make_scenario(const std::string& name, std::uint64_t seed, double goal_distance_m) {
  Scenario sc;
  sc.name = name;
  const double d = goal_distance_m > 0 ? goal_distance_m : 120.0;
  sc.goal = {d, 0.0, 5.0};
  if (name == "tree") {
    sc.scene = sim::paper_tree_scene();
  } else if (name == "forest") {
    if (d < 25.0) detail::fail("--goal-distance ", d, " m is too short for the forest (at least 25 m)");
    sc.scene = sim::goal_forest(seed, d);
    sc.seeded = true;
  } else if (name == "poles") {
    sc.scene = sim::pole_field(seed);
    sc.seeded = true;
  } else if (name == "wall") {
    sc.scene = sim::wall_with_gap();
  } else if (name == "deadend") {
    sc.scene = sim::dead_end();
  } else if (is_scene_file(name)) {
    sc.scene = sim::load_scene(name);
    sc.name = fs::path(name).stem().string();
    if (sc.scene.start) sc.start = *sc.scene.start;
    if (sc.scene.goal) sc.goal = *sc.scene.goal;
    if (goal_distance_m > 0) sc.goal = sc.start + Eigen::Vector3d(goal_distance_m, 0.0, 0.0);
  } else {
    detail::fail("--scenario '", name, "' is not tree, forest, poles, wall, deadend or a .yaml scene file");
  }
  return sc;
}

// ---- statistics and JSON -----------------------------------------------------------------------

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json stats_json(const std::vector<double>& v) {
  if (v.empty()) return nullptr;
  double sum = 0;
  for (double x : v) sum += x;
  return {{"median", quantile(v, 0.5)},
          {"mean", sum / static_cast<double>(v.size())},
          {"p95", quantile(v, 0.95)},
          {"max", *std::max_element(v.begin(), v.end())}};
}

constexpr DecisionSource kSources[] = {DecisionSource::kGoal, DecisionSource::kVelocity, DecisionSource::kTracked,
                                       DecisionSource::kRing, DecisionSource::kQuadtree, DecisionSource::kHover};

std::vector<double> process_times(const sim::FlightResult& r) {
  std::vector<double> v;
  for (const sim::FlightSample& s : r.samples) v.push_back(s.process_us);
  return v;
}

std::vector<double> matching_times(const sim::FlightResult& r, sim::DepthSource source) {
  std::vector<double> v;
  if (source == sim::DepthSource::kIdeal) return v;
  for (const sim::FlightSample& s : r.samples) v.push_back(s.matching_us);
  return v;
}

// Path length (plus the few metres left to the goal when the flight ended inside the goal radius)
// over the straight line, minus 1.
double path_overhead(const sim::FlightResult& r) {
  return r.straight_line_m > 0 ? (r.path_length_m + r.final_goal_distance_m) / r.straight_line_m - 1.0 : std::nan("");
}

json flight_json(const sim::FlightResult& r, const Scenario& sc, const Resolution& res, sim::DepthSource source,
                 const sim::FlightConfig& fc, std::uint64_t seed, double wall_s, bool frames) {
  json j;
  j["scenario"] = sc.name;
  if (sc.seeded) j["seed"] = seed;
  j["resolution"] = res.text();
  j["depth"] = sim::to_string(source);
  j["camera_rate_hz"] = fc.camera_rate_hz;
  j["start"] = vec(fc.start);
  j["goal"] = vec(fc.goal);
  j["collided"] = r.collided;
  j["collision_time_s"] = r.collided ? json(r.collision_time_s) : json(nullptr);
  j["collision_position"] = r.collided ? vec(r.collision_position) : json(nullptr);
  j["reached_goal"] = r.reached_goal;
  j["min_clearance_m"] = number_or_null(r.min_clearance_m);
  j["vehicle_radius_m"] = fc.vehicle.radius_m;
  j["corridor_radius_m"] = fc.avoider.corridor.radius_m;
  j["path_length_m"] = r.path_length_m;
  j["straight_line_m"] = r.straight_line_m;
  j["path_overhead"] = number_or_null(path_overhead(r));
  j["time_s"] = r.time_s;
  j["final_goal_distance_m"] = r.final_goal_distance_m;
  j["hover_time_s"] = r.hover_time_s;
  j["frames"] = r.samples.size();
  json by_source;
  for (DecisionSource s : kSources) by_source[to_string(s)] = r.frames_by_source[static_cast<int>(s)];
  j["frames_by_source"] = by_source;
  j["max_speed_mps"] = r.max_speed_mps;
  j["max_acceleration_mps2"] = r.max_acceleration_mps2;
  j["max_corridors_tested"] = r.max_corridors_tested;
  j["budget_frames"] = r.budget_frames;
  j["timings_us"] = {{"process", stats_json(process_times(r))}, {"matching", stats_json(matching_times(r, source))}};
  j["wall_time_s"] = wall_s;
  if (frames) {
    json list = json::array();
    for (const sim::FlightSample& s : r.samples) {
      list.push_back({{"t", s.time_s},
                      {"position", vec(s.position)},
                      {"yaw_rad", s.yaw_rad},
                      {"speed_mps", s.speed_mps},
                      {"clearance_m", number_or_null(s.clearance_m)},
                      {"source", to_string(s.source)},
                      {"process_us", s.process_us},
                      {"matching_us", s.matching_us},
                      {"corridors_tested", s.corridors_tested},
                      {"budget_exhausted", s.budget_exhausted}});
    }
    j["per_frame"] = list;
  }
  return j;
}

json reference_json(const sim::FlightResult& ref) {
  return {{"collided", ref.collided},
          {"collision_time_s", ref.collided ? json(ref.collision_time_s) : json(nullptr)},
          {"min_clearance_m", number_or_null(ref.min_clearance_m)},
          {"path_length_m", ref.path_length_m}};
}

// ---- files -------------------------------------------------------------------------------------

void prepare_out_dir(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) detail::fail("cannot create output directory '", dir, "'");
}

// Writes to a temporary name, then renames: a failure leaves no partial file behind.
void write_text(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".partial";
  {
    std::ofstream out(tmp);
    out << text;
    if (!out) detail::fail("writing '", path.string(), "' failed");
  }
  fs::rename(tmp, path);
}

void write_png(const fs::path& path, const cv::Mat& image) {
  const fs::path tmp = path.string() + ".partial.png";
  if (!cv::imwrite(tmp.string(), image)) detail::fail("writing '", path.string(), "' failed");
  fs::rename(tmp, path);
}

// ---- flights -----------------------------------------------------------------------------------

sim::FlightConfig flight_config(const Scenario& sc, const SimulateOptions& o, const FileConfig& file,
                                sim::DepthSource source) {
  sim::FlightConfig fc;
  fc.start = sc.start;
  fc.goal = sc.goal;
  fc.camera_rate_hz = o.rate_hz;
  fc.max_time_s = o.max_time_s;
  if (o.yaw == "velocity") {
    fc.yaw_policy = sim::YawPolicy::kFollowVelocity;
  } else if (o.yaw == "target") {
    fc.yaw_policy = sim::YawPolicy::kTowardTarget;
  } else {
    detail::fail("--yaw '", o.yaw, "' is not one of velocity, target");
  }
  fc.depth_source = source;
  fc.vehicle.tilt_with_acceleration = o.attitude;
  fc.use_attitude = o.attitude;
  fc.use_goal_distance = !o.no_goal_distance;
  if (o.camera_pitch_deg != 0.0) {
    // About the vehicle frame's x (right): pitch up turns the optical axis (z) toward up (−y).
    const double a = o.camera_pitch_deg * 3.14159265358979323846 / 180.0;
    fc.vehicle.R_vehicle_cam = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
  fc.avoider = file.avoider;
  fc.matcher = file.matcher;
  fc.validate();
  return fc;
}

struct Timed {
  sim::FlightResult result;
  double wall_s = 0;
};

Timed timed_fly(const sim::Scene& scene, const Resolution& res, const sim::FlightConfig& fc) {
  const Clock::time_point t0 = Clock::now();
  Timed t;
  t.result = sim::fly(scene, sim::paper_camera(res.width, res.height), fc);
  t.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return t;
}

sim::FlightResult reference_flight(const Scenario& sc, const sim::FlightConfig& fc) {
  sim::FlightConfig ref = fc;
  ref.avoidance = false;
  return sim::fly(sc.scene, sim::paper_camera(64, 48), ref);
}

std::string track_label(const Resolution& res, sim::DepthSource source) {
  return res.text() + " " + sim::to_string(source);
}

cv::Mat top_view(const Scenario& sc, const std::vector<sim::FlightResult>& flights,
                 const std::vector<sim::TrackStyle>& styles, const std::string& title, double vehicle_radius_m) {
  sim::TopViewOptions opt;
  opt.start = sc.start;
  opt.goal = sc.goal;
  opt.title = title;
  opt.vehicle_radius_m = vehicle_radius_m;
  return sim::plot_top_view(sc.scene, flights, styles, opt);
}

sim::TrackStyle reference_style() {
  sim::TrackStyle s;
  s.label = "without avoidance (reference)";
  s.colour_bgr = cv::Scalar(60, 60, 60);
  s.dotted = true;
  return s;
}

int run_single(const SimulateOptions& o, const FileConfig& file) {
  const std::vector<Resolution> resolutions = parse_resolutions(o.resolution);
  const std::vector<sim::DepthSource> depths = parse_depths(o.depth);
  const Scenario sc = make_scenario(o.scenario, o.seed, o.goal_distance_m);
  prepare_out_dir(o.out);

  std::vector<sim::FlightResult> flights;
  std::vector<sim::TrackStyle> styles;
  json list = json::array(), list_with_frames = json::array();
  sim::FlightConfig last;
  for (const Resolution& res : resolutions) {
    for (sim::DepthSource source : depths) {
      const sim::FlightConfig fc = flight_config(sc, o, file, source);
      std::fprintf(stderr, "flying %s at %s with %s depth ...\n", sc.name.c_str(), res.text().c_str(),
                   sim::to_string(source));
      Timed t = timed_fly(sc.scene, res, fc);
      list.push_back(flight_json(t.result, sc, res, source, fc, o.seed, t.wall_s, false));
      list_with_frames.push_back(flight_json(t.result, sc, res, source, fc, o.seed, t.wall_s, true));
      sim::TrackStyle style;
      style.label = track_label(res, source) + (t.result.collided ? " (collided)" : "");
      style.colour_bgr = sim::track_colour(static_cast<int>(flights.size()));
      // Earlier tracks thicker, so that identical paths stay visible under later ones.
      style.thickness_px = 2 + 2 * static_cast<int>(resolutions.size() * depths.size() - 1 - flights.size());
      flights.push_back(std::move(t.result));
      styles.push_back(style);
      last = fc;
    }
  }
  const sim::FlightResult ref = reference_flight(sc, last);
  const json ref_json = reference_json(ref);
  json summary, summary_file;
  if (list.size() == 1) {
    summary = list[0];
    summary_file = list_with_frames[0];
  } else {
    summary = {{"scenario", sc.name}, {"flights", list}};
    summary_file = {{"scenario", sc.name}, {"flights", list_with_frames}};
  }
  summary["reference"] = ref_json;
  summary_file["reference"] = ref_json;
  if (!o.out.empty()) {
    flights.push_back(ref);
    styles.push_back(reference_style());
    const std::string title = "scenario " + sc.name + (sc.seeded ? " seed " + std::to_string(o.seed) : "") +
                              ": flown paths with avoidance (solid) and without (dotted)";
    write_png(fs::path(o.out) / "top_view.png", top_view(sc, flights, styles, title, last.vehicle.radius_m));
    write_text(fs::path(o.out) / "summary.json", summary_file.dump(2) + "\n");
  }
  std::cout << summary.dump() << std::endl;
  return 0;
}

// ---- batch -------------------------------------------------------------------------------------

struct BatchRow {
  std::uint64_t seed = 0;
  sim::FlightResult r;
  double median_process_us = 0, median_matching_us = 0, wall_s = 0;
  size_t trees = 0;
};

std::string fmt(const char* format, double v) {
  if (!std::isfinite(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

const char* kCsvHeader =
    "seed,collided,collision_time_s,reached_goal,min_clearance_m,path_length_m,straight_line_m,"
    "path_overhead,"
    "time_s,final_goal_distance_m,hover_time_s,frames,frames_goal,frames_velocity,"
    "frames_tracked,frames_ring,"
    "frames_quadtree,frames_hover,median_process_us,median_matching_us,wall_s,obstacles,"
    "max_corridors_tested,budget_frames";

std::string csv_row(const BatchRow& b) {
  const sim::FlightResult& r = b.r;
  std::string s = std::to_string(b.seed) + "," + (r.collided ? "1" : "0") + "," +
                  (r.collided ? fmt("%.2f", r.collision_time_s) : std::string()) + "," + (r.reached_goal ? "1" : "0") +
                  "," + fmt("%.3f", r.min_clearance_m) + "," + fmt("%.2f", r.path_length_m) + "," +
                  fmt("%.2f", r.straight_line_m) + "," + fmt("%.4f", path_overhead(r)) + "," + fmt("%.2f", r.time_s) +
                  "," + fmt("%.2f", r.final_goal_distance_m) + "," + fmt("%.2f", r.hover_time_s) + "," +
                  std::to_string(r.samples.size());
  for (DecisionSource src : kSources) s += "," + std::to_string(r.frames_by_source[static_cast<int>(src)]);
  s += "," + fmt("%.0f", b.median_process_us) + "," + fmt("%.0f", b.median_matching_us) + "," + fmt("%.2f", b.wall_s) +
       "," + std::to_string(b.trees) + "," + std::to_string(r.max_corridors_tested) + "," +
       std::to_string(r.budget_frames);
  return s;
}

struct BatchTotals {
  int flights = 0, collisions = 0, reached = 0;
  int timed_out = 0;  // neither collided nor reached the goal
  double median_hover_s = std::nan(""), mean_hover_s = std::nan("");
  double median_overhead = std::nan(""), median_process_us = std::nan(""), median_matching_us = std::nan("");
  double min_clearance = std::nan(""), median_wall_s = std::nan("");
};

BatchTotals totals(const std::vector<BatchRow>& rows, const std::vector<double>& process_us,
                   const std::vector<double>& matching_us) {
  BatchTotals t;
  std::vector<double> overhead, walls, hover;
  double mc = std::numeric_limits<double>::infinity();
  double hover_sum = 0;
  for (const BatchRow& b : rows) {
    ++t.flights;
    if (b.r.collided) ++t.collisions;
    if (!b.r.collided && !b.r.reached_goal) ++t.timed_out;
    hover.push_back(b.r.hover_time_s);
    hover_sum += b.r.hover_time_s;
    if (b.r.reached_goal) {
      ++t.reached;
      overhead.push_back(path_overhead(b.r));
    }
    walls.push_back(b.wall_s);
    mc = std::min(mc, b.r.min_clearance_m);
  }
  t.median_overhead = quantile(overhead, 0.5);
  t.median_process_us = quantile(process_us, 0.5);
  t.median_matching_us = quantile(matching_us, 0.5);
  t.median_wall_s = quantile(walls, 0.5);
  t.median_hover_s = quantile(hover, 0.5);
  t.mean_hover_s = rows.empty() ? std::nan("") : hover_sum / static_cast<double>(rows.size());
  t.min_clearance = rows.empty() ? std::nan("") : mc;
  return t;
}

json batch_json(const BatchTotals& t, const Scenario& sc, const Resolution& res, sim::DepthSource source,
                const sim::FlightConfig& fc, const SimulateOptions& o, int planned, double elapsed_s) {
  const double n = std::max(1, t.flights);
  return {{"scenario", sc.name},
          {"resolution", res.text()},
          {"depth", sim::to_string(source)},
          {"camera_rate_hz", fc.camera_rate_hz},
          {"goal", vec(fc.goal)},
          {"first_seed", o.seed},
          {"flights_planned", planned},
          {"flights", t.flights},
          {"collisions", t.collisions},
          {"collision_free_rate", t.flights > 0 ? json((t.flights - t.collisions) / n) : json(nullptr)},
          {"goal_reached", t.reached},
          {"goal_reached_rate", t.flights > 0 ? json(t.reached / n) : json(nullptr)},
          {"timed_out", t.timed_out},
          {"median_hover_s", number_or_null(t.median_hover_s)},
          {"mean_hover_s", number_or_null(t.mean_hover_s)},
          {"yaw_policy", sim::to_string(fc.yaw_policy)},
          {"attitude", fc.vehicle.tilt_with_acceleration},
          {"corridor_model", to_string(fc.avoider.corridor.model)},
          {"median_path_overhead", number_or_null(t.median_overhead)},
          {"min_clearance_m", number_or_null(t.min_clearance)},
          {"median_process_us", number_or_null(t.median_process_us)},
          {"median_matching_us", number_or_null(t.median_matching_us)},
          {"median_wall_s_per_flight", number_or_null(t.median_wall_s)},
          {"elapsed_s", elapsed_s}};
}

std::string batch_markdown(const BatchTotals& t, const std::vector<BatchRow>& rows, const Scenario& sc,
                           const Resolution& res, sim::DepthSource source, const sim::FlightConfig& fc, int planned) {
  std::ostringstream md;
  const double n = std::max(1, t.flights);
  md << "# Batch: " << sc.name << ", " << res.text() << ", " << sim::to_string(source) << " depth, "
     << fc.camera_rate_hz << " Hz\n\n";
  md << "Flights: " << t.flights << " of " << planned << " planned; start (" << fc.start.x() << ", " << fc.start.y()
     << ", " << fc.start.z() << "), goal (" << fc.goal.x() << ", " << fc.goal.y() << ", " << fc.goal.z() << ").\n\n";
  md << "Corridor model " << to_string(fc.avoider.corridor.model) << ", yaw policy " << sim::to_string(fc.yaw_policy)
     << ".\n\n";
  md << "| flights | collision-free | goal reached | timed out | mean hover (s) | median path overhead | "
        "min clearance (m) | median process() (ms) "
        "| median matching (ms) | median wall time per flight (s) |\n";
  md << "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  md << "| " << t.flights << " | " << (t.flights - t.collisions) << " ("
     << fmt("%.1f", 100.0 * (t.flights - t.collisions) / n) << " %) | " << t.reached << " ("
     << fmt("%.1f", 100.0 * t.reached / n) << " %) | " << t.timed_out << " | " << fmt("%.1f", t.mean_hover_s) << " | "
     << fmt("%.2f %%", 100.0 * t.median_overhead) << " | " << fmt("%.2f", t.min_clearance) << " | "
     << fmt("%.2f", t.median_process_us / 1000.0) << " | "
     << (std::isfinite(t.median_matching_us) ? fmt("%.2f", t.median_matching_us / 1000.0) : std::string("–")) << " | "
     << fmt("%.1f", t.median_wall_s) << " |\n\n";
  md << "Path overhead = (path length + distance left to the goal) / straight line − 1, over the "
        "flights that reached the goal. Frame times are medians over every frame of every "
        "flight.\n\n";
  md << "| seed | collided | reached goal | min clearance (m) | path overhead | time (s) | goal "
        "distance at end (m) "
        "| hover (s) | frames goal/velocity/tracked/ring/quadtree/hover | median process() (ms) "
        "|\n";
  md << "|---:|:-:|:-:|---:|---:|---:|---:|---:|:-:|---:|\n";
  for (const BatchRow& b : rows) {
    const sim::FlightResult& r = b.r;
    md << "| " << b.seed << " | " << (r.collided ? "**yes**" : "no") << " | " << (r.reached_goal ? "yes" : "**no**")
       << " | " << fmt("%.2f", r.min_clearance_m) << " | " << fmt("%.2f %%", 100.0 * path_overhead(r)) << " | "
       << fmt("%.1f", r.time_s) << " | " << fmt("%.1f", r.final_goal_distance_m) << " | " << fmt("%.1f", r.hover_time_s)
       << " | ";
    for (size_t k = 0; k < 6; ++k) md << (k ? "/" : "") << r.frames_by_source[k];
    md << " | " << fmt("%.2f", b.median_process_us / 1000.0) << " |\n";
  }
  return md.str();
}

int run_batch(const SimulateOptions& o, const FileConfig& file) {
  const std::vector<Resolution> resolutions = parse_resolutions(o.resolution);
  const std::vector<sim::DepthSource> depths = parse_depths(o.depth);
  if (resolutions.size() != 1 || depths.size() != 1) {
    detail::fail("--batch flies one configuration: give one --resolution and one --depth");
  }
  if (o.out.empty()) detail::fail("--batch needs --out DIR for batch.csv, batch.md and the failures' top views");
  const Resolution res = resolutions[0];
  const sim::DepthSource source = depths[0];
  prepare_out_dir(o.out);
  const fs::path root(o.out);
  // Validate everything once before the first flight.
  const sim::FlightConfig fc0 = flight_config(make_scenario(o.scenario, o.seed, o.goal_distance_m), o, file, source);

  std::ofstream csv(root / "batch.csv");
  if (!csv) detail::fail("cannot write '", (root / "batch.csv").string(), "'");
  csv << kCsvHeader << "\n" << std::flush;
  const bool tty = isatty(fileno(stderr)) != 0;
  std::vector<BatchRow> rows;
  std::vector<double> all_process, all_matching;
  const Clock::time_point start = Clock::now();
  for (int k = 0; k < o.batch; ++k) {
    const std::uint64_t seed = o.seed + static_cast<std::uint64_t>(k);
    const Scenario sc = make_scenario(o.scenario, seed, o.goal_distance_m);
    const sim::FlightConfig fc = flight_config(sc, o, file, source);
    Timed t = timed_fly(sc.scene, res, fc);
    BatchRow row;
    row.seed = seed;
    row.wall_s = t.wall_s;
    row.trees = sc.scene.cylinders.size() + sc.scene.boxes.size();
    const std::vector<double> p = process_times(t.result), m = matching_times(t.result, source);
    row.median_process_us = quantile(p, 0.5);
    row.median_matching_us = quantile(m, 0.5);
    all_process.insert(all_process.end(), p.begin(), p.end());
    all_matching.insert(all_matching.end(), m.begin(), m.end());
    row.r = std::move(t.result);
    csv << csv_row(row) << "\n" << std::flush;
    const bool failed = row.r.collided || !row.r.reached_goal;
    if (failed) {
      const sim::FlightResult ref = reference_flight(sc, fc);
      sim::TrackStyle style;
      style.label = track_label(res, source) + (row.r.collided ? " (collided)" : " (goal not reached)");
      style.colour_bgr = sim::track_colour(0);
      const std::string title = "scenario " + sc.name + " seed " + std::to_string(seed) + ", " +
                                track_label(res, source) + ": " + (row.r.collided ? "collision" : "goal not reached");
      write_png(root / ("fail_seed_" + std::to_string(seed) + ".png"),
                top_view(sc, {row.r, ref}, {style, reference_style()}, title, fc.vehicle.radius_m));
      write_text(root / ("fail_seed_" + std::to_string(seed) + ".json"),
                 flight_json(row.r, sc, res, source, fc, seed, row.wall_s, true).dump(2) + "\n");
    }
    rows.push_back(std::move(row));
    const BatchTotals tot = totals(rows, all_process, all_matching);
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    write_text(root / "batch.md", batch_markdown(tot, rows, sc, res, source, fc0, o.batch));
    write_text(root / "batch_summary.json", batch_json(tot, sc, res, source, fc0, o, o.batch, elapsed).dump(2) + "\n");
    const double eta = elapsed / (k + 1) * (o.batch - k - 1);
    std::fprintf(stderr, "%sflight %d/%d, collisions %d, goal reached %d, seed %llu %s, %.1f s/flight, eta %.0f s%s",
                 tty ? "\r" : "", k + 1, o.batch, tot.collisions, tot.reached, static_cast<unsigned long long>(seed),
                 rows.back().r.collided ? "COLLIDED" : (rows.back().r.reached_goal ? "ok" : "GOAL NOT REACHED"),
                 elapsed / (k + 1), eta, tty ? "   " : "\n");
    std::fflush(stderr);
  }
  if (tty) std::fprintf(stderr, "\n");
  const BatchTotals tot = totals(rows, all_process, all_matching);
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::cout << batch_json(tot, make_scenario(o.scenario, o.seed, o.goal_distance_m), res, source, fc0, o, o.batch,
                          elapsed)
                   .dump()
            << std::endl;
  return 0;
}

int run(const SimulateOptions& o) {
  FileConfig file;
  file.matcher = sim::FlightConfig{}.matcher;  // the simulator's outdoor start; the file overrides it
  if (!o.config.empty()) read_config(o.config, file);
  return o.batch > 0 ? run_batch(o, file) : run_single(o, file);
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* sim = app.add_subcommand("simulate",
                                     "closed-loop flights in the simulator: top view (like Fig. "
                                     "13) and a JSON summary, or a batch");
  sim->add_option("--scenario", o->scenario, "tree | forest | poles | wall | deadend | SCENE.yaml")
      ->capture_default_str();
  sim->add_option("--resolution", o->resolution, "image size WxH, or a comma-separated list (single mode)")
      ->capture_default_str();
  sim->add_option("--depth", o->depth, "ideal | sgbm | bm, or a comma-separated list (single mode)")
      ->capture_default_str();
  sim->add_option("--seed", o->seed, "seed of the forest / pole field (batch: the first seed)")->capture_default_str();
  sim->add_option("--config", o->config, "YAML config (see `depthavoid config`)");
  sim->add_option("--out", o->out, "directory for top_view.png and summary.json (batch: batch.csv, batch.md, ...)");
  sim->add_option("--batch", o->batch, "fly N seeds from --seed and write a table")->check(CLI::NonNegativeNumber);
  sim->add_option("--yaw", o->yaw,
                  "yaw policy while flying: velocity (follow the flight direction) | target "
                  "(toward the target at the yaw-rate limit)");
  sim->add_flag("--attitude", o->attitude,
                "the body tilts with its acceleration (camera with it) and the avoider gets the gravity direction");
  sim->add_flag("--no-goal-distance", o->no_goal_distance,
                "give the avoider the goal's direction only, not its distance (as the earlier Monte-Carlo flew)");
  sim->add_option("--camera-pitch", o->camera_pitch_deg, "deg: the camera mounted pitched up (negative: down)")
      ->check(CLI::Range(-60.0, 60.0));
  sim->add_option("--rate", o->rate_hz, "camera rate (frames/s)")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  sim->add_option("--max-time", o->max_time_s, "longest flight (s)")
      ->check(CLI::Range(0.1, 1e5))
      ->capture_default_str();
  sim->add_option("--goal-distance", o->goal_distance_m,
                  "goal this far east of the start (m); default 120 (forest: trees from 15 m to 5 "
                  "m before it)")
      ->check(CLI::Range(1.0, 1e5));
  sim->callback([o]() {
    int code = 2;
    try {
      code = run(*o);
    } catch (const std::exception& e) {
      std::string message = e.what();
      if (message.rfind("depthavoid: ", 0) == 0) message = message.substr(12);
      std::fprintf(stderr, "depthavoid: error: %s\n", message.c_str());
      code = 2;
    }
    // A RuntimeError ends CLI11's parse silently with this exit code (main returns it).
    throw CLI::RuntimeError(code);
  });
}

}  // namespace depthavoid
