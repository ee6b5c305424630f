// The steps of the chain, each on its own: speck removal, sky detection, the disparity pyramid,
// the corridor test, the cost, the vehicle's path, the near-field memory and the selectors.

#include <array>
#include <tuple>
#include <vector>

#include "common.hpp"

namespace dapy {

void bind_steps(py::module_& m) {
  using namespace depthavoid;

  // ---- speck removal (§3.3.1) ----------------------------------------------------------------
  py::class_<SpeckFilterConfig> speck(m, "SpeckFilterConfig", "Parameters of remove_specks.");
  kwargs_init<SpeckFilterConfig>(speck);
  speck.def_readwrite("enabled", &SpeckFilterConfig::enabled, "the avoider runs the filter")
      .def_readwrite("max_difference", &SpeckFilterConfig::max_difference, "raw d units (16 = 1 px)")
      .def_readwrite("min_segment_size", &SpeckFilterConfig::min_segment_size, "px")
      .def_readwrite("connectivity", &SpeckFilterConfig::connectivity)
      .def_readwrite("rule", &SpeckFilterConfig::rule)
      .def_readwrite("min_obstacle_size_m", &SpeckFilterConfig::min_obstacle_size_m,
                     "m; obstacle_size: a removed cluster this large at its depth is kept")
      .def_readwrite("min_obstacle_pixels", &SpeckFilterConfig::min_obstacle_pixels,
                     "px; obstacle_size: ... when it holds at least this many pixels")
      .def("validate", &SpeckFilterConfig::validate);
  value_type<SpeckFilterConfig>(speck);

  py::class_<SpeckFilterWorkspace>(m, "SpeckFilterWorkspace",
                                   "Scratch memory of remove_specks; keep one between frames.")
      .def(py::init<>())
      .def("reserve", &SpeckFilterWorkspace::reserve, py::arg("width"), py::arg("height"));

  m.def(
      "remove_specks",
      [](DepthImage& depth, const SpeckFilterConfig& config, SpeckFilterWorkspace* workspace,
         const StereoGeometry* geometry) {
        py::gil_scoped_release release;
        SpeckFilterWorkspace temporary;
        SpeckFilterWorkspace& ws = workspace != nullptr ? *workspace : temporary;
        if (geometry != nullptr) return remove_specks(depth, config, ws, *geometry);
        return remove_specks(depth, config, ws);
      },
      py::arg("depth"), py::arg("config") = SpeckFilterConfig(), py::arg("workspace") = py::none(),
      py::arg("geometry") = py::none(),
      "Removes specks in place (invalid); returns how many pixels it set invalid. The default rule, "
      "obstacle_size, needs the geometry (a StereoGeometry); rule paper does not.");

  // ---- sky detection (§3.3.2) ----------------------------------------------------------------
  py::class_<SkyHorizon> sky_horizon(m, "SkyHorizon",
                                     "The horizon as the line a*x + b*y + c = 0; below it (> 0) nothing is sky.");
  kwargs_init<SkyHorizon>(sky_horizon);
  sky_horizon.def_readwrite("a", &SkyHorizon::a)
      .def_readwrite("b", &SkyHorizon::b)
      .def_readwrite("c", &SkyHorizon::c)
      .def_static("from_row", &SkyHorizon::from_row, py::arg("row"), "Rows >= row are below the horizon.")
      .def_static("from_gravity", &SkyHorizon::from_gravity, py::arg("gravity_cam"), py::arg("geometry"),
                  "From the direction of gravity in the camera frame.")
      .def("below", &SkyHorizon::below, py::arg("x"), py::arg("y"))
      .def(
          "validate", [](const SkyHorizon& h, const std::string& what) { h.validate(what.c_str()); },
          py::arg("what") = "SkyHorizon");
  value_type<SkyHorizon>(sky_horizon);

  py::class_<SkyDetectorConfig> sky(m, "SkyDetectorConfig", "Parameters of detect_sky.");
  kwargs_init<SkyDetectorConfig>(sky);
  sky.def_readwrite("enabled", &SkyDetectorConfig::enabled, "the avoider runs sky detection")
      .def_readwrite("rule", &SkyDetectorConfig::rule)
      .def_readwrite("texture_threshold", &SkyDetectorConfig::texture_threshold, "gray levels")
      .def_readwrite("brightness_threshold", &SkyDetectorConfig::brightness_threshold, "gray levels")
      .def_readwrite("require_top_connected", &SkyDetectorConfig::require_top_connected)
      .def_readwrite("min_top_width_fraction", &SkyDetectorConfig::min_top_width_fraction, "0..1 (evidence)")
      .def_readwrite("max_enclosed_fraction", &SkyDetectorConfig::max_enclosed_fraction, "0..1 (evidence)")
      .def("validate", &SkyDetectorConfig::validate);
  value_type<SkyDetectorConfig>(sky);

  py::class_<SkyDetectorWorkspace>(m, "SkyDetectorWorkspace", "Scratch memory of detect_sky.").def(py::init<>());

  m.def(
      "detect_sky",
      [](DepthImage& depth, py::handle left, const SkyDetectorConfig& config, SkyDetectorWorkspace* workspace,
         std::optional<SkyHorizon> horizon) {
        const cv::Mat image = mat_from_array(left, "detect_sky: left", Use::kRead);
        py::gil_scoped_release release;
        const SkyHorizon* h = horizon ? &*horizon : nullptr;
        if (workspace != nullptr) return detect_sky(depth, image, config, *workspace, h);
        return detect_sky(depth, image, config, h);
      },
      py::arg("depth"), py::arg("left"), py::arg("config") = SkyDetectorConfig(), py::arg("workspace") = py::none(),
      py::arg("horizon") = py::none(),
      "Sets sky pixels to 0 (infinitely far) in place; returns how many. left: uint8 gray, BGR or BGRA.");

  // ---- why a pixel has no depth (safe model) ---------------------------------------------------
  py::class_<UnmatchedConfig> unmatched(m, "UnmatchedConfig", "Why a pixel has no depth (safe model).");
  kwargs_init<UnmatchedConfig>(unmatched);
  unmatched.def_readwrite("enabled", &UnmatchedConfig::enabled)
      .def_readwrite("max_disparity_px", &UnmatchedConfig::max_disparity_px, "px, 0: unknown")
      .def_readwrite("occlusion_slack_px", &UnmatchedConfig::occlusion_slack_px, "px")
      .def_readwrite("min_texture", &UnmatchedConfig::min_texture, "gray levels")
      .def(
          "validate", [](const UnmatchedConfig& c) { c.validate(); },
          "Raises depthavoid.Error naming the first field out of range.");
  value_type<UnmatchedConfig>(unmatched);
  py::class_<UnmatchedCounts> unmatched_counts(m, "UnmatchedCounts", "What explain_unmatched found, in pixels.");
  unmatched_counts.def(py::init<>())
      .def_readwrite("occlusion", &UnmatchedCounts::occlusion, "filled with the background")
      .def_readwrite("too_near", &UnmatchedCounts::too_near, "filled with the matcher's largest disparity")
      .def_readwrite("unknown", &UnmatchedCounts::unknown, "left invalid");
  m.def(
      "explain_unmatched",
      [](DepthImage& depth, py::handle left, const UnmatchedConfig& config, int first, int last) {
        const cv::Mat image = left.is_none() ? cv::Mat() : mat_from_array(left, "explain_unmatched: left", Use::kRead);
        py::gil_scoped_release release;
        cv::Mat converted;
        const cv::Mat gray =
            image.empty() ? cv::Mat() : detail::gray_of(image, depth.size(), converted, "explain_unmatched");
        return explain_unmatched(depth, gray, config, first, last);
      },
      py::arg("depth"), py::arg("left") = py::none(), py::arg("config") = UnmatchedConfig(), py::arg("first") = 0,
      py::arg("last") = -1,
      "Explains the invalid runs between columns first and last in place: occlusion shadows become the "
      "background, runs beyond the matcher's range its largest disparity. left: uint8 gray, BGR or BGRA, or None.");

  // ---- the disparity pyramid (§4.2) ------------------------------------------------------------
  py::class_<DisparityPyramid>(m, "DisparityPyramid", "The max-disparity pyramid; level k+1 is the 2x2 max of k.")
      .def(py::init<>())
      .def(py::init([](const DepthImage& d, int top_level) {
             py::gil_scoped_release release;
             return DisparityPyramid(d, top_level);
           }),
           py::arg("depth"), py::arg("top_level"))
      .def_readonly_static("kMaxTopLevel", &DisparityPyramid::kMaxTopLevel)
      .def(
          "build",
          [](DisparityPyramid& p, const DepthImage& d, int top_level) {
            py::gil_scoped_release release;
            p.build(d, top_level);
          },
          py::arg("depth"), py::arg("top_level"))
      .def("empty", &DisparityPyramid::empty)
      .def("top_level", &DisparityPyramid::top_level)
      .def("image_width", &DisparityPyramid::image_width)
      .def("image_height", &DisparityPyramid::image_height)
      .def(
          "level",
          [](const DisparityPyramid& p, int k) {
            if (p.empty() || k < 0 || k > p.top_level())
              throw py::index_error("DisparityPyramid.level: no level " + std::to_string(k));
            return array_from_mat(p.level(k).clone());
          },
          py::arg("k"), "Level k as an int16 array (a copy; level 0 includes the padding).")
      .def("width", &DisparityPyramid::width, py::arg("k"))
      .def("height", &DisparityPyramid::height, py::arg("k"))
      .def("max_value", &DisparityPyramid::max_value)
      .def(
          "at",
          [](const DisparityPyramid& p, int k, int i, int j) {
            if (p.empty() || k < 0 || k > p.top_level() || i < 0 || j < 0 || i >= p.width(k) || j >= p.height(k)) {
              throw py::index_error("DisparityPyramid.at: no cell (" + std::to_string(k) + ", " + std::to_string(i) +
                                    ", " + std::to_string(j) + ")");
            }
            return p.at(k, i, j);
          },
          py::arg("k"), py::arg("i"), py::arg("j"))
      .def("coverage_width", &DisparityPyramid::coverage_width)
      .def("coverage_height", &DisparityPyramid::coverage_height)
      .def(
          "valid_in_blocks",
          [](const DisparityPyramid& p, int bx0, int by0, int bx1, int by1) {
            if (p.empty() || bx0 < 0 || by0 < 0 || bx0 > bx1 || by0 > by1 || bx1 >= p.coverage_width() ||
                by1 >= p.coverage_height()) {
              throw py::index_error("DisparityPyramid.valid_in_blocks: blocks out of range");
            }
            return p.valid_in_blocks(bx0, by0, bx1, by1);
          },
          py::arg("bx0"), py::arg("by0"), py::arg("bx1"), py::arg("by1"));

  // ---- the corridor test (§4.2) ----------------------------------------------------------------
  py::class_<CorridorQuery> query(m, "CorridorQuery",
                                  "One corridor test's own values: the ray pixel, r and tau; the rest of the rule is "
                                  "a CorridorConfig.");
  kwargs_init<CorridorQuery>(query);
  query.def_readwrite("x_px", &CorridorQuery::x_px)
      .def_readwrite("y_px", &CorridorQuery::y_px)
      .def_readwrite("radius_m", &CorridorQuery::radius_m)
      .def_readwrite("decision_distance_m", &CorridorQuery::decision_distance_m)
      .def(
          "validate", [](const CorridorQuery& q) { q.validate(); },
          "Raises depthavoid.Error naming the first value out of range.");
  value_type<CorridorQuery>(query);

  py::class_<CorridorResult> result(m, "CorridorResult", "What a corridor test found.");
  kwargs_init<CorridorResult>(result);
  result.def_readwrite("free", &CorridorResult::free)
      .def_readwrite("obstacle_distance_m", &CorridorResult::obstacle_distance_m)
      .def_readwrite("evidence", &CorridorResult::evidence)
      .def_readwrite("unseen_fraction", &CorridorResult::unseen_fraction)
      .def_readwrite("leaves_image", &CorridorResult::leaves_image)
      .def_readwrite("seen", &CorridorResult::seen)
      .def_readwrite("cells_visited", &CorridorResult::cells_visited);
  value_type<CorridorResult>(result);

  m.attr("kMaxCorridorSlices") = kMaxCorridorSlices;
  m.def(
      "corridor_slices",
      [](double near_m, double tau_m) {
        std::array<double, kMaxCorridorSlices> depths{}, weights{};
        const int n = corridor_slices(near_m, tau_m, depths, weights);
        return py::make_tuple(std::vector<double>(depths.begin(), depths.begin() + n),
                              std::vector<double>(weights.begin(), weights.begin() + n));
      },
      py::arg("near_distance_m"), py::arg("decision_distance_m"),
      "The depth slices (m) of the safe model's observation check and their weights: (depths, weights).");
  m.def(
      "test_corridor",
      [](const DisparityPyramid& pyramid, const StereoGeometry& g, const CorridorConfig& rule, const CorridorQuery& q,
         py::object on_cell) {
        if (on_cell.is_none()) {
          py::gil_scoped_release release;
          return test_corridor(pyramid, g, rule, q);
        }
        return test_corridor(pyramid, g, rule, q,
                             [&](int level, int i, int j, CellOutcome outcome) { on_cell(level, i, j, outcome); });
      },
      py::arg("pyramid"), py::arg("geometry"), py::arg("rule"), py::arg("query"), py::arg("on_cell") = py::none(),
      "The pyramid search (§4.2); on_cell(level, i, j, CellOutcome) is called for every visited cell.");
  m.def(
      "test_corridor_brute_force",
      [](const DepthImage& d, const StereoGeometry& g, const CorridorConfig& rule, const CorridorQuery& q) {
        py::gil_scoped_release release;
        return test_corridor_brute_force(d, g, rule, q);
      },
      py::arg("depth"), py::arg("geometry"), py::arg("rule"), py::arg("query"), "The slow reference of test_corridor.");
  m.def("nearest_obstacle_brute_force", &nearest_obstacle_brute_force, py::arg("depth"), py::arg("geometry"),
        py::arg("x_px"), py::arg("y_px"), py::arg("radius_m"), "Eq. 9-11 over every pixel (paper model).");
  m.def("nearest_obstacle_in_cylinder_brute_force", &nearest_obstacle_in_cylinder_brute_force, py::arg("depth"),
        py::arg("geometry"), py::arg("x_px"), py::arg("y_px"), py::arg("radius_m"),
        "The exact cylinder over every pixel (safe model).");
  m.def("distance_from_ray_line", &distance_from_ray_line, py::arg("p"), py::arg("u"));

  py::class_<SliceCoverage> slice(m, "SliceCoverage", "Observation of one depth slice (pixel positions).");
  kwargs_init<SliceCoverage>(slice);
  slice.def_readwrite("positions", &SliceCoverage::positions)
      .def_readwrite("outside", &SliceCoverage::outside)
      .def_readwrite("invalid", &SliceCoverage::invalid)
      .def("unseen_fraction", &SliceCoverage::unseen_fraction);
  value_type<SliceCoverage>(slice);
  m.def("slice_coverage_brute_force", &slice_coverage_brute_force, py::arg("depth"), py::arg("geometry"),
        py::arg("x_px"), py::arg("y_px"), py::arg("radius_m"), py::arg("depth_m"));

  py::class_<CorridorQuadric> quadric(m, "CorridorQuadric",
                                      "The cross-section as a*dx^2 + 2b*dx*dy + c*dy^2 <= (r/Z)^2.");
  kwargs_init<CorridorQuadric>(quadric);
  quadric.def_readwrite("a", &CorridorQuadric::a)
      .def_readwrite("b", &CorridorQuadric::b)
      .def_readwrite("c", &CorridorQuadric::c)
      .def_readwrite("width2", &CorridorQuadric::width2)
      .def_readwrite("height2", &CorridorQuadric::height2)
      .def("__call__", &CorridorQuadric::operator(), py::arg("dx"), py::arg("dy"));
  value_type<CorridorQuadric>(quadric);
  m.def("corridor_quadric", &corridor_quadric, py::arg("geometry"), py::arg("x_px"), py::arg("y_px"), py::arg("model"));
  m.def("corridor_ellipse_px", &corridor_ellipse_px, py::arg("geometry"), py::arg("x_px"), py::arg("y_px"),
        py::arg("radius_m"), py::arg("depth_m"), "Semi-axes (px) of eq. 10's ellipse at depth Z.");

  // ---- the cost (§4.3.1, eq. 12-14) ----------------------------------------------------------
  py::class_<CostWeights> weights(m, "CostWeights", "Weights of eq. 12.");
  kwargs_init<CostWeights>(weights);
  weights.def_readwrite("distance_per_m", &CostWeights::distance_per_m, "c_z (1/m)")
      .def_readwrite("azimuth_per_rad", &CostWeights::azimuth_per_rad, "c_x (1/rad)")
      .def_readwrite("elevation_per_rad", &CostWeights::elevation_per_rad, "c_y (1/rad)")
      .def_readwrite("distance_cap_m", &CostWeights::distance_cap_m, "m")
      .def("validate", &CostWeights::validate);
  value_type<CostWeights>(weights);

  py::class_<DirectionAngles> angles(m, "DirectionAngles", "Eq. 14's angles (rad).");
  kwargs_init<DirectionAngles>(angles);
  angles.def_readwrite("azimuth_rad", &DirectionAngles::azimuth_rad)
      .def_readwrite("elevation_rad", &DirectionAngles::elevation_rad);
  value_type<DirectionAngles>(angles);
  m.def("direction_angles", &direction_angles, py::arg("p_cam"));
  m.def("angle_difference", &angle_difference, py::arg("a_rad"), py::arg("b_rad"));
  m.def("direction_cost", &direction_cost, py::arg("weights"), py::arg("candidate"), py::arg("reference"));
  m.def("distance_cost", &distance_cost, py::arg("weights"), py::arg("free_distance_m"));
  m.def("cost", &cost, py::arg("weights"), py::arg("free_distance_m"), py::arg("candidate_cam"),
        py::arg("reference_cam"), "Eq. 12.");

  // ---- the vehicle's path ----------------------------------------------------------------------
  py::class_<VehicleLimits> limits(m, "VehicleLimits", "What the avoider assumes of the vehicle.");
  kwargs_init<VehicleLimits>(limits);
  limits.def_readwrite("max_speed_mps", &VehicleLimits::max_speed_mps, "m/s")
      .def_readwrite("max_acceleration_mps2", &VehicleLimits::max_acceleration_mps2, "m/s^2")
      .def_readwrite("latency_s", &VehicleLimits::latency_s, "s")
      .def("validate", &VehicleLimits::validate);
  value_type<VehicleLimits>(limits);
  m.def("braking_distance_m", &braking_distance_m, py::arg("limits"), py::arg("speed_mps"));
  m.def("stopping_distance_m", &stopping_distance_m, py::arg("limits"), py::arg("speed_mps"), py::arg("radius_m"));
  m.def("path_offset_m", &path_offset_m, py::arg("limits"), py::arg("v0"), py::arg("direction"));

  // ---- the near-field memory -------------------------------------------------------------------
  py::class_<NearFieldConfig> near(m, "NearFieldConfig", "The memory of near obstacles across frames.");
  kwargs_init<NearFieldConfig>(near);
  near.def_readwrite("enabled", &NearFieldConfig::enabled)
      .def_readwrite("range_m", &NearFieldConfig::range_m, "m")
      .def_readwrite("max_age_s", &NearFieldConfig::max_age_s, "s")
      .def_readwrite("cell_size_m", &NearFieldConfig::cell_size_m, "m")
      .def_readwrite("capacity", &NearFieldConfig::capacity, "points")
      .def_readwrite("max_turn_rate_dps", &NearFieldConfig::max_turn_rate_dps, "deg/s, frames without a pose")
      .def_readwrite("max_age_without_pose_s", &NearFieldConfig::max_age_without_pose_s, "s, without any pose")
      .def("validate", &NearFieldConfig::validate);
  value_type<NearFieldConfig>(near);

  py::class_<RememberedPoint> point(m, "RememberedPoint", "One remembered obstacle point.");
  kwargs_init<RememberedPoint>(point);
  point.def_readwrite("p_world", &RememberedPoint::p_world, "m, world frame")
      .def_readwrite("widening_m", &RememberedPoint::widening_m, "m")
      .def_readwrite("time_s", &RememberedPoint::time_s, "s");
  value_type<RememberedPoint>(point);

  py::class_<NearFieldMemory>(m, "NearFieldMemory", "What the camera saw near the vehicle in earlier frames.")
      .def(py::init<const NearFieldConfig&>(), py::arg("config") = NearFieldConfig())
      .def("config", &NearFieldMemory::config)
      .def("reset", &NearFieldMemory::reset)
      .def(
          "update",
          [](NearFieldMemory& mem, const CameraPose& pose, double t, const DepthImage& filtered,
             const DisparityPyramid& pyramid, const StereoGeometry& g, int left, int right) {
            py::gil_scoped_release release;
            mem.update(pose, t, filtered, pyramid, g, left, right);
          },
          py::arg("pose"), py::arg("timestamp_s"), py::arg("filtered"), py::arg("pyramid"), py::arg("geometry"),
          py::arg("unseen_left") = 0, py::arg("unseen_right") = 0)
      .def("nearest_in_cylinder", &NearFieldMemory::nearest_in_cylinder, py::arg("u_cam"), py::arg("radius_m"),
           py::arg("max_distance_m"))
      .def(
          "kept_points_cam",
          [](const NearFieldMemory& mem) {
            const auto& pts = mem.kept_points_cam();
            py::array_t<double> out({static_cast<py::ssize_t>(pts.size()), py::ssize_t{3}});
            auto view = out.mutable_unchecked<2>();
            for (size_t k = 0; k < pts.size(); ++k) {
              for (py::ssize_t c = 0; c < 3; ++c) view(static_cast<py::ssize_t>(k), c) = pts[k](c);
            }
            return out;
          },
          "Points kept from earlier frames, camera frame of the last update: an N x 3 array (m).")
      .def("points", &NearFieldMemory::points, "Every remembered point (world frame), as RememberedPoints.");

  // ---- the selectors ---------------------------------------------------------------------------
  py::class_<Candidate> candidate(m, "Candidate", "A candidate ray pixel proposed by a selector.");
  kwargs_init<Candidate>(candidate);
  candidate.def_readwrite("x_px", &Candidate::x_px)
      .def_readwrite("y_px", &Candidate::y_px)
      .def_readwrite("level", &Candidate::level, "quadtree: pyramid level of the cell; ring: the step");
  value_type<Candidate>(candidate);

  py::class_<QuadtreeConfig> quadtree(m, "QuadtreeConfig", "Levels of the dark-region search.");
  kwargs_init<QuadtreeConfig>(quadtree);
  quadtree.def_readwrite("max_level", &QuadtreeConfig::max_level)
      .def_readwrite("min_level", &QuadtreeConfig::min_level)
      .def("validate", &QuadtreeConfig::validate, py::arg("pyramid_top_level"));
  value_type<QuadtreeConfig>(quadtree);
  m.def("is_dark", &is_dark, py::arg("d"), py::arg("geometry"), py::arg("decision_distance_m"));
  m.def("max_quadtree_candidates", &max_quadtree_candidates, py::arg("pyramid"), py::arg("config"));
  m.def(
      "quadtree_candidates",
      [](const DisparityPyramid& p, const StereoGeometry& g, double tau, const QuadtreeConfig& c) {
        std::vector<Candidate> out;
        {
          py::gil_scoped_release release;
          quadtree_candidates(p, g, tau, c, out);
        }
        return out;
      },
      py::arg("pyramid"), py::arg("geometry"), py::arg("decision_distance_m"), py::arg("config") = QuadtreeConfig(),
      "The dark cells' centres (§4.3.1), as a list of Candidates.");

  py::class_<RingConfig> ring(m, "RingConfig", "The ring search around the previous target (eq. 16-17).");
  kwargs_init<RingConfig>(ring);
  ring.def_readwrite("step1_spacing_px", &RingConfig::step1_spacing_px, "d1 (px)")
      .def_readwrite("step2_spacing_px", &RingConfig::step2_spacing_px, "d2 (px)")
      .def_readwrite("step1_radius_px", &RingConfig::step1_radius_px, "r1 (px)")
      .def_readwrite("step2_radius_px", &RingConfig::step2_radius_px, "r2 (px)")
      .def("validate", &RingConfig::validate);
  value_type<RingConfig>(ring);

  py::class_<RingPattern>(m, "RingPattern", "The offsets of both ring steps, sorted by distance.")
      .def(py::init<const RingConfig&>(), py::arg("config") = RingConfig())
      .def("config", &RingPattern::config)
      .def("offsets", &RingPattern::offsets, py::arg("step"))
      .def(
          "candidates",
          [](const RingPattern& r, int step, double x, double y, int width, int height) {
            std::vector<Candidate> out;
            r.candidates(step, x, y, width, height, out);
            return out;
          },
          py::arg("step"), py::arg("x_px"), py::arg("y_px"), py::arg("width"), py::arg("height"));

  py::class_<TrackerConfig> tracker(m, "TrackerConfig", "Pyramidal Lucas-Kanade parameters (§4.3.2).");
  kwargs_init<TrackerConfig>(tracker);
  tracker.def_readwrite("enabled", &TrackerConfig::enabled, "the avoider tracks the previous target")
      .def_readwrite("window_px", &TrackerConfig::window_px, "px")
      .def_readwrite("pyramid_levels", &TrackerConfig::pyramid_levels)
      .def_readwrite("max_iterations", &TrackerConfig::max_iterations)
      .def_readwrite("epsilon_px", &TrackerConfig::epsilon_px, "px")
      .def_readwrite("max_forward_backward_error_px", &TrackerConfig::max_forward_backward_error_px, "px; <= 0 off")
      .def("validate", &TrackerConfig::validate);
  value_type<TrackerConfig>(tracker);

  py::class_<TargetTracker>(m, "TargetTracker", "Tracks a point between consecutive gray images (eq. 15).")
      .def(py::init<const TrackerConfig&>(), py::arg("config") = TrackerConfig())
      .def(
          "push_frame",
          [](TargetTracker& t, py::handle gray) {
            const cv::Mat image = mat_from_array(gray, "TargetTracker.push_frame", Use::kRead);
            py::gil_scoped_release release;
            t.push_frame(image);
          },
          py::arg("gray"), "Makes a uint8 H x W image the current frame.")
      .def(
          "track",
          [](const TargetTracker& t, const Eigen::Vector2d& p) {
            py::gil_scoped_release release;
            return t.track(p);
          },
          py::arg("previous_px"), "Where the point of the previous frame is now; None when lost.")
      .def("has_previous", &TargetTracker::has_previous)
      .def("reset", &TargetTracker::reset);
}

}  // namespace dapy
