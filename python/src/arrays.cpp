#include "arrays.h"

#include <cstring>

#include "errors.h"

namespace lwit_py {
namespace {

std::string shape_of(std::initializer_list<py::ssize_t> shape) {
  std::string s = "(";
  std::size_t i = 0;
  for (py::ssize_t d : shape) {
    s += d < 0 ? std::string("n") : std::to_string(d);
    if (++i < shape.size() || shape.size() == 1) s += ", ";
  }
  if (shape.size() == 1) s.resize(s.size() - 1);  // "(n,)"
  return s + ")";
}

py::array checked(const py::handle& obj, const std::string& where, std::initializer_list<py::ssize_t> shape,
                  const char* kinds, const char* expected) {
  py::array a;
  if (py::isinstance<py::array>(obj)) {
    a = py::reinterpret_borrow<py::array>(obj);
  } else {
    a = py::array::ensure(obj);
    if (!a) {
      PyErr_Clear();
      raise_type_error(where + ": an array expected, got " + type_name(obj));
    }
  }
  if (!std::strchr(kinds, a.dtype().kind())) {
    raise_value_error(where + ": dtype " + dtype_name(a) + ", expected " + expected);
  }
  bool same = a.ndim() == static_cast<py::ssize_t>(shape.size());
  py::ssize_t i = 0;
  for (py::ssize_t d : shape) {
    if (same && d >= 0 && a.shape(i) != d) same = false;
    ++i;
  }
  if (!same) raise_value_error(where + ": shape " + shape_text(a) + ", expected " + shape_of(shape));
  return a;
}

}  // namespace

std::string type_name(const py::handle& o) {
  const py::handle type = py::type::handle_of(o);
  const std::string module = py::str(type.attr("__module__"));
  const std::string name = py::str(type.attr("__qualname__"));
  return module == "builtins" ? name : module + "." + name;
}

std::string dtype_name(const py::array& a) { return py::str(a.dtype()); }

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    s += std::to_string(a.shape(i));
    if (i + 1 < a.ndim() || a.ndim() == 1) s += ", ";
  }
  if (a.ndim() == 1) s.resize(s.size() - 1);
  return s + ")";
}

py::array float_array(const py::handle& obj, const std::string& where, std::initializer_list<py::ssize_t> shape) {
  const py::array a = checked(obj, where, shape, "f", "float32 (or another floating-point type)");
  return py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
}

py::array int_array(const py::handle& obj, const std::string& where, std::initializer_list<py::ssize_t> shape) {
  const py::array a = checked(obj, where, shape, "iu", "an integer type (int64)");
  return py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
}

void copy_strided_u8(const py::array& a, uint8_t* out) {
  const uint8_t* base = static_cast<const uint8_t*>(a.data());
  const py::ssize_t s0 = a.strides(0), s1 = a.strides(1), s2 = a.strides(2);
  for (py::ssize_t y = 0; y < a.shape(0); ++y) {
    for (py::ssize_t x = 0; x < a.shape(1); ++x) {
      const uint8_t* p = base + y * s0 + x * s1;
      for (py::ssize_t c = 0; c < a.shape(2); ++c) *out++ = p[c * s2];
    }
  }
}

py::array_t<float> float_vector(const float* values, py::ssize_t n) {
  py::array_t<float> a(n);
  if (n > 0) std::memcpy(a.mutable_data(), values, static_cast<std::size_t>(n) * sizeof(float));
  return a;
}

}  // namespace lwit_py
