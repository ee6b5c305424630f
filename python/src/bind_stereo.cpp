// Stereo matching (OpenCV SGBM / BM), the rectification check, images and sequences on disk.

#include <memory>
#include <mutex>

#include "common.hpp"

namespace dapy {
namespace {

using namespace depthavoid;

// A sequence on disk: next() reads (and for pairs matches) a frame, without the GIL.
template <typename Sequence>
struct PySequence {
  template <typename... Args>
  explicit PySequence(Args&&... args) : sequence(std::forward<Args>(args)...) {}
  Sequence sequence;
  std::mutex mutex;

  std::optional<StereoFrame> next() {
    StereoFrame frame;
    bool got = false;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex);
      got = sequence.next(frame);
    }
    if (!got) return std::nullopt;
    return frame;
  }
};

template <typename Sequence, typename Class>
void sequence_methods(Class& c) {
  c.def("next", &PySequence<Sequence>::next, "The next frame, or None at the end.")
      .def("__iter__", [](py::object self) { return self; })
      .def("__next__",
           [](PySequence<Sequence>& s) {
             std::optional<StereoFrame> f = s.next();
             if (!f) throw py::stop_iteration();
             return *f;
           })
      .def("__len__", [](PySequence<Sequence>& s) { return s.sequence.size(); })
      .def_property_readonly("geometry", [](PySequence<Sequence>& s) { return s.sequence.geometry(); });
}

}  // namespace

void bind_stereo(py::module_& m) {
  py::class_<StereoMatcherConfig> config(m, "StereoMatcherConfig",
                                         "Every parameter of the OpenCV matchers; zeros mean 'derive from the "
                                         "geometry' (resolved()).");
  kwargs_init<StereoMatcherConfig>(config);
  config.def_readwrite("algorithm", &StereoMatcherConfig::algorithm)
      .def_readwrite("nearest_distance_m", &StereoMatcherConfig::nearest_distance_m, "m; 0: width/8 disparities")
      .def_readwrite("num_disparities", &StereoMatcherConfig::num_disparities, "px, multiple of 16; 0: derived")
      .def_readwrite("min_disparity", &StereoMatcherConfig::min_disparity, "px")
      .def_readwrite("block_size", &StereoMatcherConfig::block_size, "px, odd; 0: derived")
      .def_readwrite("p1", &StereoMatcherConfig::p1)
      .def_readwrite("p2", &StereoMatcherConfig::p2)
      .def_readwrite("disp12_max_diff", &StereoMatcherConfig::disp12_max_diff, "px; -1 off")
      .def_readwrite("pre_filter_cap", &StereoMatcherConfig::pre_filter_cap)
      .def_readwrite("uniqueness_ratio", &StereoMatcherConfig::uniqueness_ratio, "%")
      .def_readwrite("speckle_window_size", &StereoMatcherConfig::speckle_window_size, "px; 0 off")
      .def_readwrite("speckle_range", &StereoMatcherConfig::speckle_range)
      .def_readwrite("sgbm_full_dp", &StereoMatcherConfig::sgbm_full_dp)
      .def_readwrite("bm_texture_threshold", &StereoMatcherConfig::bm_texture_threshold)
      .def_readwrite("min_texture", &StereoMatcherConfig::min_texture, "gray levels; 0 off")
      .def_readwrite("lr_max_difference_px", &StereoMatcherConfig::lr_max_difference_px, "px; <= 0 off")
      .def_readwrite("disparity_sigma_px", &StereoMatcherConfig::disparity_sigma_px, "px; the matcher's uncertainty")
      .def("validate", &StereoMatcherConfig::validate)
      .def_static("outdoor_sky", &StereoMatcherConfig::outdoor_sky, "The defaults with min_texture 1.")
      .def("resolved", &StereoMatcherConfig::resolved, py::arg("geometry"),
           "A copy with every derived (zero) field filled in for the geometry.");
  value_type<StereoMatcherConfig>(config);

  py::class_<StereoMatcher::Removed> removed(m, "MatcherRemoved", "What the last compute() removed (pixels).");
  kwargs_init<StereoMatcher::Removed>(removed);
  removed.def_readwrite("weak_texture", &StereoMatcher::Removed::weak_texture)
      .def_readwrite("left_right", &StereoMatcher::Removed::left_right);
  value_type<StereoMatcher::Removed>(removed);

  py::class_<StereoMatcher::UnmatchedColumns> columns(m, "UnmatchedColumns",
                                                      "Columns at the borders the matcher never matches (px).");
  kwargs_init<StereoMatcher::UnmatchedColumns>(columns);
  columns.def_readwrite("left", &StereoMatcher::UnmatchedColumns::left)
      .def_readwrite("right", &StereoMatcher::UnmatchedColumns::right);
  value_type<StereoMatcher::UnmatchedColumns>(columns);

  py::class_<PyStereoMatcher>(m, "StereoMatcher",
                              "OpenCV StereoSGBM / StereoBM on rectified pairs. compute() releases the GIL; one "
                              "matcher runs one compute() at a time.")
      .def(py::init<const StereoGeometry&, const StereoMatcherConfig&>(), py::arg("geometry"),
           py::arg("config") = StereoMatcherConfig())
      .def(
          "compute",
          [](PyStereoMatcher& self, py::handle left, py::handle right) {
            const cv::Mat l = mat_from_array(left, "StereoMatcher.compute: left", Use::kRead);
            const cv::Mat r = mat_from_array(right, "StereoMatcher.compute: right", Use::kRead);
            DepthImage out;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(self.mutex);
              out = self.matcher.compute(l, r);
            }
            return out;
          },
          py::arg("left"), py::arg("right"),
          "The DepthImage of a rectified pair (uint8 gray or BGR arrays of the geometry's size).")
      .def(
          "last_removed",
          [](PyStereoMatcher& self) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.matcher.last_removed();
          },
          "What the last compute() removed.")
      .def_property_readonly(
          "config", [](const PyStereoMatcher& self) { return self.matcher.config(); }, "The matcher's config (a copy).")
      .def_property_readonly("geometry", [](const PyStereoMatcher& self) { return self.geometry; })
      .def(
          "unmatched_columns", [](const PyStereoMatcher& self) { return self.matcher.unmatched_columns(); },
          "The blind columns; give them to AvoiderConfig.unseen_left_columns / unseen_right_columns.");

  m.def(
      "invalidate_left_right_inconsistent",
      [](DepthImage& left_depth, const DepthImage& right_depth, double max_difference_px, int right_blind_columns) {
        py::gil_scoped_release release;
        return invalidate_left_right_inconsistent(left_depth, right_depth, max_difference_px, right_blind_columns);
      },
      py::arg("left_depth"), py::arg("right_depth"), py::arg("max_difference_px"), py::arg("right_blind_columns"));
  m.def(
      "invalidate_weak_texture",
      [](DepthImage& depth, py::handle left, int window, double min_texture) {
        const cv::Mat image = mat_from_array(left, "invalidate_weak_texture: left", Use::kRead);
        py::gil_scoped_release release;
        return invalidate_weak_texture(depth, image, window, min_texture);
      },
      py::arg("depth"), py::arg("left"), py::arg("window"), py::arg("min_texture"));
  m.def(
      "vertical_disparity_px",
      [](py::handle left, py::handle right) {
        const cv::Mat l = mat_from_array(left, "vertical_disparity_px: left", Use::kRead);
        const cv::Mat r = mat_from_array(right, "vertical_disparity_px: right", Use::kRead);
        py::gil_scoped_release release;
        return vertical_disparity_px(l, r);
      },
      py::arg("left"), py::arg("right"), "Median vertical offset (px) of matched features; NaN with < 10 matches.");
  m.def(
      "check_rectified_pair",
      [](py::handle left, py::handle right, double max_vertical_px) {
        const cv::Mat l = mat_from_array(left, "check_rectified_pair: left", Use::kRead);
        const cv::Mat r = mat_from_array(right, "check_rectified_pair: right", Use::kRead);
        py::gil_scoped_release release;
        check_rectified_pair(l, r, max_vertical_px);
      },
      py::arg("left"), py::arg("right"), py::arg("max_vertical_px") = 1.5,
      "Raises depthavoid.Error unless the pair is rectified within max_vertical_px.");
  m.def(
      "read_image", [](const std::string& path) { return array_from_mat(read_image(path)); }, py::arg("path"),
      "An 8-bit image file as cv2.imread(path, cv2.IMREAD_UNCHANGED) reads it; depthavoid.Error when missing.");

  py::class_<StereoFrame>(m, "StereoFrame", "One frame of a stereo source.")
      .def(py::init<>())
      .def_property(
          "left", [](const StereoFrame& f) { return array_from_mat(f.left); },
          [](StereoFrame& f, py::handle a) { f.left = mat_from_array(a, "StereoFrame.left", Use::kRead); },
          "rectified left image (uint8 gray or BGR), a view")
      .def_property(
          "depth", [](const StereoFrame& f) { return f.depth; },
          [](StereoFrame& f, py::handle d) { f.depth = depth_from_object(d, "StereoFrame.depth", Use::kRead); },
          "DepthImage of the left image")
      .def_readwrite("timestamp_s", &StereoFrame::timestamp_s, "s");

  using PairSequence = PySequence<ImagePairSequence>;
  py::class_<PairSequence> pairs(m, "ImagePairSequence",
                                 "DIR/left/* and DIR/right/* with the same names, matched frame by frame; iterable.");
  pairs.def(py::init([](const std::string& dir, const StereoGeometry& g, const StereoMatcherConfig& c, double fps,
                        std::optional<StereoRectifier> rectifier) {
              return std::make_unique<PairSequence>(dir, g, c, fps, std::move(rectifier));
            }),
            py::arg("dir"), py::arg("geometry"), py::arg("matcher") = StereoMatcherConfig(), py::arg("fps") = 10.0,
            py::arg("rectifier") = py::none());
  sequence_methods<ImagePairSequence>(pairs);

  using DepthSequence = PySequence<DepthFileSequence>;
  py::class_<DepthSequence> depths(m, "DepthFileSequence",
                                   "DIR/depth/* (.pfm, .png KITTI, .dimg) and optional DIR/left/<stem>.png; iterable.");
  depths.def(py::init([](const std::string& dir, const StereoGeometry& g, double fps) {
               return std::make_unique<DepthSequence>(dir, g, fps);
             }),
             py::arg("dir"), py::arg("geometry"), py::arg("fps") = 10.0);
  sequence_methods<DepthFileSequence>(depths);
}

}  // namespace dapy
