// numpy helpers of the module: checked conversions of the caller's arrays, and the text of
// their types and shapes for error messages.
#pragma once

#include <pybind11/numpy.h>

#include <initializer_list>
#include <string>

namespace lwit_py {

namespace py = pybind11;

std::string type_name(const py::handle& o);  // "list", "numpy.ndarray", ...
std::string dtype_name(const py::array& a);  // "uint8", "float64", ...
std::string shape_text(const py::array& a);  // "(300, 300, 3)"

// obj (an array or anything numpy.asarray takes) as a C-contiguous float32 array of the
// given shape (-1: any size). Floating-point input only (float16/32/64: converted);
// otherwise ValueError naming `where`. No copy when obj already is such an array.
py::array float_array(const py::handle& obj, const std::string& where, std::initializer_list<py::ssize_t> shape);
// The same for integer input (any integer dtype), as C-contiguous int64.
py::array int_array(const py::handle& obj, const std::string& where, std::initializer_list<py::ssize_t> shape);

// Copies a 3-D uint8 array of any strides into packed row-major memory (shape[0] x
// shape[1] x shape[2] bytes).
void copy_strided_u8(const py::array& a, uint8_t* out);

// New arrays holding a copy of n values.
py::array_t<float> float_vector(const float* values, py::ssize_t n);

}  // namespace lwit_py
