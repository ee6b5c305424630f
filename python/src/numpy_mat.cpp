// NumPy arrays as cv::Mat headers without a copy, and cv::Mat as NumPy arrays without a copy.

#include <cstdint>
#include <sstream>

#include "common.hpp"

namespace dapy {
namespace {

// The owner of a Mat made over a NumPy array's memory: its UMatData keeps a strong reference to
// the array (userdata) and drops it when the last Mat header sharing the memory goes. That may
// happen on any thread, with or without the GIL, so the GIL is taken for the decref.
class NumpyOwner final : public cv::MatAllocator {
 public:
  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data, size_t* step, cv::AccessFlag flags,
                         cv::UMatUsageFlags usage) const override {
    return cv::Mat::getStdAllocator()->allocate(dims, sizes, type, data, step, flags, usage);
  }
  bool allocate(cv::UMatData* u, cv::AccessFlag flags, cv::UMatUsageFlags usage) const override {
    return cv::Mat::getStdAllocator()->allocate(u, flags, usage);
  }
  void deallocate(cv::UMatData* u) const override {
    if (u == nullptr) return;
    auto* owner = static_cast<PyObject*>(u->userdata);
    u->userdata = nullptr;
    delete u;
    if (owner != nullptr && Py_IsInitialized()) {
      const PyGILState_STATE state = PyGILState_Ensure();
      Py_DECREF(owner);
      PyGILState_Release(state);
    }
  }
};

const NumpyOwner& numpy_owner() {
  static const NumpyOwner* owner = new NumpyOwner();  // never destroyed: Mats may outlive statics
  return *owner;
}

[[noreturn]] void fail(const char* what, const std::string& message) {
  throw depthavoid::Error(std::string(what) + ": " + message);
}

// The OpenCV depth of a NumPy dtype, or -1.
int cv_depth_of(const py::dtype& dt) {
  const char kind = dt.kind();
  const auto size = dt.itemsize();
  if (kind == 'u' && size == 1) return CV_8U;
  if (kind == 'i' && size == 1) return CV_8S;
  if (kind == 'u' && size == 2) return CV_16U;
  if (kind == 'i' && size == 2) return CV_16S;
  if (kind == 'i' && size == 4) return CV_32S;
  if (kind == 'f' && size == 2) return CV_16F;
  if (kind == 'f' && size == 4) return CV_32F;
  if (kind == 'f' && size == 8) return CV_64F;
  return -1;
}

py::dtype dtype_of(int depth) {
  switch (depth) {
    case CV_8U: return py::dtype("uint8");
    case CV_8S: return py::dtype("int8");
    case CV_16U: return py::dtype("uint16");
    case CV_16S: return py::dtype("int16");
    case CV_32S: return py::dtype("int32");
    case CV_16F: return py::dtype("float16");
    case CV_32F: return py::dtype("float32");
    case CV_64F: return py::dtype("float64");
    default: break;
  }
  throw depthavoid::Error("an OpenCV image of depth " + std::to_string(depth) + " has no NumPy dtype");
}

// Whether the array's memory can be a cv::Mat as it is; its row step when it can.
bool wrappable(const py::array& a, int cn, size_t& row_step) {
  const auto itemsize = static_cast<py::ssize_t>(a.itemsize());
  const py::ssize_t rows = a.shape(0), cols = a.shape(1);
  const py::ssize_t pixel = itemsize * cn;
  if (!py::bool_(a.dtype().attr("isnative"))) return false;
  if (reinterpret_cast<std::uintptr_t>(a.data()) % static_cast<std::uintptr_t>(itemsize) != 0) return false;
  if (a.ndim() == 3 && cn > 1 && a.strides(2) != itemsize) return false;
  if (cols > 1 && a.strides(1) != pixel) return false;
  if (rows == 1) {
    row_step = static_cast<size_t>(cols * pixel);
    return true;
  }
  const py::ssize_t step = a.strides(0);
  if (step < cols * pixel || step % itemsize != 0) return false;
  row_step = static_cast<size_t>(step);
  return true;
}

}  // namespace

cv::Mat mat_from_array(py::handle object, const char* what, Use use, bool* copied) {
  py::module_ np = py::module_::import("numpy");
  py::array a = py::isinstance<py::array>(object) ? py::reinterpret_borrow<py::array>(object)
                                                  : py::array(np.attr("asarray")(object));
  if (copied != nullptr) *copied = false;
  const int depth = cv_depth_of(a.dtype());
  if (depth < 0) {
    fail(what, "a NumPy array of dtype " + std::string(py::str(a.dtype())) +
                   " has no OpenCV equivalent (uint8, int8, uint16, int16, int32, float16, float32 or float64)");
  }
  if (a.ndim() != 2 && a.ndim() != 3) {
    fail(what, "expected a 2-D (H x W) or 3-D (H x W x C) array, got " + std::to_string(a.ndim()) + " dimensions");
  }
  const int cn = a.ndim() == 3 ? static_cast<int>(a.shape(2)) : 1;
  if (cn < 1 || cn > CV_CN_MAX) {
    fail(what, "an image must have 1 to " + std::to_string(CV_CN_MAX) + " channels, got " + std::to_string(cn));
  }
  if (a.shape(0) > INT32_MAX || a.shape(1) > INT32_MAX) fail(what, "the array is too large for an OpenCV image");
  const int rows = static_cast<int>(a.shape(0)), cols = static_cast<int>(a.shape(1));
  if (rows == 0 || cols == 0) return cv::Mat();

  size_t step = 0;
  if (!wrappable(a, cn, step) || (use == Use::kWrite && !a.writeable())) {
    // A C-contiguous, native, writeable copy: always wrappable.
    a = py::array(np.attr("array")(a, py::arg("dtype") = a.dtype().attr("newbyteorder")("="), py::arg("order") = "C",
                                   py::arg("copy") = true));
    if (copied != nullptr) *copied = true;
    if (!wrappable(a, cn, step)) fail(what, "could not lay the array out for OpenCV");
  }
  cv::Mat m(rows, cols, CV_MAKETYPE(depth, cn), const_cast<void*>(a.data()), step);
  auto* u = new cv::UMatData(&numpy_owner());
  u->data = u->origdata = static_cast<uchar*>(const_cast<void*>(a.data()));
  u->size = step * static_cast<size_t>(rows);
  u->userdata = a.inc_ref().ptr();  // released by NumpyOwner::deallocate
  u->refcount = 0;
  m.u = u;
  m.addref();
  return m;
}

py::array array_from_mat(const cv::Mat& mat, bool writeable) {
  if (mat.dims > 2) throw depthavoid::Error("only 2-D OpenCV images become NumPy arrays");
  const py::dtype dt = dtype_of(mat.depth());
  const auto rows = static_cast<py::ssize_t>(mat.rows), cols = static_cast<py::ssize_t>(mat.cols);
  const auto cn = static_cast<py::ssize_t>(mat.channels());
  const auto esz1 = static_cast<py::ssize_t>(mat.elemSize1());
  std::vector<py::ssize_t> shape{rows, cols}, strides{static_cast<py::ssize_t>(mat.step[0]), esz1 * cn};
  if (cn > 1) {
    shape.push_back(cn);
    strides.push_back(esz1);
  }
  if (mat.empty()) {
    shape[0] = shape[1] = 0;
    return py::array(dt, shape);
  }
  auto* keep = new cv::Mat(mat);  // shares the buffer, so the array keeps it alive
  py::capsule base(keep, [](void* p) { delete static_cast<cv::Mat*>(p); });
  py::array out(dt, shape, strides, keep->data, base);
  if (!writeable) out.attr("flags").attr("writeable") = false;
  return out;
}

depthavoid::DepthImage depth_from_object(py::handle object, const char* what, Use use) {
  if (py::isinstance<depthavoid::DepthImage>(object)) return object.cast<depthavoid::DepthImage>();
  return depthavoid::DepthImage(mat_from_array(object, what, use));
}

cv::Size size_from_object(py::handle object, const char* what) {
  if (object.is_none()) return cv::Size();
  std::pair<int, int> pair;
  try {
    pair = object.cast<std::pair<int, int>>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(what) + ": the image size must be a pair (width, height) of integers");
  }
  if (pair.first < 0 || pair.second < 0) {
    std::ostringstream s;
    s << what << ": the image size (" << pair.first << ", " << pair.second << ") must not be negative";
    throw depthavoid::Error(s.str());
  }
  return cv::Size(pair.first, pair.second);
}

}  // namespace dapy
