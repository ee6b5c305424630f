// AvoiderConfig, Frame, Decision, ObstacleAvoider, the YAML config and the pictures.

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>

#include "common.hpp"

namespace dapy {
namespace {

using namespace depthavoid;

struct PyAvoider {
  PyAvoider(const StereoGeometry& g, const AvoiderConfig& c) : avoider(g, c) {}
  ObstacleAvoider avoider;
  std::mutex mutex;
};

// The decision with the GIL released; one process() per avoider at a time.
Decision run(PyAvoider& self, const Frame& frame) {
  Decision d;
  {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(self.mutex);
    d = self.avoider.process(frame);
  }
  return d;
}

// The decision in the layout of the command's decision JSON (io/decision_json.hpp), as a dict.
py::dict decision_dict(const Decision& d, double matching_us) {
  return py::module_::import("json").attr("loads")(decision_to_json(d, matching_us));
}

Frame make_frame(py::handle left, py::handle depth, std::optional<Eigen::Vector3d> v_cam,
                 std::optional<Eigen::Vector3d> v_vehicle, std::optional<Eigen::Vector3d> gravity_vehicle,
                 std::optional<double> now_s, std::optional<Eigen::Vector3d> goal_direction_cam,
                 std::optional<double> goal_distance_m, double timestamp_s, std::optional<CameraPose> pose,
                 std::optional<SkyHorizon> horizon) {
  Frame f;
  f.left = mat_from_array(left, "ObstacleAvoider.process: left", Use::kRead);
  f.depth = depth_from_object(depth, "ObstacleAvoider.process: depth", Use::kRead);
  if (v_cam) f.v_cam = *v_cam;
  f.v_vehicle = v_vehicle;
  f.gravity_vehicle = gravity_vehicle;
  f.now_s = now_s;
  f.goal_direction_cam = goal_direction_cam;
  f.goal_distance_m = goal_distance_m;
  f.timestamp_s = timestamp_s;
  f.pose = pose;
  f.horizon = horizon;
  return f;
}

}  // namespace

void bind_avoider(py::module_& m) {
  // ---- AvoiderConfig and its groups --------------------------------------------------------------
  py::class_<CorridorConfig> corridor(m, "CorridorConfig", "The corridor rule (tau, r, the model, z_near, ...).");
  kwargs_init<CorridorConfig>(corridor);
  corridor.def_readwrite("model", &CorridorConfig::model)
      .def_readwrite("radius_m", &CorridorConfig::radius_m, "r (m)")
      .def_readwrite("decision_distance_m", &CorridorConfig::decision_distance_m, "tau (m)")
      .def_readwrite("near_distance_m", &CorridorConfig::near_distance_m, "z_near (m), safe model")
      .def_readwrite("max_unseen_fraction", &CorridorConfig::max_unseen_fraction, "0..1, safe model")
      .def_readwrite("allow_outside_image", &CorridorConfig::allow_outside_image)
      .def_readwrite("disparity_sigma_px", &CorridorConfig::disparity_sigma_px, "px; d stands for d +- sigma")
      .def(
          "validate", [](const CorridorConfig& c) { c.validate(); },
          "Raises depthavoid.Error naming the first field out of range.");
  value_type<CorridorConfig>(corridor);

  py::class_<StagesConfig> stages(m, "StagesConfig", "The stages that can be switched off, each by its `enabled`.");
  kwargs_init<StagesConfig>(stages);
  stages.def_readwrite("speck", &StagesConfig::speck, "SpeckFilterConfig")
      .def_readwrite("sky", &StagesConfig::sky, "SkyDetectorConfig")
      .def_readwrite("tracker", &StagesConfig::tracker, "TrackerConfig")
      .def_readwrite("near_field", &StagesConfig::near_field, "NearFieldConfig")
      .def_readwrite("unmatched", &StagesConfig::unmatched, "UnmatchedConfig");
  value_type<StagesConfig>(stages);

  py::class_<UnseenColumns> columns(m, "UnseenColumns", "Columns at the borders the matcher never matches (px).");
  kwargs_init<UnseenColumns>(columns);
  columns.def_readwrite("left", &UnseenColumns::left, "px").def_readwrite("right", &UnseenColumns::right, "px");
  value_type<UnseenColumns>(columns);

  py::class_<SelectionBudget> budget(m, "SelectionBudget", "The per-frame budget of the decision steps.");
  kwargs_init<SelectionBudget>(budget);
  budget.def_readwrite("max_corridor_tests", &SelectionBudget::max_corridor_tests, "per frame; 0: no limit")
      .def_readwrite("max_selection_us", &SelectionBudget::max_selection_us, "us; 0: no limit");
  value_type<SelectionBudget>(budget);

  py::class_<SelectionConfig> selection(m, "SelectionConfig", "How the decision steps search and choose.");
  kwargs_init<SelectionConfig>(selection);
  selection.def_readwrite("target_distance_m", &SelectionConfig::target_distance_m, "m, <= tau")
      .def_readwrite("pyramid_top_level", &SelectionConfig::pyramid_top_level)
      .def_readwrite("quadtree", &SelectionConfig::quadtree, "QuadtreeConfig")
      .def_readwrite("ring", &SelectionConfig::ring, "RingConfig")
      .def_readwrite("cost", &SelectionConfig::cost, "CostWeights")
      .def_readwrite("budget", &SelectionConfig::budget, "SelectionBudget")
      .def_readwrite("test_all_candidates", &SelectionConfig::test_all_candidates)
      .def_readwrite("turn_to_goal_behind", &SelectionConfig::turn_to_goal_behind);
  value_type<SelectionConfig>(selection);

  py::class_<FramesConfig> frames(m, "FramesConfig", "The timing of the frame stream.");
  kwargs_init<FramesConfig>(frames);
  frames.def_readwrite("max_gap_s", &FramesConfig::max_gap_s, "s")
      .def_readwrite("max_age_s", &FramesConfig::max_age_s, "s");
  value_type<FramesConfig>(frames);

  py::class_<AvoiderConfig> config(
      m, "AvoiderConfig",
      "Every parameter of the avoider, in the groups of the YAML config (docs/formats.md). "
      "Nested structs are changed in place: config.stages.speck.min_segment_size = 50.");
  kwargs_init<AvoiderConfig>(config);
  config.def_readwrite("corridor", &AvoiderConfig::corridor, "CorridorConfig")
      .def_readwrite("vehicle", &AvoiderConfig::vehicle, "VehicleLimits")
      .def_readwrite("mount", &AvoiderConfig::mount, "CameraMount (eq. 18)")
      .def_readwrite("stages", &AvoiderConfig::stages, "StagesConfig")
      .def_readwrite("unseen_columns", &AvoiderConfig::unseen_columns, "UnseenColumns")
      .def_readwrite("selection", &AvoiderConfig::selection, "SelectionConfig")
      .def_readwrite("frames", &AvoiderConfig::frames, "FramesConfig")
      .def("validate", &AvoiderConfig::validate, "Raises depthavoid.Error naming the first field out of range.");
  value_type<AvoiderConfig>(config);

  py::class_<FileConfig> file_config(m, "FileConfig", "Everything a config file sets: avoider and matcher.");
  kwargs_init<FileConfig>(file_config);
  file_config.def_readwrite("avoider", &FileConfig::avoider, "AvoiderConfig (the top level of the YAML)")
      .def_readwrite("matcher", &FileConfig::matcher, "StereoMatcherConfig (under matcher:)")
      .def(
          "to_yaml", [](const FileConfig& c) { return config_to_yaml(c); }, "config_to_yaml(self)");
  value_type<FileConfig>(file_config);

  m.def(
      "read_config",
      [](const std::string& path, std::optional<FileConfig> base) {
        FileConfig c = base ? *base : FileConfig{};
        read_config(path, c);
        return c;
      },
      py::arg("path"), py::arg("config") = py::none(),
      "Reads a YAML config (the command's --config) over `config` (default: the defaults) and validates it; "
      "returns a new FileConfig. Unknown keys and values of the wrong kind are errors.");
  m.def("config_to_yaml", py::overload_cast<const FileConfig&>(&config_to_yaml), py::arg("config"),
        "The config as YAML (every field with its unit), as `depthavoid config` prints it.");
  m.def(
      "write_config",
      [](const std::string& path, const FileConfig& c) {
        const std::string text = config_to_yaml(c);
        std::ofstream out(path, std::ios::binary);
        if (!out) throw Error("cannot write config '" + path + "'");
        out << text;
        out.close();
        if (!out) throw Error("writing config '" + path + "' failed");
      },
      py::arg("path"), py::arg("config"), "Writes config_to_yaml(config) to `path`; read_config reads it back.");

  // ---- Frame ------------------------------------------------------------------------------------
  py::class_<Frame> frame(m, "Frame",
                          "One camera frame: left image (uint8 gray/BGR/BGRA array), depth (DepthImage or int16 "
                          "array, wrapped without a copy where the layout allows) and the optional fields.");
  kwargs_init<Frame>(frame);
  frame
      .def_property(
          "left", [](const Frame& f) { return array_from_mat(f.left, false); },
          [](Frame& f, py::handle a) { f.left = mat_from_array(a, "Frame.left", Use::kRead); },
          "rectified left image; reading gives a read-only view of the same memory")
      .def_property(
          "depth", [](const Frame& f) { return f.depth; },
          [](Frame& f, py::handle d) { f.depth = depth_from_object(d, "Frame.depth", Use::kRead); },
          "raw depth image d(x, y) of the left image (a DepthImage sharing the pixels)")
      .def_readwrite("v_cam", &Frame::v_cam, "velocity in the camera frame (m/s)")
      .def_readwrite("v_vehicle", &Frame::v_vehicle, "optional velocity in the vehicle frame (m/s)")
      .def_readwrite("gravity_vehicle", &Frame::gravity_vehicle, "optional gravity direction, vehicle frame")
      .def_readwrite("now_s", &Frame::now_s, "optional: the caller's clock at process() (s)")
      .def_readwrite("goal_direction_cam", &Frame::goal_direction_cam, "optional goal direction, camera frame")
      .def_readwrite("goal_distance_m", &Frame::goal_distance_m, "optional goal distance (m)")
      .def_readwrite("timestamp_s", &Frame::timestamp_s, "the image's time (s)")
      .def_readwrite("pose", &Frame::pose, "optional CameraPose of the left camera")
      .def_readwrite("horizon", &Frame::horizon, "optional SkyHorizon")
      .def("__repr__", [](py::handle self) { return fields_repr(self); });

  // ---- Decision ---------------------------------------------------------------------------------
  py::class_<StageTimings> timings(m, "StageTimings", "Wall-clock time of each stage of one process() call (us).");
  kwargs_init<StageTimings>(timings);
  timings.def_readwrite("prepare_us", &StageTimings::prepare_us)
      .def_readwrite("speck_us", &StageTimings::speck_us)
      .def_readwrite("sky_us", &StageTimings::sky_us)
      .def_readwrite("pyramid_us", &StageTimings::pyramid_us)
      .def_readwrite("tracking_us", &StageTimings::tracking_us)
      .def_readwrite("select_us", &StageTimings::select_us)
      .def_readwrite("total_us", &StageTimings::total_us);
  value_type<StageTimings>(timings);

  py::class_<DecisionCounts> counts(m, "DecisionCounts", "What one process() call counted.");
  kwargs_init<DecisionCounts>(counts);
  counts.def_readwrite("specks_removed", &DecisionCounts::specks_removed)
      .def_readwrite("sky_pixels", &DecisionCounts::sky_pixels)
      .def_readwrite("occlusion_pixels", &DecisionCounts::occlusion_pixels)
      .def_readwrite("too_near_pixels", &DecisionCounts::too_near_pixels)
      .def_readwrite("unknown_pixels", &DecisionCounts::unknown_pixels)
      .def_readwrite("dark_cells", &DecisionCounts::dark_cells)
      .def_readwrite("candidates", &DecisionCounts::candidates)
      .def_readwrite("corridors_tested", &DecisionCounts::corridors_tested)
      .def_readwrite("corridors_unseen", &DecisionCounts::corridors_unseen)
      .def_readwrite("corridors_remembered", &DecisionCounts::corridors_remembered)
      .def_readwrite("remembered_points", &DecisionCounts::remembered_points)
      .def_readwrite("cells_visited", &DecisionCounts::cells_visited);
  value_type<DecisionCounts>(counts);

  py::class_<Decision> decision(m, "Decision", "The result of one frame.");
  kwargs_init<Decision>(decision);
  decision.def_readwrite("source", &Decision::source)
      .def_readwrite("pixel", &Decision::pixel, "chosen ray pixel (px); NaN when hovering")
      .def_readwrite("target_cam", &Decision::target_cam, "target point, camera frame (m)")
      .def_readwrite("target_vehicle", &Decision::target_vehicle, "target point, vehicle frame (m), eq. 18")
      .def_readwrite("free_distance_m", &Decision::free_distance_m, "nearest obstacle in the corridor (m); inf: none")
      .def_readwrite("free_distance_far_m", &Decision::free_distance_far_m, "the far end of its depth interval (m)")
      .def_readwrite("yaw_hint", &Decision::yaw_hint)
      .def_readwrite("decision_distance_m", &Decision::decision_distance_m, "the tau used for this frame (m)")
      .def_readwrite("goal_clamped", &Decision::goal_clamped)
      .def_readwrite("goal_behind", &Decision::goal_behind)
      .def_readwrite("timestamp_s", &Decision::timestamp_s)
      .def_readwrite("frames_gap", &Decision::frames_gap)
      .def_readwrite("stale_frame", &Decision::stale_frame)
      .def_readwrite("frame_age_s", &Decision::frame_age_s)
      .def_readwrite("budget_exhausted", &Decision::budget_exhausted)
      .def_readwrite("timings", &Decision::timings)
      .def_readwrite("counts", &Decision::counts)
      .def_property_readonly("hover", &Decision::hover, "True when the decision is to hover")
      .def("to_dict", &decision_dict, py::arg("matching_us") = 0.0,
           "The decision in the layout of the command's JSON (same keys; inf and NaN as None).");
  value_type<Decision>(decision);

  py::class_<TestedCorridor> tested(m, "TestedCorridor", "A corridor the last process() tested.");
  kwargs_init<TestedCorridor>(tested);
  tested.def_readwrite("x_px", &TestedCorridor::x_px)
      .def_readwrite("y_px", &TestedCorridor::y_px)
      .def_readwrite("step", &TestedCorridor::step)
      .def_readwrite("free", &TestedCorridor::free)
      .def_readwrite("obstacle_distance_m", &TestedCorridor::obstacle_distance_m)
      .def_readwrite("radius_m", &TestedCorridor::radius_m)
      .def_readwrite("seen", &TestedCorridor::seen)
      .def_readwrite("unseen_fraction", &TestedCorridor::unseen_fraction);
  value_type<TestedCorridor>(tested);

  // ---- ObstacleAvoider --------------------------------------------------------------------------
  py::class_<PyAvoider>(m, "ObstacleAvoider", R"doc(
The whole chain, one decision per frame. Keeps state between frames (the tracked target, the
previous image, the near-field memory): one avoider per camera, frames in order. process()
releases the GIL; one avoider runs one process() at a time (a lock), so use one avoider per
thread to decide in parallel.)doc")
      .def(py::init<const StereoGeometry&, const AvoiderConfig&>(), py::arg("geometry"),
           py::arg("config") = AvoiderConfig())
      .def(
          "process", [](PyAvoider& self, const Frame& f) { return run(self, f); }, py::arg("frame"),
          "The decision for one Frame.")
      .def(
          "process",
          [](PyAvoider& self, py::handle left, py::handle depth, std::optional<Eigen::Vector3d> v_cam,
             std::optional<Eigen::Vector3d> v_vehicle, std::optional<Eigen::Vector3d> gravity_vehicle,
             std::optional<double> now_s, std::optional<Eigen::Vector3d> goal_direction_cam,
             std::optional<double> goal_distance_m, double timestamp_s, std::optional<CameraPose> pose,
             std::optional<SkyHorizon> horizon) {
            const Frame f = make_frame(left, depth, v_cam, v_vehicle, gravity_vehicle, now_s, goal_direction_cam,
                                       goal_distance_m, timestamp_s, pose, horizon);
            return run(self, f);
          },
          py::arg("left"), py::arg("depth"), py::kw_only(), py::arg("v_cam") = py::none(),
          py::arg("v_vehicle") = py::none(), py::arg("gravity_vehicle") = py::none(), py::arg("now_s") = py::none(),
          py::arg("goal_direction_cam") = py::none(), py::arg("goal_distance_m") = py::none(),
          py::arg("timestamp_s") = 0.0, py::arg("pose") = py::none(), py::arg("horizon") = py::none(),
          "The decision for a left image (uint8 gray, BGR or BGRA array) and its depth (DepthImage or int16 "
          "array), with the Frame's optional fields as keywords.")
      .def(
          "reset",
          [](PyAvoider& self) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            self.avoider.reset();
          },
          "Forgets the tracked target, the previous image and the near-field memory.")
      .def(
          "set_config",
          [](PyAvoider& self, const AvoiderConfig& c) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            self.avoider.set_config(c);
          },
          py::arg("config"), "Changes the config between frames (validated first; the old one stays on error).")
      .def_property_readonly("geometry", [](const PyAvoider& self) { return self.avoider.geometry(); })
      .def_property_readonly(
          "config", [](const PyAvoider& self) { return self.avoider.config(); },
          "A copy of the config in use: change it and give it to set_config().")
      .def(
          "filtered_depth",
          [](PyAvoider& self, bool copy) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return copy ? self.avoider.filtered_depth().clone() : self.avoider.filtered_depth();
          },
          py::arg("copy") = true,
          "The last frame's depth after speck removal and sky detection; copy=False shares the avoider's buffer, "
          "which the next process() overwrites.")
      .def(
          "pyramid", [](const PyAvoider& self) -> const DisparityPyramid& { return self.avoider.pyramid(); },
          py::return_value_policy::reference_internal, "The last frame's pyramid (rebuilt by the next process()).")
      .def(
          "dark_cells",
          [](PyAvoider& self) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.avoider.dark_cells();
          },
          "The last frame's quadtree candidates (a list of Candidates).")
      .def(
          "tested_corridors",
          [](PyAvoider& self) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.avoider.tested_corridors();
          },
          "The corridors the last process() tested, in order (a list of TestedCorridors).")
      .def(
          "query_for",
          [](PyAvoider& self, double x, double y) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.avoider.query_for(x, y);
          },
          py::arg("x_px"), py::arg("y_px"), "The CorridorQuery the last process() would run for a ray pixel.")
      .def(
          "near_field", [](const PyAvoider& self) -> const NearFieldMemory& { return self.avoider.near_field(); },
          py::return_value_policy::reference_internal, "The near-field memory (updated by process()).")
      .def(
          "target_pixel",
          [](PyAvoider& self) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.avoider.target_pixel();
          },
          "The target the next frame will track (px), or None.");

  m.def(
      "with_matcher",
      [](AvoiderConfig c, const PyStereoMatcher& matcher) {
        c = with_matcher(c, matcher.matcher);
        return c;
      },
      py::arg("config"), py::arg("matcher"),
      "A copy of the config for the matcher's depth: blind columns that cover the matcher's and its disparity "
      "uncertainty (what `depthavoid pair` gives its avoider).");

  // ---- pictures ----------------------------------------------------------------------------------
  py::class_<DepthColorScale> scale(m, "DepthColorScale", "Depth range of a colour map (m).");
  kwargs_init<DepthColorScale>(scale);
  scale.def_readwrite("near_m", &DepthColorScale::near_m).def_readwrite("far_m", &DepthColorScale::far_m);
  value_type<DepthColorScale>(scale);
  m.def("color_scale_for", &color_scale_for, py::arg("depth"), py::arg("geometry"),
        "A scale spanning the valid depths (2nd to 98th percentile of disparity).");
  m.def(
      "colorize_depth",
      [](const DepthImage& d, const StereoGeometry& g, const DepthColorScale& s) {
        cv::Mat out;
        {
          py::gil_scoped_release release;
          out = colorize_depth(d, g, s);
        }
        return array_from_mat(out);
      },
      py::arg("depth"), py::arg("geometry"), py::arg("scale"),
      "BGR uint8 picture: near red ... far blue, invalid white, infinitely far black.");
  m.def(
      "render_chain",
      [](py::handle left, py::handle raw, PyAvoider& avoider, const Decision& d) {
        const cv::Mat l = mat_from_array(left, "render_chain: left", Use::kRead);
        const DepthImage r = depth_from_object(raw, "render_chain: raw", Use::kRead);
        cv::Mat out;
        {
          py::gil_scoped_release release;
          std::lock_guard<std::mutex> lock(avoider.mutex);
          out = render_chain(l, r, avoider.avoider, d);
        }
        return array_from_mat(out);
      },
      py::arg("left"), py::arg("raw"), py::arg("avoider"), py::arg("decision"),
      "The chain of the paper's Fig. 1 for the frame the avoider processed last (BGR uint8 array; the "
      "command's chain.png).");
}

}  // namespace dapy
