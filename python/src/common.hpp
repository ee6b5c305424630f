#pragma once
// Shared declarations of the Python module's sources (python/src/*.cpp).

#include <memory>
#include <mutex>
#include <string>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/core.hpp>

#include "depthavoid/depthavoid.hpp"

namespace py = pybind11;

namespace dapy {

// ---- NumPy <-> cv::Mat (numpy_mat.cpp) ---------------------------------------------------------

/// How an array may be used by the C++ side.
enum class Use {
  kRead,   ///< only read (inputs of process(), compute(), ...): any array is wrapped if its layout allows
  kWrite,  ///< may be written (a DepthImage): a read-only array is copied
};

/// A cv::Mat over the array's memory, without a copy when the layout allows it: 2-D (H×W, one
/// channel) or 3-D (H×W×C), a dtype OpenCV has (uint8, int8, uint16, int16, int32, float16,
/// float32, float64) in native byte order, elements (and channels) contiguous within a row, rows
/// at any positive stride that is a multiple of the element size. The Mat holds a reference to
/// the array (its UMatData releases it, under the GIL), so every copy of the Mat keeps the
/// NumPy memory alive. Other layouts are copied first (the copy is what the Mat holds); `copied`
/// says which happened. Anything that is not an ndarray is passed through numpy.asarray. Throws
/// depthavoid::Error naming `what` for a dtype or shape OpenCV cannot hold.
cv::Mat mat_from_array(py::handle object, const char* what, Use use, bool* copied = nullptr);

/// A NumPy array over the Mat's memory (no copy); the array keeps a Mat header, and so the
/// buffer, alive. 2-D Mats only; one channel gives H×W, more give H×W×C.
py::array array_from_mat(const cv::Mat& mat, bool writeable = true);

/// The DepthImage of an argument that is a DepthImage (shared, as C++ copies it) or an array
/// (wrapped as CV_16SC1 raw d values when it is int16; another dtype is refused by the library's
/// own check, with its message).
depthavoid::DepthImage depth_from_object(py::handle object, const char* what, Use use);

/// (width, height) from an optional Python pair; cv::Size() for None.
cv::Size size_from_object(py::handle object, const char* what);

// ---- helpers for value types (module.cpp) ----------------------------------------------------

/// __eq__ over every read-write property (NumPy arrays compared with array_equal, NaN equal).
py::object fields_equal(py::handle a, py::handle b);
/// "Name(field=value, ...)" over every read-write property.
std::string fields_repr(py::handle self);

/// Adds __eq__, __repr__, __copy__ and __deepcopy__ (both plain C++ copies) to a value type.
template <typename T, typename Class>
void value_type(Class& c) {
  c.def(
      "__eq__", [](py::handle a, py::handle b) { return fields_equal(a, b); }, py::is_operator());
  c.def("__repr__", [](py::handle self) { return fields_repr(self); });
  c.def("__copy__", [](const T& self) { return T(self); });
  c.def(
      "__deepcopy__", [](const T& self, py::handle) { return T(self); }, py::arg("memo"));
  c.attr("__hash__") = py::none();
}

/// A constructor taking the fields as keyword arguments, each set through its property (so
/// nested structs, enums and vectors convert as on assignment). An unknown name is an error.
template <typename T, typename Class>
void kwargs_init(Class& c) {
  c.def(py::init([](const py::kwargs& kwargs) {
          py::object obj = py::cast(T{});
          for (const auto& item : kwargs) {
            const std::string name = py::str(item.first);
            if (!py::hasattr(py::type::of(obj), name.c_str()) || name.rfind("_", 0) == 0) {
              throw py::type_error(std::string(py::str(py::type::of(obj).attr("__name__"))) +
                                   "() got an unexpected keyword argument '" + name + "'");
            }
            py::setattr(obj, item.first, item.second);
          }
          return obj.cast<T>();
        }),
        "Every field keeps its default unless given as a keyword argument.");
}

// ---- wrappers of classes that are not thread-safe -----------------------------------------------
// Their heavy calls run without the GIL; the mutex keeps two Python threads from running them on
// one object at once (the GIL is released before the mutex is taken, so that a thread waiting for
// it does not block the others).

struct PyStereoMatcher {
  PyStereoMatcher(const depthavoid::StereoGeometry& g, const depthavoid::StereoMatcherConfig& c)
      : geometry(g), matcher(g, c) {}
  depthavoid::StereoGeometry geometry;
  depthavoid::StereoMatcher matcher;
  std::mutex mutex;
};

// ---- the parts of the module ---------------------------------------------------------------
void bind_enums(py::module_& m);
void bind_geometry(py::module_& m);
void bind_depth(py::module_& m);
void bind_steps(py::module_& m);
void bind_stereo(py::module_& m);
void bind_avoider(py::module_& m);

}  // namespace dapy
