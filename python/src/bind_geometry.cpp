// StereoGeometry, camera pose and mounting, calibration files.

#include "common.hpp"

namespace dapy {

void bind_geometry(py::module_& m) {
  using namespace depthavoid;

  // ---- StereoGeometry ---------------------------------------------------------------------------
  py::class_<StereoGeometry> geometry(m, "StereoGeometry",
                                      "The rectified stereo camera: intrinsics of the left camera and the baseline "
                                      "(camera frame x right, y down, z forward; pixel (x, y) is the centre of "
                                      "column x, row y).");
  kwargs_init<StereoGeometry>(geometry);
  geometry.def_readwrite("focal_px", &StereoGeometry::focal_px, "focal length f (px)")
      .def_readwrite("cx_px", &StereoGeometry::cx_px, "principal point x (px)")
      .def_readwrite("cy_px", &StereoGeometry::cy_px, "principal point y (px)")
      .def_readwrite("baseline_m", &StereoGeometry::baseline_m, "baseline b (m)")
      .def_readwrite("doffs_px", &StereoGeometry::doffs_px, "right principal point x minus the left's (px)")
      .def_readwrite("width", &StereoGeometry::width, "image width (px)")
      .def_readwrite("height", &StereoGeometry::height, "image height (px)")
      .def_static("from_fov", &StereoGeometry::from_fov, py::arg("width"), py::arg("height"), py::arg("hfov_rad"),
                  py::arg("baseline_m"),
                  "Pinhole camera with the principal point at the image centre; f = (w/2) / tan(hfov/2).")
      .def("validate", &StereoGeometry::validate, "Raises depthavoid.Error naming the first field out of range.")
      .def("bf", &StereoGeometry::bf, "b*f (m*px)")
      .def("depth_from_disparity", &StereoGeometry::depth_from_disparity, py::arg("disparity_px"),
           "Depth (m) of a disparity (px); inf at or beyond infinity.")
      .def("disparity_from_depth", &StereoGeometry::disparity_from_depth, py::arg("depth_m"))
      .def("point_from_pixel", &StereoGeometry::point_from_pixel, py::arg("x_px"), py::arg("y_px"), py::arg("depth_m"),
           "Eq. 9: the point (m) at depth Z on the ray of pixel (x, y).")
      .def("pixel_from_point", &StereoGeometry::pixel_from_point, py::arg("p_cam"),
           "Eq. 1: the pixel of a point in front of the camera.")
      .def("ray_direction", &StereoGeometry::ray_direction, py::arg("x_px"), py::arg("y_px"),
           "Unit direction of the ray through pixel (x, y).")
      .def("contains", &StereoGeometry::contains, py::arg("x_px"), py::arg("y_px"))
      .def("scaled", &StereoGeometry::scaled, py::arg("new_width"), py::arg("new_height"),
           "The same camera at another resolution.");
  value_type<StereoGeometry>(geometry);

  py::class_<CameraPose> pose(m, "CameraPose",
                              "Pose of the left camera in a fixed world frame: p_world = R_world_cam p_cam + "
                              "t_world_cam.");
  kwargs_init<CameraPose>(pose);
  pose.def_readwrite("R_world_cam", &CameraPose::R_world_cam)
      .def_readwrite("t_world_cam", &CameraPose::t_world_cam, "m")
      .def("validate", &CameraPose::validate, py::arg("what") = "CameraPose");
  value_type<CameraPose>(pose);

  py::class_<CameraMount> mount(m, "CameraMount",
                                "How the camera sits on the vehicle, eq. 18: p_vehicle = R_vehicle_cam p_cam + "
                                "t_vehicle_cam.");
  kwargs_init<CameraMount>(mount);
  mount.def_readwrite("R_vehicle_cam", &CameraMount::R_vehicle_cam)
      .def_readwrite("t_vehicle_cam", &CameraMount::t_vehicle_cam, "m")
      .def_static("forward_looking_frd", &CameraMount::forward_looking_frd, py::arg("pitch_deg") = 0.0,
                  py::arg("t_vehicle_cam") = Eigen::Vector3d::Zero().eval(),
                  "A forward-looking camera on a forward-right-down (PX4) vehicle frame, pitched up by pitch_deg.")
      .def_static("forward_looking_flu", &CameraMount::forward_looking_flu, py::arg("pitch_deg") = 0.0,
                  py::arg("t_vehicle_cam") = Eigen::Vector3d::Zero().eval(),
                  "A forward-looking camera on a forward-left-up (ROS) vehicle frame, pitched up by pitch_deg.");
  value_type<CameraMount>(mount);

  // ---- calibration files --------------------------------------------------------------------
  py::class_<StereoRectifier>(m, "StereoRectifier",
                              "Undistortion and rectification maps of a calibrated rig (CV_32FC1 maps).")
      .def(py::init<>())
      .def_property_readonly("left_map_x", [](const StereoRectifier& r) { return array_from_mat(r.left_map_x, false); })
      .def_property_readonly("left_map_y", [](const StereoRectifier& r) { return array_from_mat(r.left_map_y, false); })
      .def_property_readonly("right_map_x",
                             [](const StereoRectifier& r) { return array_from_mat(r.right_map_x, false); })
      .def_property_readonly("right_map_y",
                             [](const StereoRectifier& r) { return array_from_mat(r.right_map_y, false); })
      .def(
          "rectify",
          [](const StereoRectifier& r, py::handle left_raw, py::handle right_raw) {
            const cv::Mat l = mat_from_array(left_raw, "StereoRectifier.rectify: left_raw", Use::kRead);
            const cv::Mat rr = mat_from_array(right_raw, "StereoRectifier.rectify: right_raw", Use::kRead);
            cv::Mat left, right;
            {
              py::gil_scoped_release release;
              r.rectify(l, rr, left, right);
            }
            return py::make_tuple(array_from_mat(left), array_from_mat(right));
          },
          py::arg("left_raw"), py::arg("right_raw"), "Remaps a raw pair to the rectified pair: (left, right).");

  py::class_<RectifiedRig>(m, "RectifiedRig", "A rig rectified: the rectified geometry and the maps.")
      .def(py::init<>())
      .def_readwrite("geometry", &RectifiedRig::geometry)
      .def_readwrite("rectifier", &RectifiedRig::rectifier);
  m.def(
      "rectify_rig",
      [](py::handle M1, py::handle D1, py::handle M2, py::handle D2, py::handle R, py::handle T, py::handle size,
         double alpha, double metres_per_t_unit, const std::string& what) {
        auto mat = [](py::handle a, const char* name) {
          // cv::stereoRectify wants 64-bit matrices; 1-D vectors become one row.
          py::array v = py::module_::import("numpy").attr("asarray")(a, py::arg("dtype") = "float64");
          if (v.ndim() == 1) v = v.attr("reshape")(1, -1);
          return mat_from_array(v, name, Use::kRead).clone();
        };
        const cv::Mat m1 = mat(M1, "rectify_rig: M1"), d1 = mat(D1, "rectify_rig: D1"), m2 = mat(M2, "rectify_rig: M2");
        const cv::Mat d2 = mat(D2, "rectify_rig: D2"), r = mat(R, "rectify_rig: R"), t = mat(T, "rectify_rig: T");
        const cv::Size s = size_from_object(size, "rectify_rig");
        py::gil_scoped_release release;
        return rectify_rig(m1, d1, m2, d2, r, t, s, alpha, metres_per_t_unit, what);
      },
      py::arg("M1"), py::arg("D1"), py::arg("M2"), py::arg("D2"), py::arg("R"), py::arg("T"), py::arg("image_size"),
      py::arg("alpha") = 0.0, py::arg("metres_per_t_unit") = 1.0, py::arg("what") = "rectify_rig",
      "Rectifies the rig of cv2.stereoCalibrate's outputs for images of image_size (width, height).");

  py::class_<Calibration>(m, "Calibration", "A calibration as read from a file.")
      .def(py::init<>())
      .def_readwrite("geometry", &Calibration::geometry)
      .def_readwrite("rectifier", &Calibration::rectifier, "StereoRectifier for a raw rig, None when rectified")
      .def_readwrite("format", &Calibration::format, "'middlebury', 'opencv-stereo' or 'depthavoid'")
      .def("__repr__", [](const Calibration& c) {
        return "Calibration(format=" + std::string(py::repr(py::str(c.format))) +
               ", geometry=" + fields_repr(py::cast(c.geometry)) +
               ", rectifier=" + (c.rectifier ? "StereoRectifier(...)" : "None") + ")";
      });

  m.attr("kMinBaselineM") = kMinBaselineM;
  m.attr("kMaxBaselineM") = kMaxBaselineM;
  m.attr("kFocalFactor") = kFocalFactor;
  m.def(
      "length_unit_from_string",
      [](const std::string& text, const std::string& what) { return length_unit_from_string(text, what.c_str()); },
      py::arg("text"), py::arg("what") = "unit", "'m' or 'mm' as a LengthUnit; depthavoid.Error otherwise.");
  m.def("read_middlebury_calibration", &read_middlebury_calibration, py::arg("path"),
        "Reads a Middlebury 2014 calib.txt as a StereoGeometry.");
  m.def(
      "read_opencv_stereo_calibration",
      [](const std::string& path, py::handle image_size, double alpha, LengthUnit unit) {
        const cv::Size size = size_from_object(image_size, "read_opencv_stereo_calibration");
        return read_opencv_stereo_calibration(path, size, alpha, unit);
      },
      py::arg("path"), py::arg("image_size") = py::none(), py::arg("alpha") = 0.0,
      py::arg("translation_unit") = LengthUnit::kMetre,
      "An OpenCV stereo calibration (M1 D1 M2 D2 R T) with rectification; image_size is (width, height) "
      "when the file has none.");
  m.def("read_geometry_yaml", &read_geometry_yaml, py::arg("path"), "The project's geometry YAML.");
  m.def("write_geometry_yaml", &write_geometry_yaml, py::arg("path"), py::arg("geometry"));
  m.def(
      "load_calibration",
      [](const std::string& path, py::handle image_size, LengthUnit unit) {
        const cv::Size size = size_from_object(image_size, "load_calibration");
        return load_calibration(path, size, unit);
      },
      py::arg("path"), py::arg("image_size") = py::none(), py::arg("translation_unit") = LengthUnit::kMetre,
      "Any of the three calibration formats, told apart by content; image_size is (width, height).");
}

}  // namespace dapy
