#include "errors.h"

#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace lwit_py {
namespace {

[[noreturn]] void raise(PyObject* type, const std::string& message, const char* code) {
  py::object error = py::reinterpret_borrow<py::object>(type)(message);
  if (code) error.attr("code") = py::str(code);
  PyErr_SetObject(type, error.ptr());
  throw py::error_already_set();
}

}  // namespace

void raise_status(const lwit::Status& s, bool state_error) {
  PyObject* type = PyExc_ValueError;
  switch (s.code) {
    case lwit::StatusCode::kEpisodeDone:
    case lwit::StatusCode::kWorkspaceTooSmall:
    case lwit::StatusCode::kInternal:
      type = PyExc_RuntimeError;
      break;
    case lwit::StatusCode::kInvalidArgument:
      if (state_error) type = PyExc_RuntimeError;
      break;
    default:
      break;
  }
  raise(type, s.message, lwit::status_code_name(s.code));
}

void raise_value_error(const std::string& message) { raise(PyExc_ValueError, message, nullptr); }
void raise_type_error(const std::string& message) { raise(PyExc_TypeError, message, nullptr); }
void raise_runtime_error(const std::string& message) { raise(PyExc_RuntimeError, message, nullptr); }
void raise_os_error(const std::string& message) { raise(PyExc_OSError, message, nullptr); }

}  // namespace lwit_py
