// DepthImage (int16 d = 16*delta) and its conversions from and to NumPy.

#include <cstdint>
#include <limits>

#include "common.hpp"

namespace dapy {

void bind_depth(py::module_& m) {
  using namespace depthavoid;

  py::class_<MetricDepthOptions> options(m, "MetricDepthOptions", "How metric depth is read.");
  kwargs_init<MetricDepthOptions>(options);
  options
      .def_readwrite("infinity_code", &MetricDepthOptions::infinity_code,
                     "a raw value meaning 'beyond range' (uint16 count or float metres); NaN: none")
      .def_readwrite("metres_per_count", &MetricDepthOptions::metres_per_count, "metres per uint16 count")
      .def("validate", &MetricDepthOptions::validate);
  value_type<MetricDepthOptions>(options);

  py::class_<DepthImage> depth(m, "DepthImage", R"doc(
The int16 depth image d(x, y) of the paper (eq. 4): d < 0 invalid, d == 0 infinitely far (sky),
d > 0 disparity d/16 px.

DepthImage(array) wraps a 2-D int16 NumPy array without a copy when its rows are element-contiguous
(C-contiguous, or a column slice of one) and it is writeable; the DepthImage keeps the array alive
and writes (remove_specks, detect_sky) go to the array. Other layouts are copied. array() and
numpy.asarray(depth) view the pixels without a copy. Copies of a DepthImage share the pixels
(copy.copy), clone() and copy.deepcopy copy them.)doc");
  depth.def(py::init<>(), "An empty image.")
      .def(py::init([](int width, int height, std::int16_t fill) { return DepthImage(width, height, fill); }),
           py::arg("width"), py::arg("height"), py::arg("fill") = DepthImage::kInvalid,
           "A width x height image filled with `fill` (invalid by default).")
      .def(py::init([](py::handle raw) { return DepthImage(mat_from_array(raw, "DepthImage", Use::kWrite)); }),
           py::arg("raw"), "Wraps raw d values (a 2-D int16 array), without a copy where the layout allows.")
      .def_readonly_static("kInvalid", &DepthImage::kInvalid)
      .def_readonly_static("kInfinity", &DepthImage::kInfinity)
      .def_readonly_static("kSubpixel", &DepthImage::kSubpixel)
      .def_static(
          "from_raw",
          [](py::handle raw) { return DepthImage(mat_from_array(raw, "DepthImage.from_raw", Use::kWrite)); },
          py::arg("raw"), "The same as DepthImage(raw).")
      .def_static(
          "from_matcher",
          [](py::handle output, int min_disparity, double doffs_px) {
            return DepthImage::from_matcher(mat_from_array(output, "DepthImage.from_matcher", Use::kRead),
                                            min_disparity, doffs_px);
          },
          py::arg("matcher_output"), py::arg("min_disparity") = 0, py::arg("doffs_px") = 0.0,
          "OpenCV matcher output (int16, 16*delta; e.g. cv2.StereoSGBM.compute). Shares the array when nothing "
          "changes (min_disparity 0, doffs 0), else a changed copy.")
      .def_static(
          "from_disparity",
          [](py::handle disparity) {
            return DepthImage::from_disparity(mat_from_array(disparity, "DepthImage.from_disparity", Use::kRead));
          },
          py::arg("disparity_px"), "Float disparity in px (float32 or float64); non-finite or negative: invalid.")
      .def_static(
          "from_metric_depth",
          [](py::handle depth_m, const StereoGeometry& g, const MetricDepthOptions& opts) {
            return DepthImage::from_metric_depth(mat_from_array(depth_m, "DepthImage.from_metric_depth", Use::kRead), g,
                                                 opts);
          },
          py::arg("depth"), py::arg("geometry"), py::arg("options") = MetricDepthOptions(),
          "Metric depth: float32 metres or uint16 counts (options.metres_per_count).")
      .def_static(
          "from_kitti",
          [](py::handle kitti) {
            return DepthImage::from_kitti(mat_from_array(kitti, "DepthImage.from_kitti", Use::kRead));
          },
          py::arg("kitti_u16"), "KITTI's 16-bit encoding (uint16, 256*delta, 0 invalid).")
      .def(
          "to_disparity",
          [](const DepthImage& d, float invalid_value) { return array_from_mat(d.to_disparity(invalid_value)); },
          py::arg("invalid_value") = std::numeric_limits<float>::infinity(),
          "Float32 disparity in px; invalid pixels become invalid_value, infinitely far 0.")
      .def(
          "to_metric_depth",
          [](const DepthImage& d, const StereoGeometry& g) { return array_from_mat(d.to_metric_depth(g)); },
          py::arg("geometry"), "Float32 metres: invalid NaN, infinitely far inf.")
      .def(
          "to_kitti", [](const DepthImage& d) { return array_from_mat(d.to_kitti()); }, "KITTI's uint16 encoding.")
      .def_static("load", &load_depth_image, py::arg("path"),
                  "load_depth_image(path): by extension, .pfm, .png (KITTI 16-bit) or .dimg.")
      .def(
          "save", [](const DepthImage& d, const std::string& path) { save_depth_image(path, d); }, py::arg("path"),
          "save_depth_image(path, self)")
      .def("empty", &DepthImage::empty)
      .def_property_readonly("width", &DepthImage::width)
      .def_property_readonly("height", &DepthImage::height)
      .def_property_readonly(
          "shape", [](const DepthImage& d) { return py::make_tuple(d.height(), d.width()); },
          "(height, width), as NumPy's")
      .def(
          "at",
          [](const DepthImage& d, int x, int y) {
            if (x < 0 || y < 0 || x >= d.width() || y >= d.height()) {
              throw py::index_error("DepthImage.at: pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                                    ") is outside the " + std::to_string(d.width()) + "x" + std::to_string(d.height()) +
                                    " image");
            }
            return d.at(x, y);
          },
          py::arg("x"), py::arg("y"), "The raw d of column x, row y.")
      .def(
          "array", [](const DepthImage& d) { return array_from_mat(d.mat()); },
          "The pixels as an H x W int16 NumPy array, without a copy (writes change the image).")
      .def(
          "__array__",
          [](const DepthImage& d, py::object dtype, py::object copy) {
            py::object a = array_from_mat(d.mat());
            if (!dtype.is_none()) a = a.attr("astype")(dtype, py::arg("copy") = false);
            if (!copy.is_none() && py::bool_(copy)) a = a.attr("copy")();
            return a;
          },
          py::arg("dtype") = py::none(), py::arg("copy") = py::none())
      .def(
          "data_address", [](const DepthImage& d) { return reinterpret_cast<std::uintptr_t>(d.mat().data); },
          "The address of pixel (0, 0), to check that no copy was made.")
      .def("clone", &DepthImage::clone, "A deep copy.")
      .def("__copy__", [](const DepthImage& d) { return DepthImage(d); })
      .def(
          "__deepcopy__", [](const DepthImage& d, py::handle) { return d.clone(); }, py::arg("memo"))
      .def_static(
          "apply_matcher_rules",
          [](DepthImage& d, int min_disparity, double doffs_px) {
            DepthImage::apply_matcher_rules(d, min_disparity, doffs_px);
          },
          py::arg("depth"), py::arg("min_disparity"), py::arg("doffs_px"), "from_matcher's rules, in place.")
      .def_static("is_valid", &DepthImage::is_valid, py::arg("d"))
      .def_static("is_infinitely_far", &DepthImage::is_infinitely_far, py::arg("d"))
      .def_static("disparity_px", &DepthImage::disparity_px, py::arg("d"))
      .def("__repr__", [](const DepthImage& d) {
        return d.empty() ? std::string("DepthImage(empty)")
                         : "DepthImage(" + std::to_string(d.width()) + "x" + std::to_string(d.height()) + ")";
      });

  py::class_<MetricDepthCounts> counts(m, "MetricDepthCounts", "What one metric depth conversion did (pixels).");
  kwargs_init<MetricDepthCounts>(counts);
  counts.def_readwrite("invalid", &MetricDepthCounts::invalid)
      .def_readwrite("infinitely_far", &MetricDepthCounts::infinitely_far)
      .def_readwrite("clamped_near", &MetricDepthCounts::clamped_near);
  value_type<MetricDepthCounts>(counts);

  py::class_<MetricDepthConverter>(m, "MetricDepthConverter",
                                   "Metric depth to d, rounded toward the larger disparity (a table for uint16).")
      .def(py::init<const StereoGeometry&, const MetricDepthOptions&>(), py::arg("geometry"),
           py::arg("options") = MetricDepthOptions())
      .def(
          "convert",
          [](const MetricDepthConverter& c, py::handle depth_m, py::object out) {
            const cv::Mat in = mat_from_array(depth_m, "MetricDepthConverter.convert", Use::kRead);
            DepthImage target = out.is_none() ? DepthImage() : out.cast<DepthImage>();
            MetricDepthCounts n;
            {
              py::gil_scoped_release release;
              n = c.convert(in, target);
            }
            return py::make_tuple(target, n);
          },
          py::arg("depth"), py::arg("out") = py::none(),
          "Converts into `out` (a DepthImage, reused when its size fits) or a new image: (depth_image, counts).")
      .def_property_readonly("geometry", &MetricDepthConverter::geometry)
      .def_property_readonly("options", &MetricDepthConverter::options);

  m.def("load_depth_image", &load_depth_image, py::arg("path"),
        "A depth file by extension: .pfm (float disparity), .png (KITTI 16-bit), .dimg (lossless).");
  m.def("save_depth_image", &save_depth_image, py::arg("path"), py::arg("depth"),
        "By extension, as load_depth_image(); PFM keeps invalid as inf and infinitely far as 0.");
  m.def("read_dimg", &read_dimg, py::arg("path"), "The project's lossless .dimg file.");
  m.def("write_dimg", &write_dimg, py::arg("path"), py::arg("depth"));
  m.def(
      "read_pfm", [](const std::string& path) { return array_from_mat(read_pfm(path)); }, py::arg("path"),
      "A grayscale PFM file as a float32 array, top row first.");
  m.def(
      "write_pfm",
      [](const std::string& path, py::handle image) {
        write_pfm(path, mat_from_array(image, "write_pfm", Use::kRead));
      },
      py::arg("path"), py::arg("image"), "Writes a float32 array as a little-endian grayscale PFM.");
}

}  // namespace dapy
