// The Python module `depthavoid`: pybind11 bindings of the depthavoid library (docs/python.md).

#include <vector>

#include "common.hpp"

namespace dapy {
namespace {

// The read-write properties of a bound type, in definition order (base classes first).
std::vector<std::string> field_names(py::handle type) {
  std::vector<std::string> names;
  py::object property = py::module_::import("builtins").attr("property");
  py::tuple mro = type.attr("__mro__");
  for (size_t k = mro.size(); k-- > 0;) {
    py::dict members = py::dict(mro[k].attr("__dict__"));
    for (const auto& item : members) {
      if (py::isinstance(item.second, property) && !item.second.attr("fset").is_none()) {
        names.push_back(py::str(item.first));
      }
    }
  }
  return names;
}

}  // namespace

py::object fields_equal(py::handle a, py::handle b) {
  if (!py::isinstance(b, py::type::of(a))) return py::reinterpret_borrow<py::object>(Py_NotImplemented);
  py::module_ np = py::module_::import("numpy");
  for (const std::string& name : field_names(py::type::of(a))) {
    py::object x = a.attr(name.c_str()), y = b.attr(name.c_str());
    if (py::isinstance<py::array>(x) || py::isinstance<py::array>(y)) {
      if (!py::bool_(np.attr("array_equal")(x, y, py::arg("equal_nan") = true))) return py::bool_(false);
    } else if (!x.equal(y)) {
      return py::bool_(false);
    }
  }
  return py::bool_(true);
}

std::string fields_repr(py::handle self) {
  std::string out = py::str(py::type::of(self).attr("__name__"));
  out += "(";
  bool first = true;
  for (const std::string& name : field_names(py::type::of(self))) {
    py::object v = self.attr(name.c_str());
    std::string text;
    if (py::isinstance<py::array>(v)) {
      const py::array a = py::reinterpret_borrow<py::array>(v);
      // Vectors and matrices in full, images by their shape.
      text = a.size() <= 16 ? std::string(py::repr(v.attr("tolist")()))
                            : "array(shape=" + std::string(py::repr(v.attr("shape"))) +
                                  ", dtype=" + std::string(py::str(v.attr("dtype"))) + ")";
    } else {
      text = py::repr(v);
    }
    out += (first ? "" : ", ") + name + "=" + text;
    first = false;
  }
  return out + ")";
}

void bind_enums(py::module_& m) {
  using namespace depthavoid;
  py::enum_<CorridorModel>(m, "CorridorModel", "The corridor rule (corridor.hpp): safe (free means seen) or paper.")
      .value("safe", CorridorModel::kSafe)
      .value("paper", CorridorModel::kPaper);
  py::enum_<SkyRule>(m, "SkyRule",
                     "The sky rule (sky_detector.hpp): evidence (default), edge_bounded or paper (eq. 6-8).")
      .value("paper", SkyRule::kPaper)
      .value("edge_bounded", SkyRule::kEdgeBounded)
      .value("evidence", SkyRule::kEvidence);
  py::enum_<SpeckRule>(m, "SpeckRule",
                       "The speck rule (speck_filter.hpp): obstacle_size (default) or paper (every small segment).")
      .value("paper", SpeckRule::kPaper)
      .value("obstacle_size", SpeckRule::kObstacleSize);
  py::enum_<Connectivity>(m, "Connectivity", "Neighbours of speck removal: four or eight (int() gives 4 or 8).")
      .value("four", Connectivity::kFour)
      .value("eight", Connectivity::kEight);
  py::enum_<MatcherAlgorithm>(m, "MatcherAlgorithm", "OpenCV's StereoSGBM or StereoBM.")
      .value("sgbm", MatcherAlgorithm::kSGBM)
      .value("bm", MatcherAlgorithm::kBM);
  py::enum_<DecisionSource>(m, "DecisionSource", "Which step of the decision chose the target (the JSON's source).")
      .value("goal", DecisionSource::kGoal)
      .value("velocity", DecisionSource::kVelocity)
      .value("tracked", DecisionSource::kTracked)
      .value("ring", DecisionSource::kRing)
      .value("quadtree", DecisionSource::kQuadtree)
      .value("hover", DecisionSource::kHover);
  py::enum_<YawHint>(m, "YawHint", "Which way to yaw while hovering (the JSON's yaw_hint).")
      .value("none", YawHint::kNone)
      .value("left", YawHint::kLeft)
      .value("right", YawHint::kRight);
  py::enum_<LengthUnit>(m, "LengthUnit", "The unit of an OpenCV stereo calibration's T: metre or millimetre.")
      .value("metre", LengthUnit::kMetre)
      .value("millimetre", LengthUnit::kMillimetre);
  py::enum_<CellOutcome>(m, "CellOutcome", "What the pyramid search did with a cell it visited.")
      .value("not_nearer", CellOutcome::kNotNearer)
      .value("outside", CellOutcome::kOutside)
      .value("inside", CellOutcome::kInside)
      .value("split", CellOutcome::kSplit);
}

}  // namespace dapy

PYBIND11_MODULE(depthavoid, m) {
  m.doc() =
      "depthavoid: reactive obstacle avoidance from stereo depth images (Python bindings of the C++ "
      "library; docs/python.md).";
  m.attr("__version__") = depthavoid::kVersion;
  py::register_exception<depthavoid::Error>(m, "Error", PyExc_ValueError);
  m.attr("Error").attr("__doc__") =
      "depthavoid::Error: bad input (a config field out of range, a wrong image size or type, an "
      "unreadable file). A ValueError; the message is the library's, starting with 'depthavoid: '.";
  dapy::bind_enums(m);
  dapy::bind_geometry(m);
  dapy::bind_depth(m);
  dapy::bind_steps(m);
  dapy::bind_stereo(m);
  dapy::bind_avoider(m);
}
